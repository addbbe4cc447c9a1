"""The ``chain-bag`` commands that take part in a ROS graph: record and play."""

from __future__ import annotations

import argparse
import functools
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from chain_model_py.cliargs import UsageError
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from .bag import (
    FLUSH_INTERVAL_S,
    Bag,
    BagMessage,
    BagWriteError,
    BagWriter,
    message_class,
    qos_yaml,
)
from .bag_damage import Damage
from .replay import PARAMETER_EVENT

# -- record ---------------------------------------------------------------------


RECORD_DEPTH = 100_000
# How long after Ctrl-C or SIGTERM the recorder goes on taking what DDS has
# received: a fixed end, since a publisher that never pauses would keep a
# wait for quiet going for ever.
DRAIN_S = 0.5


class Recorder(Node):
    """Subscribes raw (no decoding) and writes each message as it is taken.
    A write error stops the recording: ``error`` holds it and ``stop`` is set."""

    def __init__(self, writer: BagWriter, topics: list[str], stop: threading.Event) -> None:
        super().__init__("chain_bag_recorder")
        self.writer = writer
        self.wanted = topics
        self.stop = stop
        self.error: BagWriteError | None = None
        self.count = 0
        # On sim time, what arrives before the first /clock is stamped 0.
        self.before_clock = 0
        self._subscribed: set[str] = set()
        self.lock = threading.Lock()
        self._time = self.get_clock()
        # Steady clock: on sim time, discovery and flushing must not wait for /clock.
        self.create_timer(0.1, self._tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._discover()

    def _tick(self) -> None:
        self._discover()
        # A topic that falls quiet still reaches the disk within the interval.
        self._guarded(self.writer.flush_if_due)

    def _guarded(self, action: Callable[[], None]) -> None:
        with self.lock:
            if self.error is not None:
                return
            try:
                action()
            except BagWriteError as exc:
                self.error = exc
                self.stop.set()

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._subscribed or (self.wanted and name not in self.wanted):
                continue
            if not self.wanted and name in ("/rosout", "/parameter_events"):
                continue
            cls = message_class(types[0])
            if cls is None:
                self.get_logger().warning(f"not recording {name}: type {types[0]} is not installed")
                self._subscribed.add(name)
                continue
            offers = self.get_publishers_info_by_topic(name)
            reliable = all(o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offers) and offers
            latched = all(o.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers) and offers
            # A deep history, so that a burst waits in the queue rather than
            # overwriting what the recorder has not yet taken.
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=RECORD_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
            with self.lock:
                self.writer.add_topic(
                    name,
                    types[0],
                    qos_yaml("reliable" if reliable else "best_effort", "transient_local" if latched else "volatile"),
                )
            self.create_subscription(cls, name, functools.partial(self._on_message, name), qos, raw=True)
            self._subscribed.add(name)

    def _on_message(self, topic: str, data: bytes) -> None:
        # publish_time is the receive time too: the events executor, which
        # keeps up with thousands of messages a second, hands callbacks no
        # message info.
        now = self._time.now().nanoseconds

        def write() -> None:
            self.writer.write(topic, data, now)
            self.count += 1
            if now == 0:
                self.before_clock += 1

        self._guarded(write)


def cmd_record(args: argparse.Namespace, damage: Damage) -> int:
    # Own signal handling: the context must outlive the signal so that what
    # DDS has already received can still be taken and written.
    stop = threading.Event()
    hurry = threading.Event()  # a second signal: finish the file at once

    def on_signal(*_: object) -> None:
        (hurry if stop.is_set() else stop).set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    # Each chunk on the disk within the flush interval: a recorder killed
    # (SIGKILL, power cut) loses about the last interval's messages.  An
    # existing file is refused, as rosbag2 refuses an existing output,
    # rather than a bag lost to a typing error.
    writer = BagWriter(args.output, flush_interval_s=FLUSH_INTERVAL_S, fsync=True, exclusive=True)
    try:
        rclpy.init(args=["chain-bag", "--ros-args", *args.ros_args], signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rclpy's RCLError names the bad argument on its first line
        writer.close()
        raise UsageError(f"chain-bag record: --ros-args: {str(exc).splitlines()[0]}") from None
    node = Recorder(writer, args.topics, stop)
    # The events executor takes messages ten times faster than the default
    # one, but on sim time it stamps bursts with a clock it has not yet
    # advanced; the default executor keeps /clock and data in order.
    sim_time = node.get_parameter("use_sim_time").value
    executor: Executor = SingleThreadedExecutor() if sim_time else EventsExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        # Drain: take what DDS delivers until the deadline.
        deadline = time.monotonic() + DRAIN_S
        while node.error is None and not hurry.is_set() and (left := deadline - time.monotonic()) > 0:
            executor.spin_once(timeout_sec=min(left, 0.05))
    finally:
        node._guarded(writer.close)
        node.destroy_node()
        rclpy.try_shutdown()
    if node.error is not None:
        raise node.error
    print(f"wrote {node.count} messages to {args.output}", file=sys.stderr)
    if node.before_clock:
        print(f"warning: {node.before_clock} arrived before the first /clock and are stamped 0", file=sys.stderr)
    return 0


# -- play -----------------------------------------------------------------------


class Player(Node):
    def __init__(self) -> None:
        super().__init__("chain_bag_player")
        self.publishers_by_topic: dict[str, Any] = {}
        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.parameter_clients: dict[str, Any] = {}
        # Nodes whose parameter service was missing, with the changes skipped.
        self.absent: dict[str, int] = {}

    def publisher_for(self, topic: str, type_name: str) -> Any:
        if topic not in self.publishers_by_topic:
            cls = message_class(type_name)
            self.publishers_by_topic[topic] = None if cls is None else self.create_publisher(cls, topic, 100)
            if cls is None:
                self.get_logger().warning(f"not playing {topic}: type {type_name or 'unknown'} is not installed")
        return self.publishers_by_topic[topic]

    def parameter_client(self, node_name: str) -> Any:
        """The node's atomic parameter service, created once, before playing,
        so that its discovery does not stall the playback."""
        if node_name not in self.parameter_clients:
            self.parameter_clients[node_name] = self.create_client(
                SetParametersAtomically, f"{node_name}/set_parameters_atomically"
            )
        return self.parameter_clients[node_name]

    def apply_parameters(self, event: Any) -> None:
        """Replay a recorded parameter change through the node's service.  A
        node without the service is warned about once; its later changes go
        to it only if it has appeared, without waiting for it."""
        client = self.parameter_client(event.node)
        if event.node in self.absent:
            if not client.service_is_ready():
                self.absent[event.node] += 1
                return
        elif not client.wait_for_service(timeout_sec=1.0):
            self.get_logger().warning(
                f"{event.node}/set_parameters_atomically is not offered: playing on without its parameter changes"
            )
            self.absent[event.node] = 1
            return
        future = client.call_async(SetParametersAtomically.Request(parameters=list(event.changed_parameters)))
        deadline = time.monotonic() + 5.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.001)
        result = future.result()
        if result is None or not result.result.successful:
            reason = result.result.reason if result else "no answer"
            self.get_logger().error(f"parameters {[p.name for p in event.changed_parameters]} rejected: {reason}")


def _played(topic: str, topics: list[str] | None) -> bool:
    return not topics or topic.lstrip("/") in {t.lstrip("/") for t in topics}


def _playable(bag: Bag, topics: list[str] | None) -> list[tuple[BagMessage, Any]]:
    """The messages to play, each with its parameter event decoded (None for
    the others).  Every payload is decoded first, so that only messages of
    their type reach the graph; the rest are left out with a warning."""
    selected = [m for m in bag.messages if _played(m.topic, topics)]
    events = bag.topics.get("/parameter_events")
    if events is not None and events.type_name != PARAMETER_EVENT:
        bag.warnings.append(f"{bag.path}: /parameter_events is {events.type_name}, not {PARAMETER_EVENT}; skipped it")
        selected = [m for m in selected if m.topic != "/parameter_events"]
    # A type that is not installed is not damage: the player names it and plays the rest.
    installed = [m for m in selected if message_class(m.type_name) is not None]
    return [(m, msg if m.topic == "/parameter_events" else None) for m, msg in bag.decodable(installed)]


def cmd_play(args: argparse.Namespace, damage: Damage) -> int:
    bag = damage.read(args.bag)
    messages = _playable(bag, args.topics)
    damage.report()
    try:
        rclpy.init(args=["chain-bag", "--ros-args", *args.ros_args])
    except Exception as exc:  # rclpy's RCLError names the bad argument on its first line
        raise UsageError(f"chain-bag play: --ros-args: {str(exc).splitlines()[0]}") from None
    node = Player()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: _spin(executor), daemon=True)
    spinner.start()
    for topic in bag.topics.values():
        if topic.count and topic.name != "/parameter_events" and _played(topic.name, args.topics):
            node.publisher_for(topic.name, topic.type_name)
    for _, event in messages:
        if event is not None:
            node.parameter_client(event.node)
    try:
        if args.wait_for_subscribers:
            _wait_for_subscribers(node, args)
        time.sleep(args.delay)
        _play(node, messages, args.rate, args.clock)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
        spinner.join(timeout=5)
        node.destroy_node()
    for name, skipped in node.absent.items():
        print(f"chain-bag: warning: skipped {skipped} parameter changes for {name}, which was absent", file=sys.stderr)
    return 0


