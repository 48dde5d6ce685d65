"""Reading a siad-sim recording: a rosbag2 folder (metadata.yaml + .mcap), a bare .mcap file, or a
run folder holding one recording.

`open_bag` checks what it opens and raises BagError (one line: the path, what is wrong, what is
accepted) for a missing path, something that is not a recording, a truncated or damaged MCAP,
a metadata.yaml that is refused or disagrees with the MCAP files, and a recording of another
project (a topic that is not a siad-sim topic, or of another type). With `verify=True` it also
reads every chunk of every file (recording.mcapfile.verify_file) and names the first damaged
one by its byte offset; without, chunks are checked when their messages are read.

Messages come as `RecordedMessage` (CDR bytes and times) in log-time order over all files;
`BagReader.fields` reads fixed fields at the offsets of interface.layouts, `decode` and
`decoded_messages` decode with pluggable decoder factories (recording.decoders; by default
mcap_ros2's, from the schemas recorded in the bag). Everything here is ROS-free.
"""

from __future__ import annotations

import hashlib
import heapq
import os
import stat
import uuid
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.decoder import DecoderFactory
from mcap.records import Schema

from ..errors import BagError
from ..interface import topics as topic_names
from ..interface.layouts import FieldReader
from . import mcapfile
from .decoders import default_decoder_factories
from .metadata import (
    MESSAGE_ENCODING,
    METADATA_FILE,
    REBUILD_HINT,
    BagMetadata,
    TopicInfo,
    load_metadata,
    qos_profiles,
)
from .writer import PROFILE

ACCEPTED = "accepted is a recording (a rosbag2 folder, an .mcap file or a run folder holding one)"


@dataclass(frozen=True)
class RecordedMessage:
    """One recorded message: CDR bytes plus log time (sim time at receipt) and publish time (stamp)."""

    topic: str
    type: str
    log_time: int  # ns
    publish_time: int  # ns
    data: bytes


def bag_files_in(folder: Path) -> list[Path]:
    """The .mcap files directly in FOLDER, sorted by name."""
    try:
        return sorted(p for p in folder.glob("*.mcap") if p.is_file())
    except OSError:
        return []


