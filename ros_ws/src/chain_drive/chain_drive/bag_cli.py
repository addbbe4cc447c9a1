"""``chain-bag``: record, play, inspect, compare and generate MCAP bags.

Exit status: 0 success, 1 a comparison or replay mismatch, 2 bad arguments
or a file that is not a readable MCAP bag (one line on standard error), 3
the command ran on the part of a truncated or corrupt bag before the damage
(with a warning line).
"""

from __future__ import annotations

import argparse
import functools
import json
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from chain_model_py.cli import OneLineParser, UsageError, finite_float
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from .bag import BagError, BagWriter, message_class, qos_yaml, read_bag
from .compare import compare_bags
from .replay import replay
from .scenarios import SCENARIOS, write_bag


def _positive(text: str) -> float:
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive number (got {text!r})")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be 1 or more (got {text!r})")
    return value


DAMAGED = 3  # the command ran on the readable part of a damaged bag
_warnings: list[str] = []


def _read(path: str) -> Any:
    try:
        bag = read_bag(path)
    except BagError as exc:
        raise UsageError(f"chain-bag: {exc}") from None
    for warning in bag.warnings:
        print(f"chain-bag: warning: {warning}", file=sys.stderr)
        _warnings.append(warning)
    return bag


# -- info -----------------------------------------------------------------------


def cmd_info(args: argparse.Namespace) -> int:
    bag = _read(args.bag)
    data = {
        "topics": [{"name": t.name, "type": t.type_name, "count": t.count} for t in bag.topics.values()],
        "duration_s": bag.duration_s,
        "message_count": len(bag.messages),
    }
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"file:      {args.bag}")
    print(f"duration:  {bag.duration_s:.3f} s")
    print(f"messages:  {len(bag.messages)}")
    if bag.messages:
        print(f"start:     {bag.start_ns * 1e-9:.9f} s")
    width = max((len(t.name) for t in bag.topics.values()), default=5)
    for t in bag.topics.values():
        print(f"  {t.name:<{width}}  {t.type_name:<36} {t.count:>8}")
    return 0


# -- compare --------------------------------------------------------------------


def cmd_compare(args: argparse.Namespace) -> int:
    expected, actual = _read(args.expected), _read(args.actual)
    offset = None if args.time_offset == "auto" else float(args.time_offset)
    reports = compare_bags(expected, actual, args.atol, args.rtol, args.window, args.min_coverage, offset)
    if not reports:
        raise UsageError(f"chain-bag compare: {args.expected} has no numeric topics to compare")
    width = max(len(r.topic) for r in reports)
    for r in reports:
        verdict = "ok" if r.ok else "MISMATCH"
        detail = f"{r.mismatches} of {r.compared} samples off"
        if r.mismatches:
            detail += f", worst by {r.worst_error:.3g} at {r.worst_time_s:.3f} s"
        if r.note:
            detail += f"; {r.note}"
        print(f"{r.topic:<{width}}  {verdict:<8}  {detail}")
    bad = [r for r in reports if not r.ok]
    print(f"{len(reports) - len(bad)} passed, {len(bad)} failed")
    return 1 if bad else 0


# -- replay and generate --------------------------------------------------------


def cmd_replay(args: argparse.Namespace) -> int:
    bag = _read(args.bag)
    t0 = time.perf_counter()
    report = replay(bag)
    elapsed = time.perf_counter() - t0
    for line in report.mismatches:
        print(f"mismatch: {line}")
    print(
        f"{report.ticks} ticks, {report.compared} values, largest relative error {report.max_relative_error:.3g}, "
        f"{bag.duration_s / elapsed:.0f}x real time"
    )
    return 0 if report.ok else 1


