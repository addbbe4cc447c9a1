"""Deterministic replay: a bag's inputs through chain_model_py at its
recorded tick times, against its recorded expected outputs."""

from __future__ import annotations

from dataclasses import dataclass, field

from rclpy.parameter import parameter_value_to_python

from chain_model_py import ChainModel, ChainParams, ChainSimulator, ParameterError

from .bag import Bag
from .compare import NUMERIC_TYPES
from .scenarios import INPUT_TOPICS, OUTPUTS, base_params, expected_topic, output_values

PARAMETER_EVENT = "rcl_interfaces/msg/ParameterEvent"


@dataclass
class ReplayReport:
    ticks: int
    compared: int
    mismatches: list[str]
    max_relative_error: float
    tick_times_s: list[float] = field(default_factory=list)
    extrapolated: list[bool] = field(default_factory=list)
    tick_ns: list[int] = field(default_factory=list)
    outputs: dict[str, list[float]] = field(default_factory=dict)
    """Each output topic's value at each tick, as the node publishes it."""

    @property
    def ok(self) -> bool:
        return not self.mismatches and self.ticks > 0


def _streams(
    bag: Bag,
) -> tuple[list[tuple[int, str, float]], list[tuple[int, dict[str, object]]], dict[int, dict[str, float]]]:
    """The bag's engine inputs in time order, its parameter changes, and its
    expected outputs by tick time (ns)."""
    inputs: list[tuple[int, str, float]] = []
    changes: list[tuple[int, dict[str, object]]] = []
    expected: dict[int, dict[str, float]] = {}
    for topic in INPUT_TOPICS:
        inputs.extend((t, topic, float(msg.data)) for t, msg in bag.decoded(topic, NUMERIC_TYPES))
    inputs.sort(key=lambda i: i[0])  # stable: the bag's order within an instant
    for t, event in bag.decoded("/parameter_events", {PARAMETER_EVENT}):
        try:
            values = {p.name: parameter_value_to_python(p.value) for p in event.changed_parameters}
        except RuntimeError as exc:  # rclpy's error for an unset value type
            bag.warnings.append(f"{bag.path}: parameter change at {t * 1e-9:.3f} s unreadable ({exc}); skipped")
            continue
        changes.append((t, values))
    for output in OUTPUTS:
        topic = expected_topic(output)
        for t, msg in bag.decoded(topic, NUMERIC_TYPES):
            expected.setdefault(t, {})[output] = float(msg.data)
    return inputs, changes, expected


class _ReplayInputs:
    """The bag's inputs and parameter changes, applied up to each tick as
    the node applies them: an input the model refuses is counted and the
    last one held; a parameter change it refuses is a warning on the bag."""

    def __init__(
        self,
        bag: Bag,
        sim: ChainSimulator,
        params: ChainParams,
        inputs: list[tuple[int, str, float]],
        changes: list[tuple[int, dict[str, object]]],
    ) -> None:
        self.bag = bag
        self.sim = sim
        self.params = params
        self.inputs = inputs
        self.changes = changes
        self.held = {"/engine/speed": 0.0, "/engine/torque": 0.0}
        self.rejected: dict[str, list[str]] = {topic: [] for topic in self.held}
        self._i = self._c = 0

    def advance_to(self, tick_ns: int) -> None:
        """Take every input, then every parameter change, at or before ``tick_ns``."""
        inputs, changes = self.inputs, self.changes
        while self._i < len(inputs) and inputs[self._i][0] <= tick_ns:
            _, topic, value = inputs[self._i]
            model = self.sim.model
            error = model.speed_error(value) if topic == "/engine/speed" else model.torque_error(value)
            if error is None:
                self.held[topic] = value
            else:
                self.rejected[topic].append(error)
            self._i += 1
        while self._c < len(changes) and changes[self._c][0] <= tick_ns:
            t, values = changes[self._c]
            try:
                self.params = self.params.with_values(values)
                self.sim.set_model(ChainModel(self.params))
            except ParameterError as exc:
                self.bag.warnings.append(f"{self.bag.path}: parameter change at {t * 1e-9:.3f} s rejected: {exc}")
            self._c += 1

    def warn_rejected(self) -> None:
        """One warning on the bag for each input topic with refused values."""
        for topic, errors in self.rejected.items():
            if errors:
                self.bag.warnings.append(
                    f"{self.bag.path}: {len(errors)} inputs on {self.bag.recorded_name(topic)} refused, "
                    f"as the node refuses them ({errors[0]})"
                )


@dataclass
class _OutputComparison:
    """The replay's outputs against the bag's expected ones, tick by tick."""

    rtol: float
    atol: float
    compared: int = 0
    failures: int = 0
    worst: float = 0.0
    """The largest relative error seen."""
    mismatches: list[str] = field(default_factory=list)
    """The first 20 mismatches, enough to see the pattern."""

    def check(self, tick_ns: int, expected: dict[str, float], outputs: dict[str, float]) -> None:
        for topic, value in expected.items():
            got = outputs[topic]
            self.compared += 1
            err = abs(got - value)
            if err > self.atol + self.rtol * abs(value):
                self.failures += 1
                if self.failures <= 20:
                    self.mismatches.append(f"{topic} at {tick_ns * 1e-9:.3f} s: expected {value!r}, replay {got!r}")
            self.worst = max(self.worst, err / max(abs(value), 1e-300))

    def listed(self) -> list[str]:
        """The mismatches, with a count of those left out."""
        if self.failures > len(self.mismatches):
            return [*self.mismatches, f"... {self.failures - len(self.mismatches)} more"]
        return self.mismatches


def replay(bag: Bag, params: ChainParams | None = None, rtol: float = 1e-9, atol: float = 1e-9) -> ReplayReport:
    """A topic of another type than the node's and a message that does not
    decode are damage: left out, with a warning on the bag; so are a
    parameter change the model refuses and an input it refuses (not finite,
    beyond the limits), as the node refuses them, holding the last input."""
    params = params or base_params()
    sim = ChainSimulator(ChainModel(params))
    inputs, changes, expected = _streams(bag)
    feed = _ReplayInputs(bag, sim, params, inputs, changes)
    comparison = _OutputComparison(rtol, atol)
    last = None
    times: list[float] = []
    ticks: list[int] = []
    series: dict[str, list[float]] = {}
    outside: list[bool] = []
    for tick_ns in sorted(expected):
        feed.advance_to(tick_ns)
        # The step in whole nanoseconds, divided once: what the node steps by.
        dt = 0.0 if last is None else (tick_ns - last) / 1e9
        last = tick_ns
        state = sim.step(dt, feed.held["/engine/speed"], feed.held["/engine/torque"])
        times.append(tick_ns * 1e-9)
        ticks.append(tick_ns)
        outside.append(state.result.extrapolated)
        outputs = output_values(state)
        for topic, value in outputs.items():
            series.setdefault(topic, []).append(value)
        comparison.check(tick_ns, expected[tick_ns], outputs)
    feed.warn_rejected()
    return ReplayReport(
        len(expected), comparison.compared, comparison.listed(), comparison.worst, times, outside, ticks, series
    )
