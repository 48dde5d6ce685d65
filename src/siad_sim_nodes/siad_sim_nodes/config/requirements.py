"""Campaign requirements: what a run must satisfy to pass, read from YAML.

    requirements:
      parachute_commanded: true                  # the parachute must be commanded before the run ends
      chute_alpha_max_deg: 10.0                  # |alpha_true| at the parachute command <= this
      chute_mach_window: {min: 1.1, max: 2.6}    # true Mach at the parachute command inside
      siad_mach: {target: 5.0, tolerance: 0.05}  # |true Mach at the SIAD command - target| <= tolerance

All keys are optional, but at least one is required. Requirements judge truth
at the command steps (the deploy logic never sees truth; the campaign does).
A requirement on a command that was never issued fails.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigurationError
from .values import mapping, number

KEYS = ("parachute_commanded", "chute_alpha_max_deg", "chute_mach_window", "siad_mach")


@dataclass(frozen=True)
class Requirements:
    parachute_commanded: bool = True
    chute_alpha_max_deg: float | None = None
    chute_mach_min: float | None = None
    chute_mach_max: float | None = None
    siad_mach_target: float | None = None
    siad_mach_tolerance: float | None = None

    def describe(self) -> list[str]:
        out = []
        if self.parachute_commanded:
            out.append("parachute commanded before the end of the run")
        if self.chute_alpha_max_deg is not None:
            out.append(f"|alpha_true| <= {self.chute_alpha_max_deg:g} deg at the parachute command")
        if self.chute_mach_min is not None:
            out.append(
                f"true Mach in [{self.chute_mach_min:g}, {self.chute_mach_max:g}] at the parachute command"
            )
        if self.siad_mach_target is not None:
            out.append(
                f"|true Mach - {self.siad_mach_target:g}| <= {self.siad_mach_tolerance:g} at the SIAD command"
            )
        return out

    def evaluate(self, row: dict) -> list[str]:
        """Failed requirements of one run (empty: passed). row: a RunResult.as_row()."""
        failures = []
        chute = row.get("chute_time_s") is not None
        if self.parachute_commanded and not chute:
            failures.append("parachute_commanded")
        if self.chute_alpha_max_deg is not None:
            alpha = row.get("chute_true_alpha_deg")
            if alpha is None or not alpha <= self.chute_alpha_max_deg:
                failures.append("chute_alpha_max_deg")
        if self.chute_mach_min is not None:
            mach = row.get("chute_true_mach")
            if mach is None or not self.chute_mach_min <= mach <= self.chute_mach_max:
                failures.append("chute_mach_window")
        if self.siad_mach_target is not None:
            mach = row.get("siad_true_mach")
            if mach is None or not abs(mach - self.siad_mach_target) <= self.siad_mach_tolerance:
                failures.append("siad_mach")
        return failures


def parse_requirements(value) -> Requirements:
    data = mapping(value, "requirements", KEYS)
    if not data:
        raise ConfigurationError(f"requirements: empty; accepted keys are {', '.join(KEYS)}")
    kwargs = {}
    if "parachute_commanded" in data:
        flag = data["parachute_commanded"]
        if not isinstance(flag, bool):
            raise ConfigurationError(f"requirements.parachute_commanded={flag!r}: accepted are true, false")
        kwargs["parachute_commanded"] = flag
    else:
        kwargs["parachute_commanded"] = False
    if "chute_alpha_max_deg" in data:
        kwargs["chute_alpha_max_deg"] = number(
            data["chute_alpha_max_deg"], "requirements.chute_alpha_max_deg", 0.0, 90.0, low_open=True
        )
    if "chute_mach_window" in data:
        key = "requirements.chute_mach_window"
        window = mapping(data["chute_mach_window"], key, ("min", "max"))
        for name in ("min", "max"):
            if name not in window:
                raise ConfigurationError(f"{key}.{name}: missing; accepted is {{min: M1, max: M2}}")
        low = number(window["min"], f"{key}.min", 0.0)
        high = number(window["max"], f"{key}.max", 0.0)
        if low > high:
            raise ConfigurationError(f"{key}: min={low:g} > max={high:g}; accepted is min <= max")
        kwargs["chute_mach_min"], kwargs["chute_mach_max"] = low, high
    if "siad_mach" in data:
        key = "requirements.siad_mach"
        siad = mapping(data["siad_mach"], key, ("target", "tolerance"))
        for name in ("target", "tolerance"):
            if name not in siad:
                raise ConfigurationError(f"{key}.{name}: missing; accepted is {{target: M, tolerance: DM}}")
        kwargs["siad_mach_target"] = number(siad["target"], f"{key}.target", 0.0, 10.0, low_open=True)
        kwargs["siad_mach_tolerance"] = number(siad["tolerance"], f"{key}.tolerance", 0.0)
    return Requirements(**kwargs)
