"""The FMI 2.0 co-simulation FMU (``chain-model fmu``), built by the
installed command and run under FMPy in a process of its own
(``test/fmu_master.py``), so that it runs the chain_model_py it carries.

Oracles: FMPy's own validation; the spec table for the parameters' names,
units and ranges; the offline replay of the ride-cycle bags, sample for
sample; the one-process closed loop of the coupled drive on the same
inertias, and the linearised two-inertia frequency and Newton's steady
state that it must show."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pytest
from chain_drive.bag import read_bag
from chain_drive.replay import PARAMETER_EVENT, replay
from chain_drive.scenarios import INPUT_TOPICS
from chain_model_py.coupled import CoupledDrive
from chain_model_py.geometry import kinematic_radius_m
from chain_model_py.simulator import ChainSimulator
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from motorcycle_sim.closed_loop import ring_frequency_Hz
from rclpy.parameter import parameter_value_to_python

from chain_model_py import PARAMETER_SPECS, ChainModel, ChainParams, load_params

from .conftest import ROOT, installed
from .test_coupled import closed_loop

BAGS = ROOT / "bags"
REPLAYED = {  # the node's float outputs and the FMU's names for them
    "wheel/torque": "wheel_torque",
    "wheel/speed": "wheel_speed",
    "chain/efficiency": "efficiency",
    "chain/tension_efficiency": "tension_efficiency",
    "chain/tight_span_tension": "tight_span_tension",
    "chain/slack_span_tension": "slack_span_tension",
    "chain/loss_power": "loss_power",
}


def chain_model(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [installed("chain-model"), *args], capture_output=True, text=True, timeout=120, check=False, cwd=cwd
    )


@pytest.fixture(scope="module")
def fmu(tmp_path_factory: pytest.TempPathFactory) -> str:
    path = tmp_path_factory.mktemp("fmu") / "chain_drive.fmu"
    done = chain_model("fmu", "-o", str(path), "--params", str(ROOT / "params" / "chain_drive.yaml"))
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    return str(path)


def run_master(job: dict[str, Any], tmp_path: Path) -> dict[str, np.ndarray]:
    """A job of test/fmu_master.py, in a Python of its own."""
    spec, result = tmp_path / "job.json", tmp_path / "result.npz"
    spec.write_text(json.dumps(job))
    done = subprocess.run(
        [sys.executable, "-m", "test.fmu_master", str(spec), str(result)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    with np.load(result) as data:
        return {name: data[name] for name in data.files}


# -- well-formed -------------------------------------------------------------------


def test_fmpy_validates_the_fmu(fmu: str) -> None:
    assert validate_fmu(fmu) == []


def test_the_parameters_are_the_spec_tables_with_units_ranges_and_descriptions(fmu: str) -> None:
    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    scalar = {n: s for n, s in PARAMETER_SPECS.items() if s.kind in ("bool", "int", "float", "str")}
    parameters = {n for n, v in variables.items() if v.causality == "parameter"}
    # The lists have no FMI form; swingarm.angle is the angle input's start.
    assert parameters == set(scalar) - {"swingarm.angle"}
    assert {n for n in PARAMETER_SPECS if n.startswith("sprocket_sets.")} == set(PARAMETER_SPECS) - set(scalar)
    for name in parameters:
        spec, v = PARAMETER_SPECS[name], variables[name]
        assert v.type == {"bool": "Boolean", "int": "Integer", "float": "Real", "str": "String"}[spec.kind]
        assert v.variability == ("fixed" if spec.read_only else "tunable"), name
        assert spec.description in v.description
        if spec.low is not None:
            assert float(v.min) == spec.low and float(v.max) == spec.high, name
        if spec.kind == "float" and spec.unit:
            assert v.unit, name
    assert variables["drive.mode"].variability == "fixed"
    units = {u.name: u for u in md.unitDefinitions}
    assert {v.unit for v in md.modelVariables if v.unit} <= set(units)
    # SI units carry their base units: N.m is kg m^2 s^-2.
    newton_metre = units["N.m"].baseUnit
    assert (newton_metre.kg, newton_metre.m, newton_metre.s) == (1, 2, -2)
    assert variables["engine_speed"].unit == "rad/s" and variables["wheel_torque"].unit == "N.m"
    assert all(v.description for v in md.modelVariables)
    assert float(variables["swingarm_angle"].start) == PARAMETER_SPECS["swingarm.angle"].default


def test_the_initial_unknowns_and_outputs_are_declared(fmu: str) -> None:
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    variables = root.findall("ModelVariables/ScalarVariable")
    outputs = {str(i) for i, v in enumerate(variables, start=1) if v.get("causality") == "output"}
    assert {u.get("index") for u in root.findall("ModelStructure/InitialUnknowns/Unknown")} == outputs
    assert {u.get("index") for u in root.findall("ModelStructure/Outputs/Unknown")} == outputs
    # A step's outputs come from the inputs held over it: no direct feedthrough.
    assert {u.get("dependencies") for u in root.findall("ModelStructure/Outputs/Unknown")} == {""}
    names = {v.get("name") for v in variables if v.get("causality") == "output"}
    assert {"wheel_torque", "load_torque", "tight_span_tension", "slack_span_tension", "efficiency"} <= names
    assert {"loss_power", "axle_force_x", "axle_force_z", "pivot_moment"} <= names


def test_the_fmu_carries_its_python_its_parameters_and_requirements(fmu: str) -> None:
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        requirements = z.read("resources/requirements.txt").decode()
        parameters = z.read("resources/parameters.yaml").decode()
    assert {"binaries/linux64/ChainDrive.so", "binaries/linux64/pythonfmu-export.so"} <= names
    assert "resources/chain_model_py/cosim.py" in names and "resources/fmu_slave.py" in names
    assert not any(n.startswith("binaries/win64") for n in names)
    assert "numpy==" in requirements and "scipy==" in requirements and "PyYAML==" in requirements
    assert "sprocket_sets:" in parameters and '"15-36"' in parameters


# -- the same answers as the replay --------------------------------------------------


def ride_job(fmu: str, bag_path: Path) -> tuple[dict[str, Any], Any]:
    """simulate_fmu over a bag's inputs and parameter changes, against its replay.

    The node's tick at t_k steps t_k - t_(k-1) on the inputs it holds at
    t_k; an FMI master sets a step's inputs at its start.  So the FMU
    starts one tick before the first, and the input row at t_(k-1) is the
    bag's input held at t_k; the step ending at t_k is sample k + 1."""
    bag = read_bag(str(bag_path))
    report = replay(bag)
    assert report.ok and not bag.warnings
    ticks = np.array(report.tick_ns, dtype=np.int64)
    period = int(ticks[1] - ticks[0])
    assert np.all(np.diff(ticks) == period)  # evenly spaced, as FMPy steps
    inputs: dict[str, list[float]] = {}
    for topic, name in zip(INPUT_TOPICS, ("engine_speed", "engine_torque"), strict=True):
        messages = bag.decoded(topic)
        times = np.array([t for t, _ in messages], dtype=np.int64)
        values = np.array([float(m.data) for _, m in messages])
        held = values[np.searchsorted(times, ticks, side="right") - 1]
        inputs[name] = [*held.tolist(), float(held[-1])]
    changes = []
    for t, event in bag.decoded("/parameter_events", {PARAMETER_EVENT}):
        tick = int(np.searchsorted(ticks, t, side="left"))  # the first tick that steps on it
        assert tick > 0
        changes += [[tick, p.name, parameter_value_to_python(p.value)] for p in event.changed_parameters]
    job = {
        "job": "simulate",
        "fmu": fmu,
        "start_time": (int(ticks[0]) - period) / 1e9,
        "step": period / 1e9,
        "inputs": inputs,
        "start_values": {},
        "changes": changes,
        "outputs": list(REPLAYED.values()),
    }
    return job, report


