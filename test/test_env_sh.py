"""env.sh, the one home of the project's environment: sourced, it puts
every node and tool on PATH by name with the ROS prefix and middleware the
Makefile uses; run instead of sourced, or before the workspace is built, it
says in one line what to do."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from .conftest import ROOT

TOOLS = ("chain_drive_node", "engine_sim", "vehicle_sim", "chain-bag", "chain-topic", "chain-model")


def bash(script: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["bash", "--norc", "--noprofile", "-c", script],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_sourced_it_finds_every_tool_by_name() -> None:
    result = bash(
        "source env.sh && for t in " + " ".join(TOOLS) + '; do command -v "$t"; done '
        '&& echo "$AMENT_PREFIX_PATH" && echo "$RMW_IMPLEMENTATION" && python -c "import rclpy, chain_drive"'
    )
    assert result.returncode == 0, result.stderr
    *found, prefix, rmw = result.stdout.splitlines()
    assert [Path(p).name for p in found] == list(TOOLS)
    assert all(Path(p).is_relative_to(ROOT) for p in found)
    assert str(ROOT / ".venv") in prefix.split(":") and rmw == "rmw_fastrtps_cpp"
    # Sourced twice, PATH does not grow.
    twice = bash('source env.sh && a="$PATH" && source env.sh && [ "$a" = "$PATH" ]')
    assert twice.returncode == 0


def test_run_instead_of_sourced_says_so() -> None:
    result = bash("bash env.sh")
    assert result.returncode == 2 and result.stderr == "env.sh: source it (source env.sh), do not run it\n"


def test_before_the_build_it_says_what_to_run(tmp_path: Path) -> None:
    shutil.copy(ROOT / "env.sh", tmp_path / "env.sh")
    result = bash("source env.sh; echo status $?", cwd=tmp_path)
    assert result.stdout == "status 1\n"
    assert result.stderr.count("\n") == 1 and "make build" in result.stderr
