"""Closed-loop graph benchmark: chain_drive_node (coupled), engine_sim and
vehicle_sim in separate processes at 1 kHz, the two models paced by the
chain, at full throttle in first gear from rest with the clutch engaged
over 1 s.  The loop's tick rate is vehicle_sim's odometry rate seen from
this process (one message a step), and the chain's lost time is its
diagnostics' lost_s."""

from __future__ import annotations

import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from motorcycle_sim.demo import graph_commands
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64

from ..ros_graph import Probe, Process, ros_domain

WARMUP_S = 3.0
WINDOW_S = 10.0


def run(out_dir: Path) -> dict[str, float]:
    with ros_domain() as domain:
        commands = graph_commands((16, 40), out_dir / "bench_graph.mcap")[:3]  # no recorder
        processes = [Process(cmd, domain, out_dir / f"bench_graph_{i}.log") for i, cmd in enumerate(commands)]
        probe = Probe(domain)
        try:
            odometry = probe.inbox(Odometry, "vehicle/odometry")
            diagnostics = probe.inbox(DiagnosticArray, "/diagnostics")
            throttle, clutch = probe.publisher(Float64, "throttle"), probe.publisher(Float64, "clutch")
            start = time.monotonic()
            counted_from = None
            while (now := time.monotonic()) < start + WARMUP_S + WINDOW_S:
                throttle.publish(Float64(data=1.0))
                clutch.publish(Float64(data=min(1.0, now - start)))
                if counted_from is None and now >= start + WARMUP_S:
                    counted_from = (now, len(odometry.messages))
                time.sleep(0.01)
            assert counted_from is not None
            rate = (len(odometry.messages) - counted_from[1]) / (time.monotonic() - counted_from[0])
            lost = [
                float(kv.value)
                for d in diagnostics.messages
                for s in d.status
                if s.name.startswith("chain_drive")
                for kv in s.values
                if kv.key == "lost_s"
            ]
        finally:
            probe.close()
            for process in processes:
                process.stop()
    return {"graph_ticks_per_s": rate, "graph_chain_lost_s": max(lost, default=float("nan"))}
