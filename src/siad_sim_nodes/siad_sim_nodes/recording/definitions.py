"""Message definitions and type hashes of recorded types, from the installed interface packages.

The .msg texts and type hashes come from the ament index (share/PKG/msg/TYPE.msg and TYPE.json,
the files rosidl generates), so that schemas and hashes are exactly those of the running system.

A schema of encoding `ros2msg`, as rosbag2 (Kilted) stores it with its MCAP storage plugin, is
the type's .msg text followed by each dependency as `\\n` + 80 `=` + `\\nMSG: pkg/Type\\n` + its
text, depth first (rosbag2's LocalMessageDefinitionSource).
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path

from ..errors import ConfigurationError

SCHEMA_ENCODING = "ros2msg"
DEFINITION_DELIMITER = "=" * 80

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


def split_type(type_name: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> (pkg, 'msg', 'Type')."""
    parts = type_name.split("/")
    if len(parts) == 2 and all(parts):
        return parts[0], "msg", parts[1]
    if len(parts) == 3 and all(parts):
        return parts[0], parts[1], parts[2]
    raise ConfigurationError(f"type {type_name!r} is not accepted; accepted is pkg/msg/Type")


def interface_file(type_name: str, suffix: str) -> Path:
    """The installed interface file of TYPE_NAME with SUFFIX (.msg, .json) from the ament index."""
    from ament_index_python.packages import get_package_share_directory

    package, namespace, name = split_type(type_name)
    try:
        share = Path(get_package_share_directory(package))
    except (KeyError, LookupError, OSError) as exc:
        raise ConfigurationError(
            f"interface package {package!r} not found in the ament index ({exc}); "
            "run under tools/env.sh or .venv/bin/siad-sim, which set AMENT_PREFIX_PATH"
        ) from None
    path = share / namespace / f"{name}{suffix}"
    if not path.is_file():
        raise ConfigurationError(f"{path}: interface file of {type_name} missing")
    return path


@functools.cache
def _msg_text(type_name: str) -> str:
    return interface_file(type_name, ".msg").read_text()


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
        for dep in _dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                text += f"\n{DEFINITION_DELIMITER}\nMSG: {dep}\n" + append(dep)
        return text

    return append(type_name)


@functools.cache
def type_description_hash(type_name: str) -> str:
    """The RIHS01 type hash of TYPE_NAME (from the rosidl-generated TYPE.json)."""
    package, namespace, name = split_type(type_name)
    full = f"{package}/{namespace}/{name}"
    data = json.loads(interface_file(type_name, ".json").read_text())
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return entry["hash_string"]
    raise ConfigurationError(f"no type hash of {full} in its type description file")
