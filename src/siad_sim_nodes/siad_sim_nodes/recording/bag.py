"""rosbag2-compatible recordings (metadata.yaml version 9 + MCAP), written and read without rosbag2.

Layout of a recording, as rosbag2 (Kilted) writes it with its MCAP storage plugin:

- FOLDER/metadata.yaml: key `rosbag2_bagfile_information`, version 9, storage `mcap`, relative
  file paths, start time and duration (ns of sim time), per-topic counts, types, serialization
  format `cdr`, offered QoS profiles (a list, v9 style) and type hashes (`RIHS01_...`).
- FOLDER/FOLDER_0.mcap: header profile `ros2`; one schema per type, named `pkg/msg/Type`,
  encoding `ros2msg`, data = the type's .msg text followed by each dependency as
  `\\n` + 80 `=` + `\\nMSG: pkg/Type\\n` + its text (depth first, as rosbag2's
  LocalMessageDefinitionSource does); one channel per topic, message encoding `cdr`, channel
  metadata `offered_qos_profiles` (YAML text) and `topic_type_hash`; zstd-compressed chunks;
  a `rosbag2` metadata record holding the serialized metadata; a full summary section.

Times: an MCAP message's log time is the sim time (ns) at which the recorder received it (the
latest /clock it had seen), its publish time the message's own `stamp` (ns of sim time).

The .msg texts and type hashes come from the installed interface packages (ament index:
share/PKG/msg/TYPE.msg and TYPE.json, the files rosidl generates), so that schemas and hashes
are exactly those of the running system.

Everything here is ROS-free (no rclpy); bad input raises `BagError`, whose message is one line
naming the path and what is accepted.
"""

from __future__ import annotations

import functools
import heapq
import io
import json
import os
import re
import struct
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Header, Message, Schema
from mcap.stream_reader import CRCValidationError, breakup_chunk
from mcap.writer import CompressionType, Writer

from ..errors import ConfigurationError
from ..interface import topics as topic_names

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
ROS_DISTRO = "kilted"
CHUNK_SIZE = 1 << 20
"""Uncompressed bytes after which a chunk is closed regardless of the flush timer (1 MiB)."""
LIBRARY = "siad-sim recorder (mcap-python)"
DEFINITION_DELIMITER = "=" * 80
MCAP_MAGIC = b"\x89MCAP0\r\n"
BACKUP_SUFFIX = ".orig"
_NS = 1_000_000_000

