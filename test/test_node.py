"""chain_drive_node in a separate process over real DDS, as a user runs it:
real publishers and subscribers, real parameter services, a private domain
per test."""

from __future__ import annotations

import math
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .node_graph import FLOAT_OUTPUTS, PATIENT, Graph, core, values
from .ros_graph import executable, wait_for

pytestmark = pytest.mark.ros


def test_outputs_equal_the_core_on_every_topic(graph: Graph) -> None:
    graph.start()
    expected = core(300.0, 100.0)
    graph.settle(expected)
    wrench, twist, joint = (
        wait_for(box.last, what=name)
        for box, name in ((graph.wrench, "wrench"), (graph.twist, "twist"), (graph.joint, "joint state"))
    )
    assert wrench.wrench.torque.z == pytest.approx(expected.wheel_torque_Nm, rel=1e-9)
    assert wrench.header.frame_id == "wheel_sprocket"
    assert twist.twist.angular.z == pytest.approx(expected.wheel_speed_rad_s, rel=1e-9)
    assert list(joint.name) == ["wheel_sprocket"]
    assert joint.effort[0] == pytest.approx(expected.wheel_torque_Nm, rel=1e-9)
    assert joint.velocity[0] == pytest.approx(expected.wheel_speed_rad_s, rel=1e-9)
    assert 0.0 <= joint.position[0] < 2 * math.pi
    status = graph.status(lambda s: s.level == DiagnosticStatus.OK)
    assert status.hardware_id == "16-40"
    assert float(values(status)["efficiency"]) == pytest.approx(expected.efficiency, rel=1e-5)
    assert graph.close() == 0


def test_engine_braking_and_standstill_through_the_node(graph: Graph) -> None:
    graph.start(*PATIENT)
    for speed, torque in ((500.0, -40.0), (0.0, 80.0), (120.0, 0.0)):
        graph.settle(core(speed, torque))
    status = graph.status(lambda s: "ticks" in values(s) and values(s).get("torque_Nm") == "0")
    assert status.level == DiagnosticStatus.WARN  # outside the envelope at zero torque
    assert "torque below" in status.message


def test_stamped_inputs_on_another_axis(graph: Graph) -> None:
    # y alone is a YAML boolean: quoted, as on any ROS command line.
    graph.start("-p", "axis:='y'", "-p", "wheel_frame_id:=rear_sprocket")
    twist = graph.probe.publisher(TwistStamped, "engine/twist")
    wrench = graph.probe.publisher(WrenchStamped, "engine/wrench")
    expected = core(420.0, 90.0)

    def send() -> None:
        t, w = TwistStamped(), WrenchStamped()
        t.twist.angular.y = 420.0
        t.twist.angular.z = 999.0  # the other axes are ignored
        w.wrench.torque.y = 90.0
        twist.publish(t)
        wrench.publish(w)

    graph.settle(expected, send)
    out = wait_for(
        lambda: (m := graph.wrench.last()) is not None and m.header.frame_id == "rear_sprocket" and m,
        what="wrench on rear_sprocket",
    )
    assert out.wrench.torque.y == pytest.approx(expected.wheel_torque_Nm, rel=1e-9)
    assert out.wrench.torque.z == 0.0
    # Back to z at runtime: the outputs leave y, rather than carry its last value.
    # The stamped inputs stop first: one still in flight after the switch would
    # be read on z (999 rad/s and no torque), as any sample of its topic is.
    graph.drive(None)
    time.sleep(0.2)
    assert all(r.successful for r in graph.probe.set_parameters(axis="z", wheel_frame_id="wheel_sprocket"))
    graph.settle(expected)
    graph.wrench.clear()
    out = wait_for(
        lambda: (m := graph.wrench.last()) is not None and m.header.frame_id == "wheel_sprocket" and m,
        what="wrench on wheel_sprocket",
    )
    assert out.wrench.torque.z == pytest.approx(expected.wheel_torque_Nm, rel=1e-9)
    assert out.wrench.torque.y == 0.0
    twist = wait_for(
        lambda: (m := graph.twist.last()) is not None and m.header.frame_id == "wheel_sprocket" and m,
        what="twist on wheel_sprocket",
    )
    assert twist.twist.angular.z == pytest.approx(expected.wheel_speed_rad_s, rel=1e-9)
    assert twist.twist.angular.y == 0.0


def test_joint_state_inputs(graph: Graph) -> None:
    graph.start("-p", "engine_joint:=crankshaft_sprocket", "-p", "wheel_joint:=rear_wheel")
    pub = graph.probe.publisher(JointState, "engine/joint_state")
    expected = core(250.0, 60.0)

    def send() -> None:
        pub.publish(JointState(name=["gearbox", "crankshaft_sprocket"], velocity=[1.0, 250.0], effort=[2.0, 60.0]))

    graph.settle(expected, send)
    assert list(wait_for(graph.joint.last).name) == ["rear_wheel"]
    # Only the newest JointState is held: stop the good stream first, so
    # that the bad sample is the newest.
    graph.drive(None)
    pub.publish(JointState(name=["other"], velocity=[1.0], effort=[1.0]))
    status = graph.status(lambda s: s.level == DiagnosticStatus.ERROR)
    assert "no joint 'crankshaft_sprocket'" in status.message


