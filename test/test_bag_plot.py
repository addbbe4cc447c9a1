"""Plots: ``chain-bag plot`` on every shipped bag and on damaged copies (a
PNG or one line, never a traceback), and the demo's ride plot, whose
expected outputs are drawn over the node's, whose sprocket switch is
marked, and whose texts never overlap."""

from __future__ import annotations

import io
import itertools
import subprocess
from collections.abc import Iterator
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from chain_drive.bag import BagWriter, read_bag
from chain_drive.bag_plot import bag_figure
from chain_drive.demo import ride_figure
from chain_drive.scenarios import EXPECTED_PREFIX, OUTPUT_TOPICS, RIDE_CYCLE, parameter_event
from matplotlib.axis import Axis
from matplotlib.figure import Figure
from matplotlib.text import Text
from mcap.reader import make_reader
from std_msgs.msg import Float64

from .conftest import ROOT
from .ros_graph import executable

BAGS = sorted((ROOT / "bags").glob("*.mcap"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def chain_bag(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [executable("chain_drive", "chain-bag"), *args], capture_output=True, text=True, timeout=120, check=False
    )


def drawn_texts(fig: Figure) -> list[tuple[str, tuple[float, float, float, float]]]:
    """Every text the figure draws, with its box in pixels: tick labels
    outside their axis's view (which matplotlib does not draw) left out."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    undrawn: set[int] = set()
    for axis in fig.findobj(Axis):
        low, high = sorted(axis.get_view_interval())
        for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
            if not low - 1e-9 * abs(high - low) <= tick.get_loc() <= high + 1e-9 * abs(high - low):
                undrawn.update({id(tick.label1), id(tick.label2)})
    out = []
    for text in fig.findobj(Text):
        if id(text) in undrawn or not text.get_visible() or not text.get_text().strip():
            continue
        if text.axes is not None and not text.axes.get_visible():
            continue
        box = text.get_window_extent(renderer)
        out.append((text.get_text(), (box.x0, box.y0, box.x1, box.y1)))
    return out


def overlaps(fig: Figure) -> list[tuple[str, str]]:
    """Pairs of drawn texts whose boxes share more than half a pixel each way."""
    found = []
    for (a, p), (b, q) in itertools.combinations(drawn_texts(fig), 2):
        width = min(p[2], q[2]) - max(p[0], q[0])
        height = min(p[3], q[3]) - max(p[1], q[1])
        if width > 0.5 and height > 0.5:
            found.append((a, b))
    return found


def recording_of(ride: Path, target: Path) -> Path:
    """The node's recording of a lockstep ride, which equals the ride bag's
    expected outputs sample for sample (test_lockstep checks that): those
    written under the node's own topic names."""
    bag = read_bag(ride)
    with BagWriter(target) as out:
        for topic in OUTPUT_TOPICS:
            for t, msg in bag.decoded(EXPECTED_PREFIX.rstrip("/") + topic):
                out.write(topic, Float64(data=msg.data), t)
    return target


@pytest.fixture(scope="module")
def ride_plot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Figure]:
    ride_path = ROOT / "bags" / "ride_cycle.mcap"
    ride = read_bag(ride_path)
    actual = read_bag(recording_of(ride_path, tmp_path_factory.mktemp("ride") / "rec.mcap"))
    fig = ride_figure(ride, actual)
    yield fig
    plt.close(fig)


def test_ride_plot_texts_do_not_overlap(ride_plot: Figure) -> None:
    texts = [t for t, _ in drawn_texts(ride_plot)]
    # The check sees the figure's texts: the phases, the legends, the ticks.
    assert {"idle", "standstill", "wheel torque, expected", "time, s"} <= set(texts)
    assert overlaps(ride_plot) == []


def test_ride_plot_overlays_the_expected_outputs_and_marks_the_switch(ride_plot: Figure) -> None:
    switch_s = RIDE_CYCLE.changes[0][0]
    # Each output of the node has its expectation over it; the inputs have none.
    for ax, outputs in zip(
        ride_plot.axes[:4],
        (["wheel speed"], ["wheel torque"], ["efficiency", "tension efficiency"], ["tight span", "slack span"]),
        strict=True,
    ):
        labels = [str(line.get_label()) for line in ax.get_lines()]
        assert [label.removesuffix(", expected") for label in labels if label.endswith(", expected")] == outputs
        # A vertical line at the switch, in every panel.
        assert any(
            np.allclose(x, switch_s) for line in ax.get_lines() if len(set(x := np.asarray(line.get_xdata()))) == 1
        )
    legend = ride_plot.axes[0].get_legend()
    assert legend is not None
    texts = [t.get_text() for t in legend.get_texts()]
    assert any("sprocket_set=15-36" in text for text in texts)


@pytest.mark.parametrize("bag", BAGS, ids=[b.stem for b in BAGS])
def test_plot_draws_every_shipped_bag(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.png"
    result = chain_bag("plot", str(bag), "-o", str(out))
    assert result.returncode == 0, result.stderr
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert result.stderr == f"wrote {out}\n"
    fig = bag_figure(read_bag(bag))
    try:
        assert overlaps(fig) == []
        # One panel per topic, the expected outputs drawn over their topic's panel.
        names = {t.removeprefix(EXPECTED_PREFIX.rstrip("/")) for t in read_bag(bag).topics if t != "/scenario/phase"}
        names -= {"/parameter_events", "/scenario/phase"}
        assert len(fig.axes) == len(names)
    finally:
        plt.close(fig)


def test_plot_of_chosen_topics(tmp_path: Path) -> None:
    ride = str(ROOT / "bags" / "ride_cycle.mcap")
    fig = bag_figure(read_bag(ride), ["/wheel/torque", "/engine/speed"])
    try:
        assert [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()] == ["wheel/torque", "engine/speed"]
    finally:
        plt.close(fig)
    missing = chain_bag("plot", ride, "--topics", "/wheel/nothing", "-o", str(tmp_path / "x.png"))
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "/wheel/nothing" in missing.stderr
    assert not (tmp_path / "x.png").exists()


def _many_chunks(source: Path, target: Path) -> Path:
    """``source`` written again in 64 KiB chunks, so that damage to one
    leaves the others."""
    bag = read_bag(source)
    with BagWriter(target, chunk_bytes=65536) as out:
        for m in bag.messages:
            out.write(m.topic, m.decode(), m.log_time_ns)
    return target


def _truncated(data: bytes) -> bytes:
    return data[: len(data) * 3 // 5]


def _flipped(data: bytes) -> bytes:
    """A byte flipped in the middle of the second chunk (or the only one)."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    chunks = summary.chunk_indexes
    chunk = chunks[min(1, len(chunks) - 1)]
    i = chunk.chunk_start_offset + chunk.chunk_length // 2
    return data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1 :]


@pytest.mark.parametrize(
    ("damage", "status"),
    [(_truncated, 3), (_flipped, 3), (lambda d: d[:8], 2), (lambda d: b"", 2), (lambda d: b"not a bag" * 100, 2)],
    ids=["truncated", "flipped", "magic-only", "empty", "not-mcap"],
)
def test_plot_of_a_damaged_bag_is_a_png_or_one_line(damage, status: int, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    copy = _many_chunks(ROOT / "bags" / "ride_cycle.mcap", tmp_path / "damaged.mcap")
    copy.write_bytes(damage(copy.read_bytes()))
    out = tmp_path / "out.png"
    result = chain_bag("plot", str(copy), "-o", str(out))
    assert "Traceback" not in result.stderr
    assert result.returncode == status, result.stderr
    if status == 3:
        assert out.read_bytes().startswith(PNG_MAGIC)
        assert result.stderr.splitlines()[-1] == f"wrote {out}"
    else:
        # What was wrong in one line, after the damage's warning if there was any.
        *warnings, error = result.stderr.splitlines()
        assert len(warnings) <= 1 and all(w.startswith("chain-bag: warning: ") for w in warnings)
        assert error.startswith("chain-bag") and not out.exists()


def test_plot_of_a_bag_whose_only_chunk_is_damaged_says_so(tmp_path: Path) -> None:
    copy = tmp_path / "damaged.mcap"
    copy.write_bytes(_flipped((ROOT / "bags" / "torque_sweep.mcap").read_bytes()))
    result = chain_bag("plot", str(copy), "-o", str(tmp_path / "out.png"))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    warning, error = result.stderr.splitlines()
    assert "damaged chunks" in warning and error.endswith("has no numeric messages to plot")


def test_the_overlap_check_sees_an_overlap() -> None:
    fig, ax = plt.subplots(layout="constrained")
    try:
        ax.text(0.5, 0.5, "first label")
        ax.text(0.52, 0.5, "second label")
        assert overlaps(fig) == [("first label", "second label")]
    finally:
        plt.close(fig)


def test_a_bag_of_hundreds_of_topics_is_refused_in_one_line(tmp_path: Path) -> None:
    """400 numeric topics would be a figure of 680 inches, past what the
    renderer draws: one line naming --topics instead, and no file."""
    path = tmp_path / "wide.mcap"
    with BagWriter(path) as bag:
        for k in range(400):
            bag.add_topic(f"/t{k}", "std_msgs/msg/Float64")
            bag.write(f"/t{k}", Float64(data=float(k)), 1_000_000_000 + k)
    out = tmp_path / "wide.png"
    result = chain_bag("plot", str(path), "-o", str(out))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == (
        f"chain-bag plot: {path} has 400 numeric topics, over the 60 one figure holds; choose some with --topics"
    )
    assert not out.exists()
    picked = chain_bag("plot", str(path), "--topics", "/t7", "/t9", "-o", str(out))
    assert picked.returncode == 0 and out.read_bytes().startswith(PNG_MAGIC)


def test_a_flood_of_parameter_changes_names_ten_and_counts_the_rest(tmp_path: Path) -> None:
    path = tmp_path / "flood.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/wheel/torque", "std_msgs/msg/Float64")
        bag.add_topic("/parameter_events", "rcl_interfaces/msg/ParameterEvent")
        for k in range(300):
            t_ns = 1_000_000_000 + k * 1_000_000
            bag.write("/wheel/torque", Float64(data=float(k)), t_ns)
            bag.write("/parameter_events", parameter_event({"input_timeout": 0.5 + k * 1e-3}, t_ns), t_ns)
    fig = bag_figure(read_bag(path))
    try:
        _, labels = fig.axes[0].get_legend_handles_labels()
        changes = [label for label in labels if label.startswith("input_timeout=")]
        assert len(changes) == 10 and changes[0] == "input_timeout=0.5 at 0 s"
        assert "290 more parameter changes" in labels
    finally:
        plt.close(fig)
