"""What engine_sim and vehicle_sim share: parameters with descriptors and
validation on set, held and checked inputs, the timer on the node's clock,
diagnostics at 1 Hz and a main() that ends cleanly on SIGINT and SIGTERM
(the conventions of chain_drive's node).  No physics here."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from chain_drive.runtime import StartupError, run_node, shutting_down, user_args
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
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


NODE_SPECS: dict[str, Spec] = {
    "rate_hz": Spec(1000.0, "step rate of the model on the node's clock", "Hz", 1.0, 10000.0, read_only=True),
    "max_step": Spec(
        1.0,
        "a longer step of the clock (or one back) is a jump: nothing is stepped across it; shorter late "
        "ticks are integrated in sub-steps of at most 1/rate_hz",
        "s",
        1e-4,
        10.0,
    ),
    "step_on_coupling": Spec(
        True,
        "step when the chain's torque arrives, so that chain_drive_node's tick paces the loop and each model is "
        "one tick behind the chain, as in one process; the timer steps only while that input is silent for "
        "more than 0.1 s (before the chain starts, after it stops). false: the timer alone",
        read_only=True,
    ),
}


SILENCE_NS = 100_000_000
"""Paced, the timer steps once the chain's torque has been silent this long (0.1 s)."""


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


class SimNode(Node):
    """A model stepped on a timer of the node's clock with held inputs.

    Subclasses give the parameter table, build the model from the values
    (``_configure``, raising ValueError with the reason), step and publish
    (``_advance``, ``_publish``) and add their diagnostics values (``_diagnostic_values``)."""

    TASK = "model"

    def __init__(self, name: str, specs: dict[str, Spec]) -> None:
        super().__init__(name)
        self._specs = {**NODE_SPECS, **specs}
        self._values: dict[str, Any] = {}
        for key, spec in self._specs.items():
            try:
                value = self.declare_parameter(key, spec.default, spec.descriptor(key)).value
            except (ParameterException, TypeError, ValueError) as exc:
                raise StartupError(f"{key}: {str(exc).splitlines()[0]}") from exc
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
        self._clock_jumps = 0
        self._jumps_since_report = 0
        self._nonfinite_outputs = 0
        self._nonfinite_since_report = 0
        self._last_tick_ns: int | None = None
        self._last_coupling_ns = -(2**62)
        self._late_paced = 0
        self._time: Clock = self.get_clock()
        self._p_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._on_post_set)
        self._period_ns = round(1e9 / float(self._values["rate_hz"]))
        self._timer = self.create_timer(1.0 / float(self._values["rate_hz"]), self._on_timer)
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

    def _publish(self, now_ns: int) -> None:
        """Publish the model's state (publish_finite)."""
        raise NotImplementedError

    def _diagnostic_values(self) -> list[tuple[str, str]]:
        raise NotImplementedError

    def _waiting_for(self) -> list[str]:
        """Coupling inputs that have not arrived yet (diagnostics STALE)."""
        return [s.topic for s in self._inputs.values() if s.received == 0 and s.topic in self.COUPLING]

    COUPLING: tuple[str, ...] = ()

    # -- inputs --------------------------------------------------------------

    def held(self, topic: str, initial: float, check: Callable[[float], str | None]) -> HeldInput:
        """An input held and checked here, counted in diagnostics; its
        subscription calls ``accept``."""
        held = HeldInput(topic, initial, check)
        self._inputs[topic] = held
        return held

    def float_input(self, topic: str, initial: float, check: Callable[[float], str | None]) -> HeldInput:
        """A held std_msgs/Float64 input."""
        held = self.held(topic, initial, check)

        coupling = topic in self.COUPLING and bool(self._values["step_on_coupling"])

        def on_msg(msg: Float64) -> None:
            before = held.received
            self.accept(held, msg.data)
            if coupling and held.received > before:
                self._last_coupling_ns = self._time.now().nanoseconds
                self._tick(paced=True)

        self.create_subscription(Float64, topic, on_msg, 10)
        return held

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

    # -- the tick ------------------------------------------------------------

    def _step_length_s(self, now_ns: int) -> float:
        last = self._last_tick_ns
        self._last_tick_ns = now_ns
        if last is None:
            return 0.0
        dt = (now_ns - last) * 1e-9
        if dt < 0.0 or dt > float(self._values["max_step"]):
            self._clock_jumps += 1
            self._jumps_since_report += 1
            return 0.0
        return dt

    def _on_timer(self) -> None:
        # Paced, a stalled chain is waited for: stepping on without it would
        # drift from the stretch it holds.  The timer steps before the chain
        # starts and once it has been silent for SILENCE_S.
        if self._time.now().nanoseconds - self._last_coupling_ns > SILENCE_NS:
            self._tick()

    def _tick(self, paced: bool = False) -> None:
        now_ns = self._time.now().nanoseconds
        if now_ns == 0:  # sim time before the first /clock
            return
        dt = self._step_length_s(now_ns)
        if paced and dt > 2 * self._period_ns * 1e-9:
            # A stalled host: chain_drive_node in coupled mode steps such a gap as
            # two periods, and so does the model, so that the loop loses the
            # same time everywhere instead of integrating it on stale torques.
            self._late_paced += 1
            dt = 2 * self._period_ns * 1e-9
        # A late tick is integrated in sub-steps of at most one period, on the
        # held inputs, so that the model follows the clock's elapsed time.
        n = max(1, math.ceil(dt * float(self._values["rate_hz"]) - 1e-6))
        try:
            for _ in range(n):
                self._advance(dt / n)
            self._publish(now_ns)
            self._ticks += 1
        except RuntimeError:  # publishing after a signal shut the context down
            if not shutting_down(self.context):
                raise

    def publish_finite(self, pairs: Sequence[tuple[Any, Any, float]]) -> bool:
        """Publish (publisher, message, value) only if every value is finite."""
        if not all(math.isfinite(v) for _, _, v in pairs):
            self._nonfinite_outputs += 1
            self._nonfinite_since_report += 1
            return False
        for pub, msg, _ in pairs:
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
        """A max_step under two periods would make every tick a jump, and the
        model would never step."""
        least = 2.0 / float(values["rate_hz"])
        if float(values["max_step"]) < least:
            raise ValueError(f"max_step: must be at least two periods, 2/rate_hz = {least:g} s")

    def _on_post_set(self, parameters: list[Parameter]) -> None:
        changed = {p.name: _plain(p.value) for p in parameters if p.name in self._specs}
        if changed:
            self._values.update(changed)
            self._configure(self._values, startup=False)
            self.get_logger().info("parameters set: " + ", ".join(sorted(changed)))
        if any(p.name == "use_sim_time" for p in parameters):
            # A timer made for the new time source (see chain_drive's node).
            self.destroy_timer(self._timer)
            self._last_tick_ns = None
            self._timer = self.create_timer(1.0 / float(self._values["rate_hz"]), self._on_timer)

    # -- diagnostics ---------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        kv = [
            ("ticks", str(self._ticks)),
            ("late_chain_ticks", str(self._late_paced)),
            *self._diagnostic_values(),
            ("rejected_total", str(sum(s.rejected for s in self._inputs.values()))),
            *((f"rejected {s.topic}", str(s.rejected)) for s in self._inputs.values()),
            *((f"received {s.topic}", str(s.received)) for s in self._inputs.values()),
            ("last_rejection", self._last_rejection),
            ("clock_jumps", str(self._clock_jumps)),
            ("nonfinite_outputs", str(self._nonfinite_outputs)),
        ]
        waiting = self._waiting_for()
        if self._rejected_since_report:
            level, message = ERROR, f"rejected {self._rejected_since_report} inputs: {self._last_rejection}"
        elif self._nonfinite_since_report:
            level, message = ERROR, f"{self._nonfinite_since_report} non-finite states not published"
        elif self._jumps_since_report:
            level, message = WARN, f"clock jumped {self._jumps_since_report} time(s): not integrated"
        elif waiting:
            level, message = STALE, "waiting for " + " and ".join(waiting) + " (stepping with 0)"
        else:
            level, message = OK, "running"
        status = DiagnosticStatus(
            level=level,
            name=f"{self.get_name()}: {self.TASK}",
            message=message,
            hardware_id=self.get_name(),
            values=[KeyValue(key=k, value=v) for k, v in kv],
        )
        now_ns = self._time.now().nanoseconds
        arr = DiagnosticArray()
        arr.header.stamp.sec, arr.header.stamp.nanosec = divmod(now_ns, 1_000_000_000)
        arr.status = [status]
        try:
            self._p_diag.publish(arr)
        except RuntimeError:
            if not shutting_down(self.context):
                raise
        self._rejected_since_report = 0
        self._nonfinite_since_report = 0
        self._jumps_since_report = 0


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
