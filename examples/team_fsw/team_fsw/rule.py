"""The team's deploy rule, as a siad-sim flight-software plug-in.

- SIAD: when the sensed Mach is at most `siad_mach` (5.0) on `siad_ticks` (2) consecutive ticks
  with a fresh, valid Mach.
- Parachute: when the sensed Mach is below `mach_max` (2.2) and the sensed |alpha| stayed below
  `alpha_max_deg` (6 deg) over the last `window_s` (1 s) -- every valid alpha sample of that
  second, which must be covered by samples (the rule does not open blind).

Parameters come from the scenario (`deploy_logic: {plugin: team_fsw.rule:TeamRule, params:
{...}}`) or, in the team's node, from its ROS parameters.
"""

from __future__ import annotations

from collections import deque

from siad_sim_nodes.fsw import Command, DeployLogic, Sample, Status

DEFAULTS = {"siad_mach": 5.0, "siad_ticks": 2, "mach_max": 2.2, "alpha_max_deg": 6.0, "window_s": 1.0}


class TeamRule(DeployLogic):
    def __init__(self, params: dict) -> None:
        unknown = sorted(set(params) - set(DEFAULTS))
        if unknown:
            raise ValueError(f"unknown parameter {unknown[0]!r}; accepted are {', '.join(DEFAULTS)}")
        super().__init__({**DEFAULTS, **params})
        p = self.params
        self.siad_mach = float(p["siad_mach"])
        self.siad_ticks = int(p["siad_ticks"])
        self.mach_max = float(p["mach_max"])
        self.alpha_max_deg = float(p["alpha_max_deg"])
        self.window_s = float(p["window_s"])
        if not (0.0 < self.window_s <= 10.0 and self.siad_ticks >= 1 and 0.0 < self.mach_max < self.siad_mach):
            raise ValueError("accepted are 0 < window_s <= 10, siad_ticks >= 1, 0 < mach_max < siad_mach")
        self.reset()

    def reset(self) -> None:
        self.state = "CRUISE"
        self.below = 0  # consecutive fresh ticks with Mach <= siad_mach
        self.alphas: deque = deque()  # (time, |alpha|) of valid samples over the last window_s

    def on_sample(self, sample: Sample) -> None:
        if sample.alpha_valid:
            self.alphas.append((sample.time_s, abs(sample.alpha_deg)))
        while self.alphas and self.alphas[0][0] < sample.time_s - self.window_s:
            self.alphas.popleft()

    def step(self, sample: Sample) -> list[Command]:
        if self.state == "CRUISE":
            if sample.fresh and sample.mach_valid:
                self.below = self.below + 1 if sample.mach <= self.siad_mach else 0
            if self.below >= self.siad_ticks:
                self.state = "SIAD_DEPLOYED"
                return [Command.siad(f"team_siad: sensed Mach {sample.mach:.3f} <= {self.siad_mach:g} "
                                     f"on {self.siad_ticks} ticks")]
        elif self.state == "SIAD_DEPLOYED" and sample.mach_valid and sample.mach < self.mach_max:
            covered = bool(self.alphas) and self.alphas[0][0] <= sample.time_s - self.window_s + 0.05
            peak = max((a for _, a in self.alphas), default=float("inf"))
            if covered and peak < self.alpha_max_deg:
                self.state = "CHUTE_DEPLOYED"
                return [Command.parachute(f"team_chute: sensed Mach {sample.mach:.3f} < {self.mach_max:g}, "
                                          f"|alpha| <= {peak:.2f} deg over {self.window_s:g} s")]
        return []

    def status(self) -> Status:
        return Status(state=self.state)
