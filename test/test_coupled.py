"""The coupled drive in closed loop with an engine inertia and a vehicle
inertia integrated here, as an engine model and a vehicle model would
(explicit Euler on the torques the drive returns), with and without a cush
drive.  Oracles: Newton's and Hooke's laws at steady state, the kinematic
mode at the same operating point, energy conservation, the eigenfrequencies
of the linearised two- and three-inertia systems, the lash's and the free
play's widths."""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt
import pytest
from chain_model_py.coupled import BREAKING_LOAD_FACTOR, SLACK, CoupledDrive, CoupledState
from chain_model_py.geometry import kinematic_radius_m
from hypothesis import example, given, settings
from hypothesis import strategies as st

from chain_model_py import ChainModel, ChainParams, dead_band

MODEL = ChainModel(ChainParams.defaults())
CUSH = {"cush_stiffness": 5000.0, "cush_damping": 20.0, "cush_free_play": 0.02, "sprocket_inertia": 0.02}


def drive_model(**drive: float) -> ChainModel:
    """The default model with these ``drive.*`` parameters."""
    return ChainModel(ChainParams.from_values({f"drive.{k}": v for k, v in drive.items()}))


DAMPED = drive_model(chain_damping=2.0e4)
"""A chain damped enough for the explicit loops here: the step's mean force
lags half a step, which the chain's damping must beat (chain-model dynamics)."""


R_P = kinematic_radius_m(16, 0.015875)
R_C = kinematic_radius_m(40, 0.015875)


def closed_loop(
    model: ChainModel,
    engine_torque: float,
    load_per_speed: float,
    seconds: float,
    j_engine: float = 0.3,
    j_vehicle: float = 20.0,
    speed: float = 300.0,
    dt: float = 1e-3,
    road_torque: float = 0.0,
) -> tuple[CoupledDrive, CoupledState, float, float]:
    drive = CoupledDrive(model)
    w_p, w_w = speed, speed * R_P / R_C
    state = drive.step(0.0, w_p, w_w)
    for _ in range(round(seconds / dt)):
        state = drive.step(dt, w_p, w_w)
        w_p += (engine_torque - state.load_torque_Nm) / j_engine * dt
        w_w += (state.hub_torque_Nm + road_torque - load_per_speed * w_w) / j_vehicle * dt
    return drive, state, w_p, w_w


@pytest.mark.parametrize("cush", [False, True], ids=["chain", "cush drive"])
@pytest.mark.parametrize(
    ("engine_torque", "road_torque"),
    [(100.0, 0.0), (-30.0, 315.0)],  # drive; engine braking down a hill that pushes with 315 N*m
    ids=["drive", "engine braking"],
)
def test_steady_state_is_the_kinematic_mode(engine_torque: float, road_torque: float, cush: bool) -> None:
    model = drive_model(**CUSH) if cush else DAMPED
    # Drag 2 N*m s/rad and 4 kg m^2: a vehicle time constant of 2 s, 60 s is 30 of them.
    _, state, w_p, w_w = closed_loop(model, engine_torque, 2.0, 60.0, j_vehicle=4.0, road_torque=road_torque)
    # Newton at steady state: the engine's torque is the chain's load, the
    # hub torque is the road load, and the sprockets turn at the ratio.
    assert state.load_torque_Nm == pytest.approx(engine_torque, rel=1e-6)
    assert state.hub_torque_Nm == pytest.approx(2.0 * w_w - road_torque, rel=1e-6)
    assert w_w == pytest.approx(w_p * R_P / R_C, rel=1e-6)
    kinematic = MODEL.evaluate(w_p, engine_torque)
    assert state.hub_torque_Nm == pytest.approx(kinematic.wheel_torque_Nm, rel=1e-6)
    for field in ("slack_tension_N", "driving_loss_power_W", "driven_loss_power_W"):
        assert getattr(state.result, field) == pytest.approx(getattr(kinematic, field), rel=1e-5), field
    # One force: the spans differ by the chain force, which does the chain's
    # work on the kinematic radius (eq. 3 with r_p): T_t = T_s + eta_T |C_p| / r_p.
    force = kinematic.tension_efficiency * abs(engine_torque) / R_P
    assert abs(state.chain_force_N) == pytest.approx(force, rel=1e-6)
    assert state.result.tight_tension_N == pytest.approx(kinematic.slack_tension_N + force, rel=1e-6)
    if cush:
        # Hooke: the cush drive carries the hub torque at a twist beyond half its free play.
        q = model.params.drive
        twist = math.copysign(abs(state.hub_torque_Nm) / q.cush_stiffness + 0.5 * q.cush_free_play, state.hub_torque_Nm)
        assert state.cush_twist_rad == pytest.approx(twist, rel=1e-5)
        assert state.sprocket_speed_rad_s == pytest.approx(w_w, rel=1e-9)


