"""Deterministic replay: a bag's inputs through chain_model_py at its
recorded tick times, against its recorded expected outputs."""

from __future__ import annotations

from dataclasses import dataclass, field

from rclpy.parameter import parameter_value_to_python

from chain_model_py import ChainModel, ChainParams, ChainSimulator

from .bag import Bag
from .scenarios import EXPECTED_PREFIX, base_params, output_values


@dataclass
class ReplayReport:
    ticks: int
    compared: int
    mismatches: list[str]
    max_relative_error: float
    tick_times_s: list[float] = field(default_factory=list)
    extrapolated: list[bool] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.mismatches and self.ticks > 0


def replay(bag: Bag, params: ChainParams | None = None, rtol: float = 1e-9, atol: float = 1e-9) -> ReplayReport:
    params = params or base_params()
    sim = ChainSimulator(ChainModel(params))
    inputs: list[tuple[int, str, float]] = []
    changes: list[tuple[int, dict[str, object]]] = []
    expected: dict[int, dict[str, float]] = {}
    for m in bag.messages:
        if m.topic in ("/engine/speed", "/engine/torque"):
            inputs.append((m.log_time_ns, m.topic, float(m.decode().data)))
        elif m.topic == "/parameter_events":
            event = m.decode()
            changes.append(
                (m.log_time_ns, {p.name: parameter_value_to_python(p.value) for p in event.changed_parameters})
            )
        elif m.topic.startswith(EXPECTED_PREFIX):
            expected.setdefault(m.log_time_ns, {})[m.topic.removeprefix(EXPECTED_PREFIX)] = float(m.decode().data)
    held = {"/engine/speed": 0.0, "/engine/torque": 0.0}
    i = c = 0
    last = None
    mismatches: list[str] = []
    worst = 0.0
    compared = failures = 0
    times: list[float] = []
    outside: list[bool] = []
    for tick_ns in sorted(expected):
        while i < len(inputs) and inputs[i][0] <= tick_ns:
            held[inputs[i][1]] = inputs[i][2]
            i += 1
        while c < len(changes) and changes[c][0] <= tick_ns:
            params = params.with_values(changes[c][1])
            sim.set_model(ChainModel(params))
            c += 1
        dt = 0.0 if last is None else (tick_ns - last) * 1e-9
        last = tick_ns
        state = sim.step(dt, held["/engine/speed"], held["/engine/torque"])
        times.append(tick_ns * 1e-9)
        outside.append(state.result.extrapolated)
        outputs = output_values(state)
        for topic, value in expected[tick_ns].items():
            got = outputs[topic]
            compared += 1
            err = abs(got - value)
            if err > atol + rtol * abs(value):
                failures += 1
                if failures <= 20:  # enough to see the pattern
                    mismatches.append(f"{topic} at {tick_ns * 1e-9:.3f} s: expected {value!r}, replay {got!r}")
            worst = max(worst, err / max(abs(value), 1e-300))
    if failures > len(mismatches):
        mismatches.append(f"... {failures - len(mismatches)} more")
    return ReplayReport(len(expected), compared, mismatches, worst, times, outside)
