"""The paper's sweeps (Figs. 10-13) with the reference integrators: the values of each figure.

A sweep runs one case per (SIAD, value) pair and reports M_alpha=10 for each. The sweep
parameters themselves are defined once, in batch.cases.PARAMETERS.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

from ..batch.cases import sweep_cases
from ..core import CaseConfig, run_case

FIGURE_VALUES = {
    "cmq-max": [0.18, 0.3, 0.45, 0.6, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5, 2.7],
    "cmq-scale": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
    "cmq-dmach": [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5],
    "cmq-dalpha": [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0],
}


@dataclass(frozen=True)
class SweepPoint:
    parameter: str
    value: float
    siad: str
    mach_alpha_10: float | None
    time_alpha_10_s: float | None
    mach_final: float
    mach_alpha_10_envelope: float | None = None

    def as_dict(self) -> dict:
        return {
            "parameter": self.parameter,
            "value": self.value,
            "siad": self.siad,
            "mach_alpha_10": self.mach_alpha_10,
            "time_alpha_10_s": self.time_alpha_10_s,
            "mach_final": self.mach_final,
            "mach_alpha_10_envelope": self.mach_alpha_10_envelope,
        }


def run_sweep(
    parameter: str,
    values,
    siads=("isotensoid", "tension_cone"),
    base: CaseConfig | None = None,
    progress=None,
) -> list[SweepPoint]:
    """Run every case of the sweep with the reference integrators."""
    points = []
    cases = sweep_cases(parameter, values, siads, base)
    for index, (_siad, value, config) in enumerate(cases):
        result = run_case(config)
        summary = result.summary()
        points.append(
            SweepPoint(
                parameter,
                float(value),
                summary["siad"],
                summary["mach_alpha_10"],
                summary["time_alpha_10_s"],
                summary["mach_final"],
                summary["mach_alpha_10_envelope"],
            )
        )
        if progress:
            progress(index + 1, len(cases))
    return points


def to_csv(points: list[SweepPoint]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(SweepPoint.__dataclass_fields__))
    writer.writeheader()
    for point in points:
        writer.writerow({k: ("" if v is None else v) for k, v in point.as_dict().items()})
    return buffer.getvalue()
