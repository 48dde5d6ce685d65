"""metadata.yaml of a recording (rosbag2 `rosbag2_bagfile_information`, version 9): build, write,
read and check it.

A recording's metadata.yaml lists its files, its topics (name, type, serialization format,
offered QoS profiles, type hash) with message counts, the start time and duration (ns of sim
time). rosbag2 (Kilted) writes version 9 with the MCAP storage plugin; siad-sim writes the same.

Reading goes through `siad_sim_nodes.yamlio` (no aliases, bounded size, depth and node count),
and `load_metadata` refuses, as BagError naming the file and key, metadata that lies about its
recording: a key of the wrong type, a file listed twice or named with a directory, a topic
listed twice, counts that are negative, beyond uint64, or do not add up. Whether the counts
agree with the MCAP files is checked by the reader (`reader.open_bag`), which holds both.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..errors import BagError, ConfigurationError
from ..yamlio import load_yaml_file, load_yaml_text

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
MESSAGE_ENCODING = "cdr"
ROS_DISTRO = "kilted"
_NS = 1_000_000_000
_COUNT_LIMIT = 2**64
"""Counts and times are uint64 in rosbag2; larger numbers are refused."""
REBUILD_HINT = "run `siad-sim bag repair` to rebuild it"


@dataclass
class TopicInfo:
    """One recorded topic: what metadata.yaml (or the MCAP channel) says about it."""

    name: str
    type: str
    offered_qos_profiles: list[dict] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class FileStats:
    """One MCAP file of a recording: name, messages, first and last log time (ns)."""

    name: str
    message_count: int
    start_ns: int
    end_ns: int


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


def qos_text(profiles: list[dict]) -> str:
    """Offered QoS profiles as the YAML text of an MCAP channel's `offered_qos_profiles`."""
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False).strip() if profiles else ""


_QOS_TEXTS: dict[str, object] = {}  # QoS YAML text: its parsed value (texts that were accepted)


def _parsed_qos_text(text: str, where: str):
    if text not in _QOS_TEXTS:
        value = load_yaml_text(text, where, max_bytes=1 << 16)  # a refused text raises: not kept
        if len(_QOS_TEXTS) >= 64:
            _QOS_TEXTS.clear()
        _QOS_TEXTS[text] = value
    return _QOS_TEXTS[text]


def qos_profiles(value, where: str) -> list[dict]:
    """Offered QoS profiles from a list or its YAML text (MCAP channels, metadata before v9).

    A text is parsed once per process (the same few QoS texts recur on every channel of every
    bag; the checking YAML loader is pure Python): parsed copies come from a cache keyed by the
    text; a refused text is never cached, so its error always names where it is."""
    if isinstance(value, str):
        value = copy.deepcopy(_parsed_qos_text(value, where)) if value.strip() else []
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(p, dict) for p in value):
        raise BagError(f"{where}: offered_qos_profiles is not a list of QoS mappings; {REBUILD_HINT}")
    return value


def metadata_mapping(files: list[FileStats], infos: Iterable[TopicInfo]) -> dict:
    """The `rosbag2_bagfile_information` mapping (version 9) of FILES holding INFOS."""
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


def dump_metadata(info: dict) -> str:
    return yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False, sort_keys=False)


def write_metadata(folder: Path, info: dict) -> Path:
    """Write FOLDER/metadata.yaml atomically (temporary file, then rename); OSError passes on."""
    path = folder / METADATA_FILE
    tmp = folder / (METADATA_FILE + ".tmp")
    try:
        tmp.write_text(dump_metadata(info))
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
    return path


# --- reading and checking -------------------------------------------------------------------------


@dataclass
class BagMetadata:
    """A checked metadata.yaml: the raw mapping plus what the reader needs from it."""

    path: Path
    info: dict  # the rosbag2_bagfile_information mapping, as read
    file_names: list[str]  # relative_file_paths: distinct plain file names
    file_counts: dict[str, int]  # files[].message_count by file name (where listed)
    topics: list[TopicInfo]  # topics_with_message_count, in order
    message_count: int | None  # the total, None if absent
    custom_data: dict  # custom_data (empty if null)


def _refuse(path: Path, key: str, problem: str, accepted: str) -> BagError:
    return BagError(f"{path}: {key}: {problem}; accepted is {accepted} ({REBUILD_HINT})")


def _count(value, path: Path, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _refuse(path, key, f"{value!r} is not an integer", "a count >= 0")
    if not 0 <= value < _COUNT_LIMIT:
        raise _refuse(path, key, f"{value} is out of range", "a count in [0, 2^64)")
    return value


def _nanoseconds(value, path: Path, key: str, inner: str) -> None:
    if value is None:
        return
    if not isinstance(value, dict) or inner not in value:
        raise _refuse(path, key, f"{value!r} is not a mapping with {inner}", f"{{{inner}: N}}")
    _count(value[inner], path, f"{key}.{inner}")


def _string(value, path: Path, key: str) -> str:
    if not isinstance(value, str):
        raise _refuse(path, key, f"{value!r} is not a string", "a string")
    return value


_METADATA_FILES: dict[tuple, object] = {}  # (path, mtime ns, size, inode): parsed YAML


def _parsed_metadata_file(path: Path):
    """The parsed YAML of a metadata.yaml, parsed once per file version (a graph campaign opens
    each run's bag twice; the checking loader is pure Python). A copy, so callers may change it."""
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size, st.st_ino)
    except OSError:
        return load_yaml_file(path, "bag metadata")  # it names what is wrong with the path
    if key not in _METADATA_FILES:
        value = load_yaml_file(path, "bag metadata")
        if len(_METADATA_FILES) >= 16:
            _METADATA_FILES.clear()
        _METADATA_FILES[key] = value
    return copy.deepcopy(_METADATA_FILES[key])


