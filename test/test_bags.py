"""Bags: rosbag2-compatible writing checked by two independent readers,
foreign bags read by ours, damaged files, the regression bags (deterministic
replay through the model, and through the running node)."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from chain_drive.bag import BagError, BagWriter, message_definition, read_bag
from chain_drive.replay import replay
from chain_drive.scenarios import SCENARIOS
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from chain_model_py import ChainParams

from .conftest import ROOT
from .ros_graph import Probe, chain_bag_process, executable, ros_domain, wait_for

BAGS = ROOT / "bags"


def run_cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [executable("chain_drive", "chain-bag"), *args], capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bags") / "small.mcap"
    with BagWriter(path) as bag:
        for i in range(100):
            bag.write(
                "/wheel/torque",
                Float64(data=i * 0.5),
                1_000_000_000 + i * 10_000_000,
                1_000_000_000 + i * 10_000_000 - 1000,
            )
    return path


def test_written_bag_layout_is_rosbag2s(small_bag: Path) -> None:
    with open(small_bag, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None
        assert header.profile == "ros2"
        (schema,) = summary.schemas.values()
        assert schema.name == "std_msgs/msg/Float64" and schema.encoding == "ros2msg"
        assert schema.data.decode() == message_definition("std_msgs/msg/Float64")
        (channel,) = summary.channels.values()
        assert channel.message_encoding == "cdr"
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        qos = channel.metadata["offered_qos_profiles"]
        assert "reliability: reliable" in qos and "history: keep_last" in qos
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert "rosbag2" in metadata
        assert "topics_with_message_count" in metadata["rosbag2"]["serialized_metadata"]


def test_mcap_ros2_decoder_reads_our_bag(small_bag: Path) -> None:
    with open(small_bag, "rb") as f:
        values = [
            (m.log_time, msg.data)
            for _, _, m, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
        ]
    assert values[3] == (1_030_000_000, 1.5)
    assert len(values) == 100


def test_rosbags_reads_our_bag(small_bag: Path) -> None:
    with AnyReader([small_bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        decoded: list[tuple[int, Any]] = [
            (ts, reader.deserialize(raw, conn.msgtype)) for conn, ts, raw in reader.messages()
        ]
        rows = [(ts, msg.data) for ts, msg in decoded]
        assert reader.connections[0].topic == "/wheel/torque"
    assert rows[99] == (1_990_000_000, 49.5)


def test_schema_of_nested_type_has_its_dependencies() -> None:
    text = message_definition("sensor_msgs/msg/JointState")
    assert "\nMSG: std_msgs/Header\n" in text and "\nMSG: builtin_interfaces/Time\n" in text
    assert "=" * 80 in text


def foreign_bag(path: Path, truncate: float | None = None) -> Path:
    """A bag as another writer makes it: zstd chunks, a type we do not have
    installed, a rosbag2 metadata record."""
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD, chunk_size=4096)
        w.start(profile="ros2", library="rosbag2.jazzy")
        gizmo = w.register_schema("gizmo_msgs/msg/Gizmo", "ros2msg", b"float64 spin\nstring label\n")
        f64 = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        c_gizmo = w.register_channel("/gizmo", "cdr", gizmo, {"offered_qos_profiles": "", "topic_type_hash": ""})
        c_speed = w.register_channel("/engine/speed", "cdr", f64, {"offered_qos_profiles": "", "topic_type_hash": ""})
        for i in range(500):
            w.add_message(c_gizmo, i * 1000, b"\x00\x01\x00\x00" + bytes(12), i * 1000, i)
            w.add_message(c_speed, i * 1000, serialize_message(Float64(data=float(i))), i * 1000, i)
        w.add_metadata("rosbag2", {"serialized_metadata": "rosbag2_bagfile_information: {version: 9}"})
        w.finish()
    if truncate is not None:
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * truncate)])
    return path


def test_foreign_bag_with_unknown_types(tmp_path: Path) -> None:
    bag = read_bag(foreign_bag(tmp_path / "foreign.mcap"))
    assert not bag.warnings
    assert {t.name: (t.type_name, t.count) for t in bag.topics.values()} == {
        "/gizmo": ("gizmo_msgs/msg/Gizmo", 500),
        "/engine/speed": ("std_msgs/msg/Float64", 500),
    }
    assert "rosbag2" in bag.metadata
    seventh: Any = bag.decoded("/engine/speed")[7][1]
    assert seventh.data == 7.0
    with pytest.raises(BagError, match="not installed"):
        next(bag.on("/gizmo")).decode()
    out = run_cli("info", str(tmp_path / "foreign.mcap"), "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert set(info) == {"topics", "duration_s", "message_count"}
    assert info["message_count"] == 1000
    assert {"name": "/gizmo", "type": "gizmo_msgs/msg/Gizmo", "count": 500} in info["topics"]


def test_truncated_bag_keeps_what_precedes_the_damage(tmp_path: Path) -> None:
    path = foreign_bag(tmp_path / "cut.mcap", truncate=0.6)
    bag = read_bag(path)
    assert bag.warnings and "truncated" in bag.warnings[0]
    speeds = [m.data for _, m in bag.decoded("/engine/speed")]
    assert 0 < len(speeds) < 500
    assert speeds == [float(i) for i in range(len(speeds))]  # a clean prefix
    out = run_cli("info", str(path))
    assert out.returncode == 3
    assert len(out.stderr.strip().splitlines()) == 1 and "warning" in out.stderr


@pytest.mark.parametrize("content", [b"", b"not a bag at all", b"\x89MCAP0\r\n"])
def test_not_a_bag(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(content)
    out = run_cli("info", str(path))
    assert out.returncode in (2, 3)
    assert len(out.stderr.strip().splitlines()) == 1
    assert run_cli("info", str(tmp_path / "missing.mcap")).returncode == 2


def test_regression_bags_are_generated_and_current(tmp_path: Path) -> None:
    """bags/ is what `make bags` writes from the scenario definitions today."""
    out = run_cli("generate", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads((BAGS / "summary.json").read_text())
    for scenario in SCENARIOS:
        fresh, kept = read_bag(tmp_path / f"{scenario.name}.mcap"), read_bag(BAGS / f"{scenario.name}.mcap")
        # Decoded, not byte for byte: CDR leaves the padding of nested messages undefined.
        assert [(m.topic, m.log_time_ns, m.decode()) for m in fresh.messages] == [
            (m.topic, m.log_time_ns, m.decode()) for m in kept.messages
        ], scenario.name
    assert sum(p.stat().st_size for p in BAGS.glob("*.mcap")) < 2_000_000


@pytest.mark.parametrize("name", [s.name for s in SCENARIOS])
def test_deterministic_replay(name: str) -> None:
    report = replay(read_bag(BAGS / f"{name}.mcap"))
    assert report.ok, report.mismatches
    assert report.compared == 7 * report.ticks


def test_replay_detects_a_changed_model() -> None:
    report = replay(read_bag(BAGS / "torque_sweep.mcap"), ChainParams.from_values({"efficiency.c": 98.0}))
    assert not report.ok


def test_compare_exits_1_on_a_mismatch() -> None:
    out = run_cli("compare", str(BAGS / "torque_sweep.mcap"), str(BAGS / "sprocket_change.mcap"))
    assert out.returncode == 1
    assert "MISMATCH" in out.stdout


def test_play_names_the_missing_subscribers_when_the_wait_runs_out(small_bag: Path, tmp_path: Path) -> None:
    """The probe takes /clock and nobody /wheel/torque: the wait runs out on
    that topic alone, once the probe's subscription is matched, and the
    player says so and plays anyway, the clock reaching the probe."""
    with ros_domain() as domain:
        probe = Probe(domain)
        clock = probe.inbox(Clock, "/clock", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        args = ["play", str(small_bag), "--clock", "--rate", "10", "--delay", "0"]
        player = chain_bag_process(
            domain, tmp_path / "play.log", *args, "--wait-for-subscribers", "5", "--clock-subscribers", "1"
        )
        try:
            assert player.popen.wait(60) == 0, player.output()
        finally:
            player.stop()
            probe.close()
    assert re.search(r"playing anyway after 5 s: /wheel/torque has 0 of 1 subscribers$", player.output(), re.M)
    assert len(clock.messages) == 100, "every instant's clock reached the probe"


@pytest.mark.parametrize("value", ["0", "-1", "1.5", "two"])
def test_play_refuses_a_bad_clock_subscriber_count(small_bag: Path, value: str) -> None:
    out = run_cli("play", str(small_bag), "--clock-subscribers", value)
    assert out.returncode == 2
    assert "--clock-subscribers" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_record_finishes_the_file_on_sigterm(tmp_path: Path) -> None:
    with ros_domain() as domain:
        path = tmp_path / "rec.mcap"
        recorder = chain_bag_process(domain, tmp_path / "rec.log", "record", "-o", str(path), "/probe/value")
        probe = Probe(domain)
        try:
            # As deep as the burst: a KEEP_LAST writer drops its oldest samples
            # unacknowledged when full, as a recorder stalled on a busy host leaves them.
            pub = probe.publisher(Float64, "/probe/value", 2000)
            wait_for(lambda: pub.get_subscription_count() > 0, 15, "the recorder")
            for i in range(2000):
                pub.publish(Float64(data=float(i)))
                if i % 100 == 0:
                    time.sleep(0.01)
            time.sleep(1.0)
            assert recorder.stop(signal.SIGTERM) == 0
        finally:
            recorder.stop()
            probe.close()
    bag = read_bag(path)
    values = [m.data for _, m in bag.decoded("/probe/value")]
    assert values == [float(i) for i in range(2000)]  # none lost, in order
    # One host clock: each was sent before it was received, and sent in order.
    sent = [m.publish_time_ns for m in bag.messages]
    assert all(m.publish_time_ns <= m.log_time_ns for m in bag.messages)
    assert sent == sorted(sent)
