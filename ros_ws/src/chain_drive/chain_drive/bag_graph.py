"""The ``chain-bag`` commands that take part in a ROS graph: record and play."""

from __future__ import annotations

import argparse
import bisect
import contextlib
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import rclpy
from chain_model_py.cliargs import UsageError
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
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
from .cdr import stamp_of
from .conductor import Conductor, LockstepError, LockstepTicks
from .replay import PARAMETER_EVENT
from .signals import raise_on_signal

# -- record ---------------------------------------------------------------------


RECORD_DEPTH = 100_000
# After Ctrl-C or SIGTERM the recorder goes on taking what DDS has received
# until nothing has come for DRAIN_QUIET_S, but for at most DRAIN_S: a
# publisher that never pauses would keep a wait for quiet going for ever.
# On sim time each Recorder.take empties every queue, so the first one after
# the signal takes the whole backlog of a recorder behind a fast graph.
DRAIN_QUIET_S = 0.25
DRAIN_S = 2.0
TAKE_S = 0.005
"""How often the recorder takes what has come."""
TAKE_MAX = 10_000
"""At most this many messages of one topic per take: a publisher faster
than the take must not hold the loop (and the discovery, the flushing and
the signals between takes) for ever, nor grow one batch without bound."""


class SendTimes:
    """On sim time, the simulated time at which each message was sent: the
    /clock current when its publisher wrote it, told apart by the DDS
    source timestamps (one host clock), whatever order /clock and the data
    are taken in.  In lockstep every output of tick k is sent after clock k
    and before clock k+1, so it is logged at exactly tick k.

    A message is held until a clock sent after it has been taken (then
    every clock sent before it has been too), or until no clock has come for
    ``HOLD_S`` (a clock that stands still, or the end); it then gets the
    time of the newest clock sent before it, or 0 before the first.  A
    tick's inputs, sent by the conductor before its clock, are logged at the
    tick before."""

    HOLD_S = 5.0
    """Longer than DDS takes to repeat a clock a paused reader missed."""

    def __init__(self) -> None:
        self._sent: list[int] = []
        """Source timestamps of the clocks, ns, increasing."""
        self._times: list[int] = []
        """Their simulated times, ns."""
        self._held: list[tuple[int, str, bytes]] = []
        """(source ns, topic, data), in the order taken."""
        self._last_clock_s = time.monotonic()

    @property
    def held(self) -> int:
        return len(self._held)

    def on_clock(self, source_ns: int, sim_ns: int) -> None:
        self._last_clock_s = time.monotonic()
        if self._sent and source_ns < self._sent[-1]:
            return  # not after the newest: cannot tell a later message's time
        self._sent.append(source_ns)
        self._times.append(sim_ns)

    def hold(self, source_ns: int, topic: str, data: bytes) -> None:
        self._held.append((source_ns, topic, data))

    def time_of(self, source_ns: int) -> int:
        i = bisect.bisect_right(self._sent, source_ns)
        return self._times[i - 1] if i else 0

    def ready(self, flush_all: bool = False) -> list[tuple[int, str, bytes]]:
        """(sim ns, topic, data) of the messages whose time is known, in the
        order of their times; the rest stay held."""
        if not self._held:
            return []
        still = time.monotonic() - self._last_clock_s > self.HOLD_S
        newest = self._sent[-1] if self._sent else None
        out, kept = [], []
        for entry in self._held:
            if flush_all or still or (newest is not None and entry[0] < newest):
                out.append(entry)
            else:
                kept.append(entry)
        self._held = kept
        if len(self._sent) > 2000:  # the clocks a held message can still need
            del self._sent[:-1000], self._times[:-1000]
        timed = sorted((self.time_of(source), source, topic, data) for source, topic, data in out)
        return [(t, topic, data) for t, _, topic, data in timed]


