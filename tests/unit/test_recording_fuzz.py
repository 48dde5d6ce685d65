"""Fuzzing recordings: truncation at every record boundary and at random points, random bit flips
in the MCAP, mutated metadata.yaml (hypothesis for the random parts).

What must hold for any such input, for every command that reads a recording (in-process, so
an exception would fail the test rather than print): exit status 0, or 2 with one line on
stderr that names the damaged file and is no internal error; `bag info --verify`, `compare`,
`replay` and `play` refuse every damaged MCAP (siad-sim writes CRCs over every byte but the
closing magic, which a truncation check covers); `bag repair` then leaves a recording that
verifies and holds exactly the messages of the chunks the damage did not touch (truncation), or
a subsequence of the original messages missing at most one chunk per flipped bit (flips).

Bounded in time: the source bag is small (120 steps, four chunks), examples are few and
deterministic (derandomize, no example database), and each test has a pytest-timeout.
"""

from __future__ import annotations

import shutil
import struct
import tempfile
from pathlib import Path

import pytest
import yaml
from bagfactory import recorded_typestore, siad_sim, write_synthetic_run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from siad_sim_nodes.recording import open_bag

STEPS, FLUSH_EVERY = 120, 30
MAGIC = b"\x89MCAP0\r\n"
CHUNK = 0x06
FUZZ = settings(
    max_examples=40,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
"""Deterministic examples (the same in every run, so CI cannot flake) and no timing: the
pytest-timeout of each test bounds it."""


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """The intact bag, its MCAP bytes, its messages and where its records and chunks are."""
    folder = tmp_path_factory.mktemp("source") / "run"
    write_synthetic_run(folder, recorded_typestore(), steps=STEPS, flush_every=FLUSH_EVERY)
    mcap = next(folder.glob("*.mcap"))
    data = mcap.read_bytes()
    records, position = [], len(MAGIC)  # parsed here, independently of siad_sim_nodes.recording
    while position < len(data) - len(MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, position)
        records.append((position, opcode, 9 + length))
        position += 9 + length
    messages = [(m.topic, m.log_time, m.data) for m in open_bag(folder).messages()]
    chunk_messages = []  # per chunk record: its messages (by the log-time range in its header)
    for offset, opcode, _ in records:
        if opcode == CHUNK:
            start, end = struct.unpack_from("<QQ", data, offset + 9)
            chunk_messages.append((offset, [m for m in messages if start <= m[1] <= end]))
    assert len(chunk_messages) == STEPS // FLUSH_EVERY
    assert sum(len(c) for _, c in chunk_messages) == len(messages)  # the chunks do not overlap in time
    return Source(
        {
            "folder": folder,
            "data": data,
            "records": records,
            "messages": messages,
            "chunks": chunk_messages,
            "chunk_ends": {o: o + n for o, _op, n in records if _op == CHUNK},
        }
    )


class Source(dict):
    """The source bag's facts; a short repr, since hypothesis prints the arguments of a failure."""

    def __repr__(self) -> str:
        return f"<source bag {self['folder']}>"


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def damaged_copy(source, scratch: Path, data: bytes, keep_metadata: bool) -> tuple[Path, Path]:
    folder = Path(tempfile.mkdtemp(dir=scratch)) / "bag"
    folder.mkdir()
    if keep_metadata:
        shutil.copy(source["folder"] / "metadata.yaml", folder / "metadata.yaml")
    mcap = folder / next(source["folder"].glob("*.mcap")).name  # as the source's metadata.yaml names it
    mcap.write_bytes(data)
    return folder, mcap


def clean(result, *names) -> int:
    """The exit status of a command that must end cleanly: 0, or 2 with one line naming NAMES."""
    assert result.returncode in (0, 2), (result.returncode, result.stderr)
    if result.returncode == 2:
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1, result.stderr
        assert "error:" in lines[0] and "internal error" not in lines[0], lines[0]
        assert any(name in lines[0] for name in names), lines[0]
    return result.returncode


def recovered(folder: Path) -> list:
    return [(m.topic, m.log_time, m.data) for m in open_bag(folder, verify=True).messages()]


def intact_before(source, cut: int) -> list:
    """Messages of the chunks whose records end at or before byte CUT."""
    return [m for offset, msgs in source["chunks"] if source["chunk_ends"][offset] <= cut for m in msgs]


def is_subsequence(part: list, whole: list) -> bool:
    it = iter(whole)
    return all(any(m == w for w in it) for m in part)


def check_truncated(capsys, source, scratch, cut: int) -> None:
    folder, mcap = damaged_copy(source, scratch, source["data"][:cut], keep_metadata=False)
    info = siad_sim(capsys, "bag", "info", folder)
    assert clean(info, folder.name) == 2  # no metadata.yaml: a killed recording
    if cut < len(MAGIC):
        assert clean(siad_sim(capsys, "bag", "repair", folder), mcap.name) == 2
        return
    siad_sim(capsys, "bag", "repair", folder, check=True)
    assert recovered(folder) == intact_before(source, cut)  # recovered() verifies every chunk


@pytest.mark.timeout(300)
def test_truncation_at_every_record_boundary(capsys, source, scratch):
    """Every place a killed recorder can leave the file: after each record (chunks, their
    message indexes, DataEnd, each summary record), and in the middle of each record."""
    cuts = sorted(
        {offset for offset, _, _ in source["records"]} | {o + n // 2 for o, _, n in source["records"]}
    )
    assert len(cuts) > 4 * 2 * (STEPS // FLUSH_EVERY)
    for cut in cuts:
        check_truncated(capsys, source, scratch, cut)


@pytest.mark.timeout(300)
@FUZZ
@given(data=st.data())
def test_truncation_anywhere(capsys, source, scratch, data):
    cut = data.draw(st.integers(min_value=0, max_value=len(source["data"]) - 1), label="cut")
    check_truncated(capsys, source, scratch, cut)


@pytest.mark.timeout(300)
@FUZZ
@given(data=st.data())
def test_random_bit_flips(capsys, source, scratch, data):
    size = len(source["data"])
    flips = data.draw(
        st.lists(
            st.tuples(st.integers(0, size - 1), st.integers(0, 7)),
            min_size=1,
            max_size=3,
            unique_by=lambda f: f[0],
        ),
        label="flips (byte, bit)",
    )
    damaged = bytearray(source["data"])
    for offset, bit in flips:
        damaged[offset] ^= 1 << bit
    folder, mcap = damaged_copy(source, scratch, bytes(damaged), keep_metadata=True)
    names = (folder.name, mcap.name)
    # every reading command refuses a damaged MCAP (verify first: play would publish otherwise)
    assert clean(siad_sim(capsys, "bag", "info", folder, "--verify"), *names) == 2
    assert clean(siad_sim(capsys, "compare", source["folder"], folder), *names) == 2
    assert clean(siad_sim(capsys, "replay", folder, "--rrd", folder.parent / "x.rrd"), *names) == 2
    assert clean(siad_sim(capsys, "play", folder, "--wait", "0"), *names) == 2
    clean(siad_sim(capsys, "bag", "info", folder), *names)  # the summary alone: either
    # repair recovers every chunk the flips did not touch
    if clean(siad_sim(capsys, "bag", "repair", folder), *names) == 2:
        assert any(offset < len(MAGIC) for offset, _ in flips)  # only the magic makes it give up
        return
    kept = recovered(folder)
    assert is_subsequence(kept, source["messages"])
    largest_chunk = max(len(msgs) for _, msgs in source["chunks"])
    assert len(source["messages"]) - len(kept) <= len(flips) * largest_chunk


def metadata_paths(node, prefix=()):
    """Every key path of a loaded YAML document (dict keys and list indexes)."""
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from metadata_paths(value, prefix + (key,))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from metadata_paths(value, prefix + (index,))


JUNK = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.text(max_size=12)
    | st.floats(allow_nan=True),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)


@pytest.mark.timeout(300)
@FUZZ
@given(data=st.data())
def test_mutated_metadata(capsys, source, scratch, data):
    """Any value anywhere in metadata.yaml replaced: refused with one line, or accepted only
    where the MCAP agrees; repair always restores a consistent recording."""
    loaded = yaml.safe_load((source["folder"] / "metadata.yaml").read_text())
    paths = sorted(metadata_paths(loaded), key=repr)[1:]
    path = data.draw(st.sampled_from(paths), label="key path")
    value = data.draw(JUNK, label="new value")
    node = loaded
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    folder, mcap = damaged_copy(source, scratch, source["data"], keep_metadata=False)
    (folder / "metadata.yaml").write_text(yaml.safe_dump(loaded, sort_keys=False))
    if clean(siad_sim(capsys, "bag", "info", folder, "--json"), "metadata.yaml", folder.name) == 0:
        assert open_bag(folder).message_count == len(source["messages"])
    clean(siad_sim(capsys, "compare", source["folder"], folder), "metadata.yaml", folder.name)
    siad_sim(capsys, "bag", "repair", folder, check=True)
    assert recovered(folder) == source["messages"]


@pytest.mark.timeout(300)
@FUZZ
@given(data=st.data())
def test_metadata_bytes_flipped(capsys, source, scratch, data):
    """Random bytes of metadata.yaml changed: invalid UTF-8, broken YAML, NUL bytes, ..."""
    text = bytearray((source["folder"] / "metadata.yaml").read_bytes())
    for offset, value in data.draw(
        st.lists(st.tuples(st.integers(0, len(text) - 1), st.integers(0, 255)), min_size=1, max_size=4),
        label="bytes (offset, value)",
    ):
        text[offset] = value
    folder, mcap = damaged_copy(source, scratch, source["data"], keep_metadata=False)
    (folder / "metadata.yaml").write_bytes(bytes(text))
    clean(siad_sim(capsys, "bag", "info", folder), "metadata.yaml", folder.name)
    siad_sim(capsys, "bag", "repair", folder, check=True)
    assert recovered(folder) == source["messages"]