def _wait_for_subscribers(node: Player, args: argparse.Namespace) -> None:
    """Wait up to --wait-for-subscribers seconds for a subscriber of every
    played topic (and --clock-subscribers of /clock) and for the parameter
    services of the nodes the bag changes; then play, with a warning naming
    what is missing."""
    deadline = time.monotonic() + args.wait_for_subscribers
    needs = {t: (p, 1) for t, p in node.publishers_by_topic.items() if p is not None}
    if args.clock:
        needs["/clock"] = (node.clock_pub, args.clock_subscribers)
    clients = node.parameter_clients

    def missing() -> list[str]:
        return [
            f"{topic} has {k} of {n} subscribers"
            for topic, (p, n) in needs.items()
            if (k := p.get_subscription_count()) < n
        ] + [f"no {name}/set_parameters_atomically" for name, c in clients.items() if not c.service_is_ready()]

    while (waiting := missing()) and time.monotonic() < deadline:
        time.sleep(0.05)
    if waiting:
        node.get_logger().warning(f"playing anyway after {args.wait_for_subscribers:g} s: {'; '.join(waiting)}")


def _play(node: Player, messages: list[tuple[BagMessage, Any]], rate: float, clock: bool) -> None:
    """Publish ``messages`` at their recorded pace times ``rate`` (a
    parameter event is applied to the node it names); with ``clock``,
    /clock after each instant."""
    start_wall = time.perf_counter()
    start_bag = messages[0][0].log_time_ns if messages else 0
    for i, (m, event) in enumerate(messages):
        target = start_wall + (m.log_time_ns - start_bag) * 1e-9 / rate
        while (delay := target - time.perf_counter()) > 0:
            time.sleep(min(delay, 0.05))
            if not rclpy.ok():
                raise ExternalShutdownException
        if event is not None:
            # Applied to the node they name rather than re-published.
            node.apply_parameters(event)
        elif (pub := node.publishers_by_topic.get(m.topic)) is not None:
            pub.publish(m.data)
        last_of_instant = i + 1 == len(messages) or messages[i + 1][0].log_time_ns != m.log_time_ns
        if clock and last_of_instant:
            # After the instant's messages, so that a node ticking on the
            # clock sees all of them.
            tick = Clock()
            tick.clock.sec, tick.clock.nanosec = divmod(m.log_time_ns, 1_000_000_000)
            node.clock_pub.publish(tick)


def _spin(executor: SingleThreadedExecutor) -> None:
    while rclpy.ok():
        try:
            executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            return


# -- parser ---------------------------------------------------------------------
