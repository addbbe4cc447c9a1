"""Start-up benchmark: the time from exec to each node's first log line
(chain_drive_node in kinematic mode and in coupled mode with a cush drive,
engine_sim, vehicle_sim), the median of a few starts on an idle host, and
what importing the node's module costs alone."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ..ros_graph import executable, ros_domain, ros_env

STARTS = 5
NODES = {
    "startup_chain_drive_s": ("chain_drive", "chain_drive_node", ()),
    "startup_chain_drive_cush_s": (
        "chain_drive",
        "chain_drive_node",
        ("-p", "drive.mode:=coupled", "-p", "drive.cush_stiffness:=5000.0"),
    ),
    "startup_engine_sim_s": ("motorcycle_sim", "engine_sim", ()),
    "startup_vehicle_sim_s": ("motorcycle_sim", "vehicle_sim", ()),
}


def first_line_s(args: list[str], domain: int) -> float:
    """Seconds from exec to the first line the process writes, which a
    node's first log line is; the process is then interrupted."""
    start = time.monotonic()
    process = subprocess.Popen(args, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        elapsed = time.monotonic() - start
        assert line, "the node wrote nothing"
    finally:
        process.send_signal(2)
        process.communicate(timeout=20)
    return elapsed


def import_s(module: str) -> float:
    """Seconds to import ``module`` in a fresh interpreter."""
    code = f"import time; t = time.monotonic(); import {module}; print(time.monotonic() - t)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=dict(os.environ))
    return float(run.stdout)


def run(_out_dir: Path | None = None) -> dict[str, float]:
    results: dict[str, float] = {}
    with ros_domain() as domain:
        for key, (package, name, ros_args) in NODES.items():
            args = [executable(package, name), *(["--ros-args", *ros_args] if ros_args else [])]
            results[key] = statistics.median(first_line_s(args, domain) for _ in range(STARTS))
    for key, module in (
        ("import_chain_drive_node_s", "chain_drive.node"),
        ("import_engine_sim_s", "motorcycle_sim.engine_node"),
    ):
        results[key] = statistics.median(import_s(module) for _ in range(STARTS))
    return results


if __name__ == "__main__":
    for k, v in run().items():
        print(f"{k}: {v:.3f} s")
