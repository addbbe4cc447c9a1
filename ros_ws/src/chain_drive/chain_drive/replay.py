"""Deterministic replay: a bag's inputs through chain_model_py at its
recorded tick times, against its recorded expected outputs.

:func:`replay` works on whole arrays: the inputs held at each tick by index
arithmetic, the model evaluated once per parameter set over its ticks, the
outputs compared as arrays. :func:`replay_per_message` steps the simulator
tick by tick, as the node does; the two give the same report."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from chain_model_py.geometry import chordal_ripple_factor
from rclpy.parameter import parameter_value_to_python

from chain_model_py import ChainModel, ChainParams, ChainSimulator, ParameterError

from .bag import Bag
from .compare import NUMERIC_TYPES
from .scenarios import INPUT_TOPICS, OUTPUTS, base_params, expected_topic, output_values

PARAMETER_EVENT = "rcl_interfaces/msg/ParameterEvent"
_NOTHING = "replay nothing: the node steps nothing at a held input the limits refuse"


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


def _changes(bag: Bag) -> list[tuple[int, dict[str, object]]]:
    """The bag's parameter changes in time order."""
    changes: list[tuple[int, dict[str, object]]] = []
    for t, event in bag.decoded("/parameter_events", {PARAMETER_EVENT}):
        try:
            values = {p.name: parameter_value_to_python(p.value) for p in event.changed_parameters}
        except RuntimeError as exc:  # rclpy's error for an unset value type
            bag.warnings.append(f"{bag.path}: parameter change at {t * 1e-9:.3f} s unreadable ({exc}); skipped")
            continue
        changes.append((t, values))
    return changes


def _streams(
    bag: Bag,
) -> tuple[list[tuple[int, str, float]], list[tuple[int, dict[str, object]]], dict[int, dict[str, float]]]:
    """The bag's engine inputs in time order, its parameter changes, and its
    expected outputs by tick time (ns)."""
    inputs: list[tuple[int, str, float]] = []
    expected: dict[int, dict[str, float]] = {}
    for topic in INPUT_TOPICS:
        inputs.extend((t, topic, float(msg.data)) for t, msg in bag.decoded(topic, NUMERIC_TYPES))
    inputs.sort(key=lambda i: i[0])  # stable: the bag's order within an instant
    changes = _changes(bag)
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

    def unanswered(self, tick_ns: int, expected: dict[str, float], reason: str) -> None:
        """A tick the node steps nothing at: each expected output a mismatch."""
        for topic, value in expected.items():
            self.compared += 1
            self.failures += 1
            if self.failures <= 20:
                self.mismatches.append(f"{topic} at {tick_ns * 1e-9:.3f} s: expected {value!r}, {_NOTHING} ({reason})")

    def listed(self) -> list[str]:
        """The mismatches, with a count of those left out."""
        if self.failures > len(self.mismatches):
            return [*self.mismatches, f"... {self.failures - len(self.mismatches)} more"]
        return self.mismatches


def replay_per_message(
    bag: Bag, params: ChainParams | None = None, rtol: float = 1e-9, atol: float = 1e-9
) -> ReplayReport:
    """:func:`replay`, one tick at a time through ChainSimulator.step, as
    the node steps: the same damage left out with the same warnings."""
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
        try:
            state = sim.step(dt, feed.held["/engine/speed"], feed.held["/engine/torque"])
        except ValueError as exc:
            # As the node: a held input that limits lowered since refuse steps
            # nothing and publishes nothing.
            comparison.unanswered(tick_ns, expected[tick_ns], str(exc))
            continue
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


Ints = npt.NDArray[np.int64]
Floats = npt.NDArray[np.float64]


