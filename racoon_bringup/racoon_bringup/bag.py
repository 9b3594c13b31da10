"""The lab's bags: rosbag2 with MCAP storage, written and read through rosbags (no rclpy here).

Topics of both domains go into one bag, prefixed by their domain (``/space/obdh/telemetry``,
``/ground/mcc/telemetry``). The types are ROS 2 Jazzy's plus ``racoon_msgs`` (from its ``.msg``
files), so any reader with the bag's embedded definitions decodes them. Each topic keeps the QoS its
publishers offered, in the metadata as rosbag2 does.

Crash safety: rosbags' MCAP writer keeps the open chunk in memory and writes the file index at
close. ``BagWriter.flush()`` (the recorder calls it every second) closes the open chunk and flushes
it to the disk, so a killed recorder loses at most the messages since; the MCAP stream up to there
reads with any MCAP reader (``read_messages`` falls back to the stream when the index is missing).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

SEGMENTS = ("ground", "space")


class BagError(ValueError):
    """A bag that cannot be read (past what was read of it): corrupt, not MCAP, not the lab's."""


def racoon_msgs_dir() -> Path:
    """The ``.msg`` files: installed (share/racoon_msgs/msg) or in the source tree."""
    source = Path(__file__).resolve().parents[2] / "racoon_msgs" / "msg"
    if source.is_dir():
        return source
    from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

    return Path(get_package_share_directory("racoon_msgs")) / "msg"


