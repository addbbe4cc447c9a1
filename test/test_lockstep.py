"""One simulation clock (chain_drive.timing, chain_drive.conductor): the
step-length rules and the lockstep gate on their own, the fixed-layout CDR
reads against rclpy's deserialisation, the recorder's send times, and the
node in lockstep over real DDS against the offline replay of the same bag,
sample for sample, at two rates."""

from __future__ import annotations

import contextlib
import functools
import math
import struct
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from chain_drive.bag import BagWriter, read_bag
from chain_drive.bag_graph import SendTimes
from chain_drive.cdr import stamp_of, vector_component
from chain_drive.compare import compare_bags
from chain_drive.conductor import LockstepTicks
from chain_drive.replay import replay
from chain_drive.scenarios import OUTPUT_TOPICS
from chain_drive.timing import CLOCK_QOS, LOCKSTEP_HISTORY, LockstepGate, StampedInput
from chain_model_py.steps import NS_PER_S, SimulationTime, Step
from geometry_msgs.msg import TwistStamped, WrenchStamped
from hypothesis import given
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .conftest import ROOT
from .ros_graph import Probe, Process, chain_bag_process, executable, ros_domain, wait_for

BAGS = ROOT / "bags"
MS = 1_000_000

# -- the step-length rules ------------------------------------------------------


def test_a_late_tick_integrates_at_most_its_limit_and_the_rest_is_lost() -> None:
    kept = SimulationTime(max_step_s=1.0, late_limit_s=1.5e-3)
    assert kept.advance(10 * MS) == Step(0.0, 0.0, "")  # the first tick
    assert kept.advance(11 * MS) == Step(1e-3, 0.0, "")
    step = kept.advance(16 * MS)  # 5 ms late: 1.5 ms integrated
    assert step.dt_s == 1.5e-3 and step.lost_s == pytest.approx(3.5e-3) and step.jump == ""
    assert kept.time_ns == 12_500_000  # the simulation's time, behind the clock by what was lost
    assert kept.behind_s(16 * MS) == pytest.approx(3.5e-3)
    assert kept.advance(17 * MS).dt_s == 1e-3
    assert kept.lost_s == pytest.approx(3.5e-3) and kept.late_ticks == 1
    # A jump: nothing across it, and the simulation's time joins the clock again.
    assert kept.advance(3000 * MS).jump.startswith("forward by")
    assert kept.time_ns == 3000 * MS and kept.jumps_forward == 1
    assert kept.advance(2000 * MS).jump.startswith("back by") and kept.jumps_back == 1


def test_a_followed_time_is_stepped_as_its_stamps_say() -> None:
    """Paced by stamps (or a lockstep clock): the step is the stamps' gap in
    whole nanoseconds divided once, the same double for every follower."""
    kept = SimulationTime(max_step_s=1.0)
    assert kept.follow(1_000_000_000).dt_s == 0.0
    assert kept.follow(1_001_500_000).dt_s == 1_500_000 / 1e9 == 0.0015
    assert kept.follow(1_002_500_000).dt_s == 0.001
    assert kept.lost_s == 0.0
    assert kept.follow(5_000_000_000).jump.startswith("forward")


def gate(await_first: bool = False) -> tuple[LockstepGate, StampedInput, list[tuple[int, float, Any]], list[int]]:
    partner = StampedInput("partner", initial=0.0)
    stepped: list[tuple[int, float, Any]] = []
    resent: list[int] = []
    time = SimulationTime(max_step_s=1.0)

    def step(t_ns: int, s: Step, previous: int | None) -> None:
        stepped.append((t_ns, s.dt_s, None if previous is None else partner.value_at(previous)))

    g = LockstepGate(time, (partner,), step, lambda: resent.append(time.time_ns), await_first)
    return g, partner, stepped, resent


