"""chain_drive_node against hostile clients and faults, over real DDS: every
value type for every parameter, hostile files behind a file parameter,
input floods, the rclpy-declared parameters, ``ros2 param dump``/``load``
round trips, clock jumps and start-up errors."""

from __future__ import annotations

import array
import itertools
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from builtin_interfaces.msg import Time
from chain_drive.ros_params import ALL_SPECS, PARAMETER_TYPES, RCLPY_PARAMETERS
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import ListParameters, SetParameters
from rclpy.parameter_client import AsyncParameterClient
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .flood import DEPTH, flood_message
from .node_graph import Graph, core, values
from .ros_graph import ros_env, wait_for

pytestmark = pytest.mark.ros


ROOT = Path(__file__).resolve().parent.parent


HUGE = "x" * 1_000_000


def every_value() -> list[ParameterValue]:
    """One value of each type a client can send, awkward where it can be."""
    t = ParameterType
    return [
        ParameterValue(type=t.PARAMETER_NOT_SET),
        ParameterValue(type=t.PARAMETER_BOOL, bool_value=True),
        ParameterValue(type=t.PARAMETER_INTEGER, integer_value=-(2**63)),
        ParameterValue(type=t.PARAMETER_DOUBLE, double_value=math.nan),
        ParameterValue(type=t.PARAMETER_DOUBLE, double_value=math.inf),
        ParameterValue(type=t.PARAMETER_STRING, string_value=HUGE),
        ParameterValue(type=t.PARAMETER_BYTE_ARRAY, byte_array_value=[b"\x00"] * 100),
        ParameterValue(type=t.PARAMETER_BOOL_ARRAY, bool_array_value=[True, False]),
        ParameterValue(type=t.PARAMETER_INTEGER_ARRAY, integer_array_value=[]),
        ParameterValue(type=t.PARAMETER_INTEGER_ARRAY, integer_array_value=[2**62] * 7),
        ParameterValue(type=t.PARAMETER_DOUBLE_ARRAY, double_array_value=[math.nan] * 3),
        ParameterValue(type=t.PARAMETER_STRING_ARRAY, string_array_value=[]),
        ParameterValue(type=t.PARAMETER_STRING_ARRAY, string_array_value=[HUGE, ""]),
    ]


def must_fail(name: str, value: ParameterValue) -> bool:
    """Whether the value cannot be right: every value of another type, and
    of the declared type all of every_value()'s (a non-finite number, an
    integer out of any range, a huge string, an empty or mismatched table)
    but a bool."""
    kind = ALL_SPECS[name].kind if name in ALL_SPECS else "bool"
    return value.type != PARAMETER_TYPES[kind] or kind != "bool"


def test_every_parameter_survives_every_value_type(graph: Graph) -> None:
    graph.start()
    expected = core(300.0, 100.0)
    graph.settle(expected)
    names = [*ALL_SPECS, *sorted(RCLPY_PARAMETERS)]
    before = graph.probe.get_parameters(*names)
    for name in names:
        request = SetParameters.Request(parameters=[ParameterMsg(name=name, value=v) for v in every_value()])
        results = graph.probe.call(SetParameters, "/chain_drive/set_parameters", request).results
        for value, result in zip(every_value(), results, strict=True):
            assert result.reason or result.successful
            assert len(result.reason) < 1000, (name, value.type, result.reason[:200])
            if must_fail(name, value):
                assert not result.successful, (name, value.type)
        assert graph.process is not None and graph.process.alive(), name
    after = graph.probe.get_parameters(*names)
    changed = {n for n, b, a in zip(names, before, after, strict=True) if b != a}
    # The bools take the one bool value (swingarm.enabled then runs the rest with the swingarm on).
    assert changed <= {"model.chordal_ripple", "swingarm.enabled", "use_sim_time"}, changed
    graph.probe.set_parameters(**{"model.chordal_ripple": False, "swingarm.enabled": False, "use_sim_time": False})
    graph.settle(expected)


def test_hostile_map_files_are_refused_without_blocking(graph: Graph, tmp_path: Path) -> None:
    graph.start()
    graph.settle(core(300.0, 100.0))
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    huge = tmp_path / "huge.csv"
    huge.write_bytes(b"speed_rad_s,20,50\n" + b"100,0.97,0.98\n" * 100_000)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(bytes(range(256)) * 64)
    cases = {
        str(fifo): "not a regular file",
        "/dev/zero": "not a regular file",
        str(tmp_path): "a directory",
        str(huge): "over the limit",
        str(binary): "not UTF-8",
        "x" * 100_000: "over the limit of 4096",
    }
    ticks = int(values(graph.status())["ticks"])
    for path, fragment in cases.items():
        result = graph.probe.set_parameters_atomically(
            **{"model.efficiency_source": "map", "model.efficiency_map_file": path}
        )
        assert not result.successful and fragment in result.reason, (path[:80], result.reason)
        assert len(result.reason) < 600
    assert graph.probe.get_parameters("model.efficiency_source") == ["equation"]
    graph.status(lambda s: int(values(s)["ticks"]) > ticks + 100)
    graph.settle(core(300.0, 100.0))


