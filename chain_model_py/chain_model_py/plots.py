"""Figures of the design maps and the swingarm sweep (matplotlib, imported
here only).  Each ``*_figure`` function returns the figure, to be read
without the README: its title, axes and legend say what is drawn, what is
held fixed and where the fit's data lie; :func:`written_png` saves it."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from .parameters import Envelope

FloatArray = npt.NDArray[np.float64]
FITTED_SHADE: dict[str, Any] = {"color": "0.85", "alpha": 0.6, "zorder": 0}
"""The fitted range's shading, the same on every figure."""


def written_png(fig: Figure, path: str) -> None:
    """Save ``fig`` as a PNG at ``path`` and free it."""
    fig.savefig(path, dpi=110)
    plt.close(fig)


def efficiency_levels_percent(eta_percent: FloatArray) -> FloatArray:
    """Contour levels at round values (steps of 1, 2, 2.5 or 5 times a power
    of ten) spanning the map, about twenty of them."""
    low, high = float(np.min(eta_percent)), float(np.max(eta_percent))
    if high - low < 1e-9:
        low, high = low - 0.5, high + 0.5
    result: FloatArray = np.asarray(
        MaxNLocator(nbins=20, steps=[1, 2, 2.5, 5, 10]).tick_values(low, high), dtype=np.float64
    )
    return result


