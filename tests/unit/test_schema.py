"""The one parameter schema (config/schema.py): every parameter once, and everything derived
from it agrees -- scenario validation, the command-line options, the nodes' ros__parameters and
their reverse mapping, the dispersion ranges, the built-in logic's checks.

The schema walk tries, for every parameter with a numeric range, a value just outside each
bound (a relative 1e-6, or the bound itself where it is open, or one for integers) at `run`
and at `campaign`, in-process (exit status 2 before anything starts); tests/ros/test_schema_nodes.py
does the same at the nodes."""

from __future__ import annotations

import json
import math

import pytest
import yaml
from helpers import ROOT

from siad_sim_nodes import cli
from siad_sim_nodes.config import schema
from siad_sim_nodes.config.dispersions import DOMAINS
from siad_sim_nodes.config.rosparams import schema_parameters, values_from_parameters
from siad_sim_nodes.config.scenario import (
    load_run_spec,
    load_scenario,
    recorded_run_spec,
    scenario_from_dict,
)
from siad_sim_nodes.errors import ConfigurationError
from siad_sim_nodes.flight_software import DeployLogicParameters
from siad_sim_nodes.graph.orchestrator import RunOptions, node_parameters

SCENARIOS = ROOT / "scenarios"
NUMERIC = [
    p for p in schema.PARAMS if p.kind in ("float", "int") and (p.low is not None or p.high is not None)
]
OUTSIDE = [(p.key, v) for p in NUMERIC for v in p.outside_values()]


def test_every_parameter_is_defined_once_with_unit_range_and_carrier():
    keys = [p.key for p in schema.PARAMS]
    assert len(keys) == len(set(keys))
    for p in NUMERIC:
        assert p.unit and p.low is not None and p.high is not None, p.key
        if p.default is not None:
            assert p.check(p.default) == p.default, p.key  # every default is accepted
    carried = {p.key for p in schema.PARAMS if p.ros}
    assert carried >= set(schema.SCENARIO_KEYS) - {"name", "description"}


def scenario_text(tmp_path, key: str, value) -> str:
    """A scenario (with requirements, for campaigns) whose KEY is VALUE."""
    data = {"deploy_logic": {"policy": "combined"}, "requirements": {"parachute_commanded": True}}
    node = data
    *parents, leaf = key.split(".")
    for name in parents:
        node = node.setdefault(name, {})
    node[leaf] = value
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.mark.parametrize("key, value", OUTSIDE, ids=[f"{k}={v!r}" for k, v in OUTSIDE])
def test_a_value_just_outside_the_range_exits_2_at_run_and_campaign(tmp_path, capsys, key, value):
    param = schema.param(key)
    if param.scenario:
        runs = [
            ["run", "--set", f"{key}={value!r}", "--out", str(tmp_path / "r")],
            [
                "campaign",
                scenario_text(tmp_path, key, value),
                "--runs",
                "1",
                "--out",
                str(tmp_path / "c"),
                "--no-progress",
            ],
        ]
    else:
        runs = [
            ["run", param.cli, repr(value), "--out", str(tmp_path / "r")],
            [
                "campaign",
                str(SCENARIOS / "nominal_iso_noise.yaml"),
                param.cli,
                repr(value),
                "--runs",
                "1",
                "--out",
                str(tmp_path / "c"),
                "--no-progress",
            ],
        ]
    for argv in runs:
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert (key in err or (param.cli and param.cli in err)) and "accepted" in err, err
        assert not (tmp_path / "r").exists()  # nothing started


def test_the_cap_of_20_exits_2_naming_the_key_and_the_range(tmp_path, capsys):
    path = tmp_path / "cap20.yaml"
    path.write_text("damping: {cmq_max: 20.0}\ndeploy_logic: {policy: combined}\n")
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "damping.cmq_max=20.0" in err and "[-1, 10]" in err and "null (no cap)" in err
    assert not (tmp_path / "o").exists()


def test_null_is_the_only_way_to_say_no_cap():
    spec = load_run_spec(None, [("damping.cmq_max", None)])
    assert spec.case.damping.cmq_max is None
    params = schema_parameters(spec.values)
    assert "cmq_max" not in params["siad_aero"]  # unset, not a sentinel
    assert json.loads(params["siad_sensors"]["faults"]) == []
    capped = load_run_spec(None, [("damping.cmq_max", 1.5)])
    assert schema_parameters(capped.values)["siad_aero"]["cmq_max"] == 1.5


