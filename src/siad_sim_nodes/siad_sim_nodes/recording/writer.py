"""Writing one recording: FOLDER/metadata.yaml and FOLDER/FOLDER_0.mcap, as rosbag2 writes them.

Inside the MCAP (rosbag2 Kilted, MCAP storage plugin): header profile `ros2`; one schema per
type, named `pkg/msg/Type`, encoding `ros2msg` (recording.definitions); one channel per topic,
message encoding `cdr`, channel metadata `offered_qos_profiles` (YAML text) and
`topic_type_hash`; zstd-compressed chunks with CRCs; a CRC of the whole data section; a
`rosbag2` metadata record holding the serialized metadata; a full summary section.

Times: an MCAP message's log time is the sim time (ns) at which the recorder received it (the
latest /clock it had seen), its publish time the message's own `stamp` (ns of sim time).

When a write fails (disk full, file size limit, I/O error), the writer cuts the MCAP back to
the end of its last complete record, closes it and raises RecordingError: the file then holds
every chunk completed before, which `siad-sim bag repair` turns into a complete recording.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from ..errors import BagError, RecordingError
from .definitions import SCHEMA_ENCODING, message_definition, type_description_hash
from .metadata import (
    MESSAGE_ENCODING,
    METADATA_FILE,
    ROS_DISTRO,
    FileStats,
    TopicInfo,
    metadata_mapping,
    qos_text,
    write_metadata,
)

PROFILE = "ros2"
CHUNK_SIZE = 1 << 20
"""Uncompressed bytes after which a chunk is closed regardless of the flush timer (1 MiB)."""
LIBRARY = "siad-sim recorder (mcap-python)"


class RecordFile:
    """An unbuffered output file whose writes are all-or-error, with the end of the last one.

    mcap's Writer hands over whole records per write; a short write (which the operating
    system may do when the disk fills) is completed or turned into the OSError that explains
    it, and `record_end` always sits at a record boundary.
    """

    def __init__(self, path: Path):
        self.path = path
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self.position = 0
        self.record_end = 0
        """Bytes of the file up to the end of the last complete write."""

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        while view:
            written = os.write(self.fd, view)
            self.position += written
            view = view[written:]
        self.record_end = self.position
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        """Nothing is buffered here (each write goes to the operating system at once)."""

    def cut_and_close(self) -> None:
        """Truncate to `record_end` (drops a partly written record) and close; never raises."""
        try:
            os.ftruncate(self.fd, self.record_end)
        except OSError:
            pass
        self.close()

    def close(self) -> None:
        if self.fd >= 0:
            try:
                os.close(self.fd)
            finally:
                self.fd = -1


class BagWriter:
    """Writes one recording: FOLDER/metadata.yaml and FOLDER/FOLDER_0.mcap.

    Declare every topic first (`declare_topic`); metadata.yaml lists all declared topics, also
    those that never get a message. A topic's MCAP channel is opened at its first message, with
    the offered QoS profiles known at that moment (`set_offered_qos`), so that the channel and
    metadata.yaml agree. Chunks close when they exceed CHUNK_SIZE uncompressed bytes or when
    `flush` is called; every write goes to the operating system at once, so a process killed
    after a flush loses nothing written before it (`repair_bag` recovers it).

    A failed write raises RecordingError (see the module docstring); the writer is then
    `failed` and every later call raises the same error.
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
            self._file = RecordFile(self.mcap_path)
        except OSError as exc:
            raise BagError(f"{folder}: cannot create the recording ({exc.strerror})") from None
        self.folder = folder
        self.failed: RecordingError | None = None
        self._topics: dict[str, TopicInfo] = {}
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self.last_flush_wall_time = time.time()
        """Wall-clock time (s since the epoch) of the latest `flush`."""
        self.closed = False
        self._writer = Writer(
            self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_data_crcs=True
        )
        self._guard(lambda: self._writer.start(profile=PROFILE, library=library))

    def _guard(self, action):
        """Run ACTION; on OSError cut the file to its last complete record and raise RecordingError."""
        if self.failed is not None:
            raise self.failed
        try:
            return action()
        except OSError as exc:
            self._file.cut_and_close()
            self.closed = True
            written = sum(self.counts.values())
            self.failed = RecordingError(
                f"{self.folder}: cannot write the recording ({exc.strerror or type(exc).__name__}) after "
                f"{written} messages; {self.mcap_path.name} keeps the chunks completed before "
                f"({self._file.record_end} bytes): free space, then run `siad-sim bag repair {self.folder}`"
            )
            raise self.failed from None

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
                "offered_qos_profiles": qos_text(info.offered_qos_profiles),
                "topic_type_hash": info.type_description_hash,
            },
        )
        self._channels[topic] = channel
        return channel

    def write(self, topic: str, log_time_ns: int, publish_time_ns: int, data: bytes) -> None:
        """Append one CDR message of a declared topic (times in ns of sim time)."""
        if self.failed is not None:
            raise self.failed
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._guard(lambda: self._open_channel(topic))
        info = self._topics[topic]
        self._guard(
            lambda: self._writer.add_message(
                channel, log_time_ns, data, publish_time_ns, sequence=info.message_count & 0xFFFFFFFF
            )
        )
        info.message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        self._end_ns = max(self._end_ns, log_time_ns)

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and hand all bytes to the OS."""
        self._guard(self._writer.flush)
        self.last_flush_wall_time = time.time()

    @property
    def bytes_written(self) -> int:
        """Bytes of the MCAP file written so far, B."""
        return self._file.record_end

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per declared topic."""
        return {name: info.message_count for name, info in self._topics.items()}

    def metadata(self) -> dict:
        count = sum(self.counts.values())
        stats = FileStats(self.mcap_path.name, count, self._start_ns or 0, self._end_ns)
        return metadata_mapping([stats], self._topics.values())

    def close(self) -> Path:
        """Finish the MCAP (summary, footer) and write metadata.yaml; returns its path.

        RecordingError if the disk is full: the MCAP is then cut back to its last complete
        record, or, if only metadata.yaml could not be written, complete without it.
        """
        if self.failed is not None:
            raise self.failed
        if self.closed:
            return self.folder / METADATA_FILE
        info = self.metadata()

        def finish() -> None:
            self._writer.flush()
            self._writer.add_metadata(
                "rosbag2",
                {
                    "serialized_metadata": yaml.safe_dump(info, default_flow_style=False, sort_keys=False),
                    "ROS_DISTRO": ROS_DISTRO,
                },
            )
            self._writer.finish()
            self._file.close()

        self._guard(finish)
        self.closed = True
        try:
            return write_metadata(self.folder, info)
        except OSError as exc:
            self.failed = RecordingError(
                f"{self.folder}: cannot write {METADATA_FILE} ({exc.strerror or type(exc).__name__}); "
                f"{self.mcap_path.name} is complete: free space, then run `siad-sim bag repair "
                f"{self.folder}` to write it"
            )
            raise self.failed from None