def books(state: CoupledState, stored_at_start: float) -> float:
    """What the energy books leave unexplained, J."""
    return (
        state.energy_in_J
        - state.energy_out_J
        - state.energy_lost_driving_J
        - state.energy_lost_driven_J
        - state.energy_lost_damping_J
        - state.energy_lost_cush_J
        - state.energy_lost_break_J
        - (state.stored_energy_J - stored_at_start)
    )


speed_history = st.lists(
    st.tuples(st.floats(-50.0, 600.0), st.floats(-0.2, 0.2)), min_size=5, max_size=40
)  # engine speed, relative slip of the hub against the ratio


def run_history(
    drive: CoupledDrive, history: list[tuple[float, float]], dt: float = 1e-3
) -> tuple[CoupledState, float]:
    """The drive over ``history``; its last state and the energy that went
    through it, J: the work in and out at the published step-mean torques, as
    magnitudes, or what the drive booked in, out, stored or lost to a break
    if that is more (a step can carry energy whose end torques are zero)."""
    throughput = 0.0
    state = drive.step(0.0, 0.0, 0.0)
    # Speeds as an engine and a vehicle model give them: continuous, here
    # ramps of 50 ms between the history's points.
    last = (0.0, 0.0)
    for w_p1, slip in history:
        for i in range(1, 51):
            w_p = last[0] + (w_p1 - last[0]) * i / 50
            w_w = w_p * R_P / R_C * (1.0 + (last[1] + (slip - last[1]) * i / 50) * 0.01)
            state = drive.step(dt, w_p, w_w)
            throughput += (abs(state.load_torque_Nm * w_p) + abs(state.hub_torque_Nm * w_w)) * dt
        last = (w_p1, slip)
    assert all(math.isfinite(x) for x in state[:-1] if isinstance(x, float))
    booked = (abs(state.energy_in_J), abs(state.energy_out_J), state.stored_energy_J, state.energy_lost_break_J)
    return state, max(throughput, *booked)


@settings(max_examples=40)
@given(speed_history, st.sampled_from([1e7, 1e9]))
def test_energy_books_close(history: list[tuple[float, float]], stiffness: float) -> None:
    """Any speeds an engine and a vehicle model give, for a typical and a
    very stiff chain: work in = work out + losses + stored energy, to
    rounding (the step's mean force is the discrete gradient)."""
    drive = CoupledDrive(drive_model(chain_stiffness=stiffness))
    stored = drive.stored_energy_J()
    state, throughput = run_history(drive, history)
    assert abs(books(state, stored)) <= 1e-9 * throughput + 1e-9


@settings(max_examples=40, deadline=None)
@given(speed_history, st.sampled_from([1e7, 1e9]), st.sampled_from([2000.0, 1e5]), st.sampled_from([0.0, 0.05]))
def test_energy_books_close_to_rounding_with_a_cush_drive(
    history: list[tuple[float, float]], stiffness: float, cush_stiffness: float, free_play: float
) -> None:
    """With a cush drive each sub-step is a discrete-gradient step: the
    springs' and the rear sprocket's energies change by exactly the work
    booked, so the books close to rounding, not to the step's error."""
    drive = CoupledDrive(
        drive_model(chain_stiffness=stiffness, cush_stiffness=cush_stiffness, cush_free_play=free_play)
    )
    stored = drive.stored_energy_J()
    state, throughput = run_history(drive, history)
    assert abs(books(state, stored)) <= 1e-9 * throughput + 1e-9


