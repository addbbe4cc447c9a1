"""Start-up as a user meets it: the nodes' modules import no scipy,
matplotlib or mcap, and SIGINT or SIGTERM at any moment from the program's
first line on (during the imports, the parameter declaration or while
running) ends each node with the same status and at most one line, never a
traceback.  The first line's moment is read from the kernel
(``catches_sigterm``); before it Python is still starting, and a signal
ends it as it ends any Python program."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .ros_graph import Process, executable, ros_domain, wait_until_it_catches_sigterm

NODES = {
    "chain_drive_node": "chain_drive",
    "engine_sim": "motorcycle_sim",
    "vehicle_sim": "motorcycle_sim",
}
DELAYS_S = (0.0, 0.01, 0.03, 0.06, 0.1, 0.2, 0.3, 0.45, 0.6, 1.0, 3.0)
"""After the first line: the imports, rclpy's and the parameters', and running."""
HEAVY = ("scipy", "matplotlib", "mcap")


def loaded(*modules: str) -> list[str]:
    """The heavy packages a fresh interpreter holds after importing ``modules``."""
    code = f"import sys; import {', '.join(modules)}; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=dict(os.environ))
    return run.stdout.split()


def test_the_nodes_import_nothing_heavy() -> None:
    assert loaded("chain_drive.node", "motorcycle_sim.engine_node", "motorcycle_sim.vehicle_node") == []


@pytest.mark.parametrize("program", list(NODES))
def test_a_signal_at_any_moment_ends_the_node_alike(tmp_path: Path, program: str) -> None:
    codes = []
    with ros_domain() as domain:
        for i, delay in enumerate(DELAYS_S):
            sig = signal.SIGINT if i % 2 == 0 else signal.SIGTERM
            process = Process([executable(NODES[program], program)], domain, tmp_path / f"{i}.log")
            wait_until_it_catches_sigterm(process.popen)
            time.sleep(delay)
            codes.append(process.stop(sig, timeout=30.0))
            output = process.output()
            assert "Traceback" not in output, f"{sig.name} after {delay} s:\n{output}"
            assert output.count("stopped by") <= 1, output
            said = [line for line in output.splitlines() if "[INFO]" not in line and "[WARN]" not in line]
            assert len(said) <= 1, f"{sig.name} after {delay} s:\n{output}"
    assert codes == [0] * len(DELAYS_S)
