"""A bag's fixed-layout messages in bulk: each chunk's records walked once
into arrays, and the std_msgs numbers decoded for a whole topic at once.

The walk gives, for every byte string, what the mcap library's
``breakup_chunk`` gives: the same messages, the same channel and schema
records, and an exception wherever it raises one (a record cut short). Runs
of message records of one length, the usual layout of a bag whose topics
are all ``std_msgs/Float64``, are read through one numpy view each; any
other record takes one step of the library's rules.
"""

from __future__ import annotations

import functools
import io
import struct
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Channel, McapRecord, Schema

RECORD_PREFIX = struct.Struct("<BQ")
"""A record's opcode and length, before its body."""
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_PREFIX_BYTES = RECORD_PREFIX.size
_FIELDS_BYTES = 22  # a message's channel, sequence, log and publish time
# A run is looked for only past this many steps since the last short one:
# a numpy view costs what a few steps do.
_RUN_MIN = 8
_PROBE_MAX = 1 << 16

# A topic's payload decoded in bulk: CDR little-endian, the encapsulation
# header, then the one field at offset 4 (the header's length, the field's
# alignment). Any other payload goes through rclpy, one by one.
CDR_LE_HEADER = b"\x00\x01\x00\x00"
NUMBER_LAYOUTS: dict[str, np.dtype[np.generic]] = {
    f"std_msgs/msg/{name}": np.dtype(code)
    for name, code in (
        ("Float64", "<f8"),
        ("Float32", "<f4"),
        ("Int8", "i1"),
        ("Int16", "<i2"),
        ("Int32", "<i4"),
        ("Int64", "<i8"),
        ("UInt8", "u1"),
        ("UInt16", "<u2"),
        ("UInt32", "<u4"),
        ("UInt64", "<u8"),
    )
}
"""The single-number messages (``data``) whose payloads decode in bulk."""


class Rows(NamedTuple):
    """Message records as arrays, in file order; ``offset`` and ``size``
    locate each payload in ``buffer``. The times are the records' own
    unsigned 64-bit fields."""

    buffer: bytes
    channel: npt.NDArray[np.uint16]
    sequence: npt.NDArray[np.uint32]
    log_time_ns: npt.NDArray[np.uint64]
    publish_time_ns: npt.NDArray[np.uint64]
    offset: npt.NDArray[np.int64]
    size: npt.NDArray[np.int64]

    def __len__(self) -> int:  # the row count, not the tuple's
        return int(self.channel.size)


_ROW_TYPES = (np.uint16, np.uint32, np.uint64, np.uint64, np.int64, np.int64)


@functools.cache
def _run_view(stride: int) -> np.dtype[np.void]:
    """Message records of ``stride`` bytes each, seen as one structured array."""
    return np.dtype(
        {
            "names": ["opcode", "length", "channel", "sequence", "log", "publish"],
            "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8"],
            "offsets": [0, 1, 9, 11, 15, 23],
            "itemsize": stride,
        }
    )


def _rows(buffer: bytes, parts: list[tuple[npt.NDArray[np.generic], ...]]) -> Rows:
    columns = [
        np.concatenate([p[i] for p in parts]).astype(kind, copy=False) if parts else np.empty(0, dtype=kind)
        for i, kind in enumerate(_ROW_TYPES)
    ]
    return Rows(buffer, *columns)


def _singles(single: list[tuple[int, int, int, int, int, int]]) -> tuple[npt.NDArray[np.generic], ...]:
    return tuple(np.array(c, dtype=kind) for c, kind in zip(zip(*single, strict=True), _ROW_TYPES, strict=True))


def _field(data: bytes, pos: int, n: int, fmt: struct.Struct) -> int:
    """A field at ``pos`` as ReadDataStream reads it: EndOfFile at the end,
    struct's own error for a field cut short."""
    if pos >= n:
        raise EndOfFile()
    (value,) = fmt.unpack(data[pos : pos + fmt.size])
    return int(value)


def _skipped(pos: int, n: int, count: int) -> int:
    """Where ReadDataStream.read(count) leaves a stream at ``pos``: nothing
    for 0, BytesIO's OverflowError past its ssize_t, EndOfFile at the end,
    the rest for a negative count, what there is for a long one."""
    if count == 0:
        return pos
    if count >= _SSIZE_LIMIT:
        io.BytesIO().read(count)  # raises the library's OverflowError
    if pos >= n:
        raise EndOfFile()
    return n if count < 0 else min(pos + count, n)


_SSIZE_LIMIT = 1 << 63


