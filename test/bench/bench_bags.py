"""Recorder benchmarks: how fast chain-bag record takes messages with none
lost, and how much a recorder killed with SIGKILL loses (replay's speed is
bench_fleet's)."""

from __future__ import annotations

import random
import signal
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import rclpy
from chain_drive.bag import read_bag
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from ..ros_graph import Process, executable, ros_domain, wait_for


@contextmanager
def recording(path: Path, log: Path, depth: int) -> Iterator[tuple[Process, Any]]:
    """``chain-bag record`` of /bench/value into ``path`` on a private domain,
    and a reliable publisher of ``depth`` that the recorder has matched."""
    with ros_domain() as domain:
        recorder = Process(
            [executable("chain_drive", "chain-bag"), "record", "-o", str(path), "/bench/value"], domain, log
        )
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        node = Node("bench_pub", context=context)
        try:
            deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)
            pub = node.create_publisher(Float64, "/bench/value", deep)
            wait_for(lambda: pub.get_subscription_count() > 0, 20, "the recorder")
            yield recorder, pub
        finally:
            recorder.stop()
            node.destroy_node()
            context.try_shutdown()


def record_messages_per_s(folder: Path, count: int = 20000) -> float:
    """Messages per second chain-bag record takes and writes (from the log
    times of the first and last message) of ``count`` back-to-back Float64
    messages, all of which must be in the file."""
    path = folder / "rec.mcap"
    with recording(path, folder / "rec.log", count) as (recorder, pub):
        msg = Float64()
        for i in range(count):
            msg.data = float(i)
            pub.publish(msg)
        pub.wait_for_all_acked(Duration(seconds=30))
        recorder.stop(signal.SIGINT)
    decoded = read_bag(path).decoded("/bench/value")
    values = [m.data for _, m in decoded]
    if values != [float(i) for i in range(count)]:
        raise RuntimeError(f"chain-bag record lost messages: {len(values)} of {count}")
    return (count - 1) / ((decoded[-1][0] - decoded[0][0]) * 1e-9)


def record_loss_on_sigkill_s(folder: Path, trials: int = 8, rate_hz: float = 1000.0) -> float:
    """The longest span of messages (in seconds at ``rate_hz``) missing from
    the file of a recorder killed with SIGKILL at a random moment, over
    ``trials`` kills; what is kept must be a clean prefix."""
    rng = random.Random(11)
    worst = 0.0
    for trial in range(trials):
        path = folder / f"killed{trial}.mcap"
        with recording(path, folder / "rec.log", 10_000) as (recorder, pub):
            msg = Float64()
            sent = 0
            start = time.perf_counter()
            until = start + 3.0 + 2.0 * rng.random()
            while (now := time.perf_counter()) < until:
                while sent < (now - start) * rate_hz:
                    msg.data = float(sent)
                    pub.publish(msg)
                    sent += 1
                time.sleep(0.0005)
            recorder.popen.send_signal(signal.SIGKILL)
            recorder.popen.wait(10)
        values = [m.data for _, m in read_bag(path).decoded("/bench/value")]
        if values != [float(i) for i in range(len(values))]:
            raise RuntimeError("a killed recording is not a clean prefix")
        worst = max(worst, (sent - len(values)) / rate_hz)
    return worst


def run() -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        return {
            "record_messages_per_s": record_messages_per_s(folder),
            "record_loss_on_sigkill_s": record_loss_on_sigkill_s(folder),
        }
