"""The FMU's variables: one table of its inputs, outputs and parameters, with
FMI types, units, ranges and descriptions, read by the FMU (``fmu_slave``)
and by its model description.

The parameters are the spec table's (:mod:`.specs`), under the node's names,
tunable where the node lets them change at runtime and fixed (settable until
the end of initialisation) where it does not.  Two kinds of parameter have
no FMI form: the ``sprocket_sets.*`` lists, which FMI 2.0 cannot carry, are
taken from the parameter file the FMU is built with (``sprocket_set`` picks
one by name), and ``swingarm.angle``, the angle the node takes until an input
comes, is the start value of the input ``swingarm_angle``, which an FMU
always has.
"""

from __future__ import annotations

from dataclasses import dataclass

from .specs import PARAMETER_SPECS, ParameterValue, ParamSpec
from .swingarm import MAX_SWINGARM_ANGLE_RAD

FMI_TYPES = {"bool": "Boolean", "int": "Integer", "float": "Real", "str": "String"}
"""The spec kinds with an FMI 2.0 scalar type; the lists have none."""

ANGLE_PARAMETER = "swingarm.angle"


@dataclass(frozen=True)
class FmiVariable:
    """One FMI 2.0 scalar variable.  ``unit`` is an FMI unit name (Real
    only; :data:`UNITS` defines each); ``low``/``high`` its min and max."""

    name: str
    fmi_type: str
    causality: str
    """'parameter', 'input' or 'output'."""
    variability: str
    """'fixed', 'tunable', 'continuous' or 'discrete'."""
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    spec: ParamSpec | None = None
    """The parameter's spec (None for inputs and outputs)."""


def _unit(spec: ParamSpec) -> str:
    # FMI 2.0 gives units to Real variables only; the others' is in the description.
    return spec.unit if spec.kind == "float" else ""


def _parameter(spec: ParamSpec) -> FmiVariable:
    return FmiVariable(
        spec.name,
        FMI_TYPES[spec.kind],
        "parameter",
        "fixed" if spec.read_only else "tunable",
        spec.describe(),
        _unit(spec),
        spec.low,
        spec.high,
        spec,
    )


PARAMETERS: tuple[FmiVariable, ...] = tuple(
    _parameter(spec) for spec in PARAMETER_SPECS.values() if spec.kind in FMI_TYPES and spec.name != ANGLE_PARAMETER
)

_ANGLE = PARAMETER_SPECS[ANGLE_PARAMETER]

INPUTS: tuple[FmiVariable, ...] = (
    FmiVariable(
        "engine_speed",
        "Real",
        "input",
        "continuous",
        "Driving-sprocket (countershaft) speed, the node's engine/speed; both modes. Inputs beyond limits.max_speed "
        "are refused.",
        "rad/s",
    ),
    FmiVariable(
        "engine_torque",
        "Real",
        "input",
        "continuous",
        "Driving-sprocket torque, the node's engine/torque; kinematic mode (unused in coupled mode). Inputs beyond "
        "limits.max_torque are refused.",
        "N.m",
    ),
    FmiVariable(
        "hub_speed",
        "Real",
        "input",
        "continuous",
        "Rear hub speed, the node's hub/speed; coupled mode (unused in kinematic mode).",
        "rad/s",
    ),
    FmiVariable(
        "swingarm_angle",
        "Real",
        "input",
        "continuous",
        "Swingarm angle, the node's swingarm/angle, used with swingarm.enabled; its start value is the parameter "
        f"file's swingarm.angle. {_ANGLE.description}",
        "rad",
        -MAX_SWINGARM_ANGLE_RAD,
        MAX_SWINGARM_ANGLE_RAD,
    ),
)


def _output(name: str, unit: str, description: str, fmi_type: str = "Real") -> FmiVariable:
    return FmiVariable(name, fmi_type, "output", "continuous" if fmi_type == "Real" else "discrete", description, unit)


