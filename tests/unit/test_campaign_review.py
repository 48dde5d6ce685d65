"""Campaigns a reviewer would sign: the exit status against --require-pass-rate, the named 95 %
bounds on the pass rate (against hand computations), requirement IDs and the envelope measure,
the report's provenance (software under test, siad-sim version, input hashes) and the failed
runs' reproducing scenario files.

The campaigns here are small in-process ones of scenarios/nominal_iso_noise.yaml: its runs 2 and
6 command the parachute with |alpha_true| 8.80 and 7.37 deg inside envelopes of 11.83 and 11.79
deg, so they pass the instantaneous alpha requirement and fail the envelope one."""

from __future__ import annotations

import copy
import hashlib
import json
import math
import subprocess

import pytest
import yaml
from helpers import ROOT

from siad_sim_nodes import cli
from siad_sim_nodes.campaign import load_scenario, read_csv, scenario_from_dict, simulate
from siad_sim_nodes.campaign.confidence import (
    CLOPPER_PEARSON_NAME,
    WILSON_NAME,
    clopper_pearson_lower,
    pass_rate_bounds,
    wilson_interval,
)
from siad_sim_nodes.campaign.engine import evaluate
from siad_sim_nodes.campaign.provenance import siad_sim_version, source_sha256, version_of
from siad_sim_nodes.config.requirements import Requirements, parse_requirements
from siad_sim_nodes.core.tables import data_path
from siad_sim_nodes.errors import ConfigurationError
from siad_sim_nodes.fsw import fingerprint

SCENARIOS = ROOT / "scenarios"
NOMINAL = SCENARIOS / "nominal_iso_noise.yaml"
Z95 = 1.959963984540054  # Phi^-1(0.975), the two-sided 95 % normal quantile
ENVELOPE_REQUIREMENTS = {
    "parachute_commanded": {"required": True, "id": "PHX-CHUTE-1"},
    "chute_alpha_max_deg": {"max": 10.0, "measure": "envelope", "id": "PHX-ALPHA-10"},
    "chute_mach_window": {"min": 1.1, "max": 2.6},
}


def nominal_with(tmp_path, requirements, name="envelope.yaml"):
    """nominal_iso_noise.yaml with other (inline) requirements, written to tmp_path."""
    data = yaml.safe_load(NOMINAL.read_text())
    data["requirements"] = copy.deepcopy(requirements)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def campaign(*args, capsys=None):
    code = cli.main(["campaign", *map(str, args), "--no-progress"])
    out = capsys.readouterr() if capsys is not None else None
    return code, out


# --- the 95 % bounds against hand computations ---------------------------------------------------


def wilson_by_hand(k, n, z=Z95):
    """Wilson (1927) score interval: center (p + z^2/2n) / (1 + z^2/n),
    half-width z / (1 + z^2/n) * sqrt(p(1-p)/n + z^2/4n^2), p = k/n."""
    p = k / n
    denominator = 1 + z * z / n
    center = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return center - half, center + half


def binomial_tail(k, n, p):
    """P(X >= k) for X ~ Binomial(n, p), summed term by term."""
    return math.fsum(math.comb(n, i) * p**i * (1 - p) ** (n - i) for i in range(k, n + 1))


@pytest.mark.parametrize(
    "k, n, low, high",
    [
        # 18/20: p = 0.9, z^2/n = 0.192073, center 0.835550, half 0.136584 (published: 0.6990, 0.9721)
        (18, 20, 0.698966, 0.972134),
        # 20/20: low = n / (n + z^2) = 20 / 23.841459, high = 1
        (20, 20, 20 / (20 + Z95**2), 1.0),
        # 0/5: low = 0, high = z^2 / (n + z^2) = 3.841459 / 8.841459
        (0, 5, 0.0, Z95**2 / (5 + Z95**2)),
    ],
)
def test_wilson_interval_matches_the_hand_computation(k, n, low, high):
    got = wilson_interval(k, n)
    hand = wilson_by_hand(k, n)
    assert got == pytest.approx(hand, abs=1e-12)  # the formula, evaluated independently
    assert got == pytest.approx((low, high), abs=5e-7)  # the decimals worked out above


@pytest.mark.parametrize(
    "k, n, expected",
    [
        # Clopper-Pearson (1934), one-sided: the p_L with P(X >= k | n, p_L) = 0.05; for k = n,
        # p_L^n = 0.05, so p_L = 0.05^(1/20) = 0.860892
        (20, 20, 0.05 ** (1 / 20)),
        # 18/20: p_L = 0.717381 (the lower end of the two-sided 90 % exact interval, tabulated 0.7174)
        (18, 20, 0.717381),
        # 0/5: no pass, no lower bound above 0
        (0, 5, 0.0),
    ],
)
def test_clopper_pearson_lower_bound_matches_the_hand_computation(k, n, expected):
    low = clopper_pearson_lower(k, n)
    assert low == pytest.approx(expected, abs=5e-7)
    if k > 0:  # the defining equation, with the binomial tail summed by hand
        assert binomial_tail(k, n, low) == pytest.approx(0.05, abs=1e-9)
        assert binomial_tail(k, n, low + 1e-4) > 0.05  # and it is the smallest such p


