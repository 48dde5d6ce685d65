"""siad_msgs layout rule (msgs/README.md): recorded messages need no CDR alignment padding.

Fast CDR leaves padding bytes uninitialised, so a message that needs padding can serialize
to different bytes for equal contents; this test walks each recorded type's fields with the
XCDR1 alignment rules and fails on any padding. It also checks that every field of every
message states its unit in a comment.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MSG_DIR = ROOT / "msgs" / "msg"
SIZES = {
    "bool": 1,
    "uint8": 1,
    "int8": 1,
    "uint16": 2,
    "int16": 2,
    "uint32": 4,
    "int32": 4,
    "float32": 4,
    "uint64": 8,
    "int64": 8,
    "float64": 8,
}
EXEMPT = {"RecorderStatus", "RunReset"}  # control topics, not recorded


def fields(name):
    out = []
    for line in (MSG_DIR / f"{name}.msg").read_text().splitlines():
        code = line.split("#", 1)[0].strip()
        if not code or "=" in code:
            continue
        out.append((code.split()[0], code.split()[1], line))
    return out


def padding_offsets(name):
    """Offsets (payload-relative) where XCDR1 would insert padding; strings end anywhere."""
    offset, problems = 0, []

    def align(size, what):
        nonlocal offset
        if offset is None:
            if size > 1:
                problems.append(f"{what} after a variable-length field")
            return
        if offset % size:
            problems.append(f"{what} at offset {offset}")
            offset += size - offset % size

    for ftype, fname, _ in fields(name):
        if ftype == "builtin_interfaces/Time":
            align(4, fname)
            offset = None if offset is None else offset + 8
        elif ftype == "string":
            align(4, fname)
            offset = None  # ends at an arbitrary offset
        elif ftype.endswith("[]"):
            base = ftype[:-2]
            align(4, fname + " length")
            if offset is not None:
                offset += 4
            align(SIZES[base], fname + " data")
            if offset is not None:
                offset = 0 if offset % 8 == 0 else offset  # data keeps 8-alignment of its start
        else:
            align(SIZES[ftype], fname)
            if offset is not None:
                offset += SIZES[ftype]
    return problems


MESSAGES = sorted(p.stem for p in MSG_DIR.glob("*.msg"))


@pytest.mark.parametrize("name", [m for m in MESSAGES if m not in EXEMPT])
def test_recorded_messages_need_no_padding(name):
    assert padding_offsets(name) == []


def test_padding_check_catches_padding():
    """The checker itself: a bool before a float64 needs 7 bytes of padding."""
    sample = MSG_DIR / "_PaddingProbe.msg"
    sample.write_text("builtin_interfaces/Time stamp  # s\nbool flag  # 1\nfloat64 x  # m\n")
    try:
        assert padding_offsets("_PaddingProbe") != []
    finally:
        sample.unlink()


@pytest.mark.parametrize("name", MESSAGES)
def test_every_field_states_its_unit(name):
    for ftype, fname, line in fields(name):
        if ftype == "builtin_interfaces/Time" or ftype == "string" or ftype == "string[]":
            continue
        assert "#" in line and line.split("#", 1)[1].strip(), f"{name}.{fname} has no unit comment"