def test_sprocket_set_change_at_runtime(graph: Graph) -> None:
    graph.start()
    graph.settle(core(300.0, 100.0))
    results = graph.probe.set_parameters(sprocket_set="15-36")
    assert results[0].successful, results[0].reason
    graph.settle(core(300.0, 100.0, sprocket_set="15-36"))
    assert graph.probe.get_parameters("driving_teeth", "driven_teeth", "chain_links") == [15, 36, 118]
    assert graph.status(lambda s: s.hardware_id == "15-36")
    # Custom teeth leave the named set.
    assert graph.probe.set_parameters(driving_teeth=17)[0].successful
    graph.settle(core(300.0, 100.0, sprocket_set="", driving_teeth=17, driven_teeth=36, chain_links=118))
    assert graph.probe.get_parameters("sprocket_set") == [""]
    assert graph.status(lambda s: s.hardware_id == "custom 17/36")


def test_atomic_multi_parameter_change(graph: Graph) -> None:
    graph.start()
    graph.settle(core(300.0, 100.0))
    result = graph.probe.set_parameters_atomically(
        sprocket_set="", driving_teeth=18, driven_teeth=45, **{"efficiency.c": 98.0}
    )
    assert result.successful, result.reason
    graph.settle(core(300.0, 100.0, sprocket_set="", driving_teeth=18, driven_teeth=45, **{"efficiency.c": 98.0}))
    # One bad value in an atomic change: nothing of it applies.
    result = graph.probe.set_parameters_atomically(driving_teeth=16, **{"efficiency.m2": 2.0})
    assert not result.successful and "efficiency.m2" in result.reason
    assert graph.probe.get_parameters("driving_teeth", "efficiency.m2") == [18, -0.90772]
    graph.settle(core(300.0, 100.0, sprocket_set="", driving_teeth=18, driven_teeth=45, **{"efficiency.c": 98.0}))


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"driving_teeth": -3}, "out of range"),
        ({"efficiency.m2": 2.0}, "out of range"),
        ({"sprocket_set": "99-99"}, "no set named '99-99'"),
        ({"slack_tension.d": 10.0}, "slack tension changes sign"),
        ({"chain_links": 30}, "too short"),
        ({"model.tension_efficiency_form": "half"}, "must be one of"),
        ({"rate_hz": 50.0}, "read-only"),
        ({"pitch": "0.0127"}, "pitch is a number: write 0.0127, without quotes"),
        ({"pitch": 1}, "out of range"),
        ({"sprocket_sets.driving_teeth": [16, 15]}, "entries"),
        ({"model.efficiency_source": "map", "model.efficiency_map_file": "missing.csv"}, "no such efficiency map"),
    ],
)
def test_invalid_changes_are_rejected_and_change_nothing(graph: Graph, change: dict[str, Any], fragment: str) -> None:
    graph.start()
    expected = core(300.0, 100.0)
    graph.settle(expected)
    before = graph.probe.get_parameters(*change)
    result = graph.probe.set_parameters_atomically(**change)
    assert not result.successful
    assert fragment in result.reason
    assert graph.probe.get_parameters(*change) == before
    for topic in FLOAT_OUTPUTS:
        graph.outputs[topic].clear()
    graph.settle(expected)


def test_nan_and_inf_inputs_are_rejected(graph: Graph) -> None:
    graph.start()
    expected = core(300.0, 100.0)
    graph.settle(expected)
    graph.drive(None)  # the burst alone in the depth-10 queues: no good sample pushes one out
    for bad in (math.nan, math.inf, -math.inf, 1e9):
        graph.pub_speed.publish(Float64(data=bad))
        graph.pub_torque.publish(Float64(data=bad))
    status = graph.status(lambda s: s.level == DiagnosticStatus.ERROR)
    counts = values(status)
    assert int(counts["rejected engine/speed"]) == 4 and int(counts["rejected engine/torque"]) == 4
    assert "rejected" in status.message
    # Every output stayed finite and at the last good inputs' values.
    for topic, field in FLOAT_OUTPUTS.items():
        received = [m.data for m in graph.outputs[topic].messages]
        assert all(math.isfinite(x) for x in received)
        assert received[-1] == pytest.approx(getattr(expected, field), rel=1e-9)
    assert graph.process is not None and graph.process.alive()
    graph.settle(core(200.0, 50.0))


def test_stale_before_input_then_stale_inputs(graph: Graph) -> None:
    graph.start("-p", "input_timeout:=0.3")
    first = graph.status()
    assert first.level == DiagnosticStatus.STALE
    assert "waiting for engine speed and engine torque" in first.message
    assert not graph.outputs["wheel/torque"].messages  # nothing published before the first input
    graph.settle(core(300.0, 100.0))
    graph.drive(None)
    status = graph.status(lambda s: s.level == DiagnosticStatus.WARN and "stale" in s.message)
    assert "holding" in status.message
    # hold: the outputs go on at the last values
    graph.outputs["wheel/torque"].clear()
    wait_for(lambda: len(graph.outputs["wheel/torque"].messages) > 50, what="held outputs")
    assert graph.value("wheel/torque") == pytest.approx(core(300.0, 100.0).wheel_torque_Nm, rel=1e-9)


