"""The closed-loop graph over real DDS: chain_drive_node (coupled), engine_sim
and vehicle_sim in separate processes at 1 kHz, the regression bag's rider
played into it with chain-bag play, its outputs recorded with chain-bag
record and compared with the bag's expected outputs (the same graph run in
one process), then every process stopped with SIGINT."""

from __future__ import annotations

import contextlib
import functools
import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from chain_drive.bag import read_bag
from chain_drive.compare import series
from chain_drive.scenarios import EXPECTED_PREFIX
from motorcycle_sim.demo import graph_commands
from motorcycle_sim.regression import NAME, RIDE, write_regression_bag

from .ros_graph import Probe, Process, executable, ros_domain, wait_for

BAGS = Path(__file__).resolve().parents[1] / "bags"
BAG = BAGS / f"{NAME}.mcap"
COMPARED = ("/vehicle/speed", "/hub/speed")
"""Topics the probe waits for a subscriber on."""


def subscribed(probe: Probe, topic: str) -> bool:
    return bool(probe.node.count_subscribers(topic) >= 1)


def test_the_regression_bag_is_generated_and_current(tmp_path: Path) -> None:
    """bags/ holds what `make bags` writes from the loop today."""
    fresh = tmp_path / BAG.name
    summary = write_regression_bag(fresh)
    assert summary == json.loads((BAGS / f"{NAME}.json").read_text())
    assert [(m.topic, m.log_time_ns, m.decode()) for m in read_bag(fresh).messages] == [
        (m.topic, m.log_time_ns, m.decode()) for m in read_bag(BAG).messages
    ]
    assert BAG.stat().st_size < 300_000


@pytest.mark.ros
def test_the_graph_rides_the_regression_bag(tmp_path: Path) -> None:
    record = tmp_path / "graph.mcap"
    with ros_domain() as domain, contextlib.ExitStack() as stack:
        chain, engine, vehicle, recorder = (
            Process(cmd, domain, tmp_path / f"{name}.log")
            for name, cmd in zip(
                ("chain", "engine", "vehicle", "recorder"), graph_commands((16, 40), record), strict=True
            )
        )
        nodes = (chain, engine, vehicle)
        for process in (recorder, *nodes):
            stack.callback(process.stop)
        probe = Probe(domain)
        stack.callback(probe.close)
        for topic in ("/throttle", "/clutch", *COMPARED):
            wait_for(functools.partial(subscribed, probe, topic), 30, f"a subscriber on {topic}")
        wait_for(lambda: probe.node.count_subscribers("/throttle") >= 2, 30, "engine_sim and the recorder")
        time.sleep(0.5)
        player = Process(
            [
                executable("chain_drive", "chain-bag"),
                "play",
                str(BAG),
                "--wait-for-subscribers",
                "30",
                "--topics",
                "/throttle",
                "/clutch",
            ],
            domain,
            tmp_path / "play.log",
        )
        stack.callback(player.stop)
        assert player.popen.wait(60) == 0, player.output()
        assert recorder.stop() == 0, recorder.output()
        # Every node ends cleanly on Ctrl-C while the loop runs.
        for process in nodes:
            assert process.stop(signal.SIGINT) == 0, process.output()
            assert "Traceback" not in process.output()
    expected, actual = read_bag(BAG), read_bag(record)
    # Compared as acceleration against speed under full power once the
    # clutch has locked: that is the physics alone (power, resistance, the
    # shifts at their engine speeds), whatever time the graph lost to a
    # stalled host or to discovery, and whatever speed the launch left (the
    # slipping clutch against the chain's lash is chaotic: a tick's
    # difference there changes the speed it leaves by a few percent).
    e_t = series(expected, EXPECTED_PREFIX + "vehicle/speed")[0]
    e_x, e_v = (series(expected, EXPECTED_PREFIX + f"vehicle/{q}")[1] for q in ("distance", "speed"))
    odometry_messages = [m for m in actual.messages if m.topic == "/vehicle/odometry"]
    odometry = [m.decode() for m in odometry_messages]
    a_x = np.array([o.pose.pose.position.x for o in odometry])
    a_v = np.array([o.twist.twist.linear.x for o in odometry])
    assert len(a_x) > 1000 and np.all(np.diff(a_x) >= 0.0)
    full_power = (e_t >= e_t[0] + RIDE.launch_s + 1.0) & (e_t <= e_t[0] + RIDE.chop_s - 0.1)
    bins = np.arange(15.0, e_v[full_power].max() - 2.0, 5.0)
    assert len(bins) >= 5  # 15 m/s to the chop, through the shifts

    def acceleration_by_speed(x: np.ndarray, v: np.ndarray, keep: np.ndarray) -> np.ndarray:
        """Mean v dv/dx, m/s^2, in each 5 m/s bin of speed."""
        moving = keep & (np.gradient(x) > 0.0)
        dv_dx = np.gradient(v[moving], x[moving])
        a, speed = v[moving] * dv_dx, v[moving]
        return np.array([a[(speed >= b) & (speed < b + 5.0)].mean() for b in bins])

    expected_a = acceleration_by_speed(e_x, e_v, full_power)
    # Up to the chop, where the speed peaks.
    a_keep = (a_v >= 15.0) & (np.arange(len(a_v)) < np.argmax(a_v))
    graph_a = acceleration_by_speed(a_x, a_v, a_keep)
    error = np.max(np.abs(graph_a - expected_a) / np.abs(expected_a))
    print(f"graph: acceleration by speed under full power agrees to {100 * error:.2f} % in {len(bins)} bins")
    assert error <= 0.03
    # The loop ran at its rate: the vehicle published every tick but a few.
    ticks_t = np.array([m.log_time_ns for m in odometry_messages]) * 1e-9
    rate = (len(ticks_t) - 1) / (ticks_t[-1] - ticks_t[0])
    print(f"graph: vehicle_sim published at {rate:.0f} Hz over {ticks_t[-1] - ticks_t[0]:.1f} s")
    assert rate > 800.0
    assert RIDE.end_s - RIDE.launch_s < ticks_t[-1] - ticks_t[0]