_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset(
    {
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
)


class BagError(ConfigurationError):
    """A path is not a readable siad-sim recording (missing, not a bag, truncated, foreign)."""


# --- interface definitions ------------------------------------------------------------------------


def _split_type(type_name: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> (pkg, 'msg', 'Type')."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise ConfigurationError(f"type {type_name!r} is not accepted; accepted is pkg/msg/Type")


def _interface_file(type_name: str, suffix: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    package, namespace, name = _split_type(type_name)
    try:
        share = Path(get_package_share_directory(package))
    except (KeyError, LookupError, OSError) as exc:
        raise ConfigurationError(
            f"interface package {package!r} not found in the ament index ({exc}); "
            "run under tools/env.sh, which sets AMENT_PREFIX_PATH"
        ) from None
    path = share / namespace / f"{name}{suffix}"
    if not path.is_file():
        raise ConfigurationError(f"{path}: interface file of {type_name} missing")
    return path


@functools.cache
def _msg_text(type_name: str) -> str:
    return _interface_file(type_name, ".msg").read_text()


def _dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        found.add(name if "/" in name else f"{package}/{name}")
    return sorted(found)


@functools.cache
def message_definition(type_name: str) -> str:
    """The complete `ros2msg` definition of TYPE_NAME, byte for byte as rosbag2 stores it."""
    seen: set[str] = set()

    def append(name: str) -> str:
        text = _msg_text(name)
        for dep in _dependencies(text, _split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                text += f"\n{DEFINITION_DELIMITER}\nMSG: {dep}\n" + append(dep)
        return text

    return append(type_name)


@functools.cache
def type_description_hash(type_name: str) -> str:
    """The RIHS01 type hash of TYPE_NAME (from the rosidl-generated TYPE.json)."""
    package, namespace, name = _split_type(type_name)
    full = f"{package}/{namespace}/{name}"
    data = json.loads(_interface_file(type_name, ".json").read_text())
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return entry["hash_string"]
    raise ConfigurationError(f"no type hash of {full} in its type description file")


def stamp_ns(data: bytes) -> int:
    """Sim time (ns) of the leading builtin_interfaces/Time of a CDR message.

    Every type recorded here starts with a Time (`stamp`, or `clock` for /clock): int32 sec and
    uint32 nanosec right after the 4-byte encapsulation header (byte 1 = 1: little endian).
    Times before the epoch are clamped to 0, since MCAP times are unsigned.
    """
    if len(data) < 12:
        raise ValueError(f"CDR message of {len(data)} bytes is too short to hold a Time")
    sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return max(0, sec * _NS + nanosec)


def qos_dict(
    *,
    history: str,
    depth: int,
    reliability: str,
    durability: str,
    deadline_ns: int,
    lifespan_ns: int,
    liveliness: str,
    liveliness_lease_duration_ns: int,
    avoid_ros_namespace_conventions: bool = False,
) -> dict:
    """One offered QoS profile in rosbag2 v9 form (policy names lower case, durations sec/nsec)."""

    def duration(ns: int) -> dict:
        return {"sec": ns // _NS, "nsec": ns % _NS}

    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": duration(deadline_ns),
        "lifespan": duration(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def _qos_text(profiles: list[dict]) -> str:
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False).strip() if profiles else ""


def _qos_from_text(text: str) -> list[dict]:
    if not text:
        return []
    loaded = yaml.safe_load(text)
    return loaded if isinstance(loaded, list) else []


# --- metadata.yaml --------------------------------------------------------------------------------


@dataclass
class TopicInfo:
    """One recorded topic: what metadata.yaml says about it."""

    name: str
    type: str
    offered_qos_profiles: list[dict] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class _FileStats:
    name: str
    message_count: int
    start_ns: int
    end_ns: int


def _metadata(files: list[_FileStats], infos: Iterable[TopicInfo]) -> dict:
    """The `rosbag2_bagfile_information` mapping (version 9)."""
    used = [f for f in files if f.message_count]
    start = min((f.start_ns for f in used), default=0)
    end = max((f.end_ns for f in used), default=0)
    infos = list(infos)
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(t.message_count for t in infos),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": MESSAGE_ENCODING,
                    "offered_qos_profiles": t.offered_qos_profiles,
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in infos
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.name for f in files],
        "files": [
            {
                "path": f.name,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns if f.message_count else 0},
                "duration": {"nanoseconds": f.end_ns - f.start_ns if f.message_count else 0},
                "message_count": f.message_count,
            }
            for f in files
        ],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }


def _dump_metadata(info: dict) -> str:
    return yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False, sort_keys=False)


def _write_metadata(folder: Path, info: dict) -> Path:
    path = folder / METADATA_FILE
    tmp = folder / (METADATA_FILE + ".tmp")
    tmp.write_text(_dump_metadata(info))
    os.replace(tmp, path)
    return path


# --- writing --------------------------------------------------------------------------------------


class BagWriter:
    """Writes one recording: FOLDER/metadata.yaml and FOLDER/FOLDER_0.mcap.

    Declare every topic first (`declare_topic`); metadata.yaml lists all declared topics, also
    those that never get a message. A topic's MCAP channel is opened at its first message, with
    the offered QoS profiles known at that moment (`set_offered_qos`), so that the channel and
    metadata.yaml agree. Chunks close when they exceed CHUNK_SIZE uncompressed bytes or when
    `flush` is called; `flush` also hands everything written to the operating system, so a
    process killed afterwards loses nothing written before it (`repair_bag` recovers it).
    """

    def __init__(self, folder: str | os.PathLike, chunk_size: int = CHUNK_SIZE, library: str = LIBRARY):
        folder = Path(folder)
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise BagError(
                f"{folder}: exists and is not an empty folder; accepted is a new "
                "folder path (a recording is never overwritten)"
            )
        try:
            folder.mkdir(parents=True, exist_ok=True)
            self.mcap_path = folder / f"{folder.name}_0.mcap"
            self._stream = open(self.mcap_path, "wb")
        except OSError as exc:
            raise BagError(f"{folder}: cannot create the recording ({exc.strerror})") from None
        self.folder = folder
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=library)
        self._topics: dict[str, TopicInfo] = {}
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self.last_flush_wall_time = time.time()
        """Wall-clock time (s since the epoch) of the latest `flush`."""
        self.closed = False
        self._final_size = 0

    def declare_topic(self, topic: str, type_name: str) -> None:
        """Record TOPIC of TYPE_NAME (raises ConfigurationError if its definition is missing)."""
        if topic in self._topics:
            raise ValueError(f"topic {topic} declared twice")
        message_definition(type_name)
        self._topics[topic] = TopicInfo(topic, type_name, [], type_description_hash(type_name))

    def set_offered_qos(self, topic: str, profiles: list[dict]) -> None:
        """The publishers' offered QoS of TOPIC; fixed once the topic's channel is open."""
        if topic not in self._channels:
            self._topics[topic].offered_qos_profiles = list(profiles)

    def has_channel(self, topic: str) -> bool:
        return topic in self._channels

    def type_hash(self, topic: str) -> str:
        return self._topics[topic].type_description_hash

    def has_offered_qos(self, topic: str) -> bool:
        return bool(self._topics[topic].offered_qos_profiles)

    def _open_channel(self, topic: str) -> int:
        info = self._topics[topic]
        schema = self._schemas.get(info.type)
        if schema is None:
            schema = self._writer.register_schema(
                info.type, SCHEMA_ENCODING, message_definition(info.type).encode()
            )
            self._schemas[info.type] = schema
        channel = self._writer.register_channel(
            topic,
            MESSAGE_ENCODING,
            schema,
            {
                "offered_qos_profiles": _qos_text(info.offered_qos_profiles),
                "topic_type_hash": info.type_description_hash,
            },
        )
        self._channels[topic] = channel
        return channel

    def write(self, topic: str, log_time_ns: int, publish_time_ns: int, data: bytes) -> None:
        """Append one CDR message of a declared topic (times in ns of sim time)."""
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._open_channel(topic)
        info = self._topics[topic]
        self._writer.add_message(
            channel, log_time_ns, data, publish_time_ns, sequence=info.message_count & 0xFFFFFFFF
        )
        info.message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        self._end_ns = max(self._end_ns, log_time_ns)

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and hand all bytes to the OS."""
        self._writer.flush()
        self.last_flush_wall_time = time.time()

    @property
    def bytes_written(self) -> int:
        """Bytes of the MCAP file written so far (flushed or buffered), B."""
        return self._final_size if self.closed else self._stream.tell()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per declared topic."""
        return {name: info.message_count for name, info in self._topics.items()}

    def metadata(self) -> dict:
        count = sum(self.counts.values())
        stats = _FileStats(self.mcap_path.name, count, self._start_ns or 0, self._end_ns)
        return _metadata([stats], self._topics.values())

    def close(self) -> Path:
        """Finish the MCAP (summary, footer) and write metadata.yaml; returns its path."""
        if self.closed:
            return self.folder / METADATA_FILE
        info = self.metadata()
        self._writer.flush()
        self._writer.add_metadata(
            "rosbag2",
            {
                "serialized_metadata": yaml.safe_dump(info, default_flow_style=False, sort_keys=False),
                "ROS_DISTRO": ROS_DISTRO,
            },
        )
        self._writer.finish()
        self._final_size = self._stream.tell()
        self._stream.close()
        self.closed = True
        return _write_metadata(self.folder, info)


