"""The simulation-node base of the workspace: a model stepped on held inputs
and published, with every convention of its nodes in one place.

- parameters from spec tables (:func:`spec`), with descriptors
  (chain_drive.descriptors), validated as a whole on every set;
- held inputs, checked and counted, served or polled by the tick
  (chain_drive.polled), stamped vectors and the one JointState reader
  (chain_drive.raw_inputs), every refusal with its reason
  (chain_drive.rejections);
- one of three clocks (chain_drive.ticker): its own timer, paced by a
  partner's stamps, or lockstep on /clock, with the awaited answers last;
- diagnostics at 1 Hz, ``<node>: <TASK>`` (chain_drive.diagnostics);
- :func:`run`, a main() that ends cleanly on SIGINT and SIGTERM.

A subclass gives its parameter table and provides :meth:`configure`,
:meth:`validate`, :meth:`advance` and :meth:`findings`."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from chain_model_py.specs import ParameterError, ParamSpec
from chain_model_py.steps import SimulationTime, Step, check_step_lengths, late_limit_s
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .cdr import AXES
from .descriptors import RCLPY_PARAMETERS, descriptor, to_ros_value
from .diagnostics import ERROR, OK, STALE, WARN, DiagnosticsPublisher, Findings, verdict
from .held import Check, HeldInput, within
from .input_types import InputTypeWatch
from .node_params import ParameterTypeError, TypedNode, kind_of
from .polled import MAX_INPUT_SAMPLES_PER_TICK, Handler, InputRates, PolledInput, never_called, take_all, with_depth
from .raw_inputs import missing_fields, read_joint, read_stamp, read_vector
from .rejections import Rejections
from .runtime import StartupError, run_node, shutting_down, user_args
from .ticker import Ticker
from .timing import TIMING_SPECS, StampedInput, awaited_qos, lockstep_qos, set_stamp, stamp_ns

__all__ = [
    "BASE_SPECS",
    "ERROR",
    "OK",
    "PACED_SPECS",
    "STALE",
    "WARN",
    "Check",
    "Findings",
    "HeldInput",
    "SimulationNode",
    "StampedInput",
    "StartupError",
    "Step",
    "run",
    "set_stamp",
    "spec",
    "spec_table",
    "within",
]


def spec(
    name: str,
    default: Any,
    description: str,
    unit: str = "",
    low: float | None = None,
    high: float | None = None,
    read_only: bool = False,
) -> ParamSpec:
    """A parameter whose kind is its default's (node_params.kind_of): a list
    of numbers is a float[]."""
    value = tuple(default) if isinstance(default, list | tuple) else default
    return ParamSpec(name, kind_of(default), value, description, unit, low, high, read_only=read_only)


def spec_table(*specs: ParamSpec) -> dict[str, ParamSpec]:
    """Specs by name, in order."""
    return {s.name: s for s in specs}


BASE_SPECS: dict[str, ParamSpec] = {
    **TIMING_SPECS,
    "axis": ParamSpec(
        "axis",
        "str",
        "z",
        "Axis of the stamped vectors read and written (on a command line quote y, which YAML reads as true: "
        "-p \"axis:='y'\").",
        choices=AXES,
    ),
}
"""Every simulation node's parameters: its clock and its vectors' axis."""
PACED_SPECS: dict[str, ParamSpec] = spec_table(
    ParamSpec(
        "step_on_coupling",
        "bool",
        True,
        "Step when the chain's stamped torque arrives, by the time its stamps say, so that every model of "
        "the graph integrates chain_drive_node's time; the timer steps only until the first one comes (a model "
        "on its own), and a paced model stands still while the chain does. false: the timer alone. Ignored in "
        "lockstep.",
        read_only=True,
    )
)
"""The parameters of a node with a COUPLING input."""


def _plain(value: Any) -> Any:
    """rclpy hands arrays back as array.array; the models want tuples."""
    return value if isinstance(value, str | bool | int | float) else tuple(value)


class SimulationNode(TypedNode):
    """A model stepped with held inputs on one of three clocks (its own
    timer, paced by ``COUPLING``'s stamped torque, lockstep on /clock),
    publishing its state stamped with the simulation's time.

    ``dynamic``: a late tick of the own timer integrates at most
    steps.LATE_STEP_PERIODS periods, the rest counted as lost; otherwise
    :meth:`advance` gets the whole step and may split it
    (``ticker.substeps_s``)."""

    TASK: str = "model"
    """The diagnostics status is named ``<node>: <TASK>``."""
    COUPLING: tuple[str, str] = ("", "")
    """The chain's torque on this model: its std_msgs/Float64 topic and its
    geometry_msgs/WrenchStamped one, which paces (and is awaited in
    lockstep); see :meth:`coupling_input`."""
    CHECKS_OUTPUTS: bool = True
    """The outputs go through :meth:`publish_finite`, whose refusals the
    report counts (``nonfinite_outputs``); False for a model finite for
    every input it accepts, which publishes itself and fills an awaited
    output's message only to answer with it (:meth:`answer`)."""
    AWAIT_FIRST: bool = False
    """In lockstep, the first tick too waits for the awaited inputs (a model
    that steps on its partners' initial states)."""

    def __init__(self, name: str, specs: Mapping[str, ParamSpec], *, dynamic: bool, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.specs: dict[str, ParamSpec] = {**BASE_SPECS, **(PACED_SPECS if self.COUPLING[1] else {}), **specs}
        self.dynamic = dynamic
        """A node whose dynamics a parameter picks may set this in :meth:`declare_specs`."""
        self.values: dict[str, Any] = self.declare_specs()
        self.rejections = Rejections(self.get_logger())
        self.input_qos: QoSProfile | int = 10
        """The data inputs' QoS; polled ones keep ``input_depth`` samples."""
        self.input_depth = MAX_INPUT_SAMPLES_PER_TICK
        self._inputs: dict[str, PolledInput] = {}
        self._polled: frozenset[Subscription] = frozenset()
        self._awaited: list[tuple[HeldInput, StampedInput]] = []
        self._outputs: list[Publisher] = []
        self._answers: dict[Publisher, tuple[Any, int] | None] = {}
        """Each awaited output and its last message (or its bytes) and stamp, to answer a repeated tick."""
        self._active: frozenset[Publisher] = frozenset()
        self.ticks = 0
        """Ticks that stepped the model."""
        self._rates = InputRates()
        self.nonfinite_outputs = 0
        self._nonfinite_since_report = 0
        self._check_startup()
        self.ticker = self._make_ticker()
        self.output_qos: QoSProfile | int = lockstep_qos() if self.ticker.lockstep else 10
        self.add_on_set_parameters_callback(self.check_change)
        self.add_post_set_parameters_callback(self.apply_change)
        self._input_types = InputTypeWatch(
            self, lambda: (*(s.subscription for s in self._inputs.values()), *self.ticker.clock_subscriptions)
        )
        self.diagnostics = DiagnosticsPublisher(self, self.TASK, self.diagnostic_status)
        # A write to a topic nobody reads costs about as much as a step: a new
        # subscriber is served within a tenth of a second.
        self._active_timer = self.create_timer(0.1, self._refresh_active, clock=Clock(clock_type=ClockType.STEADY_TIME))
        try:
            self.configure(self.values, startup=True)
        except ValueError as exc:
            raise StartupError(str(exc)) from None

    # -- to be provided ------------------------------------------------------

    def configure(self, values: Mapping[str, Any], startup: bool) -> None:
        """Build (``startup``) or update the model from ``values``; raise
        ValueError with the reason if they cannot run."""
        raise NotImplementedError

    def validate(self, values: Mapping[str, Any]) -> None:
        """Raise ValueError with the reason if ``values`` cannot run."""
        raise NotImplementedError

    def advance(self, step: Step, t_ns: int) -> bool:
        """Step the model by ``step`` on the held inputs (``t_ns``: the tick's
        time, ns), in the lengths ``ticker.substeps_s`` gives, then publish,
        stamped ``ticker.time.time_ns``, the awaited output last
        (:meth:`publish_finite` or :meth:`answer`).  Whether the model
        stepped (the ``ticks`` counted): a tick it refuses is answered all
        the same."""
        raise NotImplementedError

    def findings(self, now_ns: int) -> Findings:
        """The model's values for diagnostics, and what is wrong with it."""
        raise NotImplementedError

    def before_tick(self) -> bool:
        """On the own clock: whether a tick may step now (False: it waits for
        partners' answers, at most until the next tick)."""
        return True

    def hardware_id(self) -> str:
        return self.get_name()

    def report_done(self) -> None:
        """A report went out: the model's counts and peaks since the last one start anew."""

    # -- parameters ----------------------------------------------------------

    def declare_specs(self) -> dict[str, Any]:
        """Declare every spec with its descriptor: the start-up values.
        Raises StartupError for an override of the wrong type or range."""
        self.warn_unknown_overrides({*self.specs, *RCLPY_PARAMETERS})
        values: dict[str, Any] = {}
        for key, s in self.specs.items():
            try:
                value = self.declare_typed(key, to_ros_value(s, s.default), descriptor(s), s.kind)
            except ParameterTypeError as exc:
                raise StartupError(str(exc)) from None
            except (ParameterException, TypeError, ValueError) as exc:
                raise StartupError(f"{key}: {str(exc).splitlines()[0]}") from None
            values[key] = _plain(value)
        return values

    def _check_startup(self) -> None:
        try:
            self.check_values(self.values)
        except ValueError as exc:
            raise StartupError(str(exc)) from None

    def check_values(self, values: Mapping[str, Any]) -> None:
        """The base's rules (timing, choices), then :meth:`validate`'s."""
        try:
            check_step_lengths(dict(values))
            for key, s in self.specs.items():
                s.check_choice(values[key])
        except ParameterError as exc:
            raise ValueError(f"{exc.key}: {exc.message}") from None
        self.validate(values)

    def check_change(self, parameters: list[Parameter]) -> SetParametersResult:
        """A change is validated as a whole, before rclpy stores it."""
        values = dict(self.values)
        for p in parameters:
            if p.name in RCLPY_PARAMETERS:
                continue
            if p.name not in self.specs:
                return SetParametersResult(successful=False, reason=f"{p.name}: not a parameter of {self.get_name()}")
            values[p.name] = _plain(p.value)
        try:
            self.check_values(values)
        except (TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def apply_change(self, parameters: list[Parameter]) -> None:
        """A change rclpy stored: the new values to the clock and the model."""
        changed = {p.name: _plain(p.value) for p in parameters if p.name in self.specs}
        if changed:
            self.values.update(changed)
            self.ticker.time.configure(float(self.values["max_step"]), self._late_limit_s())
            self.configure(self.values, startup=False)
            self.get_logger().info("parameters set: " + ", ".join(sorted(changed)))
        if any(p.name == "use_sim_time" for p in parameters):
            self.ticker.restart_timer()

    # -- the clock -----------------------------------------------------------

    def _late_limit_s(self) -> float | None:
        return late_limit_s(self.dynamic, bool(self.values["lockstep"]), float(self.values["rate_hz"]))

    def _make_ticker(self) -> Ticker:
        values = self.values
        return Ticker(
            self,
            rate_hz=float(values["rate_hz"]),
            time=SimulationTime(float(values["max_step"]), self._late_limit_s()),
            lockstep=bool(values["lockstep"]),
            paced=bool(values.get("step_on_coupling", False)),
            tick=self._on_tick,
            resend=self.resend,
            reject=self.reject,
            await_first=self.AWAIT_FIRST,
            before_tick=self.before_tick,
        )

    def _on_tick(self, step: Step, t_ns: int, previous_ns: int | None) -> None:
        """A tick: the polled inputs, in lockstep the awaited ones stamped at
        the tick before, then the model's step."""
        if self.ticker.lockstep:
            # Every tick, so that a subscriber matched since the last one gets
            # this tick (a conductor starts once its participants are matched).
            self._refresh_active()
        self.take_polled(t_ns)
        if previous_ns is not None:
            for held, stamped in self._awaited:
                value = stamped.value_at(previous_ns)
                if value is not None:
                    held.hold(value, t_ns, previous_ns)
        if self.advance(step, t_ns):
            self.ticks += 1

    @property
    def inputs(self) -> tuple[PolledInput, ...]:
        """Every input subscription, polled and served, in the order made."""
        return tuple(self._inputs.values())

    @property
    def input_types(self) -> InputTypeWatch:
        """The publishers of the inputs' topics whose type is not the one read."""
        return self._input_types

    def take_polled(self, now_ns: int) -> None:
        """Take the polled inputs' samples since the last tick."""
        take_all((s for s in self._inputs.values() if s.subscription in self._polled), self.input_depth, now_ns)

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """The subscriptions executors serve: all but the polled inputs, which
        the tick takes itself (chain_drive.polled)."""
        polled = self._polled
        return (s for s in super().subscriptions if s not in polled)

    # -- inputs --------------------------------------------------------------

    def held_input(self, topic: str, initial: float, check: Check) -> HeldInput:
        """An input held and checked here; the caller feeds it through
        :meth:`accept` (or :meth:`vector_input`, :meth:`joint_input`)."""
        return HeldInput(topic, initial, check)

    def subscribe(
        self, msg_type: type, topic: str, handler: Handler, qos: QoSProfile | int, *, raw: bool, polled: bool
    ) -> PolledInput:
        """An input subscription: polled (taken by the tick, see
        :meth:`take_polled`) or served as it comes, then ``ticker.poke()``
        (a tick waiting for it may go)."""
        if polled:
            source = PolledInput(topic, self.create_subscription(msg_type, topic, never_called, qos, raw=raw), handler)
            self._polled = self._polled | {source.subscription}
        else:

            def on_message(msg: Any) -> None:
                source.received += 1
                ticker = self.ticker
                handler(msg, ticker.time.time_ns if ticker.lockstep else self.get_clock().now().nanoseconds)
                ticker.poke()

            source = PolledInput(topic, self.create_subscription(msg_type, topic, on_message, qos, raw=raw), handler)
        self._inputs[topic] = source
        return source

    def remove_input(self, topic: str) -> None:
        """Stop reading ``topic`` (an input that goes with a parameter)."""
        source = self._inputs.pop(topic, None)
        if source is not None:
            self._polled = self._polled - {source.subscription}
            self.destroy_subscription(source.subscription)

    def float_input(self, topic: str, initial: float, check: Check, *, polled: bool = False) -> HeldInput:
        """A held std_msgs/Float64 input."""
        held = self.held_input(topic, initial, check)

        def on_msg(msg: Float64, now_ns: int) -> None:
            self.accept(held, msg.data, now_ns)

        qos = with_depth(self.input_qos, self.input_depth) if polled else self.input_qos
        self.subscribe(Float64, topic, on_msg, qos, raw=False, polled=polled)
        return held

    def _awaits(self, held: HeldInput, awaited: StampedInput | None) -> None:
        # Two topics may answer for one input (a twist and a joint state).
        if awaited is not None and self.ticker.lockstep and (held, awaited) not in self._awaited:
            self._awaited.append((held, awaited))
            self.ticker.await_input(awaited)

    def _answered_without_value(self, data: bytes, msg_type: type, awaited: StampedInput | None) -> None:
        """A partner's refused answer still answers its tick, if its stamp can
        be read: the tick then steps on the value held before."""
        if awaited is None or not self.ticker.lockstep:
            return
        t_ns = read_stamp(data, msg_type)
        if t_ns is not None:
            awaited.offer(t_ns, None)

    def vector_input(
        self,
        msg_type: type,
        topic: str,
        vector: int,
        held: HeldInput,
        awaited: StampedInput | None = None,
        *,
        pace: bool = False,
        depth: int | None = None,
    ) -> None:
        """Component ``axis`` of vector ``vector`` (0 first) of a stamped
        message (TwistStamped, WrenchStamped) into ``held``.  ``awaited``:
        served as it comes, and in lockstep each tick waits for its sample
        of the tick before; else polled.  ``pace``: an accepted sample
        paces the model (``ticker.follow``)."""

        def on_bytes(data: bytes, now_ns: int) -> None:
            found = read_vector(data, msg_type, vector, str(self.values["axis"]))
            if isinstance(found, str):
                self.reject(topic, found)
                self._answered_without_value(data, msg_type, awaited)
                return
            t_ns, value = found
            if self.accept(held, value, now_ns, t_ns, topic=topic, awaited=awaited) and pace:
                self.ticker.follow(t_ns)

        self._awaits(held, awaited)
        n = depth if depth is not None else self.input_depth
        if awaited is not None and self.ticker.lockstep:
            qos: QoSProfile | int = awaited_qos(n)
        else:
            qos = with_depth(self.input_qos, n)
        self.subscribe(msg_type, topic, on_bytes, qos, raw=True, polled=awaited is None)

    def joint_input(
        self,
        topic: str,
        joint: Callable[[], str],
        fields: Mapping[str, HeldInput],
        awaited: StampedInput | None = None,
    ) -> None:
        """A sensor_msgs/JointState of which the fields named (position,
        velocity, effort) of joint ``joint()`` (the first if empty) are held
        inputs; polled, newest only, unless ``awaited`` (one field then),
        as :meth:`vector_input`.  A JointState can be of any size: taken raw,
        it costs only its copy until its size is checked."""
        names = tuple(fields)

        def on_bytes(data: bytes, now_ns: int) -> None:
            found = read_joint(data, joint())
            if isinstance(found, str):
                self.reject(topic, found)
                self._answered_without_value(data, JointState, awaited)
                return
            msg, i = found
            header_ns = stamp_ns(msg.header.stamp) if awaited is not None else 0
            present = [name for name in names if i < len(getattr(msg, name))]
            for name in present:
                self.accept(fields[name], getattr(msg, name)[i], now_ns, header_ns, topic=topic, awaited=awaited)
            if not present:
                self.reject(topic, missing_fields(names))
                if awaited is not None and self.ticker.lockstep and header_ns:
                    awaited.offer(header_ns, None)

        for held in fields.values():
            self._awaits(held, awaited)
        qos = awaited_qos(3) if awaited is not None and self.ticker.lockstep else with_depth(self.input_qos, 1)
        self.subscribe(JointState, topic, on_bytes, qos, raw=True, polled=awaited is None)

    def coupling_input(self, initial: float, check: Check) -> HeldInput:
        """The chain's torque: from COUPLING's WrenchStamped topic (torque
        about ``axis``), whose stamps pace the model (step_on_coupling) or,
        in lockstep, answer for their tick; out of lockstep also from its
        Float64 topic, held."""
        topic, stamped = self.COUPLING
        # In lockstep an unstamped torque cannot say which tick it belongs to.
        if self.ticker.lockstep:
            held = self.held_input(topic, initial, check)
        else:
            held = self.float_input(topic, initial, check)
        self.vector_input(WrenchStamped, stamped, 1, held, StampedInput(stamped), pace=True, depth=100)
        return held

    def accept(
        self,
        held: HeldInput,
        value: float,
        now_ns: int = 0,
        header_ns: int = 0,
        *,
        topic: str = "",
        awaited: StampedInput | None = None,
    ) -> bool:
        """Check ``value`` and hold it (from ``topic``, ``held``'s own if
        empty); in lockstep a sample of an awaited input (stamped
        ``header_ns``) is kept for its tick instead, a refused one still
        answering for it.  Whether it was accepted."""
        reason = held.check(value)
        if reason is not None:
            self.rejections.reject(topic or held.topic, reason, held.value)
        if awaited is not None and self.ticker.lockstep and header_ns:
            awaited.offer(header_ns, None if reason is not None else value)
        elif reason is None:
            held.hold(value, now_ns, header_ns)
            held.source = topic or held.topic
        return reason is None

    def reject(self, topic: str, reason: str) -> None:
        """A sample of ``topic`` refused for ``reason``."""
        self.rejections.reject(topic, reason)

    # -- outputs -------------------------------------------------------------

    def output(self, msg_type: type, topic: str, *, answer: bool = False) -> Publisher:
        """A publisher of the model's state: reliable, transient local in
        lockstep.  ``answer``: an awaited output (:meth:`answer`)."""
        publisher = self.create_publisher(msg_type, topic, self.output_qos)
        self._outputs.append(publisher)
        if answer:
            self._answers[publisher] = None
        return publisher

    def remove_output(self, publisher: Publisher) -> None:
        """Stop publishing ``publisher``'s topic (an output that goes with a parameter)."""
        self._outputs.remove(publisher)
        self._answers.pop(publisher, None)
        self._active = self._active - {publisher}
        self.destroy_publisher(publisher)

    def float_output(self, topic: str) -> tuple[Publisher, Float64]:
        """A std_msgs/Float64 output and its message, filled in place."""
        return self.output(Float64, topic), Float64()

    @property
    def active(self) -> frozenset[Publisher]:
        """The outputs with subscribers (refreshed at 10 Hz and each lockstep tick)."""
        return self._active

    def _refresh_active(self) -> None:
        try:
            self._active = frozenset(p for p in self._outputs if p.get_subscription_count() > 0)
        except RuntimeError:  # a graph query after a signal shut the context down
            if not shutting_down(self.context):
                raise

    def answer(self, publisher: Publisher, msg: Any, stamp_ns: int) -> None:
        """Publish an awaited output's ``msg`` stamped ``stamp_ns`` (to its
        header), whether or not anyone subscribes: a conductor or partner
        waits for it.  It is sent again for a repeated tick.  A node whose
        outputs :meth:`publish_finite` judges fills its messages first, so
        a refused tick may leave NaN in this one: its answer is kept as the
        bytes sent.  Any other node fills an answer only to send it, and
        keeps the message (serialising it apart costs about a tenth of a
        lockstep tick)."""
        set_stamp(msg.header.stamp, stamp_ns)
        kept = serialize_message(msg) if self.CHECKS_OUTPUTS else msg
        self._answers[publisher] = (kept, stamp_ns)
        publisher.publish(kept)

    def answered_ns(self, publisher: Publisher) -> int | None:
        """The stamp of ``publisher``'s last answer (None before the first)."""
        last = self._answers.get(publisher)
        return None if last is None else last[1]

    def resend(self) -> None:
        """The conductor repeated a tick already stepped: the answers last
        published, again."""
        try:
            for publisher, last in self._answers.items():
                if last is not None:
                    publisher.publish(last[0])
        except RuntimeError:
            if not shutting_down(self.context):
                raise

    def publish_finite(self, pairs: Sequence[tuple[Publisher, Any, float]]) -> bool:
        """Publish (publisher, message, value) in order, only if every value
        is finite: to the topics with subscribers, and always the awaited
        outputs, stamped with the simulation's time."""
        if not all(math.isfinite(v) for _, _, v in pairs):
            self.nonfinite_outputs += 1
            self._nonfinite_since_report += 1
            return False
        active, answers, stamp = self._active, self._answers, self.ticker.time.time_ns
        for publisher, msg, _ in pairs:
            if publisher in answers:
                self.answer(publisher, msg, stamp)
            elif publisher in active:
                publisher.publish(msg)
        return True

    # -- diagnostics ---------------------------------------------------------

    def base_findings(self, now_ns: int) -> Findings:
        """The base's values (clock, inputs, refusals, outputs) and errors."""
        self._input_types.check()
        kv = [
            ("ticks", str(self.ticks)),
            *self.ticker.values(now_ns),
            *self.rejections.values(),
            *((f"received {s.topic}", str(s.received)) for s in self._inputs.values()),
            *self._rates.values(self._inputs.values()),
            *self._input_types.diagnostic_values(),
        ]
        if self.CHECKS_OUTPUTS:
            kv.append(("nonfinite_outputs", str(self.nonfinite_outputs)))
        errors = [self.rejections.error()] if self.rejections.since_report else []
        if self._nonfinite_since_report:
            errors.append(f"{self._nonfinite_since_report} non-finite states not published")
        gate = self.ticker.gate
        warnings = []
        if gate is not None and gate.skipped:
            answers = ", ".join(p.topic_name for p in self._answers)
            warnings.append(
                f"lockstep: {gate.skipped} ticks came before this node had stepped the one before "
                f"(does the conductor await {answers}?)"
            )
        return Findings(kv, errors, warnings)

    def diagnostic_status(self, now_ns: int) -> DiagnosticStatus:
        """The report: the base's findings and the model's, judged by
        diagnostics.verdict; the counts since the last report start anew."""
        findings = self.base_findings(now_ns) + self.findings(now_ns)
        jumps = self.ticker.time.jumps_since_report
        level, message = verdict(findings, self._input_types.message(), self.ticker.waiting_for, jumps)
        status = self.diagnostics.status(level, message, findings.kv, self.hardware_id())
        self.rejections.report_done()
        self._nonfinite_since_report = 0
        jumps.clear()
        self._rates.report_done(self._inputs.values())
        self.report_done()
        return status


def run(name: str, factory: Callable[[], SimulationNode], help_text: str, args: Sequence[str] | None = None) -> int:
    """main(): --help, start-up errors in one line, and a clean exit (0) on
    SIGINT and SIGTERM."""
    argv = list(sys.argv if args is None else args)
    own = user_args(argv)
    if "-h" in own or "--help" in own:
        sys.stdout.write(help_text)
        return 0
    return run_node(name, factory, argv)
