"""Recordings that bad input cannot break: one test per family of issue 12's reliability table.

- metadata.yaml that lies (alias bombs, wrong types, duplicate files, counts out of range);
- special files where a recording should be (/dev/null, a FIFO, a link to /dev/zero);
- damaged chunks, named by byte offset by every command that reads a recording (bag info
  --verify, compare, play, replay, run --replay-sensors), and recovered around by bag repair;
- output into a pipe that its reader closed;
- play into a ROS domain that a run holds;
- a full disk while recording (the writer under a real file-size limit: EFBIG from the kernel).

The random variants (every truncation point, random bit flips, mutated metadata) are in
test_recording_fuzz.py. Bags come from bagfactory.write_synthetic_run (the recorder's own
BagWriter); the expected messages are read from the intact bag before it is damaged.
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from bagfactory import STEP_NS, recorded_typestore, siad_sim, write_synthetic_run
from helpers import ROOT

from siad_sim_nodes.graph.domains import DomainLock
from siad_sim_nodes.interface import topics
from siad_sim_nodes.recording import mcapfile, open_bag, repair_bag

STEPS, FLUSH_EVERY = 120, 30  # four chunks of 30 steps


@pytest.fixture(scope="module")
def store():
    return recorded_typestore()


@pytest.fixture(scope="module")
def intact(tmp_path_factory, store):
    """A bag of four chunks, and its messages as (topic, log time, CDR bytes)."""
    folder = tmp_path_factory.mktemp("intact") / "run"
    write_synthetic_run(folder, store, steps=STEPS, flush_every=FLUSH_EVERY)
    return folder, messages_of(folder)


def messages_of(folder):
    return [(m.topic, m.log_time, m.data) for m in open_bag(folder, verify=True).messages()]


def copy_of(intact, tmp_path, name="bad"):
    target = tmp_path / name
    shutil.copytree(intact[0], target)
    return target, next(target.glob("*.mcap"))


def chunk_offsets(mcap: Path) -> list[int]:
    return [c.chunk_start_offset for c in mcapfile.read_summary(mcap).chunk_indexes]


def flip(path: Path, offset: int, mask: int = 0x10) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= mask
    path.write_bytes(bytes(data))


def assert_one_line_error(result, *phrases):
    """Exit status 2, one line on stderr naming PHRASES, nothing on stdout, no internal error."""
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "error:" in lines[0] and "internal error" not in lines[0]
    for phrase in phrases:
        assert phrase in lines[0], lines[0]
    assert result.stdout == ""


def rewrite_metadata(folder: Path, change) -> None:
    path = folder / "metadata.yaml"
    loaded = yaml.safe_load(path.read_text())
    change(loaded["rosbag2_bagfile_information"])
    path.write_text(yaml.safe_dump(loaded, sort_keys=False))


# --- metadata.yaml that lies ------------------------------------------------------------------------

ALIAS_BOMB = textwrap.dedent(
    """\
    a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]
    b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]
    c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]
    d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]
    e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]
    f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]
    g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]
    h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g, *g]
    i: [*h, *h, *h, *h, *h, *h, *h, *h, *h, *h]
    """
)
"""10^9 strings once expanded ("billion laughs"); yamlio refuses the first alias."""


@pytest.mark.parametrize("command", ["bag info", "compare", "play"])
def test_an_alias_bomb_in_metadata_is_refused(intact, tmp_path, capsys, command):
    bad, _ = copy_of(intact, tmp_path)
    (bad / "metadata.yaml").write_text(ALIAS_BOMB)
    argv = {
        "bag info": ["bag", "info", bad],
        "compare": ["compare", intact[0], bad],
        "play": ["play", bad, "--wait", "0"],
    }[command]
    assert_one_line_error(siad_sim(capsys, *argv), "metadata.yaml", "alias")


def test_repair_replaces_an_alias_bomb_and_keeps_it(intact, tmp_path, capsys):
    bad, _ = copy_of(intact, tmp_path)
    (bad / "metadata.yaml").write_text(ALIAS_BOMB)
    result = siad_sim(capsys, "bag", "repair", bad, check=True)
    assert "metadata.yaml: rebuilt" in result.stdout
    assert (bad / "metadata.yaml.orig").read_text() == ALIAS_BOMB
    assert messages_of(bad) == intact[1]


LIES = {
    "relative_file_paths: 5": (lambda m: m.update(relative_file_paths=5), "relative_file_paths"),
    "the same file twice": (
        lambda m: m.update(relative_file_paths=m["relative_file_paths"] * 2),
        "more than once",
    ),
    "a path outside the folder": (
        lambda m: m.update(relative_file_paths=["../run/run_0.mcap"]),
        "relative_file_paths",
    ),
    "negative total": (lambda m: m.update(message_count=-1), "message_count"),
    "total beyond uint64": (lambda m: m.update(message_count=10**30), "out of range"),
    "count as text": (
        lambda m: m["topics_with_message_count"][0].update(message_count="120"),
        "topics_with_message_count[0].message_count",
    ),
    "a topic listed twice": (
        lambda m: m["topics_with_message_count"].append(copy.deepcopy(m["topics_with_message_count"][0])),
        "listed twice",
    ),
    "version true": (lambda m: m.update(version=True), "version"),
    "a file count that is off": (
        lambda m: m["files"][0].update(message_count=m["files"][0]["message_count"] + 1),
        "files",
    ),
    "custom_data a list": (lambda m: m.update(custom_data=[1, 2]), "custom_data"),
    "qos profiles a number": (
        lambda m: m["topics_with_message_count"][0]["topic_metadata"].update(offered_qos_profiles=5),
        "offered_qos_profiles",
    ),
    "topics a mapping": (lambda m: m.update(topics_with_message_count={"a": 1}), "topics_with_message_count"),
    "file-level compression": (lambda m: m.update(compression_mode="FILE"), "compression_mode"),
}


@pytest.mark.parametrize("lie", sorted(LIES))
def test_metadata_that_lies_is_refused(intact, tmp_path, capsys, lie):
    change, phrase = LIES[lie]
    bad, _ = copy_of(intact, tmp_path)
    rewrite_metadata(bad, change)
    assert_one_line_error(siad_sim(capsys, "bag", "info", bad), str(bad / "metadata.yaml"), phrase)
    repaired = siad_sim(capsys, "bag", "repair", bad, check=True)  # and repair rebuilds it
    assert "metadata.yaml: rebuilt" in repaired.stdout
    assert messages_of(bad) == intact[1]


def test_replay_of_a_file_listed_twice_is_refused(intact, tmp_path, capsys):
    """It used to play every sample twice and exit 0."""
    bad, _ = copy_of(intact, tmp_path)
    rewrite_metadata(bad, lambda m: m.update(relative_file_paths=m["relative_file_paths"] * 2))
    out = tmp_path / "out.rrd"
    assert_one_line_error(siad_sim(capsys, "replay", bad, "--rrd", out), "more than once")
    assert not out.exists()


# --- special files ----------------------------------------------------------------------------------


def special_path(kind: str, tmp_path: Path, intact) -> Path:
    if kind == "/dev/null":
        return Path("/dev/null")
    if kind == "a FIFO":
        fifo = tmp_path / "pipe.mcap"
        os.mkfifo(fifo)
        return fifo
    bad, mcap = copy_of(intact, tmp_path)
    mcap.unlink()
    if kind == "a FIFO named in metadata.yaml":
        os.mkfifo(mcap)
    else:
        mcap.symlink_to("/dev/zero")
    return bad


@pytest.mark.parametrize(
    "kind", ["/dev/null", "a FIFO", "a FIFO named in metadata.yaml", "a link to /dev/zero"]
)
@pytest.mark.parametrize("command", ["bag info", "bag repair", "compare"])
def test_special_files_are_refused_without_reading_them(intact, tmp_path, capsys, kind, command):
    path = special_path(kind, tmp_path, intact)
    argv = {
        "bag info": ["bag", "info", path],
        "bag repair": ["bag", "repair", path],
        "compare": ["compare", intact[0], path],
    }
    result = siad_sim(capsys, *argv[command])
    assert_one_line_error(result, path.name)


# --- damaged chunks ---------------------------------------------------------------------------------

DAMAGE = {
    # where in the second chunk record a byte is flipped: (offset from the record start, mask)
    "compressed data": (200, 0x10),
    "zstd frame magic": (9 + 40 + 4, 0x01),  # after the chunk header and a 4-char compression name
    "uncompressed size": (9 + 16, 0x01),
    "uncompressed CRC": (9 + 24, 0x01),
    "compression name": (9 + 32, 0x01),
    "record length": (1, 0x01),
}


@pytest.mark.parametrize("where", sorted(DAMAGE))
def test_verify_compare_play_and_replay_name_the_damaged_chunk(intact, tmp_path, capsys, where):
    bad, mcap = copy_of(intact, tmp_path)
    second = chunk_offsets(mcap)[1]
    offset, mask = DAMAGE[where]
    flip(mcap, second + offset, mask)
    phrase = f"chunk at byte offset {second}" if where != "record length" else str(mcap.name)
    info = siad_sim(capsys, "bag", "info", bad, check=True)  # the summary alone is intact
    assert "not read (--verify" in info.stdout
    assert_one_line_error(siad_sim(capsys, "bag", "info", bad, "--verify"), phrase)
    assert_one_line_error(siad_sim(capsys, "compare", intact[0], bad), phrase)
    assert_one_line_error(siad_sim(capsys, "compare", bad, intact[0], "--json"), phrase)
    assert_one_line_error(siad_sim(capsys, "play", bad, "--wait", "0"), phrase)
    assert_one_line_error(siad_sim(capsys, "replay", bad, "--rrd", tmp_path / "x.rrd"), phrase)
    assert not (tmp_path / "x.rrd").exists()


def test_run_replay_sensors_refuses_a_damaged_recording_before_starting(intact, tmp_path, capsys):
    bad, mcap = copy_of(intact, tmp_path)
    flip(mcap, chunk_offsets(mcap)[2] + 200)
    out = tmp_path / "replayed"
    result = siad_sim(capsys, "run", "--replay-sensors", bad, "--out", out)
    assert_one_line_error(result, f"chunk at byte offset {chunk_offsets(mcap)[2]}")
    assert not out.exists()


def test_repair_recovers_around_a_damaged_chunk(intact, tmp_path, capsys):
    bad, mcap = copy_of(intact, tmp_path)
    offsets = chunk_offsets(mcap)
    flip(mcap, offsets[1] + 200)
    result = siad_sim(capsys, "bag", "repair", bad, check=True)
    assert f"skipped damaged data at byte offset {offsets[1]}" in result.stdout
    lost_steps = range(FLUSH_EVERY + 1, 2 * FLUSH_EVERY + 1)  # the second chunk
    expected = [m for m in intact[1] if m[1] // STEP_NS not in lost_steps]
    assert messages_of(bad) == expected
    assert (bad / f"{mcap.name}.orig").is_file()


def test_repair_resumes_after_a_damaged_record_length(intact, tmp_path, capsys):
    """A flipped length makes the rest of the file unreadable in sequence: reading resumes at
    the next intact chunk."""
    bad, mcap = copy_of(intact, tmp_path)
    offsets = chunk_offsets(mcap)
    flip(mcap, offsets[1] + 8, 0x40)  # the length's top byte: it now claims far more than the file
    siad_sim(capsys, "bag", "repair", bad, check=True)
    lost_steps = range(FLUSH_EVERY + 1, 2 * FLUSH_EVERY + 1)
    assert messages_of(bad) == [m for m in intact[1] if m[1] // STEP_NS not in lost_steps]


# --- output into a closed pipe ------------------------------------------------------------------------


@pytest.mark.parametrize("argv", [["bag", "info"], ["bag", "info", "--json"], ["compare", "SELF"]])
def test_output_into_a_closed_pipe_ends_quietly(intact, argv):
    """`siad-sim bag info BAG | head -1`: the reader is gone before the first byte (a real pipe,
    so a real process: EPIPE comes from the kernel)."""
    argv = [str(intact[0]) if a == "SELF" else a for a in argv]
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "siad_sim_nodes.cli", *argv[:2], str(intact[0]), *argv[2:]],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
            cwd=ROOT,
        )
    finally:
        os.close(write_end)
    assert done.returncode == 0 and done.stderr == ""


# --- play and the domain locks ---------------------------------------------------------------------


@pytest.mark.parametrize("how", ["--ros-domain", "ROS_DOMAIN_ID"])
def test_play_refuses_a_domain_a_run_holds(intact, capsys, monkeypatch, how):
    lock = DomainLock()  # what `siad-sim run` holds for its whole run
    try:
        argv = ["play", intact[0], "--wait", "0"]
        if how == "--ros-domain":
            argv += ["--ros-domain", str(lock.domain)]
        else:
            monkeypatch.setenv("ROS_DOMAIN_ID", str(lock.domain))
        assert_one_line_error(siad_sim(capsys, *argv), f"{how}", f"{lock.domain}: a siad-sim run holds")
    finally:
        lock.release()


# --- a full disk while recording ---------------------------------------------------------------------

FULL_DISK = textwrap.dedent(
    """\
    import json, resource, signal, sys
    sys.path.insert(0, sys.argv[3])
    from bagfactory import recorded_typestore, synthetic_cdr
    from siad_sim_nodes.errors import RecordingError
    from siad_sim_nodes.interface import topics
    from siad_sim_nodes.recording import BagWriter

    store = recorded_typestore()
    writer = BagWriter(sys.argv[1])
    writer.declare_topic(topics.PITCH, topics.TYPES[topics.PITCH])
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
    limit = int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    flushed = 0
    try:
        for step in range(1, 100_000):
            data = synthetic_cdr(store, topics.TYPES[topics.PITCH], step, step=step)
            writer.write(topics.PITCH, step, step, data)
            if step % 10 == 0:
                writer.flush()
                flushed = step
    except RecordingError as exc:
        print(json.dumps({"error": str(exc), "flushed": flushed, "bytes": writer.bytes_written}))
    """
)


def test_a_full_disk_keeps_a_repairable_recording(tmp_path):
    """The writer in a process whose files may not grow beyond 20 kB (RLIMIT_FSIZE): the
    kernel cuts the write short, then refuses it (EFBIG), exactly as a full disk does (ENOSPC)."""
    folder = tmp_path / "full"
    script = tmp_path / "full_disk.py"
    script.write_text(FULL_DISK)
    done = subprocess.run(
        [sys.executable, str(script), str(folder), str(20_000), str(ROOT / "tests")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert len(report["error"].splitlines()) == 1
    assert str(folder) in report["error"] and "siad-sim bag repair" in report["error"]
    mcap = folder / "full_0.mcap"
    assert mcap.stat().st_size == report["bytes"] <= 20_000  # cut back to the last whole record
    assert not (folder / "metadata.yaml").exists()
    assert report["flushed"] > 0
    repair_bag(folder)
    steps = [m.log_time for m in open_bag(folder, verify=True).messages([topics.PITCH])]
    assert steps == list(range(1, report["flushed"] + 1))  # every flushed message, nothing else


def test_a_second_concurrent_repair_of_one_recording_is_refused(tmp_path):
    """Two `bag repair`s of one bag at once left a bag that failed verification
    (tools/adversarial.py): the repair holds an flock on the bag folder; a second one is
    refused in one line and changes nothing."""
    import fcntl
    import os

    from siad_sim_nodes.errors import BagError
    from siad_sim_nodes.recording import repair_bag

    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "bag_0.mcap").write_bytes(b"not yet looked at")
    holder = os.open(bag, os.O_RDONLY)
    try:
        fcntl.flock(holder, fcntl.LOCK_EX)
        with pytest.raises(BagError, match="another `bag repair` is working on this recording"):
            repair_bag(bag)
    finally:
        os.close(holder)
    assert (bag / "bag_0.mcap").read_bytes() == b"not yet looked at"
    assert sorted(p.name for p in bag.iterdir()) == ["bag_0.mcap"]
