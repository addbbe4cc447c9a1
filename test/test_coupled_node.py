"""chain_drive_node in coupled mode (drive.mode coupled) over real DDS: the
engine speed and the hub speed in, the chain's torque on each side out.

The oracle is physics, not the core's CoupledDrive: with the chain held at
a constant stretch x (the sprockets at the exact ratio after a slip has
stretched it), the chain force is k (x - s/2), the load torque C_p solves
F r_p = eta_T(w_p, C_p) C_p (eq. 3-4 with kinematic radii r = N p / 2 pi),
and the hub sees the kinematic model's wheel torque at (w_p, C_p)."""

from __future__ import annotations

import math
import subprocess
from functools import partial
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from chain_model_py import ChainModel, ChainParams

from .node_graph import PATIENT, Graph, values
from .ros_graph import Inbox, executable, wait_for

pytestmark = pytest.mark.ros

PARAMS = ChainParams.defaults()
MODEL = ChainModel(PARAMS)
W_P = 250.0
"""Engine speed, rad/s: inside the fitted envelope."""
W_HUB = W_P * PARAMS.driving_teeth / PARAMS.driven_teeth
"""The hub speed at the exact ratio (100 rad/s on 16/40): the stretch stays."""
SLIP = 0.01
"""Hub speed short of the ratio while stretching, rad/s: about 1 mm/s of
chain, 10 kN/s of force on the default 10 MN/m chain."""
COUPLED_OUTPUTS = ("engine/load_torque", "chain/stretch", "chain/force")


def kinematic_radius(teeth: int) -> float:
    """One revolution moves N pitches of chain: r = N p / (2 pi)."""
    return teeth * PARAMS.pitch_m / (2.0 * math.pi)


class CoupledGraph:
    """The graph's engine speed and a hub speed, and the coupled outputs."""

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        self.pub_hub = graph.probe.publisher(Float64, "hub/speed")
        self.hub_speed = W_HUB
        self.outputs: dict[str, Inbox[Float64]] = {t: graph.probe.inbox(Float64, t) for t in COUPLED_OUTPUTS}
        self.load_wrench = graph.probe.inbox(WrenchStamped, "engine/load_wrench")

    def send(self) -> None:
        self.graph.pub_speed.publish(Float64(data=W_P))
        self.pub_hub.publish(Float64(data=self.hub_speed))

    def value(self, topic: str) -> float | None:
        box = self.outputs.get(topic) or self.graph.outputs[topic]
        msg = box.last()
        return None if msg is None else msg.data

    def stretch_to(self, force_N: float) -> None:
        """Let the hub lag (or lead, for a negative force) until the chain
        force passes ``force_N``, then hold the exact ratio, which holds the
        stretch; returns once the stretch has stayed for 20 samples."""
        self.hub_speed = W_HUB - math.copysign(SLIP, force_N)
        self.graph.drive(self.send)
        wait_for(partial(self.force_past, force_N), 30, f"a chain force past {force_N} N")
        self.hub_speed = W_HUB
        self.hold()

    def force_past(self, force_N: float) -> bool:
        f = self.value("chain/force")
        return f is not None and (f - force_N) * force_N >= 0.0

    def hold(self, tolerance_m: float = 1e-12) -> None:
        stretch = self.outputs["chain/stretch"]

        def held() -> bool:
            recent = [m.data for m in stretch.messages[-20:]]
            return len(recent) == 20 and max(recent) - min(recent) <= tolerance_m

        stretch.clear()
        wait_for(held, 15, "a constant stretch")


