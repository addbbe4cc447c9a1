"""Sprocket and chain geometry against the paper's rig and textbook identities."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from chain_model_py import geometry

P = geometry.DEFAULT_PITCH_M


def test_pitch_radius_of_twenty_teeth() -> None:
    # worked-values.md: R_p = 50.740 mm for 20 teeth of 15.875 mm pitch.
    assert geometry.pitch_radius_m(20, P) * 1000 == pytest.approx(50.740, abs=0.0005)


def test_pitch_radius_large_sprocket_approaches_circumference() -> None:
    # For many teeth the pitch polygon's perimeter N p tends to 2 pi R.
    n = 2000
    assert 2 * math.pi * geometry.pitch_radius_m(n, P) == pytest.approx(n * P, rel=1e-6)


def test_rig_center_distance() -> None:
    # Section 2.2: 16/40 sprockets, 120 links, 727.6 mm between centres
    # (with 20 mm of slack-span clearance, which the tight-chain formula
    # ignores; it shortens the centres by a fraction of a millimetre).
    c = geometry.center_distance_m(120, 16, 40, P)
    assert c * 1000 == pytest.approx(727.6, abs=0.5)


@given(
    st.integers(9, 60),
    st.integers(9, 120),
    st.floats(0.3, 2.0),
)
def test_chain_length_and_center_distance_are_inverse(n1: int, n2: int, center_m: float) -> None:
    assume(center_m > geometry.pitch_radius_m(n1, P) + geometry.pitch_radius_m(n2, P))
    links = geometry.chain_length_links(center_m, n1, n2, P)
    assert geometry.center_distance_m(links, n1, n2, P) == pytest.approx(center_m, rel=1e-9)


def test_too_short_chain_is_an_error() -> None:
    with pytest.raises(ValueError, match="too short"):
        geometry.center_distance_m(20, 16, 40, P)
    with pytest.raises(ValueError, match="overlap"):
        geometry.center_distance_m(46, 16, 40, P)


def test_pitch_polygon_angle_eq7() -> None:
    assert geometry.pitch_polygon_angle_rad(4) == pytest.approx(math.pi / 2)
    assert geometry.pitch_polygon_angle_rad(16) + geometry.articulation_angle_rad(16) == pytest.approx(math.pi)


def test_chordal_speed_variation() -> None:
    # 1 - cos(pi/N): about 1.9 % for 16 teeth, falling as 1/N^2.
    assert geometry.chordal_speed_variation(16) == pytest.approx(1 - math.cos(math.pi / 16))
    assert geometry.chordal_speed_variation(32) == pytest.approx(geometry.chordal_speed_variation(16) / 4, rel=0.01)


def test_ripple_factor_has_unit_mean() -> None:
    n = 16
    samples = 20000
    tooth = 2 * math.pi / n
    mean = sum(geometry.chordal_ripple_factor(tooth * (i + 0.5) / samples, n) for i in range(samples)) / samples
    assert mean == pytest.approx(1.0, abs=1e-8)
    lo = geometry.chordal_ripple_factor(0.0, n)
    hi = geometry.chordal_ripple_factor(tooth / 2, n)
    assert 1 - lo / hi == pytest.approx(geometry.chordal_speed_variation(n), rel=1e-9)


def test_velocity_ratio() -> None:
    assert geometry.velocity_ratio(16, 40) == 0.4