def chunk_rows(data: bytes) -> tuple[Rows, list[McapRecord]]:
    """A chunk's records (decompressed, CRC already checked): its messages
    as rows and its channel and schema records; where ``breakup_chunk``
    raises, the same exception."""
    n = len(data)
    pos = 0
    parts: list[tuple[npt.NDArray[np.generic], ...]] = []
    single: list[tuple[int, int, int, int, int, int]] = []
    others: list[McapRecord] = []
    since_short = _RUN_MIN
    probe = _RUN_MIN
    while pos < n:
        if n - pos >= _PREFIX_BYTES:
            opcode, length = RECORD_PREFIX.unpack_from(data, pos)
        else:
            opcode, length = data[pos], _field(data, pos + 1, n, _U64)
        stride = _PREFIX_BYTES + length
        if opcode == Opcode.MESSAGE and length >= _FIELDS_BYTES and since_short >= _RUN_MIN:
            count = min((n - pos) // stride, probe)
            if count > 1:
                view = np.ndarray((count,), dtype=_run_view(stride), buffer=data, offset=pos)
                same = (view["opcode"] == Opcode.MESSAGE) & (view["length"] == length)
                run = count if bool(same.all()) else int(np.argmin(same))
                if run > 1:
                    if single:
                        parts.append(_singles(single))
                        single = []
                    head = view[:run]
                    parts.append(
                        (
                            head["channel"],
                            head["sequence"],
                            head["log"],
                            head["publish"],
                            pos + stride * np.arange(run, dtype=np.int64) + (_PREFIX_BYTES + _FIELDS_BYTES),
                            np.full(run, length - _FIELDS_BYTES, dtype=np.int64),
                        )
                    )
                    pos += run * stride
                    probe = min(probe * 4, _PROBE_MAX) if run == count else _RUN_MIN
                    continue
            since_short = 0
            probe = _RUN_MIN
        pos = _step(data, pos + _PREFIX_BYTES, n, opcode, length, single, others)
        since_short += 1
    if single:
        parts.append(_singles(single))
    return _rows(data, parts), others


def _step(
    data: bytes,
    pos: int,
    n: int,
    opcode: int,
    length: int,
    single: list[tuple[int, int, int, int, int, int]],
    others: list[McapRecord],
) -> int:
    """One record's body at ``pos`` read by the library's rules; the position after it."""
    if opcode == Opcode.MESSAGE:
        channel = _field(data, pos, n, _U16)
        sequence = _field(data, pos + 2, n, _U32)
        log_time = _field(data, pos + 6, n, _U64)
        publish_time = _field(data, pos + 14, n, _U64)
        pos += _FIELDS_BYTES
        end = _skipped(pos, n, length - _FIELDS_BYTES)
        single.append((channel, sequence, log_time, publish_time, pos, end - pos))
        return end
    if opcode in (Opcode.CHANNEL, Opcode.SCHEMA):
        # Rare, and parsed by the library itself, from where it stands.
        buffer = io.BytesIO(data)
        buffer.seek(pos)
        stream = ReadDataStream(buffer)
        others.append(Channel.read(stream) if opcode == Opcode.CHANNEL else Schema.read(stream))
        return pos + stream.count
    return _skipped(pos, n, length)


def loose_rows(channel: int, sequence: int, log_time: int, publish_time: int, data: bytes) -> Rows:
    """A message record outside any chunk, as one row."""
    return _rows(data, [_singles([(channel, sequence, log_time, publish_time, 0, len(data))])])


def joined(parts: list[Rows]) -> Rows:
    """Rows of many chunks as one, their buffers joined."""
    if not parts:
        return _rows(b"", [])
    if len(parts) == 1:
        return parts[0]
    bases = np.cumsum([0, *(len(p.buffer) for p in parts[:-1])], dtype=np.int64)
    offsets = [p.offset + base for p, base in zip(parts, bases, strict=True)]
    return Rows(
        b"".join(p.buffer for p in parts),
        np.concatenate([p.channel for p in parts]),
        np.concatenate([p.sequence for p in parts]),
        np.concatenate([p.log_time_ns for p in parts]),
        np.concatenate([p.publish_time_ns for p in parts]),
        np.concatenate(offsets),
        np.concatenate([p.size for p in parts]),
    )


def canonical_numbers(
    buffer: bytes, offset: npt.NDArray[np.int64], size: npt.NDArray[np.int64], layout: np.dtype[np.generic]
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """Which payloads have the one CDR layout of a single-number message,
    and their numbers as float64 (a payload without that layout: 0.0)."""
    whole = len(CDR_LE_HEADER) + layout.itemsize
    raw = np.frombuffer(buffer, dtype=np.uint8)
    fits = size == whole
    starts = offset[fits]
    header = raw[starts[:, None] + np.arange(len(CDR_LE_HEADER))]
    fits[fits] = (header == np.frombuffer(CDR_LE_HEADER, dtype=np.uint8)).all(axis=1)
    starts = offset[fits] + len(CDR_LE_HEADER)
    payload = raw[starts[:, None] + np.arange(layout.itemsize)]
    values = np.zeros(offset.size, dtype=np.float64)
    values[fits] = np.ascontiguousarray(payload).view(layout).ravel().astype(np.float64)
    return fits, values