def test_constant_stretch_gives_the_kinematic_model_at_the_load_torque(graph: Graph) -> None:
    graph.start("-p", "drive.mode:=coupled", *PATIENT)
    drive = CoupledGraph(graph)
    first = graph.status()
    assert first.level == DiagnosticStatus.STALE
    assert first.message == "waiting for engine speed and hub speed"
    graph.drive(lambda: graph.pub_speed.publish(Float64(data=W_P)))
    graph.status(lambda s: s.message == "waiting for hub speed")
    assert not graph.outputs["wheel/torque"].messages  # nothing stepped before both speeds

    drive.stretch_to(2000.0)
    load, x, force = (drive.value(t) for t in COUPLED_OUTPUTS)
    assert x is not None and force is not None and load is not None
    q = PARAMS.drive
    # The span is taut and at rest: the spring alone, beyond half the lash.
    assert force == pytest.approx(q.chain_stiffness * (x - 0.5 * PARAMS.lash_m), rel=1e-9)
    # Eq. 3-4 with kinematic radii: F r_p = eta_T(w_p, C_p) C_p.
    kinematic = MODEL.evaluate(W_P, load)
    r_p = kinematic_radius(PARAMS.driving_teeth)
    assert force * r_p == pytest.approx(kinematic.tension_efficiency * load, rel=1e-9)
    # The hub sees the kinematic mode at (w_p, C_p), and the chain topics say so.
    assert graph.value("wheel/torque") == pytest.approx(kinematic.wheel_torque_Nm, rel=1e-12)
    assert graph.value("wheel/speed") == W_HUB
    # One force: the spans differ by the chain force.
    assert graph.value("chain/tight_span_tension") == pytest.approx(kinematic.slack_tension_N + force, rel=1e-12)
    for topic, field in (
        ("chain/slack_span_tension", "slack_tension_N"),
        ("chain/efficiency", "efficiency"),
        ("chain/tension_efficiency", "tension_efficiency"),
        ("chain/loss_power", "loss_power_W"),
    ):
        assert graph.value(topic) == pytest.approx(getattr(kinematic, field), rel=1e-12), topic
    wrench = wait_for(drive.load_wrench.last, what="engine/load_wrench")
    assert wrench.header.frame_id == "engine_sprocket"
    assert wrench.wrench.torque.z == pytest.approx(load, rel=1e-12)
    twist = wait_for(graph.twist.last, what="wheel/twist")
    assert twist.twist.angular.z == W_HUB

    graph.diagnostics.clear()  # a report from the constant stretch
    status = graph.status()
    kv = values(status)
    assert status.level == DiagnosticStatus.OK, status.message
    assert kv["mode"] == "coupled" and kv["lash_state"] == "taut forward"
    assert float(kv["stretch_m"]) == pytest.approx(x, rel=1e-5)
    assert float(kv["chain_force_N"]) == pytest.approx(force, rel=1e-5)
    assert float(kv["stored_energy_J"]) == pytest.approx(0.5 * force**2 / q.chain_stiffness, rel=1e-5)
    assert float(kv["over_rated_s"]) == 0.0
    # The books: what the engine put in went to the hub, the losses and the spring.
    books = {k: float(v) for k, v in kv.items() if k.startswith("energy_") or k == "stored_energy_J"}
    spent = sum(v for k, v in books.items() if k != "energy_in_J")
    assert books["energy_in_J"] > 0.0
    assert spent == pytest.approx(books["energy_in_J"], rel=1e-4)


def test_a_cush_drive_at_rest_carries_the_kinematic_wheel_torque(graph: Graph) -> None:
    """Switched on at runtime: the rear sprocket settles on the hub's speed,
    and the cush drive's twist carries the wheel torque (Hooke, beyond half
    the free play)."""
    graph.start("-p", "drive.mode:=coupled")
    drive = CoupledGraph(graph)
    drive.stretch_to(1500.0)
    k_h, play = 4000.0, 0.02
    result = graph.probe.set_parameters(**{"drive.cush_stiffness": k_h, "drive.cush_free_play": play})
    assert all(r.successful for r in result), [r.reason for r in result]
    drive.stretch_to(2500.0)
    drive.hold(1e-10)
    load, hub = drive.value("engine/load_torque"), graph.value("wheel/torque")
    assert load is not None and hub is not None
    kinematic = MODEL.evaluate(W_P, load)
    assert hub == pytest.approx(kinematic.wheel_torque_Nm, rel=1e-6)
    graph.diagnostics.clear()
    kv = values(graph.status())
    assert float(kv["cush_twist_rad"]) == pytest.approx(hub / k_h + 0.5 * play, rel=1e-4)
    assert float(kv["sprocket_speed_rad_s"]) == pytest.approx(W_HUB, rel=1e-6)
    assert float(kv["energy_lost_cush_J"]) > 0.0  # its damping worked while it settled


