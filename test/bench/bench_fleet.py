"""Fleet-scale benchmarks: bulk replay and duty of a 1 kHz bag against
iterating the same bag with the mcap library's own reader, and sweep cases
per second on a LocalCluster of one and of two workers."""

from __future__ import annotations

import dataclasses
import logging
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from chain_drive.bag import read_bag
from chain_drive.batch import run_cases
from chain_drive.compare import NUMERIC_TYPES
from chain_drive.replay import replay
from chain_drive.scenarios import INPUT_TOPICS, RIDE_CYCLE, write_bag
from distributed import LocalCluster
from mcap.reader import make_reader
from motorcycle_sim.sweep import grid, ride_case

from chain_model_py import design


def _best(fn: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _mcap_iteration(path: Path) -> int:
    """Every message of the bag through the mcap library's reader, undecoded."""
    with path.open("rb") as f:
        return sum(1 for _ in make_reader(f).iter_messages())


def _duty(path: Path) -> int:
    """chain-bag duty's work without the CSV: read, decode, hold."""
    bag = read_bag(path, bulk=True)
    (s_t, s_v), (c_t, c_v) = (bag.numbers(t, NUMERIC_TYPES) for t in INPUT_TOPICS)
    times = np.union1d(s_t, c_t).astype(np.float64)
    design.held(s_t.astype(np.float64), s_v, times)
    design.held(c_t.astype(np.float64), c_v, times)
    return int(times.size)


def bag_figures(folder: Path, repeats: int = 5) -> dict[str, float]:
    """Replay and duty of the ride cycle at 1 kHz (inputs and expected
    outputs, 9 messages a tick), each against the mcap iteration, in one run."""
    path = folder / "ride_1khz.mcap"
    write_bag(dataclasses.replace(RIDE_CYCLE, rate_hz=1000.0), path)
    duration = read_bag(path, bulk=True).duration_s
    report = replay(read_bag(path, bulk=True))
    assert report.ok, report.mismatches
    mcap_s = _best(lambda: _mcap_iteration(path), max(1, repeats // 2))
    replay_s = _best(lambda: replay(read_bag(path, bulk=True)), repeats)
    duty_s = _best(lambda: _duty(path), repeats)
    return {
        "replay_realtime_factor": duration / replay_s,
        "duty_realtime_factor": duration / duty_s,
        "mcap_iteration_realtime_factor": duration / mcap_s,
        "replay_over_mcap_iteration": replay_s / mcap_s,
        "duty_over_mcap_iteration": duty_s / mcap_s,
    }


def sweep_figures(cases_per_worker: int = 6) -> dict[str, float]:
    """Cases (the ``launch`` ride, 7.5 s) per second on a LocalCluster of one
    and of two single-threaded workers, the cluster started beforehand; the
    time one case takes in this process; the start of a two-worker cluster."""
    out: dict[str, float] = {}
    pairs = [(15, 41), (16, 41), (17, 41), (15, 43), (16, 43), (17, 43)]
    drag = grid(pairs[:1], ["drag"])[0]
    out["sweep_drag_case_s"] = _best(lambda: ride_case(drag), 2)  # the first of the process imports too
    for workers in (1, 2):
        cases = grid((pairs * 4)[: cases_per_worker * workers], ["launch"])
        t0 = time.perf_counter()
        with LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cluster:
            started = time.perf_counter()
            outcomes = run_cases(ride_case, cases, cluster.scheduler_address)
            ended = time.perf_counter()
        assert all(o.error == "" for o in outcomes)
        out[f"sweep_cases_per_s_{workers}_worker{'s' if workers > 1 else ''}"] = len(cases) / (ended - started)
        if workers == 2:
            out["sweep_cluster_start_s"] = started - t0
    # On paper: 10 000 drag rides on 64 single-threaded workers, each as fast
    # as one here, at the scaling measured from one worker to two.
    scaling = out["sweep_cases_per_s_2_workers"] / (2.0 * out["sweep_cases_per_s_1_worker"])
    out["sweep_10000_drag_cases_64_cores_min"] = 10_000 * out["sweep_drag_case_s"] / (64 * scaling) / 60.0
    return out


def run() -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        return {**bag_figures(Path(tmp)), **sweep_figures()}
