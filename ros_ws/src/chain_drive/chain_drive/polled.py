"""Inputs a tick takes itself: a subscription no executor serves, from which
each tick takes at most its history depth.  A sample-and-hold input needs
only its newest samples, so under any input rate DDS drops the excess in its
keep-last history at no cost to the node, and no flood can queue callbacks
ahead of the timer."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any

from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

MAX_INPUT_SAMPLES_PER_TICK = 10
"""History depth of a polled input, and so the most samples of one input a
tick takes: a deeper history would only hold older samples of a
sample-and-hold input and let a flood cost more per tick."""

Handler = Callable[[Any, int], None]
"""Handles one sample (a message, or its bytes when raw) taken at a time, ns."""


class PolledInput:
    """An input topic's subscription and handler, with its count of samples
    taken for diagnostics.  Served inputs (taken by the executor as they
    come) are counted the same way."""

    __slots__ = ("handler", "msg_type", "raw", "received", "subscription", "take", "topic")

    def __init__(self, topic: str, subscription: Subscription, handler: Handler) -> None:
        self.topic = topic
        self.subscription = subscription
        self.take = subscription.handle.take_message
        self.msg_type = subscription.msg_type
        self.raw = subscription.raw
        self.handler = handler
        self.received = 0


def never_called(_msg: Any) -> None:
    """The callback of a polled subscription, which no executor serves."""


def with_depth(qos: QoSProfile | int, depth: int) -> QoSProfile:
    """The data QoS with a history of ``depth`` samples."""
    if isinstance(qos, int):
        return QoSProfile(depth=depth)
    return QoSProfile(history=qos.history, depth=depth, reliability=qos.reliability, durability=qos.durability)


def take_all(inputs: Iterable[PolledInput], depth: int, now_ns: int) -> None:
    """Take what arrived since the last tick, at most ``depth`` samples per
    input, and hand each to its input's handler."""
    for source in inputs:
        for _ in range(depth):
            taken = source.take(source.msg_type, source.raw)
            if taken is None:
                break
            source.received += 1
            source.handler(taken[0], now_ns)


class InputRates:
    """Samples taken per second on each input since the last report."""

    def __init__(self) -> None:
        self._start_s = time.monotonic()
        self._at_report: dict[PolledInput, int] = {}

    def values(self, inputs: Iterable[PolledInput]) -> list[tuple[str, str]]:
        """``input_rate_hz <topic>`` for each input, samples/s."""
        period = max(time.monotonic() - self._start_s, 1e-3)
        at = self._at_report
        return [(f"input_rate_hz {s.topic}", f"{(s.received - at.get(s, 0)) / period:.1f}") for s in inputs]

    def report_done(self, inputs: Iterable[PolledInput]) -> None:
        """A report went out: the counts from here on."""
        self._start_s = time.monotonic()
        self._at_report = {s: s.received for s in inputs}
