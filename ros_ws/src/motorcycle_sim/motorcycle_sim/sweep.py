"""``motorcycle-sweep``: sprocket pairs x rides x chain and vehicle
parameters, each case ridden in the one-process closed loop, on a Dask
cluster (a LocalCluster of this machine by default).

Each case gives what a gearing choice is made on: the 0-100 and 0-200 km/h
times, the top speed, the chain's loss, its peak tight-span tension, its
articulation load (the wear duty figure below), the time outside the
paper's fitted envelope and whether the chain parted. The cases go to a CSV
in the grid's order, a ranked table to standard output and a plot to a PNG.

The wear duty figure: a roller chain wears in its pin-bush joints, each of
which articulates through 2 pi / N on every sprocket it enters and leaves,
under the span's tension there. By Archard's law the wear is proportional
to the sum of load times sliding, and the sliding to the articulation
angle, so the duty is the integral of tension times articulation rate. A
link engages the driving sprocket from the tight span and leaves into the
slack one, and the reverse on the driven sprocket; with N1 omega_p / (2 pi)
links a second, the rate is (T_t + T_s) |omega_p| (1 + N1 / N2), N rad/s.
Its integral, the articulation load in N rad, ranks pairs and rides by wear;
hours to a wear limit would need a joint's wear coefficient, which no
source here gives.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from chain_drive.api import (
    DEFAULT_SCHEDULER,
    INTERRUPTED,
    BatchError,
    Outcome,
    Progress,
    interrupt_on_signal,
    read_bag,
    run_cases,
    scheduler_arg,
)
from chain_model_py.cliargs import OneLineParser, UsageError, exit_status, finite_float, positive_count
from chain_model_py.outputs import output_file

from chain_model_py import PARAMETER_SPECS, ChainModel, ParameterError

from .closed_loop import ClosedLoop, RecordedRide, Ride, Sample, ride, ride_figures, traces
from .electronics import ElectronicsParams
from .regression import chain_params, engine_params
from .topics import PAIRS
from .vehicle import VehicleParams

RIDES = {
    "drag": Ride(launch_s=0.5, chop_s=26.0, end_s=29.0, rev_s=0.5),
    "sprint": Ride(launch_s=0.5, chop_s=10.0, end_s=12.0, rev_s=0.5),
    "launch": Ride(launch_s=1.0, chop_s=6.5, end_s=7.5),
}
"""The rider scripts: ``drag`` motorcycle-demo's, a launch to top speed;
``sprint`` the same launch to 10 s; ``launch`` the regression bags' slower
launch (no launch control revs), with its chop at 6.5 s. A ride may also be
a bag's path: the rider's ``/throttle`` and ``/clutch`` as it holds them."""

RIDER_TOPICS = ("/throttle", "/clutch")

FIGURES = (
    ("time_to_100_kmh_s", "0-100 km/h, s"),
    ("time_to_200_kmh_s", "0-200 km/h, s"),
    ("top_speed_kmh", "top speed, km/h"),
    ("chain_loss_J", "chain loss, J"),
    ("peak_tight_tension_N", "peak tight-span tension, N"),
    ("articulation_load_N_rad", "articulation load (wear duty), N rad"),
    ("outside_envelope_s", "time outside the fitted envelope, s"),
    ("chain_parted", "chain parted (1) or not (0)"),
)
"""Each case's figures, in the CSV's order, with their units."""


@dataclasses.dataclass(frozen=True)
class Case:
    """One ride: a sprocket pair, a rider script (a name of RIDES or a
    bag's path), and parameter overrides (chain_drive's dotted names;
    VehicleParams' field names)."""

    driving_teeth: int
    driven_teeth: int
    ride: str
    chain: tuple[tuple[str, float], ...] = ()
    vehicle: tuple[tuple[str, float], ...] = ()

    @property
    def label(self) -> str:
        extra = [f"{k}={v:g}" for k, v in (*self.chain, *self.vehicle)]
        ride = self.ride if self.ride in RIDES else Path(self.ride).name
        return " ".join([f"{self.driving_teeth}/{self.driven_teeth}", ride, *extra])


def recorded_ride(path: str) -> RecordedRide:
    """The rider's inputs in a bag (a closed-loop recording or regression
    bag), from the first of them to the bag's last message; ValueError for a
    bag that lacks them or is damaged (BagError for one that is not a bag)."""
    bag = read_bag(path, bulk=True)
    (t_t, t_v), (c_t, c_v) = (bag.numbers(topic) for topic in RIDER_TOPICS)
    if bag.warnings:
        raise ValueError(f"a damaged ride: {bag.warnings[0]}")
    if t_t.size == 0 or c_t.size == 0:
        raise ValueError(f"{path} has no {' and '.join(RIDER_TOPICS)} to ride by")
    start = min(int(t_t[0]), int(c_t[0]))
    end = bag.end_ns
    return RecordedRide(
        tuple((t_t - start).tolist()),
        tuple(t_v.tolist()),
        tuple((c_t - start).tolist()),
        tuple(c_v.tolist()),
        end - start,
    )


def articulation_load_N_rad(samples: list[Sample], dt_s: float, teeth: tuple[int, int]) -> float:
    """The integral of (T_t + T_s) |omega_p| (1 + N1/N2) over the ride, N rad
    (the wear duty figure, module docstring)."""
    share = 1.0 + teeth[0] / teeth[1]
    rate = (
        (s.drive.result.tight_tension_N + s.drive.result.slack_tension_N) * abs(s.engine.countershaft_speed_rad_s)
        for s in samples[1:]
    )
    return math.fsum(rate) * share * dt_s


def ride_case(case: Case, dt_s: float = 1e-3) -> dict[str, float]:
    """The case's figures (FIGURES), from one ride of the closed loop."""
    script = RIDES[case.ride] if case.ride in RIDES else recorded_ride(case.ride)
    unknown = [name for name, _ in case.chain if name not in PARAMETER_SPECS]
    if unknown:
        raise ParameterError(unknown[0], "no such chain_drive parameter")
    params = chain_params((case.driving_teeth, case.driven_teeth), dict(case.chain))
    try:
        vehicle = dataclasses.replace(VehicleParams(), **dict(case.vehicle))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"vehicle: {exc}") from None
    loop = ClosedLoop(engine_params(), vehicle, ChainModel(params), electronics=ElectronicsParams())
    samples = ride(loop, script, dt_s)
    figures = ride_figures(traces(samples), script)
    return {
        "time_to_100_kmh_s": figures.time_to_100_kmh_s,
        "time_to_200_kmh_s": figures.time_to_200_kmh_s,
        "top_speed_kmh": figures.top_speed_kmh,
        "chain_loss_J": figures.chain_loss_J,
        "peak_tight_tension_N": figures.peak_tight_tension_N,
        "articulation_load_N_rad": articulation_load_N_rad(samples, dt_s, (case.driving_teeth, case.driven_teeth)),
        "outside_envelope_s": dt_s * sum(s.drive.result.extrapolated for s in samples[1:]),
        "chain_parted": float(samples[-1].drive.broken),
    }


