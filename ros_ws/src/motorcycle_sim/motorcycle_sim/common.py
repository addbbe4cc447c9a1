"""What engine_sim and vehicle_sim share: parameters with descriptors and
validation on set, held and checked inputs, the clock they step on
(chain_drive.timing: own timer, paced by the chain, lockstep), diagnostics
at 1 Hz and a main() that ends cleanly on SIGINT and SIGTERM (the
conventions of chain_drive's node).  No physics here."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from chain_drive.cdr import stamp_of, vector_component
from chain_drive.input_types import InputTypeWatch
from chain_drive.node_params import ParameterTypeError, TypedNode, kind_of
from chain_drive.runtime import StartupError, run_node, shutting_down, user_args
from chain_drive.timing import CLOCK_QOS, TIMING_SPECS, LockstepGate, StampedInput, awaited_qos, lockstep_qos, set_stamp
from chain_model_py.specs import ParameterError, ParamSpec
from chain_model_py.steps import LATE_STEP_PERIODS, SimulationTime, Step, check_step_lengths
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.STALE)
RCLPY_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


@dataclass(frozen=True)
class Spec:
    """A parameter: default (its type is the parameter's), unit, description, range."""

    default: Any
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    read_only: bool = False

    def descriptor(self, name: str) -> ParameterDescriptor:
        d = ParameterDescriptor(
            name=name,
            description=self.description,
            additional_constraints=f"unit: {self.unit}" if self.unit else "",
            read_only=self.read_only,
        )
        if self.low is not None and self.high is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=self.low, to_value=self.high, step=0.0)]
        return d


def _spec(spec: ParamSpec) -> Spec:
    return Spec(spec.default, spec.description, spec.unit, spec.low, spec.high, spec.read_only)


NODE_SPECS: dict[str, Spec] = {
    **{name: _spec(spec) for name, spec in TIMING_SPECS.items()},
    "step_on_coupling": Spec(
        True,
        "paced: step when the chain's stamped torque arrives, by the time its stamps say, so that every model of "
        "the graph integrates chain_drive_node's time; the timer steps only until the first one comes (a model "
        "on its own), and a paced model stands still while the chain does. false: the timer alone. Ignored in "
        "lockstep",
        read_only=True,
    ),
    "axis": Spec(
        "z",
        "axis of the coupling wrench's torque that is read (chain_drive_node's axis; quote y on a command line)",
    ),
}
AXES = ("x", "y", "z")


class HeldInput:
    """The last accepted sample of a Float64 input, its range and counters."""

    __slots__ = ("check", "received", "rejected", "topic", "value")

    def __init__(self, topic: str, initial: float, check: Callable[[float], str | None]) -> None:
        self.topic = topic
        self.value = initial
        self.check = check
        self.received = 0
        self.rejected = 0


def within(low: Callable[[], float], high: Callable[[], float], unit: str) -> Callable[[float], str | None]:
    """A check that rejects non-finite values and values outside [low(), high()]."""

    def check(value: float) -> str | None:
        if not math.isfinite(value):
            return f"{value} is not finite"
        lo, hi = low(), high()
        if not lo <= value <= hi:
            return f"{value:g} {unit} is outside [{lo:g}, {hi:g}]"
        return None

    return check


def _plain(value: Any) -> Any:
    """rclpy hands arrays back as array.array; the models want tuples."""
    return value if isinstance(value, str | bool | int | float) else tuple(value)


