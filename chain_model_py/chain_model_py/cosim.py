"""The chain drive as a co-simulation slave: parameters and inputs set by a
master, steps of the master's length, the outputs after each step.

What the FMU (``fmu_slave``) wraps, with no FMI in it: the node's rules in
the node's order, on the same core.  The inputs are held over each step;
the swingarm's geometry follows the held angle once per step, before the
step; a parameter change is validated as a whole with the geometry at the
current angle and taken between steps, or refused with the model untouched.
Every method that can refuse returns the reason (None: taken), so that a
master gets a status and a message, never an exception.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, NamedTuple

from .coupled import CoupledDrive
from .fmi_variables import BY_NAME, OUTPUTS
from .model import ChainModel, ChainResult
from .parameters import ChainParams
from .simulator import ChainSimulator
from .specs import PARAMETER_SPECS, ParameterError, ParameterValue
from .swingarm import SwingarmPose, swingarm_angle_error, swingarm_pose

OUTPUT_NAMES = tuple(v.name for v in OUTPUTS)


class StepOutcome(NamedTuple):
    """What a step says: at most one of the three."""

    error: str | None = None
    """Refused as asked (before initialisation, a step not finite or negative): fmi2Error."""
    nothing: str | None = None
    """Nothing stepped: a held input that lowered limits refuse, as the node steps nothing then: fmi2Discard."""
    warning: str | None = None
    """Stepped, with news: the coupled chain broke on this step: fmi2Warning."""

    @property
    def refusal(self) -> str | None:
        return self.error or self.nothing


def _same(a: ParameterValue, b: ParameterValue) -> bool:
    """Equal and of one type (True is not 1, 16.0 is not 16)."""
    return a == b and type(a) is type(b)


def _input_error(model: ChainModel, name: str, value: float) -> str | None:
    """Why ``model`` refuses an input's value, or None: the limits a speed
    or torque, the layout an angle where the sprockets would overlap."""
    if not math.isfinite(value):
        return f"{value} is not finite"
    if name == "engine_torque":
        return model.torque_error(value)
    if name == "swingarm_angle":
        params = model.params
        return swingarm_angle_error(params.swingarm_layout(), value) if params.swingarm.enabled else None
    return model.speed_error(value)


class DriveCosim:
    """One instance of the drive.  Parameters take their start values from
    ``params``; ``drive.mode`` can be set until :meth:`initialize`, the
    others at any time."""

    def __init__(self, params: ChainParams) -> None:
        self.values: dict[str, ParameterValue] = dict(params.values)
        # Refusals name the parameter, not the file in the FMU the values came from.
        self._start = dataclasses.replace(params, source=None)
        self._changes: dict[str, ParameterValue] = {}
        """The values set before initialisation, taken together by it under
        the sprocket-set rule (a set named with its teeth, or teeth that leave it)."""
        self.inputs = {"engine_speed": 0.0, "engine_torque": 0.0, "hub_speed": 0.0}
        self.inputs["swingarm_angle"] = params.swingarm.angle
        self.outputs: dict[str, float | bool] = {name: 0.0 for name in OUTPUT_NAMES}
        for flag in ("extrapolated", "over_rated", "chain_broken"):
            self.outputs[flag] = False
        self._trial: tuple[object, dict[str, float | bool]] | None = None
        self.initialized = False
        self.model = ChainModel(params)
        self.pose: SwingarmPose | None = None
        self._kinematic: ChainSimulator | None = None
        self._coupled: CoupledDrive | None = None

    # -- parameters and inputs -------------------------------------------------

    def set_parameter(self, name: str, value: Any) -> str | None:
        """:meth:`set_values` of one parameter."""
        return self.set_values({name: value})

    def set_input(self, name: str, value: float) -> str | None:
        """:meth:`set_values` of one input."""
        return self.set_values({name: value})

    def set_values(self, changes: Mapping[str, Any]) -> str | None:
        """Take one call's parameters and inputs, all of them or none, or say
        why not (an input refused leaves the last one held).

        Before initialisation each value is checked alone and the set is
        checked whole by :meth:`initialize`; after it, the set with the
        changes is checked whole, the inputs against it, and the new model
        taken at once, as the node takes a ``ros2 param set``.  A value equal
        to the one in force is no change: a master may set every parameter
        at every step (FMPy's tunable inputs do)."""
        parameters: dict[str, ParameterValue] = {}
        inputs: dict[str, float] = {}
        for name, value in changes.items():
            if name in self.inputs:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    return f"{name}: must be a number (got {type(value).__name__})"
                inputs[name] = float(value)
                continue
            spec = PARAMETER_SPECS.get(name)
            if spec is None or name not in BY_NAME:
                return f"{name}: not a parameter or an input of the FMU"
            try:
                parameters[name] = spec.check(value)
            except ParameterError as exc:
                return str(exc)
        if not self.initialized:
            for name, value in inputs.items():
                if not math.isfinite(value):  # the rest is checked against the initial model by initialize()
                    return self._held(name, f"{value} is not finite")
            for name, value in parameters.items():
                self.values[name] = value
                if _same(value, self._start.values[name]):
                    # Most tools set every parameter to its start value; only the
                    # others are changes, taken together under the sprocket-set rule.
                    self._changes.pop(name, None)
                else:
                    self._changes[name] = value
            self.inputs.update(inputs)
            return None
        changed = {name: value for name, value in parameters.items() if not _same(value, self.values[name])}
        for name in changed:
            if PARAMETER_SPECS[name].read_only:
                return f"{name}: fixed at instantiation, as the node's (now {self.values[name]!r})"
        model, pose = self.model, self.pose
        if changed:
            try:
                params = self.model.params.with_values(changed)
                model = ChainModel(params)
                pose = self._pose_for(params, inputs.get("swingarm_angle", self.inputs["swingarm_angle"]))
            except (ParameterError, ValueError) as exc:
                return str(exc)
        for name, value in inputs.items():
            error = _input_error(model, name, value)
            if error is not None:
                return self._held(name, error)
        if changed:
            self.values = dict(model.params.values)
            self._take(model, pose)
        self.inputs.update(inputs)
        return None

    def _held(self, name: str, error: str) -> str:
        return f"{name}: {error}; the last value ({self.inputs[name]:g}) is held"

    def _pose_for(self, params: ChainParams, angle: float) -> SwingarmPose | None:
        """The geometry at ``angle`` (None with the swingarm disabled);
        ValueError where the sprockets would overlap."""
        if not params.swingarm.enabled:
            return None
        try:
            return swingarm_pose(params.swingarm_layout(), angle)
        except ValueError as exc:
            raise ValueError(f"swingarm: at the swingarm angle {angle:g} rad: {exc}") from None

    def _take(self, model: ChainModel, pose: SwingarmPose | None) -> None:
        self.model = model
        stepper = self._coupled or self._kinematic
        if stepper is not None:
            stepper.set_model(model)
        self._set_pose(pose)

    def _set_pose(self, pose: SwingarmPose | None) -> None:
        self.pose = pose
        if self._coupled is not None:
            # The lash follows the geometry: the chain's extra length at this angle.
            self._coupled.set_lash(None if pose is None else max(pose.extra_length_m, 0.0))

    # -- time --------------------------------------------------------------------

    def initialize(self) -> str | None:
        """The parameter set checked whole, the mode's stepper built, the
        held inputs checked, and the outputs at the start (a step of zero
        length); or why not, with nothing built."""
        if self.initialized:
            return "initialisation has ended already"
        try:
            params = self._start.with_values(self._changes)
            model = ChainModel(params)
            pose = self._pose_for(params, self.inputs["swingarm_angle"])
        except (ParameterError, ValueError) as exc:
            return str(exc)
        for name, value in self.inputs.items():
            error = _input_error(model, name, value)
            if error is not None:
                return f"{name}: {error}"
        self.model = model
        self.initialized = True
        self.values = dict(params.values)
        if params.drive.mode == "coupled":
            self._coupled = CoupledDrive(model)
        else:
            self._kinematic = ChainSimulator(model)
        self._set_pose(pose)
        return self.step(0.0).refusal

    def step(self, dt_s: float) -> StepOutcome:
        """Advance by ``dt_s`` seconds on the held inputs."""
        if not self.initialized:
            return StepOutcome(error="the FMU steps only after initialisation")
        if not (0.0 <= dt_s < math.inf):
            return StepOutcome(error=f"communication step {dt_s} s must be finite and non-negative")
        self._follow_angle()
        u = self.inputs
        rated = self.model.params.drive.rated_tensile_load
        try:
            if self._coupled is not None:
                whole = not self._coupled.broken
                c = self._coupled.step(dt_s, u["engine_speed"], u["hub_speed"])
                r = c.result
                wheel_torque, wheel_speed, load = c.hub_torque_Nm, u["hub_speed"], c.load_torque_Nm
                stretch, force, over, broken = c.stretch_m, c.chain_force_N, c.over_rated, c.broken
            else:
                assert self._kinematic is not None
                whole = True
                k = self._kinematic.step(dt_s, u["engine_speed"], u["engine_torque"])
                r = k.result
                wheel_torque, wheel_speed, load = k.wheel_torque_Nm, k.wheel_speed_rad_s, r.torque_Nm
                stretch = force = 0.0
                over, broken = r.tight_tension_N > rated, False
        except (ValueError, ArithmeticError) as exc:
            return StepOutcome(nothing=f"nothing stepped: {exc}")
        self._publish(r, wheel_torque, wheel_speed, load, stretch, force)
        # The step it breaks on was over the rated load, though its outputs are the parted chain's.
        self.outputs["over_rated"], self.outputs["chain_broken"] = over or (broken and whole), broken
        if broken and whole:
            assert self._coupled is not None
            return StepOutcome(
                warning=f"{self._coupled.broken}; it carries nothing until a parameter change or fmi2Reset"
            )
        return StepOutcome()

    def _provisional(self) -> dict[str, float | bool]:
        """In initialisation mode: the outputs the start would give with the
        values set so far (FMI's initial unknowns), on a copy; zeros while
        they do not hold together."""
        key = (tuple(self._changes.items()), tuple(self.inputs.items()))
        if self._trial is None or self._trial[0] != key:
            trial = DriveCosim(self._start)
            trial._changes = dict(self._changes)
            trial.inputs = dict(self.inputs)
            trial.initialize()
            self._trial = (key, trial.outputs)
        return self._trial[1]

    def _follow_angle(self) -> None:
        """The geometry anew when the held angle moved (the angle was checked when it was set)."""
        pose = self.pose
        angle = self.inputs["swingarm_angle"]
        if pose is not None and angle != pose.swingarm_angle_rad:
            self._set_pose(swingarm_pose(self.model.params.swingarm_layout(), angle))

    def _publish(
        self, r: ChainResult, wheel_torque: float, wheel_speed: float, load: float, stretch: float, force: float
    ) -> None:
        out = self.outputs
        out["wheel_torque"] = wheel_torque
        out["wheel_speed"] = wheel_speed
        out["load_torque"] = load
        out["tight_span_tension"] = r.tight_tension_N
        out["slack_span_tension"] = r.slack_tension_N
        out["efficiency"] = r.efficiency
        out["tension_efficiency"] = r.tension_efficiency
        out["loss_power"] = r.loss_power_W
        out["driving_loss_power"] = r.driving_loss_power_W
        out["driven_loss_power"] = r.driven_loss_power_W
        out["chain_stretch"] = stretch
        out["chain_force"] = force
        pose = self.pose
        if pose is None:
            out["axle_force_x"] = out["axle_force_z"] = out["pivot_moment"] = 0.0
            out["center_distance"] = self.model.center_distance_m
        else:
            out["axle_force_x"], out["axle_force_z"], out["pivot_moment"], _ = pose.loads_for(r)
            out["center_distance"] = pose.center_distance_m
        out["extrapolated"] = r.extrapolated

    def value(self, name: str) -> ParameterValue:
        """A variable's current value: a parameter's, an input's or an output's."""
        if name in self.outputs:
            return self.outputs[name] if self.initialized else self._provisional()[name]
        if name in self.inputs:
            return self.inputs[name]
        return self.values[name]


__all__ = ["OUTPUT_NAMES", "DriveCosim", "StepOutcome"]