def grid(
    pairs: Sequence[tuple[int, int]],
    rides: Sequence[str],
    chain: Sequence[tuple[str, Sequence[float]]] = (),
    vehicle: Sequence[tuple[str, Sequence[float]]] = (),
) -> list[Case]:
    """Every combination, pairs outermost, then rides, then the values."""
    names = [n for n, _ in chain] + [n for n, _ in vehicle]
    values = [v for _, v in chain] + [v for _, v in vehicle]
    cases = []
    for (n1, n2), name, combo in itertools.product(pairs, rides, itertools.product(*values)):
        overrides = list(zip(names, combo, strict=True))
        cases.append(Case(n1, n2, name, tuple(overrides[: len(chain)]), tuple(overrides[len(chain) :])))
    return cases


# -- the command -----------------------------------------------------------------


def _teeth_range(text: str) -> list[int]:
    """``16`` or ``15-18``: the teeth counts."""
    first, sep, last = text.partition("-")
    try:
        low, high = int(first), int(last) if sep else int(first)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a tooth count or a range like 15-18") from None
    if not 1 <= low <= high <= 200:
        raise argparse.ArgumentTypeError(f"{text!r}: teeth from 1 to 200, the lower first")
    return list(range(low, high + 1))


def _pair(text: str) -> tuple[int, int]:
    n1, sep, n2 = text.partition("/")
    if not sep or not n1.isdigit() or not n2.isdigit():
        raise argparse.ArgumentTypeError(f"{text!r} is not a pair like 16/41")
    return int(n1), int(n2)


def _ride(text: str) -> str:
    if text in RIDES or text.endswith(".mcap"):
        return text
    raise argparse.ArgumentTypeError(f"{text!r} is neither a ride ({', '.join(RIDES)}) nor a bag (FILE.mcap)")