@pytest.mark.parametrize("bag", ["ride_cycle.mcap", "sprocket_change.mcap"])
def test_simulate_fmu_gives_the_replays_outputs_sample_for_sample(fmu: str, bag: str, tmp_path: Path) -> None:
    job, report = ride_job(fmu, BAGS / bag)
    assert job["changes"]  # the sprocket changes go through the FMU's parameters
    result = run_master(job, tmp_path)
    assert result["failed"].size == 0, result["failed"]
    assert len(result["time"]) == report.ticks + 1
    for topic, name in REPLAYED.items():
        expected = np.array(report.outputs[topic])
        np.testing.assert_allclose(result[name][1:], expected, rtol=1e-12, atol=0.0, err_msg=topic)
    assert np.ptp(result["wheel_torque"]) > 1.0  # the outputs move: a ride, or the sprocket changes
    # The FMU ran the chain_model_py it carries, not this checkout's.
    module = Path(str(result["chain_model_py"]))
    assert module.parts[-3:] == ("resources", "chain_model_py", "__init__.py")
    assert ROOT not in module.parents


def test_swingarm_loads_follow_the_angle_input(fmu: str, tmp_path: Path) -> None:
    """At each step's held angle, by statics and the geometry alone: the
    axle where the swingarm puts it (REP-103, about +y, 0 rearwards), the
    centre distance from it to the countershaft, and the spans' moment about
    the pivot as their resultant's at the axle plus their moment about the
    axle, where each pulls along a tangent of the driven pitch circle:
    (T_t - T_s) R_2 in magnitude; the resultant between |T_t - T_s| and T_t + T_s."""
    n = 200
    k = np.arange(n + 1)
    angle = -0.25 + 0.05 * np.sin(2.0 * np.pi * k / n)
    speed = 100.0 + 2.0 * k
    torque = 80.0 * np.cos(2.0 * np.pi * k / n)  # drive and engine braking: the spans swap
    outputs = ["axle_force_x", "axle_force_z", "pivot_moment", "center_distance"]
    job = {
        "job": "simulate",
        "fmu": fmu,
        "start_time": 0.0,
        "step": 1e-3,
        "inputs": {"engine_speed": speed.tolist(), "engine_torque": torque.tolist(), "swingarm_angle": angle.tolist()},
        "start_values": {"swingarm.enabled": True},
        "changes": [],
        "outputs": [*outputs, "tight_span_tension", "slack_span_tension"],
    }
    r = run_master(job, tmp_path)
    arm = ChainParams.defaults().swingarm
    theta = angle[:-1]  # each sample's step held the angle set at its start
    ax, az = -arm.length * np.cos(theta), arm.length * np.sin(theta)
    centre = np.hypot(ax - arm.countershaft_x, az - arm.countershaft_z)
    np.testing.assert_allclose(r["center_distance"][1:], centre, rtol=1e-12)
    fx, fz, moment = r["axle_force_x"][1:], r["axle_force_z"][1:], r["pivot_moment"][1:]
    tight, slack = r["tight_span_tension"][1:], r["slack_span_tension"][1:]
    radius = 0.015875 / (2.0 * math.sin(math.pi / 40))
    np.testing.assert_allclose(np.abs(moment - (az * fx - ax * fz)), (tight - slack) * radius, rtol=1e-9, atol=1e-9)
    force = np.hypot(fx, fz)
    assert np.all(force <= (tight + slack) * (1 + 1e-12)) and np.all(force >= (tight - slack) * (1 - 1e-12))
    assert np.ptp(r["center_distance"]) > 5e-5  # the geometry followed the angle
    assert r["pivot_moment"].min() < 0.0 < r["pivot_moment"].max()  # drive and braking pull opposite ways


