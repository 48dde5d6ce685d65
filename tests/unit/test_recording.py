"""Recordings without ROS: rosbag2/MCAP layout, other readers, bad input, repair, compare.

Bags here are written with `recording.BagWriter` (the recorder's writer) from CDR that
rosbags serializes, so these tests need no DDS; the command line runs in-process
(siad_sim_nodes.cli.main). tests/ros/test_recording_ros.py runs the recorder node itself;
test_recording_fuzz.py throws damaged bytes at every command.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import struct
from pathlib import Path

import pytest
import yaml
from bagfactory import STEP_NS, alpha_of, recorded_typestore, siad_sim
from bagfactory import synthetic_cdr as cdr
from bagfactory import synthetic_message as make
from bagfactory import write_synthetic_run as write_run
from mcap.opcode import Opcode
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from siad_sim_nodes import recording as bag
from siad_sim_nodes.interface import topics
from siad_sim_nodes.recording.compare import ALPHA_TOLERANCE_RAD, EVENT_TIME_TOLERANCE_S
from siad_sim_nodes.recording.definitions import interface_file

DELIMITER = "\n" + "=" * 80 + "\n"


@pytest.fixture(scope="module")
def store():
    return recorded_typestore()


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --- schema text, stamps ------------------------------------------------------------------------------


@pytest.mark.parametrize("type_name", sorted(set(topics.TYPES.values())))
def test_schema_is_the_msg_text_plus_each_dependency_and_matches_the_type_hash(type_name):
    definition = bag.message_definition(type_name)
    blocks = definition.split(DELIMITER)
    share = interface_file(type_name, ".msg")
    assert blocks[0] == share.read_text()
    assert blocks[1:] == [
        "MSG: builtin_interfaces/Time\n" + interface_file("builtin_interfaces/msg/Time", ".msg").read_text()
    ]
    # the full text determines the RIHS01 hash that rosidl generated for the type
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(get_types_from_msg(definition, type_name))
    assert typestore.hash_rihs01(type_name) == bag.type_description_hash(type_name)
    assert bag.type_description_hash(type_name).startswith("RIHS01_")


@pytest.mark.parametrize("little_endian", [True, False])
def test_stamp_is_read_from_the_cdr_bytes(store, little_endian):
    time = make(store, "builtin_interfaces/msg/Time", sec=12, nanosec=345)
    data = store.serialize_cdr(
        make(store, "siad_msgs/msg/PitchState", stamp=time, step=7),
        "siad_msgs/msg/PitchState",
        little_endian=little_endian,
    )
    assert bag.stamp_ns(bytes(data)) == 12_000_000_345


# --- layout and other readers ----------------------------------------------------------------------


def test_written_bag_has_the_rosbag2_layout(tmp_path, store):
    folder = tmp_path / "run"
    counts = write_run(folder, store, flush_every=50)
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["run_0.mcap"]
    listed = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {name: t["message_count"] for name, t in listed.items()} == counts
    assert meta["message_count"] == sum(counts.values())
    assert meta["starting_time"]["nanoseconds_since_epoch"] == STEP_NS
    assert meta["duration"]["nanoseconds"] == 199 * STEP_NS
    for name, entry in listed.items():
        assert entry["topic_metadata"]["type"] == topics.TYPES[name]
        assert entry["topic_metadata"]["serialization_format"] == "cdr"
        assert entry["topic_metadata"]["type_description_hash"] == bag.type_description_hash(
            topics.TYPES[name]
        )
    with open(folder / "run_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert sorted(s.name for s in summary.schemas.values()) == sorted({topics.TYPES[t] for t in counts})
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == bag.message_definition(schema.name)
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert summary.statistics.chunk_count == 4  # flushed at steps 50, 100, 150, 200
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        assert [m.name for m in reader.iter_metadata()] == ["rosbag2"]


def test_rosbags_anyreader_decodes_every_message(tmp_path, store):
    folder = tmp_path / "run"
    counts = write_run(folder, store)
    seen = {}
    with AnyReader([folder]) as reader:  # AnyReader also checks each type hash against the schema
        for connection, timestamp, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            seen[connection.topic] = seen.get(connection.topic, 0) + 1
            if connection.topic == topics.PITCH:
                assert message.alpha == alpha_of(message.step)
                assert timestamp == message.stamp.sec * 1_000_000_000 + message.stamp.nanosec
            if connection.topic == topics.AERO:
                assert list(message.damping_cmq) == list(range(message.step % 4))
    assert seen == {t: n for t, n in counts.items() if n}


def test_mcap_ros2_decodes_every_message_of_every_type(tmp_path, store):
    from mcap_ros2.decoder import DecoderFactory

    folder = tmp_path / "run"
    counts = write_run(folder, store)
    seen = {}
    with open(folder / "run_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            assert message.log_time == message.publish_time  # written so above
            if channel.topic == topics.VEHICLE_EVENTS:
                assert decoded.detail == f"event {decoded.event}"
                assert math.isnan(decoded.sensed_mach)
            if channel.topic == topics.AERO:
                assert list(decoded.damping_cmq) == list(range(decoded.step % 4))
    assert seen == {t: n for t, n in counts.items() if n}


def test_bag_info_lists_topics_and_counts(tmp_path, store, capsys):
    folder = tmp_path / "run"
    counts = write_run(folder, store)
    result = siad_sim(capsys, "bag", "info", folder, "--json", check=True)
    info = json.loads(result.stdout)
    assert {t["name"]: t["message_count"] for t in info["topics"]} == counts
    assert info["metadata_version"] == 9
    assert info["start_sim_time_s"] == pytest.approx(0.01) and info["end_sim_time_s"] == pytest.approx(2.0)


def test_bag_info_verify_reads_every_chunk(tmp_path, store, capsys):
    folder = tmp_path / "run"
    total = sum(write_run(folder, store, flush_every=50).values())  # flushed at steps 50, 100, 150, 200
    plain = siad_sim(capsys, "bag", "info", folder, check=True).stdout
    assert "chunks:    not read (--verify reads and checks every chunk)" in plain
    verified = siad_sim(capsys, "bag", "info", folder, "--verify", check=True).stdout
    assert (
        f"chunks:    all 4 read: CRCs, the data section CRC, decompression, {total} messages intact"
        in verified
    )
    info = json.loads(siad_sim(capsys, "bag", "info", folder, "--verify", "--json", check=True).stdout)
    assert info["verified"] is True and info["chunk_count"] == 4 and info["message_count"] == total


# --- bad input -----------------------------------------------------------------------------------


def _foreign_bag(path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    typestore = get_typestore(Stores.ROS2_KILTED)
    string = typestore.types["std_msgs/msg/String"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=typestore)
        for i in range(10):
            writer.write(
                connection, i, bytes(typestore.serialize_cdr(string(data=f"hi {i}"), "std_msgs/msg/String"))
            )
    return path


def _truncated_bag(tmp_path, store):
    """A folder holding only the MCAP of a recording cut in the middle (a killed recorder)."""
    source = tmp_path / "whole"
    write_run(source, store, flush_every=50)
    folder = tmp_path / "cut"
    folder.mkdir()
    data = (source / "whole_0.mcap").read_bytes()
    (folder / "cut_0.mcap").write_bytes(data[: len(data) * 2 // 3])
    return folder


def _bad_input(kind, tmp_path, store):
    if kind == "missing path":
        return tmp_path / "no-such-run"
    if kind == "not a bag":
        folder = tmp_path / "notes"
        folder.mkdir()
        (folder / "readme.txt").write_text("not a recording\n")
        return folder
    if kind == "not an mcap":
        path = tmp_path / "fake.mcap"
        path.write_text("this is text, not MCAP\n")
        return path
    if kind == "truncated mcap":
        return next(_truncated_bag(tmp_path, store).glob("*.mcap"))
    if kind == "metadata missing":
        return _truncated_bag(tmp_path, store)
    assert kind == "another project"
    return _foreign_bag(tmp_path / "chatter")


@pytest.fixture(scope="module")
def good_bag(tmp_path_factory, store):
    folder = tmp_path_factory.mktemp("good") / "run"
    write_run(folder, store, steps=20)
    return folder


BAD_INPUTS = [
    "missing path",
    "not a bag",
    "not an mcap",
    "truncated mcap",
    "metadata missing",
    "another project",
]


@pytest.mark.parametrize("command", ["bag info", "play", "compare"])
@pytest.mark.parametrize("kind", BAD_INPUTS)
def test_bad_input_exits_2_with_one_line(tmp_path, store, good_bag, command, kind, capsys):
    bad = _bad_input(kind, tmp_path, store)
    argv = {
        "bag info": ["bag", "info", bad],
        "play": ["play", bad, "--wait", "0"],
        "compare": ["compare", good_bag, bad],
    }[command]
    result = siad_sim(capsys, *argv)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in result.stderr
    assert bad.name in lines[0]
    assert result.stdout == ""


@pytest.mark.parametrize("kind", ["missing path", "not a bag", "not an mcap", "another project"])
def test_repair_of_bad_input_exits_2_and_changes_nothing(tmp_path, store, kind, capsys):
    bad = _bad_input(kind, tmp_path, store)
    before = sorted((p.name, sha256(p)) for p in bad.rglob("*") if p.is_file()) if bad.is_dir() else None
    result = siad_sim(capsys, "bag", "repair", bad)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and bad.name in result.stderr
    if before is not None:
        assert sorted((p.name, sha256(p)) for p in bad.rglob("*") if p.is_file()) == before


def test_repair_of_a_truncated_foreign_bag_exits_2_and_changes_nothing(tmp_path, capsys):
    whole = _foreign_bag(tmp_path / "chatter")
    mcap = next(whole.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-40])
    (whole / "metadata.yaml").unlink()
    digest = sha256(mcap)
    result = siad_sim(capsys, "bag", "repair", whole)
    assert result.returncode == 2 and "not a siad-sim recording" in result.stderr
    assert sorted(p.name for p in whole.iterdir()) == [mcap.name] and sha256(mcap) == digest


# --- repair ------------------------------------------------------------------------------------------


def _killed_copy(tmp_path, store, cut):
    """A recording as a killed recorder leaves it, plus the messages flushed before the kill.

    The writer flushes after steps 60 and 100, then writes steps 101..130 without flushing. The
    copy of the MCAP is taken either right after the second flush ("after flush") or cut in the
    middle of the second chunk record ("mid chunk").
    """
    folder = tmp_path / "live"
    writer = bag.BagWriter(folder)
    writer.declare_topic(topics.CLOCK, topics.TYPES[topics.CLOCK])
    writer.declare_topic(topics.PITCH, topics.TYPES[topics.PITCH])
    sizes = {}
    for step in range(1, 131):
        t = step * STEP_NS
        writer.write(topics.CLOCK, t, t, cdr(store, topics.TYPES[topics.CLOCK], t))
        writer.write(
            topics.PITCH, t, t, cdr(store, topics.TYPES[topics.PITCH], t, step=step, alpha=alpha_of(step))
        )
        if step in (60, 100):
            writer.flush()
            sizes[step] = writer.bytes_written
    data = writer.mcap_path.read_bytes()  # what a SIGKILL now would leave on disk
    assert len(data) == sizes[100]  # nothing after the last flush reached the file
    killed = tmp_path / "killed"
    killed.mkdir()
    opcode, length = struct.unpack_from("<BQ", data, sizes[60])  # the record after 1st flush
    assert opcode == Opcode.CHUNK
    end = sizes[100] if cut == "after flush" else sizes[60] + 9 + length // 2
    (killed / "killed_0.mcap").write_bytes(data[:end])
    flushed_steps = range(1, 101) if cut == "after flush" else range(1, 61)
    return killed, list(flushed_steps)


@pytest.mark.parametrize("cut", ["after flush", "mid chunk"])
def test_repair_recovers_every_flushed_message_and_keeps_the_original(tmp_path, store, cut, capsys):
    killed, flushed_steps = _killed_copy(tmp_path, store, cut)
    mcap = killed / "killed_0.mcap"
    original = sha256(mcap)
    result = siad_sim(capsys, "bag", "info", killed)
    assert result.returncode == 2 and "bag repair" in result.stderr
    result = siad_sim(capsys, "bag", "repair", killed, check=True)
    assert "repaired" in result.stdout
    backup = killed / "killed_0.mcap.orig"
    assert sha256(backup) == original
    reader = bag.open_bag(killed)
    steps = [reader.decode(m).step for m in reader.messages([topics.PITCH])]
    assert steps == flushed_steps
    assert reader.topics[topics.CLOCK].message_count == len(flushed_steps)
    with AnyReader([killed]) as any_reader:
        assert sum(1 for _ in any_reader.messages()) == 2 * len(flushed_steps)
    # a second repair finds nothing to do and touches nothing
    before = sorted((p.name, sha256(p)) for p in killed.iterdir())
    again = siad_sim(capsys, "bag", "repair", killed, check=True)
    assert "nothing to repair" in again.stdout
    assert sorted((p.name, sha256(p)) for p in killed.iterdir()) == before


def test_repair_never_overwrites_an_earlier_backup(tmp_path, store, capsys):
    killed, _ = _killed_copy(tmp_path, store, "mid chunk")
    mcap = killed / "killed_0.mcap"
    earlier = killed / "killed_0.mcap.orig"
    earlier.write_bytes(b"an earlier backup")
    original = sha256(mcap)
    siad_sim(capsys, "bag", "repair", killed, check=True)
    assert earlier.read_bytes() == b"an earlier backup"
    assert sha256(killed / "killed_0.mcap.orig.1") == original


def test_repair_rebuilds_inconsistent_metadata_and_keeps_the_old_one(tmp_path, store, capsys):
    folder = tmp_path / "run"
    counts = write_run(folder, store)
    meta_path = folder / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    meta["rosbag2_bagfile_information"]["topics_with_message_count"][0]["message_count"] += 5
    meta_path.write_text(yaml.safe_dump(meta))
    stale = meta_path.read_text()
    result = siad_sim(capsys, "bag", "info", folder)
    assert result.returncode == 2 and "counts" in result.stderr
    siad_sim(capsys, "bag", "repair", folder, check=True)
    assert (folder / "metadata.yaml.orig").read_text() == stale
    assert {t: i.message_count for t, i in bag.open_bag(folder).topics.items()} == {
        t: n for t, n in counts.items() if n
    }


# --- compare -----------------------------------------------------------------------------------------


def _compare(capsys, a, b):
    result = siad_sim(capsys, "compare", a, b, "--json")
    assert result.returncode in (0, 1), result.stderr
    report = json.loads(result.stdout)
    assert report["equal"] == (result.returncode == 0)
    return report


def test_compare_identical_runs_is_equal(tmp_path, store, capsys):
    write_run(tmp_path / "a", store)
    write_run(tmp_path / "b", store)
    report = _compare(capsys, tmp_path / "a", tmp_path / "b")
    assert report["equal"]
    assert report["alpha"]["max_abs_diff_rad"] == 0.0
    assert report["alpha"]["common"] == 200
    assert report["events"]["count_a"] == report["events"]["count_b"] == 3
    assert report["tolerance"] == {"alpha_rad": ALPHA_TOLERANCE_RAD, "event_time_s": EVENT_TIME_TOLERANCE_S}
    text = siad_sim(capsys, "compare", tmp_path / "a", tmp_path / "b", check=True).stdout
    assert "equal within tolerance" in text


@pytest.mark.parametrize(
    "offset, equal", [(0.5 * ALPHA_TOLERANCE_RAD, True), (3 * ALPHA_TOLERANCE_RAD, False), (1e-3, False)]
)
def test_compare_reports_the_largest_alpha_difference(tmp_path, store, offset, equal, capsys):
    write_run(tmp_path / "a", store)
    write_run(tmp_path / "b", store, alpha=lambda k: alpha_of(k) + (offset if k == 77 else 0.0))
    report = _compare(capsys, tmp_path / "a", tmp_path / "b")
    assert report["equal"] is equal
    assert report["alpha"]["max_abs_diff_rad"] == pytest.approx(offset, rel=1e-6)
    assert report["alpha"]["at_step"] == 77
    assert report["alpha"]["at_sim_time_s"] == pytest.approx(0.77)


def test_compare_finds_missing_steps(tmp_path, store, capsys):
    write_run(tmp_path / "a", store)
    write_run(tmp_path / "b", store, steps=190)
    report = _compare(capsys, tmp_path / "a", tmp_path / "b")
    assert not report["equal"]
    assert report["alpha"]["only_a"] == 10 and report["alpha"]["only_b"] == 0


@pytest.mark.parametrize(
    "change, what, count",
    [
        ({"event_time_shift": 1e-6}, "time differs", 2),
        ({"events": ((50, 1),)}, "only in A", 1),
        ({"events": ((50, 1), (121, 2))}, "step", 1),
        ({"events": ((50, 1), (120, 3))}, "kind", 1),
        ({"commands": ((40, 2),)}, "kind", 1),
    ],
)
def test_compare_reports_event_differences(tmp_path, store, change, what, count, capsys):
    write_run(tmp_path / "a", store)
    write_run(tmp_path / "b", store, **change)
    report = _compare(capsys, tmp_path / "a", tmp_path / "b")
    assert not report["equal"]
    assert report["events"]["difference_count"] == count
    assert all(d["what"].startswith(what) for d in report["events"]["differences"])
    text = siad_sim(capsys, "compare", tmp_path / "a", tmp_path / "b")
    assert text.returncode == 1 and "DIFFERENT" in text.stdout


def test_compare_accepts_run_folders(tmp_path, store, capsys):
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        write_run(tmp_path / name / "bag", store)
        (tmp_path / name / "summary.json").write_text("{}")
    assert _compare(capsys, tmp_path / "a", tmp_path / "b")["equal"]


def test_writer_refuses_to_overwrite_a_recording(tmp_path, store):
    write_run(tmp_path / "run", store, steps=5)
    with pytest.raises(bag.BagError, match="never overwritten"):
        bag.BagWriter(tmp_path / "run")
    shutil.rmtree(tmp_path / "run")
    bag.BagWriter(tmp_path / "run").close()
    assert bag.open_bag(tmp_path / "run").message_count == 0