# --- reading and validating ---------------------------------------------------------------------


@dataclass(frozen=True)
class RecordedMessage:
    """One recorded message: CDR bytes plus log time (sim time at receipt) and publish time (stamp)."""

    topic: str
    type: str
    log_time: int  # ns
    publish_time: int  # ns
    data: bytes


def _check_project(pairs: Iterable[tuple[str, str]], where: Path) -> None:
    for topic, type_name in pairs:
        expected = topic_names.TYPES.get(topic)
        if expected != type_name:
            what = "is not a siad-sim topic" if expected is None else f"should be {expected}"
            raise BagError(
                f"{where}: not a siad-sim recording (topic {topic} of type {type_name or 'unknown'} {what})"
            )


def _check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror})") from None
    if head != MCAP_MAGIC:
        raise BagError(
            f"{path}: not an MCAP file (bad magic); accepted is an .mcap file or a rosbag2 folder of them"
        )


def _summary(path: Path):
    """(Header, Summary) of a complete MCAP file; BagError if truncated or corrupt."""
    _check_magic(path)
    try:
        with open(path, "rb") as stream:
            reader = SeekingReader(stream)
            header = reader.get_header()
            stream.seek(-len(MCAP_MAGIC), io.SEEK_END)
            if stream.read() != MCAP_MAGIC:
                raise McapError("no closing magic")
            summary = reader.get_summary()
    except (McapError, struct.error, ValueError, OSError) as exc:
        raise BagError(
            f"{path}: truncated or corrupt MCAP ({exc}); the recorder was probably "
            f"killed: run `siad-sim bag repair` on it"
        ) from None
    if summary is None or summary.statistics is None:
        raise BagError(f"{path}: MCAP has no summary section; run `siad-sim bag repair` on it")
    if header.profile != PROFILE:
        raise BagError(
            f"{path}: MCAP profile {header.profile!r} is not accepted; accepted is "
            f"{PROFILE!r} (a ROS 2 recording)"
        )
    return header, summary