# -- coupled mode in a closed loop ---------------------------------------------------------


R_P, R_C = kinematic_radius_m(16, 0.015875), kinematic_radius_m(40, 0.015875)


def one_process_loop(values: dict[str, Any], job: dict[str, Any]) -> dict[str, np.ndarray]:
    """The loop of fmu_master's ``loop`` job on the drive in this process."""
    drive = CoupledDrive(ChainModel(ChainParams.from_values(values)))
    dt, j_e, j_v, torque, drag = job["dt"], job["j_engine"], job["j_vehicle"], job["engine_torque"], job["drag"]
    w_p, w_w = job["engine_speed"], job["hub_speed"]
    drive.step(0.0, w_p, w_w)
    rows = []
    for _ in range(job["steps"]):
        s = drive.step(dt, w_p, w_w)
        rows.append((s.load_torque_Nm, s.hub_torque_Nm, s.stretch_m, s.chain_force_N))
        w_p += (torque - s.load_torque_Nm) / j_e * dt
        w_w += (s.hub_torque_Nm - drag * w_w) / j_v * dt
    table = np.array(rows)
    return {name: table[:, i] for i, name in enumerate(("load_torque", "wheel_torque", "chain_stretch", "chain_force"))}


def loop_job(fmu: str, values: dict[str, Any], **loop: Any) -> dict[str, Any]:
    return {
        "job": "loop",
        "fmu": fmu,
        "start_values": values,
        "outputs": ["load_torque", "wheel_torque", "chain_stretch", "chain_force"],
        **loop,
    }


