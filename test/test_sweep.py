"""Sweeps and folder replays on the batch engine: a real Dask LocalCluster
of worker processes, a worker killed with SIGKILL mid-sweep, cases that
cannot be ridden and bags that cannot be read, and the commands' serial
mode. The oracle of each case is the same ride in this process."""

from __future__ import annotations

import csv
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cloudpickle  # type: ignore[import-untyped]  # no stubs; a dependency of distributed
import psutil  # type: ignore[import-untyped]  # no stubs; a dependency of distributed
import pytest
from chain_drive.batch import BatchError, Outcome, run_cases
from distributed import Client, LocalCluster
from motorcycle_sim.sweep import FIGURES, Case, grid, ride_case

from .conftest import ROOT, installed
from .ros_graph import executable

# The workers unpickle this module's functions by value: they need not
# import the tests.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

CASES = grid([(16, 41), (15, 43)], ["launch"], chain=[("drive.cush_stiffness", [3000.0, 5000.0])])


@pytest.fixture(scope="module")
def serial() -> list[dict[str, float]]:
    """Each case ridden here, one after the other."""
    return [ride_case(c) for c in CASES]


@pytest.fixture(scope="module")
def cluster() -> Iterator[LocalCluster]:
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:  # type: ignore[no-untyped-call]
        yield c


def _same(a: dict[str, float], b: dict[str, float]) -> bool:
    """Equal figure for figure, nan equal to nan."""
    return a.keys() == b.keys() and all(a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])) for k in a)


def test_a_case_is_the_same_here_on_one_worker_and_on_two(serial: list[dict[str, float]]) -> None:
    for workers in (1, 2):
        outcomes = run_cases(ride_case, CASES, "local", workers)
        assert [o.case for o in outcomes] == CASES
        assert all(o.error == "" for o in outcomes)
        assert all(_same(o.result, s) for o, s in zip(outcomes, serial, strict=True)), workers  # type: ignore[arg-type]
    # The figures are a ride's: a launch reaches 100 km/h, the stiffer cush
    # drive changes the ride.
    assert all(3.0 < s["time_to_100_kmh_s"] < 4.0 for s in serial)
    assert serial[0] != serial[1]


