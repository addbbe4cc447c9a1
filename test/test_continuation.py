"""The whole operating range: properties the continuation must keep
(worked-values.md, "Where the equations break down"), checked by
hypothesis over at least twice the fitted envelope in every direction,
with negative torque and speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from chain_model_py import ChainModel, ChainParams, continuation
from chain_model_py import model as flags

from .conftest import model_for
from .oracle import PAPER, equations


# An independent transcription of eq. 8, 11 and 12 with Tables 1-3, for the
# "paper reproduced inside the envelope" property.
def paper(n1: int, n2: int, w: float, c: float) -> tuple[float, float, float]:
    """eta, eta_T and T_s (N) with the paper's constants."""
    eta, eta_t, ts, _ = equations(PAPER, n1, n2, w, c)
    return eta, eta_t, ts


# Twice the envelope (16-18 x 38-45 teeth, 20 N*m and up, 0-1000 rad/s) in
# every direction, and through zero.
speeds = st.floats(-2000.0, 2000.0, allow_nan=False)
torques = st.floats(-400.0, 400.0, allow_nan=False)
driving = st.integers(8, 36)
driven = st.integers(19, 90)

MODELS: dict[tuple[int, int], ChainModel] = {}


def model(n1: int, n2: int) -> ChainModel:
    if (n1, n2) not in MODELS:
        MODELS[n1, n2] = model_for(n1, n2)
    return MODELS[n1, n2]


@given(driving, driven, speeds, torques)
def test_outputs_finite(n1: int, n2: int, w: float, c: float) -> None:
    r = model(n1, n2).evaluate(w, c)
    assert all(math.isfinite(x) for x in r[:16])
    assert r.slack_tension_N > 0
    assert r.tight_tension_N >= r.slack_tension_N


@given(driving, driven, speeds, torques)
def test_losses_never_create_energy(n1: int, n2: int, w: float, c: float) -> None:
    m = model(n1, n2)
    r = m.evaluate(w, c)
    scale = 1e-12 * max(1.0, r.input_power_W)
    assert r.driving_loss_power_W >= -scale
    assert r.driven_loss_power_W >= -scale
    assert r.output_power_W <= r.input_power_W + scale
    assert r.input_power_W == pytest.approx(r.output_power_W + r.loss_power_W, rel=1e-12, abs=1e-9)
    assert r.loss_power_W == pytest.approx(r.driving_loss_power_W + r.driven_loss_power_W, rel=1e-12, abs=1e-9)
    # The powers are those of the two shafts, whichever drives.
    engine = abs(w * c)
    wheel = abs(r.wheel_speed_rad_s * r.wheel_torque_Nm)
    assert max(engine, wheel) == pytest.approx(r.input_power_W, rel=1e-9, abs=1e-9)
    assert min(engine, wheel) == pytest.approx(r.output_power_W, rel=1e-9, abs=1e-9)
    # Friction torques times speeds give the sprocket losses (eq. 5, 6).
    assert r.driving_friction_torque_Nm * abs(w) == pytest.approx(r.driving_loss_power_W, rel=1e-9, abs=1e-9)
    assert r.driven_friction_torque_Nm * abs(r.wheel_speed_rad_s) == pytest.approx(
        r.driven_loss_power_W, rel=1e-9, abs=1e-9
    )


@given(driving, driven, speeds, torques)
def test_wheel_torque_follows_power_direction(n1: int, n2: int, w: float, c: float) -> None:
    """Driving: C_c = eta C_p / tau (eq. 2).  Back-driven: the engine side
    gets eta times the wheel's power (LossyGear), C_c = C_p / (eta tau)."""
    m = model(n1, n2)
    r = m.evaluate(w, c)
    ideal = c / m.velocity_ratio
    if w * c >= 0:
        assert r.wheel_torque_Nm == pytest.approx(r.efficiency * ideal, rel=1e-12, abs=1e-12)
    else:
        assert r.wheel_torque_Nm == pytest.approx(ideal / r.efficiency, rel=1e-12, abs=1e-12)
        assert r.flags & flags.BACK_DRIVEN
    assert m.efficiency_min <= r.efficiency <= 1.0


def slope_bounds(m: ChainModel, w: float, c: float) -> tuple[float, float]:
    """Upper bounds on |dC_c/dC_p| and |dC_c/dw_p| from the continuation's
    construction: eta's own slopes (eq. 8 with the torque held at least at
    the envelope's edge) and the smoothstep's, whose slope is at most 1.5."""
    p = m.params
    m1, m2 = abs(p.efficiency.m1), p.efficiency.m2
    tmin, eta_min = m.torque_min_Nm, m.efficiency_min
    ce = max(abs(c), tmin)
    d_eta_dw = m1 * ce**m2 / 100 + 1.5 * abs(c) / m.power_threshold_W
    c_d_eta_dc = m1 * abs(m2) * ce**m2 * abs(w) / 100 + 1.5
    inv = 1.0 / eta_min**2
    return (1.0 / eta_min + c_d_eta_dc * inv) / m.velocity_ratio, abs(c) * d_eta_dw * inv / m.velocity_ratio


