"""MCAP bags as rosbag2 writes and reads them; the one module that touches them.

Writing follows rosbag2's MCAP storage: profile ``ros2``; one schema per
type named ``pkg/msg/Type`` with encoding ``ros2msg`` and the type's
``.msg`` text followed by each dependency after a line of 80 ``=`` and
``MSG: pkg/Type``; channels with message encoding ``cdr`` and the metadata
``offered_qos_profiles`` (YAML) and ``topic_type_hash``; CDR payloads from
``rclpy.serialization``; ``log_time`` the receive time, ``publish_time`` the
send time; a ``rosbag2`` metadata record with the bag's YAML metadata.

Reading takes any MCAP file, types installed or not (decoding needs the
type), zstd or lz4 chunks included, and from a truncated or corrupt file
returns what precedes the damage with a warning.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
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


class BagWriter:
    """Writes a rosbag2-compatible MCAP file (zstd chunks)."""

    def __init__(self, path: str | os.PathLike[str], compression: CompressionType = CompressionType.ZSTD) -> None:
        self.path = Path(path)
        self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=compression)
        self._writer.start(profile="ros2", library="chain_drive bag")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._sequence: dict[str, int] = {}
        self._counts: dict[str, int] = {}
        self._first: int | None = None
        self._last: int | None = None
        self._closed = False

    def add_topic(self, topic: str, type_name: str, qos: str | None = None) -> None:
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=message_definition(type_name).encode()
            )
        channel = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos or qos_yaml(), "topic_type_hash": type_hash(type_name)},
        )
        self._channels[topic] = (channel, type_name)
        self._sequence[topic] = 0
        self._counts[topic] = 0

    def write(self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Add a message (an instance, or CDR bytes of a topic added before)."""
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
            sequence=self._sequence[topic],
        )
        self._first = log_time_ns if self._first is None else min(self._first, log_time_ns)
        self._last = log_time_ns if self._last is None else max(self._last, log_time_ns)

    def close(self) -> None:
        """Write the rosbag2 metadata record, the summary and the footer."""
        if self._closed:
            return
        self._closed = True
        self._writer.add_metadata("rosbag2", {"serialized_metadata": self._metadata_yaml()})
        self._writer.finish()
        self._file.close()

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


class BagMessage(NamedTuple):
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes

    def decode(self) -> Any:
        """The message as its installed class (BagError if not installed)."""
        cls = message_class(self.type_name)
        if cls is None:
            raise BagError(f"type {self.type_name} of {self.topic} is not installed")
        return deserialize_message(self.data, cls)


@dataclass
class BagTopic:
    name: str
    type_name: str
    count: int = 0
    qos: str = ""


@dataclass
class Bag:
    """A bag read whole: topics in first-seen order, messages in log-time order."""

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

    def decoded(self, topic: str) -> list[tuple[int, Any]]:
        return [(m.log_time_ns, m.decode()) for m in self.on(topic)]


def read_bag(path: str | os.PathLike[str], topics: Iterable[str] | None = None) -> Bag:
    """Every message of an MCAP file (or of ``topics``).  A truncated or
    corrupt file gives the messages before the damage and a warning; a file
    that is not MCAP raises BagError."""
    wanted = set(topics) if topics is not None else None
    bag = Bag(str(path))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from None
    with f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise BagError(f"{path}: not an MCAP file")
        f.seek(0)
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None or (wanted is not None and channel.topic not in wanted):
                        continue
                    schema = schemas.get(channel.schema_id)
                    type_name = schema.name if schema else ""
                    bag.messages.append(
                        BagMessage(channel.topic, type_name, record.log_time, record.publish_time, record.data)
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
                        )
                elif isinstance(record, Metadata):
                    bag.metadata[record.name] = dict(record.metadata)
        except (McapError, Exception) as exc:  # zstd, lz4 and struct errors surface as their own types
            bag.warnings.append(
                f"{path}: damaged or truncated after {len(bag.messages)} messages ({type(exc).__name__}: {exc}); "
                "kept the messages before the damage"
            )
    bag.messages.sort(key=lambda m: m.log_time_ns)
    return bag