def test_a_participant_steps_once_per_tick_on_its_partners_output_of_the_tick_before() -> None:
    g, partner, stepped, resent = gate()
    g.on_clock(10 * MS)
    assert stepped == [(10 * MS, 0.0, None)]  # the first tick: the initial state, waiting for nobody
    g.on_clock(11 * MS)
    assert len(stepped) == 1 and g.waiting_for == ["partner"]  # the partner's tick-10 answer has not come
    partner.offer(10 * MS, 5.0)
    partner.offer(11 * MS, 7.0)  # the partner already at the next tick: not the tick before
    g.poke()
    assert stepped[-1] == (11 * MS, 1e-3, 5.0)  # its value at 10 ms, not the newer one
    g.on_clock(11 * MS)  # the conductor repeats a tick it had no answer to
    assert len(stepped) == 2 and len(resent) == 1
    g.on_clock(12 * MS)
    assert stepped[-1] == (12 * MS, 1e-3, 7.0)  # its tick-11 answer had already come
    partner.offer(12 * MS, None)  # a rejected answer still answers, holding the value before
    g.on_clock(13 * MS)
    assert stepped[-1] == (13 * MS, 1e-3, 7.0)
    # Two topics of one partner (engine/twist and engine/joint_state) may interleave.
    partner.offer(14 * MS, 9.0)
    partner.offer(13 * MS, 8.0)
    g.on_clock(14 * MS)
    assert stepped[-1] == (14 * MS, 1e-3, 8.0)


def test_a_participant_that_needs_its_partners_first_state_waits_for_it_and_a_new_timeline_starts_afresh() -> None:
    g, partner, stepped, _ = gate(await_first=True)
    g.on_clock(10 * MS)
    assert stepped == [] and g.waiting_for == ["partner"]
    partner.offer(10 * MS, 3.0)
    g.poke()
    assert stepped == [(10 * MS, 0.0, 3.0)]  # the chain on its partners' initial states
    g.on_clock(5 * MS)  # the clock went back: a bag played again
    partner.offer(5 * MS, 4.0)
    g.poke()
    assert stepped[-1] == (5 * MS, 0.0, 4.0) and g.time.jumps_back == 1


def test_lockstep_ticks_are_the_played_instants_or_an_even_grid() -> None:
    assert list(LockstepTicks([1, 5, 9], 0, 20, None)) == [1, 5, 9]
    grid = list(LockstepTicks([], 1_000_000_000, 1_010_000_000, 1000.0))
    assert grid == [1_000_000_000 + k * MS for k in range(11)]
    assert list(LockstepTicks([], 0, 10 * MS, 300.0)) == [0, 3_333_333, 6_666_667, 10_000_000]  # rounded to the ns
    # A MHz grid over a day is counted, not built: its ticks come as they are taken.
    day = LockstepTicks([], 0, 86_400 * 1_000_000_000, 1e6)
    assert len(day) == 86_400_000_001 and next(iter(day)) == 0


# -- the fixed-layout reads -----------------------------------------------------

frames = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126), max_size=23)
values = st.floats(allow_nan=False, width=64)
stamps = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))


@given(frames, stamps, st.lists(values, min_size=6, max_size=6))
def test_stamped_vectors_read_from_their_bytes_equal_rclpys_decoding(
    frame: str, stamp: tuple[int, int], v: list[float]
) -> None:
    for msg, first, second in (
        (WrenchStamped(), "wrench.force", "wrench.torque"),
        (TwistStamped(), "twist.linear", "twist.angular"),
    ):
        msg.header.frame_id = frame
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        for vector, path in ((0, first), (1, second)):
            target = msg
            for part in path.split("."):
                target = getattr(target, part)
            for i, axis in enumerate("xyz"):
                setattr(target, axis, v[3 * vector + i])
        data = serialize_message(msg)
        assert stamp_of(data, type(msg)) == stamp[0] * 1_000_000_000 + stamp[1]
        for vector in (0, 1):
            for i, axis in enumerate("xyz"):
                assert vector_component(data, type(msg), vector, axis) == v[3 * vector + i]


@given(stamps, frames)
def test_the_stamp_of_every_stamped_type_read_here_is_rclpys(stamp: tuple[int, int], frame: str) -> None:
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = stamp
    joint = JointState(name=["a"], velocity=[1.0])
    odom = Odometry()
    for msg in (joint, odom):
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        msg.header.frame_id = frame
    for msg in (clock, joint, odom):
        assert stamp_of(serialize_message(msg), type(msg)) == stamp[0] * 1_000_000_000 + stamp[1]