@given(driving, driven, speeds, torques)
@settings(max_examples=300)
def test_wheel_torque_has_bounded_slope(n1: int, n2: int, w: float, c: float) -> None:
    m = model(n1, n2)
    k_torque, k_speed = slope_bounds(m, w, c)
    h = 1e-6
    base = m.evaluate(w, c).wheel_torque_Nm
    assert abs(m.evaluate(w, c + h).wheel_torque_Nm - base) <= 2 * k_torque * h + 1e-9
    assert abs(m.evaluate(w + h, c).wheel_torque_Nm - base) <= 2 * k_speed * h + 1e-9


@pytest.mark.parametrize("w", [-800.0, -10.0, 0.0, 0.5, 10.0, 300.0, 1500.0])
def test_continuous_through_zero_torque(default_model: ChainModel, w: float) -> None:
    """Closed throttle to engine braking: no jump and no infinite slope at
    C_p = 0, where the bare equations have both."""
    for h in (1e-3, 1e-6, 1e-9):
        up = default_model.evaluate(w, h).wheel_torque_Nm
        down = default_model.evaluate(w, -h).wheel_torque_Nm
        assert abs(up - down) <= 2.5 * 2 * h / default_model.velocity_ratio + 1e-15
    assert default_model.evaluate(w, 0.0).wheel_torque_Nm == 0.0


@pytest.mark.parametrize("c", [-150.0, -5.0, 0.5, 30.0, 200.0])
def test_continuous_through_zero_speed(default_model: ChainModel, c: float) -> None:
    """Standstill and reverse: at w_p = 0 the wheel torque is C_p / tau from
    both sides (the low-power blend), so rolling back is smooth."""
    at_zero = default_model.evaluate(0.0, c).wheel_torque_Nm
    assert at_zero == pytest.approx(c / default_model.velocity_ratio, rel=1e-12)
    for h in (1e-4, 1e-7):
        for side in (h, -h):
            assert default_model.evaluate(side, c).wheel_torque_Nm == pytest.approx(at_zero, rel=1e-2 * h / 1e-4)


def test_bare_equations_break_down_where_documented(default_model: ChainModel) -> None:
    """worked-values.md's breakdown list, and what the model does there."""
    m1, m2, c = -0.37372, -0.90772, 98.687
    for torque, bare, printed in ((5.0, 55.3, 0.05), (2.0, -0.9, 0.05), (1.0, -88.0, 0.5)):
        assert c + m1 * torque**m2 * 500 == pytest.approx(bare, abs=printed)
        r = default_model.evaluate(500.0, torque)
        assert 0.5 <= r.efficiency < 1.0
        assert r.flags & flags.TORQUE_BELOW_ENVELOPE
        assert r.extrapolated
        assert r.tight_tension_N > r.slack_tension_N
    # Engine braking: C_p^m2 of a negative torque is complex.
    assert isinstance((-30.0) ** m2, complex)
    r = default_model.evaluate(500.0, -30.0)
    assert r.wheel_torque_Nm < 0 and math.isfinite(r.wheel_torque_Nm)


@given(st.integers(16, 18), st.integers(38, 45), st.floats(0.0, 1000.0), st.floats(20.0, 400.0))
def test_paper_reproduced_inside_envelope(n1: int, n2: int, w: float, c: float) -> None:
    m = model(n1, n2)
    assume(w * c >= m.power_threshold_W)
    eta, eta_t, ts = paper(n1, n2, w, c)
    assume(m.efficiency_min <= eta <= m.efficiency_max)
    r = m.evaluate(w, c)
    assert r.efficiency == pytest.approx(eta, rel=1e-12)
    assert r.slack_tension_N == pytest.approx(ts, rel=1e-12)
    assert r.wheel_torque_Nm == pytest.approx(eta * c * n2 / n1, rel=1e-12)
    assert not r.extrapolated
    if eta <= eta_t <= 1.0:
        assert r.tension_efficiency == pytest.approx(eta_t, rel=1e-12)
        assert r.tight_tension_N == pytest.approx(ts + eta_t * c / m.driving_pitch_radius_m, rel=1e-12)
        assert r.driving_friction_torque_Nm == pytest.approx(c * (1 - eta_t), rel=1e-9)  # eq. 5
        assert r.driven_friction_torque_Nm == pytest.approx(c * n2 / n1 * (eta_t - eta), rel=1e-9)  # eq. 6
        assert not r.limited
    else:
        # eta_T outside [eta, 1] would give one sprocket a negative loss.
        assert r.flags & flags.LOSS_SHARE_LIMITED


