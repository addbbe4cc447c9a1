"""Faults in bags and in the files the tools write: real MCAP files damaged
by real byte edits, a recorder killed with SIGKILL, a recording into a full
tmpfs, and options given values they must refuse.  The oracles are the
messages the tests publish or write themselves, or the mcap library's own
reading of the undamaged file, never chain_drive's reader."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import random
import signal
import struct
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import lz4.frame  # type: ignore[import-untyped]  # no stubs; a dependency of mcap
import pytest
from chain_drive import bag_cli
from chain_drive.bag import FLUSH_INTERVAL_S, BagError, BagWriter, read_bag
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Float64, String

from chain_model_py import cli as model_cli

from .conftest import ROOT, installed
from .ros_graph import Probe, chain_bag_process, executable, ros_domain, ros_env, wait_for

BAGS = ROOT / "bags"


def chain_bag(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [executable("chain_drive", "chain-bag"), *args], capture_output=True, text=True, timeout=timeout, check=False
    )


def chain_model(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [installed("chain-model"), *args], cwd=ROOT, capture_output=True, text=True, timeout=60, check=False
    )


def lines(stderr: str) -> list[str]:
    """The lines on standard error, none of them from a traceback."""
    assert "Traceback" not in stderr, stderr
    return stderr.strip().splitlines()


def mcap_messages(path: Path) -> Counter[tuple[int, bytes]]:
    """Log time and payload of every message, as the mcap library reads them."""
    with open(path, "rb") as f:
        return Counter((m.log_time, m.data) for _, _, m in make_reader(f, validate_crcs=True).iter_messages())


def ours(path: Path) -> Counter[tuple[int, bytes]]:
    return Counter((m.log_time_ns, m.data) for m in read_bag(path).messages)


def chunks(path: Path) -> list[Chunk]:
    with open(path, "rb") as f:
        return [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]


@pytest.fixture(scope="module")
def chunked(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The torque sweep in small chunks, so that damage hits one of many."""
    path = tmp_path_factory.mktemp("chunked") / "sweep.mcap"
    source = read_bag(BAGS / "torque_sweep.mcap")
    with BagWriter(path, chunk_bytes=8192) as out:
        for topic in source.topics.values():
            out.add_topic(topic.name, topic.type_name)
        for m in source.messages:
            out.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
    return path