def load_metadata(folder: Path) -> BagMetadata:
    """Read and check FOLDER/metadata.yaml (see the module docstring); BagError if refused."""
    path = folder / METADATA_FILE
    try:
        loaded = _parsed_metadata_file(path)
    except ConfigurationError as exc:
        raise BagError(f"{exc} ({REBUILD_HINT})") from None
    info = loaded.get("rosbag2_bagfile_information") if isinstance(loaded, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{path}: not rosbag2 metadata (no rosbag2_bagfile_information mapping)")
    storage = info.get("storage_identifier")
    if storage != STORAGE_IDENTIFIER:
        raise BagError(
            f"{path}: storage {storage!r} is not accepted; accepted is "
            f"{STORAGE_IDENTIFIER!r} (a siad-sim recording)"
        )
    version = info.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= METADATA_VERSION:
        raise BagError(
            f"{path}: metadata version {version!r} is not accepted; accepted is 1..{METADATA_VERSION}"
        )
    for key in ("compression_format", "compression_mode"):
        value = info.get(key) or ""
        if value != "":
            raise _refuse(
                path,
                key,
                f"{value!r} (file-level compression)",
                "'' (siad-sim compresses chunks inside the MCAP)",
            )

    names = info.get("relative_file_paths")
    if not isinstance(names, list) or not names:
        raise _refuse(path, "relative_file_paths", f"{names!r}", "a non-empty list of .mcap file names")
    for name in names:
        if not isinstance(name, str) or not name or name in (".", "..") or "/" in name or "\\" in name:
            raise _refuse(path, "relative_file_paths", f"{name!r}", "names of files in the bag folder")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise _refuse(
            path, "relative_file_paths", f"lists {', '.join(duplicates)} more than once", "each file once"
        )

    file_counts: dict[str, int] = {}
    files = info.get("files")
    if files is not None:
        if not isinstance(files, list):
            raise _refuse(path, "files", f"{files!r}", "a list of file entries")
        for index, entry in enumerate(files):
            key = f"files[{index}]"
            if not isinstance(entry, dict):
                raise _refuse(path, key, f"{entry!r}", "a mapping with path and message_count")
            name = _string(entry.get("path"), path, f"{key}.path")
            if name not in names:
                raise _refuse(path, f"{key}.path", f"{name!r} is not in relative_file_paths", "a listed file")
            if name in file_counts:
                raise _refuse(path, f"{key}.path", f"{name} is listed twice", "each file once")
            file_counts[name] = _count(entry.get("message_count"), path, f"{key}.message_count")
            _nanoseconds(entry.get("starting_time"), path, f"{key}.starting_time", "nanoseconds_since_epoch")
            _nanoseconds(entry.get("duration"), path, f"{key}.duration", "nanoseconds")

    listed = info.get("topics_with_message_count")
    if listed is None:
        listed = []
    if not isinstance(listed, list):
        raise _refuse(path, "topics_with_message_count", f"{listed!r}", "a list of topic entries")
    topics: list[TopicInfo] = []
    for index, entry in enumerate(listed):
        key = f"topics_with_message_count[{index}]"
        meta = entry.get("topic_metadata") if isinstance(entry, dict) else None
        if not isinstance(meta, dict):
            raise _refuse(path, key, f"{entry!r}", "a mapping with topic_metadata and message_count")
        name = _string(meta.get("name"), path, f"{key}.topic_metadata.name")
        type_name = _string(meta.get("type"), path, f"{key}.topic_metadata.type")
        encoding = meta.get("serialization_format", MESSAGE_ENCODING)
        if encoding != MESSAGE_ENCODING:
            raise _refuse(
                path, f"{key}.topic_metadata.serialization_format", f"{encoding!r}", repr(MESSAGE_ENCODING)
            )
        type_hash = meta.get("type_description_hash") or ""
        _string(type_hash, path, f"{key}.topic_metadata.type_description_hash")
        profiles = qos_profiles(meta.get("offered_qos_profiles"), f"{path}: {key}.topic_metadata")
        if any(t.name == name for t in topics):
            raise _refuse(path, key, f"topic {name} is listed twice", "each topic once")
        count = _count(entry.get("message_count"), path, f"{key}.message_count")
        topics.append(TopicInfo(name, type_name, profiles, type_hash, count))

    total = info.get("message_count")
    if total is not None:
        total = _count(total, path, "message_count")
        if total != sum(t.message_count for t in topics):
            raise _refuse(
                path,
                "message_count",
                f"{total} is not the sum of the topics' counts ({sum(t.message_count for t in topics)})",
                "their sum",
            )
    if file_counts and sum(file_counts.values()) != sum(t.message_count for t in topics):
        raise _refuse(
            path,
            "files",
            f"count {sum(file_counts.values())} messages, the topics {sum(t.message_count for t in topics)}",
            "the same total",
        )
    _nanoseconds(info.get("starting_time"), path, "starting_time", "nanoseconds_since_epoch")
    _nanoseconds(info.get("duration"), path, "duration", "nanoseconds")
    custom = info.get("custom_data")
    if custom is None:
        custom = {}
    if not isinstance(custom, dict) or not all(
        isinstance(k, str) and isinstance(v, (str, int, float, bool)) for k, v in custom.items()
    ):
        raise _refuse(
            path, "custom_data", "not a mapping of names to values", "a mapping of strings to scalars"
        )
    return BagMetadata(path, info, list(names), file_counts, topics, total, dict(custom))
