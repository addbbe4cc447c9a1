"""Swingarm geometry against oracles that do not trust the code: rotation
matrices, distances from points to lines, the exact belt length, a
parabola's arc length integrated numerically, 3-D cross products and the
paper's rig; then `chain-model geometry --swingarm` run as a user runs it."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from chain_model_py.clearance import Verdict, pose_verdict
from hypothesis import assume, given
from hypothesis import strategies as st

from chain_model_py import ChainModel, ChainParams, geometry, parameters, swingarm

from .conftest import ROOT

P = geometry.DEFAULT_PITCH_M
RIG_CENTERS_M = 0.7276  # section 2.2: 16/40, 120 links, 20 mm clearance
RIG_CLEARANCE_M = 0.020
COUNTERSHAFT = (0.08, 0.02)
Y = np.array([0.0, 1.0, 0.0])


def rig_layout(swingarm_length_m: float = RIG_CENTERS_M - math.hypot(*COUNTERSHAFT)) -> swingarm.SwingarmLayout:
    """The paper's drive on a swingarm that puts its 727.6 mm at the aligned angle."""
    return swingarm.SwingarmLayout(*COUNTERSHAFT, swingarm_length_m, 16, 40, 120, P)


def aligned_angle_rad(x_s: float, z_s: float) -> float:
    # The angle that puts the axle on the ray from S through the pivot, found
    # by search rather than from the code's atan2.
    angles = np.linspace(-math.pi, math.pi, 200_001)
    axles = np.stack([-np.cos(angles), np.sin(angles)], axis=1)
    away = -np.array([x_s, z_s]) / math.hypot(x_s, z_s)
    return float(angles[np.argmax(axles @ away)])


