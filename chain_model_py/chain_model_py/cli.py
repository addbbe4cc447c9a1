"""``chain-model``: evaluate the chain model from the command line.

Exit status: 0 on success, 2 for bad arguments or parameters or a file that
cannot be read or written (one line on standard error saying what is
wrong), 1 for other failures and for ``dynamics`` on a loop rate whose
step is unstable (one line saying the rate or stiffness that is stable).  Every file written appears whole or
not at all.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from . import design, dynamics, geometry, swingarm
from .cases import CASES, REFERENCES, Reference
from .cliargs import (
    MAX_GRID_POINTS,
    MAX_TEETH_EVALUATIONS,
    OneLineParser,
    UsageError,
    bounded_float,
    exit_status,
    finite_float,
    grid,
    links_type,
    pitch_type,
    points,
    ratio_range,
    teeth_driven,
    teeth_driving,
    teeth_range,
)
from .model import BACK_DRIVEN, ChainModel, ChainResult, tabulate_efficiency
from .outputs import output_file
from .parameters import ChainParams
from .paramfile import DEFAULTS_HEADER, ParameterFileError, load_params, parameter_file_text, unknown_parameter_warning
from .specs import DEFAULT_VALUES, PARAMETER_SPECS, ParameterError

DEFAULT_PARAMS = os.path.join("params", "chain_drive.yaml")
FIT_SAMPLE = os.path.join("params", "fit_sample.csv")
# Sane bounds for `dynamics`, to catch a slipped exponent: from a bare shaft
# (1e-6 kg*m^2) to a truck on a roller dyno; the rate is the node's rate_hz
# (default and range as in chain_drive's ros_params, which the core cannot import).
INERTIA_RANGE_KG_M2 = (1.0e-6, 1.0e5)
NODE_RATE_HZ, RATE_RANGE_HZ = 1000.0, (1.0, 10000.0)


def params_from_args(args: argparse.Namespace) -> ChainParams:
    """The model's parameters: ``--params`` FILE, else ``params/chain_drive.yaml``
    in the working directory when there is one, else the built-in defaults
    (the paper's constants); the sprocket options on top."""
    overrides: dict[str, Any] = {}
    for name in ("driving_teeth", "driven_teeth", "pitch"):
        value = getattr(args, name, None)
        if value is not None:
            overrides[name] = value
    path = args.params or (DEFAULT_PARAMS if os.path.exists(DEFAULT_PARAMS) else None)
    if path is None:
        return ChainParams.from_values(overrides, source="the built-in defaults")
    params = load_params(path, overrides=overrides)
    for name in params.ignored:
        # The node warns about the same names and starts; so does the CLI.
        print(f"chain-model: warning: {path}: {unknown_parameter_warning(name)}", file=sys.stderr)
    return params


def result_json(model: ChainModel, r: ChainResult) -> dict[str, Any]:
    """The documented JSON object of ``chain-model eval --json``."""
    return {
        "efficiency": r.efficiency,
        "tension_efficiency": r.tension_efficiency,
        "slack_tension_N": r.slack_tension_N,
        "tight_tension_N": r.tight_tension_N,
        "ideal_tension_N": r.ideal_tension_N,
        "wheel_torque_Nm": r.wheel_torque_Nm,
        "wheel_speed_rad_s": r.wheel_speed_rad_s,
        "driving_pitch_radius_m": model.driving_pitch_radius_m,
        "driven_pitch_radius_m": model.driven_pitch_radius_m,
        "loss_power_W": r.loss_power_W,
        "driving_loss_power_W": r.driving_loss_power_W,
        "driven_loss_power_W": r.driven_loss_power_W,
        "extrapolated": r.extrapolated,
        "notes": r.notes,
    }


def cmd_eval(args: argparse.Namespace) -> int:
    model = ChainModel(params_from_args(args))
    error = model.input_error(args.speed, args.torque)
    if error is not None:
        raise UsageError(f"chain-model eval: {error}")
    r = model.evaluate(args.speed, args.torque)
    if args.json:
        print(json.dumps(result_json(model, r), indent=2))
        return 0
    p = model.params
    rows = [
        (
            "sprockets",
            f"{p.driving_teeth}/{p.driven_teeth}" + (f" (set {p.sprocket_set})" if p.sprocket_set else ""),
        ),
        ("driving speed", f"{r.speed_rad_s:.3f} rad/s"),
        ("driving torque", f"{r.torque_Nm:.3f} N*m"),
        ("efficiency", f"{100 * r.efficiency:.3f} %"),
        ("tension efficiency", f"{r.tension_efficiency:.5f}"),
        ("slack-span tension", f"{r.slack_tension_N:.2f} N"),
        ("tight-span tension", f"{r.tight_tension_N:.2f} N"),
        ("ideal tension", f"{r.ideal_tension_N:.2f} N"),
        ("wheel torque", f"{r.wheel_torque_Nm:.3f} N*m"),
        ("wheel speed", f"{r.wheel_speed_rad_s:.3f} rad/s"),
        (
            "loss",
            f"{r.loss_power_W:.2f} W (driving {r.driving_loss_power_W:.2f} W, driven {r.driven_loss_power_W:.2f} W)",
        ),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    for note in r.notes:
        print(f"note: {note}")
    return 0


def cmd_geometry(args: argparse.Namespace) -> int:
    if args.swingarm is not None:
        return _swingarm_sweep(args)
    given = [option for option, name in SWINGARM_ONLY if getattr(args, name) is not None]
    if given:
        raise UsageError(f"chain-model geometry: {given[0]} needs --swingarm")
    n1, n2, p = args.driving_teeth, args.driven_teeth, args.pitch
    out: dict[str, Any] = {
        "driving_pitch_radius_m": geometry.pitch_radius_m(n1, p),
        "driven_pitch_radius_m": geometry.pitch_radius_m(n2, p),
        "final_drive_ratio": geometry.final_drive_ratio(n1, n2),
        "velocity_ratio": geometry.velocity_ratio(n1, n2),
        "driving_pitch_polygon_angle_rad": geometry.pitch_polygon_angle_rad(n1),
        "driven_pitch_polygon_angle_rad": geometry.pitch_polygon_angle_rad(n2),
        "driving_chordal_speed_variation": geometry.chordal_speed_variation(n1),
        "driven_chordal_speed_variation": geometry.chordal_speed_variation(n2),
    }
    if args.links is not None:
        try:
            out["center_distance_m"] = geometry.center_distance_m(args.links, n1, n2, p)
        except ValueError as exc:
            raise UsageError(f"chain-model geometry: {exc}") from None
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        width = max(len(k) for k in out)
        for key, value in out.items():
            print(f"{key:<{width}}  {value:.6g}")
    return 0


SWINGARM_ONLY = (
    ("--countershaft", "countershaft"),
    ("--angles", "angles"),
    ("--speed", "speed"),
    ("--torque", "torque"),
    ("--tight-tension", "tight_tension"),
    ("--slack-tension", "slack_tension"),
    ("--png", "png"),
    ("--csv", "csv"),
)
SWINGARM_ANGLES_DEG = "-20:20:41"
SWINGARM_SPEED_RAD_S, SWINGARM_TORQUE_NM = 300.0, 100.0  # docs/geometry.md's worked example
# A table is for reading and a plot for looking at: beyond this a sweep is a slipped exponent.
MAX_SWINGARM_POINTS = 10_000
SWINGARM_COLUMNS = (
    ("swingarm_angle_deg", "theta deg", 1.0, "8.2f"),
    ("center_distance_m", "C mm", 1000.0, "8.2f"),
    ("extra_length_m", "extra mm", 1000.0, "8.3f"),
    ("sag_m", "sag mm", 1000.0, "7.2f"),
    ("clearance_m", "clear mm", 1000.0, "8.2f"),
    ("force_x_N", "F_x N", 1.0, "8.1f"),
    ("force_z_N", "F_z N", 1.0, "8.1f"),
    ("force_line_angle_deg", "line deg", 1.0, "8.2f"),
    ("force_line_arm_m", "arm mm", 1000.0, "8.2f"),
    ("moment_about_pivot_Nm", "M_y N*m", 1.0, "8.2f"),
    ("axle_force_moment_about_pivot_Nm", "M_axle", 1.0, "8.2f"),
)


class SweepTensions(NamedTuple):
    """The tensions a sweep applies: on the upper and lower span, N, and
    where they come from.  Under engine braking the lower span is the
    tight one."""

    upper_N: float
    lower_N: float
    tight_N: float
    """T_t, N: the tension of the span that pulls."""
    slack_N: float
    """T_s, N."""
    braking: bool
    source: str


def _swingarm_tensions(args: argparse.Namespace, layout: swingarm.SwingarmLayout) -> SweepTensions:
    """The span tensions: the options (upper and lower span), or the paper's
    model with the built-in constants at the driving sprocket's speed and
    torque, which puts T_t on the lower span under engine braking (torque
    < 0) as the node does."""
    given = (args.tight_tension is not None, args.slack_tension is not None)
    if any(given):
        if not all(given):
            raise UsageError("chain-model geometry: give both --tight-tension and --slack-tension, or neither")
        if args.speed is not None or args.torque is not None:
            raise UsageError(
                "chain-model geometry: --speed/--torque and --tight-tension/--slack-tension exclude each other"
            )
        if args.tight_tension + args.slack_tension <= 0.0:
            raise UsageError("chain-model geometry: the span tensions must not both be zero (no force, no line)")
        tight, slack = args.tight_tension, args.slack_tension
        return SweepTensions(tight, slack, tight, slack, False, "given")
    speed = SWINGARM_SPEED_RAD_S if args.speed is None else args.speed
    torque = SWINGARM_TORQUE_NM if args.torque is None else args.torque
    params = ChainParams.from_values(
        {
            "sprocket_set": "",
            "driving_teeth": layout.driving_teeth,
            "driven_teeth": layout.driven_teeth,
            "chain_links": layout.links,
            "pitch": layout.pitch_m,
        },
        source="the built-in defaults",
    )
    model = ChainModel(params)
    error = model.input_error(speed, torque)
    if error is not None:
        raise UsageError(f"chain-model geometry: {error}")
    r = model.evaluate(speed, torque)
    braking = r.torque_Nm < 0.0
    upper, lower = r.span_tensions
    # A negative torque loads the lower span whichever way the chain runs; it
    # is engine braking only when the wheel drives (reversing, the engine drives).
    why = "engine braking" if r.flags & BACK_DRIVEN else "torque reversed"
    source = f"the paper's model at {speed:g} rad/s, {torque:g} N*m" + (
        f" ({why}: the lower span is the tight one)" if braking else ""
    )
    return SweepTensions(upper, lower, r.tight_tension_N, r.slack_tension_N, braking, source)


def _swingarm_sweep(args: argparse.Namespace) -> int:
    """Centre distance, slack, clearance and the chain force against the
    swingarm angle: the chain-growth plot.  Angles where the chain is
    over-taut are marked and get no slack or force (a chain that does not
    reach has no sag, and its tension is not the model's)."""
    layout, angles_deg = _sweep_layout(args)
    try:
        tensions = _swingarm_tensions(args, layout)
        columns, over = _sweep_columns(layout, angles_deg, tensions)
    except ValueError as exc:
        raise UsageError(f"chain-model geometry: {exc}") from None
    summary = _sweep_summary(layout, tensions, over)
    _write_sweep(args, layout, columns, summary, tensions)
    if args.json:
        finite = {k: [float(x) if math.isfinite(x) else None for x in v] for k, v in columns.items()}
        finite["over_taut"] = [bool(x) for x in over]
        print(json.dumps({**summary, **finite}, indent=2))
        return 0
    _print_sweep(args, layout, columns, over, tensions)
    return 0


def _sweep_layout(args: argparse.Namespace) -> tuple[swingarm.SwingarmLayout, npt.NDArray[np.float64]]:
    """The swingarm's layout and the angles to sweep, degrees, from the options."""
    if args.links is None or args.countershaft is None:
        raise UsageError("chain-model geometry: --swingarm needs --links and --countershaft X,Z")
    angles_deg = np.array(args.angles if args.angles is not None else grid(SWINGARM_ANGLES_DEG))
    if angles_deg.size > MAX_SWINGARM_POINTS:
        raise UsageError(f"chain-model geometry: {angles_deg.size} swingarm angles; at most {MAX_SWINGARM_POINTS}")
    limit_deg = math.degrees(swingarm.MAX_SWINGARM_ANGLE_RAD)
    if np.any(np.abs(angles_deg) > limit_deg):
        raise UsageError(
            f"chain-model geometry: swingarm angles must be within +-{limit_deg:g} deg (the axle behind the pivot)"
        )
    try:
        layout = swingarm.SwingarmLayout(
            args.countershaft[0],
            args.countershaft[1],
            args.swingarm,
            args.driving_teeth,
            args.driven_teeth,
            args.links,
            args.pitch,
        )
    except ValueError as exc:
        raise UsageError(f"chain-model geometry: {exc}") from None
    return layout, angles_deg


def _sweep_columns(
    layout: swingarm.SwingarmLayout, angles_deg: npt.NDArray[np.float64], tensions: SweepTensions
) -> tuple[dict[str, npt.NDArray[np.float64]], npt.NDArray[np.bool_]]:
    """The sweep's columns by name, SI units, and where the chain is
    over-taut (NaN in the slack and force columns there).  Raises
    ValueError for a layout the geometry refuses."""
    theta = np.radians(angles_deg)
    over = swingarm.over_taut(layout, theta)
    if np.all(over):
        band = swingarm.over_taut_angles_rad(layout)
        assert band is not None  # over-taut somewhere means a band
        raise UsageError(
            f"chain-model geometry: the chain of {layout.links} links is over-taut (too short to reach) at every "
            f"angle swept; it is over-taut from {math.degrees(band[0]):.2f} to {math.degrees(band[1]):.2f} deg: "
            "sweep other angles, or give more --links"
        )
    g = swingarm.swingarm_geometry(layout, theta[~over], tensions.upper_N, tensions.lower_N)

    def swept(values: Any) -> npt.NDArray[np.float64]:
        """Values of the angles where the chain reaches, NaN where it is over-taut."""
        full = np.full(angles_deg.shape, np.nan)
        full[~over] = np.asarray(values)
        return full

    axle_x, axle_z = swingarm.rear_axle_position_m(layout.swingarm_length_m, theta)
    center = np.asarray(swingarm.swingarm_center_distance_m(layout, theta))
    force_x, force_z = swept(g.force_x_N), swept(g.force_z_N)
    moment = swept(g.moment_about_pivot_Nm)
    columns = {
        "swingarm_angle_deg": angles_deg,
        "axle_x_m": np.asarray(axle_x),
        "axle_z_m": np.asarray(axle_z),
        "center_distance_m": center,
        "extra_length_m": np.asarray(swingarm.chain_extra_length_m(layout, center)),
        "sag_m": swept(g.sag_m),
        "clearance_m": swept(g.clearance_m),
        "force_x_N": force_x,
        "force_z_N": force_z,
        "force_line_angle_deg": np.degrees(np.arctan2(force_z, force_x)),
        # Signed distance of the resultant's line of action from the pivot: M_y = arm * |F|.
        "force_line_arm_m": moment / np.hypot(force_x, force_z),
        "moment_about_pivot_Nm": moment,
        "axle_force_moment_about_pivot_Nm": swept(g.axle_force_moment_about_pivot_Nm),
        "over_taut": over.astype(np.float64),
    }
    return columns, over


def _sweep_summary(
    layout: swingarm.SwingarmLayout, tensions: SweepTensions, over: npt.NDArray[np.bool_]
) -> dict[str, Any]:
    """What holds for the whole sweep: the tensions, the taut and largest
    centre distances, the over-taut band, degrees."""
    band = swingarm.over_taut_angles_rad(layout)
    return {
        "tight_tension_N": tensions.tight_N,
        "slack_tension_N": tensions.slack_N,
        "upper_tension_N": tensions.upper_N,
        "lower_tension_N": tensions.lower_N,
        "tensions_from": tensions.source,
        "taut_center_distance_m": geometry.center_distance_m(
            layout.links, layout.driving_teeth, layout.driven_teeth, layout.pitch_m
        ),
        "max_center_distance_m": swingarm.max_center_distance_m(layout),
        "max_center_distance_angle_deg": math.degrees(swingarm.max_center_distance_angle_rad(layout)),
        "over_taut_angles_deg": None if band is None else [math.degrees(a) for a in band],
        "over_taut_count": int(np.count_nonzero(over)),
    }


def _write_sweep(
    args: argparse.Namespace,
    layout: swingarm.SwingarmLayout,
    columns: dict[str, npt.NDArray[np.float64]],
    summary: dict[str, Any],
    tensions: SweepTensions,
) -> None:
    """The --csv and --png files, each whole or not at all."""
    if args.csv:
        with output_file(args.csv) as path, open(path, "w", encoding="utf-8") as f:
            f.write(f"# written by: chain-model {' '.join(args.argv)}\n")
            f.write("# over_taut 1: the chain is too short to reach there; its slack and force columns are nan\n")
            f.write(",".join(columns) + "\n")
            for i in range(columns["swingarm_angle_deg"].size):
                f.write(",".join(f"{float(v[i]):.9g}" for v in columns.values()) + "\n")
    if args.png:
        from .plots import swingarm_figure, written_png

        title = (
            f"{layout.driving_teeth}/{layout.driven_teeth}, {layout.links} links; "
            f"T_t {tensions.tight_N:.0f} N, T_s {tensions.slack_N:.0f} N"
        )
        with output_file(args.png) as path:
            written_png(swingarm_figure(columns, summary, title), path)


def _print_sweep(
    args: argparse.Namespace,
    layout: swingarm.SwingarmLayout,
    columns: dict[str, npt.NDArray[np.float64]],
    over: npt.NDArray[np.bool_],
    tensions: SweepTensions,
) -> None:
    """The sweep as a table, under the drive, its tensions and its tightest point."""
    print(
        f"{layout.driving_teeth}/{layout.driven_teeth} sprockets, {layout.links} links of "
        f"{layout.pitch_m * 1000:g} mm; countershaft ({layout.countershaft_x_m:g}, {layout.countershaft_z_m:g}) m "
        f"from the pivot, swingarm {layout.swingarm_length_m:g} m"
    )
    tight, slack = ("lower", "upper") if tensions.braking else ("upper", "lower")
    print(
        f"span tensions: T_t {tensions.tight_N:.2f} N ({tight}), T_s {tensions.slack_N:.2f} N ({slack}), "
        f"from {tensions.source}"
    )
    tightest = swingarm.max_center_distance_angle_rad(layout)
    taut_c = geometry.center_distance_m(layout.links, layout.driving_teeth, layout.driven_teeth, layout.pitch_m)
    band = swingarm.over_taut_angles_rad(layout)
    print(_tightest_point_line(layout, tightest, swingarm.max_center_distance_m(layout), taut_c, band))
    print("  ".join(f"{label:>{int(fmt.split('.')[0])}}" for _, label, _, fmt in SWINGARM_COLUMNS))
    for i in range(over.size):
        row = "  ".join(
            f"{value * scale:{fmt}}"
            if math.isfinite(value := float(columns[key][i]))
            else f"{'-':>{fmt.split('.')[0]}}"
            for key, _, scale, fmt in SWINGARM_COLUMNS
        )
        print(row + ("  over-taut" if over[i] else ""))
    if np.any(over):
        print(f"over-taut: {np.count_nonzero(over)} of {over.size} angles (no slack, no force there)")
    for path in (args.csv, args.png):
        if path:
            print(f"wrote {path}")


def _tightest_point_line(
    layout: swingarm.SwingarmLayout,
    tightest_rad: float,
    max_center_m: float,
    taut_center_m: float,
    band: tuple[float, float] | None,
) -> str:
    """Where the chain is tightest, and whether it is ever taut there."""
    where = f"swingarm angle {math.degrees(tightest_rad):.2f} deg, centre distance {max_center_m * 1000:.2f} mm"
    if band is None:
        spare = float(swingarm.chain_extra_length_m(layout, max_center_m))
        return (
            f"tightest point: {where}; a taut chain needs {taut_center_m * 1000:.2f} mm, so the chain is slack at "
            f"every angle ({spare * 1000:.3f} mm of chain to spare at the tightest point)"
        )
    return (
        f"taut point: {where}; a taut chain needs {taut_center_m * 1000:.2f} mm, so the chain is over-taut from "
        f"{math.degrees(band[0]):.2f} to {math.degrees(band[1]):.2f} deg"
    )


def cmd_cases(args: argparse.Namespace) -> int:
    """The paper's validation cases and the operating points a simulator
    meets outside the fitted envelope, in one table; under each case that
    has published values, those values and the computed minus them."""
    base = params_from_args(args)
    print(
        f"{'case':<24} {'set':>6} {'w_p':>7} {'C_p':>7} {'eta %':>7} {'eta_T':>8} {'T_s N':>8} {'T_t N':>8} "
        f"{'C_c N*m':>8} {'loss W':>8}  flags"
    )
    for title, name, speed, torque in CASES:
        model = ChainModel(base.with_values({"sprocket_set": name}))
        r = model.evaluate(speed, torque)
        flag = ("extrapolated" if r.extrapolated else "") + (" limited" if r.limited else "")
        print(
            f"{title:<24} {name:>6} {speed:7.1f} {torque:7.1f} {100 * r.efficiency:7.3f} {r.tension_efficiency:8.5f} "
            f"{r.slack_tension_N:8.2f} {r.tight_tension_N:8.2f} {r.wheel_torque_Nm:8.2f} {r.loss_power_W:8.1f}  "
            f"{flag.strip() or 'in envelope'}"
        )
        computed = (100 * r.efficiency, r.tension_efficiency, r.slack_tension_N, r.tight_tension_N)
        for ref in REFERENCES.get((name, speed, torque), ()):
            print(f"  {ref.source:<45} " + _against(ref, computed))
    print("under a case: its published values, and the computed minus them")
    return 0


def _against(ref: Reference, computed: tuple[float, float, float, float]) -> str:
    """The reference's values under the table's columns, then computed - published."""
    published, differences = [], []
    for value, mine, fmt, width in zip(
        (ref.efficiency_percent, ref.tension_efficiency, ref.slack_tension_N, ref.tight_tension_N),
        computed,
        (".3f", ".5f", ".2f", ".2f"),
        (7, 8, 8, 8),
        strict=True,
    ):
        published.append(f"{'-':>{width}}" if value is None else f"{value:{width}{fmt}}")
        differences.append(f"{'-':>{width}}" if value is None else f"{mine - value:+{width}{fmt}}")
    return " ".join(published) + "  difference " + " ".join(differences)


def cmd_map(args: argparse.Namespace) -> int:
    """Write a design map: efficiency over speed x torque (Fig. 8), against
    teeth (Fig. 9) or slack tension against speed (Fig. 16, 19)."""
    if not (args.csv or args.png):
        raise UsageError("chain-model map: give --csv FILE, --png FILE or both")
    driving = range(args.driving_range[0], args.driving_range[1] + 1)
    driven = range(args.driven_range[0], args.driven_range[1] + 1)
    _check_map_size(args, len(driving), len(driven))
    params = params_from_args(args)
    if args.kind == "efficiency":
        _efficiency_map(args, ChainModel(params))
    elif args.kind == "teeth":
        _teeth_map(args, params, driving, driven)
    else:
        _slack_map(args, params, driving)
    for path in (args.csv, args.png):
        if path:
            print(f"wrote {path}")
    return 0


def _check_map_size(args: argparse.Namespace, driving: int, driven: int) -> None:
    """Refuse up front a map that would not fit in memory or time."""
    points = len(args.speeds) * len(args.torques)
    if args.kind == "efficiency" and points > MAX_GRID_POINTS:
        raise UsageError(
            f"chain-model map: {len(args.speeds)} speeds x {len(args.torques)} torques is {points} points; "
            f"at most {MAX_GRID_POINTS}"
        )
    if args.kind == "teeth" and points * (driving + driven) > MAX_TEETH_EVALUATIONS:
        raise UsageError(
            f"chain-model map --kind teeth: {points} speed-torque points x {driving + driven} sprockets "
            f"is more than {MAX_TEETH_EVALUATIONS}"
        )
    if args.kind == "slack" and len(args.speeds) * driving > MAX_GRID_POINTS:
        raise UsageError(
            f"chain-model map --kind slack: {len(args.speeds)} speeds x {driving} sprockets is more than "
            f"{MAX_GRID_POINTS} points"
        )


def _efficiency_map(args: argparse.Namespace, model: ChainModel) -> None:
    p = model.params
    if len(args.speeds) == 1 or len(args.torques) == 1:
        _efficiency_line(args, model)
        return
    table = tabulate_efficiency(model, args.speeds, args.torques)
    if args.csv:
        comment = (
            f"efficiency map of the {p.driving_teeth}/{p.driven_teeth} pair (fraction), rows: speed rad/s, "
            f"columns: torque N*m\nwritten by: chain-model {' '.join(args.argv)}"
        )
        with output_file(args.csv) as path:
            table.to_csv(path, comment)
    if args.png:
        from .plots import efficiency_map_figure, written_png

        with output_file(args.png) as path:
            figure = efficiency_map_figure(
                np.array(args.speeds),
                np.array(args.torques),
                np.array(table.efficiency),
                f"efficiency, {p.driving_teeth}/{p.driven_teeth} sprockets (eq. 8)",
                p.envelope,
            )
            written_png(figure, path)


def _efficiency_line(args: argparse.Namespace, model: ChainModel) -> None:
    """The efficiency against speed at one torque, or against torque at one
    speed: a map with one row or column is a line."""
    p, envelope = model.params, model.params.envelope
    speeds, torques = np.array(args.speeds), np.array(args.torques)
    w, c = np.meshgrid(speeds, torques, indexing="ij")
    eta = model.fitted_efficiency_array(w.ravel(), c.ravel())
    if args.csv:
        with output_file(args.csv) as path, open(path, "w", encoding="utf-8") as f:
            f.write(
                f"# efficiency of the {p.driving_teeth}/{p.driven_teeth} pair (fraction) along a line: one speed or "
                "torque (a map the model reads needs two of each)\n"
                f"# written by: chain-model {' '.join(args.argv)}\nspeed_rad_s,torque_Nm,efficiency\n"
            )
            f.writelines(f"{a:g},{b:g},{e:.9f}\n" for a, b, e in zip(w.ravel(), c.ravel(), eta, strict=True))
    if args.png:
        from .plots import efficiency_line_figure, written_png

        pair = f"{p.driving_teeth}/{p.driven_teeth} sprockets"
        if len(torques) == 1:
            figure = efficiency_line_figure(
                speeds,
                eta,
                "driving-sprocket speed, rad/s",
                (0.0, envelope.speed_max),
                f"efficiency at {torques[0]:g} N·m, {pair} (eq. 8)",
            )
        else:
            figure = efficiency_line_figure(
                torques,
                eta,
                "driving-sprocket torque, N·m",
                (envelope.torque_min, max(float(torques[-1]), envelope.torque_min)),
                f"efficiency at {speeds[0]:g} rad/s, {pair} (eq. 8)",
            )
        with output_file(args.png) as path:
            written_png(figure, path)


def _teeth_map(args: argparse.Namespace, params: ChainParams, driving: range, driven: range) -> None:
    pairs = [(w, c) for w in args.speeds for c in args.torques]
    by_n1, by_n2 = design.efficiency_against_teeth(params, pairs, driving, driven)
    if args.csv:
        with output_file(args.csv) as path, open(path, "w", encoding="utf-8") as f:
            f.write(
                f"# axis driving: N1 varied, N2 held at {params.reference_driven_teeth}; "
                f"axis driven: N2 varied, N1 held at {params.reference_driving_teeth}\n"
                "speed_rad_s,torque_Nm,axis,teeth,efficiency\n"
            )
            for (w, c), r1, r2 in zip(pairs, by_n1, by_n2, strict=True):
                f.writelines(f"{w:g},{c:g},driving,{n},{e:.9f}\n" for n, e in zip(driving, r1, strict=True))
                f.writelines(f"{w:g},{c:g},driven,{n},{e:.9f}\n" for n, e in zip(driven, r2, strict=True))
    if args.png:
        from .plots import teeth_figure, written_png

        labels = [f"{w:g} rad/s, {c:g} N*m" for w, c in pairs]
        held = (params.reference_driving_teeth, params.reference_driven_teeth)
        with output_file(args.png) as path:
            written_png(
                teeth_figure(list(driving), list(driven), by_n1, by_n2, labels, held, params.envelope),
                path,
            )


def _slack_map(args: argparse.Namespace, params: ChainParams, driving: range) -> None:
    torque = args.torques[0]
    slack = design.slack_against_speed(params, np.array(args.speeds), driving, torque)
    if args.csv:
        with output_file(args.csv) as path, open(path, "w", encoding="utf-8") as f:
            f.write(f"# slack-span tension, N, at {torque:g} N*m (eq. 12), N2 = {params.reference_driven_teeth}\n")
            f.write("speed_rad_s," + ",".join(f"N1={n}" for n in driving) + "\n")
            for i, w in enumerate(args.speeds):
                f.write(f"{w:g}," + ",".join(f"{slack[j, i]:.6f}" for j in range(len(driving))) + "\n")
    if args.png:
        from .plots import slack_figure, written_png

        with output_file(args.png) as path:
            written_png(slack_figure(np.array(args.speeds), list(driving), slack, torque, params.envelope), path)


def cmd_fit(args: argparse.Namespace) -> int:
    """Fit the constants to data and write a parameter file."""
    from . import calibration

    base = params_from_args(args)
    data = calibration.read_data(args.data)
    if args.few_tests:
        if not base.model.efficiency_map_file:
            raise UsageError("chain-model fit --few-tests: the parameter file must name model.efficiency_map_file")
        reference = design.pair_model(
            base.with_values({"model.efficiency_source": "map"}),
            base.reference_driving_teeth,
            base.reference_driven_teeth,
        )
        map_efficiency = reference.fitted_efficiency_array(data.speed, data.torque)
        result = calibration.fit_teeth_coefficients(data, base, map_efficiency)
    else:
        result = calibration.fit(data, base, reduced=args.reduced)
    text = parameter_file_text(result.values, f"fitted by: chain-model {' '.join(args.argv)}")
    with output_file(args.output) as path:
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        load_params(path)  # the file must load as it is written
    for line in result.report:
        print(line)
    notes = calibration.determination_notes(result, data)
    for name, value in result.values.items():
        error = result.standard_errors.get(name)
        mark = "  UNDETERMINED" if name in notes and name not in result.kept else ""
        print(f"  {name} = {value!r}" + (f"  (± {error:.3g})" if error is not None else "") + mark)
    for note in notes.values():
        print(f"note: {note}")
    print(f"wrote {args.output} (every other parameter keeps its default)")
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    """The built-in defaults as a commented parameter file: the one home of
    the paper's constants is the spec table, and params/chain_drive.yaml is
    this command's output."""
    text = parameter_file_text(DEFAULT_VALUES, DEFAULTS_HEADER)
    if args.output is None:
        sys.stdout.write(text)
        return 0
    with output_file(args.output) as path, open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return 0


def cmd_select(args: argparse.Namespace) -> int:
    """Rank sprocket pairs by the energy they lose over a duty cycle."""
    base = params_from_args(args)
    if args.duty.endswith(".mcap"):
        # Bags are the ROS package's: the core reads none (the dependency runs one way).
        raise UsageError(
            f"chain-model select: {args.duty} is a bag; write its duty cycle first with "
            f"`chain-bag duty {args.duty} -o duty.csv`"
        )
    e = base.envelope
    fitted = f"{e.driving_teeth_min}..{e.driving_teeth_max} x {e.driven_teeth_min}..{e.driven_teeth_max}"
    driving = (e.driving_teeth_min, e.driving_teeth_max) if args.driving is None else args.driving
    driven = (e.driven_teeth_min, e.driven_teeth_max) if args.driven is None else args.driven
    duty = design.read_duty_csv(args.duty)
    results = design.select_pairs(base, duty, args.final_drive_ratio, driving, driven)
    if args.fitted_only:
        results = [r for r in results if r.in_envelope]
        if not results:
            raise UsageError(
                f"chain-model select: no pair with final-drive ratio in {args.final_drive_ratio[0]:g}.."
                f"{args.final_drive_ratio[1]:g} lies in the fitted range ({fitted} teeth); "
                "drop --fitted-only to rank extrapolated pairs"
            )
    if args.json:
        print(json.dumps([r.__dict__ for r in results], indent=2))
        return 0
    print(
        f"duty: {args.duty}, {duty.time_s[-1] - duty.time_s[0]:.1f} s; final-drive ratio N2/N1; teeth "
        f"{driving[0]}..{driving[1]} x {driven[0]}..{driven[1]}; fitted range {fitted}"
    )
    print(
        f"{'pair':>7} {'ratio':>7} {'mean eff %':>10} {'lost kJ':>9} {'peak T_t N':>10} {'sprockets':>12} "
        f"{'outside s':>9}"
    )
    for r in results:
        print(
            f"{r.driving_teeth:>3}/{r.driven_teeth:<3} {r.final_drive_ratio:7.3f} {100 * r.mean_efficiency:10.3f} "
            f"{r.energy_lost_J / 1e3:9.3f} {r.peak_tight_tension_N:10.1f} "
            f"{'fitted' if r.in_envelope else 'EXTRAPOLATED':>12} {r.outside_time_s:9.2f}"
        )
    if any(not r.in_envelope for r in results):
        print(
            "EXTRAPOLATED: teeth outside the fitted range, where eq. 8 is not backed by data (--fitted-only drops them)"
        )
    return 0


def cmd_dynamics(args: argparse.Namespace) -> int:
    """The drive's linearised dynamics between two inertias, for sizing a
    coupling (chain_model_py.dynamics)."""
    params = params_from_args(args)
    d = dynamics.drive_dynamics(params, args.engine_inertia, args.vehicle_inertia, args.rate_hz)
    if args.json:
        print(json.dumps(dataclasses.asdict(d), indent=2))
        return _step_verdict(params, d, args.rate_hz)
    rows = _dynamics_rows(params, d, args.rate_hz)
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    return _step_verdict(params, d, args.rate_hz)


def _dynamics_rows(params: ChainParams, d: dynamics.DriveDynamics, rate_hz: float) -> list[tuple[str, str]]:
    """`chain-model dynamics`' table, (label, value) by row."""
    lash_mm = 1e3 * params.lash_m
    rows: list[tuple[str, str]] = [
        (
            "sprockets",
            f"{d.driving_teeth}/{d.driven_teeth}" + (f" (set {params.sprocket_set})" if params.sprocket_set else ""),
        ),
        (
            "kinematic radii",
            f"r_p {1e3 * d.driving_kinematic_radius_m:.3f} mm, r_c {1e3 * d.driven_kinematic_radius_m:.3f} mm",
        ),
        (
            "engine inertia",
            f"{d.engine_inertia_kg_m2:.4g} kg*m^2 at the driving sprocket, "
            f"{d.engine_inertia_at_hub_kg_m2:.4g} kg*m^2 at the hub",
        ),
        (
            "vehicle inertia",
            f"{d.vehicle_inertia_kg_m2:.4g} kg*m^2 at the hub (J_eq {d.equivalent_inertia_kg_m2:.4g} kg*m^2)",
        ),
        (
            "chain at the hub",
            f"k r_c^2 {d.chain_stiffness_at_hub_Nm_per_rad:.4g} N*m/rad, "
            f"c r_c^2 {d.chain_damping_at_hub_Nms_per_rad:.4g} N*m*s/rad",
        ),
        ("two-inertia mode", _mode(d.natural_frequency_rad_s, d.natural_frequency_Hz, d.damping_ratio)),
    ]
    rows += _cush_rows(d.cush)
    rows += [
        (
            "lash",
            f"{lash_mm:.4g} mm: {d.driving_lash_angle_rad:.4g} rad ({math.degrees(d.driving_lash_angle_rad):.4g} deg) "
            f"at the driving sprocket, {d.driven_lash_angle_rad:.4g} rad "
            f"({math.degrees(d.driven_lash_angle_rad):.4g} deg) at the driven",
        ),
        (
            "largest stable step",
            f"{1e3 * d.max_stable_step_s:.4g} ms for an explicit loop (set by: {d.step_limit_mode})",
        ),
        (
            "node tick",
            f"{1e3 * d.tick_s:.4g} ms at {rate_hz:g} Hz: "
            + ("stable" if d.tick_is_stable else "UNSTABLE, beyond the largest stable step")
            + f", {d.steps_per_period:.3g} steps a period of the two-inertia mode",
        ),
    ]
    return rows


def _cush_rows(c: dynamics.CushMode | None) -> list[tuple[str, str]]:
    """The cush drive's rows of `chain-model dynamics`' table."""
    if c is None:
        return [("cush drive", "none (drive.cush_stiffness 0: the rear sprocket turns with the hub)")]
    return [
        (
            "cush drive",
            f"k_h {c.cush_stiffness_Nm_per_rad:.4g} N*m/rad, c_h {c.cush_damping_Nms_per_rad:.4g} N*m*s/rad",
        ),
        (
            "chain + cush in series",
            f"{c.series_stiffness_at_hub_Nm_per_rad:.4g} N*m/rad, {c.series_damping_at_hub_Nms_per_rad:.4g} N*m*s/rad",
        ),
        ("two-inertia mode, cush", _mode(c.natural_frequency_rad_s, c.natural_frequency_Hz, c.damping_ratio)),
        (
            "rear sprocket mode",
            _mode(c.sprocket_frequency_rad_s, c.sprocket_frequency_Hz, c.sprocket_damping_ratio)
            + f" (J_c {c.sprocket_inertia_kg_m2:.4g} kg*m^2)",
        ),
        ("coupled step", f"{c.substeps} implicit sub-steps a tick for the rear sprocket"),
    ]


def _step_verdict(params: ChainParams, d: dynamics.DriveDynamics, rate_Hz: float) -> int:
    """0 when the tick is stable; else one line on what would make it so, and 1."""
    if d.tick_is_stable:
        return 0
    fix = dynamics.step_fix(params, d)
    # Rounded outwards, so that the figure printed is itself a fix.
    rate = (
        _rounded(fix.min_stable_rate_Hz * (1.0 + 1e-9), math.ceil)
        if math.isfinite(fix.min_stable_rate_Hz)
        else math.inf
    )
    lowered = [
        f"{f.parameter} to below {_rounded(f.max_stable_stiffness, math.floor):.5g} {PARAMETER_SPECS[f.parameter].unit}"
        for f in fix.stiffness
        if f.max_stable_stiffness is not None
    ]
    too_damped = [
        f"{f.damping_parameter} {'is 0: an undamped mode is never stable' if f.undamped else 'alone is too much'}"
        for f in fix.stiffness
        if f.max_stable_stiffness is None
    ]
    settable = rate <= RATE_RANGE_HZ[1]
    faster = (
        f"raise rate_hz to at least {rate:.5g} Hz" if settable else f"no rate_hz up to {RATE_RANGE_HZ[1]:g} Hz will do"
    )
    if too_damped:
        stiffness = f" (at {rate_Hz:g} Hz no stiffness would do: {'; '.join(too_damped)})"
    else:
        stiffness = (", or lower " if settable else "; lower ") + " and ".join(lowered)
    print(
        f"chain-model dynamics: UNSTABLE: the {1e3 * d.tick_s:.4g} ms tick at {rate_Hz:g} Hz is beyond the largest "
        f"stable step, {1e3 * d.max_stable_step_s:.4g} ms (set by the {d.step_limit_mode} mode): {faster}{stiffness}",
        file=sys.stderr,
    )
    return 1


def _rounded(value: float, direction: Callable[[float], int]) -> float:
    """``value`` to five significant digits, rounded by ``direction``
    (math.ceil or math.floor)."""
    scale = 10.0 ** (4 - math.floor(math.log10(abs(value))))
    return direction(value * scale) / scale


def _mode(rad_s: float, hz: float, ratio: float) -> str:
    return f"{rad_s:.5g} rad/s, {hz:.4g} Hz, damping ratio {ratio:.3g}"


def _within_spec(name: str, value: float, text: str) -> float:
    spec = PARAMETER_SPECS[name]
    low = -math.inf if spec.low is None else spec.low
    high = math.inf if spec.high is None else spec.high
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"must be between {low:g} and {high:g} {spec.unit}, as {name} (got {text})")
    return value


def positive_length(text: str) -> float:
    """A swingarm length, m: positive, at most the node's largest swingarm.length
    (a shorter one than the node takes may still be drawn, down to the
    sprockets' overlap)."""
    value = finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be a positive length in m (got {text})")
    high = PARAMETER_SPECS["swingarm.length"].high or math.inf
    if value > high:
        raise argparse.ArgumentTypeError(f"must be at most {high:g} m, the largest swingarm.length (got {text})")
    return value


def tension_type(text: str) -> float:
    """A span tension, N: not negative, at most the largest rated load taken."""
    value = finite_float(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must not be negative: a chain cannot push (got {text})")
    high = PARAMETER_SPECS["drive.rated_tensile_load"].high or math.inf
    if value > high:
        raise argparse.ArgumentTypeError(
            f"must be at most {high:g} N, the largest drive.rated_tensile_load (got {text})"
        )
    return value


def point_xz(text: str) -> tuple[float, float]:
    """``X,Z``: the countershaft relative to the pivot, m, within the node's ranges."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Z")
    x, z = (finite_float(part) for part in parts)
    return _within_spec("swingarm.countershaft_x", x, text), _within_spec("swingarm.countershaft_z", z, text)


def cmd_fmu(args: argparse.Namespace) -> int:
    """The FMI 2.0 co-simulation FMU, its start values the parameter file's."""
    from .fmu_build import build_fmu  # pythonfmu only for this command

    params = params_from_args(args)
    if args.mode is not None:
        params = params.with_values({"drive.mode": args.mode})
    if not args.output.endswith(".fmu"):
        raise UsageError(f"chain-model fmu: -o {args.output}: an FMU's file name ends in .fmu")
    build_fmu(args.output, params)
    print(f"{args.output}: {params.drive.mode} chain drive FMU, sprocket set {params.sprocket_set or 'none'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="chain-model",
        description="Roller-chain final drive: the phenomenological efficiency and tension model, from the "
        "command line. Units: rad/s, N*m, N, W, m.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)

    def sprocket_options(p: argparse.ArgumentParser) -> None:
        """Overrides of the parameter file's sprockets and pitch."""
        p.add_argument("--driving-teeth", type=teeth_driving, metavar="N", help="driving sprocket teeth N1")
        p.add_argument("--driven-teeth", type=teeth_driven, metavar="N", help="driven sprocket teeth N2")
        p.add_argument("--pitch", type=pitch_type, metavar="M", help="chain pitch, m")

    def params_option(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--params",
            metavar="FILE",
            help=f"ROS 2 parameter file (default: {DEFAULT_PARAMS} here, else the built-in defaults)",
        )

    ev = sub.add_parser("eval", help="evaluate the model at one operating point")
    params_option(ev)
    sprocket_options(ev)
    ev.add_argument("--speed", type=finite_float, required=True, metavar="W", help="driving-sprocket speed, rad/s")
    ev.add_argument("--torque", type=finite_float, required=True, metavar="C", help="driving-sprocket torque, N*m")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.set_defaults(func=cmd_eval)

    geometry_help = (
        "pitch radii, final-drive ratio N2/N1 (and the paper's velocity ratio tau = N1/N2) and centre distance "
        "of a sprocket pair"
    )
    geo = sub.add_parser("geometry", help=geometry_help, description=geometry_help[0].upper() + geometry_help[1:] + ".")
    geo.add_argument("--driving-teeth", type=teeth_driving, required=True, metavar="N")
    geo.add_argument("--driven-teeth", type=teeth_driven, required=True, metavar="N")
    geo.add_argument("--links", type=links_type, metavar="L", help="chain links, for the centre distance")
    geo.add_argument(
        "--pitch",
        type=pitch_type,
        default=geometry.DEFAULT_PITCH_M,
        metavar="M",
        help="chain pitch, m (default 0.015875)",
    )
    geo.add_argument("--json", action="store_true", help="print one JSON object")
    sw = geo.add_argument_group(
        "swingarm sweep",
        "Frame x forward, z up, origin at the swingarm pivot; the rear axle at (-L cos(theta), L sin(theta)). "
        "Prints, and writes as CSV and PNG, centre distance, slack, clearance and the chain force's line and "
        "moment about the pivot against the swingarm angle.",
    )
    sw.add_argument(
        "--swingarm", type=positive_length, metavar="L", help="swingarm length, pivot to rear axle, m: sweep the angle"
    )
    sw.add_argument(
        "--countershaft",
        type=point_xz,
        metavar="X,Z",
        help="countershaft (driving sprocket) centre relative to the pivot, m, x forward and z up",
    )
    sw.add_argument(
        "--angles",
        type=grid,
        metavar="GRID",
        help="swingarm angles theta, DEGREES about +y, 0 = horizontal rearwards, positive raises the axle: "
        f"START:STOP:COUNT or A,B,C (default {SWINGARM_ANGLES_DEG})",
    )
    sw.add_argument(
        "--speed",
        type=finite_float,
        metavar="W",
        help=f"driving-sprocket speed, rad/s, for the paper's model's span tensions (default {SWINGARM_SPEED_RAD_S:g})",
    )
    sw.add_argument(
        "--torque",
        type=finite_float,
        metavar="C",
        help=f"driving-sprocket torque, N*m, < 0 for engine braking (then the lower span is the tight one; "
        f"default {SWINGARM_TORQUE_NM:g})",
    )
    sw.add_argument(
        "--tight-tension", type=tension_type, metavar="N", help="upper-span tension T_t, N, instead of the model"
    )
    sw.add_argument(
        "--slack-tension", type=tension_type, metavar="N", help="lower-span tension T_s, N, instead of the model"
    )
    sw.add_argument("--csv", metavar="FILE", help="the sweep's numbers, SI units as named in the header")
    sw.add_argument("--png", metavar="FILE", help="the figure")
    geo.set_defaults(func=cmd_geometry)

    cases = sub.add_parser("cases", help="the paper's validation cases and off-envelope operating points")
    params_option(cases)
    cases.set_defaults(func=cmd_cases)

    mp = sub.add_parser(
        "map",
        help="design maps: efficiency (Fig. 8), against teeth (Fig. 9), slack tension (Fig. 16, 19), as CSV and PNG",
    )
    params_option(mp)
    mp.add_argument(
        "--kind",
        choices=("efficiency", "teeth", "slack"),
        default="efficiency",
        help="efficiency over speed x torque (default), efficiency against teeth, or slack tension against speed",
    )
    sprocket_options(mp)
    mp.add_argument(
        "--speeds",
        type=points,
        default=grid("50:1000:20"),
        metavar="GRID",
        help="speeds, rad/s: START:STOP:COUNT, A,B,C or A (default 50:1000:20)",
    )
    mp.add_argument(
        "--torques",
        type=points,
        default=grid("20:200:10"),
        metavar="GRID",
        help="torques, N*m (default 20:200:10; slack: the first). One speed or one torque gives a line",
    )
    mp.add_argument(
        "--driving-range",
        type=teeth_range("driving_teeth"),
        default=(14, 20),
        metavar="A..B",
        help="driving teeth for --kind teeth and slack (default 14..20)",
    )
    mp.add_argument(
        "--driven-range",
        type=teeth_range("driven_teeth"),
        default=(36, 48),
        metavar="C..D",
        help="driven teeth for --kind teeth (default 36..48)",
    )
    mp.add_argument("--csv", metavar="FILE", help="the numbers (for efficiency: the map format the model reads)")
    mp.add_argument("--png", metavar="FILE", help="the figure")
    mp.set_defaults(func=cmd_map)

    ft = sub.add_parser(
        "fit",
        help="fit eq. 8, 11 and 12 to data and write a parameter file",
        description="Fit eq. 8, 11 and 12 to data and write a parameter file; constants the data do not "
        "determine are marked, with the data that would.",
        epilog=f"example: chain-model fit {FIT_SAMPLE} -o mine.yaml ({FIT_SAMPLE}: the paper's equations on "
        "its envelope plus stated noise, see its header)",
    )
    params_option(ft)
    ft.add_argument(
        "data",
        metavar="DATA.csv",
        help="columns speed_rad_s, torque_Nm, driving_teeth, driven_teeth, "
        "efficiency [, slack_tension_N, tight_tension_N]",
    )
    ft.add_argument("-o", "--output", required=True, metavar="FILE.yaml", help="parameter file to write")
    ft.add_argument("--reduced", action="store_true", help="fit the three-constant eq. 11 (k1 + k2 = 1)")
    ft.add_argument(
        "--few-tests", action="store_true", help="fit only a1 and a2 on top of the efficiency map named in --params"
    )
    ft.set_defaults(func=cmd_fit)

    sel = sub.add_parser("select", help="rank sprocket pairs by the energy lost over a duty cycle")
    params_option(sel)
    sel.add_argument(
        "--final-drive-ratio",
        type=ratio_range,
        required=True,
        metavar="LO..HI",
        help="final-drive ratio N2/N1, e.g. 2.3..2.6 (2.5 for 16/40)",
    )
    sel.add_argument(
        "--duty",
        required=True,
        metavar="FILE",
        help="CSV with time_s, speed_rad_s, torque_Nm (`chain-bag duty BAG -o FILE` writes one from a bag)",
    )
    sel.add_argument(
        "--driving",
        type=teeth_range("driving_teeth"),
        metavar="A..B",
        help="driving teeth to try (default: the fitted range, envelope.driving_teeth_min..max, 16..18)",
    )
    sel.add_argument(
        "--driven",
        type=teeth_range("driven_teeth"),
        metavar="C..D",
        help="driven teeth to try (default: the fitted range, envelope.driven_teeth_min..max, 38..45)",
    )
    sel.add_argument("--fitted-only", action="store_true", help="drop the pairs with teeth outside the fitted range")
    sel.add_argument("--json", action="store_true")
    sel.set_defaults(func=cmd_select)

    dyn = sub.add_parser(
        "dynamics",
        help="natural frequencies, damping ratios, lash angles and the explicit loop's step limit of the coupled "
        "drive between an engine and a vehicle inertia",
    )
    params_option(dyn)
    sprocket_options(dyn)
    inertia = bounded_float(*INERTIA_RANGE_KG_M2)
    low, high = INERTIA_RANGE_KG_M2
    dyn.add_argument(
        "--engine-inertia",
        type=inertia,
        required=True,
        metavar="J_E",
        help=f"engine-side inertia at the driving sprocket (countershaft), kg*m^2, {low:g} to {high:g}",
    )
    dyn.add_argument(
        "--vehicle-inertia",
        type=inertia,
        required=True,
        metavar="J_V",
        help=f"vehicle-side inertia at the rear hub (wheel + mass * rolling radius^2), kg*m^2, {low:g} to {high:g}",
    )
    dyn.add_argument(
        "--rate-hz",
        type=bounded_float(*RATE_RANGE_HZ),
        default=NODE_RATE_HZ,
        metavar="R",
        help=f"the loop's rate, for the step check (default {NODE_RATE_HZ:g}, the node's rate_hz)",
    )
    dyn.add_argument("--json", action="store_true", help="print one JSON object")
    dyn.set_defaults(func=cmd_dynamics)

    fmu_help = "write the chain drive as an FMI 2.0 co-simulation FMU (pythonfmu), for FMPy, Simulink, Dymola, ..."
    fmu = sub.add_parser("fmu", help=fmu_help, description=fmu_help[0].upper() + fmu_help[1:] + ".")
    fmu.add_argument("-o", "--output", metavar="FILE.fmu", required=True, help="the FMU to write")
    params_option(fmu)
    fmu.add_argument(
        "--mode",
        choices=("kinematic", "coupled"),
        help="drive.mode's start value (default: the parameter file's); a master may set it until initialisation",
    )
    fmu.set_defaults(func=cmd_fmu)

    prm = sub.add_parser("params", help="write the parameter file of the built-in defaults, with every description")
    prm.add_argument("-o", "--output", metavar="FILE.yaml", help="file to write (default: standard output)")
    prm.set_defaults(func=cmd_params)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    def run() -> int:
        args = build_parser().parse_args(argv)
        args.argv = list(sys.argv[1:] if argv is None else argv)
        return int(args.func(args))

    # ValueError: calibration.CalibrationError, data that cannot be fitted.
    return exit_status("chain-model", run, (ParameterError, ParameterFileError, design.DesignError, ValueError))


if __name__ == "__main__":
    sys.exit(main())
