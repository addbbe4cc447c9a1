"""Compare the numeric topics of two bags, allowing for timing, or sample
for sample.

Each expected topic (``/expected/X`` compares with ``/X``) is a step
function: a sample holds until the next.  An actual sample at time t
matches when it is within ``atol + rtol |e|`` of some expected value held
during [t - window, t + window]; the window absorbs delivery and tick
jitter and a tick's lag behind its input.  An actual topic must also cover
``min_coverage`` of the expected topic's time span.

``exact`` (a lockstep recording) asks more: every expected sample has an
actual one at the same nanosecond, within ``atol + rtol |e|``; actual
samples at other times (a graph that ticks faster than the expectation is
written) are not compared.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .bag import Bag, BagError
from .bag_columns import NUMBER_LAYOUTS
from .scenarios import expected_base

# For recordings made on sim time: the recorder stamps on receipt, and
# rclpy takes /clock best effort with a depth of 1, so on a loaded host the
# clock runs ahead of a backlog of data and stamps it late.
RECORDED_WINDOW_S = 0.2

NUMERIC_TYPES = frozenset(NUMBER_LAYOUTS)
"""The single-number std_msgs types: the numeric topics."""


@dataclass
class TopicReport:
    topic: str
    compared: int
    mismatches: int
    worst_error: float
    worst_time_s: float
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.mismatches == 0 and not self.note


def series(bag: Bag, topic: str) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Times (s) and values of a numeric topic; messages that do not decode
    are left out with a warning on the bag."""
    info = bag.topics.get(topic)
    if info is None:
        raise BagError(f"{bag.path}: no topic {topic}")
    decoded = bag.decoded(topic, NUMERIC_TYPES)
    times = np.array([t for t, _ in decoded], dtype=np.float64) * 1e-9
    values = np.array([float(m.data) for _, m in decoded], dtype=np.float64)
    return times, values


def compare_topic(
    e_t: npt.NDArray[np.float64],
    e_v: npt.NDArray[np.float64],
    a_t: npt.NDArray[np.float64],
    a_v: npt.NDArray[np.float64],
    topic: str,
    atol: float,
    rtol: float,
    window_s: float,
    min_coverage: float,
) -> TopicReport:
    if len(e_t) == 0:
        return TopicReport(topic, 0, 0, 0.0, 0.0, "no expected samples")
    inside = (a_t >= e_t[0] - window_s) & (a_t <= e_t[-1] + window_s)
    a_t, a_v = a_t[inside], a_v[inside]
    span = e_t[-1] - e_t[0]
    covered = (a_t[-1] - a_t[0]) / span if len(a_t) > 1 and span > 0 else (1.0 if len(a_t) else 0.0)
    if len(a_t) == 0:
        return TopicReport(topic, 0, 0, 0.0, 0.0, "no actual samples in the expected time span")
    lo = np.clip(np.searchsorted(e_t, a_t - window_s, side="right") - 1, 0, len(e_t) - 1)
    hi = np.clip(np.searchsorted(e_t, a_t + window_s, side="right") - 1, 0, len(e_t) - 1)
    best = np.full(len(a_t), np.inf)
    for k in range(int((hi - lo).max()) + 1):
        idx = np.minimum(lo + k, hi)
        e = e_v[idx]
        err = np.abs(a_v - e) - (atol + rtol * np.abs(e))
        best = np.minimum(best, err)
    # Not "best > 0": a NaN sample compares false with everything, and is a mismatch.
    bad = ~(best <= 0)
    worst = int(np.argmax(best))
    note = "" if covered >= min_coverage else f"actual covers {100 * covered:.0f} % of the expected span"
    return TopicReport(topic, len(a_t), int(bad.sum()), float(max(best[worst], 0.0)), float(a_t[worst]), note)


def compare_exact(expected: Bag, e_topic: str, actual: Bag, a_topic: str, atol: float, rtol: float) -> TopicReport:
    """Sample for sample: each expected sample against the actual one logged
    at the same nanosecond."""
    held = {t: float(m.data) for t, m in actual.decoded(a_topic, NUMERIC_TYPES)}
    compared = bad = missing = 0
    worst, worst_t = 0.0, 0.0
    for t, msg in expected.decoded(e_topic, NUMERIC_TYPES):
        e = float(msg.data)
        a = held.get(t)
        if a is None:
            missing += 1
            continue
        compared += 1
        excess = abs(a - e) - (atol + rtol * abs(e))
        if not excess <= 0.0:  # a NaN is a mismatch too
            bad += 1
            if not excess <= worst:
                worst, worst_t = excess, t * 1e-9
    note = f"{missing} expected samples have no actual one at their time" if missing else ""
    if compared == 0 and not missing:
        note = "no expected samples"
    return TopicReport(a_topic, compared, bad, worst, worst_t, note)


def compare_bags(
    expected: Bag,
    actual: Bag,
    atol: float = 1e-6,
    rtol: float = 1e-6,
    window_s: float = 0.05,
    min_coverage: float = 0.9,
    time_offset_s: float | None = None,
    exact: bool = False,
) -> list[TopicReport]:
    """Per-topic reports for every numeric expected topic.  ``time_offset_s``
    None: 0 when the bags overlap in time, else the difference of starts
    (``exact`` compares at the same times: no offset, no window)."""
    pairs = []
    for topic, info in expected.topics.items():
        if info.type_name not in NUMERIC_TYPES:
            continue
        target = expected_base(topic)
        if target is not None or topic in actual.topics:
            pairs.append((topic, target or topic))
    if time_offset_s is None:
        overlap = actual.start_ns <= expected.end_ns and expected.start_ns <= actual.end_ns
        time_offset_s = 0.0 if overlap else (actual.start_ns - expected.start_ns) * 1e-9
    reports = []
    for topic, target in pairs:
        e_t, e_v = series(expected, topic)
        if target not in actual.topics:
            reports.append(TopicReport(target, 0, 0, 0.0, 0.0, "missing from the actual bag"))
            continue
        kind = actual.topics[target].type_name
        if kind not in NUMERIC_TYPES:
            reports.append(TopicReport(target, 0, 0, 0.0, 0.0, f"{kind or 'untyped'} in the actual bag, not a number"))
            continue
        if exact:
            reports.append(compare_exact(expected, topic, actual, target, atol, rtol))
            continue
        a_t, a_v = series(actual, target)
        reports.append(compare_topic(e_t, e_v, a_t - time_offset_s, a_v, target, atol, rtol, window_s, min_coverage))
    return reports
