"""The FMU's cost per communication step under FMPy: set the inputs, step,
read the outputs, as a master does each step; against the core's own step.
The master runs in a Python of its own (test/fmu_master.py's reason)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from chain_model_py.fmu_build import build_fmu

from chain_model_py import ChainParams

ROOT = Path(__file__).resolve().parents[2]
STEPS = 20_000

MASTER = """
import json, sys, time
from fmpy import extract, instantiate_fmu, read_model_description
path, mode, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = instantiate_fmu(extract(path), md, fmi_type="CoSimulation")
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.setString([vr["drive.mode"]], [mode])
second = "hub_speed" if mode == "coupled" else "engine_torque"
inputs = [vr["engine_speed"], vr[second]]
outputs = [vr["wheel_torque"], vr["load_torque"], vr["tight_span_tension"], vr["efficiency"]]
fmu.setReal(inputs, [300.0, 120.0 if mode == "coupled" else 100.0])
fmu.exitInitializationMode()
best = float("inf")
for _ in range(3):
    t0 = time.perf_counter()
    for k in range(steps):
        fmu.setReal(inputs, [300.0, 120.0 if mode == "coupled" else 100.0])
        fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
        fmu.getReal(outputs)
    best = min(best, time.perf_counter() - t0)
print(json.dumps(best / steps * 1e6))
"""


def run() -> dict[str, float]:
    with tempfile.TemporaryDirectory() as folder:
        path = str(Path(folder) / "chain_drive.fmu")
        build_fmu(path, ChainParams.defaults())
        figures = {}
        for mode in ("kinematic", "coupled"):
            done = subprocess.run(
                [sys.executable, "-c", MASTER, path, mode, str(STEPS)],
                capture_output=True, text=True, check=True, cwd=folder,
            )  # fmt: skip
            figures[f"fmu_{mode}_step_us"] = float(json.loads(done.stdout))
    return figures


if __name__ == "__main__":
    print(run())
