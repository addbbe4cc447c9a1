"""Core benchmarks: one full scalar simulator step, and numpy throughput."""

from __future__ import annotations

import time

import numpy as np

from chain_model_py import ChainModel, ChainParams, ChainSimulator


def scalar_step_us(repeats: int = 15, steps: int = 20000) -> float:
    """Best over ``repeats`` runs of the mean time of one
    ChainSimulator.step (validation, model, ripple check, energy totals) on
    a varying operating point that crosses every regime."""
    sim = ChainSimulator(ChainModel(ChainParams.defaults()))
    rng = np.random.default_rng(1)
    speeds = [float(x) for x in rng.uniform(-200.0, 1200.0, steps)]
    torques = [float(x) for x in rng.uniform(-60.0, 200.0, steps)]
    step = sim.step
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for w, c in zip(speeds, torques, strict=True):
            step(0.001, w, c)
        runs.append((time.perf_counter() - t0) / steps * 1e6)
    return min(runs)


def numpy_points_per_s(points: int = 1_000_000, repeats: int = 7) -> float:
    """Best-of-``repeats`` rate of ChainModel.evaluate_array on 10^6 points
    spread over twice the envelope in every direction, on one core."""
    model = ChainModel(ChainParams.defaults())
    rng = np.random.default_rng(2)
    w = rng.uniform(-2000.0, 2000.0, points)
    c = rng.uniform(-400.0, 400.0, points)
    model.evaluate_array(w[:1000], c[:1000])
    best = min(_timed(lambda: model.evaluate_array(w, c)) for _ in range(repeats))
    return points / best


def _timed(fn: object) -> float:
    t0 = time.perf_counter()
    fn()  # type: ignore[operator]
    return time.perf_counter() - t0


def run() -> dict[str, float]:
    return {"scalar_step_us": scalar_step_us(), "numpy_points_per_s": numpy_points_per_s()}