def test_bytes_that_are_not_the_type_raise_rclpys_error() -> None:
    """Not little-endian CDR: rclpy decodes, and refuses what is not the type."""
    with pytest.raises(RuntimeError):
        vector_component(b"\x00\x00\x00\x00" + struct.pack("<I", 2**30), WrenchStamped, 1, "z")
    with pytest.raises(RuntimeError):
        stamp_of(b"\x01\x00", WrenchStamped)


# -- the recorder's send times ----------------------------------------------------


def test_a_message_is_logged_at_the_clock_it_was_sent_after_whatever_order_they_come_in() -> None:
    times = SendTimes()
    times.hold(50, "/early", b"e")  # sent before any clock
    times.hold(150, "/a", b"1")  # sent after clock 1, before clock 2
    assert times.ready() == []  # no clock after it yet
    times.on_clock(100, 1 * MS)
    assert times.ready() == [(0, "/early", b"e")]
    times.hold(120, "/b", b"2")  # taken late, but sent before clock 2
    times.on_clock(200, 2 * MS)
    assert times.ready() == [(1 * MS, "/b", b"2"), (1 * MS, "/a", b"1")]  # in the order they were sent
    times.hold(250, "/c", b"3")
    assert times.ready() == [] and times.ready(flush_all=True) == [(2 * MS, "/c", b"3")]


# -- sample for sample --------------------------------------------------------------


def float_bag(path: Path, samples: dict[str, list[tuple[int, float]]]) -> Path:
    with BagWriter(path) as bag:
        for topic, items in samples.items():
            for t, v in items:
                bag.write(topic, Float64(data=v), t)
    return path


def test_an_exact_comparison_needs_every_expected_sample_at_its_nanosecond(tmp_path: Path) -> None:
    expected = read_bag(float_bag(tmp_path / "e.mcap", {"/expected/x": [(10, 1.0), (20, 2.0)]}))
    same = read_bag(float_bag(tmp_path / "a.mcap", {"/x": [(10, 1.0), (15, 9.0), (20, 2.0)]}))
    late = read_bag(float_bag(tmp_path / "b.mcap", {"/x": [(10, 1.0), (21, 2.0)]}))
    off = read_bag(float_bag(tmp_path / "c.mcap", {"/x": [(10, 1.0), (20, 2.0 + 1e-9)]}))
    assert all(r.ok for r in compare_bags(expected, same, atol=0.0, rtol=0.0, exact=True))  # 15 ns not compared
    (report,) = compare_bags(expected, late, atol=0.0, rtol=0.0, exact=True)
    assert not report.ok and "1 expected samples have no actual one" in report.note
    (report,) = compare_bags(expected, off, atol=0.0, rtol=0.0, exact=True)
    assert report.mismatches == 1 and report.compared == 2
    assert all(r.ok for r in compare_bags(expected, off, atol=0.0, rtol=1e-6, exact=True))


# -- the node in lockstep over DDS ------------------------------------------------------


def run_lockstep_ride(tmp_path: Path, bag: Path, rate: str) -> Path:
    """chain_drive_node in lockstep, a recorder on sim time, and chain-bag
    play --lockstep of ``bag``'s inputs; the recording."""
    record = tmp_path / "out.mcap"
    sim = ["--ros-args", "-p", "use_sim_time:=true"]
    with ros_domain() as domain, contextlib.ExitStack() as stack:
        node = Process(
            [executable("chain_drive", "chain_drive_node"), *sim, "-p", "lockstep:=true"], domain, tmp_path / "node.log"
        )
        stack.callback(node.stop)
        recorder = chain_bag_process(domain, tmp_path / "rec.log", "record", "-o", str(record), *OUTPUT_TOPICS, *sim)
        stack.callback(recorder.stop)
        probe = Probe(domain)
        stack.callback(probe.close)
        for topic in OUTPUT_TOPICS:  # the node publishes to the outputs that have a subscriber
            wait_for(functools.partial(probe.node.count_subscribers, topic), 60, f"the recorder on {topic}")
        player = chain_bag_process(
            domain,
            tmp_path / "play.log",
            "play",
            str(bag),
            "--lockstep",
            "--rate",
            rate,
            "--topics",
            "/engine/speed",
            "/engine/torque",
            "/parameter_events",
            "--wait-for-subscribers",
            "60",
            "--clock-subscribers",
            "2",  # the node and the recorder: the recorder takes every tick's clock
        )
        stack.callback(player.stop)
        # The player waits for the node; the recorder's subscriptions are matched
        # from the node's side too before the play's first tick (its --delay of 0.5 s).
        assert player.popen.wait(120) == 0, player.output()
        assert recorder.stop() == 0, recorder.output()
        assert node.stop() == 0, node.output()
    assert "ticks/s" in player.output()
    return record


