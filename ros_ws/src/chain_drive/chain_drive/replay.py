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


def replay(bag: Bag, params: ChainParams | None = None, rtol: float = 1e-9, atol: float = 1e-9) -> ReplayReport:
    """A topic of another type than the node's and a message that does not
    decode are damage: left out, with a warning on the bag; so are a
    parameter change the model refuses and an input it refuses (not finite,
    beyond the limits), as the node refuses them, holding the last input."""
    params = params or base_params()
    sim = ChainSimulator(ChainModel(params))
    inputs, changes, expected = _streams(bag)
    held = {"/engine/speed": 0.0, "/engine/torque": 0.0}
    rejected: dict[str, list[str]] = {topic: [] for topic in held}
    i = c = 0
    last = None
    mismatches: list[str] = []
    worst = 0.0
    compared = failures = 0
    times: list[float] = []
    ticks: list[int] = []
    series: dict[str, list[float]] = {}
    outside: list[bool] = []
    for tick_ns in sorted(expected):
        while i < len(inputs) and inputs[i][0] <= tick_ns:
            _, topic, value = inputs[i]
            model = sim.model
            error = model.speed_error(value) if topic == "/engine/speed" else model.torque_error(value)
            if error is None:
                held[topic] = value
            else:
                rejected[topic].append(error)
            i += 1
        while c < len(changes) and changes[c][0] <= tick_ns:
            try:
                params = params.with_values(changes[c][1])
                sim.set_model(ChainModel(params))
            except ParameterError as exc:
                bag.warnings.append(f"{bag.path}: parameter change at {changes[c][0] * 1e-9:.3f} s rejected: {exc}")
            c += 1
        # The step in whole nanoseconds, divided once: what the node steps by.
        dt = 0.0 if last is None else (tick_ns - last) / 1e9
        last = tick_ns
        state = sim.step(dt, held["/engine/speed"], held["/engine/torque"])
        times.append(tick_ns * 1e-9)
        ticks.append(tick_ns)
        outside.append(state.result.extrapolated)
        outputs = output_values(state)
        for topic, value in outputs.items():
            series.setdefault(topic, []).append(value)
        for topic, value in expected[tick_ns].items():
            got = outputs[topic]
            compared += 1
            err = abs(got - value)
            if err > atol + rtol * abs(value):
                failures += 1
                if failures <= 20:  # enough to see the pattern
                    mismatches.append(f"{topic} at {tick_ns * 1e-9:.3f} s: expected {value!r}, replay {got!r}")
            worst = max(worst, err / max(abs(value), 1e-300))
    for topic, errors in rejected.items():
        if errors:
            bag.warnings.append(
                f"{bag.path}: {len(errors)} inputs on {bag.recorded_name(topic)} refused, as the node refuses them "
                f"({errors[0]})"
            )
    if failures > len(mismatches):
        mismatches.append(f"... {failures - len(mismatches)} more")
    return ReplayReport(len(expected), compared, mismatches, worst, times, outside, ticks, series)