class Recorder(Node):
    """Subscribes raw (no decoding) and writes each message as it is taken:
    at its receive time on wall time (published at its send time), at the simulated time it was sent on
    sim time (SendTimes).  A write error stops the recording: ``error``
    holds it and ``stop`` is set.

    The subscriptions are taken by :meth:`take` with their message info
    (the receive and source timestamps), many at a time, rather than one
    executor callback each, which costs five times as much.  A poll cannot
    miss a message that has reached the queue; an executor can, when the
    notification came before it watched the subscription, and a burst just
    after discovery then stayed in the queue unwritten."""

    def __init__(self, writer: BagWriter, topics: list[str], stop: threading.Event) -> None:
        super().__init__("chain_bag_recorder")
        self.writer = writer
        self.wanted = topics
        self.stop = stop
        self.error: BagWriteError | None = None
        self.count = 0
        # On sim time, what was sent before the first /clock is stamped 0.
        self.before_clock = 0
        self._subscribed: set[str] = set()
        self.lock = threading.Lock()
        self.send_times: SendTimes | None = None
        self.bad_clocks = 0
        self._taken: list[tuple[str, Any]] = []
        """(topic, subscription) taken by take(), the clock first."""
        if self.get_parameter("use_sim_time").value:
            self.send_times = SendTimes()
            # As deep as the data's: a recorder behind a fast graph must still
            # have every clock its backlog was sent after.
            deep = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH, reliability=ReliabilityPolicy.RELIABLE
            )
            clock = self.create_subscription(Clock, "/clock", _never_called, deep, raw=True)
            self._taken.append(("/clock", clock))
        # Steady clock: on sim time, discovery and flushing must not wait for /clock.
        self.create_timer(0.1, self._tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._discover()

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """The ones executors serve: not those take() takes, and on sim time
        not rclpy's own /clock either (SendTimes keeps the clock here), whose
        callback at every tick would cost more than the recording."""
        taken = {id(sub) for _, sub in self._taken}
        sim = self.send_times is not None
        return (
            sub for sub in super().subscriptions if id(sub) not in taken and not (sim and sub.topic_name == "/clock")
        )

    def _tick(self) -> None:
        self._discover()
        self.write_sent()
        # A topic that falls quiet still reaches the disk within the interval.
        self._guarded(self.writer.flush_if_due)

    def take(self) -> int:
        """Take what has come on every subscription, the clock first, and
        write what can be timed; the number taken.  On wall time a message
        is written at its receive time, the batch in the order received."""
        send_times = self.send_times
        count = 0
        received: list[tuple[int, int, str, bytes]] = []
        for topic, sub in self._taken:
            take, msg_type = sub.handle.take_message, sub.msg_type
            for _ in range(TAKE_MAX):
                if (taken := take(msg_type, True)) is None:
                    break
                data, info = taken
                count += 1
                if send_times is None:
                    received.append((int(info["received_timestamp"]), int(info["source_timestamp"]), topic, data))
                elif topic == "/clock":
                    try:
                        send_times.on_clock(int(info["source_timestamp"]), stamp_of(data, Clock))
                    except RuntimeError:  # bytes on /clock that are not a Clock: no clock
                        self.bad_clocks += 1
                else:
                    send_times.hold(int(info["source_timestamp"]), topic, data)
        for t_ns, sent_ns, topic, data in sorted(received, key=lambda r: r[0]):
            self._write(topic, data, t_ns, sent_ns)
        if count:
            self.write_sent()
        return count

    def write_sent(self, flush_all: bool = False) -> None:
        """On sim time, write the held messages whose time is known."""
        if self.send_times is None:
            return
        for t, topic, data in self.send_times.ready(flush_all):
            self._write(topic, data, t)

    @property
    def held(self) -> int:
        """Messages taken and not yet written (SendTimes holds them)."""
        return 0 if self.send_times is None else self.send_times.held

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
            self._taken.append((name, self.create_subscription(cls, name, _never_called, qos, raw=True)))
            self._subscribed.add(name)

    def _write(self, topic: str, data: bytes, t_ns: int, sent_ns: int | None = None) -> None:
        def write() -> None:
            self.writer.write(topic, data, t_ns, sent_ns)
            self.count += 1
            if t_ns == 0:
                self.before_clock += 1

        self._guarded(write)

    def _guarded(self, action: Callable[[], None]) -> None:
        with self.lock:
            if self.error is not None:
                return
            try:
                action()
            except BagWriteError as exc:
                self.error = exc
                self.stop.set()


def _never_called(_msg: Any) -> None:
    """The callback of a subscription that Recorder.take takes itself."""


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
    # The executor serves the discovery timer and the parameter services;
    # the data is taken every TAKE_S by Recorder.take, between them.
    executor = EventsExecutor()
    executor.add_node(node)
    wait = TAKE_S
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=wait)
            node.take()
        # Drain: take what DDS delivers until it falls quiet, or the deadline.
        deadline = time.monotonic() + DRAIN_S
        quiet_at = time.monotonic() + DRAIN_QUIET_S
        while node.error is None and not hurry.is_set() and (now := time.monotonic()) < min(deadline, quiet_at):
            taken = node.count + node.held
            executor.spin_once(timeout_sec=min(deadline - now, wait))
            node.take()
            if node.count + node.held != taken:
                quiet_at = time.monotonic() + DRAIN_QUIET_S
    finally:
        node.write_sent(flush_all=True)
        node._guarded(writer.close)
        node.destroy_node()
        rclpy.try_shutdown()
    if node.error is not None:
        raise node.error
    print(f"wrote {node.count} messages to {args.output}", file=sys.stderr)
    if node.bad_clocks:
        print(f"warning: {node.bad_clocks} messages on /clock were not a Clock and were skipped", file=sys.stderr)
    if node.before_clock:
        print(f"warning: {node.before_clock} were sent before the first /clock and are stamped 0", file=sys.stderr)
    return 0


