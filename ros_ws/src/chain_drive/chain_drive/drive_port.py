"""How the chain meets its graph: one port per drive mode (drive.mode, fixed
at start-up), each with its inputs, its stepper and its outputs, behind one
interface (:class:`DrivePort`); and the outputs both modes publish
(:class:`WheelOutputs`)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import ClassVar, Protocol

from builtin_interfaces.msg import Time
from chain_model_py.model import ChainResult
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.publisher import Publisher
from std_msgs.msg import Float64

from chain_model_py import ChainModel

from .diagnostics import Findings
from .held import HeldInput
from .ros_params import NodeConfig
from .sim import SimulationNode, Step


class DrivePort(Protocol):
    """One drive mode's side of the node."""

    mode: ClassVar[str]
    """"kinematic" or "coupled"."""
    startup_note: ClassVar[str]
    """What the start-up line says of the mode."""
    dynamic: ClassVar[bool]
    """A dynamic element between explicit models: a late tick of the own
    timer integrates at most steps.LATE_STEP_PERIODS periods."""
    wheel: WheelOutputs
    always: frozenset[Publisher]
    """Outputs published in lockstep whether or not anyone subscribes: the
    answers the partners and a conductor await."""

    def before_tick(self) -> bool:
        """On the own clock: False while the partners have not answered the
        last tick (the tick then waits, at most until the next one)."""
        ...

    def step(self, step: Step, now_ns: int) -> ChainResult | None:
        """Step on the held inputs; None when nothing was stepped (an input
        not yet come, or a held one the limits refuse)."""
        ...

    def publish(self, stamp: Time, active: frozenset[Publisher]) -> None:
        """The mode's outputs of the last step, but for wheel/wrench."""
        ...

    def answer_torque(self) -> float:
        """The torque wheel/wrench answers with, N*m."""
        ...

    def configure(self, config: NodeConfig) -> None: ...

    def set_model(self, model: ChainModel) -> None: ...

    def set_lash(self, extra_length_m: float | None) -> None:
        """The chain's extra length at the swingarm's angle (None: the
        parameter's); nothing in a mode without lash."""
        ...

    @property
    def lash_m(self) -> float | None: ...

    def reset(self) -> None:
        """Back to rest, the chain whole, energy totals zero."""
        ...

    def findings(self, now_ns: int) -> Findings:
        """The mode's values and verdicts for diagnostics."""
        ...

    def report_done(self) -> None:
        """A report went out: the peaks since the last one start anew."""
        ...

    @property
    def result(self) -> ChainResult | None:
        """The last step's model result (None before the first)."""
        ...


class WheelOutputs:
    """The outputs of both modes: wheel/torque, wheel/speed, wheel/twist,
    the chain/* floats, and wheel/wrench, each tick's last message, which a
    lockstep conductor awaits."""

    def __init__(self, node: SimulationNode) -> None:
        self._node = node
        out = node.outputs.add
        self.torque = out(Float64, "wheel/torque")
        self.speed = out(Float64, "wheel/speed")
        self.wrench = out(WrenchStamped, "wheel/wrench", answer=True)
        self.twist = out(TwistStamped, "wheel/twist")
        self.efficiency = out(Float64, "chain/efficiency")
        self.tension_efficiency = out(Float64, "chain/tension_efficiency")
        self.tight = out(Float64, "chain/tight_span_tension")
        self.slack = out(Float64, "chain/slack_span_tension")
        self.loss = out(Float64, "chain/loss_power")
        # Messages are filled in place each tick; publish() serialises at once.
        self.m = Float64()
        self._axis = "z"
        self._m_wrench = WrenchStamped()
        self._m_twist = TwistStamped()
        self.answer_torque = 0.0
        """The last wheel/wrench torque, to answer a tick nothing stepped."""

    def configure(self, config: NodeConfig) -> None:
        """Fresh stamped messages for the configured frame and axis: a reused
        message would keep the last value on an axis left behind."""
        self._axis = config.axis
        self._m_wrench = WrenchStamped()
        self._m_wrench.header.frame_id = config.wheel_frame_id
        self._m_twist = TwistStamped()
        self._m_twist.header.frame_id = config.wheel_frame_id

    def publish_floats(
        self, active: frozenset[Publisher], own: Iterable[tuple[Publisher, float]], r: ChainResult
    ) -> None:
        """The mode's own Float64 outputs and the chain/* ones, to the topics
        with subscribers; the one message is filled in place."""
        m = self.m
        for publisher, value in (
            *own,
            (self.efficiency, r.efficiency),
            (self.tension_efficiency, r.tension_efficiency),
            (self.tight, r.tight_tension_N),
            (self.slack, r.slack_tension_N),
            (self.loss, r.loss_power_W),
        ):
            if publisher in active:
                m.data = value
                publisher.publish(m)

    def publish_twist(self, active: frozenset[Publisher], stamp: Time, speed: float) -> None:
        if self.twist in active:
            t = self._m_twist
            t.header.stamp = stamp
            setattr(t.twist.angular, self._axis, speed)
            self.twist.publish(t)

    def publish_wrench(self, active: frozenset[Publisher], stamp_ns: int, torque: float) -> None:
        """wheel/wrench carrying ``torque`` (N*m, about the axis) stamped
        ``stamp_ns`` (ns), the tick's last message: in lockstep always (a
        conductor awaits it), else to its subscribers."""
        self.answer_torque = torque
        if self.wrench in active:
            w = self._m_wrench
            setattr(w.wrench.torque, self._axis, torque)
            self._node.outputs.answer(self.wrench, w, stamp_ns)


def input_findings(
    inputs: tuple[tuple[str, HeldInput], tuple[str, HeldInput]], config: NodeConfig, now_ns: int, fading: bool
) -> Findings:
    """The two inputs a mode steps on: the ones not yet come, their age and,
    stale, what is done about them (``fading``: the torque faded to zero)."""
    waiting = [name for name, held in inputs if not held.received]
    if waiting:
        return Findings(waiting=waiting)
    age = (now_ns - min(inputs[0][1].stamp_ns, inputs[1][1].stamp_ns)) * 1e-9
    stale = ""
    if age > config.input_timeout:
        action = "fading the torque to zero" if fading else "holding them"
        stale = f"inputs stale ({age:.2f} s > {config.input_timeout:g} s): {action}"
    return Findings([("input_age_s", f"{age:.3f}")], stale=stale)


def result_values(r: ChainResult) -> list[tuple[str, str]]:
    """The model result's values both modes report, after their own."""
    return [
        ("efficiency", f"{r.efficiency:.6g}"),
        ("tension_efficiency", f"{r.tension_efficiency:.6g}"),
        ("tight_span_tension_N", f"{r.tight_tension_N:.6g}"),
        ("slack_span_tension_N", f"{r.slack_tension_N:.6g}"),
        ("loss_power_W", f"{r.loss_power_W:.6g}"),
    ]


def flag_values(r: ChainResult) -> list[tuple[str, str]]:
    """Whether the result is extrapolated or limited, and why: the last values."""
    return [
        ("extrapolated", str(r.extrapolated).lower()),
        ("limited", str(r.limited).lower()),
        ("notes", "; ".join(r.notes)),
    ]