def test_the_bounds_are_named_and_absent_without_runs():
    bounds = pass_rate_bounds(18, 20)
    assert bounds["wilson_95"]["method"] == WILSON_NAME == "Wilson score interval, two-sided 95 %"
    assert bounds["clopper_pearson_95_lower"]["method"] == CLOPPER_PEARSON_NAME
    assert "Clopper-Pearson" in CLOPPER_PEARSON_NAME and "one-sided 95 %" in CLOPPER_PEARSON_NAME
    assert bounds["estimate"] == 0.9
    assert pass_rate_bounds(0, 0)["clopper_pearson_95_lower"]["low"] is None
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


# --- requirements: IDs and the envelope measure ----------------------------------------------------


def test_requirement_ids_are_derived_or_given_and_round_trip():
    derived = parse_requirements({"chute_alpha_max_deg": 10.0, "siad_mach": {"target": 5, "tolerance": 0.05}})
    assert [r["id"] for r in derived.items()] == ["REQ-chute_alpha_max_deg", "REQ-siad_mach"]
    assert derived.chute_alpha_measure == "instantaneous"
    given = parse_requirements(ENVELOPE_REQUIREMENTS)
    assert [(r["key"], r["id"]) for r in given.items()] == [
        ("parachute_commanded", "PHX-CHUTE-1"),
        ("chute_alpha_max_deg", "PHX-ALPHA-10"),
        ("chute_mach_window", "REQ-chute_mach_window"),
    ]
    assert given.describe()[1] == (
        "PHX-ALPHA-10: alpha envelope (true, harmonic amplitude) <= 10 deg at the parachute command"
    )
    for reqs in (derived, given):
        assert parse_requirements(reqs.to_dict()) == reqs
    # the scalar forms read as before
    assert parse_requirements({"parachute_commanded": True, "chute_alpha_max_deg": 10}) == Requirements(
        parachute_commanded=True, chute_alpha_max_deg=10.0
    )


@pytest.mark.parametrize(
    "section, message",
    [
        ({"chute_alpha_max_deg": {"max": 10, "id": "has space"}}, "requirements.chute_alpha_max_deg.id="),
        ({"chute_alpha_max_deg": {"max": 10, "id": 7}}, "accepted is an ID"),
        ({"chute_alpha_max_deg": {"max": 10, "measure": "peak"}}, "accepted are instantaneous, envelope"),
        ({"chute_alpha_max_deg": {"measure": "envelope"}}, "requirements.chute_alpha_max_deg.max: missing"),
        ({"chute_alpha_max_deg": {"max": 10, "mesure": "envelope"}}, "chute_alpha_max_deg.mesure: unknown"),
        ({"chute_alpha_max_deg": {"max": 100}}, "requirements.chute_alpha_max_deg.max=100"),
        ({"parachute_commanded": {"required": "yes"}}, "requirements.parachute_commanded.required="),
        (
            {
                "chute_mach_window": {"min": 1, "max": 2, "id": "X"},
                "siad_mach": {"target": 5, "tolerance": 1, "id": "X"},
            },
            "requirements.siad_mach.id=X: also the ID of requirements.chute_mach_window",
        ),
        (
            {
                "chute_mach_window": {"min": 1, "max": 2, "id": "REQ-siad_mach"},
                "siad_mach": {"target": 5, "tolerance": 1},
            },
            "accepted are distinct IDs",
        ),
    ],
)
def test_a_bad_requirement_id_or_measure_is_one_line_naming_the_key(section, message):
    with pytest.raises(ConfigurationError) as info:
        parse_requirements(section)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_bad_id_in_a_scenario_exits_2_with_one_line(tmp_path, capsys):
    path = nominal_with(tmp_path, {"chute_alpha_max_deg": {"max": 10.0, "id": "bad id!"}})
    code, out = campaign(path, "--runs", "1", "--out", tmp_path / "o", capsys=capsys)
    assert code == 2 and out.err.count("\n") == 1 and "Traceback" not in out.err
    assert "requirements.chute_alpha_max_deg.id='bad id!'" in out.err and "accepted is an ID" in out.err


