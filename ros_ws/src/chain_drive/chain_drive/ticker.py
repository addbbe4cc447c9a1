"""When a simulation node steps (the rules are chain_model_py.steps'): a
timer at rate_hz on the node's clock, made anew when use_sim_time changes; paced by a partner's
stamps (:meth:`Ticker.follow`); or in lockstep, once per new /clock time
through a :class:`LockstepGate`."""

from __future__ import annotations

from collections.abc import Callable

from chain_model_py.messages import brief
from chain_model_py.steps import LATE_STEP_PERIODS, OWN_TIMER_LATE_PERIODS, SimulationTime, Step, substeps
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMsg

from .cdr import stamp_of
from .runtime import shutting_down
from .timing import CLOCK_QOS, LockstepGate, StampedInput

TickHandler = Callable[[Step, int, int | None], None]
"""A tick: the step, the tick's time (ns: the node's clock, or the /clock
tick in lockstep) and, in lockstep, the tick before (None at a first one),
at which the awaited inputs are read."""


class Ticker:
    """The clock a simulation node steps on, and its ``time``: the stamp of
    the node's outputs.  ``before_tick()`` False holds an own-clock tick
    until :meth:`poke` (a partner's answer came) or the next tick, which
    then steps on what came and counts a ``stale_partner_ticks``."""

    def __init__(
        self,
        node: Node,
        *,
        rate_hz: float,
        time: SimulationTime,
        lockstep: bool,
        paced: bool,
        tick: TickHandler,
        resend: Callable[[], None],
        reject: Callable[[str, str], None],
        await_first: bool = False,
        before_tick: Callable[[], bool] | None = None,
    ) -> None:
        self._node = node
        self.rate_hz = rate_hz
        self.time = time
        self.lockstep = lockstep
        self.paced = paced and not lockstep
        self.following = False
        """Paced, from the first partner's stamp on: its stamps set the steps, the timer waits."""
        self._tick = tick
        self._reject = reject
        self._before_tick = before_tick
        self._due = False
        self._late_periods: float | None = None
        self.stale_partner_ticks = 0
        self.bad_clocks = 0
        self.gate: LockstepGate | None = None
        self.clock_subscriptions: tuple[Subscription, ...] = ()
        self._timer: Timer | None = None
        if lockstep:
            self.gate = LockstepGate(time, (), self._lockstep_tick, resend, await_first=await_first)
            clock = node.create_subscription(ClockMsg, "/clock", self._on_clock, CLOCK_QOS, raw=True)
            self.clock_subscriptions = (clock,)
            if not node.get_parameter("use_sim_time").value:
                node.get_logger().warning("lockstep without use_sim_time: the node's own clock stays wall time")
        else:
            self._timer = node.create_timer(1.0 / rate_hz, self._on_timer)

    @property
    def mode(self) -> str:
        if self.lockstep:
            return "lockstep"
        return "paced" if self.following else "own timer"

    def await_input(self, stamped: StampedInput) -> None:
        """In lockstep, a tick also waits for ``stamped``'s sample of the tick before."""
        if self.gate is not None and stamped not in self.gate.awaited:
            self.gate.awaited = (*self.gate.awaited, stamped)

    @property
    def waiting_for(self) -> list[str]:
        """The awaited inputs the pending lockstep tick still waits for."""
        return self.gate.waiting_for if self.gate is not None else []

    def substeps_s(self, dt_s: float) -> list[float]:
        """The equal sub-steps (s) that integrate a step of ``dt_s`` s: of at
        most one period for a late step of the own timer or of a partner's
        stamps (steps.substeps); none for no step."""
        n = substeps(dt_s, self.rate_hz, self._late_periods)
        return [dt_s / n] * n if n else []

    def restart_timer(self) -> None:
        """A new tick timer for the clock's new time source (use_sim_time
        changed): one made before a runtime switch to sim time can keep the
        old schedule in the events executor.  The switch is not a jump of
        the simulated time: nothing is stepped across it."""
        if self._timer is None:
            return
        self._node.destroy_timer(self._timer)
        self.time.restart()
        self._timer = self._node.create_timer(1.0 / self.rate_hz, self._on_timer)

    def _on_timer(self) -> None:
        # Paced, a stalled partner is waited for: stepping on without it would
        # drift from the time it keeps, the graph's one clock.
        if self.following or self._node.get_clock().now().nanoseconds == 0:
            return  # before the first /clock with sim time there is no time to step in
        if self._before_tick is not None:
            if self._due:
                self.stale_partner_ticks += 1
            elif not self._before_tick():
                self._due = True
                return
        self._own_tick()

    def _own_tick(self) -> None:
        self._due = False
        now_ns = self._node.get_clock().now().nanoseconds
        self._late_periods = OWN_TIMER_LATE_PERIODS
        self._run(self.time.advance(now_ns), now_ns, None)

    def poke(self) -> None:
        """An awaited input came: a tick that waits for it may go."""
        if self.gate is not None:
            self.gate.poke()
        elif self._due and self._before_tick is not None and self._before_tick():
            self._own_tick()

    def follow(self, t_ns: int) -> None:
        """Paced: a step to the partner's stamp ``t_ns``; a gap of missed
        stamps in sub-steps of at most one period, as on the own timer."""
        if not self.paced:
            return
        if not self.following:
            self.following = True
            self.time.restart()  # the first stamp: from here on the partner's time, not a jump
        self._late_periods = LATE_STEP_PERIODS
        self._run(self.time.follow(t_ns), self._node.get_clock().now().nanoseconds, None)

    def _on_clock(self, data: bytes) -> None:
        assert self.gate is not None
        try:
            t_ns = stamp_of(data, ClockMsg)
        except RuntimeError as exc:  # bytes that are not a Clock
            self.bad_clocks += 1
            self._reject("/clock", f"undecodable message: {brief(str(exc))}")
            return
        self.gate.on_clock(t_ns)

    def _lockstep_tick(self, t_ns: int, step: Step, previous_ns: int | None) -> None:
        self._late_periods = None
        self._run(step, t_ns, previous_ns)

    def _run(self, step: Step, t_ns: int, previous_ns: int | None) -> None:
        try:
            self._tick(step, t_ns, previous_ns)
        except RuntimeError:  # rclpy's errors from taking or publishing after a signal shut the context down
            if not shutting_down(self._node.context):
                raise

    def values(self, now_ns: int) -> list[tuple[str, str]]:
        """The clock's values for diagnostics."""
        kv = [("clock", self.mode), ("lockstep", str(self.lockstep).lower()), *self.time.diagnostic_values(now_ns)]
        gate = self.gate
        if gate is not None:
            kv += [
                ("lockstep_waiting_for", ", ".join(gate.waiting_for)),
                ("lockstep_resends", str(gate.resends)),
                ("lockstep_skipped_ticks", str(gate.skipped)),
                ("undecodable_clocks", str(self.bad_clocks)),
            ]
        return kv