def resolve(path: Path) -> Path:
    """A bag folder or .mcap file from PATH, which may also be a bag's metadata.yaml or a run
    folder holding one bag."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise BagError(f"{path}: no such file or folder; {ACCEPTED}") from None
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror}); {ACCEPTED}") from None
    except ValueError:  # a NUL, or a lone surrogate the file system cannot encode
        raise BagError(f"{path!r}: not a file name; {ACCEPTED}") from None
    if stat.S_ISREG(mode):
        return path.parent if path.name == METADATA_FILE else path
    if not stat.S_ISDIR(mode):
        raise BagError(f"{path}: not a regular file or folder; {ACCEPTED}")
    if (path / METADATA_FILE).exists() or bag_files_in(path):
        return path
    try:
        entries = sorted(path.iterdir())
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror}); {ACCEPTED}") from None
    inner = [p for p in entries if p.is_dir() and ((p / METADATA_FILE).is_file() or bag_files_in(p))]
    if len(inner) == 1:
        return inner[0]
    if inner:
        raise BagError(
            f"{path}: holds {len(inner)} recordings ({', '.join(p.name for p in inner)}); "
            "accepted is one recording"
        )
    raise BagError(f"{path}: not a rosbag2 recording: no {METADATA_FILE} and no .mcap file; {ACCEPTED}")


def check_project(
    pairs: Iterable[tuple[str, str]], where: Path, required: Mapping[str, str] | None = None
) -> None:
    """BagError unless every (topic, type) of PAIRS is a siad-sim topic of its type and every
    REQUIRED topic is present with its type."""
    pairs = list(pairs)
    present = dict(pairs)
    for topic, type_name in (required or {}).items():
        if topic not in present:
            listed = ", ".join(sorted(present)) or "none"
            raise BagError(
                f"{where}: not a siad-sim recording: no {topic} of type {type_name} (its topics: {listed})"
            )
        if present[topic] != type_name:
            raise BagError(
                f"{where}: not a siad-sim recording: {topic} has type {present[topic] or 'unknown'}, "
                f"expected {type_name}"
            )
    for topic, type_name in pairs:
        expected = topic_names.TYPES.get(topic)
        if expected is None:
            raise BagError(
                f"{where}: not a siad-sim recording: topic {topic} ({type_name or 'no type'}) is not a "
                "siad-sim topic"
            )
        if type_name != expected:
            raise BagError(
                f"{where}: not a siad-sim recording: {topic} has type {type_name or 'unknown'}, "
                f"expected {expected}"
            )


def canonical_order(info: TopicInfo) -> tuple[int, str]:
    """Sort key of topics: the order of topics.TYPES, then by name."""
    order = list(topic_names.TYPES)
    return (order.index(info.name) if info.name in order else len(order), info.name)


@dataclass
class _Channel:
    topic: str
    type: str
    message_encoding: str
    schema: Schema | None


class BagReader:
    """An opened, checked siad-sim recording (see `open_bag`)."""

    def __init__(
        self,
        path: Path,
        summaries: list[mcapfile.FileSummary],
        topics: dict[str, TopicInfo],
        metadata: BagMetadata | None,
        decoder_factories: Iterable[DecoderFactory] | None = None,
    ):
        self.path = path
        """The bag folder, or the .mcap file itself for a bare file."""
        self.files = [s.path for s in summaries]
        self.topics = topics
        """Per topic: type, offered QoS, type hash and message count (from metadata.yaml and MCAP)."""
        self.metadata = metadata.info if metadata else None
        """The `rosbag2_bagfile_information` mapping, None for a bare .mcap file."""
        self.custom_data: dict = dict(metadata.custom_data) if metadata else {}
        """metadata.yaml's custom_data (empty for a bare .mcap file)."""
        used = [s.statistics for s in summaries if s.statistics.message_count]
        self.start_ns = min((s.message_start_time for s in used), default=0)
        self.end_ns = max((s.message_end_time for s in used), default=0)
        self.chunk_count = sum(s.statistics.chunk_count for s in summaries)
        self.verified = False
        """True once every chunk of every file was checked (`verify`)."""
        self._summaries = summaries
        self._schemas: dict[str, Schema] = {}
        self._channels: dict[str, _Channel] = {}
        for summary in summaries:
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                type_name = schema.name if schema else ""
                known = self._schemas.get(type_name)
                if schema is not None and known is not None and known.data != schema.data:
                    raise BagError(
                        f"{path}: {type_name} has two different definitions in the recording's files; "
                        "accepted is one definition per type"
                    )
                if schema is not None:
                    self._schemas.setdefault(type_name, schema)
                self._channels.setdefault(
                    channel.topic, _Channel(channel.topic, type_name, channel.message_encoding, schema)
                )
        self._factories = list(decoder_factories) if decoder_factories is not None else None
        self._decoders: dict[str, Any] = {}

    @property
    def name(self) -> str:
        """The recording's name: the folder name, or the file name without .mcap."""
        return self.path.stem if self.path.is_file() else self.path.name

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics.values())

    def verify(self) -> list[mcapfile.Verification]:
        """Read and check every chunk of every file; BagError naming the first damaged one."""
        results = [mcapfile.verify_file(summary) for summary in self._summaries]
        self.verified = True
        return results

    def recording_id(self) -> str:
        """An id derived from the MCAP bytes: the same recording always gives the same id."""
        digest = hashlib.sha256()
        for path in self.files:
            with mcapfile.open_regular_file(path) as handle:
                for block in iter(lambda: handle.read(1 << 20), b""):
                    digest.update(block)
        return str(uuid.UUID(bytes=digest.digest()[:16]))

    # messages ------------------------------------------------------------------------------------

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RecordedMessage]:
        """Messages of TOPICS (default all) in log-time order over all files (file order on ties).

        A damaged chunk raises BagError with its byte offset when it is reached.
        """
        wanted = None if topics is None else set(topics)
        streams = [self._file_messages(summary, wanted) for summary in self._summaries]
        return heapq.merge(*streams, key=lambda m: m.log_time) if len(streams) > 1 else iter(streams[0])

    def _file_messages(
        self, summary: mcapfile.FileSummary, wanted: set[str] | None
    ) -> Iterator[RecordedMessage]:
        names = {}
        for channel_id, channel in summary.channels.items():
            if wanted is None or channel.topic in wanted:
                schema = summary.schemas.get(channel.schema_id)
                names[channel_id] = (channel.topic, schema.name if schema else "")
        if not names:
            return
        if not summary.chunk_indexes:
            found = [m for m in mcapfile.unchunked_messages(summary) if m.channel_id in names]
            for m in sorted(found, key=lambda m: m.log_time):
                yield RecordedMessage(*names[m.channel_id], m.log_time, m.publish_time, m.data)
            return
        # chunks in order of their first log time; a chunk is read only once every message
        # before its start has been yielded, so at most the overlapping chunks are in memory
        pending = sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset))
        wanted_ids = None if wanted is None else set(names)
        heap: list = []
        sequence = 0
        next_chunk = 0
        with mcapfile.ChunkReader(summary) as chunks:
            while next_chunk < len(pending) or heap:
                while next_chunk < len(pending) and (
                    not heap or pending[next_chunk].message_start_time <= heap[0][0]
                ):
                    for m in chunks.read(pending[next_chunk], wanted_ids).messages:
                        if m.channel_id in names:
                            heapq.heappush(heap, (m.log_time, sequence, m))
                            sequence += 1
                    next_chunk += 1
                if heap:
                    _, _, m = heapq.heappop(heap)
                    yield RecordedMessage(*names[m.channel_id], m.log_time, m.publish_time, m.data)

    def fields(self, readers: Mapping[str, FieldReader]) -> Iterator[tuple[RecordedMessage, tuple]]:
        """(message, field values) of the topics of READERS, each read with its topic's reader
        (interface.layouts), in log-time order; BagError if a message is too short."""
        for message in self.messages(readers):
            try:
                values = readers[message.topic].read(message.data)
            except ValueError as exc:
                raise BagError(
                    f"{self.path}: a {message.topic} message (log time {message.log_time} ns) is "
                    f"damaged: {exc}"
                ) from None
            yield message, values

    # decoding ------------------------------------------------------------------------------------

    def definition(self, type_name: str) -> str:
        """The recorded definition (schema text) of TYPE_NAME."""
        return self._schemas[type_name].data.decode("utf-8", "replace")

    def decode(self, message: RecordedMessage):
        """MESSAGE decoded by the first decoder factory that accepts its channel (see module doc)."""
        decoder = self._decoders.get(message.topic)
        if decoder is None:
            decoder = self._decoder(message.topic)
        try:
            return decoder(message.data)
        except Exception as exc:  # decoders raise struct.error, ValueError, IndexError, ... on bad CDR
            raise BagError(
                f"{self.path}: a {message.topic} message (log time {message.log_time} ns) cannot be "
                f"decoded as {message.type} ({type(exc).__name__}: {exc})"
            ) from None

    def decoded_messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[RecordedMessage, Any]]:
        """(message, decoded message) of TOPICS (default all) in log-time order."""
        for message in self.messages(topics):
            yield message, self.decode(message)

    def _decoder(self, topic: str):
        channel = self._channels[topic]
        if self._factories is None:
            self._factories = default_decoder_factories()
        for factory in self._factories:
            try:
                decoder = factory.decoder_for(channel.message_encoding, channel.schema)
            except Exception as exc:  # a schema that does not parse
                raise BagError(
                    f"{self.path}: the recorded definition of {channel.type or topic} cannot be used "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            if decoder is not None:
                self._decoders[topic] = decoder
                return decoder
        encoding = channel.schema.encoding if channel.schema else "none"
        raise BagError(
            f"{self.path}: no decoder for {topic} (message encoding {channel.message_encoding!r}, "
            f"schema encoding {encoding!r}); accepted are cdr messages with ros2msg schemas"
        )


def open_bag(
    path: str | os.PathLike,
    *,
    verify: bool = False,
    required: Mapping[str, str] | None = None,
    decoder_factories: Iterable[DecoderFactory] | None = None,
) -> BagReader:
    """Open and check a recording (see the module docstring).

    VERIFY: also read every chunk now (see BagReader.verify). REQUIRED: topic -> type that
    must be present. DECODER_FACTORIES: used by `decode`, in order (default: mcap_ros2's).
    """
    bag = resolve(Path(path))
    metadata = None
    if bag.is_dir():
        if not (bag / METADATA_FILE).exists():
            raise BagError(
                f"{bag}: has .mcap files but no {METADATA_FILE} (the recorder was "
                "probably killed); run `siad-sim bag repair` on it"
            )
        metadata = load_metadata(bag)
        files = [bag / name for name in metadata.file_names]
        missing = [f.name for f in files if not f.is_file()]
        if missing:
            raise BagError(
                f"{bag}: files named in {METADATA_FILE} missing or not regular files: {', '.join(missing)}"
            )
    else:
        files = [bag]
    summaries = [mcapfile.read_summary(file) for file in files]
    pairs = []
    for summary in summaries:
        if summary.header.profile != PROFILE:
            raise BagError(
                f"{summary.path}: MCAP profile {summary.header.profile!r} is not accepted; accepted is "
                f"{PROFILE!r} (a ROS 2 recording)"
            )
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            pairs.append((channel.topic, schema.name if schema else ""))
            if channel.message_encoding != MESSAGE_ENCODING:
                raise BagError(
                    f"{summary.path}: {channel.topic} is encoded as {channel.message_encoding!r}; "
                    "accepted is cdr"
                )
    check_project(pairs, bag, required)
    topics: dict[str, TopicInfo] = {}
    for summary in summaries:
        for name, info in topics_of_summary(summary).items():
            if name not in topics:
                topics[name] = info
            elif topics[name].type != info.type:
                raise BagError(f"{bag}: topic {name} has two types, {topics[name].type} and {info.type}")
            else:
                topics[name].message_count += info.message_count
    if metadata is not None:
        check_project(((t.name, t.type) for t in metadata.topics), bag / METADATA_FILE)
        topics = _merge_metadata(bag, metadata, topics, summaries)
    else:
        topics = {t.name: t for t in sorted(topics.values(), key=canonical_order)}
    reader = BagReader(bag, summaries, topics, metadata, decoder_factories)
    if verify:
        reader.verify()
    return reader


def topics_of_summary(summary: mcapfile.FileSummary) -> dict[str, TopicInfo]:
    """Topics of one MCAP file, from its summary: type, offered QoS, type hash, message count."""
    infos: dict[str, TopicInfo] = {}
    counts = summary.statistics.channel_message_counts
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        info = infos.setdefault(
            channel.topic,
            TopicInfo(
                channel.topic,
                schema.name if schema else "",
                qos_profiles(
                    channel.metadata.get("offered_qos_profiles", ""),
                    f"{summary.path}: channel {channel.topic}",
                ),
                channel.metadata.get("topic_type_hash", ""),
            ),
        )
        info.message_count += counts.get(channel.id, 0)
    return infos


def _merge_metadata(
    bag: Path, metadata: BagMetadata, topics: dict[str, TopicInfo], summaries: list[mcapfile.FileSummary]
) -> dict[str, TopicInfo]:
    """metadata.yaml's topics (in its order) merged with the MCAP's; BagError where they disagree."""
    where = bag / METADATA_FILE
    for summary in summaries:
        listed = metadata.file_counts.get(summary.path.name)
        if listed is not None and listed != summary.statistics.message_count:
            raise BagError(
                f"{where}: counts {listed} messages in {summary.path.name}, the file holds "
                f"{summary.statistics.message_count}; {REBUILD_HINT}"
            )
    merged: dict[str, TopicInfo] = {}
    for entry in metadata.topics:
        info = topics.get(entry.name)
        recorded = info.message_count if info else 0
        if info is not None and info.type != entry.type:
            raise BagError(
                f"{where}: says {entry.name} is of type {entry.type}, the MCAP says {info.type}; "
                f"{REBUILD_HINT}"
            )
        if entry.message_count != recorded:
            raise BagError(
                f"{bag}: {METADATA_FILE} counts {entry.message_count} messages on {entry.name}, the "
                f"MCAP holds {recorded}; {REBUILD_HINT}"
            )
        merged[entry.name] = info if info is not None else entry
    unlisted = sorted(set(topics) - set(merged))
    if unlisted:
        raise BagError(
            f"{bag}: topics {', '.join(unlisted)} are in the MCAP but not in {METADATA_FILE}; {REBUILD_HINT}"
        )
    return merged
