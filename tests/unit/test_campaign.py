"""Campaigns: scenario schema, strict validation, the in-process engine, fault scenarios, reports."""

from __future__ import annotations

import copy
import json
import math
import re
import subprocess
from pathlib import Path

import pytest
import yaml
from helpers import ROOT, SIAD_SIM, run_cli

from siad_sim_nodes import cli
from siad_sim_nodes.campaign import (
    load_scenario,
    observation_from_records,
    read_csv,
    run_campaign,
    scenario_from_dict,
    simulate,
    write_report,
)
from siad_sim_nodes.campaign.engine import evaluate
from siad_sim_nodes.graph import runner as graph_runner
from siad_sim_nodes.progress import ProgressBar

SCENARIOS = ROOT / "scenarios"
CAMPAIGN = SIAD_SIM + ["campaign"]
DEG = math.pi / 180.0


def raw(name):
    with open(SCENARIOS / name) as handle:
        return yaml.safe_load(handle)


def scenario(data, name="test"):
    return scenario_from_dict(copy.deepcopy(data), base_dir=SCENARIOS, name=name)


def one_run(data, index=None):
    sc = scenario(data)
    spec = sc.nominal() if index is None else sc.run(index)
    return spec, evaluate(spec, simulate(spec), sc.requirements)


MINIMAL = {"seed": 1, "deploy_logic": {"policy": "combined"}, "requirements": {"chute_alpha_max_deg": 10.0}}


# --- schema -------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_scenario_file_loads_and_starts_with_a_comment_header(path):
    assert path.read_text().startswith("#")
    sc = load_scenario(path)
    assert sc.requirements is not None and sc.nominal().deploy.policy


def test_a_run_spec_round_trips_through_a_resolved_scenario():
    sc = load_scenario(SCENARIOS / "nominal_iso_noise.yaml")
    spec = sc.run(7)
    again = scenario_from_dict(spec.to_scenario(), base_dir=SCENARIOS).nominal()
    assert (again.case, again.sensors, again.deploy, again.chute_margin_s) == (
        spec.case,
        spec.sensors,
        spec.deploy,
        spec.chute_margin_s,
    )


def test_dispersion_draws_are_per_parameter_and_per_run():
    data = raw("nominal_iso_noise.yaml")
    sc = scenario(data)
    a, b = sc.run(3).dispersed, sc.run(4).dispersed
    assert a != b and set(a) == set(b)
    assert sc.run(3).dispersed == a  # reproducible
    del data["dispersions"]["damping"]  # removing one dispersion leaves the others' draws alone
    fewer = scenario(data).run(3).dispersed
    assert {k: v for k, v in a.items() if not k.startswith("damping")} == fewer
    assert sc.run(3).sensor_seed != sc.run(4).sensor_seed
    assert sc.nominal().sensor_seed == sc.seed


def test_normal_dispersion_defaults_to_the_nominal_mean_and_clips_to_the_domain():
    data = dict(
        MINIMAL,
        initial={"alpha_deg": 4.0},
        dispersions={
            "initial": {"alpha_deg": {"dist": "normal", "sigma": 0.0}},
            "damping": {"scale": {"dist": "normal", "mean": 0.0, "sigma": 5.0}},
        },
    )
    sc = scenario(data)
    draws = [sc.run(i).dispersed for i in range(30)]
    assert all(d["initial.alpha_deg"] == 4.0 for d in draws)
    assert all(0.0 <= d["damping.scale"] <= 10.0 for d in draws)
    assert any(d["damping.scale"] == 0.0 for d in draws)


# --- bad input: exit status 2 and a message naming the key --------------------------------------------

BAD_INPUTS = {
    "unknown top-level key": ({"sensorz": {}}, "sensorz"),
    "unknown sensor key": ({"sensors": {"mach": {"noise": 0.1}}}, "sensors.mach.noise"),
    "unknown dispersion key": (
        {"dispersions": {"initial": {"alpah_deg": {"dist": "normal", "sigma": 1}}}},
        "dispersions.initial.alpah_deg",
    ),
    "unknown distribution key": (
        {"dispersions": {"atmosphere": {"density_scale": {"dist": "normal", "sigma": 0.1, "spread": 1}}}},
        "dispersions.atmosphere.density_scale.spread",
    ),
    "negative sigma": (
        {"dispersions": {"sensors": {"mach": {"bias": {"dist": "normal", "sigma": -0.01}}}}},
        "dispersions.sensors.mach.bias.sigma",
    ),
    "negative sensor sigma": ({"sensors": {"alpha": {"white_sigma": -0.2}}}, "sensors.alpha.white_sigma"),
    "dispersion min > max": (
        {"dispersions": {"damping": {"delta_mach": {"dist": "uniform", "min": 0.3, "max": -0.3}}}},
        "dispersions.damping.delta_mach",
    ),
    "window min > max": (
        {"requirements": {"chute_mach_window": {"min": 2.6, "max": 1.1}}},
        "requirements.chute_mach_window",
    ),
    "logic window min > max": (
        {
            "deploy_logic": {
                "policy": "alpha_guard",
                "chute_window_min_mach": 2.6,
                "chute_window_max_mach": 2.0,
            }
        },
        "deploy_logic.chute_window_min_mach",
    ),
    "unknown requirement": ({"requirements": {"chute_alpha_max": 10}}, "requirements.chute_alpha_max"),
    "missing policy": ({"deploy_logic": {"mach_target": 2.0}}, "deploy_logic.policy"),
    "unknown policy": ({"deploy_logic": {"policy": "yolo"}}, "deploy_logic.policy"),
    "rate not a multiple of dt": ({"sensors": {"mach": {"rate_hz": 30}}}, "sensors.mach.rate_hz"),
    "string for a number": ({"initial": {"alpha_deg": "two"}}, "initial.alpha_deg"),
}


