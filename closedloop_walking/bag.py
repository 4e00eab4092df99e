"""Rosbag2-compatible MCAP bags, written from raw CDR bytes: what ``ros2 bag`` (Jazzy) and
Foxglove open.

A bag is a directory (as ``ros2 bag record -o DIR`` makes it)::

    DIR/metadata.yaml     rosbag2_bagfile_information, format version 9 (Jazzy), storage mcap
    DIR/DIR_0.mcap        MCAP, profile ros2: one schema per message type, one channel per topic

What rosbag2's MCAP storage plugin writes, and so what this module writes:

- Schema: name ``pkg/msg/Type``, encoding ``ros2msg``, data the type's ``.msg`` file followed
  by every message type it depends on, recursively, each once and depth first in sorted
  order, each after a line of 80 ``=`` and a line ``MSG: pkg/Type``
  (:func:`message_definition`). The ``.msg`` files are the ones the message packages install
  under ``<prefix>/share/<pkg>/msg/`` (the ROS wheels put them in the venv).
- Channel: the topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (the QoS
  of every publisher seen when recording started, a YAML list, :class:`OfferedQos`) and
  ``topic_type_hash`` (the type's RIHS01 hash). A player re-offers that QoS, so a
  transient-local topic such as ``/footsteps`` is latched again on replay.
- Message: log time = receive time [ns], publish time = the publisher's send time [ns],
  sequence = the publisher's sequence number, data = the CDR bytes as received.
- A metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag information, and
  ``metadata.yaml`` beside the file: per-topic message counts, start time and duration
  (first and last log time).

No rclpy here but :mod:`rclpy.serialization` in :func:`read_messages`: :class:`BagWriter`
stores bytes it is given. The recorder node (:mod:`closedloop_walking.nodes.recorder_node`)
feeds it from raw subscriptions.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import yaml
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

ROSBAG2_VERSION = 9
"""Format version of ``metadata.yaml`` written by ROS 2 Jazzy's rosbag2."""
STORAGE_IDENTIFIER = "mcap"
ROS_DISTRO = "jazzy"
METADATA_FILE = "metadata.yaml"
NAMESPACE_KEY = "namespace"
"""Key of ``custom_data`` in the metadata: the ROS namespace of the recorded graph."""
DEFINITION_SEPARATOR = "=" * 80
INFINITE_DURATION_NS = 2**63 - 1
"""RMW_DURATION_INFINITE: rosbag2 writes it as sec 9223372036, nsec 854775807."""
COMPRESSIONS = {
    "none": CompressionType.NONE,
    "lz4": CompressionType.LZ4,
    "zstd": CompressionType.ZSTD,
}
"""MCAP chunk compression. rosbag2's default is none (its ``zstd_fast`` preset is zstd)."""

PRIMITIVE_TYPES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string"
    " wstring".split()
)
_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Za-z][A-Za-z0-9_]*)$")
_FIELD_TYPE = re.compile(r"\s*([A-Za-z0-9_/]+)(?:\[[^\]]*\])?\s")


class BagError(ValueError):
    """A bag that cannot be written or read as asked (existing directory, unknown type, ...)."""


# --- message definitions --------------------------------------------------------------------


def interface_prefixes() -> list[Path]:
    """Install prefixes searched for ``share/<pkg>/msg/*.msg``, in order.

    ``AMENT_PREFIX_PATH`` (a sourced colcon or ROS install), then ``sys.prefix`` (the venv,
    where the ROS wheels install their message packages).
    """
    paths = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [*paths, Path(sys.prefix)]