@pytest.mark.parametrize(
    "scenario",
    ["nominal_iso_noise.yaml", "fault_bias_step.yaml", "fault_dropout.yaml", "fsw/team_rule_tc.yaml"],
)
def test_a_recorded_params_file_maps_back_to_the_same_run(tmp_path, scenario):
    spec = load_scenario(SCENARIOS / scenario).run(3)
    params = node_parameters(spec, RunOptions(out_dir=tmp_path), tmp_path / "stats", tmp_path / "bag")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    back = recorded_run_spec(tmp_path / "params.yaml")
    assert (back.case, back.sensors, back.deploy, back.chute_margin_s, back.fsw) == (
        spec.case,
        spec.sensors,
        spec.deploy,
        spec.chute_margin_s,
        spec.fsw,
    )
    values, fsw = values_from_parameters(params, "p")
    assert {k: v for k, v in values.items() if k not in ("name", "description")} == {
        k: v for k, v in spec.values.items() if k not in ("name", "description")
    }


def test_overrides_are_checked_like_the_file(capsys):
    spec = load_run_spec(None, [("siad.type", "tc"), ("rates.physics_hz", 200.0)])
    assert spec.case.dt == pytest.approx(0.005) and spec.case.siad == "tension_cone"
    with pytest.raises(
        ConfigurationError, match="rates.deploy_logic_hz=20.0: accepted is a rate whose period"
    ):
        load_run_spec(None, [("rates.physics_hz", 50.0)])  # 20 Hz ticks are not whole 20 ms steps
    assert cli.main(["run", "--set", "damping.cmx=1"]) == 2
    assert "damping.cmx': unknown key" in capsys.readouterr().err
    with pytest.raises(ConfigurationError, match="initial.alpha_deg=179"):
        load_run_spec(None, [("initial.alpha_deg", 179)])
    with pytest.raises(ConfigurationError, match="initial.mach=0.50001"):
        load_run_spec(None, [("initial.mach", 0.50001)])
    with pytest.raises(ConfigurationError, match="initial.mach=0.9.*above end.mach_floor"):
        load_run_spec(None, [("initial.mach", 0.9), ("end.mach_floor", 1.0)])


def test_the_dispersion_ranges_are_the_schema_s():
    assert set(DOMAINS) == set(schema.DISPERSIBLE)
    for key, (low, high) in DOMAINS.items():
        p = schema.param(key)
        assert p.check(low) == low and p.check(high) == high, key
        with pytest.raises(ConfigurationError):
            p.check(math.nextafter(high, math.inf) if math.isfinite(high) else float("nan"))


def test_the_builtin_logic_checks_its_fields_against_the_schema():
    with pytest.raises(
        ConfigurationError, match=r"deploy_logic.alpha_guard_deg=0.0: accepted is a number in \(0, 90\]"
    ):
        DeployLogicParameters(alpha_guard_deg=0.0)
    with pytest.raises(ConfigurationError, match="deploy_logic.frozen_samples"):
        DeployLogicParameters(frozen_samples=-1)


def test_the_campaign_takes_the_same_overrides(tmp_path, capsys):
    code = cli.main(
        [
            "campaign",
            str(SCENARIOS / "nominal_iso_noise.yaml"),
            "--runs",
            "2",
            "--set",
            "damping.scale=0.9",
            "--siad",
            "tc",
            "--out",
            str(tmp_path / "c"),
            "--no-progress",
        ]
    )
    assert code == 0
    scenario = load_scenario(
        SCENARIOS / "nominal_iso_noise.yaml", [("damping.scale", 0.9), ("siad.type", "tc")]
    )
    assert scenario.base.case.siad == "tension_cone" and scenario.base.case.damping.scale == 0.9


def test_a_scenario_reproduces_through_to_scenario():
    spec = load_scenario(SCENARIOS / "nominal_iso_noise.yaml").run(7)
    again = scenario_from_dict(spec.to_scenario()).nominal()
    assert (again.case, again.sensors, again.deploy, again.fsw) == (
        spec.case,
        spec.sensors,
        spec.deploy,
        spec.fsw,
    )
