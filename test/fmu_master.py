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
- ``calls``: each ``[kind, name, value]``: a setter of the FMU's
  (``Real``, ``Integer``, ``Boolean``, ``String``; ``RawString`` for bytes
  not encoded), ``exit`` (initialisation), ``step`` (of ``value`` s),
  ``get``, ``reset`` (back to initialisation mode), ``terminate`` or
  ``getFMUstate``; its status, log lines, the variable's value before and
  after, what it got.  ``block``: modules the host's Python lacks;
  ``unzip_dir``: where the FMU is unpacked.
"""

from __future__ import annotations

import contextlib
import json
import sys
from ctypes import c_char_p, c_uint
from typing import Any

import numpy as np
from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException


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


def _instance(
    job: dict[str, Any], logs: list[str] | None = None, statuses: list[str] | None = None
) -> tuple[Any, dict[str, Any]]:
    """An instance; the FMU's log lines to ``logs``, each FMI call's status to ``statuses``."""
    md = read_model_description(job["fmu"])
    by_name = {v.name: v for v in md.modelVariables}

    def logger(component: Any, instance: Any, status: int, category: Any, message: bytes) -> None:
        if logs is not None:
            logs.append(message.decode())

    def call_logger(message: str) -> None:
        if statuses is not None and " -> " in message:
            statuses.append(message.rsplit(" -> ", 1)[1].lower())

    for module in job.get("block", []):
        sys.modules[module] = None  # type: ignore[assignment]  # a host's Python without it
    folder = extract(job["fmu"], unzipdir=job.get("unzip_dir"))
    fmu = instantiate_fmu(folder, md, fmi_type="CoSimulation", logger=logger, fmi_call_logger=call_logger)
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


def _read(fmu: Any, v: dict[str, Any], name: str | list[str]) -> str:
    """A variable's value as text ("" for a name that is not the FMU's);
    for a list of names, their values."""
    if isinstance(name, list):
        return ", ".join(_read(fmu, v, n) for n in name)
    variable = v.get(name)
    if variable is None:
        return ""
    getter = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Boolean": fmu.getBoolean, "String": fmu.getString}
    try:
        return repr(getter[variable.type]([variable.valueReference])[0])
    except FMICallException as exc:
        return f"status {exc.status}"


def calls(job: dict[str, Any]) -> dict[str, np.ndarray]:
    logs: list[str] = []
    statuses: list[str] = []
    fmu, v = _instance(job, logs, statuses)
    with contextlib.suppress(FMICallException):  # an instance that refuses every call says so below
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    time = [0.0]
    worst = ["ok", "warning", "discard", "error", "fatal"]

    def call(kind: str, name: str | list[str], value: Any) -> str:
        if kind == "exit":
            fmu.exitInitializationMode()
        elif kind == "step":
            fmu.doStep(currentCommunicationPoint=time[0], communicationStepSize=value)
            time[0] += value
        elif kind == "get":
            return _read(fmu, v, name)
        elif kind == "reset":
            fmu.reset()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
        elif kind == "getFMUstate":
            fmu.getFMUstate()
        elif kind == "terminate":
            fmu.terminate()
        elif kind == "RawString":  # bytes as given, not UTF-8 encoded
            vr = (c_uint * 1)(v[str(name)].valueReference)
            fmu.fmi2SetString(fmu.component, vr, 1, (c_char_p * 1)(value.encode("latin-1")))
        else:  # a setter, of one value or of a list of them in one call
            names, values = (name, value) if isinstance(name, list) else ([name], [value])
            references = [v[n].valueReference if n in v else 999_999 for n in names]
            getattr(fmu, "set" + kind)(references, values)
        return ""

    rows = []
    for kind, name, value in job["calls"]:
        before, n, m = _read(fmu, v, name), len(logs), len(statuses)
        try:
            got = call(kind, name, value)
        except FMICallException:
            got = ""
        status = max(statuses[m:] or ["ok"], key=lambda s: worst.index(s) if s in worst else len(worst))
        rows.append((status, " | ".join(logs[n:]), before, _read(fmu, v, name), got))
    with contextlib.suppress(FMICallException):  # terminated already, or refusing every call
        fmu.terminate()
    fmu.freeInstance()
    keys = ("status", "log", "before", "after", "got")
    return {key: np.array([row[i] for row in rows], dtype=str) for i, key in enumerate(keys)}


JOBS = {"simulate": simulate, "loop": loop, "calls": calls}

if __name__ == "__main__":
    with open(sys.argv[1], encoding="utf-8") as f:
        spec = json.load(f)
    arrays: dict[str, Any] = JOBS[spec["job"]](spec)
    np.savez(sys.argv[2], **arrays)
