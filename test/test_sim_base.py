"""The simulation-node base (chain_drive.sim) through the smallest node built
on it (test/sim_doubler.py: x in, gain * x out), a separate process over
real DDS on a private domain: parameters as the descriptors say, a refused
sample named with its reason in diagnostics, reports at 1 Hz, steps paced
by a partner's stamps, lockstep answers to /clock that wait for the
partner's answer of the tick before, and a clean end on SIGINT and SIGTERM."""

from __future__ import annotations

import itertools
import math
import signal
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from chain_drive.diagnostics import OK, STALE, WARN, Findings, verdict
from chain_drive.held import HeldInput, within
from chain_drive.raw_inputs import MAX_JOINT_STATE_BYTES, missing_fields, read_joint, read_vector
from chain_drive.timing import CLOCK_QOS, awaited_qos
from chain_model_py.steps import NS_PER_S, late_limit_s, substeps
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .ros_graph import Inbox, Probe, Process, next_status, ros_domain, wait_for

NODE = Path(__file__).resolve().parent / "sim_doubler.py"
STATUS = "doubler: double"


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def latest(box: Inbox[Float64]) -> float | None:
    msg = box.last()
    return None if msg is None else float(msg.data)


@pytest.fixture
def doubler(tmp_path: Path) -> Iterator[Callable[..., tuple[Process, Probe]]]:
    """doubler(*ros_args): the node and a probe on a private domain, both ended after the test."""
    started: list[tuple[Process, Probe]] = []
    with ros_domain() as domain:

        def start(*ros_args: str) -> tuple[Process, Probe]:
            args = [sys.executable, str(NODE), *(["--ros-args", *ros_args] if ros_args else [])]
            pair = (Process(args, domain, tmp_path / "doubler.log"), Probe(domain, target="/doubler"))
            started.append(pair)
            return pair

        try:
            yield start
        finally:
            for process, probe in started:
                process.stop()
                probe.close()


# -- the parts, on their own ----------------------------------------------------


def test_the_verdict_puts_errors_first_then_wrong_types_then_what_is_awaited() -> None:
    waiting = Findings(waiting=["x"], warnings=["far out"])
    assert verdict(waiting + Findings(errors=["broken"]), "t has a Float32 publisher", ["p"], ["back by 1 s"]) == (
        b"\x02",
        "broken",
    )
    assert verdict(waiting, "wrong", [], []) == (WARN, "wrong; waiting for x")
    assert verdict(waiting + Findings(waiting=["y"]), "", ["p"], []) == (STALE, "waiting for x and y")
    assert verdict(Findings(), "", ["p"], ["back by 1 s"]) == (STALE, "lockstep: waiting for p")
    jumped = verdict(Findings(stale="stale"), "", [], ["back by 1 s"])
    assert jumped == (WARN, "clock jumped back by 1 s: not integrated (1 jump(s) in the last report)")
    assert verdict(Findings(stale="stale", warnings=["w"]), "", [], []) == (WARN, "stale")
    assert verdict(Findings(warnings=["w", "v"]), "", [], []) == (WARN, "w; v")
    assert verdict(Findings(), "", [], []) == (OK, "running")


def test_a_held_input_keeps_its_last_good_sample_and_the_checks_say_why() -> None:
    check = within(lambda: -1.0, lambda: 2.0, "m")
    assert check(2.0) is None and check(math.nan) == "nan is not finite"
    assert check(2.5) == "2.5 m is outside [-1, 2]"
    held = HeldInput("x", 0.5, check)
    held.hold(1.5, 7, 3)
    assert (held.value, held.stamp_ns, held.header_ns, held.received) == (1.5, 7, 3, 1)


def test_raw_inputs_read_a_joint_by_name_and_a_stamped_vector_or_say_why() -> None:
    msg = JointState(name=["a", "b"], velocity=[1.0, 2.0])
    msg.header.stamp = Time(sec=3, nanosec=4)
    data = serialize_message(msg)
    found = read_joint(data, "b")
    assert not isinstance(found, str) and found[1] == 1 and found[0].velocity[1] == 2.0
    assert read_joint(data, "")[1] == 0
    assert read_joint(data, "c") == "no joint 'c' in the message"
    assert read_joint(b"\x00" * (MAX_JOINT_STATE_BYTES + 1), "").startswith("message of 16385 bytes")  # type: ignore[union-attr]
    assert str(read_joint(b"\x00\x01", "")).startswith("undecodable message")
    assert missing_fields(("velocity",)) == "message has no velocity for the joint"
    assert missing_fields(("velocity", "effort")) == "message has neither velocity nor effort for the joint"
    twist = TwistStamped()
    twist.header.stamp = Time(sec=1, nanosec=2)
    twist.twist.angular.y = 5.0
    assert read_vector(serialize_message(twist), TwistStamped, 1, "y") == (NS_PER_S + 2, 5.0)


