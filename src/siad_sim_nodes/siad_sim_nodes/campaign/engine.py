"""Campaign engines: run many RunSpecs and judge each against the requirements.

The default engine (`simulate`) runs the flight software in-process, step by
step, against the physics core's StepSimulation, exactly as the ROS graph's
lockstep does (one loop iteration = one lockstep step k, t_k = k dt):

    truth_k  = sim.truth                                (trajectory, aero, attitude nodes)
    sample_k = sensor.sample(k, t_k, truth_k.mach, truth_k.alpha)        (sensors node)
    commands = logic.step(k, t_k, sample_k)       (deploy-logic node, on its rate ticks)
    SIAD command at k -> sim.command_siad(): inflation starts at t_k
    parachute command at k -> sim.command_parachute(): the attitude history ends
    there (core.stepper docstring); the run's outcome is truth_k and the engine
    stops (the graph runs chute_margin_s longer, outside the model, which changes
    none of the results)
    end condition met at k (mach_floor, ground, time_limit) -> stop after step k
    sim.advance()                                             (k -> k + 1)

Any other engine (the ROS graph, `--graph`) is a function RunSpec ->
RunObservation; `evaluate` turns an observation into the per-run result, so
the two engines are compared on identical terms.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..config import schema
from ..config.scenario import RunSpec, Scenario
from ..core.sensors import AirDataSensor
from ..core.stepper import StepSimulation
from ..errors import ConfigurationError, SiadSimError
from ..fsw.host import PluginHost
from ..fsw.loader import make_plugin

DEG = math.pi / 180.0


@dataclass(frozen=True)
class CommandRecord:
    """A deploy command as issued, with the truth of the step it was issued at."""

    command: str  # "SIAD_DEPLOY" | "PARACHUTE_DEPLOY"
    step: int
    time: float  # s
    reason: str
    state: str  # logic state after issuing
    sensed_mach: float
    sensed_alpha: float  # rad
    sensed_alpha_envelope: float  # rad
    true_mach: float
    true_alpha: float  # rad
    true_alpha_envelope: float  # rad, harmonic amplitude


@dataclass
class RunObservation:
    """What an engine observed in one run; the graph runner must fill the same fields.

    states: (step, time, state entered), starting with (0, 0.0, "CRUISE") --
    DeployStateMachine.history.
    faults: DeployStateMachine.faults (every fault, in detection order; the
    DeployLogicStatus message only carries the latest one).
    end_reason: "parachute" once the parachute is commanded, else the physics
    end condition ("mach_floor", "ground", "time_limit") or "error: ...".
    end_step, end_time: the parachute command's step and time if it was
    commanded (the graph's extra chute_margin_s does not count), else the step
    at which the end condition was met.
    mach_alpha_10: true Mach at which |alpha| first reached the alpha limit
    (CaseConfig.alpha_limit_deg), if that happened at or before end_time
    (the graph: its ALPHA_LIMIT_EXCEEDED event, if sim_time <= end_time).
    history: None, or the run's truth at every step up to end_step (for `campaign --rerun`):
    numpy float64 arrays under "time_s" (s), "mach" (1), "alpha_deg" (deg) and
    "alpha_envelope_deg" (deg), all of one length.
    """

    commands: list = field(default_factory=list)  # CommandRecord, in issue order
    states: list = field(default_factory=list)
    faults: list = field(default_factory=list)  # fault descriptions, in detection order
    end_reason: str = ""
    end_step: int = 0
    end_time: float = 0.0
    mach_alpha_10: float | None = None
    engine: str = "in-process"
    # M_alpha=10 by the oscillation envelope (core.metrics), if reached by end_time
    mach_alpha_10_envelope: float | None = None
    # largest true |alpha| (deg) up to end_time, and the model ranges left by then
    # (core.validity names, space-separated) with the earliest first time (s)
    max_abs_alpha_deg: float | None = None
    model_range_exceeded: str = ""
    model_range_first_time_s: float | None = None
    # the truth of every step (HISTORY_KEYS arrays), when simulate(history=True)
    history: dict | None = None


HISTORY_KEYS = ("time_s", "mach", "alpha_deg", "alpha_envelope_deg")


def plugin_host(spec: RunSpec, tick_timeout_s: float | None = None) -> PluginHost:
    """The host of the run's flight-software plug-in (the built-in logic by default).

    The same PluginHost runs it in the deploy-logic node, so both engines issue the same
    commands at the same steps. An external ROS node cannot run in-process."""
    fsw = spec.fsw
    if fsw.kind == "external":
        raise ConfigurationError(
            f"the in-process engine runs plug-ins, not {fsw.describe()}; accepted is --graph for an "
            "external flight-software node"
        )
    params = asdict(spec.deploy) if fsw.kind == "builtin" else dict(fsw.params)
    timeout = schema.param("run.fsw_tick_timeout_s").default if tick_timeout_s is None else tick_timeout_s
    return PluginHost(
        make_plugin(fsw.plugin, params),
        spec.deploy.logic_period_steps,
        spec.case.dt,
        timeout,
        name=fsw.plugin,
        factory=lambda: make_plugin(fsw.plugin, params),
    )


def simulate(spec: RunSpec, settings: dict | None = None, history: bool = False) -> RunObservation:
    """The default engine: one run in-process (see the module docstring). SETTINGS: run.*
    values (the plug-in's tick budget run.fsw_tick_timeout_s).

    history: also keep the truth of every step in RunObservation.history (opt-in: ~67 kB a run).
    """
    sim = StepSimulation(spec.case)
    sensor = AirDataSensor(spec.sensors)
    host = plugin_host(spec, (settings or {}).get("run.fsw_tick_timeout_s"))
    observation = RunObservation()
    end_reason = None
    samples: list | None = [] if history else None
    try:
        truth = sim.truth
        while True:
            if samples is not None:
                samples.append((truth.time, truth.mach, truth.alpha / DEG, truth.alpha_envelope / DEG))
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
            issued = host.tick(truth.step) if host.is_tick(truth.step) else []
            for command in issued:
                observation.commands.append(
                    CommandRecord(
                        command.command,
                        command.step,
                        command.sim_time,
                        command.reason,
                        command.state,
                        command.sensed_mach,
                        command.sensed_alpha,
                        command.sensed_alpha_envelope,
                        truth.mach,
                        truth.alpha,
                        truth.alpha_envelope,
                    )
                )
                if command.command == "SIAD_DEPLOY":
                    sim.command_siad()
                else:
                    sim.command_parachute()
                    end_reason = "parachute"
            if end_reason is None and sim.end_reason is not None:
                end_reason = sim.end_reason
            if end_reason is not None:
                break
            truth = sim.advance()
    except SiadSimError as exc:
        end_reason = f"error: {exc}"
    truth = sim.truth
    observation.states = host.history()
    observation.faults = host.faults()
    observation.end_reason = end_reason
    observation.end_step, observation.end_time = truth.step, truth.time
    if sim.crossing_time is not None and sim.crossing_time <= truth.time + 1e-12:
        observation.mach_alpha_10 = sim.crossing_mach
    if sim.envelope_crossing_time is not None and sim.envelope_crossing_time <= truth.time + 1e-12:
        observation.mach_alpha_10_envelope = sim.envelope_crossing_mach
    left = [r for r in sim.range_monitor.summary() if r["exceeded"]]
    observation.max_abs_alpha_deg = sim.range_monitor.max_abs_alpha_deg
    observation.model_range_exceeded = " ".join(r["name"] for r in left)
    observation.model_range_first_time_s = min((r["first_time_s"] for r in left), default=None)
    if samples is not None:
        columns = np.asarray(samples, dtype=np.float64).reshape(-1, len(HISTORY_KEYS)).T
        observation.history = dict(zip(HISTORY_KEYS, columns))
    return observation


def simulate_with_history(spec: RunSpec) -> RunObservation:
    """simulate(spec, history=True): a picklable runner for run_campaign's process pool."""
    return simulate(spec, history=True)


def observation_from_records(
    commands,
    history,
    faults,
    truth_at,
    end_reason: str,
    end_step: int,
    end_time: float,
    mach_alpha_10=None,
    engine: str = "ros-graph",
    mach_alpha_10_envelope=None,
    max_abs_alpha_deg=None,
    model_range_exceeded: str = "",
    model_range_first_time_s=None,
) -> RunObservation:
    """A RunObservation from what another engine recorded, for `--graph`.

    commands: Command.as_dict() of every command (the deploy-logic node has
    them), or dicts with the same keys; history: DeployStateMachine.history as
    Transition objects or dicts (step, time, state, reason); faults:
    DeployStateMachine.faults; truth_at(step) -> (true Mach, true alpha rad,
    true alpha envelope rad) at that step (trajectory and pitch topics);
    mach_alpha_10_envelope, max_abs_alpha_deg, model_range_exceeded,
    model_range_first_time_s: RunObservation's fields of the same names, up to end_time.
    """
    records = []
    for c in commands:
        c = c if isinstance(c, dict) else c.as_dict()
        mach, alpha, envelope = truth_at(int(c["step"]))
        name = (
            c["command"]
            if isinstance(c["command"], str)
            else ("SIAD_DEPLOY", "PARACHUTE_DEPLOY")[int(c["command"]) - 1]
        )
        records.append(
            CommandRecord(
                name,
                int(c["step"]),
                float(c["sim_time"]),
                c["reason"],
                c["state"],
                float(c["sensed_mach"]),
                float(c["sensed_alpha"]),
                float(c["sensed_alpha_envelope"]),
                float(mach),
                float(alpha),
                float(envelope),
            )
        )
    states = []
    for t in history:
        t = t if isinstance(t, dict) else asdict(t)
        states.append((int(t["step"]), float(t["time"]), t["state"]))
    return RunObservation(
        records,
        states,
        list(faults),
        end_reason,
        int(end_step),
        float(end_time),
        mach_alpha_10,
        engine,
        mach_alpha_10_envelope,
        max_abs_alpha_deg,
        model_range_exceeded,
        model_range_first_time_s,
    )


# --- per-run results -------------------------------------------------------------------------

RESULT_COLUMNS = [
    "run",
    "sensor_seed",
    "passed",
    "failures",
    "siad_time_s",
    "siad_true_mach",
    "siad_sensed_mach",
    "siad_trigger",
    "chute_time_s",
    "chute_true_mach",
    "chute_sensed_mach",
    "chute_true_alpha_deg",
    "chute_true_envelope_deg",
    "chute_sensed_envelope_deg",
    "chute_trigger",
    "chute_reason",
    "final_state",
    "state_history",
    "faults",
    "end_reason",
    "end_time_s",
    "mach_alpha_10",
    "mach_alpha_10_envelope",
    "max_abs_alpha_deg",
    "model_range_exceeded",
    "model_range_first_time_s",
]


def trigger_of(reason: str) -> str:
    """The keyword a command reason starts with (siad_mach, alpha_guard, backup_timer, ...)."""
    return reason.split(":", 1)[0].strip()


def evaluate(spec: RunSpec, observation: RunObservation, requirements) -> dict:
    """The per-run result row (RESULT_COLUMNS plus one `disp.<path>` column per dispersion)."""
    siad = next((c for c in observation.commands if c.command == "SIAD_DEPLOY"), None)
    chute = next((c for c in observation.commands if c.command == "PARACHUTE_DEPLOY"), None)
    row = {
        "run": spec.index,
        "sensor_seed": spec.sensor_seed,
        "siad_time_s": siad.time if siad else None,
        "siad_true_mach": siad.true_mach if siad else None,
        "siad_sensed_mach": siad.sensed_mach if siad else None,
        "siad_trigger": trigger_of(siad.reason) if siad else "",
        "chute_time_s": chute.time if chute else None,
        "chute_true_mach": chute.true_mach if chute else None,
        "chute_sensed_mach": chute.sensed_mach if chute else None,
        "chute_true_alpha_deg": abs(chute.true_alpha) / DEG if chute else None,
        "chute_true_envelope_deg": chute.true_alpha_envelope / DEG if chute else None,
        "chute_sensed_envelope_deg": (
            chute.sensed_alpha_envelope / DEG
            if chute and math.isfinite(chute.sensed_alpha_envelope)
            else None
        ),
        "chute_trigger": trigger_of(chute.reason) if chute else "",
        "chute_reason": chute.reason if chute else "",
        "final_state": observation.states[-1][2] if observation.states else "",
        "state_history": " > ".join(f"{state}@{t:.2f}" for _, t, state in observation.states),
        "faults": " | ".join(observation.faults),
        "end_reason": observation.end_reason,
        "end_time_s": observation.end_time,
        "mach_alpha_10": observation.mach_alpha_10,
        "mach_alpha_10_envelope": observation.mach_alpha_10_envelope,
        "max_abs_alpha_deg": observation.max_abs_alpha_deg,
        "model_range_exceeded": observation.model_range_exceeded,
        "model_range_first_time_s": observation.model_range_first_time_s,
    }
    failures = requirements.evaluate(row) if requirements is not None else []
    if observation.end_reason.startswith("error"):
        failures = ["error"] + failures
    row["passed"] = not failures
    row["failures"] = " ".join(failures)
    for path, value in spec.dispersed.items():
        row[f"disp.{path}"] = value
    return {k: row[k] for k in RESULT_COLUMNS} | {k: v for k, v in row.items() if k.startswith("disp.")}


# --- campaigns ---------------------------------------------------------------------------------

CASE_LOG_ENV = "SIAD_SIM_CASE_LOG"  # if set: the worker appends `run-NNNNN` of every run it computed


@dataclass
class CampaignResult:
    scenario: Scenario
    rows: list  # per-run result rows, by run index
    engine: str
    jobs: int
    wall_time_s: float
    histories: dict = field(default_factory=dict)  # run index -> RunObservation.history, where given
    computed: int | None = None  # runs computed by this call (None: all of them)
    resumed: int = 0  # runs read back from the journal of an earlier, interrupted call
    where: str = "in-process"  # "in-process", "local pool" or the dask scheduler's address
    overrides: list = field(default_factory=list)  # the --set/--siad/... overrides, for the report

    @property
    def runs(self) -> int:
        return len(self.rows)

    @property
    def computed_runs(self) -> int:
        return self.runs - self.resumed if self.computed is None else self.computed

    @property
    def passed(self) -> int:
        return sum(1 for r in self.rows if r["passed"])

    @property
    def success_rate(self) -> float:
        return self.passed / self.runs if self.rows else math.nan

    @property
    def runs_per_second(self) -> float:
        """Runs computed by this call per second of its wall time (resumed runs cost nothing)."""
        return self.computed_runs / self.wall_time_s if self.wall_time_s > 0 else math.nan

    def meets(self, required_pass_rate: float) -> bool:
        """The pass rate is at least REQUIRED_PASS_RATE (in [0, 1]); `campaign` exits 1 otherwise."""
        return bool(self.rows) and self.passed / self.runs >= required_pass_rate

    def summary_line(self, required_pass_rate: float | None = None) -> str:
        """`campaign NAME: P/N runs passed (R %) [engine, ...]; the 95 % lower bound; the verdict`."""
        from .confidence import clopper_pearson_lower

        where = f"{self.where}, " if self.where not in ("in-process", "local pool") else ""
        line = (
            f"campaign {self.scenario.name}: {self.passed}/{self.runs} runs passed "
            f"({100.0 * self.success_rate:.1f} %) [{self.engine} engine, {where}{self.jobs} job(s), "
            f"{self.wall_time_s:.1f} s, {self.runs_per_second:.2f} runs/s]"
        )
        if self.rows:
            low = clopper_pearson_lower(self.passed, self.runs)
            line += f"; pass rate >= {100.0 * low:.1f} % (one-sided 95 % Clopper-Pearson)"
        if required_pass_rate is not None:
            ok = self.meets(required_pass_rate)
            line += (
                f"; {'PASS' if ok else 'FAIL'}: pass rate {self.passed}/{self.runs} "
                f"{'>=' if ok else '<'} required {100.0 * required_pass_rate:g} % (exit {0 if ok else 1})"
            )
        return line


def _run_one(runner, spec: RunSpec) -> tuple[int, RunObservation]:
    observation = runner(spec)
    log = os.environ.get(CASE_LOG_ENV)
    if log:
        with open(log, "a") as handle:  # one short O_APPEND write: safe across processes
            handle.write(f"run-{spec.index:05d}\n")
    return spec.index, observation


def run_campaign(
    scenario: Scenario,
    runs: int,
    jobs: int = 1,
    runner=simulate,
    engine: str = "in-process",
    progress=None,
    out=None,
    fresh: bool = False,
    scheduler: str | None = None,
    client=None,
    connect_timeout: float | None = None,
    journal_histories: bool = True,
) -> CampaignResult:
    """Run `runs` dispersed runs of the scenario; results in run order whatever `jobs` is.

    runner: RunSpec -> RunObservation (picklable -- a top-level function, a functools.partial
    of one, or a campaign.isolated.MainThread -- if jobs > 1 or on a cluster).
    progress: callable(done, total) or None.
    out: the report folder; if given, every finished run is journaled there as it completes
    (campaign/journal.py) and the runs already journaled by an interrupted call of the same
    campaign are read back, not computed again (fresh=True: start over).
    scheduler / client: run on this dask.distributed scheduler (batch.executor.connect; a bad
    address is a UsageError) or client, instead of this process or a local pool of `jobs`.
    The graph engine installs signal handlers, which a dask worker's task threads may not:
    wrap it in campaign.isolated.MainThread there.
    journal_histories: also journal each run's history, if the runner gives one (for --rerun).
    """
    from ..batch.executor import cluster_workers, connect, map_unordered

    specs = scenario.runs(runs)
    by_index = {spec.index: spec for spec in specs}
    started = time.perf_counter()
    if scenario.base.fsw.kind != "external":  # a plug-in that cannot load: exit 2 before anything
        from ..fsw.loader import load_plugin_class

        load_plugin_class(scenario.base.fsw.plugin)
    journal = None
    own_client = client is None and scheduler is not None
    address = scheduler
    try:
        if own_client:  # an unreachable scheduler: exit 2 before --out is touched
            client = connect(scheduler, connect_timeout)
        if out is not None:
            from .journal import CampaignJournal
            from .provenance import campaign_fingerprint

            journal = CampaignJournal(out, campaign_fingerprint(scenario, runs, engine), runs).open(fresh)
        rows: dict = dict(journal.rows) if journal is not None else {}
        histories: dict = {}
        if journal is not None:
            for index in rows:
                history = journal.load_history(index)
                if history is not None:
                    histories[index] = history
        todo = [spec for spec in specs if spec.index not in rows]
        resumed = runs - len(todo)
        if client is not None:
            jobs = cluster_workers(client)
            address = scheduler or client.scheduler_info().get("address", "dask")
            where = address
        else:
            jobs = max(1, min(int(jobs), runs)) if runs else 1
            where = "local pool" if jobs > 1 and len(todo) > 1 else "in-process"
        if progress and resumed:
            progress(resumed, runs)
        calls = [(runner, spec) for spec in todo]
        for done, (index, observation) in enumerate(
            map_unordered(_run_one, calls, jobs, client, address), resumed + 1
        ):
            row = evaluate(by_index[index], observation, scenario.requirements)
            if journal is not None:
                journal.append(index, row, observation.history if journal_histories else None)
            rows[index] = row
            if observation.history is not None:
                histories[index] = observation.history
            if progress:
                progress(done, runs)
    finally:
        if journal is not None:
            journal.close()
        if own_client and client is not None:
            try:
                client.close()
            except Exception:  # best effort on the way out
                pass
    wall = time.perf_counter() - started
    ordered = [rows[spec.index] for spec in specs]
    return CampaignResult(
        scenario, ordered, engine, jobs, wall, histories, computed=len(todo), resumed=resumed, where=where
    )


def default_jobs() -> int:
    return max(1, os.cpu_count() or 1)


def observation_as_dict(observation: RunObservation) -> dict:
    return asdict(observation)