def write_scenario(tmp_path, changes, name="bad.yaml"):
    data = copy.deepcopy(MINIMAL)
    for key, value in changes.items():
        if key == "deploy_logic" and "policy" not in value and key in data:
            data[key] = value
        elif isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value} if key != "requirements" else value
        else:
            data[key] = value
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("case", list(BAD_INPUTS), ids=list(BAD_INPUTS))
def test_bad_input_exits_2_naming_the_key(case, tmp_path, capsys):
    changes, key = BAD_INPUTS[case]
    path = write_scenario(tmp_path, changes)
    code = cli.main(["campaign", str(path), "--runs", "1", "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert key in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "section, text, message",
    [
        (
            "requirements",
            "requirements:\n  chute_alpha_max_deg: 10\n  siad_mach_tol: 0.05\n",
            "requirements.siad_mach_tol: unknown key",
        ),
        (
            "dispersions",
            "damping:\n  scale: {dist: normal, sigma: 0.1}\n  scael: {dist: normal, sigma: 1}\n",
            "dispersions.damping.scael: unknown key",
        ),
        (
            "dispersions",
            "atmosphere:\n  density_scale: {dist: uniform, min: 1.2, max: 0.8}\n",
            "dispersions.atmosphere.density_scale: min=1.2 > max=0.8",
        ),
    ],
)
def test_a_bad_requirements_or_dispersion_file_exits_2_naming_the_key(tmp_path, section, text, message):
    (tmp_path / f"{section}.yaml").write_text(text)
    path = write_scenario(tmp_path, {section: f"{section}.yaml"})
    result = subprocess.run(
        CAMPAIGN + [str(path), "--runs", "1", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr


def test_siad_sim_has_the_campaign_command():
    result = run_cli("campaign", "--help", timeout=120)
    assert result.returncode == 0 and "--runs" in result.stdout and "--graph" in result.stdout


# --- the in-process engine on the nominal isotensoid -------------------------------------------------

IDEAL = {"seed": 5, "siad": "isotensoid", "requirements": "requirements/parachute_phoenix.yaml"}


@pytest.mark.integration
def test_nominal_sensors_command_the_siad_within_0_05_of_mach_5():
    _, row = one_run(dict(IDEAL, deploy_logic={"policy": "combined"}))
    assert abs(row["siad_true_mach"] - 5.0) <= 0.05
    assert "siad_mach" not in row["failures"]


@pytest.mark.integration
def test_mach_target_2_violates_the_limit_on_the_nominal_isotensoid():
    _, row = one_run(dict(IDEAL, deploy_logic={"policy": "mach_target", "mach_target": 2.0}))
    assert row["chute_trigger"] == "mach_target"
    assert row["chute_true_alpha_deg"] > 10.0 and not row["passed"]
    assert "chute_alpha_max_deg" in row["failures"]


@pytest.mark.integration
def test_alpha_guard_opens_at_or_below_10_deg_with_the_window_top_at_2_5_or_above():
    spec, row = one_run(dict(IDEAL, deploy_logic={"policy": "alpha_guard"}))
    assert spec.deploy.chute_window_max_mach >= 2.5
    assert row["chute_trigger"] == "alpha_guard"
    assert row["chute_true_alpha_deg"] <= 10.0 and row["passed"], row


# --- fault-injection scenarios -----------------------------------------------------------------------


@pytest.mark.integration
def test_fault_dropout_scenario_falls_back_to_the_backup_timer():
    data = raw("fault_dropout.yaml")
    _, row = one_run(data)
    assert "SAFE@12.50" in row["state_history"] and "mach stale" in row["faults"]
    assert row["chute_trigger"] == "backup_timer"
    assert row["chute_time_s"] == pytest.approx(row["siad_time_s"] + 11.0)
    assert row["passed"], row
    # a dropout shorter than the staleness limit changes nothing
    data["sensors"]["faults"][0]["end_s"] = 12.3
    _, short = one_run(data)
    assert "SAFE" not in short["state_history"] and short["chute_trigger"] != "backup_timer"


@pytest.mark.integration
def test_fault_frozen_scenario_is_detected_and_opens_at_window_entry():
    data = raw("fault_frozen.yaml")
    _, row = one_run(data)
    assert "alpha frozen" in row["faults"] and row["chute_trigger"] == "alpha_lost"
    entry = re.search(r"CHUTE_ARMED@([\d.]+)", row["state_history"]).group(1)
    assert row["chute_time_s"] == pytest.approx(float(entry))
    assert row["passed"], row
    # with the detector off, the frozen (valid-looking) alpha hides the growth: limit violated
    data["deploy_logic"]["frozen_samples"] = 0
    _, blind = one_run(data)
    assert blind["faults"] == "" and blind["chute_trigger"] == "window_floor"
    assert blind["chute_true_alpha_deg"] > 10.0 and "chute_alpha_max_deg" in blind["failures"]


@pytest.mark.integration
def test_fault_bias_step_scenario_is_detected_and_a_small_step_shifts_the_deployment():
    data = raw("fault_bias_step.yaml")
    _, row = one_run(data)
    assert "mach implausible" in row["faults"] and "SAFE@12.10" in row["state_history"]
    assert row["chute_trigger"] == "backup_timer" and row["passed"], row
    # a bias step below the plausibility limit is not detected: with a pure Mach target the
    # command moves to a true Mach higher by the bias
    data["deploy_logic"] = {"policy": "mach_target", "mach_target": 2.3}
    data["sensors"]["faults"][0]["bias"] = -0.05
    _, small = one_run(data)
    data["sensors"]["faults"] = []
    _, clean = one_run(data)
    assert small["faults"] == "" and "SAFE" not in small["state_history"]
    assert small["chute_true_mach"] - clean["chute_true_mach"] == pytest.approx(0.05, abs=0.01)


# --- campaigns and reports ---------------------------------------------------------------------------


def check_report_against_csv(out: Path, runs: int):
    rows = read_csv(out / "runs.csv")
    assert len(rows) == runs and [r["run"] for r in rows] == list(range(runs))
    summary = json.loads((out / "summary.json").read_text())
    passed = sum(r["passed"] for r in rows)
    assert summary["runs"] == runs and summary["passed"] == passed
    assert summary["failed_runs"] == [r["run"] for r in rows if not r["passed"]]
    mach = [r["chute_true_mach"] for r in rows if r["chute_true_mach"] is not None]
    alpha = [r["chute_true_alpha_deg"] for r in rows if r["chute_true_alpha_deg"] is not None]
    st = summary["stats"]
    assert st["chute_true_mach"]["count"] == len(mach)
    assert st["chute_true_mach"]["min"] == min(mach) and st["chute_true_mach"]["max"] == max(mach)
    assert st["chute_true_mach"]["mean"] == pytest.approx(sum(mach) / len(mach), rel=1e-12)
    assert st["chute_true_alpha_deg"]["max"] == max(alpha)
    for requirement, count in summary["failures_by_requirement"].items():
        assert count == sum(requirement in r["failures"].split() for r in rows)
    md = (out / "report.md").read_text()
    assert f"**{passed}/{runs} runs passed ({100.0 * passed / runs:.1f} %)**" in md
    assert f"| chute_true_mach | {len(mach)} | {min(mach):.3f} |" in md
    assert f"| {max(alpha):.3f} |" in md.split("| chute_true_alpha_deg |")[1].split("\n")[0] + "|"
    for name in ("chute_mach_hist.png", "chute_alpha_hist.png", "chute_mach_vs_alpha.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"({name})" in md
    return rows, summary


@pytest.mark.integration
def test_small_campaign_report_matches_its_csv_and_jobs_do_not_change_results(tmp_path):
    sc = load_scenario(SCENARIOS / "nominal_iso_noise.yaml")
    serial = run_campaign(sc, 4, jobs=1)
    parallel = run_campaign(sc, 4, jobs=2)
    assert serial.rows == parallel.rows
    write_report(parallel, tmp_path)
    rows, summary = check_report_against_csv(tmp_path, 4)
    assert summary["engine"] == "in-process" and summary["jobs"] == 2
    assert rows == read_csv(tmp_path / "runs.csv")


@pytest.mark.integration
def test_a_registered_graph_runner_gets_run_specs_and_is_judged_identically(tmp_path, capsys, monkeypatch):
    seen = []

    def fake_graph(spec, **settings):
        seen.append(spec.index)
        observation = simulate(spec)
        observation.engine = "fake-graph"
        return observation

    monkeypatch.setattr(graph_runner, "run_campaign_case", fake_graph)
    code = cli.main(
        [
            "campaign",
            str(SCENARIOS / "nominal_iso_noise.yaml"),
            "--runs",
            "2",
            "--graph",
            "--out",
            str(tmp_path / "g"),
            "--no-progress",
        ]
    )
    assert code == 0 and seen == [0, 1]
    code = cli.main(
        [
            "campaign",
            str(SCENARIOS / "nominal_iso_noise.yaml"),
            "--runs",
            "2",
            "--out",
            str(tmp_path / "d"),
            "--no-progress",
        ]
    )
    assert code == 0
    assert (tmp_path / "g" / "runs.csv").read_text() == (tmp_path / "d" / "runs.csv").read_text()
    assert json.loads((tmp_path / "g" / "summary.json").read_text())["engine"] == "ros-graph"


@pytest.mark.integration
def test_an_observation_rebuilt_from_recorded_records_equals_the_engines():
    """What a graph runner records (commands, history and faults of the deploy-logic node's
    plug-in host, truth per step) rebuilds the in-process engine's observation exactly."""
    from siad_sim_nodes.campaign.engine import plugin_host
    from siad_sim_nodes.core.sensors import AirDataSensor
    from siad_sim_nodes.core.stepper import StepSimulation

    spec = load_scenario(SCENARIOS / "fault_dropout.yaml").nominal()
    sim, sensor, host = StepSimulation(spec.case), AirDataSensor(spec.sensors), plugin_host(spec)
    truths, end = {}, None
    truth = sim.truth
    while end is None:
        truths[truth.step] = (truth.mach, truth.alpha, truth.alpha_envelope)
        sample = sensor.sample(truth.step, truth.time, truth.mach, truth.alpha)
        if sample is not None:
            host.deliver(
                sample.step,
                sample.mach,
                sample.mach_valid,
                sample.alpha_deg,
                sample.alpha_valid,
                sample.sample_time,
            )
        for command in host.tick(truth.step) if host.is_tick(truth.step) else []:
            if command.command == "SIAD_DEPLOY":
                sim.command_siad()
            else:
                end = "parachute"
        if end is None:
            truth = sim.advance()
    rebuilt = observation_from_records(
        [c.as_dict() for c in host.issued],
        [{"step": s, "time": t, "state": state} for s, t, state in host.history()],
        host.faults(),
        truths.__getitem__,
        end,
        truth.step,
        truth.time,
        sim.crossing_mach,
        engine="in-process",
        mach_alpha_10_envelope=sim.envelope_crossing_mach,
        max_abs_alpha_deg=sim.range_monitor.max_abs_alpha_deg,
        model_range_exceeded=" ".join(r["name"] for r in sim.range_monitor.summary() if r["exceeded"]),
        model_range_first_time_s=min(
            (r["first_time_s"] for r in sim.range_monitor.summary() if r["exceeded"]), default=None
        ),
    )
    assert rebuilt == simulate(spec)


def test_progress_bar_writes_lines_when_not_a_terminal():
    class Stream:
        def __init__(self):
            self.text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    stream = Stream()
    bar = ProgressBar(50, "c", stream=stream)
    for i in range(1, 51):
        bar(i)
    lines = stream.text.splitlines()
    assert 10 <= len(lines) <= 12 and lines[-1].startswith("c [" + "#" * 30 + "] 50/50")


@pytest.mark.slow
@pytest.mark.integration
def test_200_run_nominal_isotensoid_campaign_writes_a_report_that_matches_its_csv(tmp_path):
    out = tmp_path / "nominal"
    result = subprocess.run(
        CAMPAIGN
        + [str(SCENARIOS / "nominal_iso_noise.yaml"), "--runs", "200", "--jobs", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=900,
    )
    assert result.returncode in (0, 1), result.stderr
    rows, summary = check_report_against_csv(out, 200)
    line = result.stdout.strip().splitlines()[-1]
    passed = sum(r["passed"] for r in rows)
    # the default --require-pass-rate is 1.0: exit 1 unless every run passed
    assert result.returncode == (0 if passed == 200 else 1), line
    assert line.startswith(
        f"campaign nominal_iso_noise: {passed}/200 runs passed ({100.0 * passed / 200:.1f} %)"
    )
    assert "200/200" in result.stderr  # the progress bar reached the end
    # the alpha guard keeps the limit and the window on every run of this campaign
    assert summary["failures_by_requirement"].get("chute_alpha_max_deg", 0) == 0
    assert summary["failures_by_requirement"].get("chute_mach_window", 0) == 0
    assert summary["failures_by_requirement"].get("parachute_commanded", 0) == 0
    assert summary["runs_per_second"] > 0