def test_coupled_steady_state_is_the_one_process_loops_and_newtons(fmu: str, tmp_path: Path) -> None:
    values = {"drive.mode": "coupled", "drive.chain_damping": 2.0e4}
    # Drag 2 N*m s/rad on 2 kg m^2: a 1 s time constant, 30 s is 30 of them.
    job = loop_job(
        fmu, values, dt=1e-3, steps=30_000, j_engine=0.3, j_vehicle=2.0, engine_torque=100.0, drag=2.0,
        engine_speed=300.0, hub_speed=300.0 * R_P / R_C,
    )  # fmt: skip
    result = run_master(job, tmp_path)
    alone = one_process_loop(values, job)
    for name, trace in alone.items():
        np.testing.assert_allclose(result[name], trace, rtol=1e-12, atol=1e-12, err_msg=name)
    # test_coupled's closed loop, the same inertias and drag for as long: the same end.
    model = ChainModel(ChainParams.from_values(values))
    _, state, w_p_alone, w_w_alone = closed_loop(model, 100.0, 2.0, 30.0, j_engine=0.3, j_vehicle=2.0)
    w_p, w_w = result["engine_speed"][-1], result["hub_speed"][-1]
    assert (w_p, w_w) == pytest.approx((w_p_alone, w_w_alone), rel=1e-12)
    assert result["load_torque"][-1] == pytest.approx(state.load_torque_Nm, rel=1e-12)
    assert result["wheel_torque"][-1] == pytest.approx(state.hub_torque_Nm, rel=1e-12)
    # Newton at steady state: the engine's torque is the chain's load, the
    # hub's is the drag, and the sprockets turn at the ratio.
    assert result["load_torque"][-1] == pytest.approx(100.0, rel=1e-6)
    assert result["wheel_torque"][-1] == pytest.approx(2.0 * w_w, rel=1e-6)
    assert w_w == pytest.approx(w_p * R_P / R_C, rel=1e-6)
    kinematic = ChainModel(ChainParams.defaults()).evaluate(w_p, 100.0)
    assert result["wheel_torque"][-1] == pytest.approx(kinematic.wheel_torque_Nm, rel=1e-6)


def test_coupled_loop_rings_at_the_two_inertia_frequency(fmu: str, tmp_path: Path) -> None:
    """A torque step on a taut chain (no lash), both inertias free: the
    stretch rings at omega^2 = k (1/m_e + 1/m_v), m = J / r^2, as in the
    one-process loop, sample for sample."""
    values = {"drive.mode": "coupled", "drive.chain_damping": 8000.0, "drive.chain_free_play_mm": 0.0}
    j_e, j_v = 0.3, 20.0
    job = loop_job(
        fmu, values, dt=1e-4, steps=3000, j_engine=j_e, j_vehicle=j_v, engine_torque=100.0, drag=0.0,
        engine_speed=300.0, hub_speed=300.0 * R_P / R_C,
    )  # fmt: skip
    result = run_master(job, tmp_path)
    alone = one_process_loop(values, job)
    np.testing.assert_allclose(result["chain_stretch"], alone["chain_stretch"], rtol=1e-12, atol=1e-15)
    t = np.arange(1, job["steps"] + 1) * job["dt"]
    stretch = result["chain_stretch"] - np.polyval(np.polyfit(t, result["chain_stretch"], 1), t)
    k = ChainParams.defaults().drive.chain_stiffness
    expected_Hz = math.sqrt(k * (R_P**2 / j_e + R_C**2 / j_v)) / (2.0 * math.pi)
    assert ring_frequency_Hz(t, stretch, smoothing_s=0.0) == pytest.approx(expected_Hz, rel=0.03)
    assert ring_frequency_Hz(t, stretch, smoothing_s=0.0) == ring_frequency_Hz(
        t, alone["chain_stretch"] - np.polyval(np.polyfit(t, alone["chain_stretch"], 1), t), smoothing_s=0.0
    )


# -- refusals ---------------------------------------------------------------------------------


