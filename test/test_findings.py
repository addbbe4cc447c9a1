"""The paper's qualitative findings (sections 4.1-4.3), checked on the model."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from chain_model_py import ChainModel, ChainParams

from .conftest import model_for

OPERATING_POINTS = [(100.0, 50.0), (300.0, 100.0), (500.0, 150.0), (800.0, 60.0)]
DRIVING = range(16, 19)
DRIVEN = range(38, 46)


def eta(n1: int, n2: int, speed: float, torque: float, **values: object) -> float:
    return model_for(n1, n2, **values).evaluate(speed, torque).efficiency


@pytest.mark.parametrize(("speed", "torque"), OPERATING_POINTS)
def test_efficiency_rises_almost_linearly_with_teeth(speed: float, torque: float) -> None:
    by_n1 = np.array([eta(n1, 40, speed, torque) for n1 in DRIVING])
    by_n2 = np.array([eta(16, n2, speed, torque) for n2 in DRIVEN])
    for series in (by_n1, by_n2):
        steps = np.diff(series)
        assert np.all(steps > 0)
        # "almost linearly": successive steps differ by well under their size
        assert np.all(np.abs(np.diff(steps)) < 0.15 * steps.mean())
    # "the variation due to the driving sprocket is higher"
    assert np.diff(by_n1).mean() > np.diff(by_n2).mean()


@pytest.mark.parametrize(("speed", "torque"), OPERATING_POINTS)
def test_teeth_shift_the_map_uniformly(speed: float, torque: float) -> None:
    """'The shape of efficiency curves is the same for every working
    condition': the teeth change eta by the same amount everywhere."""
    shift = eta(18, 45, speed, torque) - eta(16, 40, speed, torque)
    assert shift == pytest.approx(eta(18, 45, 300.0, 100.0) - eta(16, 40, 300.0, 100.0), abs=1e-12)


def test_k1_plus_k2_is_nearly_one_and_trends() -> None:
    for n1, n2 in itertools.product(DRIVING, DRIVEN):
        m = model_for(n1, n2)
        assert m.k1 + m.k2 == pytest.approx(1.0, abs=0.01)
        assert 0.1 <= m.k1 <= 0.35
        assert 0.65 <= m.k2 <= 0.9
    # k1 rises with the driving teeth and falls with the driven teeth; k2 the opposite.
    assert model_for(18, 40).k1 > model_for(16, 40).k1
    assert model_for(16, 45).k1 < model_for(16, 38).k1
    assert model_for(18, 40).k2 < model_for(16, 40).k2
    assert model_for(16, 45).k2 > model_for(16, 38).k2


def test_table2_constants_pair_up() -> None:
    p = ChainParams.defaults()
    te = {k: getattr(p.tension_efficiency, k) for k in ("c01", "c1", "c2", "c02", "c3", "c4")}
    assert te["c1"] == pytest.approx(-te["c3"], rel=0.05)
    assert te["c2"] == pytest.approx(-te["c4"], rel=0.05)
    assert te["c01"] + te["c02"] == pytest.approx(1.0, abs=0.01)
    assert te["c1"] > 0 and te["c4"] > 0 and te["c2"] < 0 and te["c3"] < 0


def test_reduced_tension_efficiency_stays_close() -> None:
    """Section 4.2: six constants reduce to three.  With Table 2's c01, c1, c2
    kept and k2 = 1 - k1 imposed, eta_T rises by (1 - k1 - k2) eta, under
    half a point over the fitted range; a refit of the three constants
    removes even that."""
    for n1, n2 in itertools.product(DRIVING, DRIVEN):
        full = model_for(n1, n2)
        reduced = model_for(n1, n2, **{"model.tension_efficiency_form": "reduced"})
        assert reduced.k1 + reduced.k2 == 1.0
        for speed, torque in OPERATING_POINTS:
            a = full.evaluate(speed, torque).tension_efficiency
            b = reduced.evaluate(speed, torque).tension_efficiency
            assert 0.0 <= b - a < 0.006


def test_shared_teeth_coefficient_changes_little() -> None:
    """Conclusions: a1 and a2 are similar enough to share one value."""
    for n1, n2 in itertools.product(DRIVING, DRIVEN):
        for speed, torque in OPERATING_POINTS:
            separate = eta(n1, n2, speed, torque)
            shared = eta(n1, n2, speed, torque, **{"model.teeth_coefficient_form": "shared"})
            assert shared == pytest.approx(separate, abs=0.001)


def test_shared_coefficient_is_used() -> None:
    a = eta(18, 45, 300.0, 100.0, **{"model.teeth_coefficient_form": "shared", "efficiency.a": 20.0})
    b = eta(18, 45, 300.0, 100.0, **{"model.teeth_coefficient_form": "shared", "efficiency.a": 5.0})
    assert a > b


def test_slack_tension_trends() -> None:
    ts = [model_for(n1, 40).evaluate(500.0, 100.0).slack_tension_N for n1 in DRIVING]
    assert ts == sorted(ts) and ts[0] < ts[-1]  # rises with N1
    m = ChainModel(ChainParams.defaults())
    by_speed = [m.evaluate(w, 100.0).slack_tension_N for w in (100.0, 300.0, 500.0, 700.0, 1000.0)]
    assert by_speed == sorted(by_speed)  # rises with speed
    by_torque = [m.evaluate(500.0, c).slack_tension_N for c in (20.0, 50.0, 100.0, 200.0)]
    assert by_torque == sorted(by_torque, reverse=True)  # falls with torque
    # "the dependency from driven sprocket number of teeth is irrelevant"
    assert model_for(16, 38).evaluate(500.0, 100.0).slack_tension_N == pytest.approx(
        model_for(16, 45).evaluate(500.0, 100.0).slack_tension_N
    )


def test_slack_tension_nearly_quadratic_in_speed() -> None:
    """Fig. 16: T_s grows almost quadratically with speed (centrifugal)."""
    m = ChainModel(ChainParams.defaults())
    w = np.linspace(200.0, 1000.0, 9)
    ts = m.evaluate_array(w, 100.0).slack_tension_N
    coeffs = np.polyfit(w, ts, 2)
    assert coeffs[0] > 0
    assert np.max(np.abs(np.polyval(coeffs, w) - ts)) < 1e-6 * ts.max()
