"""The flight-software plug-in protocol: what a team implements to put its deploy logic in the loop.

    from siad_sim_nodes.fsw import Command, DeployLogic

    class TeamRule(DeployLogic):
        def __init__(self, params: dict):
            super().__init__(params)
            self.mach_max = float(params.get("mach_max", 2.2))

        def step(self, sample):                  # once per flight-software tick
            if sample.mach_valid and sample.mach < self.mach_max:
                return [Command.parachute(f"sensed Mach {sample.mach:.3f} < {self.mach_max}")]
            return []

Contract (docs/fsw_interface.md has the whole of it):
- `step(sample)` is called once per tick of the flight software (the scenario's
  `rates.deploy_logic_hz`, 20 Hz by default: every 5th lockstep step at 100 Hz), in step order,
  first at step 0. `sample` holds the newest air data delivered at or before the tick.
- It returns a list of `Command`s (usually empty). A command issued at tick k acts from step
  k + 1: the SIAD starts inflating at t_k, the parachute command ends the pitch model at t_k.
- Commands are latched: each kind at most once per run, and the parachute only after the
  SIAD. Anything else (a repeat, garbage, an exception, a tick that takes longer than
  `run.fsw_tick_timeout_s`) stops the run as a fault of the plug-in, named, with the recording
  kept.
- Optional hooks: `on_sample(sample)` sees every delivered sample (not only the newest per
  tick); `status()` returns a `Status` for telemetry; `reset()` prepares the same instance for
  a new run (without it, the host makes a new instance); `history()` and `faults()` give the
  state transitions and detected faults for the run's report.
- Units: Mach 1, angles deg, times s (the plug-in never sees radians).

The plug-in sees sensed values only, never truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any


class CommandKind(StrEnum):
    """The two commands of the contract (siad_msgs/msg/DeployCommand's SIAD_DEPLOY = 1,
    PARACHUTE_DEPLOY = 2)."""

    SIAD_DEPLOY = "SIAD_DEPLOY"
    PARACHUTE_DEPLOY = "PARACHUTE_DEPLOY"

    @property
    def code(self) -> int:
        return 1 if self is CommandKind.SIAD_DEPLOY else 2


MAX_REASON = 500
"""Characters of a command's reason (it travels in DeployCommand.reason and the reports)."""


@dataclass(frozen=True)
class Command:
    """A deployment command returned by `DeployLogic.step`; build it with `Command.siad(reason)`
    or `Command.parachute(reason)`. `reason` says why, in words (it is recorded); by convention it
    starts with a keyword and a colon (`alpha_guard: ...`), which campaign reports use as the
    trigger."""

    kind: CommandKind
    reason: str
    # what the decision was based on, if the plug-in wants to say (default: the tick's sample)
    sensed_mach: float | None = None
    sensed_alpha_deg: float | None = None
    sensed_alpha_envelope_deg: float | None = None

    @classmethod
    def siad(cls, reason: str, **sensed: float) -> Command:
        return cls(CommandKind.SIAD_DEPLOY, reason, **sensed)

    @classmethod
    def parachute(cls, reason: str, **sensed: float) -> Command:
        return cls(CommandKind.PARACHUTE_DEPLOY, reason, **sensed)


@dataclass(frozen=True)
class Sample:
    """What the flight software sees at one tick: the newest sensed air data.

    step, time_s: the tick's lockstep step k and sim time t_k = k dt (s).
    mach (1), alpha_deg (deg): the newest delivered values; NaN before the first delivery or
    when that delivery carried no valid value.
    mach_valid, alpha_valid: the newest delivery's validity flags (False before the first).
    fresh: a delivery arrived since the previous tick.
    sample_step: the step of that delivery (-1 before the first); sample_time_s: the sim time
    at which its measurement was taken (before the sensor latency), s.
    """

    step: int
    time_s: float
    mach: float
    alpha_deg: float
    mach_valid: bool
    alpha_valid: bool
    fresh: bool = True
    sample_step: int = -1
    sample_time_s: float = math.nan


@dataclass(frozen=True)
class Status:
    """Optional telemetry of a plug-in (`DeployLogic.status()`), published at every tick.

    state: the plug-in's state name; the built-in logic's names (CRUISE, SIAD_ARMED,
    SIAD_DEPLOYED, CHUTE_ARMED, CHUTE_DEPLOYED, SAFE) map to DeployLogicStatus.STATE_*, any
    other name to STATE_OTHER. fault: the latest detected fault, empty if none.
    sensed_alpha_envelope_deg: the plug-in's estimate of the alpha amplitude, deg (NaN if none).
    sensed_mach: the Mach the plug-in currently trusts (None: the newest sample's).
    input_stale: the plug-in considers its inputs stale.
    """

    state: str = ""
    fault: str = ""
    sensed_alpha_envelope_deg: float = math.nan
    sensed_mach: float | None = None
    input_stale: bool = False


class DeployLogic:
    """Base class of a flight-software plug-in (see the module docstring).

    The constructor takes `params`, the plug-in's own parameters from the scenario
    (`deploy_logic: {plugin: SPEC, params: {...}}`); raise ValueError (or any exception) with a
    one-line message for a bad one: the run then ends before it starts, with exit status 2.
    """

    def __init__(self, params: dict[str, Any]) -> None:
        self.params = dict(params)

    def step(self, sample: Sample) -> list[Command]:
        """One tick: the commands to issue now (usually none)."""
        raise NotImplementedError(f"{type(self).__name__}.step(sample) is not implemented")

    def on_sample(self, sample: Sample) -> None:
        """Every delivered sample, in order, before the tick that follows it (optional)."""

    def status(self) -> Status:
        """Telemetry for DeployLogicStatus (optional)."""
        return Status()
