"""The Rerun views of issue 14: alpha against Mach, overlays of several runs (`replay RUN_A
RUN_B`, `compare --rerun`), campaign and sweep recordings, the parachute cut and the ranges.

Bags come from tests/bagfactory.py (the physics core's histories published as the graph does);
`with_parachute` adds a parachute command and event to one, as the graph records them. Expected
values are read back from the bags with rosbags' own reader (test_rerun_replay.bag_pitch),
independently of the replay's reader; every .rrd is checked with `rerun rrd verify`.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from bagfactory import PARACHUTE_DEPLOY, make, siad_typestore, state_value, write_run_bag
from helpers import run_cli
from rrdread import RERUN, bag_pitch, rrd_series, rrd_texts

from siad_sim_nodes.interface import topics as T
from siad_sim_nodes.visualization import series as S

PARACHUTE_DEPLOYED = 3
T_CHUTE = 20.0  # s: in the fixture |alpha| < 10 deg until ~22.4 s and ~20 deg by 25 s


def verify(path):
    done = subprocess.run(RERUN + ["rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 file verified without error" in done.stdout + done.stderr


def entities(path) -> set[str]:
    from rerun.chunk import RrdReader

    return {chunk.entity_path for chunk in RrdReader(str(path)).stream().to_chunks()}


def static_column(path, entity, column):
    """The values of `column` in the static chunks of `entity` (last one wins)."""
    from rerun.chunk import RrdReader

    value = None
    for chunk in RrdReader(str(path)).stream().filter(content=entity, is_static=True).to_chunks():
        batch = chunk.to_record_batch()
        if chunk.entity_path == entity and column in batch.schema.names:
            value = batch.column(column).to_pylist()[-1]
    return value


def text_document(path, entity) -> str:
    return static_column(path, entity, "TextDocument:text")[0]


def view_range(path, view_name: str, component: str = "ScalarAxis:range"):
    """A blueprint property of the view named view_name (e.g. the alpha plot's y range)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    (blueprint,) = reader.blueprints()
    names, values = {}, {}
    for chunk in reader.stream(store=blueprint).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in batch.schema.names:
            names[batch.column("ViewBlueprint:display_name").to_pylist()[-1][0]] = chunk.entity_path
        if component in batch.schema.names:
            values[chunk.entity_path.rsplit("/", 1)[0]] = batch.column(component).to_pylist()[-1][0]
    return values.get(names[view_name])


def with_parachute(source, path, t_chute: float = T_CHUTE):
    """A copy of bag `source` with a PARACHUTE_DEPLOY command and a PARACHUTE_DEPLOYED event at
    t_chute (the step there), as the graph records them."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    store = siad_typestore()
    step = round(t_chute / 0.01)
    t_ns = step * 10_000_000
    stamp = make(
        store, "builtin_interfaces/msg/Time", sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000
    )
    extra = {
        T.DEPLOY_COMMAND: make(
            store,
            "siad_msgs/msg/DeployCommand",
            stamp=stamp,
            step=step,
            command=PARACHUTE_DEPLOY,
            reason="alpha_guard: sensed alpha envelope >= 5 deg",
            state=state_value(store, "siad_msgs/msg/DeployCommand", "CHUTE_DEPLOYED"),
            sensed_mach=2.4,
            sensed_alpha=0.05,
            sensed_alpha_envelope=0.09,
            sim_time=t_chute,
        ),
        T.VEHICLE_EVENTS: make(
            store,
            "siad_msgs/msg/VehicleEvent",
            stamp=stamp,
            step=step,
            event=PARACHUTE_DEPLOYED,
            detail="command: alpha_guard",
            sim_time=t_chute,
            true_mach=2.4,
            sensed_mach=2.4,
            alpha=0.05,
        ),
    }
    with (
        Reader(Path(source)) as reader,
        Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP) as writer,
    ):
        conns = {
            c.topic: writer.add_connection(c.topic, c.msgtype, typestore=store) for c in reader.connections
        }
        pending = dict(extra)
        for connection, timestamp, raw in reader.messages():
            if timestamp > t_ns:
                for topic, msg in list(pending.items()):
                    writer.write(conns[topic], t_ns, store.serialize_cdr(msg, T.TYPES[topic]))
                    del pending[topic]
            writer.write(conns[connection.topic], timestamp, raw)
    return Path(path)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two run folders (runs/<name>/bag): the isotensoid and the tension cone, 25 s each."""
    root = tmp_path_factory.mktemp("runs")
    iso = write_run_bag(root / "iso_run" / "bag", "isotensoid", t_end=25.0)
    tc = write_run_bag(root / "tc_run" / "bag", "tension_cone", seed=1, t_end=25.0)
    return root, iso, tc


@pytest.fixture(scope="module")
def chute(runs, tmp_path_factory):
    """The isotensoid run with a parachute command at T_CHUTE, replayed."""
    _, iso, _ = runs
    folder = tmp_path_factory.mktemp("chute")
    bag = with_parachute(iso.path, folder / "bag")
    out = folder / "run.rrd"
    done = run_cli("replay", bag, "--rrd", out, timeout=300)
    assert done.returncode == 0, done.stderr
    return bag, out, iso


# --- one run: the parachute cut, the ranges, sensed - true, alpha against Mach ------------------


def test_no_alpha_after_the_parachute_command(chute):
    bag, out, iso = chute
    verify(out)
    stamps, alpha, _ = bag_pitch(bag)
    cut = round(T_CHUTE * 1e9)
    before = stamps <= cut
    assert before.sum() < len(stamps)  # the fixture goes on after the command
    times, values = rrd_series(out, S.ALPHA_TRUE)
    np.testing.assert_array_equal(times, stamps[before])
    np.testing.assert_array_equal(values, alpha[before])  # bit for bit up to the command
    for entity in (S.ALPHA_SENSED, S.SENSED_ERROR_ALPHA):
        t, _ = rrd_series(out, entity)
        assert len(t) > 0 and t.max() <= cut, entity
    t_env, _ = rrd_series(out, S.ALPHA_ENVELOPE)
    assert t_env.max() <= cut
    # the trajectory goes on: every Mach sample is there
    t_mach, _ = rrd_series(out, S.MACH_TRUE)
    assert len(t_mach) == iso.counts[T.TRAJECTORY]
    # the rest is marked as outside the model: a band from the command to the last sample
    t_out, upper = rrd_series(out, S.ALPHA_OUTSIDE_MODEL)
    assert list(t_out) == [cut, stamps[-1]] and upper[0] > 10.0


def test_alpha_ranges_come_from_the_data_up_to_the_parachute(chute):
    bag, out, _ = chute
    stamps, alpha, envelope = bag_pitch(bag)
    before = stamps <= round(T_CHUTE * 1e9)
    peak_before = max(np.abs(alpha[before]).max(), np.abs(envelope[before]).max())
    peak_all = max(np.abs(alpha).max(), np.abs(envelope).max())
    # all the data would give +-25 or more: otherwise this test could not tell the two apart
    assert peak_before < 10.0 and 1.08 * peak_all > 20.0
    # +-15: 1.25 x the 10 deg limit (> 1.08 x the peak before the command), rounded up to 5 deg
    assert view_range(out, "alpha (deg) against sim time") == [-15.0, 15.0]
    # the alpha-against-Mach plot ends at the command too: its rightmost point is Mach there
    strips = static_column(out, "/alpha_mach/run/alpha/true", "LineStrips2D:strips")
    x_max = max(p[0] for strip in strips for p in strip)
    from siad_sim_nodes.visualization.machplot import alpha_mach_plot
    from siad_sim_nodes.visualization.trace import trace_from_arrays

    t_mach, mach = rrd_series(out, S.MACH_TRUE)
    mach_at_chute = float(np.interp(T_CHUTE * 1e9, t_mach, mach))
    plot = alpha_mach_plot(
        [trace_from_arrays("x", t_mach / 1e9, mach, np.zeros_like(mach), model_end_s=T_CHUTE)], 10.0
    )
    assert x_max == pytest.approx(plot.xy([mach_at_chute], [0.0])[0][0], abs=1e-3)


def test_summary_and_markers_give_the_mach_numbers(chute, runs):
    _, out, _ = chute
    summary = text_document(out, S.SUMMARY)
    # the fixture's crossing (~22.4 s) comes after the command at 20 s
    assert "M_alpha=10: not before the parachute" in summary and "parachute command" in summary
    label = static_column(out, "/alpha_mach/run/events/alpha_limit_exceeded/label", "Points2D:labels")
    assert label[0].startswith("M_alpha=10 = 2.") and label[0].endswith("(after the parachute command)")
    # a run without parachute: M_alpha=10 first, with its value, as in the ALPHA_LIMIT_EXCEEDED event
    _, iso, _ = runs
    plain = iso.path.parent / "plain.rrd"
    assert run_cli("replay", iso.path, "--rrd", plain).returncode == 0
    (event,) = [text for _, text, _ in rrd_texts(plain) if text.startswith("ALPHA_LIMIT_EXCEEDED")]
    mach = event.split("(Mach ", 1)[1][:5]  # the Mach comes first: a narrow event column shows it
    assert text_document(plain, S.SUMMARY).startswith(f"# M_alpha=10 = {mach}")
    label = static_column(plain, "/alpha_mach/run/events/alpha_limit_exceeded/label", "Points2D:labels")
    assert label == [f"M_alpha=10 = {mach}"]


def test_sensed_minus_true_keeps_ideal_sensors_apart(runs):
    """sensed - true at the sensed sample's sim time: exactly AirData.alpha_deg minus
    PitchState.alpha_deg of the same stamp (both float64: no tolerance)."""
    from rosbags.highlevel import AnyReader

    _, iso, _ = runs
    out = iso.path.parent / "errors.rrd"
    assert run_cli("replay", iso.path, "--rrd", out).returncode == 0
    stamps, alpha, _ = bag_pitch(iso.path)
    truth = dict(zip(stamps.tolist(), alpha.tolist()))
    expected = {}
    with AnyReader([iso.path]) as reader:
        connections = [c for c in reader.connections if c.topic == T.AIR_DATA]
        for connection, _t, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            t = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
            if msg.alpha_valid:
                expected[t] = msg.alpha_deg - truth[t]
    times, values = rrd_series(out, S.SENSED_ERROR_ALPHA)
    assert list(times) == sorted(expected)
    np.testing.assert_array_equal(values, [expected[t] for t in times])


# --- several runs --------------------------------------------------------------------------------


def test_overlay_puts_each_run_under_its_own_path_and_colour(runs):
    root, iso, tc = runs
    out = root / "both.rrd"
    done = run_cli("replay", root / "iso_run", root / "tc_run", "--rrd", out)
    assert done.returncode == 0, done.stderr
    assert "from 2 runs" in done.stdout
    verify(out)
    found = entities(out)
    for name, run in (("iso_run", iso), ("tc_run", tc)):
        assert {
            f"/runs/{name}{S.ALPHA_TRUE}",
            f"/runs/{name}{S.MACH_TRUE}",
            f"/runs/{name}{S.EVENT_LOG}",
        } <= found
        assert f"/overlay/alpha_mach/{name}/alpha/true" in found
        times, values = rrd_series(out, f"/runs/{name}{S.ALPHA_TRUE}")
        np.testing.assert_array_equal(times, run.pitch_stamp_ns)
        np.testing.assert_array_equal(values, run.alpha_deg)
    assert not any(e.startswith(("/alpha/", "/mach/")) for e in found)  # nothing at the single-run paths
    colours = [
        static_column(out, f"/runs/{n}{S.ALPHA_TRUE}", "SeriesLines:colors") for n in ("iso_run", "tc_run")
    ]
    assert colours[0] != colours[1]
    text = text_document(out, "/overlay/differences")
    assert "**iso_run**" in text and "**tc_run**" in text and "tc_run against iso_run" in text
    # the crossings of both (no parachute in the fixture): their M_alpha=10 and the difference
    m_iso = text.split("**iso_run**", 1)[1].split("M_alpha=10: **", 1)[1][:5]
    m_tc = text.split("**tc_run**", 1)[1].split("M_alpha=10: **", 1)[1][:5]
    assert f"dM_alpha=10 = {float(m_tc) - float(m_iso):+.3f}"[:-1] in text
    logs = [text for _, text, _ in rrd_texts(out, f"/runs/tc_run{S.EVENT_LOG}")]
    assert logs and all(t.startswith("[tc_run] ") for t in logs)


def test_overlay_without_rrd_writes_overlay_rrd_next_to_the_runs(runs):
    root, _, _ = runs
    done = run_cli("replay", root / "iso_run" / "bag", root / "tc_run")
    assert done.returncode == 0, done.stderr
    assert (root / "overlay.rrd").is_file() and f"wrote {root / 'overlay.rrd'}" in done.stdout


def test_compare_rerun_writes_the_overlay_with_the_differences(runs, tmp_path):
    root, _, _ = runs
    out = tmp_path / "compare.rrd"
    done = run_cli("compare", root / "iso_run", root / "tc_run", "--rerun", out)
    assert done.returncode == 1, done.stderr  # the runs differ
    assert "DIFFERENT" in done.stdout
    verify(out)
    assert {"/runs/iso_run/alpha/true", "/runs/tc_run/alpha/true"} <= entities(out)
    text = text_document(out, "/overlay/differences")
    assert "siad-sim compare:" in text and "DIFFERENT within tolerance" in text


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "RUN", "RUN", "--rerun", "out.txt"],
        ["sweep", "cmq-max", "--values", "1", "--rerun", "out.txt"],
        ["campaign", "scenarios/nominal_iso_noise.yaml", "--runs", "1", "--rerun", "out.csv"],
    ],
)
def test_rerun_outputs_must_be_rrd_files(argv, runs, tmp_path):
    root, _, _ = runs
    argv = [str(root / "iso_run") if a == "RUN" else a for a in argv]
    argv[-1] = str(tmp_path / argv[-1])
    done = run_cli(*argv)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and "--rerun" in lines[0] and "ending in .rrd" in lines[0], done.stderr
    assert not Path(argv[-1]).exists()


