"""The bulk path against the per-message one, on every bag of bags/ and on
damaged copies: what a bag holds read through the mcap library's own
``breakup_chunk`` and decoded by rclpy one message at a time, against each
chunk walked once into arrays and the numbers decoded with numpy; and the
array replay against the simulator stepped tick by tick."""

from __future__ import annotations

import dataclasses
import random
import subprocess
from pathlib import Path

import numpy as np
import pytest
from chain_drive.bag import Bag, BagError, BagWriter, read_bag
from chain_drive.compare import NUMERIC_TYPES
from chain_drive.replay import replay, replay_per_message
from chain_drive.scenarios import RIDE_CYCLE, write_bag
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64, Int32

from .conftest import ROOT
from .ros_graph import executable

BAGS = sorted((ROOT / "bags").glob("*.mcap"))


def _damaged(path: Path, folder: Path) -> list[Path]:
    """Copies of ``path``: cut at three places, and with single bits
    flipped at seeded offsets (in headers, chunks, payloads alike)."""
    data = path.read_bytes()
    rng = random.Random(path.name)
    copies = []
    for i, cut in enumerate((len(data) // 3, len(data) // 2, len(data) - 40, 12)):
        copies.append((f"cut{i}", data[:cut]))
    for i in range(8):
        flipped = bytearray(data)
        at = rng.randrange(8, len(data) - 8)
        flipped[at] ^= 1 << rng.randrange(8)
        copies.append((f"flip{i}", bytes(flipped)))
    out = []
    for name, content in copies:
        target = folder / f"{path.stem}.{name}.mcap"
        target.write_bytes(content)
        out.append(target)
    return out


def _reading(bag: Bag) -> tuple[object, ...]:
    numbers = {}
    for topic, info in bag.topics.items():
        if info.type_name in NUMERIC_TYPES:
            times, values = bag.numbers(topic)
            numbers[topic] = (times.tolist(), values.tobytes())  # bytes: NaN equals NaN
    return (
        {t: (i.type_name, i.count, i.qos, i.metadata) for t, i in bag.topics.items()},
        list(bag.on(*bag.topics)),
        numbers,
        bag.warnings,
        bag.left_out,
        bag.metadata,
        (bag.start_ns, bag.end_ns),
    )


def _both(path: Path) -> tuple[object, object]:
    """Each path's reading, or the error it raises."""
    got = []
    for bulk in (False, True):
        try:
            got.append(_reading(read_bag(path, bulk=bulk)))
        except BagError as exc:
            got.append(("BagError", str(exc)))
    return got[0], got[1]


@pytest.mark.parametrize("path", BAGS, ids=lambda p: p.stem)
def test_the_bulk_reading_is_the_per_message_reading(path: Path, tmp_path: Path) -> None:
    per_message, bulk = _both(path)
    assert bulk == per_message
    for copy in _damaged(path, tmp_path):
        per_message, bulk = _both(copy)
        assert bulk == per_message, copy.name


@pytest.mark.parametrize("path", BAGS, ids=lambda p: p.stem)
def test_the_array_replay_is_the_tick_by_tick_replay(path: Path, tmp_path: Path) -> None:
    for candidate in [path, *_damaged(path, tmp_path)]:
        try:
            slow, fast = read_bag(candidate), read_bag(candidate, bulk=True)
        except BagError:
            continue
        # Bit for bit: the two paths' model evaluations are the same arithmetic.
        assert replay(fast) == replay_per_message(slow), candidate.name
        assert fast.warnings == slow.warnings, candidate.name


def test_payloads_of_another_layout_decode_one_by_one(tmp_path: Path) -> None:
    """Big-endian CDR, trailing bytes, a cut payload, an Int32: rclpy
    decides, and the bulk path agrees with it message for message."""
    path = tmp_path / "layouts.mcap"
    good = serialize_message(Float64(data=2.5))
    big_endian = b"\x00\x00\x00\x00" + np.array([3.5], dtype=">f8").tobytes()
    with BagWriter(path) as bag:
        bag.add_topic("/engine/speed", "std_msgs/msg/Float64")
        bag.add_topic("/count", "std_msgs/msg/Int32")
        for i, payload in enumerate([good, big_endian, good + b"\x00" * 4, good[:9], good, b""]):
            bag.write("/engine/speed", payload, 1_000 + i)
        bag.write("/count", Int32(data=-7), 2_000)
    per_message, bulk = _both(path)
    assert bulk == per_message
    _, values = read_bag(path, bulk=True).numbers("/engine/speed")
    assert values[:2].tolist() == [2.5, 3.5]  # the big-endian one is rclpy's 3.5
    assert read_bag(path, bulk=True).numbers("/count")[1].tolist() == [-7.0]


def test_replay_and_duty_of_a_1khz_bag_from_the_command_line(tmp_path: Path) -> None:
    """39 s of ride cycle at 1 kHz: every tick replayed and compared, every
    input instant in the duty cycle (the speed is make bench's)."""
    path = tmp_path / "ride_1khz.mcap"
    write_bag(dataclasses.replace(RIDE_CYCLE, rate_hz=1000.0), path)
    run = subprocess.run(
        [executable("chain_drive", "chain-bag"), "replay", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    assert "39000 ticks, 273000 values" in run.stdout
    duty = tmp_path / "duty.csv"
    run = subprocess.run(
        [executable("chain_drive", "chain-bag"), "duty", str(path), "-o", str(duty)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    rows = duty.read_text().splitlines()
    assert len(rows) == 1 + 39000 and rows[0] == "time_s,speed_rad_s,torque_Nm"