def test_the_step_rules_limit_a_dynamic_late_tick_and_sub_step_a_long_one() -> None:
    assert late_limit_s(True, False, 1000.0) == 1.5e-3
    assert late_limit_s(True, True, 1000.0) is None and late_limit_s(False, False, 1000.0) is None
    assert substeps(1e-3, 1000.0, 1.0) == 1 and substeps(3.5e-3, 1000.0, 1.0) == 4
    assert substeps(3.5e-3, 1000.0, None) == 1 and substeps(1.4e-3, 1000.0, 1.5) == 1


# -- the node over DDS ------------------------------------------------------------


@pytest.mark.ros
def test_a_node_on_the_base_describes_its_parameters_rejects_with_a_reason_and_reports_at_1_hz(
    doubler: Callable[..., tuple[Process, Probe]],
) -> None:
    process, probe = doubler("-p", "rate_hz:=100.0")
    diagnostics: Inbox[DiagnosticArray] = probe.inbox(DiagnosticArray, "/diagnostics")
    y: Inbox[Float64] = probe.inbox(Float64, "y")
    x = probe.publisher(Float64, "x")
    first = next_status(diagnostics, STATUS, lambda s: True, 20)
    assert (first.level, first.message) == (STALE, "waiting for x")
    gain, rate = probe.describe("gain", "rate_hz")
    assert (gain.floating_point_range[0].from_value, gain.floating_point_range[0].to_value) == (0.0, 10.0)
    assert (
        rate.read_only
        and rate.floating_point_range[0].to_value == 10000.0
        and "unit: Hz" in rate.additional_constraints
    )
    (result,) = probe.set_parameters(gain=11.0)
    assert not result.successful  # outside the descriptor's range
    (result,) = probe.set_parameters(gain=3.0)
    assert not result.successful and result.reason == "gain: 3 is unlucky"
    (result,) = probe.set_parameters(max_step=0.01)
    assert not result.successful and "under two tick periods" in result.reason
    assert probe.set_parameters(gain=2.5)[0].successful
    wait_for(lambda: probe.node.count_subscribers("x") > 0, 10, "the node subscribed to x")
    wait_for(lambda: x.publish(Float64(data=4.0)) or latest(y) == 10.0, 10, "y = 10")
    x.publish(Float64(data=1e6))
    bad = next_status(diagnostics, STATUS, lambda s: s.level == DiagnosticStatus.ERROR, 10)
    assert bad.message == "rejected 1 inputs: x: 1e+06 m is outside [-100, 100]"
    assert values(bad)["rejected x"] == "1" and values(bad)["x"] == "4"
    assert latest(y) == 10.0  # held: the good sample
    next_status(diagnostics, STATUS, lambda s: s.level == OK, 5)
    w = probe.publisher(JointState, "w")
    wait_for(lambda: probe.node.count_subscribers("w") > 0, 10, "the node subscribed to w")
    w.publish(JointState(name=["v", "w"], position=[0.5, 0.25]))
    wait_for(lambda: latest(y) == 10.25, 10, "y = 10.25, with w's position")
    w.publish(JointState(name=["w"], velocity=[1.0]))
    bad = next_status(diagnostics, STATUS, lambda s: s.level == DiagnosticStatus.ERROR, 10)
    assert bad.message == "rejected 1 inputs: w: message has no position for the joint"
    assert values(bad)["rejected_total"] == "2" and values(bad)["received w"] == "2"
    next_status(diagnostics, STATUS, lambda s: s.level == OK, 5)
    # The reports go on, stamped with the node's clock (wall time here).  Their
    # period on a loaded host is make bench's figure (flood_diag_gap_max_s), not this test's.
    seen = diagnostics.count()
    wait_for(lambda: diagnostics.count() >= seen + 3, 10, "three more reports")
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in diagnostics.messages[seen:]]
    assert all(b > a for a, b in itertools.pairwise(stamps))
    assert process.stop(signal.SIGINT) == 0
    assert "Traceback" not in process.output() and "rejected x: 1e+06" in process.output()


def stamp(t_ns: int) -> Time:
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def wrench(t_ns: int, torque: float) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp = stamp(t_ns)
    msg.wrench.torque.x = torque
    return msg