def test_the_envelope_measure_fails_a_run_the_instantaneous_check_passes():
    """Run 6 of the nominal campaign: |alpha_true| 7.37 deg at the parachute command, inside an
    envelope of 11.79 deg (the issue's 11.8 deg run)."""
    scenario = load_scenario(NOMINAL)
    spec = scenario.run(6)
    observation = simulate(spec)
    instantaneous = evaluate(spec, observation, parse_requirements({"chute_alpha_max_deg": 10.0}))
    envelope = evaluate(
        spec, observation, parse_requirements({"chute_alpha_max_deg": {"max": 10.0, "measure": "envelope"}})
    )
    assert instantaneous["chute_true_alpha_deg"] == pytest.approx(7.367, abs=0.01)
    assert envelope["chute_true_envelope_deg"] == pytest.approx(11.788, abs=0.01)
    assert instantaneous["passed"] and instantaneous["failures"] == ""
    assert not envelope["passed"] and envelope["failures"] == "chute_alpha_max_deg"
    # the requirement reads exactly the recorded envelope: a limit just above it passes
    above = parse_requirements(
        {"chute_alpha_max_deg": {"max": envelope["chute_true_envelope_deg"] + 1e-9, "measure": "envelope"}}
    )
    assert above.evaluate(envelope) == []


# --- the exit status -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def four_runs(tmp_path_factory):
    """A 4-run envelope campaign (run 2 fails: 3/4 pass), run once; later calls resume it."""
    tmp = tmp_path_factory.mktemp("four")
    path = nominal_with(tmp, ENVELOPE_REQUIREMENTS)
    out = tmp / "report"
    code = cli.main(["campaign", str(path), "--runs", "4", "--out", str(out), "--no-progress"])
    return path, out, code


@pytest.mark.parametrize(
    "rate, code", [(None, 1), ("1", 1), ("1.0", 1), ("0.76", 1), ("0.75", 0), ("0.5", 0), ("0", 0)]
)
def test_the_exit_status_is_1_below_the_required_pass_rate(four_runs, capsys, rate, code):
    path, out, first = four_runs
    assert first == 1  # the default, 1.0: every run must pass
    extra = [] if rate is None else ["--require-pass-rate", rate]
    got, printed = campaign(path, "--runs", "4", "--out", out, *extra, capsys=capsys)
    assert got == code
    line = printed.out.strip().splitlines()[-1]
    required = 1.0 if rate is None else float(rate)
    verdict = "PASS" if code == 0 else "FAIL"
    relation = ">=" if code == 0 else "<"
    assert f"; {verdict}: pass rate 3/4 {relation} required {100 * required:g} % (exit {code})" in line
    assert "0 run(s) computed, 4 resumed" in printed.err  # judged again, not computed again
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verdict"] == verdict.lower() and summary["required_pass_rate"] == required


@pytest.mark.parametrize("text", ["1.5", "-0.1", "nan", "inf", "most", ""])
def test_a_bad_required_pass_rate_exits_2_with_one_line(tmp_path, capsys, text):
    code, out = campaign(
        NOMINAL, "--runs", "1", "--out", tmp_path / "o", "--require-pass-rate", text, capsys=capsys
    )
    assert code == 2 and out.err.count("\n") == 1 and "Traceback" not in out.err
    assert "--require-pass-rate" in out.err and "accepted is a pass rate in [0, 1]" in out.err
    assert not (tmp_path / "o").exists()


# --- the report: provenance, IDs, bounds, failed runs -----------------------------------------------