def test_sprocket_parameters_follow_the_model(graph: Graph) -> None:
    graph.start()
    graph.settle(core(300.0, 100.0))
    names = ["16-40", "15-36", "20-20", "16-38", "16-45", "18-38", "18-45"]
    # A set and an unchanged table entry in one atomic change.
    result = graph.probe.set_parameters_atomically(sprocket_set="15-36", **{"sprocket_sets.names": names})
    assert result.successful, result.reason
    assert graph.probe.get_parameters("driving_teeth", "driven_teeth", "chain_links") == [15, 36, 118]
    graph.settle(core(300.0, 100.0, sprocket_set="15-36"))
    # An edit of the active set's row carries over to the teeth.
    rows = [16, 14, 20, 16, 16, 18, 18]
    assert graph.probe.set_parameters(**{"sprocket_sets.driving_teeth": rows})[0].successful
    assert graph.probe.get_parameters("sprocket_set", "driving_teeth") == ["15-36", 14]
    graph.settle(core(300.0, 100.0, sprocket_set="", driving_teeth=14, driven_teeth=36, chain_links=118))
    # Teeth that contradict the set named with them are refused, and change nothing.
    result = graph.probe.set_parameters_atomically(sprocket_set="16-40", driving_teeth=17)
    assert not result.successful and "contradicts" in result.reason
    assert graph.probe.get_parameters("sprocket_set", "driving_teeth") == ["15-36", 14]
    # An empty list, which rclpy takes for bytes by its value, reaches the table's own check.
    (result,) = graph.probe.set_parameters(**{"sprocket_sets.names": []})
    assert not result.successful
    assert result.reason.endswith("sprocket_sets.driving_teeth: has 7 entries but sprocket_sets.names has 0")


def test_undecodable_and_oversized_joint_states_are_rejected(graph: Graph) -> None:
    graph.start()
    graph.settle(core(300.0, 100.0))
    graph.drive(None)
    raw = graph.probe.publisher(JointState, "engine/joint_state")
    # A publisher may send serialised bytes: these are no JointState.
    raw.publish(b"\x00\x01\x00\x00" + b"\xff" * 40)
    status = graph.status(lambda s: "undecodable" in values(s)["last_rejection"])
    assert status.level == DiagnosticStatus.ERROR
    raw.publish(JointState(name=["j"] * 5000, velocity=[1.0] * 5000, effort=[1.0] * 5000))
    graph.status(lambda s: "over the limit of 16384" in values(s)["last_rejection"])
    assert int(values(graph.status())["rejected engine/joint_state"]) == 2
    graph.settle(core(300.0, 100.0))


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_an_input_flood_does_not_stop_the_node(graph: Graph) -> None:
    process = graph.start()
    graph.settle(core(300.0, 100.0))
    # Stamped by the node when it publishes (its clock is wall time here):
    # the probe in this process may be slowed by the flood too, the stamps not.
    arrivals: list[tuple[float, DiagnosticStatus]] = []

    def arrived(msg: DiagnosticArray) -> None:
        arrivals.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, msg.status[0]))

    graph.probe.node.create_subscription(DiagnosticArray, "/diagnostics", arrived, 10)
    rss_before = rss_mb(process.popen.pid)
    start, start_wall = time.monotonic(), time.time()
    floods = [
        subprocess.Popen(
            [sys.executable, "-m", "test.flood", kind, "6"], cwd=ROOT, env=ros_env(graph.domain), stdout=subprocess.PIPE
        )
        for kind in ("speed", "nan", "joint", "huge_joint")
    ]
    rss_samples = []
    while any(f.poll() is None for f in floods) and time.monotonic() < start + 60:
        rss_samples.append(rss_mb(process.popen.pid))
        time.sleep(0.5)
    end_wall = time.time()
    sent = [int((f.stdout.read() if f.stdout else b"0").strip() or 0) for f in floods]
    rss_after = rss_mb(process.popen.pid)
    time.sleep(1.5)  # the reports of the flood's last second, however late they come
    during = [(t, s) for t, s in arrivals if start_wall <= t <= end_wall]
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(during)]
    ticks = [int(values(s)["ticks"]) for _, s in during]
    print(
        f"flood: sent {sent}; diagnostics gaps {[round(g, 2) for g in gaps]}; ticks {ticks}; "
        f"RSS {rss_before:.0f} -> {rss_after:.0f} MB ({[round(r) for r in rss_samples]})"
    )
    assert min(sent) > 0 and len(during) >= 3
    # Liveness, not speed (make bench measures the rate): the timer runs and
    # diagnostics keep coming through the whole flood.
    assert max(gaps) < 3.0
    assert all(b > a for a, b in itertools.pairwise(ticks))
    assert any(s.level == DiagnosticStatus.ERROR and "not finite" in s.message for _, s in during)
    assert any(float(values(s)["input_rate_hz engine/speed"]) > 100 for _, s in during)
    # JointStates were taken throughout (the small ones: DDS keeps only the
    # newest on the topic, so a huge one is often overwritten before a tick).
    assert any(float(values(s)["input_rate_hz engine/joint_state"]) > 0 for _, s in during)
    # Memory is bounded by what DDS can hold for the newest messages, not a
    # backlog that grows with the flood (a backlog of the huge ones alone
    # would be gigabytes). The receiving side grows in steps of one huge
    # message while fragments of up to the writer's whole history are in
    # flight, so the bound is that history plus the one being taken.
    huge_mb = len(serialize_message(flood_message("huge_joint"))) / 2**20
    held_mb = (DEPTH + 1) * huge_mb
    assert rss_after - rss_before < held_mb + 16, (held_mb, rss_samples)
    graph.settle(core(300.0, 100.0))
    assert process.alive()