def efficiency_map_figure(
    speeds: FloatArray, torques: FloatArray, eta: FloatArray, title: str, envelope: Envelope
) -> Figure:
    """Efficiency over speed x torque, as the paper's Fig. 8 (percent), with
    labelled contours and the fitted envelope drawn."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    eta_pct = 100 * eta.T
    levels = efficiency_levels_percent(eta_pct)
    filled = ax.contourf(speeds, torques, eta_pct, levels=levels, cmap="viridis", extend="both")
    # Every other level, on multiples of twice the step: 90, 92, 94, not 91, 93.
    double = 2.0 * (levels[1] - levels[0])
    major = levels[np.isclose(np.round(levels / double), levels / double)]
    lines = ax.contour(speeds, torques, eta_pct, levels=major, colors="k", linewidths=0.5)
    ax.clabel(lines, fmt="%g %%", fontsize=7, inline=True)
    bar = fig.colorbar(filled, ax=ax, label="efficiency, %", ticks=major)
    bar.ax.yaxis.set_major_formatter("{x:g}")
    low_speed = min(0.0, float(speeds[0]))
    top_torque = max(float(torques[-1]), envelope.torque_min) * 1.05
    ax.add_patch(
        Rectangle(
            (low_speed, envelope.torque_min),
            envelope.speed_max - low_speed,
            top_torque - envelope.torque_min,
            fill=False,
            edgecolor="w",
            linestyle="--",
            linewidth=1.5,
            label=f"fitted envelope: torque >= {envelope.torque_min:g} N·m, speed <= {envelope.speed_max:g} rad/s",
        )
    )
    ax.set_xlim(float(speeds[0]), float(speeds[-1]))
    ax.set_ylim(float(torques[0]), float(torques[-1]))
    ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    ax.set_xlabel("driving-sprocket speed, rad/s")
    ax.set_ylabel("driving-sprocket torque, N·m")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def efficiency_line_figure(
    axis: FloatArray, eta: FloatArray, axis_label: str, fitted: tuple[float, float], title: str
) -> Figure:
    """Efficiency against one of speed or torque, the other held (a map of
    a single speed or torque), with the fitted range shaded."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.axvspan(fitted[0], fitted[1], **FITTED_SHADE, label="fitted range")
    ax.plot(axis, 100 * eta, marker="o" if axis.size < 30 else None, label="efficiency (eq. 8)")
    ax.set_xlabel(axis_label)
    ax.set_ylabel("efficiency, %")
    ax.set_xlim(float(axis[0]), float(axis[-1]) if axis.size > 1 else float(axis[0]) + 1.0)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def teeth_figure(
    driving: list[int],
    driven: list[int],
    by_n1: FloatArray,
    by_n2: FloatArray,
    labels: list[str],
    held: tuple[int, int],
    envelope: Envelope,
) -> Figure:
    """Efficiency against the teeth counts, as the paper's Fig. 9: against
    N1 with N2 held at ``held[1]``, against N2 with N1 held at ``held[0]``."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
    a.axvspan(envelope.driving_teeth_min, envelope.driving_teeth_max, **FITTED_SHADE, label="fitted range")
    b.axvspan(envelope.driven_teeth_min, envelope.driven_teeth_max, **FITTED_SHADE, label="fitted range")
    for row, label in zip(by_n1, labels, strict=True):
        a.plot(driving, 100 * row, marker="o", label=label)
    for row, label in zip(by_n2, labels, strict=True):
        b.plot(driven, 100 * row, marker="o", label=label)
    a.set_title(f"against driving teeth, driven held at N2 = {held[1]}", fontsize=10)
    b.set_title(f"against driven teeth, driving held at N1 = {held[0]}", fontsize=10)
    a.set_xlabel("driving teeth N1")
    b.set_xlabel("driven teeth N2")
    a.set_ylabel("efficiency, %")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    fig.suptitle("Efficiency against the teeth counts (eq. 8)")
    fig.tight_layout()
    return fig


def slack_figure(
    speeds: FloatArray, driving: list[int], slack: FloatArray, torque: float, envelope: Envelope
) -> Figure:
    """Slack-span tension against speed for several driving sprockets, as
    the paper's Fig. 16 and 19; at one speed, against the driving teeth."""
    fig, ax = plt.subplots(figsize=(8, 5))
    if speeds.size == 1:
        ax.axvspan(envelope.driving_teeth_min, envelope.driving_teeth_max, **FITTED_SHADE, label="fitted range")
        ax.plot(driving, slack[:, 0], marker="o", label=f"{float(speeds[0]):g} rad/s")
        ax.set_xlabel("driving teeth N1")
        ax.set_title(f"slack-span tension at {torque:g} N·m and {float(speeds[0]):g} rad/s (eq. 12)")
    else:
        for n1, row in zip(driving, slack, strict=True):
            ax.plot(speeds, row, label=f"N1 = {n1}")
        ax.set_xlabel("driving-sprocket speed, rad/s")
        ax.set_title(f"slack-span tension at {torque:g} N·m (eq. 12)")
    ax.set_ylabel("slack-span tension, N")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def swingarm_figure(columns: dict[str, Any], summary: dict[str, Any], title: str) -> Figure:
    """The chain-growth plot against the swingarm angle: centre distance,
    clearance (with the paper's 20 mm), sag, the force's line of action and
    the moments about the pivot; over-taut angles shaded."""
    theta = np.asarray(columns["swingarm_angle_deg"])
    fig, axes = plt.subplots(5, 1, figsize=(8, 12), sharex=True)
    a, clearance, sag, c, d = axes
    a.plot(theta, 1000 * columns["center_distance_m"], label="centre distance C")
    a.axhline(1000 * summary["taut_center_distance_m"], color="r", ls="--", label="C of a taut chain")
    a.set_ylabel("C, mm")
    clearance.plot(theta, 1000 * columns["clearance_m"], label="clearance 2h")
    clearance.axhline(20.0, color="0.5", ls=":", label="paper's rig: 20 mm")
    clearance.set_ylabel("clearance, mm")
    sag.plot(theta, 1000 * columns["sag_m"], color="C2", label="mid-span sag h")
    sag.set_ylabel("sag, mm")
    c.plot(theta, 1000 * columns["force_line_arm_m"], label="line of action from pivot")
    c.set_ylabel("arm, mm")
    c2 = c.twinx()
    c2.plot(theta, columns["force_line_angle_deg"], color="C1", label="line angle above x")
    c2.set_ylabel("line angle, deg")
    c2.legend(fontsize=8, loc="upper center")
    d.plot(theta, columns["moment_about_pivot_Nm"], label="span forces on their lines")
    d.plot(theta, columns["axle_force_moment_about_pivot_Nm"], ls="--", label="force moved to the axle")
    d.set_ylabel("M_y about pivot, N·m")
    d.set_xlabel("swingarm angle θ, deg (about +y; positive raises the axle)")
    band = summary["over_taut_angles_deg"]
    tightest = summary["max_center_distance_angle_deg"]
    for ax in axes:
        if band is not None:
            label = "over-taut (too short to reach)" if ax is a else None
            ax.axvspan(max(band[0], theta[0]), min(band[1], theta[-1]), color="r", alpha=0.12, zorder=0, label=label)
        ax.axvline(tightest, color="r", lw=0.6)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower center" if ax is c else "upper left")
    # "Taut" only where the chain is: without an over-taut band the tightest
    # point still has chain to spare.
    marker = " taut point" if band is not None else " tightest point (still slack)"
    a.text(tightest, a.get_ylim()[0], marker, color="r", va="bottom", fontsize=8)
    a.set_title(title)
    fig.tight_layout()
    return fig
