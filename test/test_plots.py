"""The figures, read by what they contain: titles, labels, the fitted range
and the marks that tell a reader what is held and where the chain is taut."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from chain_model_py.parameters import Envelope
from chain_model_py.plots import efficiency_map_figure, swingarm_figure, teeth_figure, written_png
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from matplotlib.text import Text

from .oracle import PAPER, equations

ENVELOPE = Envelope(16, 18, 38, 45, 20.0, 1000.0)


def texts(fig: Figure) -> list[str]:
    return [t.get_text() for t in fig.findobj(Text)]


def shaded_spans(ax: Axes) -> list[tuple[float, float]]:
    """The x extents of the axvspan patches of ``ax``."""
    spans = []
    for patch in ax.patches:
        if isinstance(patch, Polygon | Rectangle):
            x = np.asarray(patch.get_path().transformed(patch.get_patch_transform()).vertices)[:, 0]
            spans.append((float(np.min(x)), float(np.max(x))))
    return spans


@pytest.fixture
def efficiency_map() -> Figure:
    speeds, torques = np.linspace(50.0, 1200.0, 24), np.linspace(5.0, 200.0, 14)
    eta = np.array([[equations(PAPER, 16, 40, w, c)[0] for c in torques] for w in speeds])
    return efficiency_map_figure(speeds, torques, eta, "efficiency, 16/40", ENVELOPE)


def test_efficiency_map_labels_its_contours(efficiency_map: Figure) -> None:
    labels = [t for t in texts(efficiency_map) if t.endswith("%") and t[:-1].strip().replace(".", "").isdigit()]
    assert len(labels) >= 3


def test_efficiency_map_marks_the_fitted_envelope(efficiency_map: Figure) -> None:
    ax = efficiency_map.axes[0]
    boxes = [p for p in ax.patches if isinstance(p, Rectangle) and "fitted envelope" in str(p.get_label())]
    assert len(boxes) == 1
    x, y = boxes[0].get_x(), boxes[0].get_y()
    assert y == ENVELOPE.torque_min and x + boxes[0].get_width() == ENVELOPE.speed_max
    legend = ax.get_legend()
    assert legend is not None and "fitted envelope" in " ".join(t.get_text() for t in legend.get_texts())


def test_efficiency_map_colour_bar_ticks_are_round(efficiency_map: Figure) -> None:
    bar = efficiency_map.axes[1]
    ticks = bar.get_yticks()
    assert len(ticks) >= 3
    step = np.diff(ticks)
    assert np.allclose(step, step[0])
    # steps of 1, 2, 2.5 or 5 times a power of ten, and ticks on multiples of them
    mantissa = step[0] / 10 ** np.floor(np.log10(step[0]))
    assert any(np.isclose(mantissa, m) for m in (1, 2, 2.5, 5))
    assert np.allclose(np.round(ticks / step[0]), ticks / step[0])
    assert all(len(label.get_text()) <= 5 for label in bar.get_yticklabels())


def test_teeth_figure_says_what_is_held_and_shades_the_fitted_range() -> None:
    driving, driven = list(range(14, 21)), list(range(36, 49))
    points = [(300.0, 50.0), (700.0, 150.0)]
    by_n1 = np.array([[equations(PAPER, n1, 40, w, c)[0] for n1 in driving] for w, c in points])
    by_n2 = np.array([[equations(PAPER, 16, n2, w, c)[0] for n2 in driven] for w, c in points])
    fig = teeth_figure(driving, driven, by_n1, by_n2, ["a", "b"], (16, 40), ENVELOPE)
    assert fig.get_suptitle()
    left, right = fig.axes
    assert "N2 = 40" in left.get_title() and "N1 = 16" in right.get_title()
    assert (16.0, 18.0) in shaded_spans(left) and (38.0, 45.0) in shaded_spans(right)


def sweep(band: list[float] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    theta = np.linspace(-30.0, 10.0, 9)
    ones = np.ones_like(theta)
    columns = {
        "swingarm_angle_deg": theta,
        "center_distance_m": 0.727 * ones,
        "clearance_m": 0.03 * ones,
        "sag_m": 0.015 * ones,
        "force_line_arm_m": 0.04 * ones,
        "force_line_angle_deg": 10.0 * ones,
        "moment_about_pivot_Nm": 100.0 * ones,
        "axle_force_moment_about_pivot_Nm": -100.0 * ones,
    }
    summary = {
        "taut_center_distance_m": 0.72772,
        "max_center_distance_angle_deg": -14.04,
        "over_taut_angles_deg": band,
    }
    return columns, summary


def lines_at(ax: Axes, y: float) -> int:
    return sum(1 for line in ax.get_lines() if np.allclose(line.get_ydata(), y))


def test_swingarm_figure_of_a_slack_chain_says_no_taut() -> None:
    fig = swingarm_figure(*sweep(None), "16/40")
    words = " ".join(texts(fig))
    assert "taut point" not in words and "over-taut" not in words
    assert "tightest point" in words


def test_swingarm_figure_of_an_over_taut_chain_marks_the_band() -> None:
    fig = swingarm_figure(*sweep([-20.0, 5.0]), "16/40")
    words = " ".join(texts(fig))
    assert "taut point" in words and "over-taut" in words
    assert (-20.0, 5.0) in shaded_spans(fig.axes[0])


def test_swingarm_figure_draws_the_20_mm_line_on_the_clearance_panel_only(tmp_path: Path) -> None:
    fig = swingarm_figure(*sweep(None), "16/40")
    with_line = [ax.get_ylabel() for ax in fig.axes if lines_at(ax, 20.0)]
    assert with_line == ["clearance, mm"]
    path = tmp_path / "sweep.png"
    written_png(fig, str(path))
    assert path.stat().st_size > 0
