"""The co-simulation slave the FMU wraps (chain_model_py.cosim), in this
process: any sequence of a master's calls, with any values, gets a reason
or is taken, never an exception; a refused change leaves the drive as it
was; the outputs stay finite."""

from __future__ import annotations

import math
from typing import Any

import pytest
from chain_model_py.cosim import DriveCosim, StepOutcome
from chain_model_py.fmi_variables import INPUTS, PARAMETERS
from hypothesis import given, settings
from hypothesis import strategies as st

from chain_model_py import PARAMETER_SPECS, ChainModel, ChainParams

NAMES = [v.name for v in PARAMETERS]
values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**40), 2**40),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(["16-40", "15-36", "", "coupled", "kinematic", "map", "shared", "reduced"]),
    st.sampled_from([spec.default for spec in PARAMETER_SPECS.values()]),
)
calls = st.lists(
    st.one_of(
        st.tuples(st.just("parameter"), st.sampled_from([*NAMES, "sprocket_sets.names", "nonsense"]), values),
        st.tuples(
            st.just("input"),
            st.sampled_from([v.name for v in INPUTS]),
            st.floats(allow_nan=True, allow_infinity=True) | st.floats(-400.0, 400.0),
        ),
        st.tuples(
            st.just("many"),
            st.just(""),
            st.dictionaries(st.sampled_from([*NAMES, *(v.name for v in INPUTS)]), values, max_size=3),
        ),
        st.tuples(st.just("step"), st.just(""), st.floats(-1.0, 0.01) | st.just(math.inf)),
        st.tuples(st.just("initialize"), st.just(""), st.none()),
    ),
    max_size=25,
)


def apply(drive: DriveCosim, call: tuple[str, str, Any]) -> str | None:
    kind, name, value = call
    if kind == "parameter":
        return drive.set_parameter(name, value)
    if kind == "input":
        return drive.set_input(name, value)
    if kind == "many":
        return drive.set_values(value)
    if kind == "step":
        outcome = drive.step(value)
        return outcome.refusal or outcome.warning
    return drive.initialize()


@settings(max_examples=150)
@given(calls, st.sampled_from(["kinematic", "coupled"]), st.booleans())
def test_any_call_sequence_gets_a_reason_or_is_taken(
    sequence: list[tuple[str, str, Any]], mode: str, swingarm: bool
) -> None:
    drive = DriveCosim(ChainParams.from_values({"drive.mode": mode, "swingarm.enabled": swingarm}))
    for call in sequence:
        model = drive.model if drive.initialized else None
        values, inputs = dict(drive.values), dict(drive.inputs)
        reason = apply(drive, call)
        assert reason is None or (isinstance(reason, str) and reason and "\n" not in reason)
        if reason is not None and call[0] in ("parameter", "input", "many"):
            # A refused call takes nothing: not one of its values.
            assert drive.values == values and drive.inputs == inputs
            if model is not None:
                assert drive.model is model
        for name, value in drive.outputs.items():
            assert isinstance(value, bool) or math.isfinite(value), (name, value)


def test_a_refused_input_holds_the_last_one() -> None:
    drive = DriveCosim(ChainParams.defaults())
    assert drive.initialize() is None
    assert drive.set_input("engine_speed", 300.0) is None
    reason = drive.set_input("engine_speed", 1e9)
    assert reason is not None and "limits.max_speed" in reason and "300" in reason
    assert drive.inputs["engine_speed"] == 300.0


def test_a_runtime_change_is_taken_whole_and_a_contradiction_refused() -> None:
    drive = DriveCosim(ChainParams.defaults())
    assert drive.initialize() is None
    assert drive.set_parameter("sprocket_set", "15-36") is None
    assert (drive.values["driving_teeth"], drive.values["driven_teeth"]) == (15, 36)
    model = drive.model
    reason = drive.set_parameter("envelope.torque_min", 5000.0)
    assert reason is not None and "envelope.torque_min" in reason
    assert drive.model is model and drive.values["envelope.torque_min"] == 20.0


def test_swingarm_on_at_runtime_refused_where_the_sprockets_overlap() -> None:
    """A swingarm so short that the sprockets overlap at the held angle:
    the change is refused, naming the angle; the drive runs on without it."""
    drive = DriveCosim(ChainParams.defaults())
    assert drive.initialize() is None
    assert drive.set_parameter("swingarm.length", 0.2) is None
    assert drive.set_parameter("swingarm.countershaft_x", -0.15) is None  # beside the axle
    reason = drive.set_parameter("swingarm.enabled", True)
    assert reason is not None and "swingarm angle" in reason
    assert drive.pose is None and drive.step(1e-3) == StepOutcome()


def test_before_initialisation_nothing_steps_and_the_mode_can_change() -> None:
    drive = DriveCosim(ChainParams.defaults())
    assert drive.step(1e-3).error == "the FMU steps only after initialisation"
    assert drive.set_parameter("drive.mode", "coupled") is None
    assert drive.initialize() is None
    assert drive.set_parameter("drive.mode", "kinematic") is not None
    assert drive.set_input("engine_speed", 300.0) is None
    assert drive.set_input("hub_speed", 100.0) is None  # slower than the ratio: the chain takes up its lash
    assert drive.step(1e-3) == StepOutcome()
    assert drive.outputs["chain_force"] > 0.0  # the coupled chain, not the kinematic one


@pytest.mark.parametrize("mode", ["kinematic", "coupled"])
def test_the_start_outputs_are_a_step_of_zero_length(mode: str) -> None:
    params = ChainParams.from_values({"drive.mode": mode})
    drive = DriveCosim(params)
    drive.set_input("engine_speed", 300.0)
    drive.set_input("engine_torque", 100.0)
    drive.set_input("hub_speed", 120.0)
    assert drive.initialize() is None
    if mode == "kinematic":
        expected = ChainModel(params).evaluate(300.0, 100.0)
        assert drive.outputs["wheel_torque"] == expected.wheel_torque_Nm
        assert drive.outputs["load_torque"] == 100.0
    else:
        assert drive.outputs["wheel_torque"] == 0.0 and drive.outputs["chain_stretch"] == 0.0  # at rest, slack
