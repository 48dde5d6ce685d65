"""The documented default node parameters (config/siad_sim.yaml) are what a default run uses."""

from pathlib import Path

import yaml

from siad_sim_nodes.graph.orchestrator import default_parameters

CONFIG = Path(__file__).resolve().parents[2] / "src" / "siad_sim_nodes" / "config" / "siad_sim.yaml"


def test_default_config_matches_the_default_run():
    assert yaml.safe_load(CONFIG.read_text()) == default_parameters()


def test_default_config_is_a_ros_parameters_file():
    config = yaml.safe_load(CONFIG.read_text())
    assert set(config) >= {
        "siad_clock",
        "siad_trajectory",
        "siad_aero",
        "siad_attitude",
        "siad_sensors",
        "siad_deploy_logic",
        "siad_recorder",
    }
    assert all(set(v) == {"ros__parameters"} for v in config.values())
