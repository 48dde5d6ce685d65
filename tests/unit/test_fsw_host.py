"""The flight-software plug-in protocol and its host (siad_sim_nodes.fsw): the built-in logic is
one plug-in, a team's plug-in runs through the same host, and the host enforces the contract.

The expected command steps come from the plug-ins themselves (tests/fixtures/fsw/plugins.py
issues at fixed ticks) and from the built-in logic's own state machine, run directly."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import pytest
from helpers import ROOT

from siad_sim_nodes import cli
from siad_sim_nodes.campaign.engine import plugin_host, simulate
from siad_sim_nodes.config.scenario import load_scenario, scenario_from_dict
from siad_sim_nodes.core.sensors import AirDataSensor
from siad_sim_nodes.core.stepper import StepSimulation
from siad_sim_nodes.errors import ConfigurationError, FlightSoftwareError
from siad_sim_nodes.flight_software import CommandType, DeployStateMachine
from siad_sim_nodes.fsw import BUILTIN, Command, CommandKind, PluginHost, Sample, fingerprint, make_plugin

PLUGINS = ROOT / "tests" / "fixtures" / "fsw" / "plugins.py"
SCENARIOS = ROOT / "scenarios"


def spec_with(plugin: str, params: dict | None = None, **changes):
    data = {"deploy_logic": {"plugin": plugin, "params": params or {}}, **changes}
    return scenario_from_dict(data, base_dir=ROOT, name="t").nominal()


def host_for(name: str, params: dict | None = None, timeout: float = 1.0) -> PluginHost:
    return PluginHost(make_plugin(f"{PLUGINS}:{name}", params or {}), 5, 0.01, timeout, name=name)


def run_ticks(host: PluginHost, steps: int) -> list:
    issued = []
    for k in range(0, steps, host.period):
        host.deliver(k, 4.0, True, 2.0, True, k * 0.01)
        issued += host.tick(k)
    return issued


def test_the_builtin_plugin_gives_the_state_machine_s_own_commands():
    """The in-process engine runs the built-in logic through the host; its commands are those
    of DeployStateMachine driven directly (flight_software/deploy_logic.py), step for step."""
    spec = load_scenario(SCENARIOS / "nominal_iso_noise.yaml").nominal()
    sim, sensor, logic = (
        StepSimulation(spec.case),
        AirDataSensor(spec.sensors),
        DeployStateMachine(spec.deploy),
    )
    direct, end, truth = [], False, sim.truth
    while not end and sim.end_reason is None:
        for c in logic.step(
            truth.step, truth.time, sensor.sample(truth.step, truth.time, truth.mach, truth.alpha)
        ):
            direct.append((c.command.name, c.step, c.reason))
            if c.command == CommandType.SIAD_DEPLOY:
                sim.command_siad()
            else:
                end = True
        if not end:
            truth = sim.advance()
    hosted = [(c.command, c.step, c.reason) for c in simulate(spec).commands]
    assert hosted == direct and len(direct) == 2


def test_a_team_plugin_issues_at_its_ticks_in_the_engine():
    observation = simulate(spec_with(f"{PLUGINS}:AtSteps"))
    assert [(c.command, c.step) for c in observation.commands] == [
        ("SIAD_DEPLOY", 100),
        ("PARACHUTE_DEPLOY", 500),
    ]
    assert observation.end_reason == "parachute"


def test_the_example_team_rule_runs_as_a_plugin():
    spec = load_scenario(SCENARIOS / "fsw" / "team_rule_tc.yaml").nominal()
    observation = simulate(spec)
    assert [c.command for c in observation.commands] == ["SIAD_DEPLOY", "PARACHUTE_DEPLOY"]
    chute = observation.commands[1]
    assert chute.reason.startswith("team_chute:") and chute.sensed_mach < 2.2
    assert abs(chute.true_alpha) < math.radians(10.0)


@pytest.mark.parametrize(
    "name, words",
    [
        ("Raising", ["plug-in", "Raising", "step at step 200", "ZeroDivisionError", "divided by zero"]),
        ("Garbage", ["returned str", "not a list of Command"]),
        ("NotACommand", ["returned tuple", "Command.siad(reason)"]),
        ("Twice", ["second SIAD_DEPLOY", "first at step 100", "latched"]),
        ("ChuteFirst", ["PARACHUTE_DEPLOY before SIAD_DEPLOY"]),
    ],
)
def test_a_plugin_that_breaks_the_contract_is_a_named_fault(name, words):
    with pytest.raises(FlightSoftwareError) as caught:
        run_ticks(host_for(name), 1000)
    assert all(w in str(caught.value) for w in words), str(caught.value)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("name", ["Slow", "Endless"])
def test_a_plugin_that_takes_too_long_is_interrupted(name):
    """A 0.2 s budget stops a 30 s sleep and an endless loop alike (SIGALRM on the main thread);
    the limit of 5 s of wall time only guards against the interruption not happening."""
    started = time.monotonic()
    with pytest.raises(FlightSoftwareError, match="took longer than 0.2 s"):
        run_ticks(host_for(name, timeout=0.2), 1000)
    assert time.monotonic() - started < 5.0


def test_commands_and_samples_use_the_contract_s_units():
    host = host_for("AtSteps")
    host.deliver(0, 4.5, True, 3.0, True, 0.0)
    sample = host.sample_at(0)
    assert (sample.mach, sample.alpha_deg, sample.mach_valid, sample.fresh) == (4.5, 3.0, True, True)
    host.tick(0)
    assert not host.sample_at(5).fresh  # no delivery since the tick
    host.deliver(5, math.nan, False, math.nan, False, 0.05)  # every channel dropped out: no delivery
    assert host.sample_at(5).sample_step == 0
    assert Command.siad("x").kind is CommandKind.SIAD_DEPLOY and CommandKind.PARACHUTE_DEPLOY.code == 2
    assert isinstance(sample, Sample)


@pytest.mark.parametrize(
    "spec, words",
    [
        ("tests/fixtures/fsw/no_such.py:X", ["deploy_logic.plugin", "no such file"]),
        ("tests/fixtures/fsw/plugins.py:Missing", ["has no Missing"]),
        ("tests/fixtures/fsw/plugins.py:NotALogic", ["not a subclass", "DeployLogic"]),
        ("tests/fixtures/fsw/plugins.py:NoStep", ["does not implement step"]),
        ("no_such_module_xyz:Rule", ["importing it failed", "ModuleNotFoundError"]),
        ("plugins.py", ["PATH.py:Class or module:Class"]),
    ],
)
def test_a_plugin_that_cannot_be_loaded_exits_2_naming_it(tmp_path, capsys, spec, words):
    code = cli.main(
        [
            "campaign",
            str(SCENARIOS / "nominal_iso_noise.yaml"),
            "--runs",
            "1",
            "--fsw",
            spec,
            "--out",
            str(tmp_path / "c"),
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert all(w in err for w in words), err


def test_a_plugin_s_syntax_error_and_its_constructor_s_refusal_exit_2(tmp_path, capsys):
    broken = tmp_path / "broken.py"
    broken.write_text("def step(:\n")
    for spec, words in (
        (f"{broken}:Rule", ["importing it failed", "SyntaxError"]),
        (f"{PLUGINS}:Picky", ["deploy_logic.params", "gain is required"]),
    ):
        code = cli.main(
            [
                "campaign",
                str(SCENARIOS / "nominal_iso_noise.yaml"),
                "--runs",
                "1",
                "--fsw",
                spec,
                "--out",
                str(tmp_path / "c"),
                "--no-progress",
            ]
        )
        err = capsys.readouterr().err
        assert code == 2 and all(w in err for w in words), err


def test_the_scenario_names_the_software_in_three_forms(tmp_path):
    plugin = scenario_from_dict(
        {"deploy_logic": {"plugin": "plugins.py:AtSteps", "params": {"siad": 7}}}, base_dir=PLUGINS.parent
    ).nominal()
    assert plugin.fsw.kind == "plugin" and plugin.fsw.plugin == f"{PLUGINS}:AtSteps"
    assert plugin.fsw.params == {"siad": 7}
    builtin = scenario_from_dict(
        {"deploy_logic": {"plugin": "builtin", "params": {"policy": "alpha_guard"}}}
    ).nominal()
    assert builtin.fsw.kind == "builtin" and builtin.deploy.policy == "alpha_guard"
    external = scenario_from_dict(
        {"deploy_logic": {"external": {"command": "python -m team_fsw.node", "node": "team_fsw"}}},
        base_dir=tmp_path,
    ).nominal()
    assert external.fsw.command == ("python", "-m", "team_fsw.node") and external.fsw.node == "team_fsw"
    assert external.fsw.cwd == str(tmp_path.resolve())
    assert scenario_from_dict(external.to_scenario(), base_dir=tmp_path).nominal().fsw == external.fsw
    assert scenario_from_dict(plugin.to_scenario()).nominal().fsw == plugin.fsw


@pytest.mark.parametrize(
    "section, words",
    [
        ({"plugin": "builtin", "policy": "combined"}, ["deploy_logic.policy", "beside deploy_logic.plugin"]),
        ({"external": {"node": "x"}, "plugin": "builtin"}, ["deploy_logic.external", "alone"]),
        ({"external": {"command": 5}}, ["deploy_logic.external.command", "a command"]),
        ({"external": {"node": "9lives"}}, ["deploy_logic.external.node", "ROS node name"]),
        (
            {"external": {"cwd": "/no/such/dir", "command": "x"}},
            ["deploy_logic.external.cwd", "no such folder"],
        ),
        ({"params": {"policy": "sometimes"}}, ["deploy_logic.params.policy", "mach_target"]),
    ],
)
def test_a_bad_deploy_logic_section_names_its_key(section, words):
    with pytest.raises(ConfigurationError) as caught:
        scenario_from_dict({"deploy_logic": section})
    assert all(w in str(caught.value) for w in words), str(caught.value)


def test_an_external_node_cannot_run_in_process():
    spec = replace(
        spec_with(BUILTIN),
        fsw=scenario_from_dict({"deploy_logic": {"external": {"node": "team_fsw"}}}).nominal().fsw,
    )
    with pytest.raises(ConfigurationError, match="--graph"):
        plugin_host(spec)


def test_the_fingerprint_is_the_hash_of_what_runs(tmp_path):
    rule = tmp_path / "rule.py"
    rule.write_text("X = 1\n")
    first = fingerprint(f"{rule}:Rule")
    rule.write_text("X = 2\n")
    assert first and fingerprint(f"{rule}:Rule") != first and len(first) == 64
    assert fingerprint(BUILTIN) and fingerprint("team_fsw.rule:TeamRule")
    assert fingerprint(None, ("python", str(rule))) == fingerprint(f"{rule}:Rule")
    assert Path(rule).exists()


def test_fsw_check_passes_the_builtin_logic_and_the_example_rule(capsys):
    for software in ("builtin", "team_fsw.rule:TeamRule"):
        assert cli.main(["fsw", "check", software, "--engine", "in-process", "--json"]) == 0
        verdict = json.loads(capsys.readouterr().out)
        assert verdict["held"] and not verdict["failed"]
        clauses = {row["clause"] for row in verdict["rows"]}
        assert {
            "commands latched (each kind once)",
            "no parachute before the SIAD",
            "identical on a rerun",
        } <= clauses
        assert {row["case"] for row in verdict["rows"]} == {
            "nominal",
            "dropout",
            "frozen_alpha",
            "mach_bias_step",
            "late_start",
            "rerun",
        }


@pytest.mark.parametrize(
    "variant, clause",
    [
        ("Twice", "commands latched (each kind once)"),
        ("ChuteFirst", "no parachute before the SIAD"),
        ("Garbage", "every command field in range"),
        ("Raising", "ran to the end without a fault"),
        ("Jittery", "identical on a rerun"),
    ],
)
def test_fsw_check_names_the_failing_clause_of_a_broken_variant(capsys, variant, clause):
    code = cli.main(
        ["fsw", "check", f"{PLUGINS}:{variant}", "--engine", "in-process", "--only", "nominal", "--json"]
    )
    verdict = json.loads(capsys.readouterr().out)
    assert code == 1 and not verdict["held"]
    failed = {row["clause"] for row in verdict["rows"] if row["result"] == "FAILED"}
    assert clause in failed, failed