def cmd_generate(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summaries = []
    for scenario in SCENARIOS:
        if args.only and scenario.name not in args.only:
            continue
        summaries.append(write_bag(scenario, out / f"{scenario.name}.mcap"))
    text = json.dumps(summaries, indent=2) + "\n"
    (out / "summary.json").write_text(text)
    print(text, end="")
    return 0


# -- record ---------------------------------------------------------------------


RECORD_DEPTH = 100_000


class Recorder(Node):
    """Subscribes raw (no decoding) and writes each message as it is taken."""

    def __init__(self, writer: BagWriter, topics: list[str]) -> None:
        super().__init__("chain_bag_recorder")
        self.writer = writer
        self.wanted = [self._absolute(t) for t in topics]
        self.count = 0
        # On sim time, what arrives before the first /clock is stamped 0.
        self.before_clock = 0
        self._subscribed: set[str] = set()
        self._lock = threading.Lock()
        self._time = self.get_clock()
        # Steady clock: on sim time, discovery must not wait for /clock.
        self.create_timer(0.1, self._discover, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._discover()

    def _absolute(self, topic: str) -> str:
        return topic if topic.startswith("/") else f"/{topic}"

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
            with self._lock:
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
        with self._lock:
            self.writer.write(topic, data, now)
            self.count += 1
            if now == 0:
                self.before_clock += 1


def cmd_record(args: argparse.Namespace) -> int:
    # Own signal handling: the context must outlive the signal so that what
    # DDS has already received can still be taken and written.
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(args=["chain-bag", "--ros-args", *args.ros_args], signal_handler_options=SignalHandlerOptions.NO)
    writer = BagWriter(args.output)
    node = Recorder(writer, args.topics)
    # The events executor takes messages ten times faster than the default
    # one, but on sim time it stamps bursts with a clock it has not yet
    # advanced; the default executor keeps /clock and data in order.
    sim_time = node.get_parameter("use_sim_time").value
    executor: Executor = SingleThreadedExecutor() if sim_time else EventsExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        # Drain: take whatever arrived before the signal.
        quiet_since = time.monotonic()
        while time.monotonic() - quiet_since < 0.3:
            before = node.count
            executor.spin_once(timeout_sec=0.05)
            if node.count != before:
                quiet_since = time.monotonic()
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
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

    def publisher_for(self, topic: str, type_name: str) -> Any:
        if topic not in self.publishers_by_topic:
            cls = message_class(type_name)
            self.publishers_by_topic[topic] = None if cls is None else self.create_publisher(cls, topic, 100)
            if cls is None:
                self.get_logger().warning(f"not playing {topic}: type {type_name} is not installed")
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
        """Replay a recorded parameter change through the node's service."""
        client = self.parameter_client(event.node)
        if not client.wait_for_service(timeout_sec=5.0):
            self.get_logger().error(f"cannot apply parameters: no {event.node}/set_parameters_atomically")
            return
        future = client.call_async(SetParametersAtomically.Request(parameters=list(event.changed_parameters)))
        deadline = time.monotonic() + 5.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.001)
        result = future.result()
        if result is None or not result.result.successful:
            reason = result.result.reason if result else "no answer"
            self.get_logger().error(f"parameters {[p.name for p in event.changed_parameters]} rejected: {reason}")


def cmd_play(args: argparse.Namespace) -> int:
    bag = _read(args.bag)
    rclpy.init(args=["chain-bag", "--ros-args", *args.ros_args])
    node = Player()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: _spin(executor), daemon=True)
    spinner.start()
    wanted = set(args.topics) if args.topics else None
    messages = [m for m in bag.messages if wanted is None or m.topic.lstrip("/") in {t.lstrip("/") for t in wanted}]
    for m in messages:
        if m.topic == "/parameter_events":
            node.parameter_client(m.decode().node)
        else:
            node.publisher_for(m.topic, m.type_name)
    try:
        if args.wait_for_subscribers:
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
        time.sleep(args.delay)
        start_wall = time.perf_counter()
        start_bag = messages[0].log_time_ns if messages else 0
        for i, m in enumerate(messages):
            target = start_wall + (m.log_time_ns - start_bag) * 1e-9 / args.rate
            while (delay := target - time.perf_counter()) > 0:
                time.sleep(min(delay, 0.05))
                if not rclpy.ok():
                    raise ExternalShutdownException
            if m.topic == "/parameter_events":
                # Applied to the node they name rather than re-published.
                node.apply_parameters(m.decode())
            elif (pub := node.publishers_by_topic.get(m.topic)) is not None:
                pub.publish(m.data)
            last_of_instant = i + 1 == len(messages) or messages[i + 1].log_time_ns != m.log_time_ns
            if args.clock and last_of_instant:
                # After the instant's messages, so that a node ticking on the
                # clock sees all of them.
                clock = Clock()
                clock.clock.sec, clock.clock.nanosec = divmod(m.log_time_ns, 1_000_000_000)
                node.clock_pub.publish(clock)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
        spinner.join(timeout=5)
        node.destroy_node()
    return 0