def lab_typestore() -> Typestore:
    """ROS 2 Jazzy's types and the lab's own."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for path in sorted(racoon_msgs_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"racoon_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def bag_topic(segment: str, topic: str) -> str:
    if segment not in SEGMENTS:
        raise ValueError(f"segment must be one of {SEGMENTS}, not {segment!r}")
    return f"/{segment}{topic}"


def split_topic(name: str) -> tuple[str, str]:
    """``/space/obdh/telemetry`` → (``space``, ``/obdh/telemetry``)."""
    _, segment, rest = name.split("/", 2)
    if segment not in SEGMENTS:
        raise ValueError(f"{name} is not a lab bag topic (no /ground or /space prefix)")
    return segment, f"/{rest}"


@dataclass(frozen=True)
class OfferedQos:
    """A publisher's QoS, as plain values (rclpy's policy enums share these numbers)."""

    reliability: int
    durability: int
    history: int
    depth: int
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: int = 1
    liveliness_lease_ns: int = 0

    def to_rosbags(self) -> Qos:
        def duration(ns: int) -> QosTime:
            return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

        return Qos(history=QosHistory(self.history), depth=self.depth, reliability=QosReliability(self.reliability),
                   durability=QosDurability(self.durability), deadline=duration(self.deadline_ns),
                   lifespan=duration(self.lifespan_ns), liveliness=QosLiveliness(self.liveliness),
                   liveliness_lease_duration=duration(self.liveliness_lease_ns),
                   avoid_ros_namespace_conventions=False)  # fmt: skip


def offered_from_yaml(text: str) -> list[OfferedQos]:
    """The ``offered_qos_profiles`` a rosbag2 bag keeps per topic (YAML, policy names) back as values."""
    import yaml  # noqa: PLC0415

    def number(enum: type, value: object) -> int:
        return int(enum[str(value).upper()].value) if value is not None else 0

    def nanoseconds(value: dict | None) -> int:
        if not value or value.get("sec", 0) >= 2**31:  # rmw's "infinite" is ~2^63 ns: no deadline
            return 0
        return int(value.get("sec", 0)) * 1_000_000_000 + int(value.get("nsec", 0))

    return [OfferedQos(reliability=number(QosReliability, q.get("reliability")),
                       durability=number(QosDurability, q.get("durability")),
                       history=number(QosHistory, q.get("history")), depth=int(q.get("depth", 0)),
                       deadline_ns=nanoseconds(q.get("deadline")))
            for q in (yaml.safe_load(text) or [])]  # fmt: skip


def message_class(msgtype: str) -> type:
    """The generated Python class of ``pkg/msg/Name`` (importing it needs no running ROS)."""
    import importlib  # noqa: PLC0415

    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class BagWriter:
    """A thread-safe rosbag2/MCAP writer whose data reaches the disk at every ``flush()``."""

    def __init__(self, path: Path, typestore: Typestore | None = None) -> None:
        self.path = Path(path)
        self.typestore = typestore or lab_typestore()
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.lock = threading.Lock()

    def knows(self, msgtype: str) -> bool:
        return msgtype in self.typestore.fielddefs

    def add_topic(self, name: str, msgtype: str, offered: Sequence[OfferedQos] = ()) -> None:
        if not self.knows(msgtype):
            raise ValueError(f"{name}: type {msgtype} is not in the lab's typestore")
        with self.lock:
            if name not in self.connections:
                self.connections[name] = self.writer.add_connection(
                    name, msgtype, typestore=self.typestore, offered_qos_profiles=[q.to_rosbags() for q in offered]
                )
                self.counts[name] = 0

    def write(self, name: str, timestamp_ns: int, data: bytes) -> None:
        with self.lock:
            self.writer.write(self.connections[name], timestamp_ns, data)
            self.counts[name] += 1

    def flush(self) -> None:
        """Close the open chunk and push it to the disk (rosbags keeps it in memory until then)."""
        with self.lock:
            storage = self.writer.storage  # rosbags' McapWriter: the open chunk is ``chunk``, the file ``bio``
            if storage is not None and storage.chunk.bio.tell():
                storage.close_chunk()
                storage.bio.flush()
                os.fsync(storage.bio.fileno())

    def close(self) -> None:
        with self.lock:
            self.writer.close()


def mcap_file(bag: Path) -> Path:
    bag = Path(bag)
    if bag.is_file():
        return bag
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise ValueError(f"{bag}: no .mcap file in the bag")
    return files[0]


def records(bag: Path) -> Iterator[tuple[Any, Any, Any]]:
    """(schema, channel, message) of the bag's MCAP stream in file order, through the ``mcap`` reader.

    A truncated tail (a killed writer) ends the stream quietly: everything before it is read.
    Corruption raises ``BagError`` naming the byte, after what came before it was yielded.
    """
    import struct  # noqa: PLC0415

    from mcap.exceptions import EndOfFile, McapError  # noqa: PLC0415
    from mcap.records import Channel, Message, Schema  # noqa: PLC0415
    from mcap.stream_reader import StreamReader  # noqa: PLC0415

    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    with mcap_file(bag).open("rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None or channel.schema_id not in schemas:
                        raise BagError(f"{bag}: a message of an undeclared channel {record.channel_id}")
                    yield schemas[channel.schema_id], channel, record
        except EndOfFile:
            return
        except (McapError, struct.error, UnicodeDecodeError, ValueError, KeyError, OverflowError, MemoryError) as error:
            if isinstance(error, BagError):
                raise
            raise BagError(f"{bag}: corrupt MCAP near byte {stream.tell()}: {type(error).__name__}: {error}") from None


def read_messages(bag: Path, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, Any]]:
    """(bag topic, log time [ns], decoded message) in the order recorded, decoded by the official
    ``mcap_ros2`` decoder from the definitions embedded in the bag. Works on a closed bag and on one
    whose writer was killed (no index, no metadata.yaml); a corrupt one raises ``BagError``.
    """
    from mcap_ros2.decoder import DecoderFactory  # noqa: PLC0415

    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    wanted = None if topics is None else set(topics)
    for schema, channel, message in records(bag):
        if wanted is not None and channel.topic not in wanted:
            continue
        try:
            if schema.id not in decoders:
                decoders[schema.id] = factory.decoder_for(channel.message_encoding, schema)
            decoded = decoders[schema.id](message.data)
        except Exception as error:
            raise BagError(f"{bag}: {channel.topic} at {message.log_time} does not decode: "
                           f"{type(error).__name__}: {error}") from None  # fmt: skip
        yield channel.topic, message.log_time, decoded