@pytest.mark.ros
@pytest.mark.parametrize("name", ["torque_sweep", "sprocket_change"])
@pytest.mark.parametrize("rate", ["1e9", "20"])
def test_a_lockstep_run_through_the_node_equals_the_offline_replay(tmp_path: Path, name: str, rate: str) -> None:
    """Every output of the node at every tick, stamped with the tick, equals
    what chain-bag replay computes from the same bag, bit for bit, as fast
    as the node goes and paced at 20 times real time; the parameter changes
    of sprocket_change applied by the conductor between ticks."""
    bag = BAGS / f"{name}.mcap"
    expected = replay(read_bag(bag))
    assert expected.ok
    recording = read_bag(run_lockstep_ride(tmp_path, bag, rate))
    for topic in OUTPUT_TOPICS:
        got = [(t, m.data) for t, m in recording.decoded(topic)]
        want = list(zip(expected.tick_ns, expected.outputs[topic.lstrip("/")], strict=True))
        assert got == want, f"{topic}: {len(got)} samples against {len(want)}"
        assert all(math.isfinite(v) for _, v in got)


def staggered_bag(path: Path) -> Path:
    """Speed from 10 s, torque from 5 ms later, a speed the limits refuse at
    10.1 s, and an expected topic at every instant (what chain-bag replay
    ticks at; its values are not what is compared)."""
    with BagWriter(path) as bag:
        for k in range(40):
            t = 10_000_000_000 + k * 5 * MS
            speed = 1e9 if k == 20 else 300.0 + k
            if k % 2 == 0:
                bag.write("/engine/speed", Float64(data=speed), t)
            else:
                bag.write("/engine/torque", Float64(data=50.0 + k), t)
            bag.write("/expected/wheel/torque", Float64(data=0.0), t)
    return path


@pytest.mark.ros
def test_a_tick_with_an_input_missing_or_refused_is_answered_as_the_replay_steps_it(tmp_path: Path) -> None:
    """The first tick has a speed and no torque yet, and one speed is beyond
    the limits: the node answers every tick (held inputs, 0 for one not come
    yet, as chain-bag replay holds them), and its outputs equal the replay's."""
    bag = staggered_bag(tmp_path / "staggered.mcap")
    expected = replay(read_bag(bag))
    recording = read_bag(run_lockstep_ride(tmp_path, bag, "1e9"))
    for topic in OUTPUT_TOPICS:
        got = [(t, m.data) for t, m in recording.decoded(topic)]
        assert got == list(zip(expected.tick_ns, expected.outputs[topic.lstrip("/")], strict=True)), topic


@pytest.mark.ros
def test_a_lockstep_play_names_a_participant_that_never_comes_in_one_line(tmp_path: Path) -> None:
    with ros_domain() as domain:
        player = chain_bag_process(
            domain,
            tmp_path / "play.log",
            "play",
            str(BAGS / "torque_sweep.mcap"),
            "--lockstep",
            "--wait-for-subscribers",
            "1",
            "--await",
            "/wheel/wrench",
            "/my/answer",
        )
        code = player.popen.wait(60)
        player.stop()
    assert code == 4
    errors = [line for line in player.output().splitlines() if "lockstep:" in line and "ticks/s" not in line]
    assert errors == ["chain-bag play: lockstep: no publisher of /wheel/wrench, /my/answer after 1 s"]
    assert "Traceback" not in player.output()