def test_over_the_rated_load_is_an_error_and_the_node_runs_on(graph: Graph) -> None:
    # The chain pulls past 1500 N (a tight span from about 1750 N, more on a
    # busy host, whose probe reads the force late); once it is held there the
    # rating goes to three quarters of the tight span held: over the rating,
    # under the twice the rating that breaks it, however far the stretch went.
    graph.start("-p", "drive.mode:=coupled")
    drive = CoupledGraph(graph)
    drive.stretch_to(1500.0)
    tight = graph.value("chain/tight_span_tension")
    assert tight is not None and tight > 1500.0
    rated = float(round(0.75 * tight))
    assert graph.probe.set_parameters(**{"drive.rated_tensile_load": rated})[0].successful
    assert graph.value("chain/tight_span_tension") == pytest.approx(tight, rel=1e-6)  # held: the same span
    first = graph.status(lambda s: s.level == DiagnosticStatus.ERROR)
    assert f"over the rated tensile load of {rated:g} N" in first.message
    later = graph.status(lambda s: float(values(s)["over_rated_s"]) > float(values(first)["over_rated_s"]))
    assert later.level == DiagnosticStatus.ERROR
    assert graph.process is not None and graph.process.alive()
    # Slack again: the error clears and the time over the rating stops growing.
    # 0.2 mm/s: 15 s from slack forward to taut in reverse, however late the probe reads.
    drive.hub_speed = W_HUB + 0.2 * SLIP
    wait_for(lambda: drive.value("chain/force") == 0.0, 30, "a slack chain")
    drive.hub_speed = W_HUB
    drive.hold()
    assert drive.value("engine/load_torque") == 0.0
    calm = graph.status(lambda s: s.level != DiagnosticStatus.ERROR and values(s)["lash_state"] == "slack")
    after = graph.status(lambda s: values(s)["ticks"] != values(calm)["ticks"])
    assert after.level != DiagnosticStatus.ERROR
    assert values(after)["over_rated_s"] == values(calm)["over_rated_s"]


def test_the_mode_is_read_only(graph: Graph) -> None:
    graph.start("-p", "drive.mode:=coupled")
    result = graph.probe.set_parameters(**{"drive.mode": "kinematic"})[0]
    assert not result.successful
    assert "read-only" in result.reason
    assert graph.probe.get_parameters("drive.mode") == ["coupled"]
    # The dynamic parameters change at runtime, and the stretch carries on.
    drive = CoupledGraph(graph)
    drive.stretch_to(1500.0)
    assert graph.probe.set_parameters(**{"drive.chain_stiffness": 2.0e7})[0].successful
    wait_for(lambda: (f := drive.value("chain/force")) is not None and f > 2500.0, what="the stiffer chain's force")


def test_nan_and_inf_hub_speeds_are_rejected(graph: Graph) -> None:
    graph.start("-p", "drive.mode:=coupled")
    drive = CoupledGraph(graph)
    graph.drive(drive.send)
    wait_for(lambda: graph.value("wheel/speed") == W_HUB, what="the hub speed on wheel/speed")
    graph.drive(None)  # the burst alone in the depth-10 queue: no good sample pushes one out
    for bad in (math.nan, math.inf, -math.inf, 1e9):
        drive.pub_hub.publish(Float64(data=bad))
    status = graph.status(lambda s: s.level == DiagnosticStatus.ERROR)
    assert int(values(status)["rejected hub/speed"]) == 4
    assert "rejected" in status.message and "hub/speed" in values(status)["last_rejection"]
    for topic in ("wheel/speed", "wheel/torque", "chain/tight_span_tension"):
        assert all(math.isfinite(m.data) for m in graph.outputs[topic].messages), topic
    assert all(m.data == W_HUB for m in graph.outputs["wheel/speed"].messages)
    for topic in COUPLED_OUTPUTS:
        assert all(math.isfinite(m.data) for m in drive.outputs[topic].messages), topic
    assert graph.process is not None and graph.process.alive()
    graph.status(lambda s: s.level != DiagnosticStatus.ERROR)


def endpoints(graph: Graph, topic: str, kind: str) -> list[Any]:
    """The node's publishers or subscriptions on ``topic``, as discovered."""
    node = graph.probe.node
    found = node.get_publishers_info_by_topic(topic) if kind == "pub" else node.get_subscriptions_info_by_topic(topic)
    return [e for e in found if e.node_name == "chain_drive"]


def test_hub_joint_state_engine_twist_and_the_topics_of_the_mode(graph: Graph) -> None:
    graph.start(
        "-p",
        "drive.mode:=coupled",
        "-p",
        "hub_joint:=rear_hub",
        "-p",
        "engine_frame_id:=countershaft",
        "-p",
        "axis:='y'",
    )
    drive = CoupledGraph(graph)
    twist = graph.probe.publisher(TwistStamped, "engine/twist")
    hub = graph.probe.publisher(JointState, "hub/joint_state")

    def send() -> None:
        t = TwistStamped()
        t.twist.angular.y = W_P
        twist.publish(t)
        hub.publish(JointState(name=["front", "rear_hub"], velocity=[1.0, W_HUB - SLIP]))

    graph.drive(send)
    wait_for(lambda: (f := drive.value("chain/force")) is not None and f > 0.0, 30, "a taut chain")
    assert graph.value("wheel/speed") == W_HUB - SLIP
    wrench = wait_for(
        lambda: (m := drive.load_wrench.last()) is not None and m.wrench.torque.y > 0.0 and m, what="load wrench"
    )
    assert wrench.header.frame_id == "countershaft" and wrench.wrench.torque.z == 0.0
    # A JointState without the hub joint's velocity is refused.
    graph.drive(None)
    hub.publish(JointState(name=["rear_hub"], effort=[5.0]))
    status = graph.status(lambda s: s.level == DiagnosticStatus.ERROR)
    assert values(status)["last_rejection"] == "hub/joint_state: message has no velocity for the joint"
    # Coupled mode takes no engine torque and writes no wheel/joint_state.
    wait_for(lambda: endpoints(graph, "/hub/speed", "sub"), what="the node's hub/speed subscription")
    assert not endpoints(graph, "/engine/torque", "sub") and not endpoints(graph, "/engine/wrench", "sub")
    assert not endpoints(graph, "/wheel/joint_state", "pub")


