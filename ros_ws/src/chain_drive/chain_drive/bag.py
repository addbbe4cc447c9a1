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
a warning: a chunk that fails its CRC, everything after a record that cannot
be framed (a truncation), a message that does not decode as its type.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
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
import yaml
import zstandard
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from mcap.data_stream import RecordBuilder
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer
from rclpy.serialization import deserialize_message, serialize_message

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


def type_name_of(msg_class: type) -> str:
    module = msg_class.__module__.split(".")
    return f"{module[0]}/{module[1]}/{msg_class.__name__}"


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
    """The bag could not be written (a missing folder, a full disk)."""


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
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        compression: CompressionType = CompressionType.ZSTD,
        flush_interval_s: float | None = None,
        fsync: bool = False,
        chunk_bytes: int = CHUNK_BYTES,
    ) -> None:
        self.path = Path(path)
        try:
            self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagWriteError(f"{self.path}: cannot write: {exc.strerror}") from None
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
            raise BagWriteError(f"{self.path}: written after close")
        if topic not in self._channels:
            self.add_topic(topic, type_name_of(type(msg)))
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
            raise BagWriteError(f"{self.path}: cannot write: {exc.strerror or exc}{kept}") from None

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


@dataclass
class Bag:
    """A bag read whole: topics in first-seen order, messages in log-time
    order, and a warning for each kind of damage found, reading or decoding."""

    path: str
    topics: dict[str, BagTopic] = field(default_factory=dict)
    messages: list[BagMessage] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def start_ns(self) -> int:
        return self.messages[0].log_time_ns if self.messages else 0

    @property
    def end_ns(self) -> int:
        return self.messages[-1].log_time_ns if self.messages else 0

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def on(self, *topics: str) -> Iterator[BagMessage]:
        wanted = set(topics)
        return (m for m in self.messages if m.topic in wanted)

    def decoded(self, topic: str, types: Collection[str] | None = None) -> list[tuple[int, Any]]:
        """The topic's messages, decoded.  A topic not of one of ``types``
        and a message that does not decode are damage: left out, with a
        warning."""
        info = self.topics.get(topic)
        if info is None:
            return []
        if types is not None and info.type_name not in types:
            self.warnings.append(
                f"{self.path}: {topic} is {info.type_name or 'untyped'}, not {' or '.join(sorted(types))}; "
                f"skipped its {info.count} messages"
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
                f"{self.path}: {n} messages on {topic} do not decode as {self.topics[topic].type_name}; skipped them"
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


def _chunk_records(chunk: Chunk) -> list[McapRecord]:
    """The records of a chunk, checked against its CRC (McapError or
    ValueError if it is damaged)."""
    claimed = [chunk.uncompressed_size]
    if chunk.compression == "zstd":
        claimed.append(zstandard.frame_content_size(chunk.data))
    elif chunk.compression == "lz4":
        claimed.append(lz4.frame.get_frame_info(chunk.data)["content_size"])
    if max(claimed) > MAX_CHUNK_BYTES:
        raise McapError(f"a chunk claims {max(claimed)} bytes")
    return breakup_chunk(chunk, validate_crc=True)


def _records(f: BinaryIO, size: int, path: str | os.PathLike[str], warnings: list[str]) -> Iterator[McapRecord]:
    """The records of an MCAP file in order, chunks broken up and summary
    repeats left out.  A chunk that fails its CRC or does not decompress is
    skipped; the first record that cannot be framed ends the file; a summary
    that fails its CRC is ignored.  Each is noted in ``warnings``."""
    skipped: list[str] = []
    footer: Footer | None = None
    in_summary = False
    count = 0
    reader = StreamReader(f, skip_magic=False, emit_chunks=True, record_size_limit=min(size, MAX_CHUNK_BYTES))
    try:
        for record in reader.records:
            if isinstance(record, Chunk):
                try:
                    chunk_records = _chunk_records(record)
                except Exception as exc:  # zstd, lz4, struct and unicode errors surface as their own types
                    skipped.append(f"{type(exc).__name__}: {exc}")
                    continue
                for inner in chunk_records:
                    count += isinstance(inner, Message)
                    yield inner
            elif isinstance(record, DataEnd):
                in_summary = True
            elif isinstance(record, Footer):
                footer = record
            elif not (in_summary and isinstance(record, (Schema, Channel))):
                count += isinstance(record, Message)
                yield record
    except Exception as exc:  # as above: any error means the rest cannot be framed
        warnings.append(
            f"{path}: damaged or truncated after {count} messages ({type(exc).__name__}: {exc}); "
            "kept the messages before the damage"
        )
    if skipped:
        warnings.append(f"{path}: skipped {len(skipped)} damaged chunks ({skipped[0]})")
    if footer is not None and footer.summary_start and footer.summary_crc:
        # The footer's CRC covers the summary up to its own CRC field.
        f.seek(footer.summary_start)
        if zlib.crc32(f.read(size - 12 - footer.summary_start)) != footer.summary_crc:
            warnings.append(f"{path}: the summary fails its CRC; read the data section alone")


def read_bag(path: str | os.PathLike[str], topics: Iterable[str] | None = None) -> Bag:
    """Every message of an MCAP file (or of ``topics``).  Damage (a
    truncation, a failed CRC, a message on an unknown channel) leaves out
    what it affects, with a warning; a file that is not MCAP raises BagError."""
    wanted = set(topics) if topics is not None else None
    bag = Bag(str(path))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    orphans = 0
    f, size = _open_bag(path)
    with f:
        for record in _records(f, size, path, bag.warnings):
            if isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    orphans += 1
                    continue
                if wanted is not None and channel.topic not in wanted:
                    continue
                schema = schemas.get(channel.schema_id)
                type_name = schema.name if schema else ""
                bag.messages.append(
                    BagMessage(
                        channel.topic, type_name, record.log_time, record.publish_time, record.data, record.sequence
                    )
                )
                bag.topics[channel.topic].count += 1
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
                if (wanted is None or record.topic in wanted) and record.topic not in bag.topics:
                    schema = schemas.get(record.schema_id)
                    bag.topics[record.topic] = BagTopic(
                        record.topic,
                        schema.name if schema else "",
                        0,
                        record.metadata.get("offered_qos_profiles", ""),
                        schema.encoding if schema else "",
                        schema.data if schema else b"",
                        dict(record.metadata),
                    )
            elif isinstance(record, Metadata):
                bag.metadata[record.name] = dict(record.metadata)
    if orphans:
        bag.warnings.append(f"{path}: skipped {orphans} messages of channels the file does not define")
    bag.messages.sort(key=lambda m: m.log_time_ns)
    return bag


def reindex_bag(source: str | os.PathLike[str], target: str | os.PathLike[str]) -> Bag:
    """Write what can be read of ``source`` as a complete MCAP file with its
    summary and indexes, and rosbag2 metadata that count what it holds, as
    ``ros2 bag reindex`` completes a recording that was never closed.
    Returns the bag as read, with its warnings.  ``target`` appears whole or
    not at all."""
    bag = read_bag(source)
    target = Path(target)
    partial = target.with_name(f".{target.name}.partial")
    try:
        with BagWriter(partial, fsync=True) as out:
            for topic in bag.topics.values():
                definition = (topic.schema_encoding, topic.schema_data) if topic.type_name else None
                out.add_topic(topic.name, topic.type_name, definition=definition, metadata=topic.metadata)
            for m in bag.messages:
                out.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns, m.sequence)
            for name, values in bag.metadata.items():
                if name != "rosbag2":  # rewritten by close() from what the file now holds
                    out.add_metadata(name, values)
        os.replace(partial, target)
    except BaseException:
        with contextlib.suppress(OSError):
            partial.unlink()
        raise
    return bag
