"""`siad-sim bag repair`: rebuild a recording whose recorder was killed, ran out of disk, or whose
files were damaged.

Each .mcap that is truncated or damaged is rewritten from everything still intact in it
(recording.mcapfile.scan_file): every complete chunk, skipping damaged ones and resuming at
the next intact chunk. The original is kept next to it as NAME.orig (NAME.orig.1, ... if that
exists) and is never overwritten. metadata.yaml is rebuilt from the (now complete) MCAP files;
a previous one that is inconsistent or refused is kept as metadata.yaml.orig. A complete,
intact, consistent recording is left untouched.

Limits: messages whose channel was defined only inside a lost chunk, and that the summary
section does not name either (a killed recording has none), cannot be given a topic and are
dropped; the report counts them.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, Writer

from ..errors import BagError, ConfigurationError, RecordingError
from ..yamlio import load_yaml_file
from . import mcapfile
from .metadata import (
    METADATA_FILE,
    STORAGE_IDENTIFIER,
    FileStats,
    TopicInfo,
    metadata_mapping,
    write_metadata,
)
from .reader import bag_files_in, canonical_order, check_project, open_bag, topics_of_summary
from .writer import CHUNK_SIZE, LIBRARY, PROFILE, RecordFile

BACKUP_SUFFIX = ".orig"


@dataclass
class FileRepair:
    """What `repair_bag` did to one .mcap file."""

    path: Path
    backup: Path | None  # the original, kept; None if the file was intact and left untouched
    chunks: int  # intact chunks recovered
    messages: int  # messages recovered
    dropped_bytes: int  # bytes after the last complete record, discarded
    damaged: list[tuple[int, str]] = field(default_factory=list)  # (byte offset, why) skipped
    orphaned: int = 0  # messages dropped because no record names their channel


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
                continue
            out.append(
                f"{f.path}: rebuilt from {f.chunks} intact chunks, {f.messages} "
                f"messages recovered, {f.dropped_bytes} trailing bytes dropped; "
                f"original kept as {f.backup}"
            )
            out.extend(f"  skipped damaged data at byte offset {offset}: {why}" for offset, why in f.damaged)
            if f.orphaned:
                out.append(f"  {f.orphaned} messages dropped: their channel was defined in a lost chunk")
        if self.metadata_path is not None:
            if self.metadata_written:
                kept = f"; previous kept as {self.metadata_backup}" if self.metadata_backup else ""
                out.append(f"{self.metadata_path}: rebuilt{kept}")
            else:
                out.append(f"{self.metadata_path}: already consistent, left untouched")
        out.extend(f"  {topic}: {count} messages" for topic, count in sorted(self.counts.items()))
        return out


def backup_path(path: Path) -> Path:
    """PATH.orig, or PATH.orig.N for the first N that does not exist."""
    candidate = path.with_name(path.name + BACKUP_SUFFIX)
    index = 1
    while candidate.exists() or candidate.is_symlink():
        candidate = path.with_name(f"{path.name}{BACKUP_SUFFIX}.{index}")
        index += 1
    return candidate


def _intact(path: Path) -> bool:
    """Whether PATH is a complete MCAP whose summary and every chunk check out."""
    try:
        mcapfile.verify_file(mcapfile.read_summary(path))
    except BagError:
        return False
    return True


def _rewrite(found: mcapfile.Scan, tmp: Path) -> tuple[int, int]:
    """Write the records FOUND as a complete MCAP at TMP; (messages written, orphans dropped)."""
    library = (found.header.library if found.header else LIBRARY) + " + siad-sim bag repair"
    written = orphans = 0
    file = RecordFile(tmp)
    try:
        writer = Writer(file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD, enable_data_crcs=True)
        # the profile of a siad-sim recording is ros2, whatever a damaged header says
        writer.start(profile=PROFILE, library=library)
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
            if channel is None:
                orphans += 1
                continue
            writer.add_message(
                channel, message.log_time, message.data, message.publish_time, message.sequence
            )
            written += 1
        writer.finish()
    finally:
        file.close()
    return written, orphans


def _existing_storage(folder: Path) -> str | None:
    """storage_identifier of FOLDER/metadata.yaml, None if it is missing or refused."""
    try:
        loaded = load_yaml_file(folder / METADATA_FILE, "bag metadata")
    except ConfigurationError:
        return None
    info = loaded.get("rosbag2_bagfile_information") if isinstance(loaded, dict) else None
    storage = info.get("storage_identifier") if isinstance(info, dict) else None
    return storage if isinstance(storage, str) else None


def _is_consistent(folder: Path) -> bool:
    try:
        open_bag(folder)
    except BagError:
        return False
    return True


def repair_bag(path: str | os.PathLike) -> RepairReport:
    """Repair the recording at PATH (a bag folder or a bare .mcap file); see the module docstring.

    BagError (nothing changed) for input that is not a siad-sim recording, or that another
    repair is working on; RecordingError if the repaired files cannot be written (disk full):
    the originals are then unchanged.

    One repair at a time per recording: an exclusive flock on the bag folder (for a bare .mcap
    file, on its folder: the repair moves the file itself aside to NAME.orig). Two concurrent
    repairs of one bag left a bag that failed verification (tools/adversarial.py).
    """
    import fcntl

    target = Path(path)
    try:
        locked = target if target.is_dir() else target.parent
        handle = os.open(locked, os.O_RDONLY)
    except (OSError, ValueError):
        return _repair_bag(target)  # _repair_bag names what is wrong with the path
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise BagError(
                f"{target}: another `bag repair` is working on this recording; run it again when that "
                "one has finished"
            ) from None
        return _repair_bag(target)
    finally:
        os.close(handle)


def _repair_bag(target: Path) -> RepairReport:
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        raise BagError(
            f"{target}: no such file or folder; accepted is a recording (a rosbag2 folder or an .mcap file)"
        ) from None
    except OSError as exc:  # a name too long, a loop of links, a folder that cannot be read
        raise BagError(
            f"{target}: cannot read ({exc.strerror or type(exc).__name__}); accepted is a recording"
        ) from None
    except ValueError:  # a NUL, or text the file system cannot encode
        raise BagError(f"{str(target)!r}: not a file name; accepted is a recording") from None
    if stat.S_ISDIR(mode):
        files = bag_files_in(target)
        if not files:
            raise BagError(
                f"{target}: not a recording (no .mcap file to repair); accepted is a "
                "rosbag2 folder with .mcap files, or an .mcap file"
            )
        storage = _existing_storage(target)
        if storage not in (None, STORAGE_IDENTIFIER):
            raise BagError(
                f"{target / METADATA_FILE}: storage {storage!r} is not accepted; "
                f"accepted is {STORAGE_IDENTIFIER!r} (a siad-sim recording)"
            )
    elif stat.S_ISREG(mode):
        files = [target]
    else:
        raise BagError(f"{target}: not a regular file or folder; accepted is a recording")
    plans = []
    for file in files:
        mcapfile.check_magic(file)
        found = mcapfile.scan_file(file)
        check_project(
            (
                (c.topic, found.schemas[c.schema_id].name if c.schema_id in found.schemas else "")
                for c in found.channels.values()
            ),
            file,
        )
        plans.append((file, found))
    repairs = []
    for file, found in plans:
        if found.complete and not found.damaged and _intact(file):
            repairs.append(FileRepair(file, None, found.chunks, len(found.messages), 0))
            continue
        tmp = file.with_name(file.name + ".repairing")
        tmp.unlink(missing_ok=True)
        try:
            written, orphans = _rewrite(found, tmp)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise RecordingError(
                f"{file}: cannot write the repaired file ({exc.strerror or type(exc).__name__}); "
                "nothing was changed: free space, then repair again"
            ) from None
        backup = backup_path(file)
        try:
            os.replace(file, backup)
        except OSError as exc:  # e.g. a name at the length limit has no room for .orig
            tmp.unlink(missing_ok=True)
            raise RecordingError(
                f"{file}: cannot keep the original as {backup.name} "
                f"({exc.strerror or type(exc).__name__}); nothing was changed"
            ) from None
        os.replace(tmp, file)  # back into the name the original just left: same folder
        repairs.append(
            FileRepair(
                file, backup, found.chunks, written, found.size - found.good_end, found.damaged, orphans
            )
        )
    infos: dict[str, TopicInfo] = {}
    stats = []
    for file in files:
        summary = mcapfile.read_summary(file)
        for name, info in topics_of_summary(summary).items():
            if name in infos:
                infos[name].message_count += info.message_count
            else:
                infos[name] = info
        s = summary.statistics
        stats.append(FileStats(file.name, s.message_count, s.message_start_time, s.message_end_time))
    counts = {name: info.message_count for name, info in infos.items()}
    if not target.is_dir():
        return RepairReport(target, repairs, None, False, None, counts)
    meta_path = target / METADATA_FILE
    backup = None
    if meta_path.exists() or meta_path.is_symlink():
        if not any(r.backup for r in repairs) and _is_consistent(target):
            return RepairReport(target, repairs, meta_path, False, None, counts)
        backup = backup_path(meta_path)
        try:
            os.replace(meta_path, backup)
        except OSError as exc:
            raise RecordingError(
                f"{meta_path}: cannot keep it as {backup.name} ({exc.strerror or type(exc).__name__}); "
                "the MCAP files are repaired: repair again to rewrite it"
            ) from None
    try:
        write_metadata(target, metadata_mapping(stats, sorted(infos.values(), key=canonical_order)))
    except OSError as exc:
        raise RecordingError(
            f"{meta_path}: cannot be written ({exc.strerror or type(exc).__name__}); the MCAP files "
            "are repaired: free space, then repair again to write it"
        ) from None
    return RepairReport(target, repairs, meta_path, True, backup, counts)