def _output(text: str) -> str:
    """An argparse type: a file to write in a folder that exists, known
    before the rides rather than after them."""
    folder = os.path.dirname(text) or "."
    if not text or text.endswith(os.sep) or os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a file name")
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
        raise argparse.ArgumentTypeError(f"cannot write into {folder!r}")
    return text


def _values(text: str) -> tuple[str, list[float]]:
    """``NAME=V1,V2,...``."""
    name, sep, rest = text.partition("=")
    if not sep or not name or not rest:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE[,VALUE...]")
    try:
        return name, [finite_float(v) for v in rest.split(",")]
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="motorcycle-sweep",
        description="Ride every sprocket pair x ride x parameter value in the one-process closed loop, on a Dask "
        "cluster, and rank the pairs.",
    )
    parser.add_argument("--pairs", nargs="+", type=_pair, metavar="N1/N2", help="sprocket pairs (default 16/41 17/41)")
    parser.add_argument("--driving", type=_teeth_range, metavar="N|N-M", help="driving teeth, with --driven: a grid")
    parser.add_argument("--driven", type=_teeth_range, metavar="N|N-M", help="driven teeth, with --driving")
    parser.add_argument(
        "--rides",
        nargs="+",
        type=_ride,
        default=["drag"],
        metavar="RIDE",
        help=f"rider scripts ({', '.join(RIDES)}; default drag) or bags whose /throttle and /clutch to ride by "
        "(FILE.mcap, at the same path on every worker)",
    )
    for option, metavar, what in (
        ("--chain", "NAME=V1,V2", "a chain_drive parameter's values (e.g. drive.cush_stiffness=3000,5000)"),
        ("--vehicle", "FIELD=V1,V2", "a vehicle parameter's values (e.g. mass_kg=255,275)"),
    ):
        parser.add_argument(
            option, action="append", type=_values, default=[], metavar=metavar, help=f"{what}; repeatable"
        )
    parser.add_argument(
        "--scheduler",
        type=scheduler_arg,
        default=DEFAULT_SCHEDULER,
        metavar="ADDR",
        help="a Dask scheduler (tcp://host:8786), 'local' (default: a LocalCluster here) or 'serial' (this process)",
    )
    parser.add_argument("--workers", type=positive_count, help="with 'local': worker processes (default: the cores)")
    parser.add_argument(
        "-o", "--output", type=_output, default="sweep.csv", metavar="OUT.csv", help="the cases (default sweep.csv)"
    )
    parser.add_argument("--plot", type=_output, metavar="OUT.png", help="the plot (default: OUT's name, .png)")
    parser.add_argument(
        "--rank-by",
        choices=[name for name, _ in FIGURES],
        default="time_to_100_kmh_s",
        help="the figure the table ranks by, lowest first (default time_to_100_kmh_s)",
    )
    parser.add_argument("--top", type=positive_count, default=20, help="rows of the ranked table (default 20)")
    return parser


def _cases(args: argparse.Namespace) -> list[Case]:
    if (args.driving is None) != (args.driven is None):
        raise UsageError("motorcycle-sweep: --driving and --driven go together")
    pairs = list(args.pairs or [])
    if args.driving is not None:
        pairs += [(n1, n2) for n1 in args.driving for n2 in args.driven]
    if not pairs:
        pairs = list(PAIRS)
    for name, _ in args.vehicle:
        if name not in {f.name for f in dataclasses.fields(VehicleParams)}:
            raise UsageError(f"motorcycle-sweep: --vehicle: no vehicle parameter {name!r}")
    for name, _ in args.chain:
        if name not in PARAMETER_SPECS:
            raise UsageError(f"motorcycle-sweep: --chain: no chain_drive parameter {name!r}")
    return grid(pairs, args.rides, args.chain, args.vehicle)


def write_csv(outcomes: list[Outcome[Case, dict[str, float]]], path: str) -> None:
    """One row a case, in the grid's order; a failed case's figures empty and its error said."""
    with output_file(path) as partial, open(partial, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["driving_teeth", "driven_teeth", "ride", "overrides", *(n for n, _ in FIGURES), "error"])
        for o in outcomes:
            c = o.case
            overrides = " ".join(f"{k}={v:g}" for k, v in (*c.chain, *c.vehicle))
            figures = [repr(o.result[n]) for n, _ in FIGURES] if o.result is not None else [""] * len(FIGURES)
            out.writerow([c.driving_teeth, c.driven_teeth, c.ride, overrides, *figures, o.error])