def sha256_of(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_report_names_software_version_inputs_ids_and_bounds(four_runs):
    path, out, _ = four_runs
    assert campaign(path, "--runs", "4", "--out", out)[0] == 1  # resumed; the default pass rate
    summary = json.loads((out / "summary.json").read_text())
    software = summary["software_under_test"]
    assert software["kind"] == "builtin" and software["description"] == "built-in deploy logic"
    assert (
        software["fingerprint_sha256"] == fingerprint("builtin") and len(software["fingerprint_sha256"]) == 64
    )
    describe = subprocess.run(
        ["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()
    assert summary["siad_sim_version"]["git_describe"] == describe
    assert summary["siad_sim_version"]["dirty"] == describe.endswith("-dirty")
    files = {f["role"]: f for f in summary["inputs"]["files"]}
    assert set(files) == {"scenario"} and files["scenario"]["sha256"] == sha256_of(path)
    assert len(summary["inputs"]["resolved_scenario_sha256"]) == 64
    tables = {t["name"]: t["sha256"] for t in summary["data_tables"]}
    # the isotensoid run reads the aeroshell and isotensoid static tables and the C_mq table
    assert set(tables) == {"aeroshell_static.csv", "isotensoid_static.csv", "msl_composite_cmq.csv"}
    for name, digest in tables.items():
        assert digest == sha256_of(data_path(name))
    assert [(r["id"], r["failed_runs"]) for r in summary["requirements"]] == [
        ("PHX-CHUTE-1", 0),
        ("PHX-ALPHA-10", 1),
        ("REQ-chute_mach_window", 0),
    ]
    bounds = summary["pass_rate"]
    assert (bounds["passed"], bounds["runs"]) == (3, 4)
    assert (bounds["wilson_95"]["low"], bounds["wilson_95"]["high"]) == pytest.approx(
        wilson_by_hand(3, 4), abs=1e-12
    )
    assert bounds["clopper_pearson_95_lower"]["low"] == clopper_pearson_lower(3, 4)
    assert binomial_tail(3, 4, bounds["clopper_pearson_95_lower"]["low"]) == pytest.approx(0.05, abs=1e-9)
    md = (out / "report.md").read_text()
    for text in (
        "**Verdict: FAIL**",
        WILSON_NAME,
        CLOPPER_PEARSON_NAME,
        software["fingerprint_sha256"],
        describe,
        sha256_of(path),
        "| PHX-ALPHA-10 | alpha envelope (true, harmonic amplitude) <= 10 deg at the parachute command | 1 |",
        "[2](failed/run-00002.yaml)",
    ):
        assert text in md, text


def test_a_failed_run_s_file_reproduces_it_in_process(four_runs):
    """failed/run-00002.yaml, loaded as a scenario and run in-process, issues the same commands at
    the same steps as run 2 of the campaign, and fails the same requirement."""
    path, out, _ = four_runs
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed_runs"] == [2] and summary["failed_run_files"] == ["failed/run-00002.yaml"]
    assert sorted(p.name for p in (out / "failed").iterdir()) == ["run-00002.yaml"]
    text = (out / "failed" / "run-00002.yaml").read_text()
    assert text.startswith("# Run 2 of campaign envelope, which failed: PHX-ALPHA-10")
    again = load_scenario(out / "failed" / "run-00002.yaml")
    assert again.dispersions.items == () and again.requirements == load_scenario(path).requirements
    original = load_scenario(path).run(2)
    replayed = simulate(again.nominal())
    campaign_run = simulate(original)
    assert [(c.command, c.step, c.reason) for c in replayed.commands] == [
        (c.command, c.step, c.reason) for c in campaign_run.commands
    ]
    assert replayed.states == campaign_run.states and replayed.end_step == campaign_run.end_step
    row = evaluate(again.nominal(), replayed, again.requirements)
    recorded = next(r for r in read_csv(out / "runs.csv") if r["run"] == 2)
    assert row["failures"] == recorded["failures"] == "chute_alpha_max_deg"
    for key in ("sensor_seed", "siad_time_s", "chute_time_s", "chute_true_envelope_deg", "state_history"):
        assert row[key] == recorded[key], key


def test_the_version_of_a_tree_that_is_no_git_checkout_is_the_package_s(tmp_path):
    version = version_of(tmp_path)
    assert version == {
        "version": "0.1.0",
        "git_describe": None,
        "dirty": "unknown",
        "source": "installed package",
    }
    assert siad_sim_version()["source"] == "git checkout"  # this test runs in the checkout


def test_the_source_hash_is_of_the_python_files_and_sees_an_edit(tmp_path):
    """source_sha256: sha256 over (relative path, NUL, bytes) of every .py file in path order;
    an edit that git describe --dirty cannot tell from another changes it."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    (tmp_path / "notes.txt").write_text("not source")
    by_hand = hashlib.sha256(b"a.py\0x = 1\n" + b"sub/b.py\0y = 2\n").hexdigest()
    assert source_sha256(tmp_path) == by_hand
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    assert source_sha256(tmp_path) != by_hand
    assert len(siad_sim_version()["source_sha256"]) == 64


def test_a_plugin_s_report_names_the_plugin_and_its_hash(tmp_path):
    plugins = ROOT / "tests" / "fixtures" / "fsw" / "plugins.py"
    data = {
        "seed": 3,
        "deploy_logic": {"plugin": f"{plugins}:AtSteps", "params": {"siad": 50, "chute": 120}},
        "requirements": {"parachute_commanded": True},
        "end": {"max_time": 3.0},
    }
    scenario = scenario_from_dict(data, base_dir=ROOT, name="plug")
    from siad_sim_nodes.campaign import run_campaign, write_report

    summary = write_report(run_campaign(scenario, 1), tmp_path, 1.0)
    software = summary["software_under_test"]
    assert software["kind"] == "plugin" and software["plugin"] == f"{plugins}:AtSteps"
    assert software["params"] == {"siad": 50, "chute": 120}
    assert software["fingerprint_sha256"] == sha256_plugin(plugins)


def sha256_plugin(path):
    """fsw.loader.fingerprint of one plug-in file: sha256 over its name, NUL, its bytes."""
    digest = hashlib.sha256()
    digest.update(path.name.encode() + b"\0")
    digest.update(path.read_bytes())
    return digest.hexdigest()
