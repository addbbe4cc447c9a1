"""The conductor of a lockstep graph: it owns ``/clock``.

For each tick it publishes the tick's inputs, then the clock, and waits
until every participant has published its awaited output stamped with the
tick's time; only then does the next tick start.  Participants
(:class:`chain_drive.timing.LockstepGate`) step once per new clock time on
the others' outputs of the tick before, so the graph over DDS computes
what the same models compute in one process, at any speed and host load.

A clock whose answers do not come is published again every
``RESEND_S`` (a participant that already stepped to it publishes its
awaited output again); after ``answer_timeout_s`` the conductor gives up
with :class:`LockstepError`, naming who did not answer.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence

from chain_model_py.steps import NS_PER_S
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from .cdr import stamp_of
from .timing import CONDUCTOR_CLOCK_DEPTH, awaited_qos, set_stamp

RESEND_S = 0.5
"""A clock unanswered this long is published again."""

CHAIN_DRIVE_AWAITED = "/wheel/wrench"
"""chain_drive_node's awaited output (both modes)."""
GRAPH_AWAITED = ("/wheel/wrench", "/engine/twist", "/hub/twist")
"""The closed-loop graph's: chain_drive_node, engine_sim, vehicle_sim."""


class LockstepError(Exception):
    """A participant never appeared or did not answer a tick.  One line."""


class Conductor:
    """Publishes /clock on ``node`` and waits for the ``awaited`` stamped
    topics (full names), spinning the node's executor with ``spin_once``
    (seconds) in the caller's thread."""

    def __init__(
        self,
        node: Node,
        spin_once: Callable[[float], None],
        awaited: Sequence[str],
        answer_timeout_s: float = 10.0,
    ) -> None:
        self.node = node
        self.spin_once = spin_once
        self.awaited = tuple(dict.fromkeys(awaited))
        self.answer_timeout_s = answer_timeout_s
        deep = QoSProfile(depth=CONDUCTOR_CLOCK_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.clock_pub = node.create_publisher(Clock, "/clock", deep)
        self.latest: dict[str, int] = {}
        self.ticks = 0
        self.resends = 0
        self._subscribed: set[str] = set()
        self._clock = Clock()

    def _on_answer(self, topic: str, msg_type: type) -> Callable[[bytes], None]:
        def on_message(data: bytes) -> None:
            try:
                t = stamp_of(data, msg_type)
            except RuntimeError:  # bytes that are not the type: no answer
                return
            if t > self.latest.get(topic, -1):
                self.latest[topic] = t

        return on_message

    def missing_participants(self) -> list[str]:
        """Subscribe to the awaited topics that have a publisher now; the
        ones without one yet.  Raises LockstepError for a topic whose type
        carries no stamp."""
        # Here, not at the top: the bag module loads mcap, and launch files import GRAPH_AWAITED from this one.
        from .bag import message_class

        types = dict(self.node.get_topic_names_and_types())
        missing = []
        for topic in self.awaited:
            if topic in self._subscribed:
                continue
            if topic not in types or self.node.count_publishers(topic) == 0:
                missing.append(topic)
                continue
            type_name = types[topic][0]
            cls = message_class(type_name)
            if cls is None or "header" not in getattr(cls, "get_fields_and_field_types", dict)():
                raise LockstepError(f"{topic} is {type_name}, which carries no header stamp to await")
            self.node.create_subscription(cls, topic, self._on_answer(topic, cls), awaited_qos(100), raw=True)
            self._subscribed.add(topic)
        return missing

    def wait_for_participants(self, timeout_s: float) -> None:
        """Until every awaited topic has a publisher and this node its
        subscription matched, or LockstepError after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while missing := self.missing_participants():
            if time.monotonic() >= deadline:
                raise LockstepError(f"no publisher of {', '.join(missing)} after {timeout_s:g} s")
            self.spin_once(0.05)

    def _publish_clock(self, t_ns: int) -> None:
        set_stamp(self._clock.clock, t_ns)
        self.clock_pub.publish(self._clock)

    def tick(self, t_ns: int) -> None:
        """Publish the clock at ``t_ns`` (the tick's inputs are already
        out) and wait for every awaited answer stamped ``t_ns`` or later."""
        self._publish_clock(t_ns)
        now = time.monotonic()
        deadline = now + self.answer_timeout_s
        resend_at = now + RESEND_S
        latest, awaited = self.latest, self.awaited
        while any(latest.get(topic, -1) < t_ns for topic in awaited):
            now = time.monotonic()
            if now >= deadline:
                late = [topic for topic in awaited if latest.get(topic, -1) < t_ns]
                raise LockstepError(
                    f"no answer on {', '.join(late)} for the tick at {t_ns / NS_PER_S:.9g} s within "
                    f"{self.answer_timeout_s:g} s"
                )
            if now >= resend_at:
                self.resends += 1
                late = [topic for topic in awaited if latest.get(topic, -1) < t_ns]
                self.node.get_logger().warning(
                    f"tick at {t_ns / NS_PER_S:.9g} s: no answer on {', '.join(late)} after "
                    f"{now + self.answer_timeout_s - deadline:.2g} s; the clock again"
                )
                self._publish_clock(t_ns)
                resend_at = now + RESEND_S
            self.spin_once(min(deadline, resend_at) - now)
        self.ticks += 1


class LockstepTicks:
    """The ticks of a lockstep run, ns: ``instants`` (sorted, unique: the
    times of the played messages) or, with ``tick_hz``, an even grid from
    ``start_ns`` to ``end_ns``, made as they are taken (a fine grid over a
    long bag would not fit in memory as a list)."""

    def __init__(self, instants: Sequence[int], start_ns: int, end_ns: int, tick_hz: float | None) -> None:
        self._instants = instants
        self._start_ns = start_ns
        self._period = None if tick_hz is None else NS_PER_S / tick_hz
        self._count = len(instants) if self._period is None else int((end_ns - start_ns) / self._period + 1e-9) + 1

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[int]:
        if self._period is None:
            return iter(self._instants)
        return (self._start_ns + round(k * self._period) for k in range(self._count))