def test_stale_inputs_fade_the_torque(graph: Graph) -> None:
    graph.start("-p", "input_timeout:=0.2", "-p", "stale_input_action:=fade", "-p", "stale_fade_time:=0.3")
    graph.settle(core(300.0, 100.0))
    graph.drive(None)
    wait_for(lambda: graph.value("wheel/torque") == 0.0, what="torque faded to zero")
    assert graph.value("wheel/speed") == pytest.approx(120.0)
    assert "fading" in graph.status(lambda s: s.level == DiagnosticStatus.WARN).message


def test_sim_time_steps_with_the_clock(graph: Graph) -> None:
    graph.start("-p", "use_sim_time:=true")
    clock = graph.probe.publisher(Clock, "/clock")
    expected = core(300.0, 100.0)
    seconds = [0.0]

    def send() -> None:
        seconds[0] += 0.01
        clock.publish(Clock(clock=Time(sec=int(seconds[0]), nanosec=int(seconds[0] % 1 * 1e9))))
        graph.send(300.0, 100.0)

    graph.settle(expected, send)
    # The node steps only as /clock advances: the energy it has counted is
    # the power times the sim time it has seen, never the wall time.
    status = graph.status(lambda s: float(values(s).get("energy_in_J", "0")) > 0.0)
    graph.drive(None)
    energy = float(values(status)["energy_in_J"])
    assert energy <= expected.input_power_W * seconds[0] * 1.0001
    # Frozen once the node has stepped to the last clock the probe published.
    last_s = int(seconds[0]) + int(seconds[0] % 1 * 1e9) / 1e9
    frozen = graph.status(lambda s: float(values(s).get("sim_time_s", "nan")) == pytest.approx(last_s, abs=1e-6))
    time.sleep(1.5)
    assert float(values(graph.status())["energy_in_J"]) == float(values(frozen)["energy_in_J"])


def test_sensor_data_qos(graph: Graph) -> None:
    """qos_profile sensor_data: best effort both ways, so a best-effort
    subscriber hears the node and a best-effort publisher reaches it."""
    graph.start("-p", "qos_profile:=sensor_data")
    speed = graph.probe.publisher(Float64, "engine/speed", qos_profile_sensor_data)
    torque = graph.probe.publisher(Float64, "engine/torque", qos_profile_sensor_data)
    box = graph.probe.inbox(Float64, "wheel/torque", qos_profile_sensor_data)
    expected = core(300.0, 100.0)

    def send() -> None:
        speed.publish(Float64(data=300.0))
        torque.publish(Float64(data=100.0))

    graph.drive(send)
    wait_for(
        lambda: (m := box.last()) is not None and m.data == pytest.approx(expected.wheel_torque_Nm, rel=1e-9),
        15,
        "best-effort wheel torque",
    )
    # A reliable subscriber cannot match a best-effort publisher.
    assert not graph.outputs["wheel/torque"].messages


def test_descriptors_have_units_and_ranges(graph: Graph) -> None:
    graph.start()
    wait_for(lambda: graph.probe.get_parameters("rate_hz"), what="parameters")
    names = ["driving_teeth", "pitch", "efficiency.m2", "rate_hz", "input_timeout", "envelope.torque_min"]
    for name, d in zip(names, graph.probe.describe(*names), strict=True):
        assert d.description, name
        assert d.integer_range or d.floating_point_range, name
    rate = graph.probe.describe("rate_hz")[0]
    assert rate.read_only and "Hz" in rate.additional_constraints


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_clean_shutdown(graph: Graph, sig: int) -> None:
    process = graph.start()
    graph.settle(core(100.0, 50.0))
    assert process.stop(sig) == 0
    assert "Traceback" not in process.output()


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("-p", "driving_teeth:=-3"), "parameter 'driving_teeth'"),
        (("-p", "pitch:=1"), "parameter 'pitch'"),
        (("-p", "sprocket_set:=nope"), "sprocket_set: no set named 'nope'"),
    ],
)
def test_bad_start_exits_with_one_line(graph: Graph, args: tuple[str, ...], fragment: str) -> None:
    process = graph.start(*args)
    assert process.popen.wait(30) != 0
    lines = [line for line in process.output().splitlines() if line.strip()]
    assert len(lines) == 1 and fragment in lines[0], lines


def test_malformed_parameter_file(graph: Graph, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("chain_drive:\n  ros__parameters:\n    pitch: [1, 2\n")
    process = graph.start("--params-file", str(bad))
    assert process.popen.wait(30) == 2
    assert process.output().strip() == (
        f"chain_drive: cannot start: {bad}: not valid YAML at line 4, column 1: did not find expected ',' or ']'"
    )


def test_help() -> None:
    out = subprocess.run(
        [executable("chain_drive", "chain_drive_node"), "--help"],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert out.returncode == 0
    assert "engine/speed" in out.stdout and "sprocket_set" in out.stdout and "rate_hz [Hz] (read-only)" in out.stdout