def rotated_about_y(vector: swingarm.FloatArray, angle_rad: float) -> swingarm.FloatArray:
    """REP-103's right-hand rotation about +y, as a matrix."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.asarray(rotation @ vector, dtype=np.float64)


def xyz(x: float, z: float) -> swingarm.FloatArray:
    return np.array([x, 0.0, z])


def distance_to_line(point: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    (px, pz), (ax, az), (bx, bz) = point, a, b
    return abs((bx - ax) * (az - pz) - (ax - px) * (bz - az)) / math.hypot(bx - ax, bz - az)


def belt_length_m(center_m: float, r1: float, r2: float) -> float:
    """Exact length of a crossed-free belt around two circles."""
    d = r2 - r1
    return 2.0 * math.sqrt(center_m**2 - d * d) + math.pi * (r1 + r2) + 2.0 * d * math.asin(d / center_m)


def parabola_excess_m(sag_m: float, chord_m: float) -> float:
    """Arc length minus chord of a parabola of that sag, by the trapezoid rule."""
    x = np.linspace(0.0, chord_m, 200_001)
    slope = 4.0 * sag_m * (chord_m - 2.0 * x) / chord_m**2
    return float(np.trapezoid(np.sqrt(1.0 + slope * slope), x)) - chord_m


def parabola_sag_m(excess_m: float, chord_m: float) -> float:
    lo, hi = 0.0, chord_m
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if parabola_excess_m(mid, chord_m) < excess_m else (lo, mid)
    return 0.5 * (lo + hi)


def f(value: swingarm.Real) -> float:
    assert isinstance(value, float)
    return value


# --- frame and centre distance ---------------------------------------------


@pytest.mark.parametrize("degrees", [-30.0, -5.0, 0.0, 12.0, 90.0])
def test_axle_is_the_rear_swingarm_turned_about_plus_y(degrees: float) -> None:
    theta = math.radians(degrees)
    expected = rotated_about_y(np.array([-0.6, 0.0, 0.0]), theta)
    x, z = swingarm.rear_axle_position_m(0.6, theta)
    assert (x, z) == pytest.approx((expected[0], expected[2]), abs=1e-15)
    if degrees > 0:
        assert f(z) > 0.0  # positive theta raises the axle


def test_center_distance_is_the_distance_to_the_rotated_axle() -> None:
    layout = rig_layout(0.6)
    for theta in np.linspace(-1.0, 1.0, 11):
        a = rotated_about_y(np.array([-0.6, 0.0, 0.0]), float(theta))
        expected = float(np.linalg.norm(a - xyz(*COUNTERSHAFT)))
        assert f(swingarm.swingarm_center_distance_m(layout, float(theta))) == pytest.approx(expected, rel=1e-14)


def test_aligned_swingarm_is_the_longest_centre_distance_and_least_slack() -> None:
    layout = rig_layout(0.6)
    found = aligned_angle_rad(*COUNTERSHAFT)
    assert swingarm.max_center_distance_angle_rad(layout) == pytest.approx(found, abs=1e-4)
    theta = np.linspace(-math.pi, math.pi, 20_001)
    c = np.asarray(swingarm.swingarm_center_distance_m(layout, theta))
    assert float(c.max()) == pytest.approx(0.6 + math.hypot(*COUNTERSHAFT), rel=1e-9)
    assert swingarm.max_center_distance_m(layout) == pytest.approx(0.6 + math.hypot(*COUNTERSHAFT), rel=1e-15)
    g = swingarm.swingarm_geometry(layout, theta)
    extra = np.asarray(g.extra_length_m)
    assert float(theta[np.argmin(extra)]) == pytest.approx(found, abs=1e-3)


def test_the_taut_point_has_no_slack_and_beyond_it_the_chain_does_not_reach() -> None:
    # Swingarm exactly long enough to pull the chain taut when aligned.
    taut = geometry.center_distance_m(120, 16, 40, P)
    layout = rig_layout(taut - math.hypot(*COUNTERSHAFT))
    at = swingarm.max_center_distance_angle_rad(layout)
    g = swingarm.swingarm_geometry(layout, at)
    assert f(g.extra_length_m) == pytest.approx(0.0, abs=1e-9)
    assert f(g.clearance_m) == pytest.approx(0.0, abs=1e-4)
    longer = rig_layout(taut - math.hypot(*COUNTERSHAFT) + 0.002)
    with pytest.raises(ValueError, match="over-taut"):
        swingarm.swingarm_geometry(longer, at)
    band = swingarm.over_taut_angles_rad(longer)
    assert band is not None
    for edge in band:
        assert f(swingarm.swingarm_center_distance_m(longer, edge)) == pytest.approx(taut, rel=1e-12)
    just = swingarm.over_taut_angles_rad(layout)
    assert just is None or just[1] - just[0] < 1e-6


# --- spans -------------------------------------------------------------------


circles = st.tuples(
    st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3),
    st.floats(0.01, 0.2),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(0.01, 0.2),
)


def assert_tangent(span: swingarm.Span, front: tuple[float, float, float], rear: tuple[float, float, float]) -> None:
    a = (f(span.rear_x_m), f(span.rear_z_m))
    b = (f(span.front_x_m), f(span.front_z_m))
    e = np.array([f(span.direction_x), f(span.direction_z)])
    for (cx, cz, r), point in ((front, b), (rear, a)):
        assert distance_to_line((cx, cz), a, b) == pytest.approx(r, rel=1e-9, abs=1e-12)
        radius = np.array(point) - np.array([cx, cz])
        assert float(np.linalg.norm(radius)) == pytest.approx(r, rel=1e-12)
        assert float(radius @ e) == pytest.approx(0.0, abs=1e-12)
    assert float(np.linalg.norm(e)) == pytest.approx(1.0, rel=1e-14)
    assert float((np.array(b) - np.array(a)) @ e) == pytest.approx(f(span.length_m), rel=1e-12)


@given(circles)
def test_spans_touch_both_circles_on_the_same_side(c: tuple[float, float, float, float, float, float]) -> None:
    fx, fz, fr, rx, rz, rr = c
    assume(math.hypot(rx - fx, rz - fz) > fr + rr + 1e-3)
    upper, lower = swingarm.chain_spans(fx, fz, fr, rx, rz, rr)
    for span in (upper, lower):
        assert_tangent(span, (fx, fz, fr), (rx, rz, rr))
        # External tangent: both centres on the same side of the line.
        e = np.array([f(span.direction_x), f(span.direction_z)])
        normal = np.array([-e[1], e[0]])
        origin = np.array([f(span.rear_x_m), f(span.rear_z_m)])
        side = [float((np.array(p) - origin) @ normal) for p in ((fx, fz), (rx, rz))]
        assert side[0] * side[1] > 0.0
    assert f(upper.length_m) == pytest.approx(math.sqrt(math.hypot(rx - fx, rz - fz) ** 2 - (rr - fr) ** 2))


@given(circles)
def test_upper_span_is_the_one_the_driving_sprocket_pulls_in(
    c: tuple[float, float, float, float, float, float],
) -> None:
    # Wheel and sprockets turning forward (about +y): a point of the driving
    # sprocket moves as y x r, and on the tight span that is towards the
    # front sprocket, along the rear-to-front direction.
    fx, fz, fr, rx, rz, rr = c
    assume(math.hypot(rx - fx, rz - fz) > fr + rr + 1e-3)
    upper, lower = swingarm.chain_spans(fx, fz, fr, rx, rz, rr)
    for span, sense in ((upper, 1.0), (lower, -1.0)):
        velocity = np.cross(Y, xyz(f(span.front_x_m) - fx, f(span.front_z_m) - fz)) / fr
        along = np.array([f(span.direction_x), 0.0, f(span.direction_z)])
        assert velocity == pytest.approx(sense * along, abs=1e-12)


def test_upper_span_is_above_for_a_motorcycle() -> None:
    g = swingarm.swingarm_geometry(rig_layout(0.6), np.radians(np.linspace(-30, 30, 13)))
    assert np.all(np.asarray(g.upper.rear_z_m) > np.asarray(g.lower.rear_z_m))
    assert np.all(np.asarray(g.upper.front_z_m) > np.asarray(g.lower.front_z_m))
    assert np.all(np.asarray(g.upper.direction_x) > 0.0)  # pulls the axle forward


@given(
    st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(0.3, 1.0), st.floats(-math.pi, math.pi), st.floats(0.01, 0.1)
)
def test_equal_sprockets_give_spans_parallel_to_the_centre_line(
    x: float, z: float, length: float, theta: float, r: float
) -> None:
    ax, az = -length * math.cos(theta), length * math.sin(theta)
    c = math.hypot(ax - x, az - z)
    assume(c > 2 * r + 1e-3)
    u = np.array([ax - x, az - z]) / c
    for span in swingarm.chain_spans(x, z, r, ax, az, r):
        assert f(span.length_m) == pytest.approx(c, rel=1e-12)
        assert np.array([f(span.direction_x), f(span.direction_z)]) == pytest.approx(-u, abs=1e-12)
        offset = np.array([f(span.rear_x_m) - ax, f(span.rear_z_m) - az])
        assert float(offset @ u) == pytest.approx(0.0, abs=1e-12)


def test_overlapping_sprockets_and_bad_lengths_are_refused() -> None:
    with pytest.raises(ValueError, match="overlap"):
        swingarm.chain_spans(0.0, 0.0, 0.05, 0.09, 0.0, 0.05)
    # A NaN centre counts as an overlap; the message names the closest real distance (0.6 m).
    with pytest.raises(ValueError, match=r"centres 600\.0 mm apart"):
        swingarm.chain_spans(0.0, 0.0, 0.05, [0.6, math.nan], 0.0, 0.05)
    with pytest.raises(ValueError, match="overlap"):
        swingarm.swingarm_geometry(swingarm.SwingarmLayout(0.0, 0.0, 0.12, 16, 40, 120), 0.0)
    good = {"countershaft_x_m": 0.08, "countershaft_z_m": 0.02, "swingarm_length_m": 0.6, "pitch_m": P}
    for bad in ({"swingarm_length_m": 0.0}, {"pitch_m": -P}, {"links": 0}, {"countershaft_x_m": math.nan}):
        values: dict[str, Any] = {"links": 120, "driving_teeth": 16, "driven_teeth": 40, **good, **bad}
        with pytest.raises(ValueError, match="must be"):
            swingarm.SwingarmLayout(**values)
    with pytest.raises(ValueError, match="over-taut"):
        swingarm.swingarm_geometry(swingarm.SwingarmLayout(0.08, 0.02, 0.6, 16, 40, 80), 0.0)
    with pytest.raises(ValueError, match="cannot push"):
        swingarm.swingarm_geometry(rig_layout(0.6), 0.0, -1.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        swingarm.swingarm_geometry(rig_layout(0.6), math.inf)


# --- chain length, sag and the paper's clearance ------------------------------


@given(st.integers(9, 60), st.integers(9, 120), st.floats(0.3, 2.0))
def test_extra_length_follows_the_exact_belt_length_of_the_kinematic_circles(n1: int, n2: int, c: float) -> None:
    # The standard formula is the exact belt length around radii N p / (2 pi)
    # to second order in (r2 - r1) / C; the rest is (r2 - r1)^4 / (12 C^3).
    r1, r2 = n1 * P / (2 * math.pi), n2 * P / (2 * math.pi)
    assume(c > r1 + r2 + 0.01)
    layout = swingarm.SwingarmLayout(0.0, 0.0, c, n1, n2, 200, P)
    extra = f(swingarm.chain_extra_length_m(layout, c))
    d = abs(r2 - r1)
    assert extra == pytest.approx(200 * P - belt_length_m(c, r1, r2), abs=d**4 / (6 * c**3) + 1e-12)


def test_sag_against_a_parabola_integrated_numerically() -> None:
    for excess, chord in ((0.0003, 0.725), (0.003, 0.6), (0.02, 0.5)):
        h = f(swingarm.slack_span_sag_m(excess, chord))
        # Delta = 8 h^2 / (3 l) drops -(32/5) h^4 / l^3: a relative 2.4 (h/l)^2.
        assert parabola_excess_m(h, chord) == pytest.approx(excess, rel=3 * (h / chord) ** 2 + 1e-6)
    assert f(swingarm.slack_span_sag_m(0.003, 0.6)) == pytest.approx(math.sqrt(0.000675), rel=1e-12)  # by hand
    assert f(swingarm.chain_clearance_m(0.01)) == pytest.approx(0.02)
    with pytest.raises(ValueError, match="over-taut"):
        swingarm.slack_span_sag_m(-1e-6, 0.6)


def test_rig_clearance_is_the_papers_20_mm_within_a_hundredth_of_a_link() -> None:
    """The paper's rig: 16/40, 120 links of 15.875 mm at 727.6 mm, mounted
    with 20 mm of clearance (the chain's total movement at mid slack span,
    orthogonal to the span: 2 h).

    Precision: the needed length of a roller chain is known to about a
    hundredth of a link (the formula, the pitch polygon; ``dynamics.md``),
    and the clearance goes as the square root of the few hundredths of a
    link left over, so that hundredth is millimetres of clearance.  The
    oracle here is the exact belt length of the kinematic circles and a
    parabola whose arc length is integrated, not the code's formulas; the
    paper's 20 mm must lie inside the band a hundredth of a link either way
    gives.  (The stated 727.6 mm is itself rounded: +/-0.05 mm of centres is
    +/-0.0063 link.)
    """
    layout = rig_layout()
    g = swingarm.swingarm_geometry(layout, swingarm.max_center_distance_angle_rad(layout))
    assert f(g.center_distance_m) == pytest.approx(RIG_CENTERS_M, rel=1e-12)
    r1, r2 = 16 * P / (2 * math.pi), 40 * P / (2 * math.pi)
    extra = 120 * P - belt_length_m(RIG_CENTERS_M, r1, r2)
    assert f(g.extra_length_m) == pytest.approx(extra, abs=0.001 * P)  # the formulas agree to 2e-4 link
    rp, rc = geometry.pitch_radius_m(16, P), geometry.pitch_radius_m(40, P)
    chord = math.sqrt(RIG_CENTERS_M**2 - (rc - rp) ** 2)
    oracle = 2 * parabola_sag_m(extra, chord)
    # The standard formula leaves out (r2 - r1)^4 / (12 C^3) of belt length,
    # 1.2 % of so small an extra length: 0.6 % of clearance.
    formula_m = (r2 - r1) ** 4 / (6 * RIG_CENTERS_M**3)
    assert f(g.clearance_m) == pytest.approx(oracle, rel=0.5 * formula_m / extra + 1e-3)
    low = 2 * parabola_sag_m(extra - 0.01 * P, chord)
    high = 2 * parabola_sag_m(extra + 0.01 * P, chord)
    assert low < RIG_CLEARANCE_M < high
    # The definition matters: the sag h alone is nowhere near 20 mm.
    assert high / 2 < 0.6 * RIG_CLEARANCE_M


# --- chain force and its moment ----------------------------------------------


def test_horizontal_drive_by_hand() -> None:
    # Pivot, countershaft and axle on the x axis, equal sprockets of radius R:
    # the spans are horizontal at z = +R and -R.
    r = geometry.pitch_radius_m(30, P)
    layout = swingarm.SwingarmLayout(0.1, 0.0, 0.6, 30, 30, 120, P)
    g = swingarm.swingarm_geometry(layout, 0.0, 2000.0, 150.0)
    assert (f(g.force_x_N), f(g.force_z_N)) == pytest.approx((2150.0, 0.0), abs=1e-9)
    assert f(g.upper.rear_z_m) == pytest.approx(r) and f(g.lower.rear_z_m) == pytest.approx(-r)
    assert f(g.moment_about_pivot_Nm) == pytest.approx(r * (2000.0 - 150.0), rel=1e-12)
    assert f(g.axle_force_moment_about_pivot_Nm) == pytest.approx(0.0, abs=1e-9)


@given(st.floats(-0.6, 0.6), st.floats(0.0, 5000.0), st.floats(0.0, 500.0))
def test_force_and_moment_are_the_span_forces_crossed_in_3d(theta: float, t_t: float, t_s: float) -> None:
    layout = rig_layout(0.6)
    g = swingarm.swingarm_geometry(layout, theta, t_t, t_s)
    upper_f = t_t * np.array([f(g.upper.direction_x), 0.0, f(g.upper.direction_z)])
    lower_f = t_s * np.array([f(g.lower.direction_x), 0.0, f(g.lower.direction_z)])
    total = upper_f + lower_f
    assert (f(g.force_x_N), f(g.force_z_N)) == pytest.approx((total[0], total[2]), abs=1e-9)
    on_lines = np.cross(xyz(f(g.upper.rear_x_m), f(g.upper.rear_z_m)), upper_f) + np.cross(
        xyz(f(g.lower.rear_x_m), f(g.lower.rear_z_m)), lower_f
    )
    at_axle = np.cross(xyz(f(g.axle_x_m), f(g.axle_z_m)), total)
    assert f(g.moment_about_pivot_Nm) == pytest.approx(on_lines[1], abs=1e-9)
    assert f(g.axle_force_moment_about_pivot_Nm) == pytest.approx(at_axle[1], abs=1e-9)
    # The difference is the torque that drives the wheel forward, about its axle.
    assert on_lines[1] - at_axle[1] == pytest.approx(layout.driven_radius_m * (t_t - t_s), abs=1e-9)


def test_slack_tension_zero_is_tight_tension_along_the_upper_span() -> None:
    g = swingarm.swingarm_geometry(rig_layout(0.6), -0.2, 2580.0, 0.0)
    assert math.hypot(f(g.force_x_N), f(g.force_z_N)) == pytest.approx(2580.0, rel=1e-12)
    assert math.atan2(f(g.force_z_N), f(g.force_x_N)) == pytest.approx(
        math.atan2(f(g.upper.front_z_m) - f(g.upper.rear_z_m), f(g.upper.front_x_m) - f(g.upper.rear_x_m)), abs=1e-12
    )


def test_a_sweep_is_the_angles_one_by_one() -> None:
    layout = rig_layout(0.6)
    theta = np.linspace(-0.5, 0.3, 9)
    sweep = swingarm.swingarm_geometry(layout, theta, 2500.0, 180.0)
    for i, angle in enumerate(theta):
        one = swingarm.swingarm_geometry(layout, float(angle), 2500.0, 180.0)
        for name in ("center_distance_m", "clearance_m", "force_x_N", "moment_about_pivot_Nm"):
            assert isinstance(getattr(one, name), float)
            assert float(np.asarray(getattr(sweep, name))[i]) == pytest.approx(getattr(one, name), rel=1e-12)


# --- the clearance verdict and the loads of a model result -------------------

EXAMPLE_ARM_M = 0.645  # docs/geometry.md's worked example, the swingarm.* defaults


def clearance_oracle_m(arm_m: float, angle_rad: float) -> tuple[float, float, float]:
    """(centre distance, extra length, clearance 2 h), m, from the rotated
    axle, the exact belt length of the kinematic circles and a parabola
    whose arc length is integrated."""
    a = rotated_about_y(np.array([-arm_m, 0.0, 0.0]), angle_rad)
    center = float(np.linalg.norm(a - xyz(*COUNTERSHAFT)))
    r1, r2 = 16 * P / (2 * math.pi), 40 * P / (2 * math.pi)
    extra = 120 * P - belt_length_m(center, r1, r2)
    rp, rc = geometry.pitch_radius_m(16, P), geometry.pitch_radius_m(40, P)
    chord = math.sqrt(center**2 - (rc - rp) ** 2)
    return center, extra, 2 * parabola_sag_m(extra, chord) if extra > 0.0 else 0.0


def band(low_m: float, high_m: float) -> parameters.Swingarm:
    return dataclasses.replace(ChainParams.defaults().swingarm, clearance_min=low_m, clearance_max=high_m)


def millimetres(message: str) -> list[float]:
    """The numbers of a message that has millimetres in it, in order."""
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?= mm| to )", message)]


def test_clearance_inside_the_band_has_no_verdict_and_outside_a_warning() -> None:
    layout = rig_layout(EXAMPLE_ARM_M)
    angle = math.radians(-20.0)
    _, _, clearance = clearance_oracle_m(EXAMPLE_ARM_M, angle)
    assert clearance == pytest.approx(0.0377, abs=2e-4)  # the worked example's 37.7 mm
    pose = swingarm.swingarm_pose(layout, angle)
    # The oracle holds to 0.6 % (the standard formula's dropped term), so
    # bands 5 % either side of it decide.
    assert pose_verdict(pose, band(0.95 * clearance, 1.05 * clearance)) is None
    for low, high in ((0.010, 0.030), (0.040, 0.050)):
        verdict = pose_verdict(pose, band(low, high))
        assert verdict is not None and verdict.level == "warning"
        assert verdict.message.startswith("clearance ") and "outside the clearance the fit assumes" in verdict.message
        got, lo_mm, hi_mm = millimetres(verdict.message)
        assert got == pytest.approx(clearance * 1000, rel=0.01)
        assert (lo_mm, hi_mm) == (low * 1000, high * 1000)
    assert pose_verdict(pose, band(0.010, 0.030)) == Verdict(
        "warning", "clearance 37.7 mm outside the clearance the fit assumes (10 to 30 mm)"
    )
    # The band's edges are inside it.
    assert pose_verdict(pose, band(pose.clearance_m, 0.05)) is None
    assert pose_verdict(pose, band(0.01, pose.clearance_m)) is None


def test_a_chain_without_slack_is_an_error_whatever_the_band() -> None:
    # docs/geometry.md: a 0.66 m swingarm is over-taut from -50.8 to 22.7 degrees.
    arm, angle = 0.66, -0.244346
    center, extra, _ = clearance_oracle_m(arm, angle)
    assert extra < 0.0
    pose = swingarm.swingarm_pose(rig_layout(arm), angle)
    verdict = pose_verdict(pose, band(0.0, 0.5))
    assert verdict is not None and verdict.level == "error"
    assert verdict.message.startswith("chain over-taut at swingarm angle -0.244346 rad: ")
    short_mm, center_mm = millimetres(verdict.message)
    assert short_mm == pytest.approx(-extra * 1000, abs=0.05)
    assert center_mm == pytest.approx(center * 1000, abs=0.005)
    # Exactly no chain to spare is taut: no slack span, so no clearance to judge.
    taut = dataclasses.replace(pose, extra_length_m=0.0, sag_m=0.0, clearance_m=0.0)
    verdict = pose_verdict(taut, band(0.0, 0.5))
    assert verdict is not None and verdict.level == "error"
    assert verdict.message.startswith("chain taut at swingarm angle -0.244346 rad: ")
    assert verdict.message.endswith(f" mm short of the {center * 1000:.2f} mm centre distance")


def test_loads_for_a_result_put_the_tight_tension_on_the_span_that_pulls() -> None:
    layout = rig_layout(EXAMPLE_ARM_M)
    pose = swingarm.swingarm_pose(layout, -0.25)
    model = ChainModel(ChainParams.defaults())
    drive, braking = model.evaluate(300.0, 100.0), model.evaluate(300.0, -60.0)
    assert pose.loads_for(drive) == pose.loads(drive.tight_tension_N, drive.slack_tension_N)
    # Under engine braking the wheel drives the countershaft through the lower span.
    assert pose.loads_for(braking) == pose.loads(braking.slack_tension_N, braking.tight_tension_N)
    upper = braking.slack_tension_N * np.array([f(pose.upper.direction_x), 0.0, f(pose.upper.direction_z)])
    lower = braking.tight_tension_N * np.array([f(pose.lower.direction_x), 0.0, f(pose.lower.direction_z)])
    on_lines = np.cross(xyz(f(pose.upper.rear_x_m), f(pose.upper.rear_z_m)), upper) + np.cross(
        xyz(f(pose.lower.rear_x_m), f(pose.lower.rear_z_m)), lower
    )
    fx, fz, moment, _ = pose.loads_for(braking)
    assert (fx, fz) == pytest.approx(((upper + lower)[0], (upper + lower)[2]), abs=1e-9)
    assert moment == pytest.approx(on_lines[1], abs=1e-9)
    # docs/geometry.md's example: the lower span's 1714.28 N turns the swingarm axle down.
    assert braking.tight_tension_N == pytest.approx(1714.28, abs=5e-3)
    assert (fx, fz, moment) == pytest.approx((1807.37, 591.20, -73.18), abs=5e-3)


# --- the command line ----------------------------------------------------------

SWEEP = ("geometry", "--driving-teeth", "16", "--driven-teeth", "40", "--links", "120")


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT / "chain_model_py"), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.run(
        [sys.executable, "-m", "chain_model_py.cli", *args],
        check=False,
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_sweep_writes_table_csv_and_png(tmp_path: Path) -> None:
    csv, png = tmp_path / "sweep.csv", tmp_path / "sweep.png"
    arm = RIG_CENTERS_M - math.hypot(*COUNTERSHAFT)
    out = cli(*SWEEP, "--swingarm", f"{arm!r}", "--countershaft", "0.08,0.02", "--angles=-30:10:5")
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("\n") == 3 + 1 + 5
    out = cli(
        *SWEEP,
        "--swingarm",
        f"{arm!r}",
        "--countershaft",
        "0.08,0.02",
        "--angles=-30:10:5",
        "--csv",
        str(csv),
        "--png",
        str(png),
    )
    assert out.returncode == 0, out.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert csv.read_text().startswith("# written by: chain-model geometry")
    table = np.genfromtxt(csv, delimiter=",", names=True, skip_header=2)
    assert list(table["swingarm_angle_deg"]) == [-30.0, -20.0, -10.0, 0.0, 10.0]
    for row in table:
        a = rotated_about_y(np.array([-arm, 0.0, 0.0]), math.radians(row["swingarm_angle_deg"]))
        assert row["center_distance_m"] == pytest.approx(float(np.linalg.norm(a - xyz(*COUNTERSHAFT))), rel=1e-8)
        assert row["force_line_arm_m"] * math.hypot(row["force_x_N"], row["force_z_N"]) == pytest.approx(
            row["moment_about_pivot_Nm"], rel=1e-6
        )


def test_cli_tensions_default_to_the_papers_model(tmp_path: Path) -> None:
    data = json.loads(cli(*SWEEP, "--swingarm", "0.6", "--countershaft", "0.08,0.02", "--json", cwd=tmp_path).stdout)
    model = json.loads(
        cli(
            "eval",
            "--driving-teeth",
            "16",
            "--driven-teeth",
            "40",
            "--speed",
            "300",
            "--torque",
            "100",
            "--json",
            cwd=tmp_path,
        ).stdout
    )
    assert data["tight_tension_N"] == pytest.approx(model["tight_tension_N"], rel=1e-12)
    assert data["slack_tension_N"] == pytest.approx(model["slack_tension_N"], rel=1e-12)
    assert len(data["swingarm_angle_deg"]) == 41
    given_t = json.loads(
        cli(
            *SWEEP,
            "--swingarm",
            "0.6",
            "--countershaft",
            "0.08,0.02",
            "--tight-tension",
            "1000",
            "--slack-tension",
            "0",
            "--json",
        ).stdout
    )
    assert np.hypot(given_t["force_x_N"], given_t["force_z_N"]) == pytest.approx(1000.0)
    assert given_t["over_taut_angles_deg"] is None


def test_cli_under_engine_braking_the_upper_span_is_the_slack_one(tmp_path: Path) -> None:
    arm = ("--swingarm", f"{EXAMPLE_ARM_M!r}", "--countershaft", "0.08,0.02", "--angles=-20,0")
    data = json.loads(cli(*SWEEP, *arm, "--speed", "300", "--torque", "-60", "--json", cwd=tmp_path).stdout)
    model = ChainModel(ChainParams.defaults()).evaluate(300.0, -60.0)
    assert (data["tight_tension_N"], data["slack_tension_N"]) == (model.tight_tension_N, model.slack_tension_N)
    assert (data["upper_tension_N"], data["lower_tension_N"]) == (model.slack_tension_N, model.tight_tension_N)
    given = json.loads(
        cli(
            *SWEEP,
            *arm,
            "--tight-tension",
            repr(model.slack_tension_N),
            "--slack-tension",
            repr(model.tight_tension_N),
            "--json",
        ).stdout
    )
    for key in ("force_x_N", "force_z_N", "moment_about_pivot_Nm"):
        assert data[key] == pytest.approx(given[key], rel=1e-12), key
    # Pulled through the lower span, the swingarm turns axle down.
    assert all(m < 0.0 for m in data["moment_about_pivot_Nm"])
    text = cli(*SWEEP, *arm, "--speed", "300", "--torque", "-60", cwd=tmp_path).stdout
    assert (
        f"span tensions: T_t {model.tight_tension_N:.2f} N (lower), T_s {model.slack_tension_N:.2f} N (upper), "
        "from the paper's model at 300 rad/s, -60 N*m (engine braking: the lower span is the tight one)"
    ) in text


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (("--swingarm", "0.7", "--countershaft", "0.08,0.02"), "over-taut (too short to reach) at every angle swept"),
        (("--swingarm", "0.6"), "--swingarm needs --links and --countershaft"),
        (("--png", "x.png"), "--png needs --swingarm"),
        (("--swingarm", "0", "--countershaft", "0.08,0.02"), "--swingarm: must be a positive length in m"),
        (("--swingarm", "0.6", "--countershaft", "0.08"), "--countershaft: '0.08' is not X,Z"),
        (("--swingarm", "0.6", "--countershaft", "0.08,0.02", "--tight-tension", "-5"), "a chain cannot push"),
        (("--swingarm", "0.6", "--countershaft", "0.08,0.02", "--tight-tension", "5"), "give both"),
        (("--swingarm", "0.6", "--countershaft", "0.08,0.02", "--angles", "5:1:3"), "increasing"),
        (("--swingarm", "0.6", "--countershaft", "0.08,0.02", "--angles", "0:1:20000"), "at most 10000"),
        (("--swingarm", "0.1", "--countershaft", "0,0"), "overlap"),
    ],
)
def test_cli_swingarm_errors_are_one_line(extra: tuple[str, ...], fragment: str) -> None:
    out = cli(*SWEEP, *extra)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert fragment in lines[0]
    assert out.stdout == ""


def test_cli_help_gives_the_units() -> None:
    out = cli("geometry", "--help")
    assert out.returncode == 0
    text = " ".join(out.stdout.split())
    for fragment in (
        "swingarm length, pivot to rear axle, m",
        "DEGREES about +y",
        "rad/s",
        "N*m",
        "T_t, N",
        "x forward and z up",
    ):
        assert fragment in text
