"""The time-stepping simulator: energy balance, determinism, chordal ripple."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from chain_model_py import ChainModel, ChainParams, ChainSimulator


def ride(sim: ChainSimulator, n: int = 3000, dt: float = 1e-3) -> list[tuple[float, ...]]:
    out: list[tuple[float, ...]] = []
    for i in range(n):
        t = i * dt
        speed = 400.0 * math.sin(0.7 * t) + 50.0
        torque = 120.0 * math.cos(1.3 * t)
        s = sim.step(dt, speed, torque)
        out.append((s.wheel_torque_Nm, s.wheel_speed_rad_s, s.energy_in_J, s.energy_lost_driving_J))
    return out


def test_energy_balances(default_model: ChainModel) -> None:
    sim = ChainSimulator(default_model)
    ride(sim)
    state = sim.step(0.0, 0.0, 0.0)
    assert state.energy_in_J > 1000.0
    assert state.energy_in_J == pytest.approx(state.energy_out_J + state.energy_lost_J, rel=1e-12)
    assert min(state.energy_out_J, state.energy_lost_driving_J, state.energy_lost_driven_J) > 0
    # The bags' summaries hold this sum: its order is theirs, bit for bit.
    assert state.energy_lost_J == state.energy_lost_driving_J + state.energy_lost_driven_J


@given(st.lists(st.tuples(st.floats(0, 0.01), st.floats(-2000, 2000), st.floats(-400, 400)), max_size=50))
def test_energy_totals_never_decrease(steps: list[tuple[float, float, float]]) -> None:
    sim = ChainSimulator(ChainModel(ChainParams.defaults()))
    before = (0.0, 0.0, 0.0, 0.0)
    for dt, w, c in steps:
        s = sim.step(dt, w, c)
        now = (s.energy_in_J, s.energy_out_J, s.energy_lost_driving_J, s.energy_lost_driven_J)
        assert all(b <= a for a, b in zip(now, before, strict=True))
        before = now


def test_deterministic(default_model: ChainModel) -> None:
    assert ride(ChainSimulator(default_model)) == ride(ChainSimulator(default_model))


def test_angles_follow_the_ratio(default_model: ChainModel) -> None:
    sim = ChainSimulator(default_model)
    for _ in range(1000):
        s = sim.step(1e-3, 1.0, 50.0)
    assert s.driving_angle_rad == pytest.approx(1.0, rel=1e-12)
    assert s.driven_angle_rad == pytest.approx(0.4, rel=1e-12)
    assert s.time_s == pytest.approx(1.0)


def test_chordal_ripple_keeps_mean_ratio_and_power() -> None:
    model = ChainModel(ChainParams.from_values({"model.chordal_ripple": True}))
    sim = ChainSimulator(model)
    w, dt = 100.0, 1e-5
    steps = round(2 * math.pi / 16 / w / dt) * 16  # one revolution of the driving sprocket
    speeds, powers = [], []
    for _ in range(steps):
        s = sim.step(dt, w, 100.0)
        speeds.append(s.wheel_speed_rad_s)
        powers.append(s.wheel_speed_rad_s * s.wheel_torque_Nm)
    assert np.mean(speeds) == pytest.approx(0.4 * w, rel=1e-4)
    spread = (max(speeds) - min(speeds)) / max(speeds)
    assert spread == pytest.approx(1 - math.cos(math.pi / 16), rel=0.02)
    assert np.allclose(powers, s.result.output_power_W, rtol=1e-12)


def test_ripple_off_by_default(default_model: ChainModel) -> None:
    sim = ChainSimulator(default_model)
    speeds = {sim.step(1e-3, 100.0, 50.0).wheel_speed_rad_s for _ in range(100)}
    assert speeds == {40.0}


def test_bad_steps_are_rejected_and_change_nothing(default_model: ChainModel) -> None:
    sim = ChainSimulator(default_model)
    sim.step(0.01, 300.0, 100.0)
    snapshot = (sim.time_s, sim.energy_in_J, sim.driving_angle_rad)
    for dt, w, c in (
        (math.nan, 1.0, 1.0),
        (-1.0, 1.0, 1.0),
        (0.01, math.nan, 1.0),
        (0.01, 1.0, math.inf),
        (0.01, 1e9, 1.0),
        (0.01, 1.0, -1e9),
    ):
        with pytest.raises(ValueError):
            sim.step(dt, w, c)
    assert (sim.time_s, sim.energy_in_J, sim.driving_angle_rad) == snapshot


def test_model_swap_keeps_state(default_model: ChainModel) -> None:
    sim = ChainSimulator(default_model)
    sim.step(1.0, 300.0, 100.0)
    energy = sim.energy_in_J
    sim.set_model(ChainModel(ChainParams.from_values({"sprocket_set": "15-36"})))
    s = sim.step(1.0, 300.0, 100.0)
    assert s.energy_in_J == pytest.approx(2 * energy)
    assert s.wheel_speed_rad_s == pytest.approx(300.0 * 15 / 36)