# -- play -----------------------------------------------------------------------

LOCKSTEP_FAILED = 4
"""Exit status of a lockstep play whose participant never appeared or did not answer."""
LOCKSTEP_DISCOVERY_S = 30.0
"""How long a lockstep play waits for its participants without --wait-for-subscribers."""
UNPACED_RATE = 1e6
"""A --rate at least this fast does not pace a lockstep play at all."""


class Player(Node):
    """Publishes a bag's messages.  ``spin_once`` (seconds) is given when the
    player spins its own executor in the calling thread (lockstep); else a
    thread spins it."""

    def __init__(self, spin_once: Callable[[float], None] | None = None) -> None:
        super().__init__("chain_bag_player")
        self.spin_once = spin_once
        self.publishers_by_topic: dict[str, Any] = {}
        self.clock_pub: Any = None if spin_once else self.create_publisher(Clock, "/clock", 10)
        self.parameter_clients: dict[str, Any] = {}
        # Nodes whose parameter service was missing, with the changes skipped.
        self.absent: dict[str, int] = {}

    def pause(self, seconds: float) -> None:
        """Let time pass, spinning the executor if this thread owns it."""
        if self.spin_once is None:
            time.sleep(seconds)
            return
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.spin_once(left)

    def prepare(self, bag: Bag, messages: list[tuple[BagMessage, Any]], topics: list[str] | None) -> None:
        """A publisher for every played topic and a client for every node the
        bag changes parameters on, before playing, so that their discovery
        does not stall the playback."""
        for topic in bag.topics.values():
            if topic.count and topic.name != "/parameter_events" and _played(topic.name, topics):
                self.publisher_for(topic.name, topic.type_name)
        for _, event in messages:
            if event is not None:
                self.parameter_client(event.node)

    def send(self, m: BagMessage, event: Any) -> None:
        """One message of the bag: a parameter event applied to the node it
        names rather than re-published, anything else published as it is."""
        if event is not None:
            self.apply_parameters(event)
        elif (pub := self.publishers_by_topic.get(m.topic)) is not None:
            pub.publish(m.data)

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
            self.pause(0.001)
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
    # From here a signal ends the play through rclpy's shutdown and a
    # KeyboardInterrupt, which the play takes as its end.
    raise_on_signal()
    try:
        rclpy.init(args=["chain-bag", "--ros-args", *args.ros_args])
    except Exception as exc:  # rclpy's RCLError names the bad argument on its first line
        raise UsageError(f"chain-bag play: --ros-args: {str(exc).splitlines()[0]}") from None
    if args.lockstep:
        return _cmd_play_lockstep(args, bag, messages)
    node = Player()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: _spin(executor), daemon=True)
    spinner.start()
    node.prepare(bag, messages, args.topics)
    try:
        if args.wait_for_subscribers:
            _wait_for_subscribers(node, args)
        time.sleep(args.delay)
        _play(node, messages, args.rate, args.clock)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        _shutdown()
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

    def subscribers(topic: str, publisher: Any) -> int:
        matched = int(publisher.get_subscription_count())
        if topic == "/clock":
            # Nodes, not subscriptions (a lockstep participant has two, rclpy's
            # and its own), each matched by this player's writer.
            infos = node.get_subscriptions_info_by_topic("/clock")
            return min(matched, len({(i.node_namespace, i.node_name) for i in infos}))
        return matched

    def missing() -> list[str]:
        return [
            f"{topic} has {k} of {n} subscribers" for topic, (p, n) in needs.items() if (k := subscribers(topic, p)) < n
        ] + [f"no {name}/set_parameters_atomically" for name, c in clients.items() if not c.service_is_ready()]

    while (waiting := missing()) and time.monotonic() < deadline:
        node.pause(0.05)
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
        node.send(m, event)
        last_of_instant = i + 1 == len(messages) or messages[i + 1][0].log_time_ns != m.log_time_ns
        if clock and last_of_instant:
            # After the instant's messages, so that a node ticking on the
            # clock sees all of them.
            tick = Clock()
            tick.clock.sec, tick.clock.nanosec = divmod(m.log_time_ns, 1_000_000_000)
            node.clock_pub.publish(tick)


