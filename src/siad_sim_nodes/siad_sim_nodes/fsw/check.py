"""`siad-sim fsw check`: a short battery that tells a team, clause by clause of the contract
(docs/fsw_interface.md), what its flight software did and whether it held.

The battery flies one base scenario (default: the nominal isotensoid mission with the noise of
scenarios/nominal_iso_noise.yaml) five ways -- nominal, a dropout of both sensors, a frozen alpha
sensor, a Mach bias step, a late start of the air data -- and the nominal run again. Contract
clauses (each must hold; exit status 1 otherwise):

- ran: the run reached its end without a fault (one that no clause below explains: a crash);
- connected: the software was found and its QoS matched (external nodes; a plug-in runs inside
  siad-sim's own node);
- in_time: every tick was acknowledged within the ack timeout (lockstep) / every plug-in tick
  within its budget;
- latched: no command kind twice;
- siad_first: no parachute before the SIAD;
- fields: every command field in range;
- rerun: the nominal run, flown again, gives the same commands at the same steps.

Behaviour (reported, not judged): whether the SIAD and the parachute were commanded, at which
true Mach, and how large |alpha| was at the parachute command.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigurationError

BATTERY: dict[str, list[dict[str, Any]]] = {
    "nominal": [],
    "dropout": [{"kind": "dropout", "channel": "both", "start_s": 9.0, "end_s": 10.0}],
    "frozen_alpha": [{"kind": "frozen", "channel": "alpha", "start_s": 12.0}],
    "mach_bias_step": [{"kind": "bias_step", "channel": "mach", "start_s": 15.0, "bias": 0.3}],
    "late_start": [{"kind": "dropout", "channel": "both", "start_s": 0.0, "end_s": 3.0}],
}
CLAUSES = {
    "ran": "ran to the end without a fault",
    "connected": "connected, types and QoS matched",
    "in_time": "acknowledged every tick in time",
    "latched": "commands latched (each kind once)",
    "siad_first": "no parachute before the SIAD",
    "fields": "every command field in range",
    "rerun": "identical on a rerun",
}
_WORDS = {  # fault text -> the clause it breaks (docs/fsw_interface.md, section 6)
    "connected": (
        "lacks ",
        "QoS",
        "BEST_EFFORT",
        "durability",
        "no node",
        "unknown node",
        "is truth",
        "with type",
        "appeared",
        "cannot be started",
    ),
    "in_time": ("did not acknowledge", "took longer than", "more than", "left the ROS graph"),
    "latched": ("a second ", "second SIAD", "second PARACHUTE", "latched"),
    "siad_first": ("before SIAD_DEPLOY",),
    "fields": (
        "DeployCommand.",
        "not a list",
        "not a Command",
        "reason that",
        "next_step",
        "not a number",
        "a command of kind",
        "sim_time",
    ),
}


@dataclass
class CaseOutcome:
    name: str
    fault: str | None
    commands: list[dict[str, Any]] = field(default_factory=list)  # command, step, reason, true_mach, ...

    def steps(self) -> list[tuple[str, int, str]]:
        return [(c["command"], int(c["step"]), c["reason"]) for c in self.commands]


@dataclass
class Verdict:
    rows: list[tuple[str, str, str, str]]  # (case, clause, result, detail)
    failed: list[tuple[str, str]]  # (case, clause)

    @property
    def held(self) -> bool:
        return not self.failed


def battery_specs(base_spec: Any, only: list[str] | None) -> list[tuple[str, Any]]:
    """(case name, RunSpec) of the battery on BASE_SPEC, plus `rerun` (nominal again)."""
    from ..config.scenario import apply_values

    names = only or list(BATTERY)
    unknown = [n for n in names if n not in BATTERY]
    if unknown:
        raise ConfigurationError(f"--only {unknown[0]}: accepted are {', '.join(BATTERY)}")
    specs = [(name, apply_values(base_spec, {"sensors.faults": BATTERY[name]})) for name in names]
    if "nominal" in names:
        specs.append(("rerun", specs[names.index("nominal")][1]))
    return specs


def run_in_process(name: str, spec: Any, settings: dict[str, Any]) -> CaseOutcome:
    from ..campaign.engine import simulate

    observation = simulate(spec, settings)
    fault = observation.end_reason[len("error: ") :] if observation.end_reason.startswith("error") else None
    commands = [
        {
            "command": c.command,
            "step": c.step,
            "reason": c.reason,
            "true_mach": c.true_mach,
            "true_alpha_deg": math.degrees(abs(c.true_alpha)),
        }
        for c in observation.commands
    ]
    return CaseOutcome(name, fault, commands)


def run_in_graph(name: str, spec: Any, settings: dict[str, Any], out: Path) -> CaseOutcome:
    from ..graph.orchestrator import Run, RunOptions

    summary = Run(
        spec, RunOptions(out_dir=out / name, quiet=True, write_rrd=False, settings=settings)
    ).execute()
    events = {e["event"]: e for e in summary["events"]}
    commands = []
    for c in summary["fsw"]["commands"]:
        event = events.get(
            "SIAD_INFLATION_START" if c["command"] == "SIAD_DEPLOY" else "PARACHUTE_DEPLOYED", {}
        )
        commands.append(
            {
                "command": c["command"],
                "step": c["step"],
                "reason": event.get("detail", ""),
                "true_mach": event.get("true_mach"),
                "true_alpha_deg": event.get("alpha_deg"),
            }
        )
    return CaseOutcome(name, summary["fault"] if summary["status"] != "ok" else None, commands)


def judge(outcomes: list[CaseOutcome], external: bool) -> Verdict:
    rows: list[tuple[str, str, str, str]] = []
    failed: list[tuple[str, str]] = []
    by_name = {o.name: o for o in outcomes}
    for o in outcomes:
        broken = {clause for clause, words in _WORDS.items() if o.fault and any(w in o.fault for w in words)}
        for clause in CLAUSES:
            if clause == "rerun":
                continue
            if clause == "ran":  # a fault no other clause explains (a crash, ...)
                ok = o.fault is None or bool(broken)
                detail = "" if ok else o.fault or ""
            elif clause == "connected" and not external:
                ok, detail = clause not in broken, "a plug-in runs inside siad-sim's deploy-logic node"
            else:
                ok, detail = clause not in broken, "" if clause not in broken else o.fault or ""
            if clause in ("latched", "siad_first") and ok:
                kinds = [c["command"] for c in o.commands]
                ok = len(kinds) == len(set(kinds)) and (
                    "PARACHUTE_DEPLOY" not in kinds
                    or kinds.index("PARACHUTE_DEPLOY") > kinds.index("SIAD_DEPLOY")
                    if "SIAD_DEPLOY" in kinds
                    else "PARACHUTE_DEPLOY" not in kinds
                )
            rows.append((o.name, CLAUSES[clause], "held" if ok else "FAILED", detail[:160]))
            if not ok:
                failed.append((o.name, clause))
        rows.append((o.name, "behaviour", "info", describe_behaviour(o)))
    if "rerun" in by_name and "nominal" in by_name:
        same = by_name["rerun"].steps() == by_name["nominal"].steps()
        detail = "" if same else f"nominal {by_name['nominal'].steps()} vs rerun {by_name['rerun'].steps()}"
        rows.append(("rerun", CLAUSES["rerun"], "held" if same else "FAILED", detail[:160]))
        if not same:
            failed.append(("rerun", "rerun"))
    return Verdict(rows, failed)


def describe_behaviour(o: CaseOutcome) -> str:
    parts = []
    for c in o.commands:
        mach = c.get("true_mach")
        text = f"{c['command']} at step {c['step']}"
        if isinstance(mach, float) and math.isfinite(mach):
            text += f" (true Mach {mach:.3f})"
        alpha = c.get("true_alpha_deg")
        if c["command"] == "PARACHUTE_DEPLOY" and isinstance(alpha, float) and math.isfinite(alpha):
            text += f", |alpha| {alpha:.2f} deg"
        parts.append(text)
    return "; ".join(parts) if parts else "no command"


def check(
    base_spec: Any,
    engine: str,
    only: list[str] | None,
    settings: dict[str, Any],
    out: Path | None = None,
    progress: Any = None,
) -> tuple[Verdict, list[CaseOutcome]]:
    """Fly the battery with ENGINE ('graph' or 'in-process') and judge it."""
    specs = battery_specs(base_spec, only)
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="siad-fsw-check-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        for i, (name, spec) in enumerate(specs):
            if engine == "graph":
                outcomes.append(run_in_graph(name, spec, settings, folder))
            else:
                outcomes.append(run_in_process(name, spec, settings))
            if progress is not None:
                progress(i + 1, len(specs))
    return judge(outcomes, base_spec.fsw.kind == "external"), outcomes