@given(driving, driven, speeds, torques)
def test_reversing_both_signs_mirrors(n1: int, n2: int, w: float, c: float) -> None:
    m = model(n1, n2)
    a, b = m.evaluate(w, c), m.evaluate(-w, -c)
    assert b.wheel_torque_Nm == pytest.approx(-a.wheel_torque_Nm, rel=1e-12, abs=1e-300)
    assert b.loss_power_W == pytest.approx(a.loss_power_W, rel=1e-12, abs=1e-300)
    assert b.tight_tension_N == pytest.approx(a.tight_tension_N, rel=1e-12)


@given(driving, driven, st.lists(st.tuples(speeds, torques), min_size=1, max_size=40))
def test_scalar_and_numpy_paths_agree(n1: int, n2: int, points: list[tuple[float, float]]) -> None:
    """Bit for bit: a replay on arrays must equal the node's steps exactly."""
    m = model(n1, n2)
    w = np.array([p[0] for p in points])
    c = np.array([p[1] for p in points])
    arrays = m.evaluate_array(w, c)
    for i, (wi, ci) in enumerate(points):
        r = m.evaluate(wi, ci)
        for name in r._fields[:16]:
            # repr tells -0.0 from 0.0, which == does not.
            assert repr(float(getattr(arrays, name)[i])) == repr(getattr(r, name)), name
        assert int(arrays.flags[i]) == r.flags
        assert bool(arrays.extrapolated[i]) == r.extrapolated
        assert bool(arrays.limited[i]) == r.limited


def test_signed_zeros_are_the_same_on_both_paths(default_model: ChainModel) -> None:
    """Standstill, no torque, either zero's sign, against a real operating point."""
    points = [(w, c) for w in (0.0, -0.0, 100.0, -100.0) for c in (0.0, -0.0, 900.0, -900.0)]
    test_scalar_and_numpy_paths_agree.hypothesis.inner_test(16, 40, points)  # type: ignore[attr-defined]


def test_numpy_path_over_many_blocks_and_shapes(default_model: ChainModel) -> None:
    rng = np.random.default_rng(7)
    w = rng.uniform(-2000, 2000, size=(3, 20000))
    c = rng.uniform(-400, 400, size=(3, 20000))
    arrays = default_model.evaluate_array(w, c)
    assert arrays.efficiency.shape == (3, 20000)
    for i, j in ((0, 0), (1, 16383), (2, 19999), (1, 16384)):
        r = default_model.evaluate(float(w[i, j]), float(c[i, j]))
        assert arrays.wheel_torque_Nm[i, j] == pytest.approx(r.wheel_torque_Nm, rel=1e-12)
        assert arrays.tight_tension_N[i, j] == pytest.approx(r.tight_tension_N, rel=1e-12)
    # Broadcasting a scalar torque over a speed sweep.
    sweep = default_model.evaluate_array(np.linspace(0, 1000, 11), 100.0)
    assert sweep.efficiency.shape == (11,)


def test_flags_say_why(default_model: ChainModel) -> None:
    cases = {
        (500.0, 5.0): flags.TORQUE_BELOW_ENVELOPE,
        (1500.0, 100.0): flags.SPEED_ABOVE_ENVELOPE,
        (-300.0, -100.0): flags.REVERSE,
        (300.0, -100.0): flags.BACK_DRIVEN,
        (0.0, 100.0): flags.LOW_POWER_BLEND,
        (300.0, 0.5): flags.SLACK_TORQUE_FLOOR,
        (3000.0, 20.0): flags.EFFICIENCY_FLOOR,
    }
    for (w, c), bit in cases.items():
        r = default_model.evaluate(w, c)
        assert r.flags & bit, (w, c)
        assert r.notes, (w, c)
    assert model_for(60, 120).evaluate(1.0, 400.0).flags & flags.EFFICIENCY_CEILING
    assert default_model.evaluate(300.0, 100.0).notes == []


def test_params_select_continuation() -> None:
    soft = ChainModel(ChainParams.from_values({"continuation.power_threshold": 100.0}))
    hard = ChainModel(ChainParams.from_values({"continuation.power_threshold": 0.001}))
    # At 40 W the 100 W blend has lowered the loss; the 1 mW one has not.
    assert soft.evaluate(2.0, 20.0).efficiency > hard.evaluate(2.0, 20.0).efficiency
    assert hard.evaluate(2.0, 20.0).efficiency == pytest.approx(paper(16, 40, 2.0, 20.0)[0], rel=1e-12)


