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
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

from chain_model_py.specs import ParameterError, ParamSpec
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LATE_STEP_PERIODS = 1.5
"""A late tick of a dynamic model on its own clock integrates at most this
many periods: 1.5 ms at 1 kHz, a margin of 1.35 on the reference graph's
tightest explicit step limit (2.02 ms, the engine's slipping clutch; see
``chain-model dynamics`` for the chain's)."""
OWN_TIMER_LATE_PERIODS = 1.0
"""A model that sub-steps a late tick of its own timer does so in steps of at
most this many periods."""
NS_PER_S = 1_000_000_000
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


def max_step_error(max_step_s: float, rate_hz: float) -> str | None:
    """Why ``max_step_s`` cannot run at ``rate_hz``: under two periods every
    tick would be a jump and nothing would ever be stepped."""
    least = 2.0 / rate_hz
    if max_step_s < least:
        return f"{max_step_s:g} s is under two tick periods (2 / rate_hz = {least:g} s): every step would be dropped"
    return None


def check_timing(values: dict[str, Any]) -> None:
    """Raise ParameterError for timing values that cannot run together."""
    error = max_step_error(float(values["max_step"]), float(values["rate_hz"]))
    if error is not None:
        raise ParameterError("max_step", error)


def late_limit_s(dynamic: bool, lockstep: bool, rate_hz: float) -> float | None:
    """The longest step a late tick integrates on a node's own clock, s: a
    dynamic element integrates at most LATE_STEP_PERIODS periods (the rest is
    lost time); a static one integrates any step, and in lockstep the clock
    sets every step (None: no limit)."""
    if dynamic and not lockstep:
        return LATE_STEP_PERIODS / rate_hz
    return None


def substeps(dt_s: float, rate_hz: float, late_periods: float | None) -> int:
    """How many equal sub-steps integrate a step of ``dt_s`` (s): one, unless
    it is over ``late_periods`` periods, then steps of at most one period."""
    if late_periods is not None and dt_s > late_periods / rate_hz:
        return math.ceil(dt_s * rate_hz - 1e-6)
    return 1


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


class Step(NamedTuple):
    """What one tick integrates."""

    dt_s: float
    """The step, s (0 at the first tick and across a jump)."""
    lost_s: float
    """Elapsed time not integrated at this tick (a late tick's excess), s."""
    jump: str
    """'' or what jumped ('back by 0.5 s', 'forward by 3 s')."""


class SimulationTime:
    """The time a node has integrated and what it has not: the one home of
    the step-length rules.

    ``time_ns`` is the simulation's time, the stamp of the node's outputs:
    the clock's time while nothing is lost, behind it by the lost time
    otherwise (re-joined at a jump)."""

    def __init__(self, max_step_s: float, late_limit_s: float | None = None) -> None:
        self.max_step_s = max_step_s
        self.late_limit_ns = None if late_limit_s is None else round(late_limit_s * NS_PER_S)
        self.reset()

    def reset(self) -> None:
        self.last_ns: int | None = None
        """The clock (or stamp) at the last tick."""
        self.time_ns = 0
        self.ticks = 0
        self.lost_s = 0.0
        self.late_ticks = 0
        self.jumps_back = 0
        self.jumps_forward = 0
        self.jumps_since_report: list[str] = []

    def configure(self, max_step_s: float, late_limit_s: float | None) -> None:
        """New limits between ticks (a parameter change)."""
        self.max_step_s = max_step_s
        self.late_limit_ns = None if late_limit_s is None else round(late_limit_s * NS_PER_S)

    def restart(self) -> None:
        """The next tick is a first one (a new time source): nothing is
        stepped across the switch, and it is not counted as a jump."""
        self.last_ns = None

    def advance(self, now_ns: int) -> Step:
        """A tick of the node's own clock at ``now_ns``."""
        last = self.last_ns
        self.last_ns = now_ns
        self.ticks += 1
        if last is None:
            self.time_ns = now_ns
            return Step(0.0, 0.0, "")
        gap = now_ns - last
        jump = self._jump(gap)
        if jump:
            self.time_ns = now_ns
            return Step(0.0, 0.0, jump)
        limit = self.late_limit_ns
        if limit is not None and gap > limit:
            self.late_ticks += 1
            lost = (gap - limit) / NS_PER_S
            self.lost_s += lost
            self.time_ns += limit
            return Step(limit / NS_PER_S, lost, "")
        self.time_ns += gap
        return Step(gap / NS_PER_S, 0.0, "")

    def follow(self, t_ns: int) -> Step:
        """A tick at a time someone else set (a partner's stamp, a /clock
        tick): stepped as long as it says, nothing lost, jumps as on the
        own clock."""
        last = self.last_ns
        self.last_ns = t_ns
        self.time_ns = t_ns
        self.ticks += 1
        if last is None:
            return Step(0.0, 0.0, "")
        gap = t_ns - last
        jump = self._jump(gap)
        return Step(0.0, 0.0, jump) if jump else Step(gap / NS_PER_S, 0.0, "")

    def _jump(self, gap_ns: int) -> str:
        if gap_ns < 0:
            self.jumps_back += 1
            jump = f"back by {-gap_ns / NS_PER_S:.3g} s"
        elif gap_ns > self.max_step_s * NS_PER_S:
            self.jumps_forward += 1
            jump = f"forward by {gap_ns / NS_PER_S:.3g} s"
        else:
            return ""
        self.jumps_since_report.append(jump)
        return jump

    def behind_s(self, clock_ns: int) -> float:
        """How far the simulation's time is behind ``clock_ns``, s."""
        return (clock_ns - self.time_ns) / NS_PER_S if self.last_ns is not None else 0.0

    def diagnostic_values(self, clock_ns: int) -> list[tuple[str, str]]:
        return [
            ("sim_time_s", f"{self.time_ns / NS_PER_S:.9g}"),
            ("lost_s", f"{self.lost_s:.6g}"),
            ("late_ticks", str(self.late_ticks)),
            ("behind_clock_s", f"{self.behind_s(clock_ns):.6g}"),
            ("clock_jumps_back", str(self.jumps_back)),
            ("clock_jumps_forward", str(self.jumps_forward)),
        ]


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