class _Segments:
    """The models a replay steps with: the bag's parameter changes applied
    in order at the first tick at or after each, a refused one a warning on
    the bag, as the node applies them. A tick's inputs are taken before its
    changes and its step made after."""

    def __init__(
        self, bag: Bag, params: ChainParams, changes: list[tuple[int, dict[str, object]]], ticks: Ints
    ) -> None:
        self.initial = ChainModel(params)
        self.starts = [0]
        self.models = [self.initial]
        for t, values in changes:
            at = int(np.searchsorted(ticks, t, side="left"))
            if at == ticks.size:
                break  # after the last tick: never taken
            try:
                params = params.with_values(values)
                model = ChainModel(params)
            except ParameterError as exc:
                bag.warnings.append(f"{bag.path}: parameter change at {t * 1e-9:.3f} s rejected: {exc}")
                continue
            if at == self.starts[-1]:
                self.models[-1] = model
            else:
                self.starts.append(at)
                self.models.append(model)
        self.ends = [*self.starts[1:], ticks.size]

    def stepping(self, tick: int) -> ChainModel:
        """The model tick ``tick`` steps with."""
        return self.models[int(np.searchsorted(self.starts, tick, side="right")) - 1]

    def taking(self, tick: int) -> ChainModel:
        """The model in force while tick ``tick``'s inputs are taken."""
        return self.initial if tick == 0 else self.stepping(tick - 1)

    def limit(self, size: int, attribute: str, taking: bool) -> Floats:
        """A model limit at each tick: for its step, or (``taking``) while
        its inputs are taken, before its parameter changes."""
        after = np.empty(size)
        for a, b, model in zip(self.starts, self.ends, self.models, strict=True):
            after[a:b] = getattr(model, attribute)
        if not taking or size == 0:
            return after
        before = np.roll(after, 1)
        before[0] = getattr(self.initial, attribute)
        return before


def _held(ticks: Ints, times: Ints, values: Floats, limit: Floats) -> tuple[Floats, tuple[int, float, int] | None]:
    """A topic's input held at each tick, as the node holds it: the last
    value taken at or before the tick (each at the first tick at or after
    it), 0 before the first; a value not finite or beyond the ``limit`` in
    force when it is taken is refused, the last one held. Also the count,
    first value and tick of the refused ones (None if none are)."""
    taken = np.searchsorted(ticks, times, side="left")
    used = taken < ticks.size
    taken, values = taken[used], values[used]
    good = np.abs(values) <= limit[taken]  # NaN fails it
    refused = np.flatnonzero(~good)
    first = (int(refused.size), float(values[refused[0]]), int(taken[refused[0]])) if refused.size else None
    last = np.searchsorted(taken[good], np.arange(ticks.size), side="right") - 1
    held = np.zeros(ticks.size)
    have = last >= 0
    held[have] = values[good][last[have]]
    return held, first


def _expected(bag: Bag) -> tuple[Ints, dict[str, tuple[npt.NDArray[np.intp], Floats]]]:
    """The ticks (the times expected outputs are stamped with) and each
    output's expected values with the ticks they belong to, the last of a
    time where there are several."""
    raw = {output: bag.numbers(expected_topic(output), NUMERIC_TYPES) for output in OUTPUTS}
    ticks = np.unique(np.concatenate([t for t, _ in raw.values()]))
    per_output = {}
    for output, (times, values) in raw.items():
        last = np.append(times[1:] != times[:-1], True) if times.size else np.empty(0, dtype=bool)
        per_output[output] = (np.searchsorted(ticks, times[last]), values[last])
    return ticks, per_output


def _ripple(models: _Segments, speed: Floats, dt: Floats) -> Floats:
    """Each tick's chordal ripple factor (1 where it is off), from the
    driving angle before the step, wrapped after each as the simulator
    wraps it: the recurrence is one pass in Python, bit for bit."""
    factor = np.ones(speed.size)
    if not any(m.chordal_ripple for m in models.models):
        return factor
    two_pi = 2.0 * math.pi
    angles = list(
        itertools.accumulate(
            zip(speed.tolist(), dt.tolist(), strict=True), lambda a, wd: (a + wd[0] * wd[1]) % two_pi, initial=0.0
        )
    )
    for a, b, model in zip(models.starts, models.ends, models.models, strict=True):
        if model.chordal_ripple:
            factor[a:b] = [chordal_ripple_factor(x, model.driving_teeth) for x in angles[a:b]]
    return factor