def run_calls(fmu: str, calls: list[list[Any]], tmp_path: Path, **options: Any) -> list[dict[str, str]]:
    """fmu_master's ``calls`` job: per call its status, log, value before and after, what it got."""
    result = run_master({"job": "calls", "fmu": fmu, "calls": calls, **options}, tmp_path)
    keys = ("status", "log", "before", "after", "got")
    return [dict(zip(keys, (str(x) for x in row), strict=True)) for row in zip(*(result[k] for k in keys), strict=True)]


REFUSALS = [
    # setter, name, value, in initialisation mode, what the log names
    ("Real", "efficiency.c", 200.0, True, "efficiency.c"),
    ("Real", "pitch", float("nan"), True, "pitch"),
    ("Integer", "driving_teeth", 3, True, "driving_teeth"),
    ("String", "model.tension_efficiency_form", "half", True, "model.tension_efficiency_form"),
    ("String", "model.tension_efficiency_form", "%s%s%s%s%s%s%n", True, "%s%s%s%s%s%s%n"),  # no printf format
    # Not UTF-8 as Python reads it: a stray byte, a surrogate, overlong forms, past U+10FFFF, cut short.
    ("RawString", "model.tension_efficiency_form", "\xff\xfe", True, "not UTF-8"),
    ("RawString", "model.tension_efficiency_form", "\xed\xa0\x80", True, "not UTF-8"),
    ("RawString", "model.tension_efficiency_form", "\xe0\x80\x80", True, "not UTF-8"),
    ("RawString", "model.tension_efficiency_form", "\xf0\x80\x80\x80", True, "not UTF-8"),
    ("RawString", "model.tension_efficiency_form", "\xc0\xaf", True, "not UTF-8"),
    ("RawString", "model.tension_efficiency_form", "\xf4\x90\x80\x80", True, "not UTF-8"),
    ("RawString", "model.tension_efficiency_form", "\xf5\x80\x80\x80", True, "not UTF-8"),
    ("RawString", "model.tension_efficiency_form", "full\xe2\x82", True, "not UTF-8"),
    ("String", "sprocket_set", None, True, "NULL"),
    ("String", "sprocket_set", "x" * 5000, True, "sprocket_set"),
    ("Real", "driving_teeth", 17.0, True, "value reference"),  # the wrong type's setter
    ("Real", "no_such_variable", 1.0, True, "value reference"),
    ("Real", "drive.chain_stiffness", -1.0, False, "drive.chain_stiffness"),
    ("String", "drive.mode", "coupled", False, "fixed at instantiation"),
    ("String", "sprocket_set", "99-99", False, "no set named"),
    ("Integer", "envelope.driving_teeth_min", 30, False, "envelope"),
    ("Real", "engine_speed", float("inf"), False, "engine_speed"),
    ("Real", "engine_torque", 1e9, False, "limits.max_torque"),
    ("Real", "wheel_torque", 1.0, False, "value reference"),  # an output
    # One call, two values, the second refused: neither is taken.
    ("Real", ["limits.max_speed", "limits.max_torque"], [2000.0, -5.0], False, "limits.max_torque"),
    ("Real", ["engine_speed", "no_such_variable"], [100.0, 1.0], False, "nothing set"),
]


def test_a_refused_value_is_fmi2error_with_a_log_line_and_nothing_taken(fmu: str, tmp_path: Path) -> None:
    calls: list[list[Any]] = []
    for kind, name, value, in_init, _ in REFUSALS:
        if not in_init and ["exit", "", 0] not in calls:
            calls.append(["exit", "", 0])
        calls.append([kind, name, value])
    calls += [["Real", "engine_speed", 300.0], ["Real", "engine_torque", 100.0], ["step", "", 1e-3]]
    calls += [["get", "wheel_torque", 0]]
    rows = run_calls(fmu, calls, tmp_path)
    refused = [row for row, call in zip(rows, calls, strict=True) if call[0] != "exit"][: len(REFUSALS)]
    for (_, name, value, _, said), row in zip(REFUSALS, refused, strict=True):
        assert row["status"] == "error", (name, value, row)
        assert said in row["log"], (name, row["log"])
        assert "Traceback" not in row["log"] and "\n" not in row["log"]
        if name not in ("no_such_variable", "wheel_torque"):  # neither can be taken
            assert row["after"] == row["before"], (name, row)  # nothing taken
    assert all(row["status"] == "ok" for row in rows[len(REFUSALS) + 1 :])
    # The instance runs on, on the values it had: the default model at 300 rad/s, 100 N*m.
    state = ChainSimulator(ChainModel(ChainParams.defaults())).step(1e-3, 300.0, 100.0)
    assert float(rows[-1]["got"]) == pytest.approx(state.wheel_torque_Nm, rel=1e-12)