def test_kinematic_mode_has_no_coupled_topics(graph: Graph) -> None:
    graph.start()
    drive = CoupledGraph(graph)
    graph.drive(lambda: graph.send(300.0, 100.0))
    wait_for(lambda: graph.value("wheel/torque") is not None, what="wheel torque")
    wait_for(lambda: endpoints(graph, "/wheel/joint_state", "pub"), what="the node's wheel/joint_state")
    for topic in ("/engine/load_torque", "/engine/load_wrench", "/chain/stretch", "/chain/force"):
        assert not endpoints(graph, topic, "pub"), topic
    assert not endpoints(graph, "/hub/speed", "sub") and not endpoints(graph, "/hub/joint_state", "sub")
    assert all(not box.messages for box in drive.outputs.values())
    status = graph.status(lambda s: "ticks" in values(s))
    assert "mode" not in values(status) and "lash_state" not in values(status)


def test_help_says_which_topics_each_mode_uses() -> None:
    out = subprocess.run(
        [executable("chain_drive", "chain_drive_node"), "--help"],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert out.returncode == 0
    for text in ("hub/speed", "engine/load_torque", "chain/stretch", "drive.mode", "hub_joint", "engine_frame_id"):
        assert text in out.stdout, text


def test_partners_that_hold_the_wrong_speed_break_the_chain_and_the_node_stays_bounded(graph: Graph) -> None:
    """An engine model at 250 rad/s and a vehicle model holding the hub at
    rest stretch the chain without end: it parts past twice the rated
    tensile load, the torques stay under the breaking load's and then fall
    to zero, diagnostics say ERROR with the reason until ~/reset or a
    parameter change repairs it.  Never a 1e10 N*m."""
    graph.start("-p", "drive.mode:=coupled")
    coupled = CoupledGraph(graph)
    coupled.hub_speed = 0.0
    graph.drive(coupled.send)
    broken = graph.status(lambda s: "the chain broke" in s.message, timeout=30)
    assert broken.level == DiagnosticStatus.ERROR and "~/reset" in broken.message
    assert values(broken)["broken"].startswith("the chain broke")
    breaking = 2.0 * PARAMS.drive.rated_tensile_load
    wait_for(lambda: coupled.value("engine/load_torque") == 0.0, 10, "no load once it has parted")
    loads = [m.data for m in coupled.outputs["engine/load_torque"].messages]
    hub = [m.data for m in graph.outputs["wheel/torque"].messages]
    assert all(math.isfinite(v) for v in loads + hub)
    # T_t <= breaking: C_p = F r_p / eta_T with F <= T_t and eta_T >= 0.9 here, and the hub at most F r_c.
    assert max(abs(v) for v in loads) <= breaking * kinematic_radius(16) / 0.9
    assert max(abs(v) for v in hub) <= breaking * kinematic_radius(40)
    # Repaired by ~/reset once the partners agree again, and by a parameter change.
    coupled.hub_speed = W_HUB
    graph.diagnostics.clear()
    graph.status(lambda s: float(values(s)["hub_speed_rad_s"]) == W_HUB)  # the node holds the agreeing speed
    answer = graph.probe.call(Trigger, "/chain_drive/reset", Trigger.Request())
    assert answer.success and "whole" in answer.message
    graph.status(lambda s: values(s).get("broken") == "" and "broke" not in s.message)
    coupled.hub_speed = 0.0
    graph.status(lambda s: "the chain broke" in s.message, timeout=30)
    coupled.hub_speed = W_HUB
    graph.diagnostics.clear()
    graph.status(lambda s: float(values(s)["hub_speed_rad_s"]) == W_HUB)
    assert graph.probe.set_parameters(**{"drive.chain_damping": 2100.0})[0].successful
    graph.status(lambda s: values(s).get("broken") == "" and "broke" not in s.message)
