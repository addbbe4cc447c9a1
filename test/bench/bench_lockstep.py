"""Lockstep benchmark: ticks per second, and where a tick's time goes.

- the floor: a conductor in this process and one or three participants
  that only answer each clock (test/bench/echo.py): one round trip across
  processes per tick, transport and executor and nothing else;
- chain_drive_node in lockstep, conducted by chain-bag play over
  torque_sweep at 1 kHz;
- the closed-loop graph in lockstep (chain_drive_node coupled, engine_sim,
  vehicle_sim), conducted by chain-bag play over the 16/40 regression bag,
  without and with chain-bag record on sim time.

The ticks per second are chain-bag play's own count; the model's share is
the steps' cost measured in one process (bench_core's figures)."""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

import rclpy
from chain_drive.conductor import Conductor
from motorcycle_sim.demo import graph_commands
from motorcycle_sim.regression import lockstep_play_args
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from ..ros_graph import Process, executable, ros_domain, wait_for

ROOT = Path(__file__).resolve().parents[2]
FLOOR_TICKS = 5000


def floor(out_dir: Path, participants: int) -> float:
    """Ticks per second of a conductor and ``participants`` echoes."""
    topics = [f"/echo{i}" for i in range(participants)]
    with ros_domain() as domain:
        echoes = [
            Process([sys.executable, "-m", "test.bench.echo", t], domain, out_dir / f"bench_echo{i}.log")
            for i, t in enumerate(topics)
        ]
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        node = Node("bench_conductor", context=context)
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        try:
            conductor = Conductor(node, lambda s: executor.spin_once(timeout_sec=max(s, 0.0)), topics)
            conductor.wait_for_participants(60.0)
            wait_for(lambda: conductor.clock_pub.get_subscription_count() >= participants, 60, "the echoes")
            time.sleep(1.0)
            start = time.perf_counter()
            for k in range(1, FLOOR_TICKS + 1):
                conductor.tick(1_000_000_000 + k * 1_000_000)
            return FLOOR_TICKS / (time.perf_counter() - start)
        finally:
            node.destroy_node()
            context.try_shutdown()
            for echo in echoes:
                echo.stop()


def played_rate(output: str) -> float:
    found = re.search(r"lockstep: (\d+) of (\d+) ticks in [\d.]+ s \((\d+) ticks/s\)", output)
    if found is None or found.group(1) != found.group(2):
        raise RuntimeError(f"the lockstep play did not finish: {output[-500:]}")
    return float(found.group(3))


def play(domain: int, out_dir: Path, args: list[str]) -> float:
    """chain-bag play ARGS as fast as the graph goes: its ticks per second."""
    player = Process(
        [executable("chain_drive", "chain-bag"), *args, "--rate", "1e9"], domain, out_dir / "bench_lockstep_play.log"
    )
    player.popen.wait(600)
    player.stop()
    return played_rate(player.output())


def node_lockstep(out_dir: Path) -> float:
    with ros_domain() as domain:
        lockstep = ["--ros-args", "-p", "use_sim_time:=true", "-p", "lockstep:=true"]
        node = Process(
            [executable("chain_drive", "chain_drive_node"), *lockstep], domain, out_dir / "bench_lockstep_node.log"
        )
        try:
            bag = str(ROOT / "bags" / "torque_sweep.mcap")
            return play(
                domain,
                out_dir,
                ["play", bag, "--lockstep", "--tick-hz", "1000", "--topics", "/engine/speed", "/engine/torque"],
            )
        finally:
            node.stop()


def graph_lockstep(out_dir: Path, record: bool) -> float:
    with ros_domain() as domain:
        (out_dir / "bench_lockstep_graph.mcap").unlink(missing_ok=True)
        commands = graph_commands((16, 40), out_dir / "bench_lockstep_graph.mcap", lockstep=True)
        processes = [
            Process(cmd, domain, out_dir / f"bench_lockstep_graph{i}.log")
            for i, cmd in enumerate(commands if record else commands[:3])
        ]
        try:
            time.sleep(3.0)  # the recorder's subscriptions (the player waits for the nodes)
            return play(domain, out_dir, lockstep_play_args(ROOT / "bags" / "closed_loop_launch.mcap"))
        finally:
            for process in reversed(processes):
                process.stop()


def run(out_dir: Path) -> dict[str, float]:
    return {
        "lockstep_floor_1_ticks_per_s": floor(out_dir, 1),
        "lockstep_floor_3_ticks_per_s": floor(out_dir, 3),
        "lockstep_node_ticks_per_s": node_lockstep(out_dir),
        "lockstep_graph_ticks_per_s": graph_lockstep(out_dir, record=False),
        "lockstep_graph_recorded_ticks_per_s": graph_lockstep(out_dir, record=True),
    }