# --- campaigns and sweeps ------------------------------------------------------------------------


def test_campaign_recording_holds_every_run(tmp_path):
    out, report = tmp_path / "campaign.rrd", tmp_path / "report"
    done = run_cli(
        "campaign",
        "scenarios/nominal_iso_noise.yaml",
        "--runs",
        "8",
        "--jobs",
        "2",
        "--out",
        report,
        "--rerun",
        out,
        "--no-progress",
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert "8 of 8 runs drawn" in done.stdout
    verify(out)
    summary = json.loads((report / "summary.json").read_text())
    found = entities(out)
    labels = {
        v: set(static_column(out, f"/campaign/alpha_mach/{v}", "LineStrips2D:labels") or [])
        for v in ("passed", "failed")
    }
    assert len(labels["passed"] | labels["failed"]) == 8 and not labels["passed"] & labels["failed"]
    assert sorted(int(label.rsplit("_", 1)[1]) for label in labels["failed"]) == summary["failed_runs"]
    # alpha against time: the passed runs as one band and one median, every failed run alone
    failed_series = sorted(e for e in found if e.startswith("/campaign/alpha/failed/"))
    assert [e.rsplit("/", 1)[1] for e in failed_series] == sorted(labels["failed"])
    assert {"/campaign/alpha/passed_band", "/campaign/alpha/passed_median"} <= found
    assert not any(e.startswith("/campaign/alpha/passed/") for e in found)
    # the histogram counts every run that commanded the parachute, split by verdict
    good = static_column(out, "/campaign/chute_mach/passed", "BarChart:values")
    bad = static_column(out, "/campaign/chute_mach/failed", "BarChart:values")

    def total(values):  # a BarChart's TensorData: [{"shape", "names", "buffer"}]
        return int(np.sum(np.asarray(values[0]["buffer"], dtype=float)))

    assert total(good) + total(bad) == summary["stats"]["chute_true_mach"]["count"]
    assert total(bad) <= summary["failed"]
    assert text_document(out, "/campaign/summary").startswith(f"# {summary['passed']}/8 runs passed")


def test_sweep_recording_has_one_series_per_value_and_siad(tmp_path):
    out = tmp_path / "sweep.rrd"
    values = [0.6, 1.5, 2.7]
    done = run_cli(
        "sweep", "cmq-max", "--values", ",".join(map(str, values)), "--rerun", out, "--no-progress"
    )
    assert done.returncode == 0, done.stderr
    assert "Rerun recording" in done.stderr and "6 alpha series" in done.stderr
    verify(out)
    found = entities(out)
    for siad in ("isotensoid", "tension_cone"):
        series = sorted(
            e for e in found if e.startswith(f"/sweep/{siad}/alpha_mach/series/") and e.count("/") == 5
        )
        assert series == [f"/sweep/{siad}/alpha_mach/series/{i:03d}" for i in range(len(values))]
    table = text_document(out, "/sweep/summary")
    rows = {
        line.split("|")[1].strip(): line
        for line in table.splitlines()
        if line.startswith("| ") and line[2].isdigit()
    }
    assert list(rows) == ["0.6", "1.5", "2.7"]
    # the values the sweep printed (M_alpha=10, instantaneous and envelope, per value per SIAD)
    # are the ones in the table
    for line in done.stdout.splitlines()[2:5]:
        value, iso, iso_envelope, tc, tc_envelope = line.split()
        assert f"| {iso} | {iso_envelope} | {tc} | {tc_envelope} |" in rows[f"{float(value):g}"]
    assert math.isfinite(float(done.stdout.splitlines()[2].split()[1]))
