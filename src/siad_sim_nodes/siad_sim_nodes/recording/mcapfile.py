"""One MCAP file of a recording, read record by record within bounds: summary, chunks, checks.

An MCAP file (https://mcap.dev/spec) is a magic, a data section of records (opcode uint8,
length uint64, body; the data section ends with a DataEnd record), a summary section (schemas,
channels, statistics, chunk indexes) and a Footer followed by the magic again. Chunks hold the
Schema, Channel and Message records, compressed (zstd, lz4 or none), with a CRC32 of their
uncompressed bytes; the Footer holds a CRC32 of the summary section, DataEnd one of the data
section (0 in either means: not computed).

Nothing here trusts a length, offset or count read from the file: every read is bounded by the
file's size, a chunk decompresses to at most MAX_CHUNK_BYTES, and a special file (FIFO, device)
is refused before it is read, so no input can make a read hang or allocate without limit.
Every problem raises BagError, one line naming the file and the byte offset where it is.

- `read_summary`: header, footer and summary section (CRC-checked), checked for consistency.
- `verify_file`: every record of the data section, every chunk's CRC and decompression, the
  data section's CRC and the summary's chunk list and counts against what the chunks hold.
- `decode_chunk`: the Schema, Channel and Message records of one chunk.
- `scan_file`: everything still readable in a damaged or truncated file (for `bag repair`):
  damaged chunks are skipped and reading resumes at the next intact chunk.
"""

from __future__ import annotations

import io
import os
import stat
import struct
import zlib
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Header, Message, Schema, Statistics

from ..errors import BagError

MCAP_MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 64 << 20
"""Largest uncompressed chunk accepted, B. siad-sim writes chunks of about 1 MiB; the limit
keeps a damaged size field from allocating gigabytes."""
MAX_SUMMARY_BYTES = 64 << 20
"""Largest summary section accepted, B (a recording's is a few kB per chunk index)."""
REPAIR_HINT = "run `siad-sim bag repair` on it"

_RECORD_HEAD = struct.Struct("<BQ")
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, summary_crc
_CHUNK_HEAD = struct.Struct("<QQQI")  # message start and end time, uncompressed size and CRC
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_FOOTER_LENGTH = 20
_DATA_END_LENGTH = 4
_MIN_CHUNK_BODY = _CHUNK_HEAD.size + 4 + 8  # empty compression name and no records
_KNOWN_OPCODES = frozenset(int(o) for o in Opcode)


class ChunkDamage(Exception):
    """A chunk that cannot be read; the message says why (no path, no offset)."""


@dataclass
class ChunkContents:
    """The records of one chunk, and the range of log times (ns) its header states."""

    start_time: int = 0
    end_time: int = 0
    crc_checked: bool = False  # False: the writer recorded no CRC (0)
    counts: dict[int, int] = field(default_factory=dict)  # messages per channel id, all of them
    schemas: list[Schema] = field(default_factory=list)
    channels: list[Channel] = field(default_factory=list)
    messages: list[Message] = field(default_factory=list)


@dataclass
class FileSummary:
    """What the summary section of one complete MCAP file says."""

    path: Path
    size: int  # B
    header: Header
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    statistics: Statistics
    chunk_indexes: list[ChunkIndex]  # sorted by offset
    data_end: int  # offset where the summary section starts (the data section ends), B
    data_section_crc: int  # from DataEnd; 0: not computed


