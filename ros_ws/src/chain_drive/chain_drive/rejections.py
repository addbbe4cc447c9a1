"""Inputs refused, with the reason: counted per topic and since the last
report, the last one kept for diagnostics, and warned about at most once a
second."""

from __future__ import annotations

import time

from rclpy.impl.rcutils_logger import RcutilsLogger


class Rejections:
    """The refused samples of a node's inputs."""

    def __init__(self, logger: RcutilsLogger) -> None:
        self._logger = logger
        self.counts: dict[str, int] = {}
        self.since_report = 0
        self.last = ""
        """The last refusal, ``<topic>: <reason>``."""
        self._next_warning_s = 0.0

    def reject(self, topic: str, reason: str, holding: float | None = None) -> None:
        """Count a refused sample of ``topic``; ``holding`` is the value the
        input keeps, said in the warning."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.since_report += 1
        self.last = f"{topic}: {reason}"
        now = time.monotonic()
        # rclpy's own throttle inspects the caller on every call (~0.2 ms):
        # too slow for a flood of rejections, so the check comes first.
        if now >= self._next_warning_s:
            self._next_warning_s = now + 1.0
            held = "" if holding is None else f" (holding {holding:g})"
            self._logger.warning(f"rejected {self.last}{held}")

    def values(self) -> list[tuple[str, str]]:
        """The totals for diagnostics: all, per topic, and the last reason."""
        return [
            ("rejected_total", str(sum(self.counts.values()))),
            *((f"rejected {topic}", str(n)) for topic, n in sorted(self.counts.items())),
            ("last_rejection", self.last),
        ]

    def error(self) -> str:
        """The error a report gives for refusals since the last one ('' for none)."""
        return f"rejected {self.since_report} inputs: {self.last}" if self.since_report else ""

    def report_done(self) -> None:
        self.since_report = 0
