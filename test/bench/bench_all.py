"""`make bench`: run every benchmark, print the figures, write out/bench.json.

Figures, not pass/fail: speed is reported, never asserted in tests.
"""

from __future__ import annotations

import json
import os
import platform
import sys
from pathlib import Path

from . import (
    bench_bags,
    bench_core,
    bench_fleet,
    bench_flood,
    bench_fmu,
    bench_graph,
    bench_lockstep,
    bench_node,
    bench_startup,
)

TARGETS = {
    "startup_chain_drive_s": ("<=", 1.5, "s"),
    "startup_chain_drive_cush_s": ("<=", 1.5, "s"),
    "startup_engine_sim_s": ("<=", 1.5, "s"),
    "startup_vehicle_sim_s": ("<=", 1.5, "s"),
    "import_chain_drive_node_s": ("", 0.0, "s"),
    "import_engine_sim_s": ("", 0.0, "s"),
    "scalar_step_us": ("<=", 3.0, "us"),
    "coupled_step_us": ("<=", 100.0, "us"),
    "coupled_cush_step_us": ("<=", 100.0, "us"),
    "numpy_points_per_s": (">=", 20e6, "points/s"),
    "array_path_ratio": ("<=", 1.5, "x"),
    "node_ticks_per_s": (">=", 995.0, "ticks/s"),
    "node_period_p50_ms": ("", 1.0, "ms"),
    "node_period_p99_ms": ("<=", 1.5, "ms"),
    "node_latency_p50_ms": ("", 1.0, "ms"),
    "node_latency_p99_ms": ("<=", 2.0, "ms"),
    "node_cpu_percent": ("<=", 50.0, "% core"),
    "coupled_node_ticks_per_s": (">=", 995.0, "ticks/s"),
    "coupled_node_period_p99_ms": ("<=", 1.5, "ms"),
    "coupled_node_latency_p99_ms": ("<=", 2.0, "ms"),
    "coupled_node_cpu_percent": ("<=", 50.0, "% core"),
    "graph_ticks_per_s": ("", 0.0, "ticks/s"),
    "graph_chain_lost_s": ("", 0.0, "s"),
    "graph_lost_per_s": ("", 0.0, "s/s"),
    "graph_stale_partner_ticks": ("", 0.0, "ticks"),
    "graph_late_ticks": ("", 0.0, "ticks"),
    "lockstep_floor_1_ticks_per_s": ("", 0.0, "ticks/s"),
    "lockstep_floor_3_ticks_per_s": ("", 0.0, "ticks/s"),
    "lockstep_node_ticks_per_s": (">=", 1000.0, "ticks/s"),
    "lockstep_graph_ticks_per_s": (">=", 1000.0, "ticks/s"),
    "lockstep_graph_recorded_ticks_per_s": (">=", 250.0, "ticks/s"),
    "replay_realtime_factor": (">=", 100.0, "x"),
    "duty_realtime_factor": (">=", 100.0, "x"),
    "mcap_iteration_realtime_factor": ("", 0.0, "x"),
    "replay_over_mcap_iteration": ("<=", 1.0, "x"),
    "duty_over_mcap_iteration": ("<=", 1.0, "x"),
    "sweep_drag_case_s": ("", 0.0, "s"),
    "sweep_cases_per_s_1_worker": ("", 0.0, "cases/s"),
    "sweep_cases_per_s_2_workers": ("", 0.0, "cases/s"),
    "sweep_cluster_start_s": ("", 0.0, "s"),
    "sweep_10000_drag_cases_64_cores_min": ("", 0.0, "min"),
    "fmu_kinematic_step_us": ("<=", 1000.0, "us"),
    "fmu_coupled_step_us": ("<=", 1000.0, "us"),
    "record_messages_per_s": ("", 0.0, "msg/s"),
    "record_loss_on_sigkill_s": ("<=", 1.0, "s"),
    "flood_base_ticks_per_s": ("", 0.0, "ticks/s"),
    "flood_ticks_per_s": ("", 0.0, "ticks/s"),
    "flood_diag_gap_max_s": ("", 0.0, "s"),
    "flood_rss_before_MB": ("", 0.0, "MiB"),
    "flood_rss_end_MB": ("", 0.0, "MiB"),
    "flood_rss_peak_MB": ("", 0.0, "MiB"),
    "flood_node_cpu_percent": ("", 0.0, "% core"),
    "flood_sent_speed": ("", 0.0, "msg"),
    "flood_sent_nan": ("", 0.0, "msg"),
    "flood_sent_joint": ("", 0.0, "msg"),
    "flood_sent_huge_joint": ("", 0.0, "msg"),
    "flood_in_speed_hz": ("", 0.0, "Hz"),
    "flood_in_torque_hz": ("", 0.0, "Hz"),
    "flood_in_joint_hz": ("", 0.0, "Hz"),
    "flood_rejected_per_s": ("", 0.0, "1/s"),
    "flood_window_s": ("", 0.0, "s"),
}


def main() -> int:
    out = Path(__file__).resolve().parents[2] / "out"
    out.mkdir(exist_ok=True)
    cores = os.sched_getaffinity(0)
    results: dict[str, float] = {}
    results.update(bench_startup.run(out))
    # The node on one core and its feeder on the other.
    results.update(bench_node.run(out))
    results.update(bench_node.run(out, coupled=True))
    results.update(bench_graph.run(out))
    results.update(bench_lockstep.run(out))
    results.update(bench_flood.run(out))
    results.update(bench_bags.run())
    results.update(bench_fleet.run())
    results.update(bench_fmu.run())
    os.sched_setaffinity(0, {min(cores)})  # the model's figures are for one core
    results.update(bench_core.run())
    (out / "bench.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    for key, value in results.items():
        op, target, unit = TARGETS.get(key, ("", float("nan"), ""))
        met = (value <= target) if op == "<=" else (value >= target) if op == ">=" else None
        verdict = "" if met is None else (f"  target {op} {target:g}: " + ("met" if met else "MISSED"))
        print(f"{key:<24} {value:14.4g} {unit:<9}{verdict}")
    print(f"wrote {out / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