def open_regular_file(path: Path):
    """PATH opened for binary reading; BagError if it is not a readable regular file.

    O_NONBLOCK keeps a FIFO from blocking the open; the fstat then refuses it.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror})") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise BagError(f"{path}: not a regular file; accepted is an .mcap file or a rosbag2 folder of them")
    return os.fdopen(fd, "rb")


class _RandomAccess:
    """Reads parts of a regular file by offset (os.pread; a context manager).

    Reads go through the file, not a memory map: a file cut shorter while it is read (a live
    recording whose disk filled up) then yields short reads, which the checks refuse, instead
    of SIGBUS.
    """

    def __init__(self, path: Path):
        self.path = path
        self._handle = open_regular_file(path)
        self.size = os.fstat(self._handle.fileno()).st_size

    def read(self, offset: int, length: int) -> bytes:
        """LENGTH bytes from OFFSET (fewer only at the end of the file)."""
        parts, remaining = [], max(0, min(length, self.size - offset))
        while remaining > 0:
            part = os.pread(self._handle.fileno(), min(remaining, 1 << 24), offset)
            if not part:
                break
            parts.append(part)
            offset += len(part)
            remaining -= len(part)
        return b"".join(parts)

    def close(self) -> None:
        self._handle.close()

    def __enter__(self) -> _RandomAccess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _read_all(path: Path) -> bytes:
    """The whole of the regular file PATH (for the checks that read every byte)."""
    with open_regular_file(path) as handle:
        return handle.read()


class _WholeFile:
    """The whole of a regular file in memory, as `view` (a context manager, for symmetry)."""

    def __init__(self, path: Path):
        self.view = _read_all(path)
        self.size = len(self.view)

    def __enter__(self) -> _WholeFile:
        return self

    def __exit__(self, *exc) -> None:
        self.view = b""


def check_magic(path: Path) -> None:
    """BagError unless PATH is a regular file that starts with the MCAP magic."""
    with open_regular_file(path) as handle:
        head = handle.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise BagError(
            f"{path}: not an MCAP file (bad magic); accepted is an .mcap file or a rosbag2 folder of them"
        )


def _parse(record_class, body, what: str):
    """RECORD_CLASS.read of BODY; ValueError naming WHAT if it does not parse."""
    try:
        return record_class.read(ReadDataStream(io.BytesIO(bytes(body))))
    except Exception as exc:  # mcap raises EndOfFile, struct.error, UnicodeDecodeError, ...
        raise ValueError(f"{what} does not parse ({type(exc).__name__})") from None


def _parse_message(body) -> Message:
    if len(body) < _MESSAGE_HEAD.size:
        raise ValueError(f"message record of {len(body)} bytes (at least {_MESSAGE_HEAD.size})")
    channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(body, 0)
    return Message(
        channel_id=channel_id,
        sequence=sequence,
        log_time=log_time,
        publish_time=publish_time,
        data=bytes(body[_MESSAGE_HEAD.size :]),
    )


def _records(view, start: int, end: int, where: str) -> Iterator[tuple[int, int, memoryview]]:
    """(offset, opcode, body) of each record in VIEW[start:end]; ValueError if one overruns END."""
    position, whole = start, memoryview(view)
    while position < end:
        if end - position < _RECORD_HEAD.size:
            raise ValueError(f"{where}: record at byte {position} is cut short")
        opcode, length = _RECORD_HEAD.unpack_from(view, position)
        body_start = position + _RECORD_HEAD.size
        if length > end - body_start:
            raise ValueError(
                f"{where}: record at byte {position} claims {length} bytes, {end - body_start} remain"
            )
        yield position, opcode, whole[body_start : body_start + length]
        position = body_start + length


def _decompress(compression: str, data, size: int) -> bytes:
    if size > MAX_CHUNK_BYTES:
        raise ChunkDamage(f"claims {size} uncompressed bytes; accepted are at most {MAX_CHUNK_BYTES}")
    try:
        if compression == "":
            out = bytes(data)
        elif compression == "zstd":
            # a stream reader never allocates more than it is asked for, whatever the frame says
            with zstandard.ZstdDecompressor().stream_reader(bytes(data)) as reader:
                parts, remaining = [], size + 1
                while remaining > 0:
                    part = reader.read(remaining)
                    if not part:
                        break
                    parts.append(part)
                    remaining -= len(part)
            out = b"".join(parts)
        elif compression == "lz4":
            import lz4.frame

            out = lz4.frame.LZ4FrameDecompressor().decompress(bytes(data), max_length=size + 1)
        else:
            raise ChunkDamage(
                f"compression {compression!r} is not supported; accepted are zstd, lz4 and none"
            )
    except ChunkDamage:
        raise
    except Exception as exc:  # zstandard.ZstdError, lz4's RuntimeError
        raise ChunkDamage(f"cannot be decompressed ({type(exc).__name__}: {exc})") from None
    if len(out) != size:
        raise ChunkDamage(
            f"decompresses to {len(out)}{'+' if len(out) > size else ''} bytes, its header says {size}"
        )
    return out


def decode_chunk(body, channel_ids: set[int] | frozenset[int] | None = None) -> ChunkContents:
    """The records of the chunk record BODY; ChunkDamage if it is damaged.

    Checks, in order: the header fields, the decompression (to exactly the size the chunk
    states), the CRC32 of the uncompressed bytes (if the writer computed one), every inner
    record's length and parse. CHANNEL_IDS: keep only the messages of these channels (all are
    checked all the same).
    """
    if len(body) < _MIN_CHUNK_BODY:
        raise ChunkDamage(f"chunk record of {len(body)} bytes is too short")
    start_time, end_time, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
    position = _CHUNK_HEAD.size
    (name_length,) = _U32.unpack_from(body, position)
    position += 4
    if name_length > 16 or position + name_length + 8 > len(body):
        raise ChunkDamage(f"compression name of {name_length} bytes")
    try:
        compression = bytes(body[position : position + name_length]).decode("ascii")
    except UnicodeDecodeError:
        raise ChunkDamage("compression name is not ASCII") from None
    position += name_length
    (records_length,) = _U64.unpack_from(body, position)
    position += 8
    if records_length > len(body) - position:
        raise ChunkDamage(f"records claim {records_length} bytes, the chunk holds {len(body) - position}")
    if start_time > end_time:
        raise ChunkDamage(f"message start time {start_time} after end time {end_time}")
    data = _decompress(compression, body[position : position + records_length], size)
    if crc and zlib.crc32(data) != crc:
        raise ChunkDamage(f"CRC mismatch (recorded {crc:08x}, computed {zlib.crc32(data):08x})")
    contents = ChunkContents(start_time, end_time, crc_checked=bool(crc))
    counts, messages, view, position, total = (
        contents.counts,
        contents.messages,
        memoryview(data),
        0,
        len(data),
    )
    try:  # the inner records, inline: this loop runs once per message of a recording
        while position < total:
            if total - position < _RECORD_HEAD.size:
                raise ValueError(f"record at chunk byte {position} is cut short")
            opcode, length = _RECORD_HEAD.unpack_from(data, position)
            body_start = position + _RECORD_HEAD.size
            end = body_start + length
            if end > total:
                raise ValueError(
                    f"record at chunk byte {position} claims {length} bytes, {total - body_start} remain"
                )
            if opcode == Opcode.MESSAGE:
                if length < _MESSAGE_HEAD.size:
                    raise ValueError(f"message record of {length} bytes (at least {_MESSAGE_HEAD.size})")
                channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(data, body_start)
                if not start_time <= log_time <= end_time:
                    raise ValueError(
                        f"a message's log time {log_time} lies outside the chunk's {start_time}..{end_time}"
                    )
                counts[channel_id] = counts.get(channel_id, 0) + 1
                if channel_ids is None or channel_id in channel_ids:
                    messages.append(
                        Message(
                            channel_id=channel_id,
                            sequence=sequence,
                            log_time=log_time,
                            publish_time=publish_time,
                            data=data[body_start + _MESSAGE_HEAD.size : end],
                        )
                    )
            elif opcode == Opcode.CHANNEL:
                contents.channels.append(_parse(Channel, view[body_start:end], "channel record"))
            elif opcode == Opcode.SCHEMA:
                contents.schemas.append(_parse(Schema, view[body_start:end], "schema record"))
            position = end
    except ValueError as exc:
        raise ChunkDamage(str(exc)) from None
    return contents


def _truncated(path: Path, size: int) -> BagError:
    return BagError(
        f"{path}: truncated MCAP ({size} bytes, no footer: the recording was not closed, "
        f"the recorder was probably killed); {REPAIR_HINT}"
    )


def read_summary(path: Path) -> FileSummary:
    """Header, footer and summary section of the complete MCAP file PATH, checked.

    BagError for a file that is not MCAP, is truncated (no footer), has no summary, a summary
    whose CRC does not match, or a summary that contradicts itself (chunk indexes outside the
    data section, channels of unknown schemas, counts that do not add up).
    """
    with _RandomAccess(path) as file:
        size = file.size
        if file.read(0, len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(
                f"{path}: not an MCAP file (bad magic); accepted is an .mcap file or a rosbag2 folder of them"
            )
        footer_at = size - len(MCAP_MAGIC) - _FOOTER.size
        if footer_at < len(MCAP_MAGIC) + _RECORD_HEAD.size:
            raise _truncated(path, size)
        tail = file.read(footer_at, _FOOTER.size + len(MCAP_MAGIC))
        if tail[_FOOTER.size :] != MCAP_MAGIC:
            raise _truncated(path, size)
        opcode, length, summary_start, _summary_offsets, summary_crc = _FOOTER.unpack_from(tail, 0)
        if opcode != Opcode.FOOTER or length != _FOOTER_LENGTH:
            raise _truncated(path, size)
        header = _read_header(path, file, footer_at)
        if summary_start == 0:
            raise BagError(f"{path}: MCAP has no summary section; {REPAIR_HINT}")
        if not len(MCAP_MAGIC) < summary_start <= footer_at or footer_at - summary_start > MAX_SUMMARY_BYTES:
            raise BagError(
                f"{path}: footer at byte {footer_at} is damaged (summary start {summary_start}); "
                f"{REPAIR_HINT}"
            )
        section = file.read(summary_start, footer_at - summary_start)
        if summary_crc and zlib.crc32(tail[: _FOOTER.size - 4], zlib.crc32(section)) != summary_crc:
            raise BagError(
                f"{path}: summary section (bytes {summary_start}..{footer_at}) is damaged "
                f"(CRC mismatch); {REPAIR_HINT}"
            )
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        statistics = None
        chunk_indexes: list[ChunkIndex] = []
        try:
            for offset, code, body in _records(section, 0, len(section), "summary section"):
                what = f"summary record at byte {summary_start + offset}"
                if code == Opcode.SCHEMA:
                    schema = _parse(Schema, body, what)
                    schemas[schema.id] = schema
                elif code == Opcode.CHANNEL:
                    channel = _parse(Channel, body, what)
                    channels[channel.id] = channel
                elif code == Opcode.STATISTICS:
                    statistics = _parse(Statistics, body, what)
                elif code == Opcode.CHUNK_INDEX:
                    chunk_indexes.append(_parse(ChunkIndex, body, what))
        except ValueError as exc:
            raise BagError(f"{path}: {exc}; {REPAIR_HINT}") from None
        data_end_at = summary_start - _RECORD_HEAD.size - _DATA_END_LENGTH
        data_section_crc = 0
        if data_end_at >= len(MCAP_MAGIC):
            data_end = file.read(data_end_at, _RECORD_HEAD.size + _DATA_END_LENGTH)
            code, length = _RECORD_HEAD.unpack_from(data_end, 0)
            if code == Opcode.DATA_END and length == _DATA_END_LENGTH:
                (data_section_crc,) = _U32.unpack_from(data_end, _RECORD_HEAD.size)
    summary = FileSummary(
        path=path,
        size=size,
        header=header,
        schemas=schemas,
        channels=channels,
        statistics=statistics,  # type: ignore[arg-type]  # checked next
        chunk_indexes=sorted(chunk_indexes, key=lambda c: c.chunk_start_offset),
        data_end=summary_start,
        data_section_crc=data_section_crc,
    )
    _check_summary(summary)
    return summary


def _read_header(path: Path, file: _RandomAccess, limit: int) -> Header:
    at = len(MCAP_MAGIC)
    opcode, length = _RECORD_HEAD.unpack_from(file.read(at, _RECORD_HEAD.size), 0)
    if opcode != Opcode.HEADER or length > limit - at - _RECORD_HEAD.size:
        raise BagError(f"{path}: MCAP header record at byte {at} is damaged; {REPAIR_HINT}")
    try:
        return _parse(Header, file.read(at + _RECORD_HEAD.size, length), "header record")
    except ValueError:
        raise BagError(f"{path}: MCAP header record at byte {at} is damaged; {REPAIR_HINT}") from None


def _check_summary(summary: FileSummary) -> None:
    path, stats = summary.path, summary.statistics
    if stats is None:
        raise BagError(f"{path}: the MCAP summary has no statistics; {REPAIR_HINT}")
    for channel in summary.channels.values():
        if channel.schema_id and channel.schema_id not in summary.schemas:
            raise BagError(
                f"{path}: channel {channel.topic} refers to schema {channel.schema_id}, which the "
                f"summary does not hold; {REPAIR_HINT}"
            )
    unknown = sorted(set(stats.channel_message_counts) - set(summary.channels))
    if unknown:
        raise BagError(
            f"{path}: the MCAP statistics count messages on unknown channels {unknown}; {REPAIR_HINT}"
        )
    if sum(stats.channel_message_counts.values()) != stats.message_count:
        raise BagError(
            f"{path}: the MCAP statistics count {stats.message_count} messages, the channels "
            f"{sum(stats.channel_message_counts.values())}; {REPAIR_HINT}"
        )
    lowest = len(MCAP_MAGIC) + _RECORD_HEAD.size
    for index in summary.chunk_indexes:
        start, length = index.chunk_start_offset, index.chunk_length
        if (
            start < lowest
            or length < _RECORD_HEAD.size + _MIN_CHUNK_BODY
            or start + length > summary.data_end
        ):
            raise BagError(
                f"{path}: a chunk index points outside the data section (chunk at byte {start}, "
                f"{length} bytes); {REPAIR_HINT}"
            )


class ChunkReader:
    """Reads chunks of one file by their chunk index (a context manager)."""

    def __init__(self, summary: FileSummary):
        self.summary = summary
        self._file = _RandomAccess(summary.path)

    def read(self, index: ChunkIndex, channel_ids: set[int] | None = None) -> ChunkContents:
        """The records of the chunk INDEX points to (messages of CHANNEL_IDS only, if given);
        BagError with its offset if it is damaged."""
        path, at = self.summary.path, index.chunk_start_offset
        record = self._file.read(at, index.chunk_length)
        if len(record) != index.chunk_length:
            raise BagError(f"{path}: chunk at byte {at} lies beyond the end of the file; {REPAIR_HINT}")
        opcode, length = _RECORD_HEAD.unpack_from(record, 0)
        if opcode != Opcode.CHUNK or _RECORD_HEAD.size + length != index.chunk_length:
            raise _damaged_chunk(path, at, "no chunk record where the chunk index points")
        try:
            contents = decode_chunk(memoryview(record)[_RECORD_HEAD.size :], channel_ids)
        except ChunkDamage as exc:
            raise _damaged_chunk(path, at, str(exc)) from None
        if (contents.start_time, contents.end_time) != (index.message_start_time, index.message_end_time):
            raise _damaged_chunk(path, at, "its time range differs from its chunk index")
        return contents

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> ChunkReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _damaged_chunk(path: Path, offset: int, reason: str) -> BagError:
    return BagError(
        f"{path}: chunk at byte offset {offset} is damaged ({reason}); `siad-sim bag repair` "
        "recovers the other chunks"
    )


def unchunked_messages(summary: FileSummary) -> list[Message]:
    """Message records outside chunks (MCAP writers may write them; siad-sim does not)."""
    found = []
    data = _read_all(summary.path)
    try:
        for _offset, opcode, body in _records(
            data, len(MCAP_MAGIC), min(summary.data_end, len(data)), "data section"
        ):
            if opcode == Opcode.MESSAGE:
                found.append(_parse_message(body))
            elif opcode == Opcode.DATA_END:
                break
    except ValueError as exc:
        raise BagError(f"{summary.path}: {exc}; {REPAIR_HINT}") from None
    return found


def _crc32(view, start: int, end: int, crc: int, block: int = 1 << 20) -> int:
    """CRC32 of VIEW[start:end], continued from CRC, in blocks (no copy of the whole range)."""
    for at in range(start, end, block):
        crc = zlib.crc32(view[at : min(at + block, end)], crc)
    return crc


@dataclass
class Verification:
    """What `verify_file` checked."""

    chunks: int
    messages: int
    chunk_crcs_checked: int  # chunks whose writer recorded a CRC (the others: decompression only)
    data_section_crc_checked: bool


def verify_file(summary: FileSummary) -> Verification:
    """Read every record of the data section of SUMMARY's file and check it (see module doc).

    BagError naming the byte offset of the first damaged chunk or record, or saying what part
    of the summary the data contradicts.
    """
    path = summary.path
    counts: Counter = Counter()
    chunk_offsets = []
    crcs = 0
    with _WholeFile(path) as file:
        view = file.view
        if file.size < summary.data_end:
            raise BagError(f"{path}: the file is shorter than its summary says (it changed while read)")
        crc = zlib.crc32(view[: len(MCAP_MAGIC)])
        data_end_offset = None
        try:
            for offset, opcode, body in _records(view, len(MCAP_MAGIC), summary.data_end, "data section"):
                if opcode == Opcode.DATA_END:
                    data_end_offset = offset
                    break
                if opcode == Opcode.CHUNK:
                    try:
                        contents = decode_chunk(body, frozenset())  # counts only, no message objects
                    except ChunkDamage as exc:
                        raise _damaged_chunk(path, offset, str(exc)) from None
                    chunk_offsets.append(offset)
                    crcs += contents.crc_checked
                    counts.update(contents.counts)
                    _check_definitions(summary, contents, offset)
                elif opcode == Opcode.MESSAGE:
                    counts[_parse_message(body).channel_id] += 1
                elif opcode not in _KNOWN_OPCODES:
                    raise ValueError(f"record at byte {offset} has unknown opcode 0x{opcode:02x}")
        except BagError:  # a damaged chunk, already named (BagError is a ValueError)
            raise
        except ValueError as exc:
            raise BagError(f"{path}: data section damaged: {exc}; {REPAIR_HINT}") from None
        if data_end_offset is None:
            raise BagError(f"{path}: data section has no DataEnd record; {REPAIR_HINT}")
        if summary.data_section_crc:
            crc = _crc32(view, len(MCAP_MAGIC), data_end_offset, crc)
            if crc != summary.data_section_crc:
                raise BagError(
                    f"{path}: data section damaged outside the chunks (CRC mismatch; every chunk "
                    f"itself is intact); {REPAIR_HINT}"
                )
    indexed = [c.chunk_start_offset for c in summary.chunk_indexes]
    if indexed and indexed != chunk_offsets:
        first = min(set(indexed) ^ set(chunk_offsets))
        raise BagError(
            f"{path}: the summary indexes {len(indexed)} chunks, the data section holds "
            f"{len(chunk_offsets)} (they differ at byte {first}); {REPAIR_HINT}"
        )
    recorded = {k: v for k, v in summary.statistics.channel_message_counts.items() if v}
    if dict(counts) != recorded:
        channel = next(
            c for c in sorted(set(counts) | set(recorded)) if counts.get(c, 0) != recorded.get(c, 0)
        )
        topic = summary.channels[channel].topic if channel in summary.channels else f"channel {channel}"
        raise BagError(
            f"{path}: the summary counts {recorded.get(channel, 0)} messages on {topic}, the chunks "
            f"hold {counts.get(channel, 0)}; {REPAIR_HINT}"
        )
    return Verification(len(chunk_offsets), sum(counts.values()), crcs, bool(summary.data_section_crc))


def _check_definitions(summary: FileSummary, contents: ChunkContents, offset: int) -> None:
    """BagError if a schema or channel in the chunk at OFFSET differs from the summary's."""
    for record, known in [(s, summary.schemas) for s in contents.schemas] + [
        (c, summary.channels) for c in contents.channels
    ]:
        if known.get(record.id) != record:
            kind = "schema" if isinstance(record, Schema) else "channel"
            raise BagError(
                f"{summary.path}: {kind} {record.id} in the chunk at byte offset {offset} differs "
                f"from the summary's; {REPAIR_HINT}"
            )


