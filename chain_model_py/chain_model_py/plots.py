"""PNG figures of the design maps (matplotlib, imported here only)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def efficiency_map_png(path: str, speeds: FloatArray, torques: FloatArray, eta: FloatArray, title: str) -> None:
    """Efficiency over speed x torque, as the paper's Fig. 8 (percent)."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    levels = np.linspace(np.floor(100 * eta.min()), np.ceil(100 * eta.max()), 21)
    cs = ax.contourf(speeds, torques, 100 * eta.T, levels=levels, cmap="viridis")
    ax.contour(speeds, torques, 100 * eta.T, levels=levels[::2], colors="k", linewidths=0.4)
    fig.colorbar(cs, ax=ax, label="efficiency, %")
    ax.set_xlabel("driving-sprocket speed, rad/s")
    ax.set_ylabel("driving-sprocket torque, N·m")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def teeth_png(
    path: str, driving: list[int], driven: list[int], by_n1: FloatArray, by_n2: FloatArray, labels: list[str]
) -> None:
    """Efficiency against the teeth counts, as the paper's Fig. 9."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
    for row, label in zip(by_n1, labels, strict=True):
        a.plot(driving, 100 * row, marker="o", label=label)
    for row, label in zip(by_n2, labels, strict=True):
        b.plot(driven, 100 * row, marker="o", label=label)
    a.set_xlabel("driving teeth N1")
    b.set_xlabel("driven teeth N2")
    a.set_ylabel("efficiency, %")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def slack_png(path: str, speeds: FloatArray, driving: list[int], slack: FloatArray, torque: float) -> None:
    """Slack-span tension against speed for several driving sprockets, as
    the paper's Fig. 16 and 19."""
    fig, ax = plt.subplots(figsize=(8, 5))
    for n1, row in zip(driving, slack, strict=True):
        ax.plot(speeds, row, label=f"N1 = {n1}")
    ax.set_xlabel("driving-sprocket speed, rad/s")
    ax.set_ylabel("slack-span tension, N")
    ax.set_title(f"slack-span tension at {torque:g} N·m (eq. 12)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