def test_an_inconsistent_set_fails_initialisation_with_a_reason(fmu: str, tmp_path: Path) -> None:
    """Values each in range but not together (the driving sprocket over
    eq. 12's teeth offset) are refused when initialisation ends."""
    calls: list[list[Any]] = [
        ["String", "sprocket_set", ""],
        ["Integer", "driving_teeth", 110],
        ["Real", "slack_tension.d", 100.0],
        ["exit", "", 0],
        ["Real", "slack_tension.d", 144.1],
        ["Integer", "driving_teeth", 16],
        ["exit", "", 0],
    ]
    rows = run_calls(fmu, calls, tmp_path)
    assert [row["status"] for row in rows] == ["ok", "ok", "ok", "error", "ok", "ok", "ok"]
    assert "driving_teeth" in rows[3]["log"] and "eq. 12" in rows[3]["log"]


def test_a_step_on_held_inputs_that_lowered_limits_refuse_steps_nothing(fmu: str, tmp_path: Path) -> None:
    """fmi2Discard, as the node steps nothing then; raising the limit again steps."""
    calls = [
        ["exit", "", 0],
        ["Real", "engine_speed", 300.0],
        ["Real", "engine_torque", 100.0],
        ["step", "", 1e-3],
        ["Real", "limits.max_speed", 100.0],
        ["step", "", 1e-3],
        ["Real", "limits.max_speed", 3000.0],
        ["step", "", 1e-3],
    ]
    rows = run_calls(fmu, calls, tmp_path)
    assert [row["status"] for row in rows] == ["ok"] * 5 + ["discard", "ok", "ok"]
    assert "nothing stepped" in rows[5]["log"] and "limits.max_speed" in rows[5]["log"]


def test_the_step_a_coupled_chain_breaks_on_warns_and_says_so(fmu: str, tmp_path: Path) -> None:
    """Engine and hub held 10 % apart: the chain stretches until its tight
    span passes twice the rated load, and breaks; fmi2Warning once, then it
    carries nothing and chain_broken says so."""
    calls: list[list[Any]] = [
        ["String", "drive.mode", "coupled"],
        ["Real", "engine_speed", 300.0],
        ["Real", "hub_speed", 108.0],
        ["exit", "", 0],
    ]
    calls += [["step", "", 1e-3]] * 30 + [["get", "chain_broken", 0], ["get", "wheel_torque", 0]]
    calls += [["reset", "", 0], ["String", "drive.mode", "coupled"], ["exit", "", 0], ["get", "chain_broken", 0]]
    rows = run_calls(fmu, calls, tmp_path)
    statuses = [row["status"] for row in rows[4:-6]]
    assert statuses.count("warning") == 1 and set(statuses) == {"ok", "warning"}
    broke = rows[4 + statuses.index("warning")]["log"]
    assert "broke" in broke and "rated tensile load" in broke
    assert rows[-6]["got"] == "1" and float(rows[-5]["got"]) == 0.0  # fmi2True, and nothing carried
    assert rows[-1]["got"] == "0"  # whole again after fmi2Reset


def test_outputs_read_in_initialisation_are_the_starts(fmu: str, tmp_path: Path) -> None:
    """FMI's initial unknowns: the outputs the start would give, read before it ends."""
    calls = [
        ["Real", "engine_speed", 300.0],
        ["Real", "engine_torque", 100.0],
        ["get", "wheel_speed", 0],
        ["get", "efficiency", 0],
        ["exit", "", 0],
        ["get", "efficiency", 0],
    ]
    rows = run_calls(fmu, calls, tmp_path)
    assert float(rows[2]["got"]) == pytest.approx(300.0 * 16 / 40, rel=1e-12)
    assert rows[3]["got"] == rows[5]["got"]
    assert 0.9 < float(rows[3]["got"]) < 1.0


