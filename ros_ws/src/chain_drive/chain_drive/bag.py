"""MCAP bags as rosbag2 writes and reads them; the one module that touches them.

Writing follows rosbag2's MCAP storage: profile ``ros2``; one schema per
type named ``pkg/msg/Type`` with encoding ``ros2msg`` and the type's
``.msg`` text followed by each dependency after a line of 80 ``=`` and
``MSG: pkg/Type``; channels with message encoding ``cdr`` and the metadata
``offered_qos_profiles`` (YAML) and ``topic_type_hash``; CDR payloads from
``rclpy.serialization``; ``log_time`` the receive time, ``publish_time`` the
send time; a ``rosbag2`` metadata record with the bag's YAML metadata.

Reading takes any MCAP file, types installed or not (decoding needs the
type), zstd or lz4 chunks included.  Damage leaves out what it affects, with
a warning: a chunk or record that fails its CRC or does not parse, everything
after a record that cannot be framed (a truncation), a message that does not
decode as its type.  Messages resolve against the channels of the summary
too, so that a damaged chunk takes only its own messages with it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import functools
import importlib
import io
import json
import os
import re
import stat
import time
import zlib
from collections.abc import Callable, Collection, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

import lz4.frame  # type: ignore[import-untyped]  # no stubs; a dependency of mcap
import numpy as np
import numpy.typing as npt
import yaml
import zstandard
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import McapError, UnsupportedCompressionError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Footer, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, breakup_chunk
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer
from rclpy.serialization import deserialize_message, serialize_message

from .bag_columns import (
    NUMBER_LAYOUTS,
    RECORD_PREFIX,
    Rows,
    canonical_numbers,
    chunk_rows,
    joined,
    loose_rows,
)
from .msg_types import type_name

PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
SEPARATOR = "=" * 80
INFINITE = {"sec": 9223372036, "nsec": 854775807}


class BagError(Exception):
    """A file that cannot be read as a bag at all (missing, not MCAP)."""


@functools.cache
def message_class(type_name: str) -> type | None:
    """The installed Python class of ``pkg/msg/Type``, or None."""
    try:
        pkg, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)  # type: ignore[no-any-return]
    except (ValueError, ImportError, AttributeError):
        return None


def _interface_file(type_name: str, ext: str) -> Path:
    pkg, kind, name = type_name.split("/")
    try:
        share = get_package_share_directory(pkg)
    except PackageNotFoundError:
        raise BagError(f"type {type_name}: package {pkg} is not installed") from None
    return Path(share) / kind / f"{name}.{ext}"


def _dependencies(type_name: str, text: str) -> list[str]:
    """The message types a ``.msg`` text refers to, as ``pkg/msg/Type``."""
    pkg = type_name.split("/", maxsplit=1)[0]
    deps = []
    for raw in text.splitlines():
        tokens = raw.split("#", 1)[0].split()
        if len(tokens) < 2 or "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
            continue  # blank, or a constant
        base = re.sub(r"<=\d+", "", tokens[0].split("[", 1)[0])
        if base in PRIMITIVES:
            continue
        dep_pkg, _, dep_name = base.rpartition("/")
        deps.append(f"{dep_pkg or pkg}/msg/{dep_name}")
    return deps


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text rosbag2 stores for a type."""
    text = _interface_file(type_name, "msg").read_text()
    parts = [text]
    seen = {type_name}
    queue = _dependencies(type_name, text)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = _interface_file(dep, "msg").read_text()
        pkg, _, name = dep.split("/")
        parts.append(f"{SEPARATOR}\nMSG: {pkg}/{name}\n{dep_text}")
        queue.extend(_dependencies(dep, dep_text))
    return "\n".join(p.rstrip("\n") for p in parts) + "\n"


def type_hash(type_name: str) -> str:
    """The RIHS01 type hash from the type's installed description, or ''."""
    try:
        data = json.loads(_interface_file(type_name, "json").read_text())
    except (OSError, ValueError, BagError):
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return str(entry.get("hash_string", ""))
    return ""