@pytest.mark.ros
def test_a_node_on_the_base_is_paced_by_its_couplings_stamps(doubler: Callable[..., tuple[Process, Probe]]) -> None:
    process, probe = doubler("-p", "rate_hz:=100.0", "-p", "axis:=x")
    diagnostics: Inbox[DiagnosticArray] = probe.inbox(DiagnosticArray, "/diagnostics")
    u = probe.publisher(WrenchStamped, "u_stamped", 100)
    next_status(diagnostics, STATUS, lambda s: values(s)["clock"] == "own timer", 20)
    wait_for(lambda: probe.node.count_subscribers("u_stamped") > 0, 10, "the node subscribed to u_stamped")
    for i in range(3):
        u.publish(wrench(5 * NS_PER_S + i * 10_000_000, 0.5))
    status = next_status(diagnostics, STATUS, lambda s: values(s)["sim_time_s"] == "5.02", 10)
    assert values(status)["clock"] == "paced" and values(status)["u"] == "0.5"
    assert float(values(status)["integral"]) == pytest.approx(0.5 * 0.02, rel=1e-12)  # stepped as the stamps say
    assert process.stop(signal.SIGTERM) == 0
    assert "Traceback" not in process.output()


@pytest.mark.ros
def test_a_node_on_the_base_answers_each_lockstep_tick_and_repeats_a_repeated_one(
    doubler: Callable[..., tuple[Process, Probe]],
) -> None:
    process, probe = doubler("-p", "lockstep:=true", "-p", "use_sim_time:=true", "-p", "axis:=x")
    answers: Inbox[TwistStamped] = probe.inbox(TwistStamped, "y_stamped", awaited_qos(100))
    diagnostics: Inbox[DiagnosticArray] = probe.inbox(DiagnosticArray, "/diagnostics")
    clock = probe.publisher(Clock, "/clock", CLOCK_QOS)
    x = probe.publisher(Float64, "x")
    u = probe.publisher(WrenchStamped, "u_stamped", awaited_qos(100))
    wait_for(
        lambda: all(probe.node.count_subscribers(t) > 0 for t in ("/clock", "x", "u_stamped")), 20, "subscriptions"
    )
    wait_for(lambda: probe.node.count_publishers("y_stamped") > 0, 10, "the answer's publisher")
    x.publish(Float64(data=1.5))
    next_status(diagnostics, STATUS, lambda s: values(s)["x"] == "1.5", 10)

    def tick(t_ns: int, send: bool = True) -> TwistStamped:
        if send:
            clock.publish(Clock(clock=stamp(t_ns)))
        return wait_for(
            lambda: next((a for a in answers.messages if a.header.stamp.nanosec == t_ns % NS_PER_S), None),
            10,
            f"the answer to {t_ns}",
        )

    first = tick(NS_PER_S)
    assert (first.twist.angular.x, first.twist.linear.x) == (3.0, 0.0)  # the first tick: nothing stepped
    u.publish(wrench(NS_PER_S, 0.5))  # the partner's answer to the first tick
    second = tick(NS_PER_S + 10_000_000)
    assert second.twist.angular.x == 3.5 and second.twist.linear.x == pytest.approx(0.01, abs=1e-12)
    clock.publish(Clock(clock=stamp(NS_PER_S + 20_000_000)))
    waits = next_status(diagnostics, STATUS, lambda s: values(s)["lockstep_waiting_for"] == "u_stamped", 10)
    assert (waits.level, waits.message) == (STALE, "lockstep: waiting for u_stamped")
    u.publish(wrench(NS_PER_S + 10_000_000, -0.5))
    third = tick(NS_PER_S + 20_000_000, send=False)  # the pending tick goes once its partner answered
    assert third.twist.angular.x == 2.5 and third.twist.linear.x == pytest.approx(0.02, abs=1e-12)
    count = answers.count()
    clock.publish(Clock(clock=Time(sec=1, nanosec=20_000_000)))  # a conductor repeats a tick it missed the answer of
    wait_for(lambda: answers.count() > count, 10, "the answer again")
    assert answers.last().header.stamp.nanosec == 20_000_000  # type: ignore[union-attr]
    status = next_status(diagnostics, STATUS, lambda s: values(s)["lockstep_resends"] == "1", 10)
    assert values(status)["clock"] == "lockstep" and values(status)["ticks"] == "3"
    # A tick whose outputs are not finite is not answered; its repeat resends
    # the last answer as it was sent, not the message the refused tick filled.
    x.publish(Float64(data=13.0))
    next_status(diagnostics, STATUS, lambda s: values(s)["x"] == "13", 10)
    u.publish(wrench(NS_PER_S + 20_000_000, 0.0))
    clock.publish(Clock(clock=stamp(NS_PER_S + 30_000_000)))
    next_status(diagnostics, STATUS, lambda s: values(s)["nonfinite_outputs"] == "1", 10)
    count = answers.count()
    clock.publish(Clock(clock=stamp(NS_PER_S + 30_000_000)))
    wait_for(lambda: answers.count() > count, 10, "the last answer again")
    resent = answers.last()
    assert resent is not None and resent.header.stamp.nanosec == 20_000_000
    assert (resent.twist.angular.x, resent.twist.linear.x) == (third.twist.angular.x, third.twist.linear.x)
    assert process.stop(signal.SIGTERM) == 0
    assert "Traceback" not in process.output()