class SimNode(TypedNode):
    """A model stepped with held inputs, on one of three clocks
    (chain_drive.timing): its own timer, paced by the chain's stamped torque
    (``COUPLING``'s wrench), or in lockstep once per /clock tick.

    Subclasses give the parameter table, build the model from the values
    (``_configure``, raising ValueError with the reason), step and publish
    (``_advance``, ``_publish``: the awaited output last, through
    ``publish_finite``) and add their diagnostics values (``_diagnostic_values``)."""

    TASK = "model"
    COUPLING: tuple[str, str] = ("", "")
    """The chain's torque on this model: its std_msgs/Float64 topic and its
    geometry_msgs/WrenchStamped one, which paces (and is awaited in lockstep)."""
    ANSWER = ""
    """The geometry_msgs/TwistStamped output (angular.<axis>) that the chain
    reads and a lockstep conductor awaits: each step's last message."""

    def __init__(self, name: str, specs: dict[str, Spec]) -> None:
        super().__init__(name)
        self._specs = {**NODE_SPECS, **specs}
        self._values: dict[str, Any] = {}
        self.warn_unknown_overrides({*self._specs, *RCLPY_PARAMETERS})
        for key, spec in self._specs.items():
            try:
                value = self.declare_typed(key, spec.default, spec.descriptor(key), kind_of(spec.default))
            except ParameterTypeError as exc:
                raise StartupError(str(exc)) from None
            except (ParameterException, TypeError, ValueError) as exc:
                raise StartupError(f"{key}: {str(exc).splitlines()[0]}") from None
            self._values[key] = _plain(value)
        try:
            self._check_step(self._values)
            self._configure(self._values, startup=True)
        except ValueError as exc:
            raise StartupError(str(exc)) from exc
        self._inputs: dict[str, HeldInput] = {}
        self._rejected_since_report = 0
        self._last_rejection = ""
        self._next_warning_s = 0.0
        self._ticks = 0
        self._nonfinite_outputs = 0
        self._nonfinite_since_report = 0
        self._lockstep = bool(self._values["lockstep"])
        self._paced = bool(self._values["step_on_coupling"]) and not self._lockstep
        self._kept = SimulationTime(float(self._values["max_step"]))
        """The time the model has integrated: the stamp of its outputs."""
        self._following = False
        """Whether the model follows the chain's stamps (paced, from the first one on)."""
        self._coupling_stamped = StampedInput(self.COUPLING[1])
        self._bad_clocks = 0
        self._time: Clock = self.get_clock()
        self._output_qos: QoSProfile | int = lockstep_qos() if self._lockstep else 10
        self._make_answer()
        self._p_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._on_post_set)
        self._gate: LockstepGate | None = None
        self._timer = None
        if self._lockstep:
            self._gate = LockstepGate(self._kept, (self._coupling_stamped,), self._lockstep_tick, self._resend)
            self.create_subscription(ClockMsg, "/clock", self._on_clock, CLOCK_QOS, raw=True)
            if not self.get_parameter("use_sim_time").value:
                self.get_logger().warning("lockstep without use_sim_time: the node's own clock stays wall time")
        else:
            self._timer = self.create_timer(1.0 / float(self._values["rate_hz"]), self._on_timer)
        self._input_types = InputTypeWatch(self, lambda: self.subscriptions)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=steady)

    # -- to be provided ------------------------------------------------------

    def _configure(self, values: dict[str, Any], startup: bool) -> None:
        raise NotImplementedError

    def _validate(self, values: dict[str, Any]) -> None:
        """Raise ValueError with the reason if the values cannot run."""
        raise NotImplementedError

    def _advance(self, dt: float) -> None:
        """Step the model by dt (s) on the held inputs."""
        raise NotImplementedError

    def _publish(self, stamp_ns: int) -> None:
        """Publish the model's state stamped ``stamp_ns`` (publish_finite, the awaited output last)."""
        raise NotImplementedError

    def _diagnostic_values(self) -> list[tuple[str, str]]:
        raise NotImplementedError

    def _waiting_for(self) -> list[str]:
        """The coupling inputs while none of them has arrived (diagnostics STALE)."""
        coupling = [s for s in self._inputs.values() if s.topic in self.COUPLING]
        return [s.topic for s in coupling] if all(s.received == 0 for s in coupling) else []

    # -- inputs and outputs --------------------------------------------------

    def held(self, topic: str, initial: float, check: Callable[[float], str | None]) -> HeldInput:
        """An input held and checked here, counted in diagnostics; its
        subscription calls ``accept``."""
        held = HeldInput(topic, initial, check)
        self._inputs[topic] = held
        return held

    def float_input(self, topic: str, initial: float, check: Callable[[float], str | None]) -> HeldInput:
        """A held std_msgs/Float64 input."""
        held = self.held(topic, initial, check)

        def on_msg(msg: Float64) -> None:
            self.accept(held, msg.data)

        self.create_subscription(Float64, topic, on_msg, 10)
        return held

    def coupling_input(self, initial: float, check: Callable[[float], str | None]) -> HeldInput:
        """The chain's torque: from COUPLING's WrenchStamped topic (torque
        about ``axis``), whose stamps pace the model or, in lockstep, answer
        for their tick; out of lockstep also from its Float64 topic, held."""
        topic, stamped = self.COUPLING
        # In lockstep an unstamped torque cannot say which tick it belongs to.
        held = self.held(topic, initial, check) if self._lockstep else self.float_input(topic, initial, check)
        wrench = self.held(stamped, initial, check)

        def on_wrench(data: bytes) -> None:
            try:
                t_ns = stamp_of(data, WrenchStamped)
            except RuntimeError as exc:  # rclpy's error for bytes that are not a WrenchStamped
                self.reject(wrench, f"undecodable message: {str(exc).splitlines()[0]}")
                return
            before = wrench.received
            try:
                self.accept(wrench, vector_component(data, WrenchStamped, 1, str(self._values["axis"])))
            except RuntimeError as exc:  # a stamp, but no wrench: its tick is answered, the torque held
                self.reject(wrench, f"undecodable message: {str(exc).splitlines()[0]}")
            accepted = wrench.received > before
            if self._gate is not None:
                self._coupling_stamped.offer(t_ns, wrench.value if accepted else None)
                self._gate.poke()
            elif accepted:
                held.value = wrench.value
                if self._paced:
                    self._follow(t_ns)

        # In lockstep transient local: the chain's first ticks reach a subscription matched late.
        self.create_subscription(
            WrenchStamped, stamped, on_wrench, awaited_qos(100) if self._lockstep else 100, raw=True
        )
        self._coupling_held = held
        return held

    def output(self, msg_type: type, topic: str) -> Any:
        """A publisher of the model's state: reliable, transient local in lockstep."""
        return self.create_publisher(msg_type, topic, self._output_qos)

    def float_output(self, topic: str) -> tuple[Any, Float64]:
        """A std_msgs/Float64 output and its message, filled in place."""
        return self.output(Float64, topic), Float64()

    def answer(self, speed_rad_s: float, stamp_ns: int) -> tuple[Any, Any, float]:
        """The ANSWER topic's publisher, message and value for publish_finite:
        ``speed_rad_s`` about ``axis``, stamped ``stamp_ns``."""
        msg = self._answer_msg
        set_stamp(msg.header.stamp, stamp_ns)
        setattr(msg.twist.angular, str(self._values["axis"]), speed_rad_s)
        return self._answer_pub, msg, speed_rad_s

    def _make_answer(self) -> None:
        self._answer_pub = self.output(TwistStamped, self.ANSWER)
        self._answer_msg = TwistStamped()
        self._answered: tuple[int, float] | None = None
        """The last answer published: its stamp and speed, to answer a repeated tick."""

    def accept(self, held: HeldInput, value: float) -> None:
        reason = held.check(value)
        if reason is not None:
            self.reject(held, reason)
            return
        held.value = value
        held.received += 1

    def reject(self, held: HeldInput, reason: str) -> None:
        held.rejected += 1
        self._rejected_since_report += 1
        self._last_rejection = f"{held.topic}: {reason}"
        now = time.monotonic()
        if now >= self._next_warning_s:  # throttled: one warning a second
            self._next_warning_s = now + 1.0
            self.get_logger().warning(f"rejected {self._last_rejection} (holding {held.value:g})")

    # -- the three clocks ----------------------------------------------------

    def _on_timer(self) -> None:
        # Paced, a stalled chain is waited for: stepping on without it would
        # drift from the time it keeps, the graph's one clock.
        now_ns = self._time.now().nanoseconds
        if now_ns == 0 or self._following:
            return
        # A late tick is integrated in sub-steps of at most one period, on the
        # held inputs, so that the model follows the clock's elapsed time.
        self._run(self._kept.advance(now_ns).dt_s, late_limit_periods=1.0)

    def _follow(self, t_ns: int) -> None:
        """Paced: a step to the chain's stamp ``t_ns`` on the torque it just
        sent; a gap of missed stamps (torques rejected) in sub-steps of at
        most one period, as on the own timer."""
        if not self._following:
            self._following = True
            self._kept.restart()  # the first stamp: from here on the chain's time, not a jump
        self._run(self._kept.follow(t_ns).dt_s, late_limit_periods=LATE_STEP_PERIODS)

    def _on_clock(self, data: bytes) -> None:
        assert self._gate is not None
        try:
            t_ns = stamp_of(data, ClockMsg)
        except RuntimeError:  # bytes that are not a Clock
            self._bad_clocks += 1
            return
        self._gate.on_clock(t_ns)

    def _lockstep_tick(self, t_ns: int, step: Step, previous_ns: int | None) -> None:
        """At the first tick the initial state, unstepped; then a step on the
        chain's torque stamped at the tick before."""
        if previous_ns is None:
            self._run(0.0)
            return
        value = self._coupling_stamped.value_at(previous_ns)
        if value is not None:
            self._coupling_held.value = value
        self._run(step.dt_s)

    def _run(self, dt_s: float, late_limit_periods: float | None = None) -> None:
        """Step by ``dt_s`` (nothing for 0), then publish; a step over
        ``late_limit_periods`` periods in sub-steps of at most one period."""
        rate = float(self._values["rate_hz"])
        late = late_limit_periods is not None and dt_s > late_limit_periods / rate
        substeps = math.ceil(dt_s * rate - 1e-6) if late else 1
        try:
            for _ in range(substeps if dt_s > 0.0 else 0):
                self._advance(dt_s / substeps)
            self._publish(self._kept.time_ns)
            self._ticks += 1
        except RuntimeError:  # publishing after a signal shut the context down
            if not shutting_down(self.context):
                raise

    def _resend(self) -> None:
        """The conductor repeated a tick already stepped: the answer last
        published, again."""
        if self._answered is None:
            return
        try:
            self._answer_pub.publish(self.answer(self._answered[1], self._answered[0])[1])
        except RuntimeError:
            if not shutting_down(self.context):
                raise

    def publish_finite(self, pairs: Sequence[tuple[Any, Any, float]]) -> bool:
        """Publish (publisher, message, value) in order, only if every value
        is finite: to the topics with subscribers (a write nobody reads costs
        about as much as the model's step), and always the answer."""
        if not all(math.isfinite(v) for _, _, v in pairs):
            self._nonfinite_outputs += 1
            self._nonfinite_since_report += 1
            return False
        answer = self._answer_pub
        for pub, msg, value in pairs:
            if pub is answer:
                self._answered = (self._kept.time_ns, value)  # the stamp _run gave it
                pub.publish(msg)
            elif pub.get_subscription_count() > 0:
                pub.publish(msg)
        return True

    # -- parameters ----------------------------------------------------------

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        values = dict(self._values)
        for p in parameters:
            if p.name in RCLPY_PARAMETERS:
                continue
            if p.name not in self._specs:
                return SetParametersResult(successful=False, reason=f"{p.name}: not a parameter of {self.get_name()}")
            values[p.name] = _plain(p.value)
        try:
            self._check_step(values)
            self._validate(values)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    @staticmethod
    def _check_step(values: dict[str, Any]) -> None:
        """The timing values (chain_drive.timing's rules) and the axis."""
        try:
            check_step_lengths(values)
        except ParameterError as exc:
            raise ValueError(f"{exc.key}: {exc.message}") from None
        if values["axis"] not in AXES:
            raise ValueError(f"axis: {values['axis']!r} is not one of x, y, z")

    def _on_post_set(self, parameters: list[Parameter]) -> None:
        changed = {p.name: _plain(p.value) for p in parameters if p.name in self._specs}
        if changed:
            self._values.update(changed)
            self._kept.configure(float(self._values["max_step"]), None)
            if "axis" in changed:  # a reused message would keep the value on the axis left behind
                self._answer_msg = TwistStamped()
            self._configure(self._values, startup=False)
            self.get_logger().info("parameters set: " + ", ".join(sorted(changed)))
        if any(p.name == "use_sim_time" for p in parameters) and self._timer is not None:
            # A timer made for the new time source (see chain_drive's node).
            self.destroy_timer(self._timer)
            self._kept.restart()
            self._timer = self.create_timer(1.0 / float(self._values["rate_hz"]), self._on_timer)

    # -- diagnostics ---------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        now_ns = self._time.now().nanoseconds
        try:
            self._input_types.check()
        except RuntimeError:  # the graph query after a signal shut the context down
            if not shutting_down(self.context):
                raise
            return
        gate = self._gate
        lockstep_waits = gate.waiting_for if gate is not None else []
        kv = [
            ("ticks", str(self._ticks)),
            ("clock", "lockstep" if self._lockstep else "paced by the chain" if self._following else "own timer"),
            *self._kept.diagnostic_values(now_ns),
            *self._diagnostic_values(),
            ("rejected_total", str(sum(s.rejected for s in self._inputs.values()))),
            *((f"rejected {s.topic}", str(s.rejected)) for s in self._inputs.values()),
            *((f"received {s.topic}", str(s.received)) for s in self._inputs.values()),
            ("last_rejection", self._last_rejection),
            ("nonfinite_outputs", str(self._nonfinite_outputs)),
            *self._input_types.diagnostic_values(),
        ]
        if gate is not None:
            kv += [
                ("lockstep_waiting_for", ", ".join(lockstep_waits)),
                ("lockstep_resends", str(gate.resends)),
                ("lockstep_skipped_ticks", str(gate.skipped)),
                ("undecodable_clocks", str(self._bad_clocks)),
            ]
        waiting = self._waiting_for()
        jumps = self._kept.jumps_since_report
        if self._rejected_since_report:
            level, message = ERROR, f"rejected {self._rejected_since_report} inputs: {self._last_rejection}"
        elif self._nonfinite_since_report:
            level, message = ERROR, f"{self._nonfinite_since_report} non-finite states not published"
        elif self._input_types.mismatches:
            level, message = WARN, self._input_types.message()
        elif jumps:
            level, message = WARN, f"clock jumped {jumps[-1]}: not integrated ({len(jumps)} jump(s) in the last report)"
        elif lockstep_waits:
            level, message = STALE, "lockstep: waiting for " + " and ".join(lockstep_waits)
        elif waiting:
            level, message = STALE, "waiting for " + " or ".join(waiting) + " (stepping with 0)"
        else:
            level, message = OK, "running"
        status = DiagnosticStatus(
            level=level,
            name=f"{self.get_name()}: {self.TASK}",
            message=message,
            hardware_id=self.get_name(),
            values=[KeyValue(key=k, value=v) for k, v in kv],
        )
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, now_ns)
        arr.status = [status]
        try:
            self._p_diag.publish(arr)
        except RuntimeError:
            if not shutting_down(self.context):
                raise
        self._rejected_since_report = 0
        self._nonfinite_since_report = 0
        jumps.clear()


def run(name: str, factory: Callable[[], SimNode], help_text: str, args: Sequence[str] | None = None) -> int:
    """main(): --help, start-up errors in one line, and a clean exit (0) on
    SIGINT and SIGTERM, as chain_drive_node does."""
    argv = list(sys.argv if args is None else args)
    own = user_args(argv)
    if "-h" in own or "--help" in own:
        sys.stdout.write(help_text)
        return 0
    return run_node(name, factory, argv)


def fmt(value: float) -> str:
    return f"{value:.9g}"
