"""Fixed-layout reads of the stamped messages a lockstep tick takes: the
header stamp, and one component of a WrenchStamped's or TwistStamped's two
vectors, straight from their CDR bytes.

Decoding a stamped message into Python objects with rclpy.serialization
costs 35-50 us, more than the chain's whole step; a lockstep tick takes
several.  These layouts are fixed by the message definitions: after the
4-byte encapsulation, a std_msgs/Header (or rosgraph_msgs/Clock) begins with
the stamp (int32 sec, uint32 nanosec); the header's frame_id string (uint32
length with its NUL, then the bytes) is followed, aligned to 8 bytes from
the start of the payload, by the six float64 of the two Vector3.  Anything
that is not little-endian CDR, or too short, goes to rclpy.serialization
(the tests check both paths agree on every message type read here).
"""

from __future__ import annotations

import struct
from typing import Any

from chain_model_py.steps import NS_PER_S
from rclpy.serialization import deserialize_message

CDR_LE = b"\x00\x01"
"""The encapsulation of little-endian plain CDR, what Fast DDS writes."""
_STAMP = struct.Struct("<iI")
_LENGTH = struct.Struct("<I")
_DOUBLE = struct.Struct("<d")
COMPONENTS = {"x": 0, "y": 1, "z": 2}
AXES = tuple(COMPONENTS)
"""The axes a vector input or output can be read or written on (the axis parameters' choices)."""


def stamp_of(data: bytes, msg_type: type) -> int:
    """The stamp (ns) of ``data``, a serialised ``msg_type`` whose first
    field is a builtin_interfaces/Time or a std_msgs/Header."""
    if len(data) >= 12 and data[:2] == CDR_LE:
        sec, nanosec = _STAMP.unpack_from(data, 4)
        return int(sec) * NS_PER_S + int(nanosec)
    msg = deserialize_message(data, msg_type)
    stamp = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def vector_component(data: bytes, msg_type: type, vector: int, axis: str) -> float:
    """Component ``axis`` of vector ``vector`` (0: force or linear, 1:
    torque or angular) of a serialised WrenchStamped or TwistStamped."""
    index = 3 * vector + COMPONENTS[axis]
    if len(data) >= 16 and data[:2] == CDR_LE:
        length = _LENGTH.unpack_from(data, 12)[0]
        start = 16 + length  # the payload's end of frame_id, counted with the encapsulation
        start = 4 + ((start - 4 + 7) & ~7)
        offset = start + 8 * index
        if offset + 8 <= len(data):
            return float(_DOUBLE.unpack_from(data, offset)[0])
    msg: Any = deserialize_message(data, msg_type)
    body = msg.wrench if hasattr(msg, "wrench") else msg.twist
    first, second = (body.force, body.torque) if hasattr(body, "force") else (body.linear, body.angular)
    return float(getattr(first if vector == 0 else second, axis))