def _topics_of_summary(summary) -> dict[str, TopicInfo]:
    infos: dict[str, TopicInfo] = {}
    counts = summary.statistics.channel_message_counts
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        info = infos.setdefault(
            channel.topic,
            TopicInfo(
                channel.topic,
                schema.name if schema else "",
                _qos_from_text(channel.metadata.get("offered_qos_profiles", "")),
                channel.metadata.get("topic_type_hash", ""),
            ),
        )
        info.message_count += counts.get(channel.id, 0)
    return infos


def _bag_files_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.mcap") if p.is_file())


def _resolve(path: Path) -> Path:
    """A bag folder or .mcap file from PATH, which may also be a bag's metadata.yaml or a run
    folder holding one bag."""
    if not path.exists():
        raise BagError(
            f"{path}: no such file or folder; accepted is a recording (a rosbag2 folder or an .mcap file)"
        )
    if path.is_file() and path.name == METADATA_FILE:
        return path.parent
    if path.is_file() or (path / METADATA_FILE).is_file() or _bag_files_in(path):
        return path
    inner = sorted(
        p for p in path.iterdir() if p.is_dir() and ((p / METADATA_FILE).is_file() or _bag_files_in(p))
    )
    if len(inner) == 1:
        return inner[0]
    if inner:
        raise BagError(
            f"{path}: holds {len(inner)} recordings ({', '.join(p.name for p in inner)}); "
            "accepted is one recording"
        )
    raise BagError(
        f"{path}: not a recording (no {METADATA_FILE}, no .mcap file); accepted is "
        "a rosbag2 folder, an .mcap file or a run folder holding one"
    )


