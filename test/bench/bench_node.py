"""Node benchmark: chain_drive_node at 1 kHz, fed at 1 kHz from this process,
in kinematic mode and in coupled mode with a cush drive.

Tick times come from the stamps of wheel/wrench (the node's clock at each
tick); latency is from publishing a speed sample here to receiving the
first wheel/speed that reflects it (each sample is distinct; the wheel
speed is the engine speed times the ratio, or in coupled mode the hub
speed sent, which is that too); CPU is the node's user+system time over
the window, from /proc.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from std_msgs.msg import Float64

from ..ros_graph import Process, executable, ros_domain

RATIO = 16 / 40
WARMUP_S = 3.0
WINDOW_S = 10.0


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(out_dir: Path, coupled: bool = False) -> dict[str, float]:
    """The figures, with keys prefixed ``coupled_`` in coupled mode."""
    with ros_domain() as domain:
        prefix = os.environ.get("BENCH_NODE_PREFIX", "").split()
        mode = ["--ros-args", "-p", "drive.mode:=coupled", "-p", "drive.cush_stiffness:=5000.0"] if coupled else []
        node = Process(
            [*prefix, executable("chain_drive", "chain_drive_node"), *mode],
            domain,
            out_dir / ("bench_node_coupled.log" if coupled else "bench_node.log"),
        )
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        probe = Node("bench_probe", context=context)
        executor = EventsExecutor(context=context)
        executor.add_node(probe)
        sent: dict[int, float] = {}
        latencies: list[float] = []
        stamps: list[int] = []
        measuring = threading.Event()

        def on_speed(msg: Float64) -> None:
            now = time.perf_counter()
            k = round((msg.data / RATIO - 100.0) * 1000.0)
            t0 = sent.pop(k, None)
            if t0 is not None and measuring.is_set():
                latencies.append(now - t0)

        def on_wrench(msg: WrenchStamped) -> None:
            if measuring.is_set():
                stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

        probe.create_subscription(Float64, "wheel/speed", on_speed, 10)
        probe.create_subscription(WrenchStamped, "wheel/wrench", on_wrench, 10)
        pub_speed = probe.create_publisher(Float64, "engine/speed", 10)
        pub_torque = probe.create_publisher(Float64, "hub/speed" if coupled else "engine/torque", 10)
        stop = threading.Event()

        def feed() -> None:
            """Distinct speed samples at 1 kHz, on a fixed schedule."""
            k = 0
            next_t = time.perf_counter()
            while not stop.is_set():
                k += 1
                sent[k] = time.perf_counter()
                pub_speed.publish(Float64(data=100.0 + k * 1e-3))
                pub_torque.publish(Float64(data=(100.0 + k * 1e-3) * RATIO if coupled else 80.0))
                next_t += 0.001
                delay = next_t - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                if k % 1000 == 0:
                    for old in [s for s in sent if s < k - 1000]:
                        sent.pop(old, None)

        feeder = threading.Thread(target=feed, daemon=True)
        spinner = threading.Thread(target=lambda: _spin(executor, context), daemon=True)
        spinner.start()
        feeder.start()
        try:
            time.sleep(WARMUP_S)
            cpu0, wall0 = _cpu_seconds(node.popen.pid), time.perf_counter()
            measuring.set()
            time.sleep(WINDOW_S)
            measuring.clear()
            cpu1, wall1 = _cpu_seconds(node.popen.pid), time.perf_counter()
        finally:
            stop.set()
            feeder.join()
            node.stop()
            context.try_shutdown()
            spinner.join(timeout=5)
            probe.destroy_node()
    periods_ms = np.diff(np.array(stamps, dtype=np.int64)) * 1e-6
    lat_ms = np.array(latencies) * 1e3
    ticks_per_s = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9) if len(stamps) > 1 else 0.0
    key = "coupled_" if coupled else ""
    return {
        f"{key}node_ticks_per_s": float(ticks_per_s),
        f"{key}node_period_p50_ms": float(np.percentile(periods_ms, 50)),
        f"{key}node_period_p99_ms": float(np.percentile(periods_ms, 99)),
        f"{key}node_latency_p50_ms": float(np.percentile(lat_ms, 50)),
        f"{key}node_latency_p99_ms": float(np.percentile(lat_ms, 99)),
        f"{key}node_cpu_percent": float(100.0 * (cpu1 - cpu0) / (wall1 - wall0)),
    }


def _spin(executor: Executor, context: Context) -> None:
    while context.ok():
        try:
            executor.spin_once(timeout_sec=0.1)
        except Exception:
            if context.ok():
                raise