@pytest.mark.parametrize("cush", [False, True], ids=["chain", "cush drive"])
def test_the_total_loss_is_what_went_in_and_neither_came_out_nor_stays_stored(cush: bool) -> None:
    """Driving, a lash crossing and engine braking in closed loop."""
    drive = CoupledDrive(drive_model(**CUSH) if cush else DAMPED)
    w_p, w_w, dt = 300.0, 120.0, 1e-3
    state = drive.step(0.0, w_p, w_w)
    stored = state.stored_energy_J  # the rear sprocket's spin, with a cush drive
    for i in range(2000):
        state = drive.step(dt, w_p, w_w)
        w_p += ((100.0 if i < 1000 else -30.0) - state.load_torque_Nm) / 0.3 * dt
        w_w += (state.hub_torque_Nm - 2.0 * w_w) / 20.0 * dt
    assert min(state.energy_lost_driving_J, state.energy_lost_driven_J, state.energy_lost_damping_J) > 0.0
    assert (state.energy_lost_cush_J > 0.0) == cush
    unaccounted = state.energy_in_J - state.energy_out_J - (state.stored_energy_J - stored)
    # Both paths' steps are discrete gradients: the books close to rounding.
    throughput = max(abs(state.energy_in_J), abs(state.energy_out_J))
    assert state.energy_lost_J == pytest.approx(unaccounted, abs=1e-9 * throughput)
    # The bags' summaries hold this sum: its order is theirs, bit for bit.
    assert state.energy_lost_J == (
        state.energy_lost_driving_J
        + state.energy_lost_driven_J
        + state.energy_lost_damping_J
        + state.energy_lost_cush_J
        + state.energy_lost_break_J
    )


def ring_frequency(model: ChainModel, j_engine: float, j_vehicle: float, signal: str = "stretch_m") -> float:
    """The frequency of ``signal``'s ringing after a small torque step, rad/s."""
    dt = 1e-4
    drive, state, w_p, w_w = closed_loop(model, 100.0, 0.0, 0.0, j_engine, j_vehicle)
    params = model.params.drive
    # Start taut at the steady force for 100 N*m, then step to 110 N*m.
    drive.stretch_m = 0.5 * model.params.lash_m + 100.0 / R_P / params.chain_stiffness
    if params.cush_stiffness > 0.0:
        drive.twist_rad = 100.0 * R_C / R_P / params.cush_stiffness
    trace = []
    for _ in range(round(0.3 / dt)):
        state = drive.step(dt, w_p, w_w)
        w_p += (110.0 - state.load_torque_Nm) / j_engine * dt
        w_w += state.hub_torque_Nm / j_vehicle * dt
        trace.append(getattr(state, signal))
    return dominant_frequency(np.array(trace), dt)


def dominant_frequency(trace: npt.NDArray[np.float64], dt: float) -> float:
    """The strongest line of a sampled signal's spectrum, rad/s."""
    x = trace - np.mean(trace)
    # The strongest line of the spectrum, refined by a parabola through its
    # neighbours (the ringing is lightly damped, one line dominates).
    window = np.hanning(len(x))
    spectrum = np.abs(np.fft.rfft(x * window, n=16 * len(x)))
    spectrum[:16] = 0.0  # the mean and the slow drift
    k = int(np.argmax(spectrum))
    a, b, c = np.log(spectrum[k - 1 : k + 2])
    peak = k + 0.5 * (a - c) / (a - 2 * b + c)
    return float(2.0 * math.pi * peak / (16 * len(x) * dt))


def test_a_torque_step_rings_at_the_two_inertia_frequency() -> None:
    # Lightly damped (zeta 0.1): the loop at 0.1 ms is stable, the line sharp.
    model = drive_model(chain_damping=8000.0, chain_free_play_mm=0.0)
    j_e, j_v = 0.3, 20.0
    # Both inertias reflected to the chain's travel: m = J / r^2.
    m_e, m_v = j_e / R_P**2, j_v / R_C**2
    expected = math.sqrt(model.params.drive.chain_stiffness * (1.0 / m_e + 1.0 / m_v))
    assert ring_frequency(model, j_e, j_v) == pytest.approx(expected, rel=0.03)


def test_a_torque_reversal_crosses_a_dead_band_of_the_lash_width() -> None:
    lash = 0.004
    # A rating the reverse pull at the end stays under: the chain must not part.
    drive = CoupledDrive(drive_model(rated_tensile_load=1e6))
    drive.set_lash(lash)
    w_w = 300.0 * R_P / R_C
    drive.step(0.0, 300.0, w_w)
    drive.stretch_m = 0.5 * lash + 2e-4  # taut, driving
    # The engine slows through the chain's slack: stretch falls linearly.
    stretches, forces = [], []
    for _ in range(400):
        state = drive.step(1e-4, 300.0 - 10.0, w_w)
        stretches.append(state.stretch_m)
        forces.append(state.chain_force_N)
        if state.lash_state == SLACK:
            assert state.chain_force_N == 0.0
    x, f = np.array(stretches), np.array(forces)
    inside = x[f == 0.0]
    assert inside.max() - inside.min() == pytest.approx(lash, rel=0.02)
    assert f[0] > 0.0 and f[-1] < 0.0  # from taut driving through the slack to taut in reverse