def _load_metadata(folder: Path) -> dict:
    path = folder / METADATA_FILE
    try:
        loaded = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BagError(
            f"{path}: unreadable ({type(exc).__name__}); accepted is rosbag2 "
            "metadata (run `siad-sim bag repair` to rebuild it)"
        ) from None
    info = loaded.get("rosbag2_bagfile_information") if isinstance(loaded, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{path}: not rosbag2 metadata (no rosbag2_bagfile_information)")
    storage = info.get("storage_identifier")
    if storage != STORAGE_IDENTIFIER:
        raise BagError(
            f"{path}: storage {storage!r} is not accepted; accepted is "
            f"{STORAGE_IDENTIFIER!r} (a siad-sim recording)"
        )
    version = info.get("version")
    if not isinstance(version, int) or not 1 <= version <= METADATA_VERSION:
        raise BagError(
            f"{path}: metadata version {version!r} is not accepted; accepted is 1..{METADATA_VERSION}"
        )
    return info


class BagReader:
    """A validated, complete siad-sim recording (see `open_bag`)."""

    def __init__(
        self,
        path: Path,
        files: list[Path],
        topics: dict[str, TopicInfo],
        schemas: dict[str, Schema],
        metadata: dict | None,
        start_ns: int,
        end_ns: int,
        chunk_count: int,
    ):
        self.path = path
        """The bag folder, or the .mcap file itself for a bare file."""
        self.files = files
        self.topics = topics
        """Per topic: type, offered QoS, type hash and message count (from metadata.yaml and MCAP)."""
        self.metadata = metadata
        """The `rosbag2_bagfile_information` mapping, None for a bare .mcap file."""
        self.start_ns = start_ns
        self.end_ns = end_ns
        self.chunk_count = chunk_count
        self._schemas = schemas
        self._decoders: dict[str, object] = {}

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics.values())

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RecordedMessage]:
        """Messages of TOPICS (default all) in log-time order, over all files."""
        wanted = None if topics is None else list(topics)
        streams = [self._file_messages(path, wanted) for path in self.files]
        return heapq.merge(*streams, key=lambda m: m.log_time)

    @staticmethod
    def _file_messages(path: Path, wanted: list[str] | None) -> Iterator[RecordedMessage]:
        with open(path, "rb") as stream:
            for schema, channel, message in SeekingReader(stream).iter_messages(
                topics=wanted, log_time_order=True
            ):
                yield RecordedMessage(
                    channel.topic,
                    schema.name if schema else "",
                    message.log_time,
                    message.publish_time,
                    message.data,
                )

    def definition(self, type_name: str) -> str:
        """The recorded `ros2msg` definition of TYPE_NAME."""
        return self._schemas[type_name].data.decode()

    def decode(self, message: RecordedMessage):
        """The message decoded from its recorded `ros2msg` schema (attribute access, ROS-free)."""
        decoder = self._decoders.get(message.type)
        if decoder is None:
            from mcap_ros2.decoder import DecoderFactory

            decoder = DecoderFactory().decoder_for(MESSAGE_ENCODING, self._schemas[message.type])
            self._decoders[message.type] = decoder
        return decoder(message.data)