def test_a_chunk_that_fails_its_crc_is_damage_to_every_command(chunked: Path, tmp_path: Path) -> None:
    whole = mcap_messages(chunked)
    middle = chunks(chunked)[len(chunks(chunked)) // 2]
    lost = Counter((r.log_time, r.data) for r in breakup_chunk(middle) if isinstance(r, Message))
    data = bytearray(chunked.read_bytes())
    data[data.find(middle.data) + len(middle.data) // 2] ^= 0x10
    damaged = tmp_path / "flipped.mcap"
    damaged.write_bytes(data)

    # Exactly the damaged chunk is left out; the chunks after it still read.
    assert ours(damaged) == whole - lost
    info = chain_bag("info", str(damaged))
    assert info.returncode == 3
    assert len(lines(info.stderr)) == 1 and "damaged chunks" in info.stderr
    for command in (["replay", str(damaged)], ["compare", str(BAGS / "torque_sweep.mcap"), str(damaged)]):
        out = chain_bag(*command)
        # 1 when the gap shows as a mismatch, 3 when it does not: never a clean 0.
        assert out.returncode in (1, 3), out.stdout
        assert "damaged chunks" in out.stderr and len(lines(out.stderr)) == 1
    play = chain_bag("play", str(damaged), "--rate", "50", "--delay", "0", "--topics", "/engine/speed")
    assert play.returncode == 3 and "damaged chunks" in play.stderr
    lines(play.stderr)
    duty = chain_bag("duty", str(damaged), "-o", str(tmp_path / "duty.csv"))
    assert duty.returncode == 3 and "damaged chunks" in duty.stderr and len(lines(duty.stderr)) == 2  # + "wrote"

    fixed = tmp_path / "fixed.mcap"
    out = chain_bag("reindex", str(damaged), "-o", str(fixed))
    assert out.returncode == 3, out.stderr
    with open(fixed, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.chunk_indexes and summary.statistics
    assert summary.statistics.message_count == sum((whole - lost).values())
    assert mcap_messages(fixed) == whole - lost
    assert chain_bag("info", str(fixed)).returncode == 0


def test_random_damage_never_changes_what_is_read(chunked: Path, tmp_path: Path) -> None:
    """Bit flips anywhere and cuts at any length: what is read is a part of
    the original messages, and all of them when there is no warning.  A flip
    anywhere but in a record's opcode or length loses at most the messages
    of the chunk it is in: the chunk's own header fields included, and the
    first chunk, which holds every schema and channel record (the summary
    repeats them)."""
    original = chunked.read_bytes()
    whole = mcap_messages(chunked)
    records = _records(original)
    chunk_records = [(start, end) for opcode, start, end in records if opcode == Opcode.CHUNK]
    assert len(chunk_records) > 10
    rng = random.Random(7)
    path = tmp_path / "damaged.mcap"

    def read(data: bytes) -> tuple[Counter[tuple[int, bytes]], list[str]] | None:
        path.write_bytes(data)
        try:
            bag = read_bag(path)
        except BagError:
            return None  # the magic itself was hit
        found = Counter((m.log_time_ns, m.data) for m in bag.messages)
        assert found <= whole
        if not bag.warnings:
            assert found == whole
        return found, bag.warnings

    for cut in [rng.randrange(len(original)) for _ in range(40)]:
        result = read(original[:cut])
        assert result is None or result[1], cut
    # Random bits over the whole file, and every byte of two chunks' header
    # fields (times, sizes, CRC, compression, data length).
    first, middle = chunk_records[0][0] + 9, chunk_records[len(chunk_records) // 2][0] + 9
    flips = [rng.randrange(len(original)) for _ in range(200)] + [
        *range(first, first + 48),
        *range(middle, middle + 48),
    ]
    for offset in flips:
        result = read(_flip(original, offset, rng.randrange(8)))
        hit = next(((opcode, start, end) for opcode, start, end in records if start <= offset < end), None)
        if result is None or (hit is not None and offset < hit[1] + 9):
            continue  # framing: what follows cannot be found, and is left out with a warning
        lost = _chunk_messages(original[hit[1] : hit[2]]) if hit is not None and hit[0] == Opcode.CHUNK else Counter()
        assert whole - lost <= result[0], offset


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, start, end) of every record of an MCAP file, framed by the
    spec (an opcode byte and a little-endian length), not by our reader."""
    out = []
    offset = len(MCAP0_MAGIC)
    while offset < len(data) - len(MCAP0_MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, offset)
        out.append((opcode, offset, offset + 9 + length))
        offset += 9 + length
    return out


def _chunk_messages(record: bytes) -> Counter[tuple[int, bytes]]:
    """The messages of one chunk record, as the mcap library reads them."""
    # The first record only: the reader would go on to look for a second.
    chunk = next(iter(StreamReader(io.BytesIO(record), skip_magic=True, emit_chunks=True).records))
    assert isinstance(chunk, Chunk)
    return Counter((r.log_time, r.data) for r in breakup_chunk(chunk) if isinstance(r, Message))


def _flip(data: bytes, offset: int, bit: int) -> bytes:
    damaged = bytearray(data)
    damaged[offset] ^= 1 << bit
    return bytes(damaged)


def _unframeable(path: Path) -> Path:
    """A bag whose second record claims to be 2^56 bytes long."""
    data = bytearray((BAGS / "torque_sweep.mcap").read_bytes())
    header_length = int.from_bytes(data[9:17], "little")
    data[8 + 9 + header_length + 8] = 0x01  # the top byte of the next record's length
    path.write_bytes(data)
    return path


def _non_utf8_topic(path: Path) -> Path:
    """An unchunked bag whose channel's topic name is not UTF-8."""
    with open(path, "wb") as f:
        w = Writer(f, use_chunking=False)
        w.start(profile="ros2", library="test")
        schema = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        channel = w.register_channel("/topic_xx", "cdr", schema)
        for i in range(10):
            w.add_message(channel, i, serialize_message(Float64(data=float(i))), i)
        w.finish()  # type: ignore[no-untyped-call]
    path.write_bytes(path.read_bytes().replace(b"/topic_xx", b"/topic_\xff\xfe"))
    return path


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _folder(path: Path) -> Path:
    path.mkdir()
    return path


# What docs/bags.md promises: 2 and one line for a file that is not a regular
# one; 3 for the readable part of a damaged bag, 1 for a replay that found
# nothing to replay in it.
DAMAGED_CODES = {"info": 3, "replay": 1, "play": 3}
REFUSED_CODES = {"info": 2, "replay": 2, "play": 2}


@pytest.mark.parametrize(
    ("make", "codes"),
    [(_unframeable, DAMAGED_CODES), (_non_utf8_topic, DAMAGED_CODES), (_fifo, REFUSED_CODES), (_folder, REFUSED_CODES)],
)
def test_files_that_are_not_whole_bags(tmp_path: Path, make: Callable[[Path], Path], codes: dict[str, int]) -> None:
    path = make(tmp_path / "input.mcap")
    for command in (["info", str(path)], ["replay", str(path)], ["play", str(path), "--delay", "0"]):
        out = chain_bag(*command, timeout=30)  # a FIFO must not wait for a writer
        assert out.returncode == codes[command[0]], (command, out.stderr)
        assert len(lines(out.stderr)) >= 1
        if out.returncode == 2:
            assert len(lines(out.stderr)) == 1 and str(path) in out.stderr


def _mixed_bag(path: Path) -> dict[str, int]:
    """A bag another writer made with three payloads that are not Float64,
    a torque topic of the wrong type and a parameter event that does not
    decode; returns what it holds per topic."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        f64 = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        text = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        event = w.register_schema("rcl_interfaces/msg/ParameterEvent", "ros2msg", b"")
        speed = w.register_channel("/engine/speed", "cdr", f64)
        torque = w.register_channel("/engine/torque", "cdr", text)
        params = w.register_channel("/parameter_events", "cdr", event)
        expected = w.register_channel("/expected/wheel/speed", "cdr", f64)
        for i in range(50):
            t = 10_000_000_000 + i * 20_000_000
            good = serialize_message(Float64(data=100.0))
            w.add_message(speed, t, good if i % 17 else b"\x00\x01\x00\x00\x01", t)
            w.add_message(torque, t, serialize_message(String(data="fifty")), t)
            w.add_message(expected, t + 10_000_000, serialize_message(Float64(data=40.0)), t)
        w.add_message(params, 10_500_000_000, b"\x00\x01\x00\x00\xff\xff\xff\xff", 10_500_000_000)
        w.finish()  # type: ignore[no-untyped-call]
    return {"undecodable speed": 3, "torque": 50, "events": 1}


def test_payloads_that_do_not_decode_and_topics_of_the_wrong_type(tmp_path: Path) -> None:
    path = tmp_path / "mixed.mcap"
    held = _mixed_bag(path)
    info = chain_bag("info", str(path))
    assert info.returncode == 3
    assert f"{held['undecodable speed']} messages on /engine/speed do not decode" in info.stderr
    replay = chain_bag("replay", str(path))
    assert replay.returncode in (1, 3)
    warnings = lines(replay.stderr)
    assert any(f"{held['undecodable speed']} messages on /engine/speed" in w for w in warnings)
    assert any("/engine/torque is std_msgs/msg/String" in w and f"{held['torque']} messages" in w for w in warnings)
    assert any("/parameter_events do not decode" in w for w in warnings)
    play = chain_bag("play", str(path), "--rate", "20", "--delay", "0")
    assert play.returncode == 3
    assert "/engine/speed do not decode" in play.stderr and "/parameter_events do not decode" in play.stderr
    lines(play.stderr)
    compare = chain_bag("compare", str(path), str(path), "--time-offset", "0")
    # /engine/torque is not a number in the actual bag either: a mismatch, not a crash.
    assert compare.returncode == 1
    lines(compare.stderr)


def test_play_goes_on_when_the_node_it_sets_parameters_on_is_absent(tmp_path: Path) -> None:
    bag = BAGS / "sprocket_change.mcap"
    with open(bag, "rb") as f:
        events = sum(1 for _ in make_reader(f).iter_messages(topics=["/parameter_events"]))
    assert events > 1
    with ros_domain() as domain:
        player = chain_bag_process(domain, tmp_path / "play.log", "play", str(bag), "--rate", "20", "--delay", "0")
        try:
            assert player.popen.wait(120) == 0, player.output()
        finally:
            player.stop()
    log = player.output()
    assert log.count("is not offered") == 1, log
    assert f"skipped {events} parameter changes for /chain_drive" in log


def _publish(pub: object, values: range, pause: float = 0.0) -> None:
    for i in values:
        pub.publish(Float64(data=float(i)))  # type: ignore[attr-defined]
        if pause:
            time.sleep(pause)


def _deep() -> QoSProfile:
    return QoSProfile(  # type: ignore[no-untyped-call]
        history=HistoryPolicy.KEEP_LAST, depth=10_000, reliability=ReliabilityPolicy.RELIABLE
    )


def test_a_recorder_killed_with_sigkill_keeps_all_but_the_last_moments(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    with ros_domain() as domain:
        recorder = chain_bag_process(domain, tmp_path / "rec.log", "record", "-o", str(path), "/probe/value")
        probe = Probe(domain)
        try:
            pub = probe.publisher(Float64, "/probe/value", _deep())
            wait_for(lambda: pub.get_subscription_count() > 0, 15, "the recorder")
            _publish(pub, range(500))
            # Quiet for longer than the flush interval: the first 500 must reach the disk.
            time.sleep(FLUSH_INTERVAL_S + 1.5)
            _publish(pub, range(500, 1000), pause=0.002)
            recorder.popen.send_signal(signal.SIGKILL)
            recorder.popen.wait(10)
        finally:
            recorder.stop()
            probe.close()
    bag = read_bag(path)
    values = [m.data for _, m in bag.decoded("/probe/value")]
    assert values == [float(i) for i in range(len(values))]  # a clean prefix, in order
    assert len(values) >= 500
    assert bag.warnings  # a recording never closed says so
    out = chain_bag("reindex", str(path))
    assert out.returncode == 3, out.stderr
    with open(path, "rb") as f:
        assert make_reader(f, validate_crcs=True).get_summary() is not None
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        again: list[Any] = [reader.deserialize(raw, conn.msgtype) for conn, _, raw in reader.messages()]
    assert [m.data for m in again] == values
    assert chain_bag("info", str(path)).returncode == 0


@contextlib.contextmanager
def small_tmpfs(folder: Path, size: str) -> Iterator[Path]:
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True, check=False
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


def test_recording_into_a_full_disk_keeps_what_was_written(tmp_path: Path) -> None:
    rng = random.Random(3)
    with small_tmpfs(tmp_path / "small", "64k") as disk, ros_domain() as domain:
        path = disk / "full.mcap"
        recorder = chain_bag_process(domain, tmp_path / "rec.log", "record", "-o", str(path), "/probe/value")
        probe = Probe(domain)
        sent: list[float] = []
        try:
            pub = probe.publisher(Float64, "/probe/value", _deep())
            wait_for(lambda: pub.get_subscription_count() > 0, 15, "the recorder")
            # Random values, which do not compress, at a rate that makes each
            # chunk a fraction of the disk: it fills in a few seconds.
            while recorder.alive() and len(sent) < 50_000:
                for _ in range(10):
                    sent.append(rng.random())
                    pub.publish(Float64(data=sent[-1]))
                time.sleep(0.01)
            code = recorder.popen.wait(30)
        finally:
            recorder.stop()
            probe.close()
        assert code == 2
        (error,) = lines(recorder.output())[-1:]
        assert str(path) in error and "No space left on device" in error
        values = [m.data for _, m in read_bag(path).decoded("/probe/value")]
    assert values and values == sent[: len(values)]


def test_tools_name_the_file_they_cannot_write(tmp_path: Path) -> None:
    missing = tmp_path / "no" / "such" / "folder"
    for args in (
        ["map", "--csv", str(missing / "m.csv")],
        ["map", "--png", str(missing / "m.png")],
        ["map", "--csv", "/dev/full"],
    ):
        out = chain_model(*args)
        assert out.returncode == 2
        (line,) = lines(out.stderr)
        assert args[-1] in line and "cannot write" in line
    out = chain_bag("record", "-o", str(missing / "r.mcap"))
    assert out.returncode == 2 and str(missing / "r.mcap") in out.stderr and len(lines(out.stderr)) == 1
    with small_tmpfs(tmp_path / "small", "16k") as disk:
        out = chain_model("map", "--speeds", "0:1000:200", "--torques", "1:200:200", "--csv", str(disk / "big.csv"))
        assert out.returncode == 2 and "No space left on device" in out.stderr
        assert not list(disk.iterdir())  # no truncated map that would read as a smaller one


BAD_NUMBERS = ["-1", "nan", "inf", "-inf", "x", "1e400"]


@pytest.mark.parametrize(
    ("command", "option", "values"),
    [
        (["play", "b.mcap"], "--rate", ["0", "1e-9", *BAD_NUMBERS]),
        (["play", "b.mcap"], "--delay", ["1e12", *BAD_NUMBERS]),
        (["play", "b.mcap"], "--wait-for-subscribers", ["0", "1e12", *BAD_NUMBERS]),
        (["play", "b.mcap"], "--clock-subscribers", ["0", "1.5", *BAD_NUMBERS]),
        (["compare", "a.mcap", "b.mcap"], "--atol", BAD_NUMBERS),
        (["compare", "a.mcap", "b.mcap"], "--rtol", BAD_NUMBERS),
        (["compare", "a.mcap", "b.mcap"], "--window", ["1e12", *BAD_NUMBERS]),
        (["compare", "a.mcap", "b.mcap"], "--min-coverage", ["1.5", *BAD_NUMBERS]),
        (["compare", "a.mcap", "b.mcap"], "--time-offset", ["nan", "inf", "x", "1e400"]),
        (["play", "b.mcap"], "--topics", ["bad topic", "/a//b", "1abc"]),
    ],
)
def test_chain_bag_refuses_bad_option_values(
    command: list[str], option: str, values: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    for value in values:
        assert bag_cli.main([*command, f"{option}={value}"]) == 2, (option, value)
        (line,) = lines(capsys.readouterr().err)
        assert option in line or "TOPIC" in line, line


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["map", "--speeds", "0:inf:3", "--csv", "m.csv"], "finite"),
        (["map", "--speeds", "0:1000:10000000", "--csv", "m.csv"], "at most"),
        (["map", "--speeds", "0:1000:5000", "--torques", "1:200:5000", "--csv", "m.csv"], "at most"),
        (["map", "--kind", "teeth", "--speeds", "1:1000:500", "--csv", "m.csv"], "more than"),
        (["map", "--driving-range", "3..100000", "--csv", "m.csv"], "<= 120"),
        (["select", "--final-drive-ratio", "2..inf", "--duty", "d.csv"], "finite"),
        (["select", "--final-drive-ratio", "2..3", "--driven", "8..1000000000", "--duty", "d.csv"], "<= 150"),
    ],
)
def test_chain_model_refuses_grids_that_cannot_fit(
    args: list[str], says: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert model_cli.main(args) == 2
    (line,) = lines(capsys.readouterr().err)
    assert says in line


def test_a_damaged_first_chunk_is_not_the_whole_bag(chunked: Path, tmp_path: Path) -> None:
    original = chunked.read_bytes()
    whole = mcap_messages(chunked)
    first = chunks(chunked)[0]
    lost = Counter((r.log_time, r.data) for r in breakup_chunk(first) if isinstance(r, Message))
    damaged = tmp_path / "first.mcap"
    damaged.write_bytes(_flip(original, original.find(first.data) + len(first.data) // 2, 4))
    kept = whole - lost
    assert ours(damaged) == kept and sum(kept.values()) > 0.9 * sum(whole.values())
    info = chain_bag("info", str(damaged), "--json")
    assert info.returncode == 3 and json.loads(info.stdout)["message_count"] == sum(kept.values())

    # In place, the damaged chunk (which another tool might yet recover)
    # would be gone: refused, the file untouched.
    before = damaged.read_bytes()
    refused = chain_bag("reindex", str(damaged))
    assert refused.returncode == 2
    (line,) = lines(refused.stderr)
    assert str(damaged) in line and "-o" in line
    assert damaged.read_bytes() == before
    fixed = tmp_path / "fixed.mcap"
    out = chain_bag("reindex", str(damaged), "-o", str(fixed))
    assert out.returncode == 3, out.stderr
    assert mcap_messages(fixed) == kept
    assert damaged.read_bytes() == before


def test_an_lz4_frame_is_not_decompressed_past_its_chunk(tmp_path: Path) -> None:
    """A chunk whose lz4 frame stores no size and expands to 256 MiB while
    the chunk claims a few KiB: damage, found without taking the memory."""
    source = tmp_path / "lz4.mcap"
    with BagWriter(source, compression=CompressionType.LZ4, chunk_bytes=4096) as w:
        for i in range(2000):
            w.write("/engine/speed", Float64(data=float(i)), 1_000_000_000 + i * 1_000_000)
    compressor = lz4.frame.LZ4FrameCompressor()
    zeros = bytes(16 * 2**20)
    bomb = compressor.begin() + b"".join(compressor.compress(zeros) for _ in range(16)) + compressor.flush()
    assert lz4.frame.get_frame_info(bomb)["content_size"] == 0  # no size stored
    with open(source, "rb") as f:
        records = list(StreamReader(f, emit_chunks=True).records)
    chunk_list = [r for r in records if isinstance(r, Chunk)]
    victim = chunk_list[2]
    builder = RecordBuilder()
    for record in records:
        if isinstance(record, DataEnd):
            break
        (dataclasses.replace(record, data=bomb) if record is victim else record).write(builder)
    DataEnd(0).write(builder)
    Footer(0, 0, 0).write(builder)
    damaged = tmp_path / "bomb.mcap"
    damaged.write_bytes(MCAP0_MAGIC + builder.end() + MCAP0_MAGIC)  # type: ignore[no-untyped-call]
    lost = Counter((r.log_time, r.data) for r in breakup_chunk(victim) if isinstance(r, Message))

    def info(path: Path) -> tuple[subprocess.CompletedProcess[str], int]:
        """chain-bag info --json, and its peak memory in KiB (measured by a
        parent of its own, whose children are this one alone)."""
        out = subprocess.run(
            [sys.executable, "-c", PEAK_MEMORY, executable("chain_drive", "chain-bag"), "info", str(path), "--json"],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        *warnings, peak = out.stderr.strip().splitlines()
        return subprocess.CompletedProcess(out.args, out.returncode, out.stdout, "\n".join(warnings)), int(peak)

    clean, clean_peak = info(source)
    assert clean.returncode == 0
    out, peak = info(damaged)
    assert out.returncode == 3
    (line,) = lines(out.stderr)
    assert "damaged chunks" in line
    assert json.loads(out.stdout)["message_count"] == 2000 - sum(lost.values())
    assert peak < clean_peak + 64 * 1024, (peak, clean_peak)


PEAK_MEMORY = (
    "import resource, subprocess, sys; code = subprocess.run(sys.argv[1:]).returncode; "
    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); sys.exit(code)"
)


def test_replay_refuses_inputs_the_node_refuses(tmp_path: Path) -> None:
    """Inputs that are not finite or beyond the limits, as the node refuses
    them: left out with a count, the last good input held."""
    source = read_bag(BAGS / "torque_sweep.mcap")
    speeds = [m.log_time_ns for m in source.on("/engine/speed")]
    bad = {"/engine/speed": [math.nan, math.inf, 1e9], "/engine/torque": [-math.inf, 1e9]}
    path = tmp_path / "bad_inputs.mcap"
    with BagWriter(path) as w:
        for info in source.topics.values():
            w.add_topic(info.name, info.type_name)
        for m in source.messages:
            w.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
        for k, (topic, values) in enumerate(bad.items()):
            for j, value in enumerate(values):
                # A nanosecond after a good input, long before the next tick.
                w.write(topic, Float64(data=value), speeds[len(speeds) // 8 * (1 + j + 3 * k)] + 1)
    out = chain_bag("replay", str(path))
    assert out.returncode == 3, out.stdout + out.stderr
    warnings = lines(out.stderr)
    assert len(warnings) == 2
    for topic, values in bad.items():
        assert any(f"{len(values)} inputs on {topic} refused" in w for w in warnings), warnings
    assert "mismatch" not in out.stdout


def test_reindex_writes_only_a_file_it_can_name(tmp_path: Path) -> None:
    """-o empty, a folder or a FIFO: one line, exit 2, and nothing written
    or changed anywhere; a write error names the target, not a partial file."""
    source = tmp_path / "ride.mcap"
    source.write_bytes((BAGS / "torque_sweep.mcap").read_bytes())
    (tmp_path / "folder").mkdir()
    fifo = _fifo(tmp_path / "pipe.mcap")
    listing = sorted(tmp_path.rglob("*"))
    for output in ["", ".", "folder", "folder/", str(tmp_path / "folder") + "/", "missing/", str(fifo)]:
        out = subprocess.run(
            [executable("chain_drive", "chain-bag"), "reindex", str(source), "-o", output],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=30,
            check=False,
        )
        assert out.returncode == 2, (output, out.stderr)
        assert len(lines(out.stderr)) == 1, output
        assert sorted(tmp_path.rglob("*")) == listing, output
        assert source.read_bytes() == (BAGS / "torque_sweep.mcap").read_bytes()
    target = tmp_path / "no" / "such" / "out.mcap"
    out = chain_bag("reindex", str(source), "-o", str(target))
    assert out.returncode == 2
    (line,) = lines(out.stderr)
    assert str(target) in line and "partial" not in line


def test_compare_counts_a_nan_sample_as_a_mismatch(tmp_path: Path) -> None:
    expected, actual = tmp_path / "expected.mcap", tmp_path / "actual.mcap"
    times = [1_000_000_000 + i * 20_000_000 for i in range(100)]
    with BagWriter(expected) as w:
        for t in times:
            w.write("/expected/wheel/speed", Float64(data=40.0), t)
    with BagWriter(actual) as w:
        for i, t in enumerate(times):
            w.write("/wheel/speed", Float64(data=math.nan if i == 50 else 40.0), t)
    out = chain_bag("compare", str(expected), str(actual))
    assert out.returncode == 1, out.stdout
    assert "MISMATCH" in out.stdout and "1 of 100 samples off" in out.stdout
    lines(out.stderr)


@contextlib.contextmanager
def steady_publisher(domain: int, topic: str, period_s: float) -> Iterator[list[float]]:
    """A publisher that never pauses for long: ``period_s`` between messages
    until the block ends.  Yields the values sent so far (a growing list)."""
    probe = Probe(domain)
    sent: list[float] = []
    done = threading.Event()
    pub = probe.publisher(Float64, topic, _deep())

    def run() -> None:
        while not done.is_set():
            sent.append(float(len(sent)))
            pub.publish(Float64(data=sent[-1]))
            time.sleep(period_s)

    try:
        wait_for(lambda: pub.get_subscription_count() > 0, 15, "the recorder")
        thread = threading.Thread(target=run, daemon=True)
        thread.start()
        yield sent
    finally:
        done.set()
        probe.close()


@pytest.mark.parametrize("signals", [[signal.SIGINT], [signal.SIGTERM], [signal.SIGTERM, signal.SIGINT]])
def test_record_stops_on_a_signal_while_a_publisher_keeps_sending(tmp_path: Path, signals: list[int]) -> None:
    """At 50 Hz, never quiet for long: the signal still ends the recording,
    with everything sent before it; a second signal ends it at once, and the
    file is still finished."""
    path = tmp_path / "steady.mcap"
    with ros_domain() as domain:
        recorder = chain_bag_process(domain, tmp_path / "rec.log", "record", "-o", str(path), "/probe/value")
        try:
            with steady_publisher(domain, "/probe/value", 0.02) as sent:
                time.sleep(1.5)
                before = len(sent)
                for sig in signals:
                    recorder.popen.send_signal(sig)
                code = recorder.popen.wait(10)
        finally:
            recorder.stop()
    assert code == 0, recorder.output()
    values = [m.data for _, m in read_bag(path).decoded("/probe/value")]
    assert values == sent[: len(values)]  # a clean prefix of what was sent
    if len(signals) == 1:
        assert len(values) >= before  # what DDS had before the signal is in the file
    with open(path, "rb") as f:
        assert make_reader(f, validate_crcs=True).get_summary() is not None  # finished, not cut


@pytest.mark.parametrize("kind", ["fifo", "folder", "device", "existing", "empty", "slash"])
def test_record_writes_only_a_new_regular_file(tmp_path: Path, kind: str) -> None:
    """A FIFO, a folder or a device as the output is refused at once, and
    an existing file is not overwritten (rosbag2 refuses an existing output
    too): one line, exit 2, nothing touched."""
    existing = tmp_path / "kept.mcap"
    existing.write_bytes((BAGS / "torque_sweep.mcap").read_bytes())
    output = {
        "fifo": str(_fifo(tmp_path / "pipe.mcap")),
        "folder": str(_folder(tmp_path / "folder.mcap")),
        "device": "/dev/null",
        "existing": str(existing),
        "empty": "",
        "slash": str(tmp_path / "new") + "/",
    }[kind]
    listing = sorted(tmp_path.rglob("*"))
    with ros_domain() as domain:
        out = subprocess.run(
            [executable("chain_drive", "chain-bag"), "record", "-o", output, "/probe/value"],
            env=ros_env(domain),
            capture_output=True,
            text=True,
            timeout=30,  # a FIFO must not wait for a reader, nor the recorder run on
            check=False,
        )
    assert out.returncode == 2, out.stderr
    (line,) = lines(out.stderr)
    assert output in line
    assert sorted(tmp_path.rglob("*")) == listing
    assert existing.read_bytes() == (BAGS / "torque_sweep.mcap").read_bytes()