def span_law_mean(k: float, c: float, lash: float, x0: float, v: float, dt: float, samples: int = 200001) -> float:
    """The time mean over a step of a tension-only span law, N, by the
    trapezoidal rule on a fine grid: the upper span pulls k (x - s/2) + c v
    when that is positive, the lower one k (x + s/2) + c v when negative,
    neither within the lash."""
    x = x0 + v * np.linspace(0.0, dt, samples)
    upper = np.where(x > 0.5 * lash, np.maximum(k * (x - 0.5 * lash) + c * v, 0.0), 0.0)
    lower = np.where(x < -0.5 * lash, np.minimum(k * (x + 0.5 * lash) + c * v, 0.0), 0.0)
    f = upper + lower
    return float((f[1:] + f[:-1]).sum() * 0.5 / (samples - 1))


@pytest.mark.parametrize("dt", [1e-3, 1.0])
def test_a_stiff_chain_at_any_step_stays_finite_and_bounded(dt: float) -> None:
    """The step is exact for prescribed speeds: a very stiff chain at 1 kHz
    and at the node's lowest rate (1 Hz) gives the step's mean of the span
    law, lift-offs and the lash crossing included."""
    # The highest rating: the random walk's pull stays under the breaking load.
    k, c = 1e9, 1e4
    drive = CoupledDrive(
        drive_model(chain_stiffness=k, chain_damping=c, chain_free_play_mm=0.0, rated_tensile_load=1e6)
    )
    rng = np.random.default_rng(3)
    for _ in range(60):
        w_p = 300.0 + rng.normal(0.0, 1.0)
        w_w = w_p * R_P / R_C + rng.normal(0.0, 1e-4)
        before = drive.stretch_m
        state = drive.step(dt, w_p, w_w)
        v = R_P * w_p - R_C * w_w
        assert state.stretch_m == pytest.approx(before + v * dt, rel=1e-12, abs=1e-18)
        expected = span_law_mean(k, c, 0.0, before, v, dt)
        assert state.chain_force_N == pytest.approx(expected, rel=1e-6, abs=1e-6 * abs(k * v * dt) + 1e-9)
        assert math.isfinite(state.load_torque_Nm) and math.isfinite(state.hub_torque_Nm)


def three_inertia_frequencies(j_e: float, j_c: float, j_v: float, k: float, k_h: float) -> tuple[float, float]:
    """Engine - chain - rear sprocket - cush drive - hub, undamped and
    linear, in the sprockets' angles: the two non-zero eigenfrequencies of
    M^-1 K, rad/s."""
    k_pp, k_pc, k_cc = k * R_P * R_P, -k * R_P * R_C, k * R_C * R_C
    stiffness = np.array([[k_pp, k_pc, 0.0], [k_pc, k_cc + k_h, -k_h], [0.0, -k_h, k_h]])
    squares = np.sort(np.linalg.eigvals(np.diag([1.0 / j_e, 1.0 / j_c, 1.0 / j_v]) @ stiffness).real)
    return float(math.sqrt(squares[1])), float(math.sqrt(squares[2]))


def test_a_torque_step_rings_at_the_slow_three_inertia_frequency() -> None:
    j_e, j_v = 0.3, 20.0
    # Lightly damped (the explicit loop needs some, and the line stays sharp: zeta about 0.01).
    model = drive_model(
        chain_damping=200.0, chain_free_play_mm=0.0, cush_stiffness=3000.0, cush_damping=1.0, sprocket_inertia=0.02
    )
    q = model.params.drive
    slow, _ = three_inertia_frequencies(j_e, q.sprocket_inertia, j_v, q.chain_stiffness, q.cush_stiffness)
    assert ring_frequency(model, j_e, j_v, "cush_twist_rad") == pytest.approx(slow, rel=0.03)