def open_bag(path: str | os.PathLike) -> BagReader:
    """Open and validate a recording: a rosbag2 folder, an .mcap file, or a run folder holding one.

    Raises BagError (one line) for a missing path, a folder that is not a bag, a truncated or
    corrupt MCAP, a missing metadata.yaml next to .mcap files, metadata that disagrees with the
    MCAP files, and a bag from another project (a topic that is not a siad-sim topic, or of
    another type).
    """
    bag = _resolve(Path(path))
    metadata = None
    if bag.is_dir():
        if not (bag / METADATA_FILE).is_file():
            raise BagError(
                f"{bag}: has .mcap files but no {METADATA_FILE} (the recorder was "
                "probably killed); run `siad-sim bag repair` on it"
            )
        metadata = _load_metadata(bag)
        names = metadata.get("relative_file_paths") or []
        files = [bag / Path(str(n)).name for n in names]
        missing = [str(f) for f in files if not f.is_file()]
        if not files or missing:
            raise BagError(
                f"{bag}: files named in {METADATA_FILE} missing: {', '.join(missing) or 'none listed'}"
            )
    else:
        files = [bag]
    topics: dict[str, TopicInfo] = {}
    schemas: dict[str, Schema] = {}
    starts, ends, chunks = [], [], 0
    for file in files:
        _, summary = _summary(file)
        _check_project(
            (
                (c.topic, summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "")
                for c in summary.channels.values()
            ),
            file,
        )
        for schema in summary.schemas.values():
            schemas.setdefault(schema.name, schema)
        for name, info in _topics_of_summary(summary).items():
            if name in topics:
                topics[name].message_count += info.message_count
            else:
                topics[name] = info
        stats = summary.statistics
        if stats.message_count:
            starts.append(stats.message_start_time)
            ends.append(stats.message_end_time)
        chunks += stats.chunk_count
    if metadata is not None:
        _check_against_metadata(bag, metadata, topics)
    else:
        topics = {t.name: t for t in sorted(topics.values(), key=_canonical_order)}
    return BagReader(
        bag, files, topics, schemas, metadata, min(starts, default=0), max(ends, default=0), chunks
    )


def _check_against_metadata(bag: Path, metadata: dict, topics: dict[str, TopicInfo]) -> None:
    """Merge metadata.yaml's topic list into TOPICS (in its order); BagError where they disagree."""
    try:
        listed = [
            (t["topic_metadata"], int(t["message_count"]))
            for t in metadata.get("topics_with_message_count") or []
        ]
        pairs = [(meta["name"], meta["type"]) for meta, _ in listed]
    except (KeyError, TypeError, ValueError):
        raise BagError(
            f"{bag / METADATA_FILE}: malformed topics_with_message_count; run "
            "`siad-sim bag repair` to rebuild it"
        ) from None
    _check_project(pairs, bag)
    for meta, count in listed:
        info = topics.get(meta["name"])
        recorded = info.message_count if info else 0
        if count != recorded:
            raise BagError(
                f"{bag}: {METADATA_FILE} counts {count} messages on {meta['name']}, the "
                f"MCAP holds {recorded}; run `siad-sim bag repair` to rebuild it"
            )
        if info is None:
            topics[meta["name"]] = TopicInfo(
                meta["name"],
                meta["type"],
                list(meta.get("offered_qos_profiles") or []),
                meta.get("type_description_hash", ""),
                0,
            )
    unlisted = sorted(set(topics) - {name for name, _ in pairs})
    if unlisted:
        raise BagError(
            f"{bag}: topics {', '.join(unlisted)} are in the MCAP but not in "
            f"{METADATA_FILE}; run `siad-sim bag repair` to rebuild it"
        )
    ordered = {name: topics[name] for name, _ in pairs}
    topics.clear()
    topics.update(ordered)


# --- repair -----------------------------------------------------------------------------------------


@dataclass
class FileRepair:
    """What `repair_bag` did to one .mcap file."""

    path: Path
    backup: Path | None  # the original, kept; None if the file was complete and left untouched
    chunks: int  # complete chunks recovered
    messages: int  # messages recovered
    dropped_bytes: int  # bytes after the last complete record, discarded


