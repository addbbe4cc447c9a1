"""chain-topic against a running chain_drive_node: two publishers feed it a
speed and a torque, echo reads its wheel torque, held to the paper's
equations written out independently (test/oracle.py); the namespace moves
all three; a topic of another type and a value that is not a number are
refused in one line."""

from __future__ import annotations

import re
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from .oracle import PAPER, equations
from .ros_graph import Process, executable, ros_domain, ros_env

SPEED_RAD_S = 640.0
TORQUE_NM = 85.0


def wheel_torque_Nm(speed: float, torque: float, n1: int = 16, n2: int = 40) -> float:
    """Eq. 2 on eq. 8 (inside the fitted envelope): C_c = eta C_p / tau, tau = N1/N2."""
    eta, _, _, _ = equations(PAPER, n1, n2, speed, torque)
    return eta * torque * n2 / n1


def chain_topic(domain: int, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [executable("chain_drive", "chain-topic"), *args],
        env=ros_env(domain),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def echoed(stdout: str) -> list[float]:
    return [float(v) for v in re.findall(r"^data: (\S+)$", stdout, flags=re.M)]


@pytest.fixture
def domain() -> Iterator[int]:
    with ros_domain() as d:
        yield d


def test_pub_and_echo_drive_the_node(domain: int, tmp_path: Path) -> None:
    tool = executable("chain_drive", "chain-topic")
    node = Process([executable("chain_drive", "chain_drive_node")], domain, tmp_path / "node.log")
    pubs = [
        Process([tool, "pub", "engine/speed", str(SPEED_RAD_S), "--rate", "50"], domain, tmp_path / "speed.log"),
        Process([tool, "pub", "engine/torque", f"{{data: {TORQUE_NM}}}", "--rate", "50"], domain, tmp_path / "c.log"),
    ]
    try:
        once = chain_topic(domain, "echo", "wheel/torque", "--once")
        assert once.returncode == 0, once.stderr
        [value] = echoed(once.stdout)
        assert value == pytest.approx(wheel_torque_Nm(SPEED_RAD_S, TORQUE_NM), rel=1e-9)
        three = chain_topic(domain, "echo", "chain/efficiency", "--count", "3")
        assert three.returncode == 0 and three.stdout.count("---") == 3
        eta = equations(PAPER, 16, 40, SPEED_RAD_S, TORQUE_NM)[0]
        assert echoed(three.stdout) == pytest.approx([eta] * 3, rel=1e-9)
        # The node's wheel/wrench and engine/twist are not Float64: one line each.
        for args in (["echo", "wheel/wrench", "--once"], ["pub", "engine/twist", "3"]):
            refused = chain_topic(domain, *args)
            assert refused.returncode == 2 and refused.stderr.count("\n") == 1, refused.stderr
            assert "geometry_msgs/msg/" in refused.stderr and "Traceback" not in refused.stderr
    finally:
        codes = [p.stop() for p in pubs] + [node.stop()]
    assert codes == [0, 0, 0], [p.output() for p in [*pubs, node]]


def test_namespace_moves_the_tools_with_the_node(domain: int, tmp_path: Path) -> None:
    tool = executable("chain_drive", "chain-topic")
    bike = ["--ros-args", "-r", "__ns:=/bike"]
    node = Process([executable("chain_drive", "chain_drive_node"), *bike], domain, tmp_path / "node.log")
    pubs = [
        Process([tool, "pub", "engine/speed", "300", "--rate", "50", *bike], domain, tmp_path / "s.log"),
        Process([tool, "pub", "/bike/engine/torque", "150", "--rate", "50"], domain, tmp_path / "c.log"),
    ]
    try:
        got = chain_topic(domain, "echo", "wheel/torque", "--once", *bike)
        assert got.returncode == 0, got.stderr
        assert echoed(got.stdout) == pytest.approx([wheel_torque_Nm(300.0, 150.0)], rel=1e-9)
    finally:
        codes = [p.stop() for p in pubs] + [node.stop()]
    assert codes == [0, 0, 0]


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["pub", "engine/speed", "fast"], "is not a number"),
        (["pub", "engine/speed", "{data: [1, 2]}"], "is not a number"),
        (["pub", "engine/speed", "true"], "is not a number"),
        (["pub", "engine/speed", "1", "--rate", "0"], "must be in"),
        (["echo", "wheel/torque", "--count", "0"], "must be 1 or more"),
        (["echo", "wheel torque", "--once"], "is not a topic name"),
    ],
)
def test_bad_input_gets_one_line(domain: int, args: list[str], said: str) -> None:
    result = chain_topic(domain, *args)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and said in result.stderr, result.stderr


def test_bad_ros_arguments_end_in_our_line(domain: int) -> None:
    """rcl logs its own line before rclpy raises; ours follows, no traceback."""
    result = chain_topic(domain, "echo", "wheel/torque", "--once", "--ros-args", "-r")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.splitlines()[-1].startswith("chain-topic: --ros-args: ")


def test_own_options_go_before_the_ros_arguments_or_after_their_end(domain: int) -> None:
    """As for any ROS program: --ros-args runs to a lone -- or the end."""
    result = chain_topic(domain, "echo", "wheel/torque", "--ros-args", "-r", "__ns:=/bike", "--once")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == (
        "chain-topic: unknown ROS arguments ['--once']: chain-topic's own options go before --ros-args"
    )
    # After the lone --, an option is chain-topic's again: its range is checked.
    result = chain_topic(domain, "pub", "engine/speed", "1", "--ros-args", "-r", "__ns:=/bike", "--", "--rate", "0")
    assert result.returncode == 2 and "argument --rate: must be in" in result.stderr, result.stderr


def test_pub_once_delivers_its_one_message(domain: int, tmp_path: Path) -> None:
    """Two single messages are enough: the node holds its last inputs."""
    node = Process([executable("chain_drive", "chain_drive_node")], domain, tmp_path / "node.log")
    try:
        for topic, value in (("engine/speed", "420"), ("engine/torque", "60")):
            sent = chain_topic(domain, "pub", topic, value, "--once")
            assert sent.returncode == 0 and sent.stdout == "", sent.stderr
        got = chain_topic(domain, "echo", "wheel/torque", "--once")
        assert echoed(got.stdout) == pytest.approx([wheel_torque_Nm(420.0, 60.0)], rel=1e-9)
    finally:
        assert node.stop() == 0
