"""A lockstep participant that does nothing but answer: on each /clock it
publishes a WrenchStamped stamped with the tick.  ``python -m
test.bench.echo TOPIC`` on the domain of ROS_DOMAIN_ID; the floor of a
lockstep tick's cost, transport and executor, for make bench."""

from __future__ import annotations

import sys

from chain_drive.cdr import stamp_of
from chain_drive.runtime import run_node
from chain_drive.timing import CLOCK_QOS, lockstep_qos, set_stamp
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock


class Echo(Node):
    def __init__(self, topic: str) -> None:
        super().__init__(f"echo_{topic.strip('/').replace('/', '_')}")
        # As a participant's answers are: the conductor reads them transient local.
        self.pub = self.create_publisher(WrenchStamped, topic, lockstep_qos())
        self.msg = WrenchStamped()
        self.create_subscription(Clock, "/clock", self.on_clock, CLOCK_QOS, raw=True)

    def on_clock(self, data: bytes) -> None:
        set_stamp(self.msg.header.stamp, stamp_of(data, Clock))
        self.pub.publish(self.msg)


def main() -> int:
    topic = sys.argv[1]
    return run_node("echo", lambda: Echo(topic), [sys.argv[0]])


if __name__ == "__main__":
    sys.exit(main())