@dataclass
class RepairReport:
    """Outcome of `repair_bag`."""

    bag: Path
    files: list[FileRepair]
    metadata_path: Path | None  # None for a bare .mcap file
    metadata_written: bool
    metadata_backup: Path | None
    counts: dict[str, int]

    @property
    def changed(self) -> bool:
        return self.metadata_written or any(f.backup for f in self.files)

    def lines(self) -> list[str]:
        out = []
        for f in self.files:
            if f.backup is None:
                out.append(f"{f.path}: complete, left untouched")
            else:
                out.append(
                    f"{f.path}: rebuilt from {f.chunks} complete chunks, {f.messages} "
                    f"messages recovered, {f.dropped_bytes} trailing bytes dropped; "
                    f"original kept as {f.backup}"
                )
        if self.metadata_path is not None:
            if self.metadata_written:
                kept = f"; previous kept as {self.metadata_backup}" if self.metadata_backup else ""
                out.append(f"{self.metadata_path}: rebuilt{kept}")
            else:
                out.append(f"{self.metadata_path}: already consistent, left untouched")
        out.extend(f"  {topic}: {count} messages" for topic, count in sorted(self.counts.items()))
        return out


def _backup_path(path: Path) -> Path:
    candidate = path.with_name(path.name + BACKUP_SUFFIX)
    index = 1
    while candidate.exists():
        candidate = path.with_name(f"{path.name}{BACKUP_SUFFIX}.{index}")
        index += 1
    return candidate


@dataclass
class _Recovered:
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    chunks: int = 0
    complete: bool = False  # a DataEnd or Footer record was reached
    good_end: int = 0  # offset after the last record read completely


def _scan(path: Path) -> _Recovered:
    """Read PATH record by record, keeping everything up to the first incomplete or bad record."""
    found = _Recovered()
    size = path.stat().st_size
    with open(path, "rb") as stream:
        stream.seek(len(MCAP_MAGIC))
        found.good_end = len(MCAP_MAGIC)
        while True:
            head = stream.read(9)
            if len(head) < 9:
                break
            opcode, length = struct.unpack("<BQ", head)
            if length > size - stream.tell():
                break
            body = stream.read(length)
            record = ReadDataStream(io.BytesIO(body))
            try:
                if opcode == Opcode.HEADER:
                    found.header = Header.read(record)
                elif opcode == Opcode.SCHEMA:
                    schema = Schema.read(record)
                    found.schemas[schema.id] = schema
                elif opcode == Opcode.CHANNEL:
                    channel = Channel.read(record)
                    found.channels[channel.id] = channel
                elif opcode == Opcode.MESSAGE:
                    found.messages.append(Message.read(record, length))
                elif opcode == Opcode.CHUNK:
                    inner = breakup_chunk(Chunk.read(record), validate_crc=True)
                    for item in inner:
                        if isinstance(item, Schema):
                            found.schemas[item.id] = item
                        elif isinstance(item, Channel):
                            found.channels[item.id] = item
                        elif isinstance(item, Message):
                            found.messages.append(item)
                    found.chunks += 1
                elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
                    found.complete = True
                    found.good_end = stream.tell()
                    break
            except (McapError, CRCValidationError, zstandard.ZstdError, struct.error, ValueError):
                break  # a damaged record: everything before it is kept
            found.good_end = stream.tell()
    return found


def _rewrite(found: _Recovered, tmp: Path) -> int:
    """Write the recovered records as a complete MCAP at TMP; returns the messages written."""
    library = (found.header.library if found.header else LIBRARY) + " + siad-sim bag repair"
    written = 0
    with open(tmp, "wb") as stream:
        writer = Writer(stream, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        writer.start(profile=found.header.profile if found.header else PROFILE, library=library)
        schema_ids = {
            old: writer.register_schema(s.name, s.encoding, s.data)
            for old, s in sorted(found.schemas.items())
        }
        channel_ids = {
            old: writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
            )
            for old, c in sorted(found.channels.items())
        }
        for message in found.messages:
            channel = channel_ids.get(message.channel_id)
            if channel is not None:
                writer.add_message(
                    channel, message.log_time, message.data, message.publish_time, message.sequence
                )
                written += 1
        writer.finish()
    return written