def test_the_rear_sprocket_rings_at_its_local_frequency() -> None:
    """Both far ends held (prescribed speeds): the rear sprocket between
    the chain and the cush drive, sqrt((k r_c^2 + k_h) / J_c)."""
    model = drive_model(
        chain_damping=0.0, chain_free_play_mm=0.0, cush_stiffness=5000.0, cush_damping=0.0, sprocket_inertia=0.02
    )
    q = model.params.drive
    drive = CoupledDrive(model)
    w_w = 300.0 * R_P / R_C
    drive.step(0.0, 300.0, w_w)
    drive.sprocket_speed_rad_s = w_w + 1.0  # a knock on the rear sprocket
    dt = 1e-4
    twist = np.array([drive.step(dt, 300.0, w_w).cush_twist_rad for _ in range(4000)])
    expected = math.sqrt((q.chain_stiffness * R_C**2 + q.cush_stiffness) / q.sprocket_inertia)
    assert dominant_frequency(twist, dt) == pytest.approx(expected, rel=0.01)


def test_a_torque_reversal_crosses_the_cush_drives_free_play() -> None:
    play = 0.06
    drive = CoupledDrive(
        drive_model(chain_free_play_mm=0.0, cush_stiffness=5000.0, cush_free_play=play, cush_damping=0.0)
    )
    w_w = 300.0 * R_P / R_C
    drive.step(0.0, 300.0, w_w)
    drive.twist_rad = 0.5 * play + 0.01  # the cush drive loaded, driving
    # The hub overruns the sprocket: the twist falls through the free play.
    twists, torques = [], []
    for _ in range(300):
        state = drive.step(1e-3, 300.0, w_w + 0.5)
        twists.append(state.cush_twist_rad)
        torques.append(state.hub_torque_Nm)
    x, m = np.array(twists), np.array(torques)
    free = x[m == 0.0]
    assert m[0] > 0.0 and m[-1] < 0.0
    assert free.max() - free.min() == pytest.approx(play, rel=0.05)
    assert np.all(np.abs(free) <= 0.5 * play)


drive_parameters = st.fixed_dictionaries(
    {
        "chain_stiffness": st.floats(1e4, 1e10),
        "chain_damping": st.floats(0.0, 1e7),
        "cush_stiffness": st.floats(1.0, 1e7),
        "cush_damping": st.floats(0.0, 1e5),
        "cush_free_play": st.floats(0.0, 0.5),
        "sprocket_inertia": st.floats(1e-5, 10.0),
    }
)


@settings(max_examples=30, deadline=None)
@given(drive_parameters, st.sampled_from([1e-3, 1.0]), speed_history)
@example(  # the ranges' far corner: a 6e9 N/m chain and a 1e-5 kg m^2 sprocket bouncing in their lashes
    {
        "chain_stiffness": 6001176801.914761,
        "cush_stiffness": 793243.913981961,
        "chain_damping": 6642953.303729481,
        "cush_damping": 93355.57200812857,
        "cush_free_play": 0.02261731714558513,
        "sprocket_inertia": 1e-05,
    },
    1.0,
    [(433.56, 4.37e-11), (530.32, 3.0e-260), (433.56, 4.37e-11), (-17.13, -5.2e-92), (530.32, 3.0e-260), (12.5, 1e-22)],
)
def test_a_cush_drive_is_stable_for_any_parameters_and_step(
    parameters: dict[str, float], dt: float, history: list[tuple[float, float]]
) -> None:
    """Implicit sub-steps: finite and energy-consistent over the whole
    ranges of the spec table, at 1 kHz and at the node's lowest rate.
    Energy-consistent to 1e-4 of the energy through: at the ranges' far
    corners, a very stiff chain on a light sprocket, the sub-step's root is
    found to the speed's last digits, and a contact that engages within it
    turns that into a force error of the chain's slope times it, about 1e-6
    J a contact (1e-5 of the energy through in the example, a random walk
    of such contacts); the everyday drive's books close to rounding
    (test_energy_books_close)."""
    drive = CoupledDrive(drive_model(**parameters))
    stored = drive.stored_energy_J()
    state, throughput = run_history(drive, history[:8], dt)
    assert abs(books(state, stored)) <= 1e-4 * throughput + 1e-6


def test_a_cush_drive_switched_on_takes_over_the_torque_smoothly() -> None:
    drive, state, w_p, w_w = closed_loop(DAMPED, 100.0, 0.0, 2.0)
    before = state.hub_torque_Nm
    drive.set_model(drive_model(chain_damping=2.0e4, **CUSH))
    after = drive.step(1e-3, w_p, w_w)
    assert after.hub_torque_Nm == pytest.approx(before, rel=0.01)


