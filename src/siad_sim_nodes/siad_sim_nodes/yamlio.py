"""Reading YAML that a user (or a damaged recording) hands us, within bounded time and memory.

Every YAML file siad-sim reads -- scenarios, dispersions, requirements, a run's params.yaml,
a bag's metadata.yaml -- goes through `load_yaml_file` or `load_yaml_text`. They accept
plain UTF-8 YAML and refuse, with a ConfigurationError that names the file (never its
contents):

- more than `max_bytes` bytes (default 1 MiB; a scenario is a few kB);
- text that is not UTF-8 (Latin-1, UTF-16, binary: NUL bytes);
- aliases (`*name`): YAML's only way to make a small file expand into a huge document
  ("billion laughs"); no siad-sim file needs them;
- nesting deeper than `max_depth` (default 32) or more than `max_nodes` nodes (default
  100 000), which would otherwise exhaust the recursion limit or the memory;
- explicit tags other than the plain types' (`!!str`, `!!int`, `!!float`, `!!bool`,
  `!!null`, `!!seq`, `!!map`): `!!binary`, `!!timestamp`, `!!set`, `!!python/...` and local
  tags make values no siad-sim file holds;
- values Python cannot hold: integers of more than 4300 digits, dates such as 2001-99-99,
  `!!float x` (the message names the line, never the value);
- a key given twice in one mapping (PyYAML would keep the last silently);
- invalid YAML (with the line number only).
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml

from .errors import ConfigurationError

MAX_BYTES = 1 << 20
MAX_DEPTH = 32
MAX_NODES = 100_000
PLAIN_TAGS = frozenset(
    f"tag:yaml.org,2002:{name}" for name in ("str", "int", "float", "bool", "null", "seq", "map")
) | {"!"}


class _Refused(Exception):
    """Raised inside the loader; turned into a ConfigurationError naming the file."""


def _bounded_loader(max_depth: int, max_nodes: int):
    class BoundedSafeLoader(yaml.SafeLoader):
        """yaml.SafeLoader that refuses aliases and bounds nesting depth and node count."""

        depth = 0
        nodes = 0

        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                mark = self.peek_event().start_mark
                raise _Refused(f"an alias at line {mark.line + 1}; aliases (*name) are not accepted")
            event = self.peek_event()
            tag = getattr(event, "tag", None)
            if tag is not None and tag not in PLAIN_TAGS:
                raise _Refused(
                    f"an explicit tag at line {event.start_mark.line + 1}; accepted are plain "
                    "values (no tags but !!str, !!int, !!float, !!bool, !!null, !!seq, !!map)"
                )
            self.nodes += 1
            if self.nodes > max_nodes:
                raise _Refused(f"more than {max_nodes} YAML nodes")
            self.depth += 1
            if self.depth > max_depth:
                mark = self.peek_event().start_mark
                raise _Refused(f"nesting deeper than {max_depth} levels at line {mark.line + 1}")
            try:
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

        def construct_mapping(self, node, deep=False):
            # a key given twice: PyYAML keeps the last silently, so a scenario's second
            # `atmosphere:` would replace the first unseen
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: the constructor refuses it below
                    continue
                if duplicate:
                    line = key_node.start_mark.line + 1
                    shown = repr(key) if len(repr(key)) <= 60 else repr(key)[:57] + "..."
                    raise _Refused(f"the key {shown} twice (again at line {line}); keys must be unique")
            return super().construct_mapping(node, deep)

    return BoundedSafeLoader


def load_yaml_text(
    text: str | bytes,
    where: str,
    *,
    max_bytes: int = MAX_BYTES,
    max_depth: int = MAX_DEPTH,
    max_nodes: int = MAX_NODES,
):
    """The YAML document in TEXT; ConfigurationError starting with WHERE if it is refused."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else bytes(text)
    if len(data) > max_bytes:
        raise ConfigurationError(
            f"{where}: {len(data)} bytes; accepted is a YAML file of at most {max_bytes} bytes"
        )
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigurationError(f"{where}: UTF-16 text; accepted is a UTF-8 YAML text file")
    if b"\x00" in data:
        raise ConfigurationError(f"{where}: binary data (NUL bytes); accepted is a UTF-8 YAML text file")
    try:
        decoded = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigurationError(
            f"{where}: not UTF-8 (byte {exc.start}); accepted is a UTF-8 YAML text file"
        ) from None
    loader = None
    try:
        loader = _bounded_loader(max_depth, max_nodes)(decoded)  # its reader checks the characters
        return loader.get_single_data()
    except _Refused as exc:
        raise ConfigurationError(f"{where}: {exc}; accepted is plain YAML") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigurationError(f"{where}: not valid YAML{at}; accepted is a YAML mapping") from None
    except RecursionError:
        raise ConfigurationError(f"{where}: nesting too deep; accepted is plain YAML") from None
    except (ValueError, TypeError, ArithmeticError, LookupError):  # int("9" * 5000), a bad date, !!int ""
        line = loader.line + 1 if loader is not None else None
        at = f" near line {line}" if line is not None else ""
        raise ConfigurationError(
            f"{where}: a value that cannot be read{at} (a number of more than 4300 digits, an "
            "impossible date, ...); accepted is plain YAML"
        ) from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml_file(
    path: str | os.PathLike,
    what: str,
    *,
    max_bytes: int = MAX_BYTES,
    max_depth: int = MAX_DEPTH,
    max_nodes: int = MAX_NODES,
):
    """The YAML document in the file at PATH; errors start with `WHAT PATH:`."""
    path = Path(path)
    where = f"{what} {path}"
    try:
        if not path.is_file():
            if not path.exists():
                raise ConfigurationError(f"{where}: no such file; accepted is a YAML file")
            raise ConfigurationError(f"{where}: not a regular file; accepted is a YAML file")
        with open(path, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigurationError(f"{where}: cannot read ({exc.strerror or type(exc).__name__})") from None
    if len(data) > max_bytes:
        raise ConfigurationError(
            f"{where}: larger than {max_bytes} bytes; accepted is a YAML file of at most that size"
        )
    return load_yaml_text(data, where, max_bytes=max_bytes, max_depth=max_depth, max_nodes=max_nodes)
