"""``chain-topic``: publish to or echo one of the node's ``std_msgs/Float64``
topics, as ``ros2 topic pub`` and ``ros2 topic echo`` would on a machine
without the ``ros2`` CLI.

    chain-topic pub engine/speed 900 [--rate HZ] [--once]
    chain-topic echo wheel/torque [--once] [--count N]
    ... --ros-args -r __ns:=/bike

Names resolve as the node's do (relative to the namespace, remapped).  A
topic that the graph knows with another type, and a value that is not a
number, are refused in one line (exit 2).  Ctrl-C and SIGTERM end it with
status 0 (chain_drive.entry): the loops stop, the node is destroyed.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import rclpy
import yaml
from chain_model_py.cliargs import OneLineParser, UsageError, bounded_float, exit_status, positive_count
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Float64

from .signals import stop_on_signal

TYPE_NAME = "std_msgs/msg/Float64"
DISCOVERY_S = 2.0
"""How long echo waits for a publisher to take its QoS from, and pub --once
for a subscriber before it says it waits: discovery's usual time."""
ACK_S = 10.0
"""How long pub --once waits for its subscribers to acknowledge the message
(a reliable reader that has not yet matched the writer from its own side
takes it when it does)."""
CHECK_S = 0.2
"""How often the graph is asked for the topic's types."""
MAX_RATE_HZ = 10_000.0


class TopicError(Exception):
    """The topic cannot be used: one line, exit 2."""


def float_value(text: str) -> float:
    """An argparse type: a number, or ``{data: NUMBER}`` as ros2 topic pub takes it."""
    try:
        return float(text)
    except ValueError:
        pass
    try:
        loaded = yaml.safe_load(text)
    except yaml.YAMLError:
        loaded = None
    if isinstance(loaded, dict) and set(loaded) == {"data"}:
        loaded = loaded["data"]
    if isinstance(loaded, (int, float)) and not isinstance(loaded, bool):
        return float(loaded)
    raise argparse.ArgumentTypeError(f"{text!r} is not a number (or {{data: NUMBER}}) for {TYPE_NAME}")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="chain-topic",
        description=f"Publish to or echo a {TYPE_NAME} topic (ros2 topic pub / echo). "
        "ROS arguments go after --ros-args (-r __ns:=/bike).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    pub = sub.add_parser("pub", help="publish a value, at --rate HZ until Ctrl-C, or --once")
    pub.add_argument("topic", help="e.g. engine/speed (relative to the namespace)")
    pub.add_argument("value", type=float_value, help="a number, or {data: NUMBER}")
    # ros2 topic pub's 1 Hz would let the node's inputs go stale (input_timeout 0.5 s).
    pub.add_argument(
        "--rate",
        type=bounded_float(0.0, MAX_RATE_HZ, low_open=True),
        default=10.0,
        metavar="HZ",
        help="publishing rate (default 10 Hz)",
    )
    pub.add_argument(
        "--once",
        action="store_true",
        help="wait for a subscriber, publish once, wait until it is acknowledged (exit 1 after 10 s without)",
    )
    echo = sub.add_parser("echo", help="print each message as 'data: VALUE' and '---', until Ctrl-C or --count")
    echo.add_argument("topic", help="e.g. wheel/torque (relative to the namespace)")
    echo.add_argument("--once", action="store_true", help="exit after the first message (--count 1)")
    echo.add_argument("--count", type=positive_count, metavar="N", help="exit after N messages")
    return parser


class TopicTool:
    """The node of one chain-topic run, and the graph checks it makes."""

    def __init__(self, topic: str) -> None:
        self.node = Node(f"chain_topic_{os.getpid()}", start_parameter_services=False)
        try:
            self.name = self.node.resolve_topic_name(topic)
        except Exception as exc:  # rclpy's InvalidTopicNameException, several lines
            raise TopicError(f"{topic!r} is not a topic name ({str(exc).splitlines()[0]})") from None
        self._checked = 0.0

    def check_types(self, force: bool = False) -> None:
        """TopicError if a publisher or subscriber of the topic (but this
        node) has another type; asked at most every CHECK_S."""
        now = time.monotonic()
        if not force and now - self._checked < CHECK_S:
            return
        self._checked = now
        me = self.node.get_name()
        endpoints = [
            *self.node.get_publishers_info_by_topic(self.name),
            *self.node.get_subscriptions_info_by_topic(self.name),
        ]
        others = sorted({e.topic_type for e in endpoints if e.node_name != me and e.topic_type != TYPE_NAME})
        if others:
            raise TopicError(f"{self.name} is {' and '.join(others)} in the graph; chain-topic speaks {TYPE_NAME} only")

    def publishers(self) -> list[Any]:
        return [p for p in self.node.get_publishers_info_by_topic(self.name) if p.topic_type == TYPE_NAME]