@pytest.mark.parametrize("cush", [False, True])
@pytest.mark.parametrize("speeds", [(100.0, 0.0), (0.0, 40.0)], ids=["driving", "braking"])
def test_partners_that_disagree_break_the_chain_and_nothing_is_transmitted(
    cush: bool, speeds: tuple[float, float]
) -> None:
    """An engine model and a vehicle model that hold speeds the ratio does
    not join stretch the chain without end; it parts past the breaking load
    and then carries nothing, whatever they do, until a reset or a new
    model.  Bound: the torque of the breaking load on the sprocket's
    kinematic radius through the paper's eta_T (at most 1) and the wheel
    factor (at most 1/eta back-driven), with the cush drive's overshoot."""
    model = drive_model(**CUSH) if cush else drive_model()
    drive = CoupledDrive(model)
    breaking = BREAKING_LOAD_FACTOR * model.params.drive.rated_tensile_load
    peak_load = peak_hub = 0.0
    stored_at_start = drive.step(0.0, *speeds).stored_energy_J  # the rear sprocket's spin, with a cush drive
    states = [drive.step(1e-3, *speeds) for _ in range(3000)]
    for state in states:
        assert all(math.isfinite(v) for v in (state.load_torque_Nm, state.hub_torque_Nm, state.chain_force_N))
        peak_load = max(peak_load, abs(state.load_torque_Nm))
        peak_hub = max(peak_hub, abs(state.hub_torque_Nm))
    assert states[-1].broken and "broke" in drive.broken
    broke_at = next(i for i, s in enumerate(states) if s.broken)
    assert not states[broke_at - 1].broken
    assert states[broke_at - 1].result.tight_tension_N <= breaking  # the last tick it still held
    assert peak_load <= 1.05 * breaking * R_P / 0.9 and peak_hub <= 2.0 * breaking * R_C
    for state in states[broke_at:]:  # it parts at the start of the tick its span passes the breaking load
        assert state.load_torque_Nm == state.hub_torque_Nm == state.chain_force_N == 0.0
        assert state.result.tight_tension_N == state.result.slack_tension_N == 0.0
    # The books close to rounding, the break's loss included.
    end = states[-1]
    throughput = max(abs(end.energy_in_J), abs(end.energy_out_J))
    assert end.energy_lost_break_J > 0.0
    assert abs(books(end, stored_at_start)) <= 1e-9 * throughput
    # The total loss is what went in and did not come out or stay stored.
    unaccounted = end.energy_in_J - end.energy_out_J - (end.stored_energy_J - stored_at_start)
    assert end.energy_lost_J == pytest.approx(unaccounted, rel=1e-9, abs=1e-9 * throughput)
    assert states[-1].energy_in_J == states[broke_at].energy_in_J  # nothing flows once it has parted
    drive.reset()
    assert drive.broken == "" and drive.step(1e-3, 0.0, 0.0).hub_torque_Nm == 0.0
    drive.step(1e-3, *speeds)
    for _ in range(3000):
        drive.step(1e-3, *speeds)
    assert drive.broken
    drive.set_model(model)  # a parameter change repairs it too
    state = drive.step(1e-3, speeds[0], speeds[0] * 16 / 40)
    assert drive.broken == "" and not state.broken and math.isfinite(state.hub_torque_Nm)


def slip_ride(
    drive: CoupledDrive, seconds: float, slip: float = 1e-4, period_s: float = 5.0, dt: float = 1e-3
) -> tuple[list[CoupledState], float, float, float]:
    """The drive at 1 kHz between an engine held at 300 rad/s and a hub that
    swings about the ratio by ``slip``: the stretch sweeps through the lash
    both ways.  The states, and the work in and out at the torques the drive
    published times the speeds it was given, and their sum as magnitudes, J."""
    w_p = 300.0
    states = [drive.step(0.0, w_p, w_p * R_P / R_C)]
    work_in = work_out = throughput = 0.0
    for n in range(1, round(seconds / dt) + 1):
        w_w = w_p * R_P / R_C * (1.0 + slip * math.cos(2.0 * math.pi * n * dt / period_s))
        state = drive.step(dt, w_p, w_w)
        work_in += state.load_torque_Nm * w_p * dt
        work_out += state.hub_torque_Nm * w_w * dt
        throughput += abs(state.load_torque_Nm * w_p * dt) + abs(state.hub_torque_Nm * w_w * dt)
        states.append(state)
    return states, work_in, work_out, throughput