@pytest.mark.ros
def test_a_participant_that_stops_answering_ends_the_play_in_one_line(tmp_path: Path) -> None:
    """A node killed in the middle of a lockstep run: the conductor repeats
    its clock, then gives up after --answer-timeout, naming the topic and
    the tick, exit 4; no hang."""
    with ros_domain() as domain, contextlib.ExitStack() as stack:
        node = Process(
            [executable("chain_drive", "chain_drive_node"), "--ros-args", "-p", "lockstep:=true"],
            domain,
            tmp_path / "node.log",
        )
        stack.callback(node.stop)
        player = chain_bag_process(
            domain,
            tmp_path / "play.log",
            "play",
            str(BAGS / "torque_sweep.mcap"),
            "--lockstep",
            "--rate",
            "1",
            "--answer-timeout",
            "2",
            "--topics",
            "/engine/speed",
            "/engine/torque",
        )
        stack.callback(player.stop)
        probe = Probe(domain)
        stack.callback(probe.close)
        clock = probe.inbox(Clock, "/clock", CLOCK_QOS)
        # The first ticks answered, then the node is gone (the bag takes 10 s at --rate 1).
        wait_for(lambda: len(clock.messages) >= 3, 60, "the conductor's first ticks")
        # Bytes on /clock that are not a Clock: refused, the node runs on.
        garbage = probe.publisher(Clock, "/clock", CLOCK_QOS)
        wait_for(lambda: garbage.get_subscription_count() >= 1, 30, "the node on /clock")
        garbage.publish(b"\x00\x01\x00\x00\x07")
        ticks = len(clock.messages)
        wait_for(lambda: len(clock.messages) >= ticks + 3, 30, "more ticks after the garbage")
        assert node.alive()
        node.popen.kill()
        code = player.popen.wait(60)
    assert code == 4, player.output()
    errors = [line for line in player.output().splitlines() if line.startswith("chain-bag play: lockstep: no answer")]
    assert len(errors) == 1 and "/wheel/wrench" in errors[0] and "within 2 s" in errors[0]
    assert "the clock again" in player.output() and "Traceback" not in player.output()
    assert "Traceback" not in node.output()


def test_lockstep_options_without_lockstep_are_refused_in_one_line() -> None:
    for option in (["--await", "/x"], ["--tick-hz", "100"], ["--answer-timeout", "3"]):
        out = subprocess.run(
            [executable("chain_drive", "chain-bag"), "play", str(BAGS / "torque_sweep.mcap"), *option],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert out.returncode == 2 and out.stderr.strip() == f"chain-bag play: {option[0]} needs --lockstep"


@pytest.mark.ros
def test_a_sim_time_recorder_skips_bytes_on_clock_that_are_not_a_clock(tmp_path: Path) -> None:
    """Garbage on /clock costs the recorder that message, counted in one
    warning line: no traceback, and what was sent after a good clock is
    logged at its time."""
    path = tmp_path / "rec.mcap"
    with ros_domain() as domain, contextlib.ExitStack() as stack:
        recorder = chain_bag_process(
            domain,
            tmp_path / "rec.log",
            "record",
            "-o",
            str(path),
            "/probe/value",
            "--ros-args",
            "-p",
            "use_sim_time:=true",
        )
        stack.callback(recorder.stop)
        probe = Probe(domain)
        stack.callback(probe.close)
        clock = probe.publisher(Clock, "/clock", CLOCK_QOS)
        value = probe.publisher(Float64, "/probe/value", 10)
        wait_for(
            lambda: clock.get_subscription_count() >= 1 and value.get_subscription_count() >= 1, 30, "the recorder"
        )
        tick = Clock()
        tick.clock.sec = 7
        clock.publish(tick)
        clock.publish(b"\x00\x01\x00\x00\x07")
        value.publish(Float64(data=1.5))
        time.sleep(0.5)
        assert recorder.stop() == 0, recorder.output()
    assert "1 messages on /clock were not a Clock and were skipped" in recorder.output()
    assert "Traceback" not in recorder.output()
    assert [(t, m.data) for t, m in read_bag(path).decoded("/probe/value")] == [(7_000_000_000, 1.5)]


def test_an_awaited_input_keeps_at_most_a_history_of_samples_ahead() -> None:
    """A flood of samples stamped in the future does not grow without bound:
    past LOCKSTEP_HISTORY the oldest go, and the newest still answer."""
    partner = StampedInput("partner", initial=0.0)
    for k in range(3 * LOCKSTEP_HISTORY):
        partner.offer(10 * NS_PER_S + k, float(k))
    assert len(partner._samples) == LOCKSTEP_HISTORY
    assert partner.reached(10 * NS_PER_S + 3 * LOCKSTEP_HISTORY - 1)
    assert partner.value_at(20 * NS_PER_S) == float(3 * LOCKSTEP_HISTORY - 1)
