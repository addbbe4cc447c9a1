"""``chain-drive-demo``: the ride cycle through the running node.

Starts chain_drive_node with the default parameters on sim time, plays
bags/ride_cycle.mcap into it with /clock, records the node's outputs with
chain-bag record, checks them against the bag's expected outputs, prints a
summary per phase and writes a plot of the ride.

By default in lockstep (chain-bag play --lockstep): the recording then
equals the expected outputs sample for sample, at any speed and host load.
``--realtime`` plays the bag at its recorded pace instead, which the node
follows within the timing window of a recording.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import numpy.typing as npt

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import rclpy
from ament_index_python.packages import get_package_prefix
from chain_model_py.design import held
from chain_model_py.plots import written_png
from domain_coordinator import domain_id
from matplotlib.figure import Figure
from rclpy.context import Context
from rclpy.node import Node

from .bag import Bag, read_bag
from .bag_plot import mark_changes, mark_phases, parameter_changes, phases
from .compare import RECORDED_WINDOW_S, compare_bags, series
from .replay import replay
from .runtime import interrupt_all
from .scenarios import INPUT_TOPICS, OUTPUT_TOPICS, expected_topic

PLAYED = [*INPUT_TOPICS, "/parameter_events"]
Array = npt.NDArray[np.float64]


def _exe(name: str) -> str:
    return str(Path(get_package_prefix("chain_drive")) / "lib" / "chain_drive" / name)


def run_graph(bag_path: Path, record_path: Path, env: dict[str, str], rate: float, lockstep: bool) -> None:
    sim = ["--ros-args", "-p", "use_sim_time:=true"]
    record_path.unlink(missing_ok=True)  # the demo's own output of an earlier run: chain-bag refuses to overwrite
    log = open(record_path.with_suffix(".log"), "w")  # noqa: SIM115 - closed below
    node_args = [*sim, "-p", "lockstep:=true"] if lockstep else sim
    node = subprocess.Popen([_exe("chain_drive_node"), *node_args], env=env, stdout=log, stderr=subprocess.STDOUT)
    recorder = subprocess.Popen(
        [_exe("chain-bag"), "record", "-o", str(record_path), *OUTPUT_TOPICS, *sim],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        wait_for_recorder(env, OUTPUT_TOPICS, recorder, record_path.with_suffix(".log"))
        subprocess.run(
            [
                _exe("chain-bag"),
                "play",
                str(bag_path),
                "--lockstep" if lockstep else "--clock",
                "--rate",
                str(rate),
                "--wait-for-subscribers",
                "20",
                "--clock-subscribers",
                "2",
                "--topics",
                *PLAYED,
            ],
            env=env,
            check=True,
        )
        time.sleep(0.5)
    finally:
        interrupt_all((recorder, node))
        log.close()


def wait_for_recorder(
    env: dict[str, str],
    topics: list[str],
    recorder: subprocess.Popen[bytes],
    log_path: Path,
    timeout_s: float = 60.0,
) -> None:
    """Until every topic has a subscriber (the recorder): the node publishes
    only to outputs that have one, and the play must not start before.  A
    recorder that ended instead is said at once."""
    context = Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    try:
        node = Node("chain_drive_demo", context=context)
        deadline = time.monotonic() + timeout_s
        while not all(node.count_subscribers(topic) >= 1 for topic in topics):
            if recorder.poll() is not None:
                raise RuntimeError(f"chain-bag record ended with status {recorder.returncode} (its log: {log_path})")
            if time.monotonic() > deadline:
                raise RuntimeError(f"the recorder did not subscribe to {', '.join(topics)} within {timeout_s:g} s")
            time.sleep(0.05)
        node.destroy_node()
    finally:
        context.try_shutdown()


def phase_table(ride: Bag, actual: Bag, outside: tuple[Array, Array]) -> list[dict[str, Any]]:
    marks = phases(ride)
    end = ride.end_ns * 1e-9
    s_t, s_v = series(ride, "/engine/speed")
    c_t, c_v = series(ride, "/engine/torque")
    sig = {topic: series(actual, topic) for topic in OUTPUT_TOPICS}
    t = sig["/wheel/torque"][0]
    dt = np.diff(t, append=t[-1])
    p_engine = np.abs(held(s_t, s_v, t) * held(c_t, c_v, t))
    p_wheel = np.abs(held(*sig["/wheel/speed"], t) * held(*sig["/wheel/torque"], t))
    loss = held(*sig["/chain/loss_power"], t)
    eff = held(*sig["/chain/efficiency"], t)
    tight = held(*sig["/chain/tight_span_tension"], t)
    o_t, o_v = outside
    o_dt = np.diff(o_t, append=o_t[-1])
    rows = []
    for i, (start, name) in enumerate(marks):
        stop = marks[i + 1][0] if i + 1 < len(marks) else end
        sel = (t >= start) & (t < stop)
        if not sel.any():
            continue
        sel_o = (o_t >= start) & (o_t < stop)
        rows.append(
            {
                "phase": name,
                "duration_s": stop - start,
                "mean_efficiency": float(np.average(eff[sel], weights=np.maximum(dt[sel], 1e-9))),
                "energy_in_J": float(np.sum(np.maximum(p_engine, p_wheel)[sel] * dt[sel])),
                "energy_out_J": float(np.sum(np.minimum(p_engine, p_wheel)[sel] * dt[sel])),
                "energy_lost_J": float(np.sum(loss[sel] * dt[sel])),
                "peak_tight_tension_N": float(tight[sel].max()),
                "outside_envelope_s": float(np.sum(o_dt[sel_o] * o_v[sel_o])),
            }
        )
    return rows


def ride_figure(ride: Bag, actual: Bag) -> Figure:
    """The ride through the node: its outputs as recorded, the ride bag's
    expected outputs drawn over them, the phases named above and the
    sprocket switch marked."""
    t0 = ride.start_ns * 1e-9
    fig, grid = plt.subplots(4, 1, figsize=(11, 10), sharex=True, layout="constrained", squeeze=False)
    axes = [row[0] for row in grid]
    panels = [
        (axes[0], [("/engine/speed", "engine speed"), ("/wheel/speed", "wheel speed")], "speed, rad/s"),
        (axes[1], [("/engine/torque", "engine torque"), ("/wheel/torque", "wheel torque")], "torque, N·m"),
        (
            axes[2],
            [("/chain/efficiency", "efficiency"), ("/chain/tension_efficiency", "tension efficiency")],
            "fraction",
        ),
        (
            axes[3],
            [("/chain/tight_span_tension", "tight span"), ("/chain/slack_span_tension", "slack span")],
            "tension, N",
        ),
    ]
    for ax, lines, ylabel in panels:
        for k, (topic, label) in enumerate(lines):
            # The inputs come from the ride bag, the outputs from the node.
            source = ride if topic in PLAYED else actual
            t, v = series(source, topic)
            ax.step(t - t0, v, where="post", label=label, linewidth=1.6, color=f"C{k}")
            expected = expected_topic(topic)
            if expected in ride.topics:
                e_t, e_v = series(ride, expected)
                ax.step(
                    e_t - t0,
                    e_v,
                    where="post",
                    label=f"{label}, expected",
                    linewidth=0.9,
                    linestyle="--",
                    color="black",
                )
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[2].set_ylim(0.85, 1.1)
    mark_phases(axes[0], phases(ride), t0, ride.end_ns * 1e-9)
    changes = parameter_changes(ride)
    mark_changes(axes, changes, t0)
    for ax in axes:
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    axes[-1].set_xlabel("time, s")
    switches = "; ".join(f"{text} from {t - t0:.3g} s" for t, text in changes)
    fig.suptitle(f"chain_drive: the ride cycle through the node, 16/40{'; ' + switches if switches else ''}")
    return fig


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="chain-drive-demo", description=__doc__.split("\n\n")[0])
    parser.add_argument("--bag", default="bags/ride_cycle.mcap", help="ride bag (default bags/ride_cycle.mcap)")
    parser.add_argument("--out", default="out", help="output folder (default out)")
    parser.add_argument(
        "--rate",
        type=float,
        help="playback speed factor (default: as fast as the node goes in lockstep, 1 with --realtime)",
    )
    parser.add_argument(
        "--realtime",
        action="store_true",
        help="play at the bag's pace without lockstep: the recording then matches within a timing window",
    )
    return parser


def _record_ride(bag_path: Path, record: Path, rate: float, realtime: bool) -> bool:
    """Whether the node's outputs for the ride were recorded to ``record``,
    on a domain of their own; if not, the reason is said."""
    with domain_id() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        try:
            run_graph(bag_path, record, env, rate, lockstep=not realtime)
        except RuntimeError as exc:
            print(f"chain-drive-demo: {exc}", file=sys.stderr)
            return False
        except subprocess.CalledProcessError as exc:
            print(
                f"chain-drive-demo: chain-bag play failed with exit status {exc.returncode} (see above)",
                file=sys.stderr,
            )
            return False
    return True


def _print_comparison(ride: Bag, actual: Bag, realtime: bool) -> bool:
    """Whether every output topic matched the ride bag's expected outputs:
    within a timing window played at its pace, sample for sample in
    lockstep; the count and each topic off are printed."""
    if realtime:
        reports = compare_bags(ride, actual, window_s=RECORDED_WINDOW_S)
        how = "within a timing window"
    else:
        reports = compare_bags(ride, actual, atol=0.0, rtol=1e-12, exact=True)
        how = "sample for sample"
    failed = [r for r in reports if not r.ok]
    print(
        f"node against the bag's expected outputs, {how}: {len(reports) - len(failed)} of {len(reports)} topics match"
    )
    for report in failed:
        note = f"; {report.note}" if report.note else ""
        print(f"  {report.topic}: {report.mismatches} of {report.compared} samples off{note}")
    return not failed


def _print_phases(rows: list[dict[str, Any]]) -> None:
    print()
    print(
        f"{'phase':<16} {'time s':>7} {'mean eff %':>10} {'in kJ':>9} {'out kJ':>9} {'lost kJ':>8} "
        f"{'peak T_t N':>10} {'outside s':>9}"
    )
    for r in rows:
        print(
            f"{r['phase']:<16} {r['duration_s']:7.2f} {100 * float(r['mean_efficiency']):10.3f} "
            f"{float(r['energy_in_J']) / 1e3:9.2f} {float(r['energy_out_J']) / 1e3:9.2f} "
            f"{float(r['energy_lost_J']) / 1e3:8.3f} {r['peak_tight_tension_N']:10.1f} "
            f"{r['outside_envelope_s']:9.2f}"
        )


def main(argv: Sequence[str] | None = None) -> int:
    parser = _build_parser()
    args = parser.parse_args(argv)
    rate = args.rate if args.rate is not None else (1.0 if args.realtime else 1e9)
    if not 1e-3 <= rate <= 1e9:
        parser.error("--rate must be within 1e-3 to 1e9")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    record = out / "ride_record.mcap"
    ride = read_bag(args.bag)
    print(f"ride: {args.bag}, {ride.duration_s:.1f} s; starting chain_drive_node on sim time ...", flush=True)
    if not _record_ride(Path(args.bag), record, rate, args.realtime):
        return 2
    actual = read_bag(record)
    print(f"recorded {len(actual.messages)} output messages to {record}\n")
    matched = _print_comparison(ride, actual, args.realtime)
    rep = replay(ride)
    outside = (np.array(rep.tick_times_s), np.array(rep.extrapolated, dtype=np.float64))
    _print_phases(phase_table(ride, actual, outside))
    written_png(ride_figure(ride, actual), str(out / "ride.png"))
    print(f"\nplot: {out / 'ride.png'}")
    return 0 if matched else 1


if __name__ == "__main__":
    sys.exit(main())