def dump(graph: Graph) -> dict[str, Any]:
    """What ``ros2 param dump /chain_drive`` writes: every listed parameter,
    nested at the dots, under the node's full name."""
    names = sorted(
        graph.probe.call(ListParameters, "/chain_drive/list_parameters", ListParameters.Request()).result.names
    )
    params: dict[str, Any] = {}
    for name, value in zip(names, graph.probe.get_parameters(*names), strict=True):
        node = params
        *groups, leaf = name.split(".")
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = list(value) if isinstance(value, list | tuple | array.array) else value
    return {"/chain_drive": {"ros__parameters": params}}


def load(graph: Graph, path: Path) -> list[tuple[str, bool, str]]:
    """What ``ros2 param load /chain_drive FILE`` does: rclpy's parameter
    client reads the file and sends one SetParameters request."""
    client = AsyncParameterClient(graph.probe.node, "/chain_drive")
    assert client.wait_for_services(timeout_sec=10)
    future = client.load_parameter_file(str(path))
    wait_for(future.done, 30, "the parameter file to load")
    doc = yaml.safe_load(path.read_text())["/chain_drive"]["ros__parameters"]
    names = []

    def walk(prefix: str, tree: dict[str, Any]) -> None:
        for k, v in tree.items():
            walk(f"{prefix}{k}.", v) if isinstance(v, dict) else names.append(f"{prefix}{k}")

    walk("", doc)
    return [(n, r.successful, r.reason) for n, r in zip(names, future.result().results, strict=True)]


def test_dump_load_dump_and_dump_as_params_file(graph: Graph, tmp_path: Path) -> None:
    graph.start("-p", "sprocket_set:=15-36", "-p", "efficiency.c:=98.5")
    graph.settle(core(300.0, 100.0, sprocket_set="15-36", **{"efficiency.c": 98.5}))
    first = dump(graph)
    assert first["/chain_drive"]["ros__parameters"]["use_sim_time"] is False
    path = tmp_path / "chain_drive.yaml"
    path.write_text(yaml.dump(first, default_flow_style=False))
    # Back into the running node, changed in between.
    assert graph.probe.set_parameters(sprocket_set="20-20", **{"efficiency.c": 97.0})[0].successful
    results = load(graph, path)
    failed = {n: reason for n, ok, reason in results if not ok}
    # Read-only parameters cannot be set on any node, rclpy's own included.
    read_only = {"rate_hz", "lockstep", "qos_profile", "qos_depth", "drive.mode", "start_type_description_service"}
    assert set(failed) == read_only, failed
    assert all("read-only" in reason for reason in failed.values())
    assert dump(graph) == first
    assert graph.process is not None
    log = graph.process.output()
    assert log.count("parameters changed") <= 2, log  # the change above and the load, once each
    graph.process.stop()
    # The dump as a parameter file: a silent start with the same values.
    again = graph.start("--params-file", str(path))
    graph.settle(core(300.0, 100.0, sprocket_set="15-36", **{"efficiency.c": 98.5}))
    assert dump(graph) == first
    assert "WARN" not in again.output() and "unknown" not in again.output(), again.output()