OUTPUTS: tuple[FmiVariable, ...] = (
    _output(
        "wheel_torque",
        "N.m",
        "Torque on the rear wheel, the node's wheel/torque: kinematic, eq. 4 with the chordal ripple when enabled; "
        "coupled, the hub torque of the compliant chain (and cush drive).",
    ),
    _output(
        "wheel_speed",
        "rad/s",
        "Rear wheel speed, the node's wheel/speed: kinematic, the engine speed over the ratio; coupled, the hub "
        "speed input.",
    ),
    _output(
        "load_torque",
        "N.m",
        "Torque the chain puts back on the driving sprocket, the node's engine/load_torque: coupled, the "
        "compliant chain's; kinematic, the driving torque itself (the static drive takes what it is given).",
    ),
    _output("tight_span_tension", "N", "Tight-span tension T_t (eq. 3), the node's chain/tight_span_tension."),
    _output("slack_span_tension", "N", "Slack-span tension T_s (eq. 12), the node's chain/slack_span_tension."),
    _output("efficiency", "1", "System efficiency eta (eq. 8), the node's chain/efficiency."),
    _output(
        "tension_efficiency", "1", "Chain tension efficiency eta_T (eq. 9-11), the node's chain/tension_efficiency."
    ),
    _output("loss_power", "W", "Power lost on both sprockets (eq. 5, 6), the node's chain/loss_power."),
    _output("driving_loss_power", "W", "Power lost on the driving sprocket (eq. 5)."),
    _output("driven_loss_power", "W", "Power lost on the driven sprocket (eq. 6)."),
    _output(
        "chain_stretch",
        "m",
        "Coupled mode: the chain's travel from the middle of its lash, the node's chain/stretch; 0 in kinematic mode.",
    ),
    _output(
        "chain_force",
        "N",
        "Coupled mode: the loaded span's spring and damper force, the node's chain/force; 0 in kinematic mode.",
    ),
    _output(
        "axle_force_x",
        "N",
        "The span forces' resultant on the rear axle, x (REP-103: forward), the node's chain/axle_wrench "
        "force.x; 0 while swingarm.enabled is false.",
    ),
    _output(
        "axle_force_z",
        "N",
        "The span forces' resultant on the rear axle, z (REP-103: up), the node's chain/axle_wrench force.z; 0 "
        "while swingarm.enabled is false.",
    ),
    _output(
        "pivot_moment",
        "N.m",
        "The span forces' moment about the swingarm pivot about +y, on their own lines, the node's "
        "chain/axle_wrench torque.y; 0 while swingarm.enabled is false.",
    ),
    _output(
        "center_distance",
        "m",
        "Sprocket centre distance, the node's chain/center_distance: the swingarm's at its angle, else the one "
        "chain_links gives.",
    ),
    _output(
        "over_rated",
        "",
        "The tight span is over drive.rated_tensile_load (in coupled mode an error in the node's diagnostics).",
        "Boolean",
    ),
    _output(
        "chain_broken",
        "",
        "Coupled mode: the chain broke (its tight span passed twice drive.rated_tensile_load) and carries "
        "nothing until a parameter change; the step it broke on returns fmi2Warning with the reason.",
        "Boolean",
    ),
    _output(
        "extrapolated",
        "",
        "The operating point is outside the fitted envelope (the node's diagnostics say why).",
        "Boolean",
    ),
)

VARIABLES: tuple[FmiVariable, ...] = (*PARAMETERS, *INPUTS, *OUTPUTS)

BY_NAME: dict[str, FmiVariable] = {v.name: v for v in VARIABLES}

UNITS: dict[str, dict[str, float]] = {
    # The SI base-unit exponents (and factor) of each unit a Real variable
    # carries; a unit of a fitted constant whose dimension depends on another
    # constant (eq. 8's m1, eq. 12's a, b, c) has none.
    "1": {},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "m": {"m": 1},
    "mm": {"m": 1, "factor": 1e-3},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "percent": {"factor": 0.01},
    "percent/rad": {"rad": -1, "factor": 0.01},
}

SPEC_UNITS = {"N*m": "N.m", "N*s/m": "N.s/m", "N*m/rad": "N.m/rad", "N*m*s/rad": "N.m.s/rad", "kg*m^2": "kg.m2"}
"""The spec table's unit names as FMI unit names (Modelica's spelling)."""


def fmi_unit(variable: FmiVariable) -> str:
    """The variable's unit as its model description names it ('' for none)."""
    return SPEC_UNITS.get(variable.unit, variable.unit)


def start_value(variable: FmiVariable, values: dict[str, ParameterValue]) -> ParameterValue:
    """The variable's start value in a parameter set's ``values``: a
    parameter's own, the swingarm angle input's ``swingarm.angle``, 0 else."""
    if variable.spec is not None:
        return values[variable.name]
    if variable.name == "swingarm_angle":
        return values[ANGLE_PARAMETER]
    return False if variable.fmi_type == "Boolean" else 0.0
