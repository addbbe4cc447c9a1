"""The model against ../shared/reference/worked-values.md and the paper's
Table 5.  The worked values were computed by hand from the equations and
are printed to a fixed number of digits, so each is pinned to half a unit
of its last printed digit."""

from __future__ import annotations

import pytest

from chain_model_py import ChainModel, ChainParams

from .conftest import model_for

# (omega_p rad/s, C_p N*m, eta %, eta_T, T_s N, T_t N), reference pair 16/40.
REFERENCE_PAIR = [
    (100.0, 50.0, 97.615, 0.97908, 55.29, 1258.50),
    (300.0, 100.0, 96.972, 0.97460, 184.60, 2580.00),
    (500.0, 100.0, 95.829, 0.96662, 448.68, 2824.48),
    (700.0, 150.0, 95.918, 0.96724, 827.45, 4393.43),
]


def half_unit(places: int) -> float:
    """Half a unit in the last printed place."""
    return 0.5 * 10.0**-places


@pytest.mark.parametrize(("speed", "torque", "eta_pct", "eta_t", "slack", "tight"), REFERENCE_PAIR)
def test_reference_pair(
    default_model: ChainModel, speed: float, torque: float, eta_pct: float, eta_t: float, slack: float, tight: float
) -> None:
    r = default_model.evaluate(speed, torque)
    assert 100 * r.efficiency == pytest.approx(eta_pct, abs=half_unit(3))
    assert r.tension_efficiency == pytest.approx(eta_t, abs=half_unit(5))
    assert r.slack_tension_N == pytest.approx(slack, abs=half_unit(2))
    assert r.tight_tension_N == pytest.approx(tight, abs=half_unit(2))
    assert not r.extrapolated
    assert not r.limited


def test_table5_equations() -> None:
    model = ChainModel(ChainParams.from_values({"sprocket_set": "20-20"}))
    r = model.evaluate(308.0, 121.0)
    assert 100 * r.efficiency == pytest.approx(96.718, abs=half_unit(3))
    assert r.tension_efficiency == pytest.approx(0.97485, abs=half_unit(5))
    assert r.slack_tension_N == pytest.approx(268.55, abs=0.005)
    assert model.driving_pitch_radius_m * 1000 == pytest.approx(50.740, abs=0.0005)
    assert r.ideal_tension_N == pytest.approx(2384.70, abs=0.005)
    assert r.tight_tension_N == pytest.approx(2593.27, abs=0.005)
    # eq. 2 with tau = 1
    assert r.wheel_torque_Nm == pytest.approx(r.efficiency * 121.0, rel=1e-12)
    # 20/20 lies outside the fitted 16-18 x 38-45: equations unchanged, flagged.
    assert r.extrapolated
    assert any("20 teeth" in note for note in r.notes)


def test_table5_paper_row() -> None:
    """The paper's 'Analytical' row, loosely: its own tables disagree in the
    last digits (its eta_T cannot be reached from Table 2)."""
    r = ChainModel(ChainParams.from_values({"sprocket_set": "20-20"})).evaluate(308.0, 121.0)
    assert 100 * r.efficiency == pytest.approx(96.71, abs=0.02)
    assert r.tight_tension_N == pytest.approx(2608.51, rel=0.01)
    assert r.slack_tension_N == pytest.approx(272.78, rel=0.02)
    assert 100 * r.tension_efficiency == pytest.approx(97.95, abs=0.5)


def test_reference_pair_from_custom_teeth_equals_named_set() -> None:
    a = model_for(16, 40).evaluate(300.0, 100.0)
    b = ChainModel(ChainParams.defaults()).evaluate(300.0, 100.0)
    assert a[:16] == b[:16]


@pytest.mark.parametrize(
    ("speed", "torque", "eta_pct"),
    [(500.0, 20.0, 86.4)],
)
def test_envelope_edge_value(default_model: ChainModel, speed: float, torque: float, eta_pct: float) -> None:
    """worked-values.md: eta is 86.4 % at 500 rad/s and 20 N*m (the edge of
    the fitted torque range, where the equations still stand)."""
    assert 100 * default_model.evaluate(speed, torque).efficiency == pytest.approx(eta_pct, abs=0.05)


@pytest.mark.parametrize(("speed", "torque", "eta_pct", "eta_t", "slack", "tight"), REFERENCE_PAIR)
def test_reference_pair_spans(
    default_model: ChainModel, speed: float, torque: float, eta_pct: float, eta_t: float, slack: float, tight: float
) -> None:
    """In drive the worked T_t is the upper span's tension; under engine
    braking at the same torque magnitude the worked T_s moves to the upper
    span and the tight span, now the lower, carries more than T_t."""
    upper, lower = default_model.evaluate(speed, torque).span_tensions
    assert upper == pytest.approx(tight, abs=half_unit(2))
    assert lower == pytest.approx(slack, abs=half_unit(2))
    upper, lower = default_model.evaluate(speed, -torque).span_tensions
    assert upper == pytest.approx(slack, abs=half_unit(2))
    assert lower > tight
