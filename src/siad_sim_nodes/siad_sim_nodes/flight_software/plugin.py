"""The built-in deploy logic as a plug-in of the flight-software protocol (`deploy_logic.plugin:
builtin`, the default): a DeployLogic that wraps DeployStateMachine through its public methods
only, so that it runs in every engine exactly like a team's plug-in does.

Its params are DeployLogicParameters' fields (the schema's deploy_logic.* keys, plus
logic_rate_hz and physics_dt, which the host passes since the built-in logic's staleness and
persistence checks are stated in them).
"""

from __future__ import annotations

import math
from typing import Any

from ..core.sensors import SensedAirData
from ..fsw.protocol import Command, DeployLogic, Sample, Status
from .deploy_logic import DEG, CommandType, DeployLogicParameters, DeployStateMachine


class BuiltinDeployLogic(DeployLogic):
    """flight_software.deploy_logic.DeployStateMachine behind the plug-in protocol."""

    def __init__(self, params: dict[str, Any]) -> None:
        super().__init__(params)
        self.parameters = DeployLogicParameters.from_parameters(dict(params))
        self.machine = DeployStateMachine(self.parameters)

    def reset(self) -> None:
        self.machine = DeployStateMachine(self.parameters)

    def on_sample(self, sample: Sample) -> None:
        self.machine.on_air_data(
            SensedAirData(
                sample.sample_step,
                sample.time_s,
                sample.mach,
                sample.mach_valid,
                sample.alpha_deg * DEG,
                sample.alpha_valid,
                sample.sample_time_s,
            )
        )

    def step(self, sample: Sample) -> list[Command]:
        out = []
        for issued in self.machine.update(sample.step, sample.time_s):
            build = Command.siad if issued.command == CommandType.SIAD_DEPLOY else Command.parachute
            out.append(
                build(
                    issued.reason,
                    sensed_mach=issued.sensed_mach,
                    sensed_alpha_deg=issued.sensed_alpha / DEG,
                    sensed_alpha_envelope_deg=issued.sensed_alpha_envelope / DEG,
                )
            )
        return out

    def status(self) -> Status:
        status = self.machine.status()
        envelope = status.sensed_alpha_envelope
        return Status(
            state=status.state,
            fault=status.fault,
            sensed_alpha_envelope_deg=envelope / DEG if math.isfinite(envelope) else math.nan,
            sensed_mach=status.sensed_mach,
            input_stale=status.input_stale,
        )

    def history(self) -> list[tuple[int, float, str]]:
        return [(t.step, t.time, t.state) for t in self.machine.history]

    def faults(self) -> list[str]:
        return list(self.machine.faults)
