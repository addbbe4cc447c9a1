"""The bulk chunk walk against the mcap library's ``breakup_chunk`` on
random chunks of every kind of record, whole, cut and overwritten: the same
messages, the same channel and schema records, and wherever the library
raises, the same exception with the same text. The oracle is the library."""

from __future__ import annotations

import random
import struct
from typing import Any

import pytest
from chain_drive.bag_columns import chunk_rows
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk


def _library(data: bytes) -> tuple[Any, ...]:
    try:
        records = breakup_chunk(Chunk("", data, 0, 0, 0, len(data)))
    except Exception as exc:  # the library's own, whatever it is
        return ("raises", type(exc).__name__, str(exc))
    messages = [
        (m.channel_id, m.sequence, m.log_time, m.publish_time, m.data) for m in records if isinstance(m, Message)
    ]
    return ("reads", messages, [r for r in records if not isinstance(r, Message)])


def _bulk(data: bytes) -> tuple[Any, ...]:
    try:
        rows, others = chunk_rows(data)
    except Exception as exc:  # compared with the library's
        return ("raises", type(exc).__name__, str(exc))
    messages = [
        (
            int(rows.channel[i]),
            int(rows.sequence[i]),
            int(rows.log_time_ns[i]),
            int(rows.publish_time_ns[i]),
            rows.buffer[int(rows.offset[i]) : int(rows.offset[i]) + int(rows.size[i])],
        )
        for i in range(len(rows))
    ]
    return ("reads", messages, others)


def _message(rng: random.Random, payload: int, length: int | None = None) -> bytes:
    big = rng.random() < 0.1  # times past 2^63 as well
    fields = struct.pack(
        "<HIQQ",
        rng.randrange(4),
        rng.randrange(1 << 32),
        rng.randrange(1 << 64) if big else rng.randrange(1 << 61),
        rng.randrange(1 << 64) if big else rng.randrange(1 << 61),
    )
    body = fields + rng.randbytes(payload)
    return struct.pack("<BQ", 5, len(body) if length is None else length) + body


def _channel(rng: random.Random) -> bytes:
    body = struct.pack("<HH", rng.randrange(4), 1)
    for text in ("/engine/speed", "cdr"):
        body += struct.pack("<I", len(text)) + text.encode()
    body += struct.pack("<I", 0)
    return struct.pack("<BQ", 4, len(body)) + body


def _schema(rng: random.Random) -> bytes:
    body = struct.pack("<H", 1)
    for text in ("std_msgs/msg/Float64", "ros2msg"):
        body += struct.pack("<I", len(text)) + text.encode()
    body += struct.pack("<I", 7) + b"float64"
    return struct.pack("<BQ", 3, len(body)) + body


def _chunk(rng: random.Random) -> bytes:
    parts: list[bytes] = []
    for _ in range(rng.randrange(0, 40)):
        kind = rng.random()
        if kind < 0.55:  # a run of one layout, as a bag of Float64 topics has
            payload = rng.choice([0, 5, 12, 12, 30])
            parts.extend(_message(rng, payload) for _ in range(rng.choice([1, 2, 9, 30])))
        elif kind < 0.65:
            parts.append(_channel(rng))
        elif kind < 0.7:
            parts.append(_schema(rng))
        elif kind < 0.82:  # an unknown record, some of a message's length
            length = rng.choice([0, 5, 22, 34, 1 << 63, (1 << 64) - 1])
            parts.append(struct.pack("<BQ", rng.choice([0x0A, 7, 0x80]), length) + bytes(min(length, 40)))
        else:  # a message whose length field lies
            length = rng.choice([0, 5, 21, 22, 23, 34, 500, (1 << 63) + 22, (1 << 64) - 1])
            parts.append(_message(rng, rng.choice([0, 12]), length))
    data = b"".join(parts)
    if data and rng.random() < 0.5:
        data = data[: rng.randrange(len(data))]
    if data and rng.random() < 0.3:
        damaged = bytearray(data)
        damaged[rng.randrange(len(damaged))] = rng.randrange(256)
        data = bytes(damaged)
    return data


@pytest.mark.parametrize("seed", range(4))
def test_the_bulk_walk_is_breakup_chunk_on_any_chunk(seed: int) -> None:
    rng = random.Random(seed)
    for case in range(1500):
        data = _chunk(rng)
        assert _bulk(data) == _library(data), (seed, case, data[-80:].hex())


def test_records_of_every_kind_in_one_chunk() -> None:
    """A run, one-off messages between channel and schema records, a
    message of no payload and a cut last record."""
    rng = random.Random(9)
    head = [_schema(rng), _channel(rng), *(_message(rng, 12) for _ in range(20)), _message(rng, 0), _channel(rng)]
    data = b"".join([*head, *(_message(rng, 30) for _ in range(3)), _message(rng, 12)[:-3]])
    bulk, library = _bulk(data), _library(data)
    assert bulk == library
    assert len(bulk[1]) == 25 and [type(r) for r in bulk[2]] == [Schema, Channel, Channel]