def replay(bag: Bag, params: ChainParams | None = None, rtol: float = 1e-9, atol: float = 1e-9) -> ReplayReport:
    """The bag's inputs through the model at its ticks, against its expected
    outputs, on whole arrays. A topic of another type than the node's and a
    message that does not decode are damage: left out, with a warning on the
    bag; so are a parameter change the model refuses and an input it refuses
    (not finite, beyond the limits), as the node refuses them, holding the
    last input. The same report as :func:`replay_per_message`."""
    inputs = [bag.numbers(topic, NUMERIC_TYPES) for topic in INPUT_TOPICS]
    changes = _changes(bag)
    ticks, expected = _expected(bag)
    models = _Segments(bag, params or base_params(), changes, ticks)
    size = ticks.size
    held = []
    for topic, (times, values), limit in zip(INPUT_TOPICS, inputs, ("max_speed_rad_s", "max_torque_Nm"), strict=True):
        values_held, refused = _held(ticks, times, values, models.limit(size, limit, taking=True))
        held.append(values_held)
        if refused is not None:
            count, value, tick = refused
            model = models.taking(tick)
            error = model.speed_error(value) if topic == INPUT_TOPICS[0] else model.torque_error(value)
            bag.warnings.append(
                f"{bag.path}: {count} inputs on {bag.recorded_name(topic)} refused, as the node refuses them ({error})"
            )
    speed, torque = held
    unusable = ~(
        (np.abs(speed) <= models.limit(size, "max_speed_rad_s", taking=False))
        & (np.abs(torque) <= models.limit(size, "max_torque_Nm", taking=False))
    )
    # As the node: a held input that limits lowered since refuse steps
    # nothing at that tick (the angle stays) and publishes nothing.
    stepped = ~unusable
    reasons = {
        int(k): str(models.stepping(int(k)).input_error(float(speed[k]), float(torque[k])))
        for k in np.flatnonzero(unusable)[:20]
    }
    # The step in whole nanoseconds, divided once: what the node steps by.
    dt = np.concatenate([[0.0], np.diff(ticks).astype(np.float64) / 1e9]) if size else np.empty(0)
    ripple = _ripple(models, np.where(stepped, speed, 0.0), dt)
    outputs = {topic: np.full(size, np.nan) for topic in OUTPUTS}
    outside = np.zeros(size, dtype=bool)
    for a, b, model in zip(models.starts, models.ends, models.models, strict=True):
        at = np.flatnonzero(stepped[a:b]) + a
        r = model.evaluate_array(speed[at], torque[at])
        for topic, attr in OUTPUTS.items():
            outputs[topic][at] = getattr(r, attr)
        outside[at] = r.extrapolated
    outputs["wheel/torque"] /= ripple
    outputs["wheel/speed"] *= ripple
    compared, failures, worst, mismatches = _compared(ticks, expected, outputs, unusable, reasons, rtol, atol)
    return ReplayReport(
        size,
        compared,
        mismatches if failures <= len(mismatches) else [*mismatches, f"... {failures - len(mismatches)} more"],
        worst,
        (ticks[stepped] * 1e-9).tolist(),
        outside[stepped].tolist(),
        ticks[stepped].tolist(),
        {topic: values[stepped].tolist() for topic, values in outputs.items()} if stepped.any() else {},
    )


def _compared(
    ticks: Ints,
    expected: dict[str, tuple[npt.NDArray[np.intp], Floats]],
    outputs: dict[str, Floats],
    unanswered: npt.NDArray[np.bool_],
    reasons: dict[int, str],
    rtol: float,
    atol: float,
) -> tuple[int, int, float, list[str]]:
    """The outputs against the expected values as arrays: how many were
    compared and failed (every one of an ``unanswered`` tick, for its
    ``reasons``), the largest relative error, and the first 20 mismatches in
    the order of the ticks, then of the outputs."""
    failed: list[tuple[int, int, str, float, float]] = []
    compared = failures = 0
    worst = 0.0
    for rank, (topic, (at, values)) in enumerate(expected.items()):
        got = outputs[topic][at]
        err = np.abs(got - values)
        bad = np.flatnonzero((err > atol + rtol * np.abs(values)) | unanswered[at])
        compared += at.size
        failures += bad.size
        if at.size:
            # NaN is never the largest, as Python's max keeps the first.
            worst = max(worst, float(np.fmax.reduce(err / np.maximum(np.abs(values), 1e-300), initial=0.0)))
        failed.extend((int(at[i]), rank, topic, float(values[i]), float(got[i])) for i in bad[:20].tolist())
    failed.sort()
    return (
        compared,
        failures,
        worst,
        [
            f"{topic} at {int(ticks[k]) * 1e-9:.3f} s: expected {value!r}, "
            + (f"{_NOTHING} ({reasons[k]})" if unanswered[k] else f"replay {got!r}")
            for k, _, topic, value, got in failed[:20]
        ],
    )
