"""Publishers of the wrong message type on a node's inputs, for every node of
the workspace: DDS never matches a subscription to a publisher of another
type, so without this a std_msgs/Float32 on engine/speed shows only as
"waiting for engine speed"."""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rclpy.node import Node
from rclpy.subscription import Subscription

from .msg_types import type_name


def short_type(name: str) -> str:
    """``std_msgs/Float64`` for ``std_msgs/msg/Float64``, as users write it."""
    return name.replace("/msg/", "/", 1)


class InputTypeWatch:
    """Checks, when asked (the 1 Hz diagnostics), the publishers on each of
    ``subscriptions()``' topics (resolved names) for types other than the
    subscription's; warns once per topic and type."""

    def __init__(self, node: Node, subscriptions: Callable[[], Iterable[Subscription]]) -> None:
        self._node = node
        self._subscriptions = subscriptions
        self._warned: set[tuple[str, str]] = set()
        self.mismatches: list[tuple[str, str, str]] = []
        """(topic, publisher's type, expected type) found by the last check, short type names."""

    def check(self) -> list[tuple[str, str, str]]:
        """The mismatches now (and in ``mismatches``), each logged the first time it is seen."""
        found = []
        for sub in self._subscriptions():
            topic = sub.topic_name
            expected = type_name(sub.msg_type)
            for info in self._node.get_publishers_info_by_topic(topic):
                if info.topic_type != expected:
                    mismatch = (topic, short_type(info.topic_type), short_type(expected))
                    if mismatch not in found:
                        found.append(mismatch)
        for mismatch in found:
            if mismatch[:2] not in self._warned:
                self._warned.add(mismatch[:2])
                self._node.get_logger().warning(describe(mismatch))
        self.mismatches = found
        return found

    def diagnostic_values(self) -> list[tuple[str, str]]:
        """One value per topic with a publisher of the wrong type: its types."""
        return [(f"wrong_type_publisher {topic}", got) for topic, got, _ in self.mismatches]

    def message(self) -> str:
        """The mismatches in one line; empty when there are none."""
        return "; ".join(describe(m) for m in self.mismatches)


def describe(mismatch: tuple[str, str, str]) -> str:
    topic, got, expected = mismatch
    return f"{topic} has a {got} publisher; expected {expected}"
