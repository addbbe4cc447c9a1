"""``chain-bag``: record, play, inspect, compare, replay, reindex and
generate MCAP bags.

Exit status: 0 success, 1 a comparison or replay mismatch, 2 bad arguments
or a file that cannot be read as a bag or cannot be written (one line on
standard error), 3 the command ran on the readable part of a damaged bag: a
truncation, a chunk that fails its CRC, a message that does not decode or a
topic of the wrong type, each left out with a warning line.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from chain_model_py.cliargs import OneLineParser, UsageError, finite_float
from chain_model_py.outputs import output_file
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.validate_full_topic_name import validate_full_topic_name
from rosgraph_msgs.msg import Clock

from .bag import (
    FLUSH_INTERVAL_S,
    Bag,
    BagError,
    BagMessage,
    BagWriteError,
    BagWriter,
    message_class,
    qos_yaml,
    read_bag,
    reindex_bag,
)
from .compare import compare_bags
from .replay import PARAMETER_EVENT, replay
from .scenarios import SCENARIOS, write_bag

DAMAGED = 3  # the command ran on the readable part of a damaged bag
# Longer waits are a typing error, and time.sleep overflows near 3e11 s.
MAX_WAIT_S = 86_400.0
MIN_RATE = 1e-3


def _bounded(low: float, high: float, low_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in [low, high] (or (low, high])."""

    def parse(text: str) -> float:
        value = finite_float(text)
        if value < low or value > high or (low_open and value == low):
            left = "(" if low_open else "["
            raise argparse.ArgumentTypeError(f"must be in {left}{low:g}, {high:g}] (got {text!r})")
        return value

    return parse


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be 1 or more (got {text!r})")
    return value


def _time_offset(text: str) -> float | None:
    return None if text == "auto" else finite_float(text)


def _output(text: str) -> str:
    """An argparse type: the name of a file to write (not empty, not a folder)."""
    if not text:
        raise argparse.ArgumentTypeError("the file name is empty")
    if text.endswith(os.sep) or os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    return text


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist
        return False


def _topic(text: str) -> str:
    name = text if text.startswith("/") else f"/{text}"
    try:
        validate_full_topic_name(name)
    except Exception as exc:  # rclpy's InvalidTopicNameException, with a multi-line message
        first = str(exc).splitlines()[0]
        raise argparse.ArgumentTypeError(f"{text!r} is not a topic name ({first})") from None
    return name


class Damage:
    """The warnings of the bags a command reads, printed as they appear;
    any of them makes the exit status 3."""

    def __init__(self) -> None:
        self.bags: list[Bag] = []
        self._printed: dict[int, int] = {}

    def read(self, path: str) -> Bag:
        bag = read_bag(path)
        self.bags.append(bag)
        self.report()
        return bag

    def report(self) -> None:
        for bag in self.bags:
            done = self._printed.get(id(bag), 0)
            for warning in bag.warnings[done:]:
                print(f"chain-bag: warning: {warning}", file=sys.stderr)
            self._printed[id(bag)] = len(bag.warnings)

    @property
    def found(self) -> bool:
        return any(bag.warnings for bag in self.bags)


# -- info -----------------------------------------------------------------------


def cmd_info(args: argparse.Namespace, damage: Damage) -> int:
    bag = damage.read(args.bag)
    # A payload that is not a message of its type is damage too.
    bag.decodable(m for m in bag.messages if message_class(m.type_name) is not None)
    damage.report()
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


def cmd_compare(args: argparse.Namespace, damage: Damage) -> int:
    expected, actual = damage.read(args.expected), damage.read(args.actual)
    reports = compare_bags(expected, actual, args.atol, args.rtol, args.window, args.min_coverage, args.time_offset)
    damage.report()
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


def cmd_replay(args: argparse.Namespace, damage: Damage) -> int:
    bag = damage.read(args.bag)
    t0 = time.perf_counter()
    report = replay(bag)
    elapsed = max(time.perf_counter() - t0, 1e-9)
    damage.report()
    for line in report.mismatches:
        print(f"mismatch: {line}")
    print(
        f"{report.ticks} ticks, {report.compared} values, largest relative error {report.max_relative_error:.3g}, "
        f"{bag.duration_s / elapsed:.0f}x real time"
    )
    return 0 if report.ok else 1


def cmd_reindex(args: argparse.Namespace, damage: Damage) -> int:
    bag = read_bag(args.bag)
    target = args.bag if args.output is None else args.output
    if bag.left_out and _same_file(target, args.bag):
        # What was left out is still in the file, for a better tool to
        # recover: replacing it would destroy it.
        raise UsageError(
            f"chain-bag reindex: {args.bag}: {bag.left_out} damaged chunks, records or messages cannot be read; "
            "not replacing it with the rest (give -o OUT.mcap to write what can be read)"
        )
    damage.bags.append(bag)
    damage.report()
    # The target appears whole or not at all, and a write error names it.
    with output_file(target) as partial:
        try:
            reindex_bag(bag, partial)
        except BagWriteError as exc:
            raise BagWriteError(target, exc.reason) from None
    print(f"wrote {len(bag.messages)} messages on {len(bag.topics)} topics to {target}", file=sys.stderr)
    return 0