def lash_passes(states: list[CoupledState]) -> int:
    """How often the taut span changed, one span to the other through the lash."""
    taut = [s.lash_state for s in states if s.lash_state != SLACK]
    return sum(a != b for a, b in itertools.pairwise(taut))


@pytest.mark.parametrize("cush", [False, True], ids=["chain", "cush drive"])
def test_the_books_close_over_lash_passes_at_1_kHz_with_the_published_torques(cush: bool) -> None:
    """What a partner sees: the torques published times the speeds given,
    over four passes through the lash, against the losses the drive books
    and its stored energy, to 1e-6 of what went through."""
    drive = CoupledDrive(drive_model(**CUSH) if cush else MODEL)
    states, work_in, work_out, throughput = slip_ride(drive, 12.0, slip=4e-4 if cush else 1e-4)
    assert lash_passes(states) >= 4
    end, start = states[-1], states[0]
    assert end.energy_in_J == pytest.approx(work_in, rel=1e-12, abs=1e-12 * throughput)
    assert end.energy_out_J == pytest.approx(work_out, rel=1e-12, abs=1e-12 * throughput)
    unbooked = work_in - work_out - end.energy_lost_J - (end.stored_energy_J - start.stored_energy_J)
    assert abs(unbooked) <= 1e-6 * throughput
    assert not end.broken and end.energy_lost_damping_J > 0.0


def test_a_taut_transient_with_a_cush_drive_gains_no_energy() -> None:
    """A step in the hub's speed while the chain and the cush drive are
    taut: at every step the work in, less the work out and the change of
    stored energy, is what the drive booked as lost, and never negative."""
    drive = CoupledDrive(drive_model(**CUSH))
    w_p, w_w = 300.0, 300.0 * R_P / R_C
    state = drive.step(0.0, w_p, w_w)
    drive.stretch_m = 0.5 * MODEL.params.lash_m + 2000.0 / MODEL.params.drive.chain_stiffness
    drive.twist_rad = 0.5 * CUSH["cush_free_play"] + 2000.0 * R_C / CUSH["cush_stiffness"]
    state = drive.step(0.0, w_p, w_w)
    for n in range(600):
        hub = w_w * (1.0 - 2e-3 if n < 300 else 1.0)
        before = state
        state = drive.step(1e-3, w_p, hub)
        assert state.lash_state != SLACK
        kept = state.load_torque_Nm * w_p * 1e-3 - state.hub_torque_Nm * hub * 1e-3
        kept -= state.stored_energy_J - before.stored_energy_J
        lost = state.energy_lost_J - before.energy_lost_J
        assert kept == pytest.approx(lost, rel=1e-9, abs=1e-9 * abs(state.load_torque_Nm * w_p * 1e-3))
        assert lost >= 0.0


@given(
    st.floats(1e4, 1e10),
    st.floats(0.0, 0.1),
    st.floats(0.0, 1e7),
    st.floats(-0.2, 0.2),
    st.floats(-10.0, 10.0),
)
def test_a_span_only_pulls(k: float, lash: float, c: float, x: float, rate: float) -> None:
    """The force is 0 within the lash and has the sign of the side that is
    taut beyond it, whatever the damper asks; a step's mean is the fine
    quadrature of that law."""
    force = dead_band.contact_force(k, lash, c, x, rate)
    if abs(x) <= 0.5 * lash:
        assert force == 0.0
    else:
        assert force * x >= 0.0
    mean, _, _ = dead_band.mean_forces(k, lash, c, x, rate, 1e-3)
    expected = span_law_mean(k, c, lash, x, rate, 1e-3)
    # The trapezoidal rule errs by up to a jump (the damper's force at a lift-off) over the samples.
    scale = abs(k * rate * 1e-3) + abs(c * rate) + abs(k * x)
    assert mean == pytest.approx(expected, abs=1e-5 * scale + 1e-12)


