"""A publisher that sends as fast as it can, for the flood tests and the
benchmark: ``python -m test.flood KIND SECONDS`` on the domain of
ROS_DOMAIN_ID.  Prints the number of messages it sent."""

from __future__ import annotations

import math
import sys
import time

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

KINDS = ("speed", "torque", "nan", "joint", "huge_joint")
HUGE_JOINTS = 200_000
DEPTH = 10  # the publishers' history: what DDS may hold in flight per writer


TOPICS = {
    "speed": "engine/speed",
    "torque": "engine/torque",
    "nan": "engine/speed",
    "joint": "engine/joint_state",
    "huge_joint": "engine/joint_state",
}


def flood_message(kind: str) -> Float64 | JointState:
    """The one message a flood of KIND sends over and over."""
    if kind in ("joint", "huge_joint"):
        n = HUGE_JOINTS if kind == "huge_joint" else 1
        return JointState(
            name=[f"j{i}" for i in range(n)], velocity=[300.0] * n, effort=[math.nan if n > 1 else 100.0] * n
        )
    return Float64(data={"speed": 300.0, "torque": 100.0, "nan": math.nan}[kind])


def main() -> int:
    kind, seconds = sys.argv[1], float(sys.argv[2])
    if kind not in KINDS:
        print(f"flood: kind must be one of {KINDS}", file=sys.stderr)
        return 2
    rclpy.init()
    node = Node(f"flood_{kind}")
    msg = flood_message(kind)
    pub = node.create_publisher(type(msg), TOPICS[kind], DEPTH)
    # Wait for the node under test, so that the flood is not sent to nobody.
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    sent = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(msg)
        sent += 1
    print(sent, flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