def test_the_command_line_serial_mode_writes_the_same_figures(serial: list[dict[str, float]], tmp_path: Path) -> None:
    out = tmp_path / "sweep.csv"
    args = ["--pairs", "16/41", "15/43", "--rides", "launch", "--chain", "drive.cush_stiffness=3000,5000"]
    run = subprocess.run(
        [installed("motorcycle-sweep"), *args, "--scheduler", "serial", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    rows = list(csv.DictReader(out.open()))
    assert [(int(r["driving_teeth"]), int(r["driven_teeth"]), r["overrides"]) for r in rows] == [
        (c.driving_teeth, c.driven_teeth, f"drive.cush_stiffness={c.chain[0][1]:g}") for c in CASES
    ]
    for row, s in zip(rows, serial, strict=True):
        assert _same({n: float(row[n]) for n, _ in FIGURES}, s)
    assert (tmp_path / "sweep.png").stat().st_size > 10_000
    assert "ranked by time_to_100_kmh_s" in run.stdout


def _kill_a_busy_worker(client: Client) -> int:
    """SIGKILL a worker process that is riding a case; its pid."""
    for _ in range(500):  # a worker takes its next case within milliseconds
        busy = [w for w, tasks in client.processing().items() if tasks]  # type: ignore[no-untyped-call]
        if busy:
            break
        time.sleep(0.01)
    pids = client.run(os.getpid, workers=busy[:1])
    pid = next(iter(pids.values()))
    os.kill(pid, signal.SIGKILL)
    return int(pid)


def test_a_worker_killed_mid_sweep_loses_no_case(cluster: LocalCluster, serial: list[dict[str, float]]) -> None:
    killed: list[int] = []
    with Client(cluster) as client:  # type: ignore[no-untyped-call]

        def kill_once(outcome: Outcome[Any, Any]) -> None:
            if not killed:
                killed.append(_kill_a_busy_worker(client))

        cases = CASES * 2
        outcomes = run_cases(ride_case, cases, cluster.scheduler_address, progress=kill_once)
    assert killed
    assert [o.case for o in outcomes] == cases
    assert all(o.error == "" and _same(o.result, s) for o, s in zip(outcomes, serial * 2, strict=True))  # type: ignore[arg-type]


def _dies(case: Case) -> dict[str, float]:
    """A case that takes its worker down with it, every time."""
    if case.driving_teeth == 13:
        os._exit(9)
    return ride_case(case)


def test_bad_cases_are_reported_each_and_the_sweep_goes_on(cluster: LocalCluster) -> None:
    cases = [
        Case(16, 41, "launch"),
        Case(3, 41, "launch"),  # no such sprocket
        Case(16, 41, "launch", vehicle=(("mass_kg", -5.0),)),
        Case(13, 41, "launch"),  # kills every worker it runs on
        Case(16, 41, "launch", chain=(("drive.no_such_thing", 1.0),)),
        Case(16, 41, str(ROOT / "bags" / "no_such_bag.mcap")),
        Case(16, 41, str(ROOT / "bags" / "ride_cycle.mcap")),  # a bag without a rider
    ]
    outcomes = run_cases(_dies, cases, cluster.scheduler_address)
    assert [o.case for o in outcomes] == cases
    assert outcomes[0].error == "" and _same(outcomes[0].result, ride_case(cases[0]))  # type: ignore[arg-type]
    assert outcomes[1].error.startswith("ParameterError: driving_teeth")
    assert outcomes[2].error.startswith("ValueError: vehicle:") and "mass" in outcomes[2].error
    assert outcomes[3].error.startswith("lost: KilledWorker")
    assert outcomes[4].error.startswith("ParameterError: drive.no_such_thing")
    assert outcomes[5].error.startswith("BagError:") and "cannot open" in outcomes[5].error
    assert outcomes[6].error.startswith("ValueError:") and "no /throttle and /clutch" in outcomes[6].error
    assert all(o.result is None for o in outcomes[1:])


def test_a_ride_by_a_bags_rider_is_the_script_it_recorded() -> None:
    """closed_loop_launch.mcap holds the rider's inputs of the launch
    script where they change: ridden by them, the same figures, bit for bit."""
    recorded = ride_case(Case(16, 41, str(ROOT / "bags" / "closed_loop_launch.mcap")))
    assert _same(recorded, ride_case(Case(16, 41, "launch")))


def test_an_unreachable_scheduler_is_one_line() -> None:
    with pytest.raises(BatchError, match=re.escape("cannot reach the Dask scheduler at tcp://127.0.0.1:9")):
        run_cases(ride_case, CASES[:1], "tcp://127.0.0.1:9")
    run = subprocess.run(
        [installed("motorcycle-sweep"), "--pairs", "16/41", "--rides", "launch", "--scheduler", "tcp://127.0.0.1:9"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1].startswith("motorcycle-sweep: cannot reach the Dask scheduler")


def test_replay_and_duty_over_a_folder_report_each_bag(tmp_path: Path) -> None:
    folder = tmp_path / "bags"
    folder.mkdir()
    for name in ("torque_sweep", "sprocket_change"):
        (folder / f"{name}.mcap").write_bytes((ROOT / "bags" / f"{name}.mcap").read_bytes())
    (folder / "not_a_bag.mcap").write_text("hello")
    chain_bag = executable("chain_drive", "chain-bag")
    for workers in (["--scheduler", "serial"], ["--workers", "2"]):
        run = subprocess.run(
            [chain_bag, "replay", str(folder), *workers], capture_output=True, text=True, timeout=300, check=False
        )
        lines = sorted(run.stdout.splitlines()[:-1])
        assert run.returncode == 2, run.stderr  # the worst of the three: a file that is not a bag
        assert lines[0].endswith(
            "not_a_bag.mcap: failed: BagError: " + f"{folder / 'not_a_bag.mcap'}: not an MCAP file"
        )
        assert lines[1].startswith(f"{folder / 'sprocket_change.mcap'}: ok  400 ticks, 2800 values")
        assert lines[2].startswith(f"{folder / 'torque_sweep.mcap'}: ok  500 ticks, 3500 values")
    out = tmp_path / "duty"
    run = subprocess.run(
        [chain_bag, "duty", str(folder), "-o", str(out), "--scheduler", "serial"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert run.returncode == 2
    assert sorted(p.name for p in out.iterdir()) == ["sprocket_change.csv", "torque_sweep.csv"]
    assert len((out / "torque_sweep.csv").read_text().splitlines()) == 1 + 500


@pytest.mark.parametrize(
    ("sig", "delay_s"),
    [(signal.SIGINT, 1.0), (signal.SIGTERM, 1.0), (signal.SIGINT, 0.0)],
    ids=["SIGINT", "SIGTERM", "SIGINT while the cluster starts"],
)
def test_a_signal_stops_a_sweep_and_its_workers(sig: int, delay_s: float, tmp_path: Path) -> None:
    """One line and status 130, no worker left, no CSV: also when the
    signal comes as the workers start (a cluster cut short there would
    stay registered with distributed, whose exit hook then fails on it)."""
    args = ["--pairs", "16/41", "17/41", "15/40", "--rides", "drag", "--workers", "2", "-o", str(tmp_path / "s.csv")]
    sweep = subprocess.Popen(
        [installed("motorcycle-sweep"), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        workers: list[psutil.Process] = []
        deadline = time.monotonic() + 60
        while len(workers) < 2 and time.monotonic() < deadline:  # the nannies and their workers
            workers = psutil.Process(sweep.pid).children(recursive=True)
            time.sleep(0.2)
        assert len(workers) >= 2
        time.sleep(delay_s)
        sweep.send_signal(sig)
        _, err = sweep.communicate(timeout=60)
    finally:
        sweep.kill()
    assert sweep.returncode == 130
    assert err.strip().splitlines()[-1] == "motorcycle-sweep: interrupted"
    assert "Traceback" not in err
    psutil.wait_procs(workers, timeout=20)
    assert not [w.pid for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
    assert not (tmp_path / "s.csv").exists()


def test_an_output_that_cannot_be_written_is_refused_before_the_rides(tmp_path: Path) -> None:
    for output, said in ((tmp_path / "absent" / "s.csv", "cannot write into"), (tmp_path, "is not a file name")):
        run = subprocess.run(
            [installed("motorcycle-sweep"), "--rides", "launch", "-o", str(output)],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert run.returncode == 2
        assert len(run.stderr.strip().splitlines()) == 1 and said in run.stderr
