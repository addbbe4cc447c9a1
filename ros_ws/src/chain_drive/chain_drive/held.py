"""A sample-and-hold input: the last accepted sample, when it came, the check
every sample passes, and how many were held."""

from __future__ import annotations

import math
from collections.abc import Callable

Check = Callable[[float], str | None]
"""Why a sample cannot be taken (None: it can)."""


class HeldInput:
    """The latest accepted sample of an input, when it arrived (node clock,
    ns) and the header stamp it carried (0 for an unstamped one)."""

    __slots__ = ("check", "header_ns", "received", "source", "stamp_ns", "topic", "value")

    def __init__(self, topic: str, initial: float, check: Check) -> None:
        self.topic = topic
        self.value = initial
        self.check = check
        self.stamp_ns = 0
        self.header_ns = 0
        self.received = 0
        """Samples held so far (0: none has come, the initial value holds)."""
        self.source = ""
        """The topic of the sample held ('' before the first): an input may
        be answered on two topics."""

    def hold(self, value: float, stamp_ns: int = 0, header_ns: int = 0) -> None:
        self.value = value
        self.stamp_ns = stamp_ns
        self.header_ns = header_ns
        self.received += 1


def finite(value: float) -> str | None:
    """The least check: a number that is not finite cannot be held."""
    return None if math.isfinite(value) else f"{value} is not finite"


def within(low: Callable[[], float], high: Callable[[], float], unit: str) -> Check:
    """A check that rejects non-finite values and values outside [low(), high()]."""

    def check(value: float) -> str | None:
        not_finite = finite(value)
        if not_finite is not None:
            return not_finite
        lo, hi = low(), high()
        if not lo <= value <= hi:
            return f"{value:g} {unit} is outside [{lo:g}, {hi:g}]"
        return None

    return check
