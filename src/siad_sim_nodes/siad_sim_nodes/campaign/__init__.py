"""Monte Carlo campaigns: scenario files, dispersions, requirements, engines and reports.

    from siad_sim_nodes.campaign import load_scenario, run_campaign, write_report
    scenario = load_scenario("scenarios/nominal_iso_noise.yaml")
    result = run_campaign(scenario, runs=200, jobs=2)
    write_report(result, "campaigns/nominal_iso_noise")

matplotlib is used only here (report.py), never in core/.
"""

from ..config.dispersions import Dispersions, Distribution
from ..config.requirements import Requirements
from ..config.scenario import RunSpec, Scenario, load_scenario, scenario_from_dict
from .engine import (
    RESULT_COLUMNS,
    CampaignResult,
    CommandRecord,
    RunObservation,
    evaluate,
    observation_from_records,
    run_campaign,
    simulate,
)
from .report import read_csv, summarize, write_report

__all__ = [
    "CampaignResult",
    "CommandRecord",
    "Dispersions",
    "Distribution",
    "RESULT_COLUMNS",
    "Requirements",
    "RunObservation",
    "RunSpec",
    "Scenario",
    "evaluate",
    "load_scenario",
    "observation_from_records",
    "read_csv",
    "run_campaign",
    "scenario_from_dict",
    "simulate",
    "summarize",
    "write_report",
]
