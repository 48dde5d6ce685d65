"""Reading a siad-sim recording: a rosbag2 folder (metadata.yaml + .mcap) or a bare .mcap file.

The MCAP files are read with the `mcap` library and each channel's CDR payloads are decoded
with a `rosbags` typestore built from the bag's own schemas (ros2msg, or ros2idl), so a
recording needs nothing installed to be replayed and older message versions decode as they
were written. metadata.yaml only names the files; topics and types come from the MCAP
channels themselves.

Every problem with the input raises BagError (a ConfigurationError: `siad-sim` prints one line
and exits with status 2): a missing path, a folder that is not a rosbag2 recording, a
truncated or corrupt MCAP, a bag of another project (no /attitude/pitch of type
siad_msgs/msg/PitchState), a known topic of the wrong type.
"""

from __future__ import annotations

import hashlib
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigurationError
from ..interface import topics as T

MCAP_MAGIC = b"\x89MCAP0\r\n"
ACCEPTED = "accepted is a rosbag2 folder (metadata.yaml + .mcap) or an .mcap file written by siad-sim"


class BagError(ConfigurationError):
    """The recording cannot be replayed (message: one line, what is wrong and what is accepted)."""


@dataclass
class Channel:
    topic: str
    msgtype: str  # schema name, e.g. siad_msgs/msg/PitchState
    encoding: str  # message encoding (cdr)
    schema_encoding: str  # ros2msg or ros2idl
    schema: str  # schema text
    count: int | None  # messages, from the MCAP summary (None if it has no statistics)


@dataclass
class Bag:
    """An opened (validated) recording."""

    path: Path
    files: list[Path]
    channels: dict[str, Channel]  # by topic
    custom_data: dict = field(default_factory=dict)  # metadata.yaml custom_data

    @property
    def name(self) -> str:
        return self.path.stem if self.path.is_file() else self.path.name

    def recording_id(self) -> str:
        """A recording id derived from the MCAP bytes: the same bag always gives the same id."""
        digest = hashlib.sha256()
        for path in self.files:
            with open(path, "rb") as handle:
                for block in iter(lambda: handle.read(1 << 20), b""):
                    digest.update(block)
        return str(uuid.UUID(bytes=digest.digest()[:16]))


def open_bag(path, *, required: dict[str, str] | None = None, known: dict[str, str] | None = None) -> Bag:
    """Validate the recording at `path` and read its channel list.

    required: topic -> type that must be present (default: /attitude/pitch as PitchState);
    known: topic -> type that, if present, must have that type (default: topics.TYPES).
    """
    required = {T.PITCH: T.TYPES[T.PITCH]} if required is None else required
    known = dict(T.TYPES) if known is None else known
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or folder; {ACCEPTED}")
    custom: dict = {}
    if path.is_dir():
        files, custom = _folder_files(path)
    elif path.suffix == ".mcap":
        files = [path]
    else:
        raise BagError(f"{path}: not a recording (neither a folder nor an .mcap file); {ACCEPTED}")

    channels: dict[str, Channel] = {}
    for file in files:
        for channel in _read_channels(file):
            seen = channels.get(channel.topic)
            if seen is not None and seen.msgtype != channel.msgtype:
                raise BagError(
                    f"{path}: topic {channel.topic} has two types, {seen.msgtype} and "
                    f"{channel.msgtype}; {ACCEPTED}"
                )
            if seen is not None and seen.count is not None and channel.count is not None:
                channel.count += seen.count
            channels[channel.topic] = channel

    for topic, msgtype in required.items():
        channel = channels.get(topic)
        if channel is None:
            listed = ", ".join(sorted(channels)) or "none"
            raise BagError(
                f"{path}: not a siad-sim recording: no {topic} of type {msgtype} (its topics: {listed})"
            )
        if channel.msgtype != msgtype:
            raise BagError(
                f"{path}: not a siad-sim recording: {topic} has type {channel.msgtype}, expected {msgtype}"
            )
    for topic, channel in channels.items():
        expected = known.get(topic)
        if expected is not None and channel.msgtype != expected:
            raise BagError(
                f"{path}: {topic} has type {channel.msgtype}, expected {expected} "
                f"(a recording of another project or version?)"
            )
        if channel.encoding != "cdr":
            if topic in known:
                raise BagError(f"{path}: {topic} is encoded as {channel.encoding!r}; accepted is cdr")
    return Bag(path=path, files=files, channels=channels, custom_data=custom)


def _folder_files(path: Path) -> tuple[list[Path], dict]:
    metadata = path / "metadata.yaml"
    if not metadata.is_file():
        mcaps = sorted(path.glob("*.mcap"))
        hint = f" (it holds {mcaps[0].name}: pass that file)" if len(mcaps) == 1 else ""
        raise BagError(f"{path}: not a rosbag2 recording: no metadata.yaml{hint}; {ACCEPTED}")
    import yaml

    try:
        data = yaml.safe_load(metadata.read_text())
        info = data["rosbag2_bagfile_information"]
        storage = info.get("storage_identifier")
        names = [str(p) for p in (info.get("relative_file_paths") or [])]
        custom = info.get("custom_data") or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, AttributeError) as exc:
        reason = exc.__class__.__name__ if not str(exc) else str(exc).splitlines()[0]
        raise BagError(f"{metadata}: not a rosbag2 metadata file ({reason}); {ACCEPTED}") from None
    if storage != "mcap":
        raise BagError(f"{path}: storage {storage!r} is not supported; accepted is mcap")
    files = [path / Path(name).name for name in names] or sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: metadata.yaml names no .mcap file and the folder holds none; {ACCEPTED}")
    missing = [f.name for f in files if not f.is_file()]
    if missing:
        raise BagError(f"{path}: missing recording file(s) {', '.join(missing)} named in metadata.yaml")
    return files, custom if isinstance(custom, dict) else {}