def test_reset_starts_over_and_the_state_cannot_be_saved(fmu: str, tmp_path: Path) -> None:
    calls: list[list[Any]] = [
        ["exit", "", 0],
        ["Real", "engine_speed", 300.0],
        ["step", "", 1e-3],
        ["getFMUstate", "", 0],
        ["reset", "", 0],
        ["get", "engine_speed", 0],
        ["String", "drive.mode", "coupled"],  # settable again: a new instance's initialisation
        ["exit", "", 0],
        ["step", "", 1e-3],
    ]
    rows = run_calls(fmu, calls, tmp_path)
    assert [row["status"] for row in rows] == ["ok", "ok", "ok", "error", "ok", "ok", "ok", "ok", "ok"]
    assert "canGetAndSetFMUstate" in rows[3]["log"]
    assert rows[5]["got"] == "0.0"  # the engine speed back at its start


def test_after_terminate_nothing_steps_or_sets(fmu: str, tmp_path: Path) -> None:
    calls = [["exit", "", 0], ["step", "", 1e-3], ["terminate", "", 0], ["step", "", 1e-3]]
    calls += [["Real", "engine_speed", 10.0], ["get", "wheel_speed", 0]]
    rows = run_calls(fmu, calls, tmp_path)
    assert [row["status"] for row in rows] == ["ok", "ok", "ok", "error", "error", "ok"]
    assert "terminated" in rows[3]["log"] and rows[4]["after"] == rows[4]["before"]


def test_a_folder_whose_uri_is_percent_encoded_and_a_host_without_pyyaml(fmu: str, tmp_path: Path) -> None:
    """Unpacked where the resource URI needs escapes (é, #, a space), the
    FMU runs; in a Python without PyYAML it is made, and every call says
    what to install, instead of crashing the host."""
    folder = tmp_path / "d é #x"
    calls: list[list[Any]] = [["Real", "engine_speed", 300.0], ["exit", "", 0], ["step", "", 1e-3]]
    rows = run_calls(fmu, calls, tmp_path, unzip_dir=str(folder))
    assert [row["status"] for row in rows] == ["ok", "ok", "ok"]
    rows = run_calls(fmu, calls, tmp_path, block=["yaml"])
    assert [row["status"] for row in rows] == ["error"] * 3
    assert "yaml" in rows[0]["log"] and "requirements.txt" in rows[0]["log"]


def test_every_parameter_at_its_start_and_another_sprocket_set_initialises(fmu: str, tmp_path: Path) -> None:
    """As Dymola or Simulink set them: every parameter's start value, with
    only sprocket_set changed; the set's teeth follow it."""
    md = read_model_description(fmu)
    typed: dict[str, Callable[[str], Any]] = {"Real": float, "Integer": int, "Boolean": "true".__eq__, "String": str}
    starts: dict[str, Any] = {v.name: typed[v.type](v.start) for v in md.modelVariables if v.causality == "parameter"}
    starts["sprocket_set"] = "15-36"
    job = {
        "job": "simulate",
        "fmu": fmu,
        "start_time": 0.0,
        "step": 1e-3,
        "inputs": {"engine_speed": [300.0] * 3, "engine_torque": [100.0] * 3},
        "start_values": starts,
        "changes": [],
        "outputs": ["wheel_torque", "wheel_speed"],
    }
    result = run_master(job, tmp_path)
    expected = ChainModel(ChainParams.from_values({"sprocket_set": "15-36"})).evaluate(300.0, 100.0)
    assert result["wheel_torque"][1] == pytest.approx(expected.wheel_torque_Nm, rel=1e-12)
    assert result["wheel_speed"][1] == pytest.approx(300.0 * 15 / 36, rel=1e-12)


def test_a_parameter_change_while_running_is_taken_whole(fmu: str, tmp_path: Path) -> None:
    """A sprocket set chosen by name between steps gives that set's answer at the next step."""
    job = {
        "job": "simulate",
        "fmu": fmu,
        "start_time": 0.0,
        "step": 1e-3,
        "inputs": {"engine_speed": [300.0] * 11, "engine_torque": [100.0] * 11},
        "start_values": {},
        "changes": [[5, "sprocket_set", "15-36"]],
        "outputs": ["wheel_torque"],
    }
    result = run_master(job, tmp_path)
    before = ChainModel(ChainParams.defaults()).evaluate(300.0, 100.0).wheel_torque_Nm
    after = ChainModel(ChainParams.from_values({"sprocket_set": "15-36"})).evaluate(300.0, 100.0).wheel_torque_Nm
    assert result["wheel_torque"][5] == pytest.approx(before, rel=1e-12)
    assert result["wheel_torque"][6] == pytest.approx(after, rel=1e-12)


