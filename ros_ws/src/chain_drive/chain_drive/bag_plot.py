"""``chain-bag plot``: every numeric topic of a bag against time, one panel
each, the expected outputs (``/expected/X``, scenarios.py) drawn over the
topic X they expect; the bag's parameter changes and scenario phases
marked.  Also the marks and the overlap-free layout the demo's ride plot
uses."""

from __future__ import annotations

import argparse
import sys

import matplotlib
import numpy as np
import numpy.typing as npt

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
from chain_model_py.cliargs import UsageError
from chain_model_py.outputs import output_file
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from rclpy.parameter import parameter_value_to_python

from .bag import Bag
from .bag_damage import Damage
from .bag_names import topic_names
from .compare import NUMERIC_TYPES, series
from .replay import PARAMETER_EVENT
from .scenarios import expected_base

Array = npt.NDArray[np.float64]
PHASE_TOPIC = "/scenario/phase"
PANEL_HEIGHT_IN = 1.7
MAX_PANELS = 60
"""More panels than this make a figure too tall to read (and, past a few
hundred, too large for the renderer): --topics chooses them."""


def parameter_changes(bag: Bag) -> list[tuple[float, str]]:
    """(time s, ``name=value, ...``) of each recorded parameter change."""
    if "/parameter_events" not in bag.topics:
        return []
    marks = []
    for t, event in bag.decoded("/parameter_events", {PARAMETER_EVENT}):
        try:
            text = ", ".join(f"{p.name}={parameter_value_to_python(p.value)}" for p in event.changed_parameters)
        except RuntimeError:  # rclpy's error for an unset value type
            continue
        if text:
            marks.append((t * 1e-9, text))
    return marks


def phases(bag: Bag) -> list[tuple[float, str]]:
    """(start s, name) of the scenario's phases, consecutive marks of one
    name (a gear change's steps) as one."""
    if PHASE_TOPIC not in bag.topics:
        return []
    out: list[tuple[float, str]] = []
    for t, msg in bag.decoded(PHASE_TOPIC, {"std_msgs/msg/String"}):
        name = str(msg.data).split(":")[0]
        if not out or out[-1][1] != name:
            out.append((t * 1e-9, name))
    return out


def mark_phases(ax: Axes, marks: list[tuple[float, str]], t0: float, end_s: float) -> None:
    """Phase names above ``ax`` at the middle of each phase, on a secondary
    axis of their own so that they never run into the data or a legend."""
    if not marks:
        return
    starts = [t - t0 for t, _ in marks]
    stops = [*starts[1:], end_s - t0]
    top = ax.secondary_xaxis("top")
    top.set_xticks([(a + b) / 2 for a, b in zip(starts, stops, strict=True)])
    top.set_xticklabels([name for _, name in marks], rotation=90, fontsize=7)
    top.tick_params(length=0)
    for start in starts[1:]:
        ax.axvline(start, color="grey", linewidth=0.5)


NAMED_CHANGES = 10
"""Parameter changes named in the legend; a bag of thousands (a flood of
/parameter_events) gets one entry for the rest."""


def mark_changes(axes: list[Axes], changes: list[tuple[float, str]], t0: float) -> None:
    """A dashed line in every panel at each parameter change, the first
    NAMED_CHANGES named in the first panel's legend."""
    for k, (t, text) in enumerate(changes):
        for i, ax in enumerate(axes):
            label = None
            if i == 0 and k < NAMED_CHANGES:
                label = f"{text} at {t - t0:.3g} s"
            elif i == 0 and k == NAMED_CHANGES:
                label = f"{len(changes) - NAMED_CHANGES} more parameter changes"
            ax.axvline(t - t0, color=f"C{3 + k % 7}", linestyle="--", linewidth=1.0, label=label)


def _finite(values: Array) -> Array:
    """Non-finite samples as gaps: an inf would wreck the axis limits."""
    return np.where(np.isfinite(values), values, np.nan)


def panels(bag: Bag, wanted: list[str] | None) -> dict[str, list[str]]:
    """Panel name (the topic) -> the bag's numeric topics drawn in it: the
    topic itself and its expectation, if the bag has them."""
    numeric = [t for t, info in bag.topics.items() if info.type_name in NUMERIC_TYPES and info.count]
    out: dict[str, list[str]] = {}
    for topic in numeric:
        out.setdefault(expected_base(topic) or topic, []).append(topic)
    if wanted is not None:
        named = [expected_base(w) or w for w in wanted]
        missing = [w for w in named if w not in out]
        if missing:
            have = ", ".join(bag.recorded_name(t) for t in out) or "none"
            raise UsageError(f"chain-bag plot: {bag.path} has no numeric topic {', '.join(missing)} (it has: {have})")
        out = {w: out[w] for w in dict.fromkeys(named)}
    for lines in out.values():
        lines.sort(key=lambda t: expected_base(t) is not None)  # the topic first, its expectation over it
    return out


def bag_figure(bag: Bag, wanted: list[str] | None = None) -> Figure:
    """The figure of ``bag``'s numeric topics (UsageError if it has none)."""
    chosen = panels(bag, wanted)
    if not chosen:
        raise UsageError(f"chain-bag plot: {bag.path} has no numeric messages to plot")
    if len(chosen) > MAX_PANELS:
        raise UsageError(
            f"chain-bag plot: {bag.path} has {len(chosen)} numeric topics, over the {MAX_PANELS} one figure holds;"
            " choose some with --topics"
        )
    t0 = bag.start_ns * 1e-9
    fig, grid = plt.subplots(
        len(chosen),
        1,
        figsize=(11, 1.2 + PANEL_HEIGHT_IN * len(chosen)),
        sharex=True,
        layout="constrained",
        squeeze=False,
    )
    axes = [row[0] for row in grid]
    for ax, (base, lines) in zip(axes, chosen.items(), strict=True):
        for topic in lines:
            t, v = series(bag, topic)
            t, v = t - t0, _finite(v)
            expected = expected_base(topic) is not None
            ax.step(
                t,
                v,
                where="post",
                linewidth=1.0 if expected else 1.6,
                linestyle="--" if expected else "-",
                color="black" if expected else "C0",
                label="expected" if expected else "recorded",
            )
        ax.set_ylabel(bag.recorded_name(base).lstrip("/"), fontsize=8, rotation=0, ha="right", va="center")
        ax.grid(True, alpha=0.3)
    mark_changes(axes, parameter_changes(bag), t0)
    mark_phases(axes[0], phases(bag), t0, bag.end_ns * 1e-9)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    axes[-1].set_xlabel(f"time since {t0:.3f} s, s")
    fig.suptitle(f"{bag.path}: {len(bag.messages)} messages, {bag.duration_s:.3f} s", fontsize=10)
    return fig


def cmd_plot(args: argparse.Namespace, damage: Damage) -> int:
    bag = damage.read(args.bag, topic_names(args))
    fig = bag_figure(bag, args.topics)
    damage.report()
    target = args.output or f"{bag.path.rsplit('/', 1)[-1].removesuffix('.mcap')}.png"
    try:
        with output_file(target) as partial:
            fig.savefig(partial, dpi=100, format="png")
    finally:
        plt.close(fig)
    print(f"wrote {target}", file=sys.stderr)
    return 0
