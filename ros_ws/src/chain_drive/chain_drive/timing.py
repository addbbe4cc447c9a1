"""One clock for every node of the workspace: when a node steps, by how
much, and what it does not integrate.

Three ways to run (docs/time.md):

- **own clock** (a timer at ``rate_hz`` on the node's clock, wall or sim
  time): the step is the clock's elapsed time, at most
  ``LATE_STEP_PERIODS`` periods for a dynamic model (the rest is lost
  time, counted), nothing across a jump (back, or forward by more than
  ``max_step``);
- **paced** (realtime, engine_sim and vehicle_sim behind chain_drive_node):
  a step per stamped chain output, as long as the stamps say, never the
  receive-time gap, so that every model of the graph integrates the same
  time;
- **lockstep** (``lockstep: true``): a step per new ``/clock`` time, once
  the awaited stamped inputs of the tick before have arrived
  (:class:`LockstepGate`); a conductor (:mod:`chain_drive.conductor`)
  publishes the next clock only when every participant has answered.

Steps are counted in integer nanoseconds and turned into seconds by one
division, so that two nodes that follow the same stamps step by the same
double, bit for bit.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Sequence
from typing import Any

from chain_model_py.specs import ParamSpec
from chain_model_py.steps import (
    NS_PER_S,
    SimulationTime,
    Step,
)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOCKSTEP_HISTORY = 1000
"""Outputs in lockstep keep this many ticks for a late-matched recorder
(transient local): a reader whose match the writer learns of a moment
after the reader does still receives every tick."""

TIMING_SPECS: dict[str, ParamSpec] = {
    s.name: s
    for s in (
        ParamSpec(
            "rate_hz",
            "float",
            1000.0,
            "Rate of the step timer on the node's clock (not used in lockstep, where /clock sets the ticks).",
            "Hz",
            1.0,
            10000.0,
            read_only=True,
        ),
        ParamSpec(
            "max_step",
            "float",
            1.0,
            "Longest step of the clock that is integrated; a longer one (a sim-time jump forward, a suspended "
            "process) or one back is a jump: nothing is stepped across it, it is counted and reported in "
            "diagnostics. At least two tick periods (2 / rate_hz).",
            "s",
            0.001,
            3600.0,
        ),
        ParamSpec(
            "lockstep",
            "bool",
            False,
            "Step once per new /clock time (set use_sim_time too), on the inputs published for that tick and on "
            "the partners' stamped outputs of the tick before; publish the outputs stamped with the tick, the "
            "answer a conductor awaits last, reliable and transient local. For a conductor such as chain-bag "
            "play --lockstep or motorcycle-demo.",
            read_only=True,
        ),
    )
}


def lockstep_qos(depth: int = LOCKSTEP_HISTORY) -> QoSProfile:
    """The outputs' QoS in lockstep: reliable, and transient local so that
    a recorder matched late still receives the first ticks."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(depth, LOCKSTEP_HISTORY),
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


CLOCK_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
"""A participant's own /clock subscription: reliable, so that no tick is
missed (rclpy's own one is best effort with a depth of 1)."""
CONDUCTOR_CLOCK_DEPTH = 100_000
"""The conductor's /clock writer keeps this many ticks for a reader that
lags (a recorder behind a fast graph), which a shallow keep-last history
would drop for it."""


