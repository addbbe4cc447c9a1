"""FMPy masters of the chain drive FMU, run in a process of their own:
``python -m test.fmu_master JOB.json RESULT.npz``.

The FMU's Python runs in its host's interpreter, so a master in the test
process would lend the FMU the test's own chain_model_py; here nothing but
FMPy and numpy is imported before the FMU loads the copy it carries.

Jobs (JSON):
- ``simulate``: ``fmpy.simulate_fmu`` over ``inputs`` (columns on the grid
  ``start_time + k step``), ``start_values``, and parameter ``changes``
  ``[step index, name, value]`` set after that many steps; the ``outputs``.
- ``loop``: an engine inertia and a vehicle inertia on the FMU's torques,
  explicit Euler, as an engine model and a vehicle model step: the engine
  driven by ``engine_torque``, the vehicle by the hub torque against
  ``drag`` (N*m s/rad) times its speed; the outputs at each step.
- ``refusals``: each ``[setter, name, value, in_initialization]`` call; its
  status and the last log message, and whether the instance then still steps.
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np
from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException

STATUS_NAMES = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal"}


def _setter(fmu: Any, variable: Any) -> Any:
    return {
        "Real": fmu.setReal,
        "Integer": fmu.setInteger,
        "Boolean": fmu.setBoolean,
        "String": fmu.setString,
    }[variable.type]


def simulate(job: dict[str, Any]) -> dict[str, np.ndarray]:
    md = read_model_description(job["fmu"])
    by_name = {v.name: v for v in md.modelVariables}
    start, step = job["start_time"], job["step"]
    columns = job["inputs"]
    n = len(next(iter(columns.values())))
    # FMPy's communication points, start + k step, computed as it computes them.
    grid = np.array([start + k * step for k in range(n)])
    signals = np.zeros(n, dtype=[("time", np.float64)] + [(name, np.float64) for name in columns])
    signals["time"] = grid
    for name, values in columns.items():
        signals[name] = values
    changes = sorted(job["changes"], key=lambda c: c[0])
    steps = [0]
    failed: list[str] = []

    def step_finished(time: float, recorder: Any) -> bool:
        steps[0] += 1
        while changes and changes[0][0] <= steps[0]:
            _, name, value = changes.pop(0)
            variable = by_name[name]
            try:
                _setter(recorder.fmu, variable)([variable.valueReference], [value])
            except FMICallException as exc:
                failed.append(f"{name}={value!r}: {exc}")
        return True

    result = simulate_fmu(
        job["fmu"],
        start_time=start,
        stop_time=start + (n - 1) * step,
        output_interval=step,
        input=signals,
        start_values=job["start_values"],
        output=job["outputs"],
        step_finished=step_finished,
    )
    out = {name: np.asarray(result[name], dtype=np.float64) for name in job["outputs"]}
    out["time"] = np.asarray(result["time"])
    out["failed"] = np.array(failed, dtype=str)
    out["chain_model_py"] = np.array(sys.modules["chain_model_py"].__file__)
    return out


def _instance(job: dict[str, Any], logs: list[str] | None = None) -> tuple[Any, dict[str, Any]]:
    md = read_model_description(job["fmu"])
    by_name = {v.name: v for v in md.modelVariables}

    def logger(component: Any, instance: Any, status: int, category: Any, message: bytes) -> None:
        if logs is not None:
            logs.append(message.decode())

    fmu = instantiate_fmu(extract(job["fmu"]), md, fmi_type="CoSimulation", logger=logger)
    return fmu, by_name


def loop(job: dict[str, Any]) -> dict[str, np.ndarray]:
    fmu, v = _instance(job)
    vr = {name: v[name].valueReference for name in ("engine_speed", "hub_speed", "load_torque", "wheel_torque")}
    outputs = [v[name].valueReference for name in job["outputs"]]
    dt, j_e, j_v = job["dt"], job["j_engine"], job["j_vehicle"]
    torque, drag = job["engine_torque"], job["drag"]
    w_p, w_w = job["engine_speed"], job["hub_speed"]
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in job["start_values"].items():
        _setter(fmu, v[name])([v[name].valueReference], [value])
    fmu.setReal([vr["engine_speed"], vr["hub_speed"]], [w_p, w_w])
    fmu.exitInitializationMode()
    rows, speeds = [], []
    t = 0.0
    for k in range(job["steps"]):
        fmu.setReal([vr["engine_speed"], vr["hub_speed"]], [w_p, w_w])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t = (k + 1) * dt
        load, hub = fmu.getReal([vr["load_torque"], vr["wheel_torque"]])
        rows.append(fmu.getReal(outputs))
        w_p += (torque - load) / j_e * dt
        w_w += (hub - drag * w_w) / j_v * dt
        speeds.append((w_p, w_w))
    fmu.terminate()
    fmu.freeInstance()
    table = np.array(rows)
    out = {name: table[:, i] for i, name in enumerate(job["outputs"])}
    out["engine_speed"], out["hub_speed"] = np.array(speeds).T
    return out


def refusals(job: dict[str, Any]) -> dict[str, np.ndarray]:
    logs: list[str] = []
    fmu, v = _instance(job, logs)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    initializing = True
    statuses, messages = [], []

    def call(kind: str, *args: Any) -> str:
        before = len(logs)
        try:
            if kind == "exit":
                fmu.exitInitializationMode()
            elif kind == "step":
                fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
            else:
                name, value = args
                setter = getattr(fmu, "set" + kind)
                setter([v[name].valueReference if name in v else 999999], [value])
            status = "ok"
        except FMICallException as exc:
            status = STATUS_NAMES.get(exc.status, str(exc.status))
        messages.append(" | ".join(logs[before:]))
        return status

    for kind, name, value, in_init in job["calls"]:
        if initializing and not in_init:
            if call("exit") != "ok":
                raise SystemExit(f"exitInitializationMode failed: {logs[-1:]}")
            messages.pop()
            initializing = False
        statuses.append(call(kind, name, value) if kind not in ("exit", "step") else call(kind))
        if kind == "exit" and statuses[-1] == "ok":
            initializing = False
    if initializing and call("exit") != "ok":
        raise SystemExit(f"exitInitializationMode failed: {logs[-1:]}")
    fmu.setReal([v["engine_speed"].valueReference, v["engine_torque"].valueReference], [300.0, 100.0])
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    after = fmu.getReal([v["wheel_torque"].valueReference])
    fmu.terminate()
    fmu.freeInstance()
    return {"status": np.array(statuses), "message": np.array(messages), "wheel_torque_after": np.array(after)}


JOBS = {"simulate": simulate, "loop": loop, "refusals": refusals}

if __name__ == "__main__":
    with open(sys.argv[1], encoding="utf-8") as f:
        spec = json.load(f)
    arrays: dict[str, Any] = JOBS[spec["job"]](spec)
    np.savez(sys.argv[2], **arrays)