def test_a_loaded_file_logs_one_line(graph: Graph, tmp_path: Path) -> None:
    process = graph.start()
    graph.settle(core(300.0, 100.0))
    path = tmp_path / "change.yaml"
    path.write_text(
        "/chain_drive:\n  ros__parameters:\n    sprocket_set: 15-36\n    efficiency:\n      c: 98.0\n      m1: -0.4\n"
        "    input_timeout: 0.7\n"
    )
    assert all(ok for _, ok, _ in load(graph, path))
    graph.settle(core(300.0, 100.0, sprocket_set="15-36", **{"efficiency.c": 98.0, "efficiency.m1": -0.4}))
    time.sleep(0.3)
    lines = [line for line in process.output().splitlines() if "parameters changed" in line]
    assert len(lines) == 1, lines
    assert "15/36" in lines[0] and "efficiency.c" in lines[0] and "input_timeout" in lines[0]


def test_use_sim_time_can_be_switched_at_runtime(graph: Graph) -> None:
    graph.start()
    graph.settle(core(300.0, 100.0))
    clock = graph.probe.publisher(Clock, "/clock")
    assert graph.probe.set_parameters(use_sim_time=True)[0].successful
    assert graph.probe.get_parameters("use_sim_time") == [True]

    sim_ms = [1_000_000]

    def sim_stamp() -> bool:
        sim_ms[0] += 20
        clock.publish(Clock(clock=Time(sec=sim_ms[0] // 1000, nanosec=sim_ms[0] % 1000 * 1_000_000)))
        last = graph.joint.last()
        return last is not None and 1000 <= last.header.stamp.sec < 2000

    wait_for(sim_stamp, 15, "wheel/joint_state stamped with sim time")
    # Switching the time source is no jump of the simulated time.
    time.sleep(1.2)  # a diagnostics report from after the switch
    assert values(graph.status())["clock_jumps_forward"] == "0"
    assert graph.probe.set_parameters(use_sim_time=False)[0].successful
    wait_for(lambda: (m := graph.joint.last()) is not None and m.header.stamp.sec > 1_000_000, 15, "wall time again")


def test_a_forward_clock_jump_is_not_integrated(graph: Graph) -> None:
    graph.start("-p", "use_sim_time:=true", "-p", "max_step:=0.5")
    clock = graph.probe.publisher(Clock, "/clock")
    sim_ns = [1_000_000_000]

    def advance(ns: int) -> None:
        sim_ns[0] += ns
        clock.publish(Clock(clock=Time(sec=sim_ns[0] // 10**9, nanosec=sim_ns[0] % 10**9)))

    expected = core(300.0, 100.0)

    def run() -> None:
        graph.send(300.0, 100.0)
        advance(10_000_000)

    graph.drive(run)
    status = graph.status(lambda s: float(values(s).get("energy_in_J", "0")) > 0, timeout=20)
    graph.drive(None)
    time.sleep(0.2)
    energy_before = float(values(graph.status())["energy_in_J"])
    advance(3600 * 10**9)
    time.sleep(0.2)
    graph.drive(run)
    status = graph.status(lambda s: s.level == DiagnosticStatus.WARN and "forward" in s.message, timeout=20)
    assert values(status)["clock_jumps_forward"] == "1"
    graph.drive(None)
    energy_after = float(values(graph.status())["energy_in_J"])
    # An hour at this power would be 108 MJ; what was integrated is seconds of it.
    power = expected.input_power_W
    assert energy_after - energy_before < 30 * power
    assert status.name == "chain_drive: model"


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("    driving_teeth: 500\n", "parameter 'driving_teeth'"),
        ('    sprocket_set: "15-36"\n    driving_teeth: 16\n', "driving_teeth: 16 contradicts sprocket_set '15-36'"),
        ("    max_step: 0.001\n", "max_step: 0.001 s is under two tick periods"),
    ],
)
def test_start_up_errors_name_the_file(graph: Graph, tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("chain_drive:\n  ros__parameters:\n" + text)
    process = graph.start("--params-file", str(path))
    assert process.popen.wait(30) == 1
    lines = [line for line in process.output().splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"chain_drive: cannot start: {path}: ") and fragment in lines[0]


def test_hostile_params_file_at_start_up(graph: Graph, tmp_path: Path) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text("chain_drive:\n  ros__parameters:\n    x: " + "[" * 100_000 + "]" * 100_000 + "\n")
    process = graph.start("--params-file", str(path))
    assert process.popen.wait(30) == 2
    assert process.output().strip().startswith(f"chain_drive: cannot start: {path}: not valid YAML")
    assert "nested deeper than" in process.output()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_clean_exit_during_a_flood(graph: Graph, sig: int) -> None:
    process = graph.start()
    graph.settle(core(300.0, 100.0))
    flood = subprocess.Popen(
        [sys.executable, "-m", "test.flood", "nan", "5"], cwd=ROOT, env=ros_env(graph.domain), stdout=subprocess.PIPE
    )
    time.sleep(2)
    assert process.stop(sig) == 0
    flood.wait(30)
    assert "Traceback" not in process.output()
