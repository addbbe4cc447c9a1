"""Core benchmarks: one full scalar simulator step, one coupled-drive step
in closed loop (with and without a cush drive), numpy throughput, and the
numpy path's cost over the bare equations'."""

from __future__ import annotations

import ctypes
import time

import numpy as np
from chain_model_py.coupled import CoupledDrive

from chain_model_py import ChainModel, ChainParams, ChainSimulator

from .bare import BareEquations, FloatArray, physical_points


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


def coupled_step_us(cush_stiffness: float, repeats: int = 7, steps: int = 5000) -> float:
    """Best over ``repeats`` runs of the mean time of one CoupledDrive.step
    at 1 kHz between an engine (0.3 kg m^2) and a vehicle (20 kg m^2)
    integrated by explicit Euler, the engine's torque alternating between
    100 and -30 N*m every 0.5 s (drive, lash crossing, engine braking)."""
    params = ChainParams.from_values({"drive.cush_stiffness": cush_stiffness, "drive.cush_free_play": 0.02})
    runs = []
    for _ in range(repeats):
        drive = CoupledDrive(ChainModel(params))
        w_p, w_w, dt = 300.0, 120.0, 1e-3
        t0 = time.perf_counter()
        for i in range(steps):
            state = drive.step(dt, w_p, w_w)
            torque = 100.0 if (i // 500) % 2 == 0 else -30.0
            w_p += (torque - state.load_torque_Nm) / 0.3 * dt
            w_w += (state.hub_torque_Nm - 2.0 * w_w) / 20.0 * dt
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


def array_path_ratio(points: int = 1_000_000, repeats: int = 11) -> dict[str, float]:
    """ChainModel.evaluate_array's time over the bare equations' (:mod:`.bare`)
    on the same ``points`` points inside the envelope, where the two must
    agree (checked first), each the best of ``repeats`` runs, the two
    alternating; and the bare equations' rate, points/s."""
    params = ChainParams.defaults()
    model, bare = ChainModel(params), BareEquations(params)
    w, c = physical_points(bare, params, points, np.random.default_rng(4))
    check_agreement(model, bare, w, c)
    _keep_freed_memory()
    model_s, bare_s = [], []
    for _ in range(repeats):
        model_s.append(_timed(lambda: model.evaluate_array(w, c)))
        bare_s.append(_timed(lambda: bare.evaluate(w, c)))
    return {"array_path_ratio": min(model_s) / min(bare_s), "bare_points_per_s": points / min(bare_s)}


def check_agreement(model: ChainModel, bare: BareEquations, w: FloatArray, c: FloatArray) -> None:
    """Raise AssertionError unless evaluate_array gives the bare equations'
    numbers, unflagged, at speeds ``w`` and torques ``c`` inside the envelope."""
    arrays, expected = model.evaluate_array(w, c), bare.evaluate(w, c)
    for name, value in expected._asdict().items():
        np.testing.assert_allclose(getattr(arrays, name), value, rtol=1e-12, atol=0.0, err_msg=name)
    np.testing.assert_allclose(arrays.tight_tension_N, bare.tight_tension_N(expected, c), rtol=1e-12, atol=0.0)
    # eta_T - eta cancels where the two meet: to rounding of the whole loss.
    driven_error = np.abs(arrays.driven_loss_power_W - bare.driven_loss_power_W(expected))
    assert (driven_error <= 1e-12 * expected.loss_power_W).all(), "driven_loss_power_W"
    assert not arrays.flags.any(), "flags set inside the envelope"


# glibc's mallopt parameters.
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3


def _keep_freed_memory() -> None:
    """Have glibc keep freed arrays for the next ones rather than give them
    back to the kernel, which must fault them in and zero them again.
    Whether glibc would depends on the heap's history, and the zeroing is
    not the arithmetic compared: up to a third of the bare equations' time,
    and more of it in theirs than in the model's, since they allocate twice
    as many full-size arrays.  For the rest of the process."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return  # not glibc: the times include what the allocator does
    libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20)  # glibc's largest, above the 8 MB arrays
    libc.mallopt(_M_TRIM_THRESHOLD, 1 << 30)


def _timed(fn: object) -> float:
    t0 = time.perf_counter()
    fn()  # type: ignore[operator]
    return time.perf_counter() - t0


def run() -> dict[str, float]:
    return {
        "scalar_step_us": scalar_step_us(),
        "coupled_step_us": coupled_step_us(0.0),
        "coupled_cush_step_us": coupled_step_us(5000.0),
        "numpy_points_per_s": numpy_points_per_s(),
        # Last: it sets the allocator for the rest of the process.
        **array_path_ratio(),
    }