@pytest.mark.parametrize("torque", [0.0, 100.0, -100.0])
def test_the_smallest_speed_is_finite_and_equal_in_both_paths(default_model: ChainModel, torque: float) -> None:
    """5e-324 rad/s at the driving sprocket is 0 at the wheel once scaled."""
    r = default_model.evaluate(5e-324, torque)
    arrays = default_model.evaluate_array(np.array([5e-324]), np.array([torque]))
    for name in r._fields[:16]:
        value = getattr(r, name)
        assert math.isfinite(value), name
        assert getattr(arrays, name)[0] == pytest.approx(value, rel=1e-12, abs=1e-300), name


@given(driving, driven, speeds, torques)
def test_span_tensions_follow_the_torque_sign(n1: int, n2: int, w: float, c: float) -> None:
    """The upper span is the tight one under forward torque and the slack
    one under engine braking, whichever way the chain runs."""
    r = model(n1, n2).evaluate(w, c)
    tight_upper = (r.tight_tension_N, r.slack_tension_N)
    assert r.span_tensions == (tight_upper if c >= 0.0 else tight_upper[::-1])
    upper, lower = r.span_tensions
    assert upper >= lower if c >= 0.0 else upper <= lower


def test_braking_swaps_the_spans(default_model: ChainModel) -> None:
    """Closing the throttle at speed: the same torque magnitude loads the
    same span tension, now in the lower span."""
    drive, braking = default_model.evaluate(500.0, 30.0), default_model.evaluate(500.0, -30.0)
    assert braking.flags & flags.BACK_DRIVEN
    assert braking.span_tensions == (braking.slack_tension_N, braking.tight_tension_N)
    assert drive.span_tensions == (drive.tight_tension_N, drive.slack_tension_N)
    assert braking.slack_tension_N == drive.slack_tension_N
    assert braking.span_tensions[1] > drive.span_tensions[0]  # back-driven eta_T > 1
    # Reverse rotation does not change which span the torque loads.
    assert default_model.evaluate(-500.0, -30.0).span_tensions == drive.span_tensions[::-1]
    reverse = default_model.evaluate(-500.0, 30.0)
    assert reverse.span_tensions[0] == reverse.tight_tension_N


def test_span_tensions_on_arrays_match_the_scalar_path(default_model: ChainModel) -> None:
    w = np.array([500.0, 500.0, -500.0, 0.0, 0.0, 300.0])
    c = np.array([30.0, -30.0, -30.0, 0.0, -0.0, -1e-9])
    arrays = default_model.evaluate_array(w, c)
    upper, lower = arrays.span_tensions
    for i, (wi, ci) in enumerate(zip(w.tolist(), c.tolist(), strict=True)):
        r_upper, r_lower = default_model.evaluate(wi, ci).span_tensions
        assert upper[i] == pytest.approx(r_upper, rel=1e-12)
        assert lower[i] == pytest.approx(r_lower, rel=1e-12)


@given(
    st.lists(st.floats(-10.0, 10.0, allow_nan=False), min_size=1, max_size=30),
    st.lists(st.floats(0.1, 10.0), min_size=1, max_size=30),
    st.lists(st.booleans(), min_size=1, max_size=30),
)
def test_scalar_and_array_ops_agree(xs: list[float], ds: list[float], masks: list[bool]) -> None:
    """Each of the rules' branching steps gives the same flags on floats and
    on arrays, and the same numbers: exactly for floors, clamps and the
    blend, to rounding for the 0/1 blend of invert_where."""
    k = min(len(xs), len(ds), len(masks))
    x, d, m = np.array(xs[:k]), np.array(ds[:k]), np.array(masks[:k])
    flags = np.zeros(k, dtype=np.uint16)
    floor, floor_flags = continuation.ARRAY.floor(x, -1.0, flags.copy(), 1)
    clamp, clamp_flags = continuation.ARRAY.clamp(x, -1.0, 2.0, flags.copy(), 2, 4)
    divided, inverse = continuation.ARRAY.invert_where(m, x, d)
    scaled, scaled_flags = continuation.ARRAY.scale_where(m, x.copy(), continuation.smoothstep, d, 0.5, flags.copy(), 8)
    s = continuation.SCALAR
    for i in range(k):
        xi, di, mi = xs[i], ds[i], masks[i]
        assert (floor[i], floor_flags[i]) == s.floor(xi, -1.0, 0, 1)
        assert (clamp[i], clamp_flags[i]) == s.clamp(xi, -1.0, 2.0, 0, 2, 4)
        scalar_divided, scalar_inverse = s.invert_where(mi, xi, di)
        assert divided[i] == pytest.approx(scalar_divided, rel=1e-15, abs=1e-300)
        assert inverse[i] == pytest.approx(scalar_inverse, rel=1e-15, abs=1e-15)
        assert (scaled[i], scaled_flags[i]) == s.scale_where(mi, xi, continuation.smoothstep, di, 0.5, 0, 8)
