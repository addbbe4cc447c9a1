"""Message types' names as the graph and a bag spell them: standard library
only, so that a node and the bag tools share it without loading the other's
dependencies."""

from __future__ import annotations

from typing import Any


def type_name(msg_type: Any) -> str:
    """``std_msgs/msg/Float64`` for std_msgs.msg.Float64."""
    package, kind = msg_type.__module__.split(".")[:2]
    return f"{package}/{kind}/{msg_type.__name__}"