def qos_yaml(reliability: str = "reliable", durability: str = "volatile", depth: int = 10) -> str:
    """``offered_qos_profiles`` as rosbag2 (Jazzy) serialises one profile."""
    profile = {
        "history": "keep_last",
        "depth": depth,
        "reliability": reliability,
        "durability": durability,
        "deadline": INFINITE,
        "lifespan": INFINITE,
        "liveliness": "automatic",
        "liveliness_lease_duration": INFINITE,
        "avoid_ros_namespace_conventions": False,
    }
    return yaml.safe_dump([profile], sort_keys=False)


class BagWriteError(BagError):
    """The bag could not be written (a missing folder, a full disk, a path
    that is not a regular file)."""

    def __init__(self, path: str | os.PathLike[str], reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.reason = reason


def _open_output(path: Path, exclusive: bool) -> BinaryIO:
    """``path`` opened for writing, if it is a regular file (created, or
    with ``exclusive`` refused if it exists).  Opened without blocking, since
    a FIFO would wait for a reader; a FIFO, a device or a folder is refused,
    and a file is emptied only once it is known to be a regular one."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_NONBLOCK | os.O_CLOEXEC | (os.O_EXCL if exclusive else 0)
    try:
        fd = os.open(path, flags, 0o666)
    except OSError as exc:
        if exc.errno == errno.EEXIST:
            raise BagWriteError(path, "already exists; not overwriting it (remove it or give another name)") from None
        if exc.errno in (errno.ENXIO, errno.EISDIR):  # a FIFO without a reader, a folder
            raise BagWriteError(path, "cannot write: not a regular file") from None
        raise BagWriteError(path, f"cannot write: {exc.strerror}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise BagWriteError(path, "cannot write: not a regular file")
        os.set_blocking(fd, True)
        os.ftruncate(fd, 0)
        return os.fdopen(fd, "wb")
    except OSError as exc:
        os.close(fd)
        raise BagWriteError(path, f"cannot write: {exc.strerror}") from None
    except BaseException:
        os.close(fd)
        raise


FLUSH_INTERVAL_S = 1.0
CHUNK_BYTES = 1024 * 1024
# Message record overhead in a chunk: opcode, length, channel, sequence, times.
_MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8
_END = DataEnd(0), Footer(0, 0, 0)


class BagWriter:
    """Writes a rosbag2-compatible MCAP file (zstd chunks).

    A chunk is finished and written when it reaches ``chunk_bytes`` or, with
    ``flush_interval_s``, when its first message is that old (checked on each
    write and by :meth:`flush_if_due`); with ``fsync`` each written chunk is
    on the disk before the next is started.  So a writer killed at any moment
    leaves every finished chunk in a file that reads with a warning, and
    :func:`reindex_bag` completes.  On a write error the file is cut back to
    the last chunk that was written whole and closed as a valid MCAP file if
    the space allows, and BagWriteError says how many messages it keeps.
    Only a regular file is written; with ``exclusive`` it must not exist.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        compression: CompressionType = CompressionType.ZSTD,
        flush_interval_s: float | None = None,
        fsync: bool = False,
        chunk_bytes: int = CHUNK_BYTES,
        exclusive: bool = False,
    ) -> None:
        self.path = Path(path)
        self._file = _open_output(self.path, exclusive)
        self._flush_interval_ns = None if flush_interval_s is None else int(flush_interval_s * 1e9)
        self._fsync = fsync
        self._chunk_bytes = chunk_bytes
        # Chunks are cut here rather than by the mcap writer, so that every
        # write to the file happens in flush() and its end is known to be
        # the end of a whole chunk.
        self._writer = Writer(self._file, compression=compression, chunk_size=2**62)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._sequence: dict[str, int] = {}
        self._counts: dict[str, int] = {}
        self._first: int | None = None
        self._last: int | None = None
        self._closed = False
        self.count = 0
        self.kept = 0  # messages in whole chunks in the file
        self._kept_offset = 0
        self._pending_bytes = 0
        self._pending_since: int | None = None
        self._guard(lambda: self._writer.start(profile="ros2", library="chain_drive bag"))
        self.flush()
        if fsync:
            # The file's name must survive a power cut as well as its data.
            self._guard(lambda: _fsync_folder(self.path.parent))

    def add_topic(
        self,
        topic: str,
        type_name: str,
        qos: str | None = None,
        definition: tuple[str, bytes] | None = None,
        metadata: dict[str, str] | None = None,
    ) -> None:
        """Register a topic.  ``definition`` (schema encoding and data) and
        ``metadata`` (the channel's) copy another bag's; by default they are
        the installed type's, as rosbag2 writes them."""
        if topic in self._channels:
            return
        if type_name and type_name not in self._schemas:
            encoding, data = definition or ("ros2msg", message_definition(type_name).encode())
            self._schemas[type_name] = self._writer.register_schema(name=type_name, encoding=encoding, data=data)
        channel = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas.get(type_name, 0),
            metadata=metadata
            if metadata is not None
            else {"offered_qos_profiles": qos or qos_yaml(), "topic_type_hash": type_hash(type_name)},
        )
        self._channels[topic] = (channel, type_name)
        self._sequence[topic] = 0
        self._counts[topic] = 0

    def write(
        self,
        topic: str,
        msg: Any,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int | None = None,
    ) -> None:
        """Add a message (an instance, or CDR bytes of a topic added before)."""
        if self._closed:
            raise BagWriteError(self.path, "written after close")
        if topic not in self._channels:
            self.add_topic(topic, type_name(type(msg)))
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        channel = self._channels[topic][0]
        self._sequence[topic] += 1
        self._counts[topic] += 1
        self._writer.add_message(
            channel_id=channel,
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=self._sequence[topic] if sequence is None else sequence,
        )
        self.count += 1
        self._first = log_time_ns if self._first is None else min(self._first, log_time_ns)
        self._last = log_time_ns if self._last is None else max(self._last, log_time_ns)
        self._pending_bytes += _MESSAGE_OVERHEAD + len(data)
        if self._pending_since is None:
            self._pending_since = time.monotonic_ns()
        if self._pending_bytes >= self._chunk_bytes:
            self.flush()
        else:
            self.flush_if_due()

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        self._guard(lambda: self._writer.add_metadata(name, values))

    def flush_if_due(self) -> None:
        """Write the chunk in progress if its first message is older than
        the flush interval."""
        if (
            self._flush_interval_ns is not None
            and self._pending_since is not None
            and time.monotonic_ns() - self._pending_since >= self._flush_interval_ns
        ):
            self.flush()

    def flush(self) -> None:
        """Write the chunk in progress (and fsync it, if asked)."""
        self._guard(self._writer.flush)
        if self._fsync:
            self._guard(lambda: os.fsync(self._file.fileno()))
        self.kept = self.count
        self._kept_offset = self._file.tell()
        self._pending_bytes = 0
        self._pending_since = None

    def close(self) -> None:
        """Write the rosbag2 metadata record, the summary and the footer."""
        if self._closed:
            return
        self._closed = True
        self._guard(lambda: self._writer.add_metadata("rosbag2", {"serialized_metadata": self._metadata_yaml()}))
        self._guard(self._writer.finish)
        if self._fsync:
            self._guard(lambda: os.fsync(self._file.fileno()))
        self._guard(self._file.close)
        self.kept = self.count

    def _guard(self, action: Callable[[], object]) -> None:
        try:
            action()
        except OSError as exc:
            self._closed = True
            self._salvage()
            kept = f"; the file keeps the first {self.kept} of {self.count} messages" if self.count else ""
            raise BagWriteError(self.path, f"cannot write: {exc.strerror or exc}{kept}") from None

    def _salvage(self) -> None:
        """Cut the file back to its last whole chunk and end it there."""
        with contextlib.suppress(OSError):
            self._file.close()  # flushes, fails again, but closes
        try:
            with open(self.path, "r+b") as f:
                f.truncate(self._kept_offset)
                if self._kept_offset == 0:
                    return
                f.seek(self._kept_offset)
                builder = RecordBuilder()
                for record in _END:
                    record.write(builder)
                f.write(builder.end() + MCAP0_MAGIC)
                f.flush()
                os.fsync(f.fileno())
        except OSError:
            pass  # a file cut at a whole chunk still reads, with a warning

    def _metadata_yaml(self) -> str:
        start = self._first or 0
        duration = (self._last or 0) - start
        info = {
            "rosbag2_bagfile_information": {
                "version": 9,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": sum(self._counts.values()),
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": topic,
                            "type": type_name,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": qos_yaml(),
                            "type_description_hash": type_hash(type_name),
                        },
                        "message_count": self._counts[topic],
                    }
                    for topic, (_, type_name) in self._channels.items()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.path.name],
                "files": [
                    {
                        "path": self.path.name,
                        "starting_time": {"nanoseconds_since_epoch": start},
                        "duration": {"nanoseconds": duration},
                        "message_count": sum(self._counts.values()),
                    }
                ],
                "custom_data": {},
                "ros_distro": "jazzy",
            }
        }
        return yaml.safe_dump(info, sort_keys=False)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _fsync_folder(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class BagMessage(NamedTuple):
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    sequence: int = 0
    order: int = 0
    """The message's place in the file, which orders messages of one log time."""

    def decode(self) -> Any:
        """The message as its installed class (BagError if it is not
        installed or the payload is not a message of its type)."""
        cls = message_class(self.type_name)
        if cls is None:
            raise BagError(f"type {self.type_name} of {self.topic} is not installed")
        try:
            return deserialize_message(self.data, cls)
        except Exception:  # rclpy raises RMWError, a RuntimeError, for any malformed payload
            raise BagError(f"a message on {self.topic} is not a {self.type_name}") from None


@dataclass
class BagTopic:
    name: str
    type_name: str
    count: int = 0
    qos: str = ""
    schema_encoding: str = ""
    schema_data: bytes = b""
    metadata: dict[str, str] = field(default_factory=dict)
    recorded_as: str = ""
    """The name in the file, when a namespace or remapping renamed it."""


@dataclass
class Column:
    """A single-number topic's messages read in bulk: rows of the bag's
    ``rows`` in log-time order (their order in the file for one time)."""

    type_name: str
    rows: Rows
    index: npt.NDArray[np.int64]

    @property
    def size(self) -> int:
        return int(self.index.size)

    @property
    def log_time_ns(self) -> npt.NDArray[np.int64]:
        """Each message's log time (the reader keeps only those below 2^63)."""
        return self.rows.log_time_ns[self.index].astype(np.int64)

    def messages(self, topic: str, index: npt.NDArray[np.int64] | None = None) -> list[BagMessage]:
        """The rows ``index`` (default: all) as messages."""
        rows = self.rows
        chosen = self.index if index is None else index
        return [
            BagMessage(
                topic,
                self.type_name,
                int(rows.log_time_ns[i]),
                int(rows.publish_time_ns[i]),
                rows.buffer[rows.offset[i] : rows.offset[i] + rows.size[i]],
                int(rows.sequence[i]),
                int(i),
            )
            for i in chosen.tolist()
        ]


@dataclass
class Bag:
    """A bag read whole: topics in first-seen order, messages in log-time
    order, and a warning for each kind of damage found, reading or decoding."""

    path: str
    topics: dict[str, BagTopic] = field(default_factory=dict)
    messages: list[BagMessage] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    # Records whole in the file but left out as damaged (chunks, records,
    # messages of no known channel): a tool may yet recover them from the
    # file, so it must not be replaced by what was read.
    left_out: int = 0
    columns: dict[str, Column] = field(default_factory=dict)
    """Read in bulk (``read_bag(bulk=True)``): the single-number topics'
    messages, which ``messages`` then leaves out."""

    @property
    def start_ns(self) -> int:
        firsts = [int(c.log_time_ns[0]) for c in self.columns.values() if c.size]
        return min([*firsts, self.messages[0].log_time_ns] if self.messages else firsts, default=0)

    @property
    def end_ns(self) -> int:
        lasts = [int(c.log_time_ns[-1]) for c in self.columns.values() if c.size]
        return max([*lasts, self.messages[-1].log_time_ns] if self.messages else lasts, default=0)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def recorded_name(self, topic: str) -> str:
        """The name ``topic`` has in the file, for messages to the user."""
        info = self.topics.get(topic)
        return (info.recorded_as or topic) if info is not None else topic

    def on(self, *topics: str) -> Iterator[BagMessage]:
        wanted = set(topics)
        if not wanted & self.columns.keys():
            return (m for m in self.messages if m.topic in wanted)
        merged = [m for m in self.messages if m.topic in wanted]
        for topic in wanted & self.columns.keys():
            merged.extend(self.columns[topic].messages(topic))
        merged.sort(key=lambda m: (m.log_time_ns, m.order))
        return iter(merged)

    def numbers(
        self, topic: str, types: Collection[str] = NUMBER_LAYOUTS.keys()
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        """A single-number topic's log times (ns) and ``data`` as float64,
        with the warnings of :meth:`decoded`: in bulk for a column, whose
        payloads of another layout rclpy decodes one by one."""
        column = self.columns.get(topic)
        if column is None or column.type_name not in types:
            pairs = self.decoded(topic, types)
            return (
                np.array([t for t, _ in pairs], dtype=np.int64),
                np.array([float(msg.data) for _, msg in pairs], dtype=np.float64),
            )
        fits, values = canonical_numbers(
            column.rows.buffer,
            column.rows.offset[column.index],
            column.rows.size[column.index],
            NUMBER_LAYOUTS[column.type_name],
        )
        keep = fits.copy()
        others = np.flatnonzero(~fits)
        if others.size:
            messages = column.messages(topic, column.index[others])
            decoded = self.decodable(messages)
            at = {m.order: float(msg.data) for m, msg in decoded}
            for i, m in zip(others, messages, strict=True):
                if m.order in at:
                    keep[i] = True
                    values[i] = at[m.order]
        return column.log_time_ns[keep], values[keep]

    def decoded(self, topic: str, types: Collection[str] | None = None) -> list[tuple[int, Any]]:
        """The topic's messages, decoded.  A topic not of one of ``types``
        and a message that does not decode are damage: left out, with a
        warning."""
        info = self.topics.get(topic)
        if info is None:
            return []
        if types is not None and info.type_name not in types:
            self.warnings.append(
                f"{self.path}: {self.recorded_name(topic)} is {info.type_name or 'untyped'}, "
                f"not {' or '.join(sorted(types))}; skipped its {info.count} messages"
            )
            return []
        return [(m.log_time_ns, msg) for m, msg in self.decodable(self.on(topic))]

    def decodable(self, messages: Iterable[BagMessage]) -> list[tuple[BagMessage, Any]]:
        """The messages that decode, each with its decoded form; one warning
        per topic counts those that do not."""
        out = []
        bad: dict[str, int] = {}
        for m in messages:
            try:
                out.append((m, m.decode()))
            except BagError:
                bad[m.topic] = bad.get(m.topic, 0) + 1
        for topic, n in bad.items():
            self.warnings.append(
                f"{self.path}: {n} messages on {self.recorded_name(topic)} do not decode as "
                f"{self.topics[topic].type_name}; skipped them"
            )
        return out


# A record or chunk longer than this is damage, not data: reading it would
# take the memory before failing.
MAX_CHUNK_BYTES = 2**30


def _open_bag(path: str | os.PathLike[str]) -> tuple[BinaryIO, int]:
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from None
    if not stat.S_ISREG(mode):
        # Opening a FIFO would wait for a writer; a device never ends.
        raise BagError(f"{path}: not a regular file")
    try:
        f = open(path, "rb")  # noqa: SIM115 - the caller closes it
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from None
    size = os.fstat(f.fileno()).st_size
    if f.read(8) != MCAP0_MAGIC:
        f.close()
        raise BagError(f"{path}: not an MCAP file")
    f.seek(0)
    return f, size


def _chunk_data(chunk: Chunk) -> bytes:
    """A chunk's records, decompressed (an exception if that fails).
    Decompression stops at the size the chunk claims, itself at most
    MAX_CHUNK_BYTES: an lz4 frame need not store its size, and the mcap
    library decompresses a frame whole, whatever it expands to."""
    claimed = chunk.uncompressed_size
    if claimed > MAX_CHUNK_BYTES:
        raise McapError(f"a chunk claims {claimed} bytes")
    if chunk.compression == "zstd":
        # A frame with its size decompresses into that size, one without
        # into at most max_output_size.
        if zstandard.frame_content_size(chunk.data) > claimed:
            raise McapError(f"a zstd frame holds more than the {claimed} bytes its chunk claims")
        data: bytes = zstandard.decompress(chunk.data, max_output_size=claimed)
        return data
    if chunk.compression == "lz4":
        decompressor = lz4.frame.LZ4FrameDecompressor()
        data = decompressor.decompress(chunk.data, max_length=claimed + 1)
        if len(data) > claimed or not decompressor.eof:
            raise McapError(f"an lz4 frame does not decompress to the {claimed} bytes its chunk claims")
        return data
    if chunk.compression == "":
        return chunk.data
    raise UnsupportedCompressionError(chunk.compression)


def _chunk_records(chunk: Chunk) -> list[McapRecord]:
    """The records of a chunk, checked against its CRC, by the mcap
    library (an exception if it is damaged)."""
    data = _chunk_data(chunk)
    return breakup_chunk(dataclasses.replace(chunk, compression="", data=data), validate_crc=True)


def _chunk_rows(chunk: Chunk) -> list[McapRecord | Rows]:
    """The records of a chunk, checked against its CRC as ``breakup_chunk``
    checks it, with its messages as rows."""
    data = _chunk_data(chunk)
    if chunk.uncompressed_crc != 0 and (actual := zlib.crc32(data)) != chunk.uncompressed_crc:
        raise CRCValidationError(chunk.uncompressed_crc, actual, chunk)
    rows, others = chunk_rows(data)
    return [rows, *others]


# The records a bag is read from; the others (indexes, statistics,
# attachments) are skipped unparsed, so their damage costs nothing.
_PARSERS: dict[int, Callable[[ReadDataStream], McapRecord]] = {
    Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read,
    Opcode.CHUNK: Chunk.read,
    Opcode.METADATA: Metadata.read,
    Opcode.DATA_END: DataEnd.read,
    Opcode.FOOTER: Footer.read,
}


def _parse(opcode: int, body: bytes) -> McapRecord | None:
    """A record parsed by the mcap library from its body alone: a damaged
    length field inside it cannot reach into the records that follow, as it
    does through the library's StreamReader."""
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.MESSAGE:
        message: Message = Message.read(stream, len(body))
        return message
    parse = _PARSERS.get(opcode)
    if parse is None:
        return None
    record = parse(stream)
    if isinstance(record, Chunk) and stream.count != len(body):
        # A length grown by damage would otherwise swallow the records
        # after the chunk without a word.
        raise McapError(f"a chunk record of {len(body)} bytes holds {stream.count}")
    return record


def _records(
    f: BinaryIO,
    size: int,
    bag: Bag,
    summary: list[Schema | Channel],
    explode: Callable[[Chunk], list[Any]] = _chunk_records,
) -> Iterator[Any]:
    """The data records of an MCAP file in order, chunks broken up by
    ``explode`` (into records, or records and :class:`Rows`); the
    summary's schemas and channels go to ``summary``.  A record that does
    not parse or a chunk that fails its CRC or does not decompress is
    skipped (``bag.left_out``); the first record that cannot be framed ends
    the file; a summary that fails its CRC is left out.  Each is noted in
    ``bag.warnings``."""
    damaged: dict[str, list[str]] = {"chunks": [], "records": []}
    footer: Footer | None = None
    in_summary = False
    count = 0
    stop = ""
    f.seek(len(MCAP0_MAGIC))
    while footer is None:
        prefix = f.read(RECORD_PREFIX.size)
        if len(prefix) < RECORD_PREFIX.size:
            stop = "the file ends inside a record" if prefix else "the file ends without a footer"
            break
        opcode, length = RECORD_PREFIX.unpack(prefix)
        left = size - f.tell()
        if length > min(left, MAX_CHUNK_BYTES):
            stop = f"a record claims {length} bytes, {'more than the file holds' if length > left else 'over 1 GiB'}"
            break
        try:
            record = _parse(opcode, f.read(length))
            inner = explode(record) if isinstance(record, Chunk) else [record]
        except Exception as exc:  # struct, unicode, zstd, lz4 and mcap errors surface as their own types
            if not in_summary:  # the summary's CRC speaks for its records
                damaged["chunks" if opcode == Opcode.CHUNK else "records"].append(f"{type(exc).__name__}: {exc}")
                bag.left_out += 1
            continue
        if isinstance(record, DataEnd):
            in_summary = True
        elif isinstance(record, Footer):
            footer = record
        elif isinstance(record, (Schema, Channel)) and in_summary:
            summary.append(record)
        else:
            for r in inner:
                count += len(r) if isinstance(r, Rows) else isinstance(r, Message)
                if r is not None:
                    yield r
    if stop:
        bag.warnings.append(
            f"{bag.path}: damaged or truncated after {count} messages ({stop}); kept the messages before the damage"
        )
    for kind, reasons in damaged.items():
        if reasons:
            bag.warnings.append(f"{bag.path}: skipped {len(reasons)} damaged {kind} ({reasons[0]})")
    if footer is not None and footer.summary_start and footer.summary_crc:
        # The footer's CRC covers the summary up to its own CRC field.
        covered = size - 12 - footer.summary_start
        f.seek(footer.summary_start)
        if covered < 0 or zlib.crc32(f.read(covered)) != footer.summary_crc:
            bag.warnings.append(f"{bag.path}: the summary fails its CRC; read the data section alone")
            summary.clear()


def read_bag(path: str | os.PathLike[str], topics: Iterable[str] | None = None, bulk: bool = False) -> Bag:
    """Every message of an MCAP file (or of ``topics``).  Damage (a
    truncation, a failed CRC, a message on an unknown channel) leaves out
    what it affects, with a warning; a file that is not MCAP raises BagError.

    ``bulk`` reads the single-number topics into :attr:`Bag.columns`, each
    chunk walked once into arrays; the same messages and warnings."""
    wanted = set(topics) if topics is not None else None
    bag = Bag(str(path))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    summary: list[Schema | Channel] = []
    messages: list[Message] = []
    rows: list[Rows] = []
    f, size = _open_bag(path)
    with f:
        for record in _records(f, size, bag, summary, _chunk_rows if bulk else _chunk_records):
            if isinstance(record, Rows):
                rows.append(record)
            elif isinstance(record, Message):
                if bulk:
                    rows.append(
                        loose_rows(
                            record.channel_id, record.sequence, record.log_time, record.publish_time, record.data
                        )
                    )
                else:
                    messages.append(record)
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Metadata):
                bag.metadata[record.name] = dict(record.metadata)
    # The summary repeats every schema and channel: it stands in for those
    # a damaged chunk took with it, which would otherwise orphan every later
    # message of their topics.
    for record in summary:
        if isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        else:
            channels.setdefault(record.id, record)
    for channel in channels.values():
        if (wanted is None or channel.topic in wanted) and channel.topic not in bag.topics:
            schema = schemas.get(channel.schema_id)
            bag.topics[channel.topic] = BagTopic(
                channel.topic,
                schema.name if schema else "",
                0,
                channel.metadata.get("offered_qos_profiles", ""),
                schema.encoding if schema else "",
                schema.data if schema else b"",
                dict(channel.metadata),
            )
    orphans, late = _columns(bag, joined(rows), channels) if bulk else _messages(bag, messages, channels)
    if orphans:
        bag.left_out += orphans
        bag.warnings.append(f"{path}: skipped {orphans} messages of channels the file does not define")
    if late:
        bag.left_out += late
        bag.warnings.append(f"{path}: skipped {late} messages stamped past 2^63 ns, beyond rosbag2's signed time")
    bag.messages.sort(key=lambda m: m.log_time_ns)
    return bag


_TIME_LIMIT = 1 << 63
"""rosbag2's times are signed 64-bit nanoseconds; a record's fields are unsigned."""


def _messages(bag: Bag, messages: list[Message], channels: dict[int, Channel]) -> tuple[int, int]:
    """The messages of ``bag``'s topics into it; how many name no channel,
    and how many of the others are stamped past rosbag2's times."""
    orphans = late = 0
    for order, m in enumerate(messages):
        on = channels.get(m.channel_id)
        if on is None:
            orphans += 1
            continue
        if m.log_time >= _TIME_LIMIT or m.publish_time >= _TIME_LIMIT:
            late += 1
            continue
        topic = bag.topics.get(on.topic)
        if topic is None:
            continue
        bag.messages.append(
            BagMessage(on.topic, topic.type_name, m.log_time, m.publish_time, m.data, m.sequence, order)
        )
        topic.count += 1
    return orphans, late


def _columns(bag: Bag, rows: Rows, channels: dict[int, Channel]) -> tuple[int, int]:
    """The rows of ``bag``'s topics into it, the single-number topics as
    columns; how many rows name no channel, and how many of the others are
    stamped past rosbag2's times."""
    known = np.isin(rows.channel, np.array(list(channels), dtype=np.uint16))
    in_time = (rows.log_time_ns < _TIME_LIMIT) & (rows.publish_time_ns < _TIME_LIMIT)
    counts = int(np.count_nonzero(~known)), int(np.count_nonzero(known & ~in_time))
    for topic in bag.topics.values():
        ids = np.array([i for i, c in channels.items() if c.topic == topic.name], dtype=np.uint16)
        index = np.flatnonzero(np.isin(rows.channel, ids) & in_time)
        index = index[np.argsort(rows.log_time_ns[index], kind="stable")]
        topic.count = int(index.size)
        column = Column(topic.type_name, rows, index)
        if topic.type_name in NUMBER_LAYOUTS:
            bag.columns[topic.name] = column
        else:
            bag.messages.extend(column.messages(topic.name))
    bag.messages.sort(key=lambda m: m.order)
    return counts


def reindex_bag(bag: Bag, target: str | os.PathLike[str]) -> None:
    """Write ``bag`` (what could be read of a file) to ``target`` as a
    complete MCAP file with its summary and indexes, and rosbag2 metadata
    that count what it holds, as ``ros2 bag reindex`` completes a recording
    that was never closed."""
    with BagWriter(target, fsync=True) as out:
        for topic in bag.topics.values():
            definition = (topic.schema_encoding, topic.schema_data) if topic.type_name else None
            out.add_topic(topic.name, topic.type_name, definition=definition, metadata=topic.metadata)
        for m in bag.messages:
            out.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns, m.sequence)
        for name, values in bag.metadata.items():
            if name != "rosbag2":  # rewritten by close() from what the file now holds
                out.add_metadata(name, values)
