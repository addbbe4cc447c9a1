"""Closed-loop graph benchmark on the wall clock (not lockstep):
chain_drive_node (coupled), engine_sim and vehicle_sim in separate
processes at 1 kHz, the two models paced by the chain, at full throttle in
first gear from rest with the clutch engaged over 1 s.  The loop's tick
rate is vehicle_sim's odometry rate seen from this process (one message a
step); the chain's lost time, late ticks and ticks that stepped on an older
answer are its diagnostics' lost_s, late_ticks and stale_partner_ticks."""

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
            chain = [
                {kv.key: kv.value for kv in s.values}
                for d in diagnostics.messages
                for s in d.status
                if s.name.startswith("chain_drive")
            ]
        finally:
            probe.close()
            for process in processes:
                process.stop()
    last = chain[-1] if chain else {}
    lost = float(last.get("lost_s", "nan"))
    return {
        "graph_ticks_per_s": rate,
        "graph_chain_lost_s": lost,
        "graph_lost_per_s": lost / (WARMUP_S + WINDOW_S),
        "graph_late_ticks": float(last.get("late_ticks", "nan")),
        "graph_stale_partner_ticks": float(last.get("stale_partner_ticks", "nan")),
    }