def repair_bag(path: str | os.PathLike) -> RepairReport:
    """Rebuild the MCAP summary and metadata.yaml of a recording whose recorder was killed.

    PATH is a bag folder or a bare .mcap file. Each incomplete .mcap is rebuilt from its complete
    records (every chunk that was flushed before the kill); the original is kept next to it as
    NAME.orig (NAME.orig.1, ... if that exists) and is never overwritten. metadata.yaml is
    rebuilt from the (now complete) MCAP files; a previous, inconsistent one is kept as
    metadata.yaml.orig. A complete, consistent recording is left untouched.
    """
    target = Path(path)
    if not target.exists():
        raise BagError(
            f"{target}: no such file or folder; accepted is a recording (a rosbag2 folder or an .mcap file)"
        )
    if target.is_dir():
        files = _bag_files_in(target)
        if not files:
            raise BagError(
                f"{target}: not a recording (no .mcap file to repair); accepted is a "
                "rosbag2 folder with .mcap files, or an .mcap file"
            )
        storage = _storage_of(_read_yaml(target / METADATA_FILE))
        if storage not in (None, STORAGE_IDENTIFIER):
            raise BagError(
                f"{target / METADATA_FILE}: storage {storage!r} is not accepted; "
                f"accepted is {STORAGE_IDENTIFIER!r} (a siad-sim recording)"
            )
    else:
        files = [target]
    plans = []
    for file in files:
        _check_magic(file)
        found = _scan(file)
        _check_project(
            (
                (c.topic, found.schemas[c.schema_id].name if c.schema_id in found.schemas else "")
                for c in found.channels.values()
            ),
            file,
        )
        plans.append((file, found))
    repairs = []
    for file, found in plans:
        if found.complete and _is_complete(file):
            repairs.append(FileRepair(file, None, found.chunks, len(found.messages), 0))
            continue
        tmp = file.with_name(file.name + ".repairing")
        written = _rewrite(found, tmp)
        backup = _backup_path(file)
        os.replace(file, backup)
        os.replace(tmp, file)
        repairs.append(
            FileRepair(file, backup, found.chunks, written, backup.stat().st_size - found.good_end)
        )
    infos: dict[str, TopicInfo] = {}
    stats = []
    for file in files:
        _, summary = _summary(file)
        for name, info in _topics_of_summary(summary).items():
            if name in infos:
                infos[name].message_count += info.message_count
            else:
                infos[name] = info
        s = summary.statistics
        stats.append(_FileStats(file.name, s.message_count, s.message_start_time, s.message_end_time))
    counts = {name: info.message_count for name, info in infos.items()}
    if not target.is_dir():
        return RepairReport(target, repairs, None, False, None, counts)
    meta_path = target / METADATA_FILE
    backup = None
    if meta_path.is_file():
        if not any(r.backup for r in repairs) and _is_consistent(target):
            return RepairReport(target, repairs, meta_path, False, None, counts)
        backup = _backup_path(meta_path)
        os.replace(meta_path, backup)
    _write_metadata(target, _metadata(stats, sorted(infos.values(), key=_canonical_order)))
    return RepairReport(target, repairs, meta_path, True, backup, counts)


def _read_yaml(path: Path):
    """The parsed YAML file at PATH, or None if it is missing or unreadable."""
    try:
        return yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None


def _storage_of(loaded) -> str | None:
    info = loaded.get("rosbag2_bagfile_information") if isinstance(loaded, dict) else None
    return info.get("storage_identifier") if isinstance(info, dict) else None


def _is_consistent(folder: Path) -> bool:
    try:
        open_bag(folder)
    except BagError:
        return False
    return True


def _canonical_order(info: TopicInfo) -> tuple[int, str]:
    """Sort key: the order of topics.TYPES, then by name."""
    order = list(topic_names.TYPES)
    return (order.index(info.name) if info.name in order else len(order), info.name)


def _is_complete(path: Path) -> bool:
    try:
        _summary(path)
    except BagError:
        return False
    return True