def _cmd_play_lockstep(args: argparse.Namespace, bag: Bag, messages: list[tuple[BagMessage, Any]]) -> int:
    """Play as a lockstep conductor: each tick's messages, then its clock,
    then wait for every --await topic stamped with the tick."""
    executor = EventsExecutor()

    def spin_once(timeout_s: float) -> None:
        executor.spin_once(timeout_sec=max(timeout_s, 0.0))

    node = Player(spin_once)
    executor.add_node(node)
    conductor = Conductor(node, spin_once, args.awaited, args.answer_timeout)
    node.clock_pub = conductor.clock_pub
    node.prepare(bag, messages, args.topics)
    instants = sorted({m.log_time_ns for m, _ in messages})
    ticks = LockstepTicks(instants, bag.start_ns, bag.end_ns, args.tick_hz)
    started = time.perf_counter()
    try:
        wait = args.wait_for_subscribers or LOCKSTEP_DISCOVERY_S
        conductor.wait_for_participants(wait)
        if args.wait_for_subscribers:
            _wait_for_subscribers(node, args)
        node.pause(args.delay)
        started = time.perf_counter()
        _conduct(node, conductor, messages, ticks, args.rate)
    except LockstepError as exc:
        print(f"chain-bag play: lockstep: {exc}", file=sys.stderr)
        return LOCKSTEP_FAILED
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        elapsed = time.perf_counter() - started
        _shutdown()
        node.destroy_node()
    print(
        f"chain-bag play: lockstep: {conductor.ticks} of {len(ticks)} ticks in {elapsed:.2f} s "
        f"({conductor.ticks / max(elapsed, 1e-9):.0f} ticks/s), {conductor.resends} clocks repeated",
        file=sys.stderr,
    )
    for name, skipped in node.absent.items():
        print(f"chain-bag: warning: skipped {skipped} parameter changes for {name}, which was absent", file=sys.stderr)
    return 0


def _conduct(
    node: Player, conductor: Conductor, messages: list[tuple[BagMessage, Any]], ticks: LockstepTicks, rate: float
) -> None:
    """Each tick: the messages up to its time (parameter changes applied
    and answered first), then its clock and the participants' answers; no
    tick starts before its time at ``rate`` times real time."""
    start_wall = time.perf_counter()
    start: int | None = None
    i = 0
    for t in ticks:
        start = t if start is None else start
        if rate < UNPACED_RATE:
            while (delay := start_wall + (t - start) * 1e-9 / rate - time.perf_counter()) > 0:
                node.pause(min(delay, 0.05))
                if not rclpy.ok():
                    raise ExternalShutdownException
        while i < len(messages) and messages[i][0].log_time_ns <= t:
            node.send(*messages[i])
            i += 1
        if not rclpy.ok():
            raise ExternalShutdownException
        conductor.tick(t)


def _shutdown() -> None:
    """rclpy's own signal handler may be shutting the context down in its
    thread at this moment, and rcl refuses a second shutdown."""
    with contextlib.suppress(RuntimeError):
        rclpy.try_shutdown()


def _spin(executor: SingleThreadedExecutor) -> None:
    while rclpy.ok():
        try:
            executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            return


# -- parser ---------------------------------------------------------------------