@dataclass
class Scan:
    """Everything readable in one MCAP file, damaged or not (see `scan_file`)."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    chunks: int = 0  # intact chunks read
    damaged: list[tuple[int, str]] = field(default_factory=list)  # (byte offset, why) of what was skipped
    complete: bool = False  # the data section ends with DataEnd (and a summary may follow)
    good_end: int = 0  # offset after the last data-section record read completely, B
    size: int = 0  # of the file, B


def _chunk_end(body_start: int, body) -> int:
    """Where a chunk record whose body starts at BODY_START really ends, from its own fields."""
    (name_length,) = _U32.unpack_from(body, _CHUNK_HEAD.size)
    (records_length,) = _U64.unpack_from(body, _CHUNK_HEAD.size + 4 + name_length)
    return body_start + _CHUNK_HEAD.size + 4 + name_length + 8 + records_length


def _next_chunk(view, start: int, stop: int, size: int) -> int | None:
    """Offset of the first intact chunk record starting in [START, STOP) (for resynchronizing)."""
    position = start
    marker = bytes([Opcode.CHUNK])
    while True:
        position = view.find(marker, position, min(stop, size - _RECORD_HEAD.size))
        if position < 0:
            return None
        (length,) = _U64.unpack_from(view, position + 1)
        body_start = position + _RECORD_HEAD.size
        if _MIN_CHUNK_BODY <= length <= size - body_start:
            try:
                decode_chunk(memoryview(view)[body_start : body_start + length])
                return position
            except (ChunkDamage, struct.error):
                pass
        position += 1


def scan_file(path: Path) -> Scan:
    """Read PATH record by record and keep everything intact (for `bag repair`).

    Damage is never trusted: after a damaged record (a chunk that does not decode or check
    out, a record that does not parse, a length that runs past the end of the file, an unknown
    opcode, a record that swallows an intact chunk) reading resumes at the next intact chunk
    after the damaged record's first byte; each such place is listed in `damaged`. A tail with
    no intact chunk after it is a truncation: everything before it is kept. After DataEnd only
    the schemas and channels of the summary section are taken (they name channels whose
    defining chunk is lost).
    """
    found = Scan()
    with _WholeFile(path) as file:
        view, size = file.view, file.size
        found.size = size
        position = found.good_end = len(MCAP_MAGIC)
        in_summary = False

        def resynchronize(at: int, why: str) -> int | None:
            resume = _next_chunk(view, at + 1, size, size)
            if resume is not None:
                found.damaged.append((at, f"{why}; reading resumed at byte {resume}"))
            return resume

        while size - position >= _RECORD_HEAD.size:
            opcode, length = _RECORD_HEAD.unpack_from(view, position)
            body_start = position + _RECORD_HEAD.size
            end = body_start + length
            if in_summary:
                if end > size or opcode == Opcode.FOOTER:
                    break
                if opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                    try:
                        record = _parse(
                            Schema if opcode == Opcode.SCHEMA else Channel, view[body_start:end], "record"
                        )
                    except ValueError:
                        pass  # the summary is a copy: the data section's definitions come first
                    else:
                        known = found.schemas if opcode == Opcode.SCHEMA else found.channels
                        known.setdefault(record.id, record)
                position = end
                continue
            if end > size or opcode not in _KNOWN_OPCODES:
                resume = resynchronize(
                    position, f"record header damaged (opcode 0x{opcode:02x}, length {length})"
                )
                if resume is None:
                    break  # a truncated tail
                position = resume
                continue
            body = memoryview(view)[body_start:end]
            try:
                if opcode == Opcode.CHUNK:
                    contents = decode_chunk(body)
                    end = _chunk_end(body_start, body)  # a length too large would swallow what follows
                    for schema in contents.schemas:
                        found.schemas[schema.id] = schema
                    for channel in contents.channels:
                        found.channels[channel.id] = channel
                    found.messages.extend(contents.messages)
                    found.chunks += 1
                else:
                    swallowed = _next_chunk(view, body_start, end, size)
                    if swallowed is not None:
                        raise ValueError(f"its length {length} runs over an intact chunk at byte {swallowed}")
                    if opcode == Opcode.HEADER:
                        found.header = _parse(Header, body, "header")
                    elif opcode == Opcode.SCHEMA:
                        schema = _parse(Schema, body, "schema")
                        found.schemas[schema.id] = schema
                    elif opcode == Opcode.CHANNEL:
                        channel = _parse(Channel, body, "channel")
                        found.channels[channel.id] = channel
                    elif opcode == Opcode.MESSAGE:
                        found.messages.append(_parse_message(body))
                    elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
                        found.complete = True
                        in_summary = opcode == Opcode.DATA_END
                        found.good_end = end
                        if opcode == Opcode.FOOTER:
                            break
            except (ChunkDamage, ValueError, struct.error) as exc:
                kind = Opcode(opcode).name.lower()
                resume = resynchronize(position, f"{kind} record damaged ({exc})")
                if resume is None:
                    found.damaged.append(
                        (position, f"{kind} record damaged ({exc}); nothing intact after it")
                    )
                    break
                position = resume
                continue
            if not in_summary:
                found.good_end = end
            position = end
        for record in _summary_definitions(view, size):
            known = found.schemas if isinstance(record, Schema) else found.channels
            known.setdefault(record.id, record)
    return found


def _summary_definitions(view, size: int) -> list:
    """The Schema and Channel records of the summary section, found through the footer (empty
    if the file has no intact footer): they name channels whose defining chunk is lost."""
    footer_at = size - len(MCAP_MAGIC) - _FOOTER.size
    if footer_at < len(MCAP_MAGIC) or view[size - len(MCAP_MAGIC) :] != MCAP_MAGIC:
        return []
    opcode, length, summary_start, _offsets, _crc = _FOOTER.unpack_from(view, footer_at)
    if (
        opcode != Opcode.FOOTER
        or length != _FOOTER_LENGTH
        or not len(MCAP_MAGIC) < summary_start <= footer_at
    ):
        return []
    found = []
    try:
        for _offset, code, body in _records(view, summary_start, footer_at, "summary section"):
            try:
                if code == Opcode.SCHEMA:
                    found.append(_parse(Schema, body, "schema"))
                elif code == Opcode.CHANNEL:
                    found.append(_parse(Channel, body, "channel"))
            except ValueError:
                continue
    except ValueError:
        pass  # a damaged length: what was read before it is kept
    return found