def split_type_name(type_name: str) -> tuple[str, str]:
    """``("pkg", "Type")`` of ``pkg/msg/Type`` or ``pkg/Type``; :class:`BagError` otherwise."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f"{type_name!r} is not a message type name (pkg/msg/Type)")
    return match.group(1), match.group(2)


@cache
def msg_file(type_name: str) -> Path:
    """The ``.msg`` file of a message type, from the first prefix that has it."""
    package, name = split_type_name(type_name)
    for prefix in interface_prefixes():
        path = prefix / "share" / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    searched = ", ".join(str(p) for p in interface_prefixes())
    raise BagError(f"no {package}/msg/{name}.msg under share/ of {searched}")


def msg_dependencies(text: str, package: str) -> set[str]:
    """Message types (``pkg/Type``) that the fields and constants of a ``.msg`` text use.

    The type is the first word of each line (comments start with ``#``); array suffixes are
    dropped; a type without a package is of ``package``; primitive types are not
    dependencies. Bounded strings (``string<=8``) are primitive.
    """
    dependencies = set()
    for line in text.splitlines():
        match = _FIELD_TYPE.match(line + "\n")
        if match is None or match.group(1) in PRIMITIVE_TYPES:
            continue
        field_type = match.group(1)
        dependencies.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return dependencies


@cache
def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of a message type, as rosbag2 builds it.

    The type's own ``.msg`` text, then for each dependency not yet written (sorted by name,
    depth first): a newline, 80 ``=``, ``MSG: pkg/Type`` and that type's ``.msg`` text.
    """
    written: set[str] = set()

    def text_with_dependencies(name: str) -> str:
        text = msg_file(name).read_text(encoding="utf-8")
        result = text
        for dependency in sorted(msg_dependencies(text, split_type_name(name)[0])):
            if dependency not in written:
                written.add(dependency)
                result += f"\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n"
                result += text_with_dependencies(dependency)
        return result

    return text_with_dependencies(type_name)


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of a message type, from the ``.json`` beside its ``.msg``."""
    package, name = split_type_name(type_name)
    path = msg_file(type_name).with_suffix(".json")
    full_name = f"{package}/msg/{name}"
    try:
        hashes = json.loads(path.read_text(encoding="utf-8"))["type_hashes"]
        return next(h["hash_string"] for h in hashes if h["type_name"] == full_name)
    except (OSError, ValueError, KeyError, StopIteration):
        raise BagError(f"no type hash of {full_name} in {path}") from None


def message_class(type_name: str) -> type:
    """The Python message class of ``pkg/msg/Type`` (imported from ``pkg.msg``)."""
    package, name = split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        raise BagError(f"cannot import the message class {package}/msg/{name}") from None


# --- QoS ------------------------------------------------------------------------------------


def _duration(ns: int) -> dict[str, int]:
    return {"sec": ns // 10**9, "nsec": ns % 10**9}


@dataclass(frozen=True)
class OfferedQos:
    """One publisher's QoS profile in rosbag2's vocabulary (version 9: policy names).

    Policies are the lower-case names of rmw (``keep_last``, ``reliable``,
    ``transient_local``, ``automatic``, ``unknown``, ...); durations in [ns]. A publisher
    seen through the graph reports ``history: unknown`` and ``depth: 0``, as in rosbag2's
    bags.
    """

    history: str = "unknown"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_DURATION_NS
    lifespan_ns: int = INFINITE_DURATION_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_DURATION_NS
    avoid_ros_namespace_conventions: bool = False

    def to_rosbag2(self) -> dict[str, Any]:
        """The mapping rosbag2 writes for this profile (key order as rosbag2's)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }


def _yaml(data: object) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)


# --- writing --------------------------------------------------------------------------------


@dataclass(frozen=True)
class TopicRecord:
    """A topic of a bag: name, type ``pkg/msg/Type``, offered QoS and its MCAP channel."""

    name: str
    type: str
    offered_qos: tuple[OfferedQos, ...]
    type_hash: str
    channel_id: int


class BagWriter:
    """Writes one rosbag2 MCAP bag; :meth:`close` (or the ``with`` block) finalizes it.

    ``path`` is the bag directory, which must not exist (rosbag2 refuses to overwrite too).
    ``compression``: MCAP chunk compression, one of :data:`COMPRESSIONS`. ``namespace``: the
    ROS namespace the graph was recorded in (``custom_data.namespace`` of the metadata,
    :func:`bag_namespace`); topics are stored with their absolute names, as rosbag2 does.
    """

    def __init__(
        self,
        path: Path | str,
        compression: str = "none",
        chunk_size: int = 1 << 20,
        namespace: str = "/",
    ):
        if not namespace.startswith("/"):
            raise BagError(f"namespace {namespace!r} must be absolute")
        self.namespace = namespace
        self.path = Path(path)
        if compression not in COMPRESSIONS:
            raise BagError(f"compression {compression!r}: expected one of {sorted(COMPRESSIONS)}")
        if self.path.exists():
            raise BagError(f"{self.path} exists already, not overwriting")
        self.path.mkdir(parents=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self._stream: IO[bytes] = self.mcap_path.open("xb")
        self._mcap = McapWriter(
            self._stream, chunk_size=chunk_size, compression=COMPRESSIONS[compression]
        )
        self._mcap.start(profile="ros2", library="closedloop_walking.bag (mcap python)")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicRecord] = {}
        self.counts: dict[str, int] = {}
        self.first_time_ns: int | None = None
        self.last_time_ns: int | None = None
        self.closed = False

    def add_topic(
        self,
        topic: str,
        type_name: str,
        offered_qos: Sequence[OfferedQos] = (),
        type_description_hash: str | None = None,
    ) -> TopicRecord:
        """Register a topic (once); its schema is written with the first topic of its type."""
        if not topic.startswith("/"):
            raise BagError(f"topic {topic!r}: a bag stores absolute topic names")
        if topic in self.topics:
            raise BagError(f"topic {topic} is already in the bag")
        package, name = split_type_name(type_name)
        full_type = f"{package}/msg/{name}"
        if full_type not in self._schemas:
            data = message_definition(full_type).encode("utf-8")
            self._schemas[full_type] = self._mcap.register_schema(
                full_type, SchemaEncoding.ROS2, data
            )
        digest = type_description_hash or type_hash(full_type)
        profiles = [q.to_rosbag2() for q in offered_qos]
        channel_id = self._mcap.register_channel(
            topic,
            MessageEncoding.CDR,
            self._schemas[full_type],
            {
                "offered_qos_profiles": _yaml(profiles) if profiles else "",
                "topic_type_hash": digest,
            },
        )
        record = TopicRecord(topic, full_type, tuple(offered_qos), digest, channel_id)
        self.topics[topic] = record
        self.counts[topic] = 0
        return record

    def write(
        self,
        topic: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        """Append one CDR-serialized message of a registered topic."""
        record = self.topics.get(topic)
        if record is None:
            raise BagError(f"topic {topic} was not added to the bag")
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        self._mcap.add_message(record.channel_id, log_time_ns, data, publish, sequence)
        self.counts[topic] += 1
        if self.first_time_ns is None or log_time_ns < self.first_time_ns:
            self.first_time_ns = log_time_ns
        if self.last_time_ns is None or log_time_ns > self.last_time_ns:
            self.last_time_ns = log_time_ns

    def metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping of the bag as written so far."""
        start_ns = self.first_time_ns or 0
        duration_ns = (self.last_time_ns or 0) - start_ns
        total = sum(self.counts.values())
        topics = [
            {
                "topic_metadata": {
                    "name": record.name,
                    "type": record.type,
                    "serialization_format": MessageEncoding.CDR,
                    "offered_qos_profiles": [q.to_rosbag2() for q in record.offered_qos],
                    "type_description_hash": record.type_hash,
                },
                "message_count": self.counts[record.name],
            }
            for record in self.topics.values()
        ]
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": STORAGE_IDENTIFIER,
            "duration": {"nanoseconds": duration_ns},
            "starting_time": {"nanoseconds_since_epoch": start_ns},
            "message_count": total,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_path.name],
            "files": [
                {
                    "path": self.mcap_path.name,
                    "starting_time": {"nanoseconds_since_epoch": start_ns},
                    "duration": {"nanoseconds": duration_ns},
                    "message_count": total,
                }
            ],
            "custom_data": {NAMESPACE_KEY: self.namespace},
            "ros_distro": ROS_DISTRO,
        }

    def close(self) -> dict[str, Any]:
        """Finish the MCAP file (summary, statistics) and write ``metadata.yaml``; idempotent.

        Returns the bag information written.
        """
        info = self.metadata()
        if self.closed:
            return info
        self.closed = True
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": _yaml(info)})
        self._mcap.finish()
        self._stream.close()
        temporary = self.path / f".{METADATA_FILE}.tmp"
        temporary.write_text(_yaml({"rosbag2_bagfile_information": info}), encoding="utf-8")
        temporary.replace(self.path / METADATA_FILE)
        return info

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


# --- reading (tests, plots and summaries of a recorded run) ----------------------------------


def read_metadata(path: Path | str) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag directory's ``metadata.yaml``."""
    file = Path(path) / METADATA_FILE
    try:
        return yaml.safe_load(file.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as error:
        raise BagError(f"{file}: not a rosbag2 metadata file ({error})") from None


def read_messages(
    path: Path | str, topics: Iterable[str] | None = None
) -> Iterator[tuple[str, int, Any]]:
    """``(topic, log_time_ns, message)`` of a bag directory in log-time order, deserialized
    with the installed message classes (:mod:`rclpy.serialization`)."""
    from rclpy.serialization import deserialize_message

    info = read_metadata(path)
    classes: dict[str, type] = {}
    wanted = None if topics is None else list(topics)
    for name in info["relative_file_paths"]:
        with (Path(path) / name).open("rb") as stream:
            reader = make_reader(stream)
            for _, channel, message in reader.iter_messages(wanted, log_time_order=True):
                if channel.topic not in classes:
                    schema = reader.get_summary().schemas[channel.schema_id]
                    classes[channel.topic] = message_class(schema.name)
                msg = deserialize_message(message.data, classes[channel.topic])
                yield channel.topic, message.log_time, msg


def bag_namespace(info: Mapping[str, Any]) -> str:
    """The namespace a bag was recorded in (``custom_data``; ``/`` if it does not say)."""
    custom = info.get("custom_data") or {}
    namespace = custom.get(NAMESPACE_KEY, "/") if isinstance(custom, Mapping) else "/"
    return namespace if isinstance(namespace, str) and namespace.startswith("/") else "/"


def topic_counts(info: Mapping[str, Any]) -> dict[str, int]:
    """``{topic: message count}`` of a ``rosbag2_bagfile_information`` mapping."""
    return {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