def _pub(tool: TopicTool, args: argparse.Namespace, stop: threading.Event) -> int:
    publisher = tool.node.create_publisher(Float64, tool.name, 10)
    msg = Float64(data=args.value)
    tool.check_types(force=True)
    if args.once:
        said = False
        started = time.monotonic()
        while publisher.get_subscription_count() == 0:
            tool.check_types()
            if not said and time.monotonic() - started > DISCOVERY_S:
                print(f"chain-topic: waiting for a subscriber on {tool.name}", file=sys.stderr)
                said = True
            if stop.wait(0.02):
                return 0
        publisher.publish(msg)
        if not publisher.wait_for_all_acked(Duration(seconds=ACK_S)):
            print(f"chain-topic: no acknowledgement from {tool.name}'s subscribers in {ACK_S:g} s", file=sys.stderr)
            return 1
        return 0
    period = 1.0 / args.rate
    due = time.monotonic()
    while not stop.is_set():
        tool.check_types()
        publisher.publish(msg)
        due += period
        # A late wake-up is not made up for with a burst.
        due = max(due, time.monotonic())
        stop.wait(max(due - time.monotonic(), 0.0))
    return 0


def _echo(tool: TopicTool, args: argparse.Namespace, stop: threading.Event) -> int:
    count = 1 if args.once else args.count
    deadline = time.monotonic() + DISCOVERY_S
    while not (offers := tool.publishers()) and time.monotonic() < deadline:
        tool.check_types()
        if stop.wait(0.02):
            return 0
    tool.check_types(force=True)
    # As ros2 topic echo: reliable and transient local if every publisher is;
    # best effort with no publisher yet, which matches a node started later
    # on either reliability.
    reliable = bool(offers) and all(o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    qos = QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
    received: list[float] = []

    def take(msg: Float64) -> None:
        received.append(msg.data)

    tool.node.create_subscription(Float64, tool.name, take, qos)
    printed = 0
    while (count is None or printed < count) and not stop.is_set():
        rclpy.spin_once(tool.node, timeout_sec=0.05)
        tool.check_types()
        while received and (count is None or printed < count):
            print(f"data: {received.pop(0)!r}\n---", flush=True)
            printed += 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    full = ["chain-topic", *(sys.argv[1:] if argv is None else argv)]

    def run() -> int:
        # rclpy's own split: ROS arguments run from --ros-args to a lone --
        # (or the end), as for any ROS program.
        try:
            own = remove_ros_args(full)[1:]
        except rclpy_implementation.UnknownROSArgsError as exc:
            raise UsageError(
                f"chain-topic: unknown ROS arguments {exc}: chain-topic's own options go before --ros-args"
            ) from None
        except Exception as exc:  # rclpy's RCLInvalidROSArgsError names the bad argument on its first line
            raise UsageError(f"chain-topic: --ros-args: {str(exc).splitlines()[0]}") from None
        args = build_parser().parse_args(own)
        stop = stop_on_signal()
        try:
            rclpy.init(args=full, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # rclpy's RCLError names the bad argument on its first line
            raise UsageError(f"chain-topic: --ros-args: {str(exc).splitlines()[0]}") from None
        tool = None
        try:
            tool = TopicTool(args.topic)
            return (_pub if args.command == "pub" else _echo)(tool, args, stop)
        finally:
            if tool is not None:
                tool.node.destroy_node()
            rclpy.try_shutdown()

    return exit_status("chain-topic", run, (TopicError,))
