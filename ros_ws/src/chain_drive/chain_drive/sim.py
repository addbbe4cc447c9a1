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

import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from chain_model_py.specs import ParameterError, ParamSpec
from chain_model_py.steps import SimulationTime, Step, check_step_lengths, late_limit_s
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.subscription import Subscription

from .cdr import AXES
from .descriptors import RCLPY_PARAMETERS, descriptor, to_ros_value
from .diagnostics import ERROR, OK, STALE, WARN, DiagnosticsPublisher, Findings, verdict
from .held import Check, HeldInput, within
from .input_types import InputTypeWatch
from .node_inputs import NodeInputs
from .node_outputs import NodeOutputs
from .node_params import ParameterTypeError, TypedNode, kind_of
from .polled import InputRates
from .rejections import Rejections
from .runtime import StartupError, run_node, user_args
from .ticker import Ticker
from .timing import TIMING_SPECS, StampedInput, lockstep_qos, set_stamp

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
    lockstep); see :meth:`NodeInputs.coupling_input`."""
    CHECKS_OUTPUTS: bool = True
    """The outputs go through ``outputs.publish_finite``, whose refusals the
    report counts (``nonfinite_outputs``); False for a model finite for
    every input it accepts, which publishes itself and fills an awaited
    output's message only to answer with it (chain_drive.node_outputs)."""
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
        self.ticks = 0
        """Ticks that stepped the model."""
        self._rates = InputRates()
        self._check_startup()
        self.outputs = NodeOutputs(
            self,
            lockstep_qos() if self.values["lockstep"] else 10,
            lambda: self.ticker.time.time_ns,
            keep_bytes=self.CHECKS_OUTPUTS,
        )
        self.ticker = self._make_ticker()
        self.inputs = NodeInputs(self, self.ticker, self.rejections, lambda: str(self.values["axis"]), self.COUPLING)
        self.add_on_set_parameters_callback(self.check_change)
        self.add_post_set_parameters_callback(self.apply_change)
        self._input_types = InputTypeWatch(
            self, lambda: (*self.inputs.subscriptions(), *self.ticker.clock_subscriptions)
        )
        self.diagnostics = DiagnosticsPublisher(self, self.TASK, self.diagnostic_status)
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
        (``outputs.publish_finite`` or ``outputs.answer``).  Whether the model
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
                s.check_string(values[key])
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
            resend=self.outputs.resend,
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
            self.outputs.refresh_active()
        self.inputs.take(t_ns, previous_ns)
        if self.advance(step, t_ns):
            self.ticks += 1

    @property
    def input_types(self) -> InputTypeWatch:
        """The publishers of the inputs' topics whose type is not the one read."""
        return self._input_types

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """The subscriptions executors serve: all but the polled inputs, which
        the tick takes itself (chain_drive.polled)."""
        polled = self.inputs.polled
        return (s for s in super().subscriptions if s not in polled)

    def reject(self, topic: str, reason: str) -> None:
        """A sample of ``topic`` refused for ``reason``."""
        self.rejections.reject(topic, reason)

    # -- diagnostics ---------------------------------------------------------

    def base_findings(self, now_ns: int) -> Findings:
        """The base's values (clock, inputs, refusals, outputs) and errors."""
        self._input_types.check()
        kv = [
            ("ticks", str(self.ticks)),
            *self.ticker.values(now_ns),
            *self.rejections.values(),
            *((f"received {s.topic}", str(s.received)) for s in self.inputs.sources),
            *self._rates.values(self.inputs.sources),
            *self._input_types.diagnostic_values(),
        ]
        if self.CHECKS_OUTPUTS:
            kv.append(("nonfinite_outputs", str(self.outputs.nonfinite)))
        errors = [self.rejections.error()] if self.rejections.since_report else []
        if self.outputs.nonfinite_since_report:
            errors.append(f"{self.outputs.nonfinite_since_report} non-finite states not published")
        gate = self.ticker.gate
        warnings = []
        if gate is not None and gate.skipped:
            answers = ", ".join(self.outputs.awaited_topics)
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
        self.outputs.nonfinite_since_report = 0
        jumps.clear()
        self._rates.report_done(self.inputs.sources)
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