# -- the command ------------------------------------------------------------------------------------


def test_fmu_command_takes_the_mode_and_a_parameter_file(tmp_path: Path) -> None:
    params = tmp_path / "bike.yaml"
    params.write_text("/**:\n  ros__parameters:\n    sprocket_set: '15-36'\n    drive:\n      chain_stiffness: 2.0e7\n")
    out = tmp_path / "bike.fmu"
    done = chain_model("fmu", "-o", str(out), "--params", str(params), "--mode", "coupled")
    assert done.returncode == 0, done.stderr
    assert "coupled" in done.stdout and "15-36" in done.stdout
    variables = {v.name: v for v in read_model_description(str(out)).modelVariables}
    assert variables["sprocket_set"].start == "15-36"
    assert variables["drive.mode"].start == "coupled"
    assert float(variables["drive.chain_stiffness"].start) == 2.0e7


def test_an_fmu_built_from_a_map_file_carries_the_map(tmp_path: Path) -> None:
    """params/chain_drive_map.yaml names its map relative to itself: the
    FMU carries a copy and gives the map model's answers."""
    out = tmp_path / "map.fmu"
    done = chain_model("fmu", "-o", str(out), "--params", str(ROOT / "params" / "chain_drive_map.yaml"))
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(out) as z:
        assert (
            z.read("resources/efficiency_map_16_40.csv") == (ROOT / "params" / "efficiency_map_16_40.csv").read_bytes()
        )
    job = {
        "job": "simulate",
        "fmu": str(out),
        "start_time": 0.0,
        "step": 1e-3,
        "inputs": {"engine_speed": [250.0] * 3, "engine_torque": [60.0] * 3},
        "start_values": {"sprocket_set": "18-45"},
        "changes": [],
        "outputs": ["efficiency"],
    }
    result = run_master(job, tmp_path)
    params = load_params(str(ROOT / "params" / "chain_drive_map.yaml"), overrides={"sprocket_set": "18-45"})
    assert params.model.efficiency_source == "map"
    assert result["efficiency"][1] == pytest.approx(ChainModel(params).evaluate(250.0, 60.0).efficiency, rel=1e-12)


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["-o", "x.zip"], "ends in .fmu"),
        (["-o", "no/such/folder/x.fmu"], "no/such/folder/x.fmu"),
        (["-o", "x.fmu", "--params", "missing.yaml"], "missing.yaml"),
        (["-o", "x.fmu", "--mode", "sideways"], "sideways"),
        (["-o", "x.fmu", "--params", "bad.yaml"], "efficiency.c"),
        (["-o", "x.fmu", "--params", "badmap.yaml"], "broken.csv"),  # the user's file, not the FMU's copy
    ],
)
def test_fmu_command_refuses_in_one_line(args: list[str], said: str, tmp_path: Path) -> None:
    (tmp_path / "bad.yaml").write_text("/**:\n  ros__parameters:\n    efficiency:\n      c: 300.0\n")
    (tmp_path / "broken.csv").write_text("speed,20,40\n100,0.9\n")
    (tmp_path / "badmap.yaml").write_text(
        "/**:\n  ros__parameters:\n    model:\n      efficiency_source: map\n      efficiency_map_file: broken.csv\n"
    )
    done = chain_model("fmu", *args, cwd=tmp_path)
    assert done.returncode == 2
    assert said in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".fmu")]  # nothing half-written


def test_fmu_help_names_the_options() -> None:
    done = chain_model("fmu", "--help")
    assert done.returncode == 0
    assert "--mode" in done.stdout and "--params" in done.stdout and "FMI 2.0" in done.stdout


@pytest.mark.parametrize(("page", "where"), [("docs/fmu.md", "chain_drive.fmu"), ("README.md", "out/chain_drive.fmu")])
def test_the_pages_fmpy_examples_run(page: str, where: str, fmu: str, tmp_path: Path) -> None:
    text = (ROOT / page).read_text()
    start = text.index("```python\n", text.index("FMU")) + len("```python\n")
    example = text[start : text.index("```", start)]
    assert "simulate_fmu" in example
    (tmp_path / where).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / where).write_bytes(Path(fmu).read_bytes())
    done = subprocess.run(
        [sys.executable, "-c", example], capture_output=True, text=True, timeout=120, check=False, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr[-2000:]
