"""Diagnostics for every node of the workspace: one status a second on
/diagnostics, named ``<node>: <task>``, whose level and message follow one
order of precedence (:func:`verdict`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from .runtime import shutting_down
from .timing import set_stamp

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.STALE)


@dataclass
class Findings:
    """What one part of a node reports: its values, and what is wrong
    (errors, warnings), what it still waits for (``waiting``: each an
    input not yet come, said as "waiting for A and B") and, when its inputs
    are stale, what it does about them (``stale``)."""

    kv: list[tuple[str, str]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    waiting: list[str] = field(default_factory=list)
    stale: str = ""

    def __add__(self, other: Findings) -> Findings:
        return Findings(
            [*self.kv, *other.kv],
            [*self.errors, *other.errors],
            [*self.warnings, *other.warnings],
            [*self.waiting, *other.waiting],
            "; ".join(s for s in (self.stale, other.stale) if s),
        )


def verdict(
    findings: Findings, wrong_types: str, lockstep_waits: Sequence[str], jumps: Sequence[str]
) -> tuple[bytes, str]:
    """The level and message of a report: errors, then publishers of the
    wrong type (most likely why an input is awaited, so said first), inputs
    not yet come, a lockstep tick's partners, clock jumps, stale inputs
    (and what is done about them), then warnings."""
    waiting = "waiting for " + " and ".join(findings.waiting) if findings.waiting else ""
    if findings.errors:
        return ERROR, "; ".join(findings.errors)
    if wrong_types:
        return WARN, "; ".join([wrong_types] + ([waiting] if waiting else []))
    if waiting:
        return STALE, waiting
    if lockstep_waits:
        return STALE, "lockstep: waiting for " + " and ".join(lockstep_waits)
    if jumps:
        return WARN, f"clock jumped {jumps[-1]}: not integrated ({len(jumps)} jump(s) in the last report)"
    if findings.stale:
        return WARN, findings.stale
    if findings.warnings:
        return WARN, "; ".join(findings.warnings)
    return OK, "running"


class DiagnosticsPublisher:
    """Publishes ``report(now_ns)``'s status on /diagnostics once a second of
    the steady clock (so that the reports go on while sim time stands still);
    a publish that fails as a signal shuts the node down is no error."""

    def __init__(self, node: Node, task: str, report: Callable[[int], DiagnosticStatus]) -> None:
        self._node = node
        self.name = f"{node.get_name()}: {task}"
        self._report = report
        self._publisher = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._timer = node.create_timer(1.0, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def status(
        self, level: bytes, message: str, kv: Sequence[tuple[str, str]], hardware_id: str = ""
    ) -> DiagnosticStatus:
        """A status of this node's task."""
        return DiagnosticStatus(
            level=level,
            name=self.name,
            message=message,
            hardware_id=hardware_id or self._node.get_name(),
            values=[KeyValue(key=k, value=v) for k, v in kv],
        )

    def publish(self) -> None:
        now_ns = self._node.get_clock().now().nanoseconds
        try:
            arr = DiagnosticArray()
            set_stamp(arr.header.stamp, now_ns)
            arr.status = [self._report(now_ns)]
            self._publisher.publish(arr)
        except RuntimeError:  # rclpy's errors for a graph query or publish after a signal shut the context down
            if not shutting_down(self._node.context):
                raise
