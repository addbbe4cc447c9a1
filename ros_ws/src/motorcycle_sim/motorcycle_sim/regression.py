"""``motorcycle-bag generate``: the closed-loop regression bags.

For each sprocket pair of the demo, a launch from rest (clutch ramp at
full throttle, the shifts up to third, a throttle chop) of the reference
graph run in one process (``closed_loop``), written as an MCAP bag: the
rider's inputs on /throttle and /clutch at the 1 kHz ticks where they
change, and what the graph should publish under ``/expected/`` at 100 Hz.
Played into the graph by a lockstep conductor (``chain-bag play --lockstep
--tick-hz 1000 --topics /throttle /clutch --await`` the graph's three
answers), the graph's recording equals them sample for sample.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from chain_drive.api import GRAPH_AWAITED, BagError, BagWriter, expected_topic
from std_msgs.msg import Float64

from chain_model_py import ChainModel, ChainParams

from .closed_loop import KMH, ClosedLoop, Ride, Sample, ride, ride_controls, ride_figures, traces
from .electronics import ElectronicsParams
from .engine import EngineParams
from .topics import CUSH_DAMPING, CUSH_STIFFNESS, PAIRS, TICK_HZ, UPSHIFT_RPM
from .vehicle import VehicleParams

NAME = "closed_loop_launch"
RIDE = Ride(launch_s=1.0, chop_s=6.5, end_s=7.5)
START_NS = 1_000_000_000
"""The bag's first tick: 1 s, as the other bags."""
DECIMATION = 10
"""Expected outputs every tenth 1 kHz tick: 100 Hz keeps the bag small."""
EXPECTED = {
    "/engine/speed": lambda s: s.engine.countershaft_speed_rad_s,
    "/engine/load_torque": lambda s: s.drive.load_torque_Nm,
    "/hub/speed": lambda s: s.vehicle.hub_speed_rad_s,
    "/wheel/torque": lambda s: s.drive.hub_torque_Nm,
    "/vehicle/speed": lambda s: s.vehicle.speed_m_s,
    "/vehicle/distance": lambda s: s.vehicle.distance_m,
}
"""What the graph publishes, from a sample of the loop (the distance is
vehicle/odometry's pose.pose.position.x)."""


def lockstep_play_args(bag: Path | str) -> list[str]:
    """``chain-bag play``'s arguments that conduct the graph through one of
    these bags: the rider's topics, the 1 kHz tick, the graph's answers."""
    return [
        "play",
        str(bag),
        "--lockstep",
        "--tick-hz",
        f"{TICK_HZ:g}",
        "--topics",
        "/throttle",
        "/clutch",
        "--await",
        *GRAPH_AWAITED,
    ]


def bag_name(pair: tuple[int, int]) -> str:
    """The bag of a pair: closed_loop_launch for 16/41, closed_loop_launch_17_41 for 17/41."""
    return NAME if pair == PAIRS[0] else f"{NAME}_{pair[0]}_{pair[1]}"


def chain_params(pair: tuple[int, int] = PAIRS[0], overrides: Mapping[str, Any] | None = None) -> ChainParams:
    """chain_drive_node's parameters in the graph (motorcycle-demo's): the
    pair's teeth, coupled, a cush drive; then ``overrides`` (ParameterError
    for a value or a pair the model refuses)."""
    return ChainParams.from_values(
        {
            "sprocket_set": "",
            "driving_teeth": pair[0],
            "driven_teeth": pair[1],
            "drive.mode": "coupled",
            "drive.cush_stiffness": CUSH_STIFFNESS,
            "drive.cush_damping": CUSH_DAMPING,
            **(overrides or {}),
        }
    )


def chain_model(pair: tuple[int, int] = PAIRS[0]) -> ChainModel:
    """chain_drive_node's model in the graph: :func:`chain_params`'."""
    return ChainModel(chain_params(pair))


def engine_params() -> EngineParams:
    """engine_sim's defaults with the shift schedule the graph runs."""
    return EngineParams(upshift_speed_rad_s=UPSHIFT_RPM * math.pi / 30.0)


def write_regression_bag(path: Path, pair: tuple[int, int] = PAIRS[0]) -> dict[str, Any]:
    """Write the pair's bag; return its summary for review."""
    samples: list[Sample] = ride(
        ClosedLoop(engine_params(), VehicleParams(), chain_model(pair), electronics=ElectronicsParams()), RIDE
    )
    controls = ride_controls(RIDE)
    last: tuple[float, float] | None = None
    with BagWriter(path) as bag:
        for topic in ("/throttle", "/clutch"):
            bag.add_topic(topic, "std_msgs/msg/Float64")
        for topic in EXPECTED:
            bag.add_topic(expected_topic(topic), "std_msgs/msg/Float64")
        for k, (sample, (throttle, clutch)) in enumerate(zip(samples, controls, strict=True)):
            t_ns = START_NS + k * 1_000_000
            # The rider's inputs where they change: the graph holds them between.
            if last is None or throttle != last[0]:
                bag.write("/throttle", Float64(data=throttle), t_ns)
            if last is None or clutch != last[1]:
                bag.write("/clutch", Float64(data=clutch), t_ns)
            last = (throttle, clutch)
            if k % DECIMATION == 0:
                for topic, value in EXPECTED.items():
                    bag.write(expected_topic(topic), Float64(data=value(sample)), t_ns)
    figures = ride_figures(traces(samples), RIDE)
    end = samples[-1]
    return {
        "bag": path.name,
        "description": (
            f"the closed-loop graph (engine_sim, chain_drive_node coupled {pair[0]}/{pair[1]} with a cush drive, "
            "vehicle_sim) at 1 kHz: clutch launch at full throttle, the shifts, a throttle chop"
        ),
        "duration_s": RIDE.end_s,
        "ticks": len(samples) - 1,
        "time_to_100_kmh_s": round(figures.time_to_100_kmh_s, 4),
        "speed_at_chop_kmh": round(max(s.vehicle.speed_m_s for s in samples if s.time_s <= RIDE.chop_s) / KMH, 3),
        "final_gear": end.engine.gear,
        "engine_work_J": round(end.engine.engine_work_J, 3),
        "chain_loss_J": round(end.drive.energy_lost_J, 3),
        "peak_tight_tension_N": round(figures.peak_tight_tension_N, 3),
        "all_finite": all(math.isfinite(f(s)) for s in samples for f in EXPECTED.values()),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="motorcycle-bag", description=(__doc__ or "").split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    gen = sub.add_parser("generate", help=f"write {', '.join(bag_name(p) for p in PAIRS)} (.mcap, .json) into a folder")
    gen.add_argument("--out", default="bags", help="folder (default bags)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        for pair in PAIRS:
            name = bag_name(pair)
            summary = write_regression_bag(out / f"{name}.mcap", pair)
            text = json.dumps(summary, indent=2) + "\n"
            (out / f"{name}.json").write_text(text)
            print(text, end="")
    except (OSError, BagError) as exc:
        print(f"motorcycle-bag generate: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
