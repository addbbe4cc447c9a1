"""Inputs read from their serialized bytes: the one JointState reader (a
joint's index, found by name, with a bound on the message's size) and the
stamped vectors' fixed-layout reads (chain_drive.cdr).  Each answers a value
or the reason the message cannot be taken."""

from __future__ import annotations

from chain_model_py.messages import brief
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from .cdr import stamp_of, vector_component

MAX_JOINT_STATE_BYTES = 16 * 1024
"""Largest JointState (or stamped vector) message decoded, bytes (some 300
joints with 20-character names); a larger one is rejected from its size
alone, so that a tick's decoding stays under a millisecond at any input
rate."""


def _too_large(data: bytes) -> str | None:
    if len(data) > MAX_JOINT_STATE_BYTES:
        return f"message of {len(data)} bytes is over the limit of {MAX_JOINT_STATE_BYTES}"
    return None


def read_joint(data: bytes, name: str) -> tuple[JointState, int] | str:
    """The JointState in ``data`` and the index of joint ``name`` (the first
    joint if empty), or why it cannot be read."""
    too_large = _too_large(data)
    if too_large is not None:
        return too_large
    try:
        msg = deserialize_message(data, JointState)
    except RuntimeError as exc:  # rclpy's RMWError: bytes that are not a JointState
        return f"undecodable message: {brief(str(exc))}"
    if not name:
        return msg, 0
    if name not in msg.name:
        return f"no joint {brief(name)} in the message"
    return msg, list(msg.name).index(name)


def read_vector(data: bytes, msg_type: type, vector: int, axis: str) -> tuple[int, float] | str:
    """(stamp ns, component ``axis`` of vector ``vector``) of a raw
    TwistStamped or WrenchStamped, or why it cannot be read."""
    too_large = _too_large(data)
    if too_large is not None:
        return too_large
    try:
        return stamp_of(data, msg_type), vector_component(data, msg_type, vector, axis)
    except RuntimeError as exc:  # rclpy's RMWError: bytes that are not the type
        return f"undecodable message: {brief(str(exc))}"


def read_stamp(data: bytes, msg_type: type) -> int | None:
    """The header stamp of a raw stamped message, ns, or None when even that
    cannot be read."""
    try:
        return stamp_of(data, msg_type)
    except RuntimeError:
        return None


def missing_fields(fields: tuple[str, ...]) -> str:
    """The reason for a JointState that has none of ``fields`` for its joint."""
    if len(fields) == 1:
        return f"message has no {fields[0]} for the joint"
    return f"message has neither {' nor '.join(fields)} for the joint"