def awaited_qos(depth: int) -> QoSProfile:
    """An awaited input's subscription in lockstep: reliable, and transient
    local, so that a partner's first answers reach a reader its writer
    matched a moment late."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces/Time as integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def set_stamp(stamp: Any, t_ns: int) -> None:
    """Write ``t_ns`` into a builtin_interfaces/Time."""
    stamp.sec, stamp.nanosec = divmod(t_ns, NS_PER_S)


class StampedInput:
    """The stamped samples of one awaited input, in stamp order: which value
    held at a tick, and whether the tick's sample has come.  Its topics
    (engine/twist and engine/joint_state, say) may interleave."""

    __slots__ = ("_held", "_newest_ns", "_samples", "name")

    def __init__(self, name: str, initial: Any = None) -> None:
        self.name = name
        self._samples: list[tuple[int, Any]] = []
        self._newest_ns: int | None = None
        self._held = initial

    def offer(self, t_ns: int, value: Any) -> None:
        """A sample stamped ``t_ns``; ``value`` None for one that was
        rejected: it still answers for its tick, with the value held before."""
        samples = self._samples
        if samples and t_ns < samples[-1][0]:
            samples.insert(bisect.bisect_right([t for t, _ in samples], t_ns), (t_ns, value))
        else:
            samples.append((t_ns, value))
        if len(samples) > LOCKSTEP_HISTORY:
            # A partner answers once a tick: this many ahead of the ticks is
            # a flood of stamps from the future, which must not grow without bound.
            del samples[0]
        if self._newest_ns is None or t_ns > self._newest_ns:
            self._newest_ns = t_ns

    def reached(self, t_ns: int) -> bool:
        """Whether a sample stamped ``t_ns`` or later has come."""
        return self._newest_ns is not None and self._newest_ns >= t_ns

    def value_at(self, t_ns: int) -> Any:
        """The value held at ``t_ns``: the newest accepted sample stamped at
        or before it (older ones are dropped), else the value held before."""
        samples = self._samples
        taken = 0
        for t, value in samples:
            if t > t_ns:
                break
            taken += 1
            if value is not None:
                self._held = value
        del samples[:taken]
        return self._held

    def restart(self, t_ns: int) -> None:
        """A new timeline from ``t_ns`` (the clock went back): only the
        samples of its first tick are kept, which may have come first."""
        self._samples = [s for s in self._samples if s[0] == t_ns]
        self._newest_ns = t_ns if self._samples else None


class LockstepGate:
    """When a lockstep participant steps: once per new /clock time, and,
    after the first tick (or from it, with ``await_first``), only once every
    awaited input has its sample of the tick before.

    ``step(t_ns, step, previous_ns)`` steps the model to the tick and
    publishes its outputs stamped ``t_ns``; ``previous_ns`` is the tick
    before (None at a first tick), at which the awaited values are to be
    read.  ``resend()`` publishes the awaited output again: a conductor
    repeats a clock whose answer it did not get."""

    def __init__(
        self,
        time: SimulationTime,
        awaited: Sequence[StampedInput],
        step: Callable[[int, Step, int | None], None],
        resend: Callable[[], None],
        await_first: bool = False,
    ) -> None:
        self.time = time
        self.awaited = tuple(awaited)
        self._step = step
        self._resend = resend
        self._await_first = await_first
        self._target: int | None = None
        self.resends = 0
        self.skipped = 0
        """Ticks that came before this participant had stepped the last one:
        a conductor that does not await it."""

    @property
    def waiting_for(self) -> list[str]:
        """The awaited inputs the pending tick still waits for."""
        target, last = self._target, self.time.last_ns
        if target is None or target == last:
            return []
        at = target if last is None else last
        return [a.name for a in self.awaited if not a.reached(at)]

    def on_clock(self, t_ns: int) -> None:
        last = self.time.last_ns
        if last is not None and t_ns == last:
            self.resends += 1
            self._resend()
            return
        if last is not None and t_ns < last:
            # A new timeline (a bag played again): its first tick waits for nothing old.
            for a in self.awaited:
                a.restart(t_ns)
        elif self._target is not None and self._target != last and t_ns > self._target:
            self.skipped += 1  # the pending tick is stepped over: integrated with this one
        self._target = t_ns
        self.poke()

    def poke(self) -> None:
        """Step if the pending tick can go (an awaited input arrived)."""
        target = self._target
        last = self.time.last_ns
        if target is None or target == last:
            return
        previous: int | None = None
        if last is None or target < last:
            if self._await_first:
                previous = target
        else:
            previous = last
        if previous is not None and not all(a.reached(previous) for a in self.awaited):
            return
        step = self.time.follow(target)
        self._step(target, step, previous)
