"""The bulk path against the per-message one, on every bag of bags/ and on
damaged copies: what a bag holds read through the mcap library's own
``breakup_chunk`` and decoded by rclpy one message at a time, against each
chunk walked once into arrays and the numbers decoded with numpy; and the
array replay against the simulator stepped tick by tick."""

from __future__ import annotations

import dataclasses
import math
import random
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from chain_drive.bag import Bag, BagError, BagWriter, read_bag
from chain_drive.compare import NUMERIC_TYPES
from chain_drive.replay import replay, replay_per_message
from chain_drive.scenarios import INPUT_TOPICS, OUTPUTS, RIDE_CYCLE, expected_topic, parameter_event, write_bag
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64, Int32

from .conftest import ROOT
from .ros_graph import executable

BAGS = sorted((ROOT / "bags").glob("*.mcap"))


def _damaged(path: Path, folder: Path) -> list[Path]:
    """Copies of ``path``: cut at four places, and with single bits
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
        a, b = replay(fast), replay_per_message(slow)
        assert a == b, candidate.name
        assert {t: np.array(v).tobytes() for t, v in a.outputs.items()} == {
            t: np.array(v).tobytes() for t, v in b.outputs.items()
        }, candidate.name  # the signs of zeros too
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


def _random_bag(rng: random.Random, path: Path) -> None:
    """Inputs at and between random ticks (some not finite, some beyond the
    limits), parameter changes at ticks, between them and after the last
    (limits lowered under a held input, a refused value, the ripple on),
    and expected outputs, some twice at one tick."""
    ticks = sorted(rng.sample(range(200), rng.randrange(25)))
    items: list[tuple[int, int, str, Any]] = []
    for _ in range(rng.randrange(30)):
        t = rng.choice([*ticks, rng.randrange(-5, 210)])
        value = rng.choice([rng.uniform(-400.0, 400.0), rng.uniform(-4000.0, 4000.0), math.nan, math.inf, 0.0, -0.0])
        items.append((t, 0, rng.choice(INPUT_TOPICS), Float64(data=value)))
    for _ in range(rng.randrange(4)):
        t = rng.choice([*ticks, rng.randrange(210)])
        change: dict[str, Any] = rng.choice(
            [
                {"limits.max_speed": rng.choice([100.0, 2000.0])},
                {"limits.max_torque": rng.choice([50.0, 6000.0])},
                {"driving_teeth": rng.choice([14, 16, 2])},
                {"model.chordal_ripple": rng.choice([True, False])},
            ]
        )
        items.append((t, 1, "/parameter_events", parameter_event(change, START + t * 1_000_000)))
    for t in ticks:
        for output in rng.sample(list(OUTPUTS), rng.randrange(1, len(OUTPUTS) + 1)):
            for _ in range(rng.choice([1, 1, 2])):
                items.append((t, 2, expected_topic(output), Float64(data=rng.uniform(-10.0, 10.0))))
    items.sort(key=lambda item: (item[0], item[1]))
    with BagWriter(path) as bag:
        for topic in INPUT_TOPICS:
            bag.add_topic(topic, "std_msgs/msg/Float64")
        for output in OUTPUTS:
            bag.add_topic(expected_topic(output), "std_msgs/msg/Float64")
        for t, _, topic, msg in items:
            bag.write(topic, msg, START + t * 1_000_000)


START = 10_000_000_000


def test_the_array_replay_is_the_tick_by_tick_replay_on_random_bags(tmp_path: Path) -> None:
    rng = random.Random(3)
    path = tmp_path / "random.mcap"
    for case in range(300):
        _random_bag(rng, path)
        slow, fast = read_bag(path), read_bag(path, bulk=True)
        a, b = replay(fast), replay_per_message(slow)
        assert a == b, case
        assert {t: np.array(v).tobytes() for t, v in a.outputs.items()} == {
            t: np.array(v).tobytes() for t, v in b.outputs.items()
        }, case
        assert fast.warnings == slow.warnings, case


def test_a_held_input_the_limits_refuse_steps_nothing_as_in_the_node(tmp_path: Path) -> None:
    """900 rad/s held, then limits.max_speed lowered to 100: the node steps
    nothing from that tick on, and the replay says so at each."""
    path = tmp_path / "lowered.mcap"
    with BagWriter(path) as bag:
        for topic in INPUT_TOPICS:
            bag.add_topic(topic, "std_msgs/msg/Float64")
        bag.add_topic(expected_topic("wheel/torque"), "std_msgs/msg/Float64")
        bag.write("/engine/speed", Float64(data=900.0), START)
        bag.write("/engine/torque", Float64(data=80.0), START)
        for k in range(4):
            if k == 2:
                bag.write("/parameter_events", parameter_event({"limits.max_speed": 100.0}, START + k), START + k)
            bag.write(expected_topic("wheel/torque"), Float64(data=184.8), START + k)
    for report in (replay(read_bag(path, bulk=True)), replay_per_message(read_bag(path))):
        assert (report.ticks, report.compared, len(report.tick_ns)) == (4, 4, 2)
        assert [m.split(" at ")[1][:5] for m in report.mismatches[-2:]] == ["10.00", "10.00"]
        assert all("the node steps nothing" in m and "limits.max_speed" in m for m in report.mismatches[-2:])