def ranked(outcomes: list[Outcome[Case, dict[str, float]]], key: str) -> list[Outcome[Case, dict[str, float]]]:
    """The cases with figures, lowest ``key`` first (nan last), the grid's order among equals."""
    done = [o for o in outcomes if o.result is not None]
    return sorted(done, key=lambda o: (math.isnan(o.result[key]), o.result[key]))  # type: ignore[index]


def plot(outcomes: list[Outcome[Case, dict[str, float]]], path: str) -> None:
    """Per ride, the 0-100 km/h time against the chain's loss, a point a case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [o for o in outcomes if o.result is not None]
    rides = sorted({o.case.ride for o in done})
    fig, axes = plt.subplots(1, max(1, len(rides)), figsize=(5.5 * max(1, len(rides)), 4.5), squeeze=False)
    for ax, name in zip(axes[0], rides, strict=False):
        these = [o for o in done if o.case.ride == name]
        x = [o.result["chain_loss_J"] / 1e3 for o in these]  # type: ignore[index]
        y = [o.result["time_to_100_kmh_s"] for o in these]  # type: ignore[index]
        ax.scatter(x, y, s=18)
        for o, xi, yi in zip(these, x, y, strict=True):
            ax.annotate(f"{o.case.driving_teeth}/{o.case.driven_teeth}", (xi, yi), fontsize=7)
        ax.set(title=f"ride: {name}", xlabel="chain loss, kJ", ylabel="0-100 km/h, s")
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    with output_file(path) as partial:
        fig.savefig(partial, format="png", dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    """The sweep's exit status; Ctrl-C or SIGTERM stops it, its workers
    with it, with one line and 130 (a second signal ends it at once)."""
    interrupt_on_signal(INTERRUPTED, "motorcycle-sweep: interrupted")
    try:
        return _main(argv)
    except KeyboardInterrupt:
        return INTERRUPTED


def _main(argv: Sequence[str] | None) -> int:
    def run() -> int:
        args = build_parser().parse_args(argv)
        cases = _cases(args)
        scheduler = args.scheduler
        where = "this process" if scheduler is None else scheduler
        print(f"motorcycle-sweep: {len(cases)} cases on {where}", file=sys.stderr, flush=True)
        outcomes = run_cases(ride_case, cases, scheduler, args.workers, Progress(len(cases), "motorcycle-sweep"))
        write_csv(outcomes, args.output)
        png = args.plot or str(Path(args.output).with_suffix(".png"))
        plot(outcomes, png)
        _print_table(outcomes, args.rank_by, args.top)
        failed = [o for o in outcomes if o.error]
        for o in failed:
            print(f"motorcycle-sweep: case {o.case.label}: {o.error}", file=sys.stderr)
        print(f"wrote {args.output} and {png}; {len(outcomes) - len(failed)} cases ridden, {len(failed)} failed")
        return 1 if failed else 0

    return exit_status("motorcycle-sweep", run, (BatchError, ParameterError))


def _print_table(outcomes: list[Outcome[Case, dict[str, float]]], key: str, top: int) -> None:
    columns = [
        ("time_to_100_kmh_s", "0-100 s", "{:.2f}"),
        ("time_to_200_kmh_s", "0-200 s", "{:.2f}"),
        ("top_speed_kmh", "km/h", "{:.1f}"),
        ("chain_loss_J", "loss kJ", "{:.1f}"),
        ("peak_tight_tension_N", "peak kN", "{:.2f}"),
        ("articulation_load_N_rad", "duty MN rad", "{:.2f}"),
        ("outside_envelope_s", "outside s", "{:.2f}"),
    ]
    scale = {"chain_loss_J": 1e-3, "peak_tight_tension_N": 1e-3, "articulation_load_N_rad": 1e-6}
    print(f"ranked by {key}, lowest first:")
    print(f"{'#':>3}  {'case':<28}" + "".join(f"{h:>12}" for _, h, _ in columns))
    for i, o in enumerate(ranked(outcomes, key)[:top], 1):
        r: dict[str, Any] = o.result  # type: ignore[assignment]
        cells = "".join(f"{f.format(r[n] * scale.get(n, 1.0)):>12}" for n, _, f in columns)
        print(f"{i:>3}  {o.case.label:<28}{cells}")


if __name__ == "__main__":
    sys.exit(main())
