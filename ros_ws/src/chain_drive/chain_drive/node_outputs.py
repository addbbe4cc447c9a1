"""A simulation node's outputs: its publishers, which of them have
subscribers, and the awaited ones (answers) a lockstep conductor or a
partner waits for, kept to be sent again for a repeated tick."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from .runtime import shutting_down
from .timing import set_stamp


class NodeOutputs:
    """The outputs of ``node``, published with ``qos`` (reliable, transient
    local in lockstep) and stamped ``stamp_ns()``, the simulation's time
    (ns).  ``keep_bytes``: a refused tick may leave its values
    in an awaited output's message (the node fills its messages before
    :meth:`publish_finite` judges them), so an answer is kept as the bytes
    sent; otherwise as the message, which the node fills only to answer
    with it (serialising it apart costs about a tenth of a lockstep
    tick)."""

    def __init__(self, node: Node, qos: QoSProfile | int, stamp_ns: Callable[[], int], *, keep_bytes: bool) -> None:
        self._node = node
        self.qos = qos
        self._stamp_ns = stamp_ns
        self._keep_bytes = keep_bytes
        self._outputs: list[Publisher] = []
        self._answers: dict[Publisher, tuple[Any, int] | None] = {}
        """Each awaited output and its last message (or its bytes) and stamp, to answer a repeated tick."""
        self._active: frozenset[Publisher] = frozenset()
        self.nonfinite = 0
        """States not published for a value that is not finite."""
        self.nonfinite_since_report = 0
        # A write to a topic nobody reads costs about as much as a step: a new
        # subscriber is served within a tenth of a second.
        self._timer = node.create_timer(0.1, self.refresh_active, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, msg_type: type, topic: str, *, answer: bool = False) -> Publisher:
        """A publisher of the model's state.  ``answer``: an awaited output
        (:meth:`answer`)."""
        publisher = self._node.create_publisher(msg_type, topic, self.qos)
        self._outputs.append(publisher)
        if answer:
            self._answers[publisher] = None
        return publisher

    def add_float(self, topic: str) -> tuple[Publisher, Float64]:
        """A std_msgs/Float64 output and its message, filled in place."""
        return self.add(Float64, topic), Float64()

    def remove(self, publisher: Publisher) -> None:
        """Stop publishing ``publisher``'s topic (an output that goes with a parameter)."""
        self._outputs.remove(publisher)
        self._answers.pop(publisher, None)
        self._active = self._active - {publisher}
        self._node.destroy_publisher(publisher)

    @property
    def active(self) -> frozenset[Publisher]:
        """The outputs with subscribers (refreshed at 10 Hz and each lockstep tick)."""
        return self._active

    @property
    def awaited_topics(self) -> list[str]:
        """The awaited outputs' topics, as the graph names them."""
        return [p.topic_name for p in self._answers]

    def refresh_active(self) -> None:
        """Which outputs have subscribers, asked of the graph now."""
        try:
            self._active = frozenset(p for p in self._outputs if p.get_subscription_count() > 0)
        except RuntimeError:  # a graph query after a signal shut the context down
            if not shutting_down(self._node.context):
                raise

    def answer(self, publisher: Publisher, msg: Any, stamp_ns: int) -> None:
        """Publish an awaited output's ``msg`` stamped ``stamp_ns`` (ns, to
        its header), whether or not anyone subscribes: a conductor or
        partner waits for it.  It is kept to be sent again for a repeated
        tick (see the class)."""
        set_stamp(msg.header.stamp, stamp_ns)
        kept = serialize_message(msg) if self._keep_bytes else msg
        self._answers[publisher] = (kept, stamp_ns)
        publisher.publish(kept)

    def answered_ns(self, publisher: Publisher) -> int | None:
        """The stamp (ns) of ``publisher``'s last answer (None before the first)."""
        last = self._answers.get(publisher)
        return None if last is None else last[1]

    def resend(self) -> None:
        """The conductor repeated a tick already stepped: the answers last
        published, again."""
        try:
            for publisher, last in self._answers.items():
                if last is not None:
                    publisher.publish(last[0])
        except RuntimeError:
            if not shutting_down(self._node.context):
                raise

    def publish_finite(self, pairs: Sequence[tuple[Publisher, Any, float]]) -> bool:
        """Publish (publisher, message, value) in order, only if every value
        is finite: to the topics with subscribers, and always the awaited
        outputs, stamped with the simulation's time.  Whether they were
        published."""
        if not self._keep_bytes:
            # A refusal here would leave its values in a kept answer's message.
            raise TypeError("publish_finite needs answers kept as bytes (CHECKS_OUTPUTS)")
        if not all(math.isfinite(v) for _, _, v in pairs):
            self.nonfinite += 1
            self.nonfinite_since_report += 1
            return False
        active, answers, stamp_ns = self._active, self._answers, self._stamp_ns()
        for publisher, msg, _ in pairs:
            if publisher in answers:
                self.answer(publisher, msg, stamp_ns)
            elif publisher in active:
                publisher.publish(msg)
        return True