def _spin(executor: SingleThreadedExecutor) -> None:
    while rclpy.ok():
        try:
            executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            return


# -- parser ---------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="chain-bag",
        description="Record, play, inspect, compare and generate rosbag2-compatible MCAP bags for chain_drive.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)

    rec = sub.add_parser("record", help="record topics to an MCAP file until Ctrl-C or SIGTERM")
    rec.add_argument("-o", "--output", required=True, metavar="FILE.mcap")
    rec.add_argument(
        "topics", nargs="*", metavar="TOPIC", help="topics to record (default: all but /rosout and /parameter_events)"
    )
    rec.set_defaults(func=cmd_record)

    play = sub.add_parser("play", help="publish a bag's messages with their recorded timing")
    play.add_argument("bag", metavar="FILE.mcap")
    play.add_argument("--rate", type=_positive, default=1.0, help="speed factor (default 1)")
    play.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics")
    play.add_argument(
        "--clock", action="store_true", help="also publish /clock with the bag's time, after each instant's messages"
    )
    play.add_argument(
        "--delay",
        type=float,
        default=0.5,
        metavar="S",
        help="seconds to wait before playing (default 0.5)",
    )
    play.add_argument(
        "--wait-for-subscribers",
        type=_positive,
        metavar="S",
        help="first wait up to S seconds until every played topic has a subscriber and every node named in "
        "/parameter_events offers its parameter service",
    )
    play.add_argument(
        "--clock-subscribers",
        type=_count,
        default=1,
        metavar="N",
        help="with --clock and --wait-for-subscribers: wait for N subscribers of /clock, one per node on sim time "
        "(a recorder on sim time counts; default 1)",
    )
    play.set_defaults(func=cmd_play)

    info = sub.add_parser("info", help="topics, types, message counts and duration of a bag")
    info.add_argument("bag", metavar="FILE.mcap")
    info.add_argument("--json", action="store_true")
    info.set_defaults(func=cmd_info)

    cmp_ = sub.add_parser("compare", help="compare the numeric topics of two bags; exit 1 on a mismatch")
    cmp_.add_argument("expected", metavar="EXPECTED.mcap")
    cmp_.add_argument("actual", metavar="ACTUAL.mcap")
    cmp_.add_argument("--atol", type=float, default=1e-6, help="absolute tolerance (default 1e-6)")
    cmp_.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance (default 1e-6)")
    cmp_.add_argument(
        "--window",
        type=float,
        default=0.05,
        metavar="S",
        help="time window an actual sample may be off by (default 0.05 s)",
    )
    cmp_.add_argument(
        "--min-coverage",
        type=float,
        default=0.9,
        help="share of the expected time span the actual topic must cover (default 0.9)",
    )
    cmp_.add_argument(
        "--time-offset",
        default="auto",
        metavar="S|auto",
        help="actual minus expected time; auto: 0 if the bags overlap, else align their starts",
    )
    cmp_.set_defaults(func=cmd_compare)

    rep = sub.add_parser("replay", help="replay a regression bag through the model, deterministically")
    rep.add_argument("bag", metavar="FILE.mcap")
    rep.set_defaults(func=cmd_replay)

    gen = sub.add_parser("generate", help="write the regression bags from their scenario definitions")
    gen.add_argument("--out", default="bags", metavar="DIR", help="folder (default bags)")
    gen.add_argument("--only", nargs="+", metavar="NAME", help="only these scenarios")
    gen.set_defaults(func=cmd_generate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i + 1 :]
    try:
        args = build_parser().parse_args(argv)
        args.ros_args = ros_args
        code = int(args.func(args))
        return DAMAGED if code == 0 and _warnings else code
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except BagError as exc:
        print(f"chain-bag: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