def _check_ends(file: Path) -> None:
    try:
        size = file.stat().st_size
        with open(file, "rb") as handle:
            head = handle.read(len(MCAP_MAGIC))
            handle.seek(max(size - len(MCAP_MAGIC), 0))
            tail = handle.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise BagError(f"{file}: cannot read ({exc.strerror})") from None
    if head != MCAP_MAGIC:
        raise BagError(f"{file}: not an MCAP file (bad magic); {ACCEPTED}")
    if tail != MCAP_MAGIC or size < 2 * len(MCAP_MAGIC):
        raise BagError(
            f"{file}: truncated MCAP ({size} bytes, no footer: the recording was not "
            "closed); accepted is a complete recording"
        )


def _read_channels(file: Path) -> list[Channel]:
    from mcap.reader import make_reader

    _check_ends(file)
    try:
        with open(file, "rb") as handle:
            reader = make_reader(handle)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None:  # no summary section: scan (rare: writers normally write one)
                return _scan_channels(file)
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            out = []
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                out.append(_channel(channel, schema, counts.get(channel.id) if counts else None))
    except BagError:
        raise
    except Exception as exc:  # mcap raises many types for corrupt files
        raise BagError(f"{file}: corrupt MCAP ({_reason(exc)}); accepted is a complete recording") from None
    if header.profile not in ("ros2", ""):
        raise BagError(f"{file}: MCAP profile {header.profile!r} is not a ROS 2 recording; {ACCEPTED}")
    return out


def _scan_channels(file: Path) -> list[Channel]:
    from mcap.records import Channel as McapChannel
    from mcap.records import Message, Schema

    schemas, channels, counts = {}, {}, {}
    with open(file, "rb") as handle:
        for record in _records(handle):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, McapChannel):
                channels[record.id] = record
            elif isinstance(record, Message):
                counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
    return [_channel(c, schemas.get(c.schema_id), counts.get(c.id, 0)) for c in channels.values()]


def _records(handle):
    from mcap.stream_reader import StreamReader

    yield from StreamReader(handle, skip_magic=False).records


def _channel(channel, schema, count) -> Channel:
    return Channel(
        topic=channel.topic,
        msgtype=schema.name if schema else "",
        encoding=channel.message_encoding,
        schema_encoding=schema.encoding if schema else "",
        schema=schema.data.decode("utf-8", "replace") if schema else "",
        count=count,
    )


def _reason(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{exc.__class__.__name__}: {text}" if text else exc.__class__.__name__


def typestore_for(bag: Bag, topics):
    """A rosbags typestore holding the types of `topics` as the bag's schemas define them."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
    from rosbags.typesys.base import TypesysError

    store = get_typestore(Stores.EMPTY)
    types = {}
    for topic in topics:
        channel = bag.channels.get(topic)
        if channel is None:
            continue
        try:
            if channel.schema_encoding == "ros2msg":
                types.update(get_types_from_msg(channel.schema, channel.msgtype))
            elif channel.schema_encoding == "ros2idl":
                for part in channel.schema.split("=" * 80 + "\n"):
                    if part.startswith("IDL: "):
                        part = part.split("\n", 1)[1]
                    if part.strip():
                        types.update(get_types_from_idl(part))
            else:
                raise BagError(
                    f"{bag.path}: {topic} has schema encoding {channel.schema_encoding!r}; "
                    "accepted are ros2msg and ros2idl"
                )
        except TypesysError as exc:
            raise BagError(
                f"{bag.path}: the schema of {topic} ({channel.msgtype}) cannot be parsed ({_reason(exc)})"
            ) from None
    try:
        store.register(types)
    except TypesysError as exc:
        raise BagError(f"{bag.path}: conflicting message definitions ({_reason(exc)})") from None
    return store


def iter_messages(bag: Bag, topics):
    """Yield (topic, log_time_ns, decoded message) of `topics`, in log-time order over all files."""
    from mcap.reader import make_reader

    wanted = [t for t in topics if t in bag.channels]
    store = typestore_for(bag, wanted)
    decoders = {t: (lambda raw, typ=bag.channels[t].msgtype: store.deserialize_cdr(raw, typ)) for t in wanted}

    def one_file(file):
        # file order, then a stable sort by log time: much cheaper than the reader's heap merge
        try:
            with open(file, "rb") as handle:
                reader = make_reader(handle)
                return [
                    (message.log_time, channel.topic, message.data)
                    for _schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=False)
                ]
        except BagError:
            raise
        except Exception as exc:
            raise BagError(
                f"{file}: corrupt MCAP ({_reason(exc)}); accepted is a complete recording"
            ) from None

    merged = [item for file in bag.files for item in one_file(file)]
    merged.sort(key=lambda item: item[0])
    for log_time, topic, data in merged:
        try:
            msg = decoders[topic](data)
        except Exception as exc:
            raise BagError(
                f"{bag.path}: a {topic} message cannot be decoded as "
                f"{bag.channels[topic].msgtype} ({_reason(exc)})"
            ) from None
        yield topic, log_time, msg