def cmd_generate(args: argparse.Namespace, damage: Damage) -> int:
    names = {s.name for s in SCENARIOS}
    unknown = [n for n in args.only or () if n not in names]
    if unknown:
        raise UsageError(f"chain-bag generate: no scenario {', '.join(unknown)} (there are {', '.join(sorted(names))})")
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
        start_bag = messages[0][0].log_time_ns if messages else 0
        for i, (m, event) in enumerate(messages):
            target = start_wall + (m.log_time_ns - start_bag) * 1e-9 / args.rate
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
    for name, skipped in node.absent.items():
        print(f"chain-bag: warning: skipped {skipped} parameter changes for {name}, which was absent", file=sys.stderr)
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
        description="Record, play, inspect, compare, replay, reindex and generate rosbag2-compatible MCAP bags "
        "for chain_drive.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    wait = _bounded(0.0, MAX_WAIT_S)

    rec = sub.add_parser(
        "record",
        help=f"record topics to an MCAP file until Ctrl-C or SIGTERM; on the disk every {FLUSH_INTERVAL_S:g} s",
    )
    rec.add_argument("-o", "--output", required=True, type=_output, metavar="FILE.mcap", help="a new file")
    rec.add_argument(
        "topics",
        nargs="*",
        type=_topic,
        metavar="TOPIC",
        help="topics to record (default: all but /rosout and /parameter_events)",
    )
    rec.set_defaults(func=cmd_record)

    play = sub.add_parser("play", help="publish a bag's messages with their recorded timing")
    play.add_argument("bag", metavar="FILE.mcap")
    play.add_argument(
        "--rate", type=_bounded(MIN_RATE, 1e9), default=1.0, help=f"speed factor, at least {MIN_RATE:g} (default 1)"
    )
    play.add_argument("--topics", nargs="+", type=_topic, metavar="TOPIC", help="play only these topics")
    play.add_argument(
        "--clock", action="store_true", help="also publish /clock with the bag's time, after each instant's messages"
    )
    play.add_argument(
        "--delay",
        type=wait,
        default=0.5,
        metavar="S",
        help=f"seconds to wait before playing, 0 to {MAX_WAIT_S:g} (default 0.5)",
    )
    play.add_argument(
        "--wait-for-subscribers",
        type=_bounded(0.0, MAX_WAIT_S, low_open=True),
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

    tolerance = _bounded(0.0, 1e300)
    cmp_ = sub.add_parser("compare", help="compare the numeric topics of two bags; exit 1 on a mismatch")
    cmp_.add_argument("expected", metavar="EXPECTED.mcap")
    cmp_.add_argument("actual", metavar="ACTUAL.mcap")
    cmp_.add_argument("--atol", type=tolerance, default=1e-6, help="absolute tolerance, >= 0 (default 1e-6)")
    cmp_.add_argument("--rtol", type=tolerance, default=1e-6, help="relative tolerance, >= 0 (default 1e-6)")
    cmp_.add_argument(
        "--window",
        type=wait,
        default=0.05,
        metavar="S",
        help="time window an actual sample may be off by (default 0.05 s)",
    )
    cmp_.add_argument(
        "--min-coverage",
        type=_bounded(0.0, 1.0),
        default=0.9,
        help="share of the expected time span the actual topic must cover, 0 to 1 (default 0.9)",
    )
    cmp_.add_argument(
        "--time-offset",
        type=_time_offset,
        default=None,
        metavar="S|auto",
        help="actual minus expected time; auto (default): 0 if the bags overlap, else align their starts",
    )
    cmp_.set_defaults(func=cmd_compare)

    rep = sub.add_parser("replay", help="replay a regression bag through the model, deterministically")
    rep.add_argument("bag", metavar="FILE.mcap")
    rep.set_defaults(func=cmd_replay)

    rei = sub.add_parser(
        "reindex",
        help="rewrite what can be read of a bag (one never closed, or damaged) as a complete, indexed bag",
    )
    rei.add_argument("bag", metavar="FILE.mcap")
    rei.add_argument(
        "-o",
        "--output",
        type=_output,
        metavar="OUT.mcap",
        help="write here (default: replace FILE.mcap, which a damaged bag refuses)",
    )
    rei.set_defaults(func=cmd_reindex)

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
    damage = Damage()
    try:
        args = build_parser().parse_args(argv)
        args.ros_args = ros_args
        code = int(args.func(args, damage))
        damage.report()
        return DAMAGED if code == 0 and damage.found else code
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except BagError as exc:
        print(f"chain-bag: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output folder or file that cannot be made or written
        print(f"chain-bag: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print("chain-bag: out of memory (the bag is larger than this machine can hold)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