def test_in_a_torque_reversal_at_1_kHz_the_slack_span_carries_nothing() -> None:
    """The engine chops to engine braking through the lash: the span that
    goes slack stops pulling, no step's force has the sign of the span that
    is slack at both its ends, and each step's force is the fine quadrature
    of the tension-only span law over the step's travel."""
    drive = CoupledDrive(DAMPED)
    q, lash = DAMPED.params.drive, DAMPED.params.lash_m
    w_p, w_w = 300.0, 300.0 * R_P / R_C
    state = drive.step(0.0, w_p, w_w)
    signs = []
    for i in range(1500):
        before = state
        state = drive.step(1e-3, w_p, w_w)
        rate = R_P * w_p - R_C * w_w
        law = span_law_mean(q.chain_stiffness, q.chain_damping, lash, before.stretch_m, rate, 1e-3, samples=20001)
        assert state.chain_force_N == pytest.approx(law, abs=1e-4 * abs(q.chain_damping * rate) + 1e-3)
        w_p += ((100.0 if i < 500 else -40.0) - state.load_torque_Nm) / 0.3 * 1e-3
        w_w += (state.hub_torque_Nm - 2.0 * w_w) / 20.0 * 1e-3
        if before.lash_state == state.lash_state != SLACK:
            assert state.chain_force_N * state.lash_state >= 0.0
        assert state.result.tight_tension_N >= state.result.slack_tension_N >= 0.0
        assert state.result.tight_tension_N - state.result.slack_tension_N == pytest.approx(
            abs(state.chain_force_N), rel=1e-12, abs=1e-9
        )
        signs.append(state.lash_state)
    assert signs[400] > 0 and signs[-1] < 0  # it did reverse


def test_one_spring_force_sets_the_spans_and_the_rated_load() -> None:
    """A taut span at rest pulling F = 40 kN: the chain force is F, the
    tight span T_s + F, over the 38 kN rating by that sum; the load torque
    does F's work on the kinematic radius (eq. 3), C_p eta_T = F r_p."""
    model = drive_model(rated_tensile_load=38000.0)
    drive = CoupledDrive(model)
    w_p, w_w = 300.0, 300.0 * R_P / R_C
    drive.step(0.0, w_p, w_w)
    drive.stretch_m = 0.5 * model.params.lash_m + 40000.0 / model.params.drive.chain_stiffness
    state = drive.step(0.0, w_p, w_w)
    assert state.chain_force_N == pytest.approx(40000.0, rel=1e-12)
    assert state.result.tight_tension_N == pytest.approx(state.result.slack_tension_N + 40000.0, rel=1e-12)
    assert state.over_rated
    assert state.load_torque_Nm * state.result.tension_efficiency == pytest.approx(40000.0 * R_P, rel=1e-9)
    # Just under the rating by the force alone, over it with the slack span's tension.
    drive.stretch_m = 0.5 * model.params.lash_m + 37990.0 / model.params.drive.chain_stiffness
    state = drive.step(0.0, w_p, w_w)
    assert state.result.slack_tension_N > 10.0 and state.over_rated


def test_the_lash_is_the_extra_length_of_the_free_play_by_the_sag_relation() -> None:
    """drive.chain_free_play_mm f, the total movement at mid span, is twice
    the sag h of a shallow span of chord l, whose extra length is
    8 h^2 / (3 l): on the rig (120 links, the chain-length formula's
    727.72 mm centres, pitch radii p / (2 sin(pi / N))) 25 mm gives
    0.575 mm, and the 57 mm of a chain with 3 mm of lash gives 3 mm."""
    p = 0.015875
    r_p, r_c = (p / (2.0 * math.sin(math.pi / n)) for n in (16, 40))
    # ISO 606: L = 2 C/p + (N1 + N2)/2 + ((N2 - N1)/(2 pi))^2 p/C, solved for C at L = 120.
    free, offset = 120 - 28, (24 / (2 * math.pi)) ** 2
    center = 0.25 * p * (free + math.sqrt(free * free - 8 * offset))
    span = math.sqrt(center**2 - (r_c - r_p) ** 2)
    for free_play_mm in (25.0, 57.1):
        lash = ChainParams.from_values({"drive.chain_free_play_mm": free_play_mm}).lash_m
        h = 0.5e-3 * free_play_mm
        assert lash == pytest.approx(8.0 * h * h / (3.0 * span), rel=1e-12)
    assert ChainParams.from_values({"drive.chain_free_play_mm": 57.1}).lash_m == pytest.approx(3e-3, rel=0.01)
    assert CoupledDrive(MODEL).lash_m == MODEL.params.lash_m
