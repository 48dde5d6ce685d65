#!/usr/bin/env python3
"""Calibration of the reconstructed tables against every statement of the paper.

`python tools/calibrate.py` scores the packaged tables (the parameters in
siad_sim_nodes/core/reconstruction.py) against the constraints below and prints the
constraint table of docs/calibration.md (`--markdown`); `--search` scans the free
parameters that the constraints pin (the SIAD C_m_alpha levels and the C_mq shoulder)
and prints the admissible ranges of the free parameters that `siad-sim uq` varies. It
changes nothing on disk.

The constraints are the paper's own statements (physics notes, "Given by the paper"),
each with a tolerance that says how it is read:

quantitative
  nominal_iso, nominal_tc   M_alpha=10 = 2.37 / 2.15: the envelope figure of merit within
                            0.04 and the instantaneous one within 0.06. The paper's number is
                            an instantaneous value, which jumps by half a cycle (0.05-0.06
                            Mach at the crossing) when a peak passes 10 deg; no reconstruction
                            can be expected to reproduce the paper's phase, so the
                            instantaneous tolerance is one such step and the continuous
                            envelope value (which also moves by +-0.02 with the oscillation
                            phase at deployment, docs/calibration.md) must be within 0.04
  cap_1.5                   "little benefit" above C_mq,max = 1.5: M_alpha=10 within 0.1 of
                            nominal for caps 1.5 and 2.0, both SIADs
  murman_0.18               tension cone with C_mq,max = 0.18 below 10 deg until subsonic:
                            M_alpha=10 < 1 or never
  delta_mach                M_alpha=10 lower by "very near" Delta Mach: within 20 % of
                            Delta Mach for 0.5 and 1.0, both SIADs
  delta_alpha               larger Delta alpha, lower M_alpha=10: non-increasing over
                            0, 0.5, ..., 4 deg within 0.01 (the sawtooth), both SIADs
  lambda                    scaling behaves like capping: non-decreasing in lambda within 0.01
  tc_below_iso              the tension cone reaches 10 deg at a lower Mach than the
                            isotensoid at every swept value of the four parameterizations
qualitative
  frequency_ratio           "the isotensoid may oscillate at a slightly higher frequency":
                            omega_iso / omega_tc at Mach 5, inflated, in (1, 1.30]
  similar_cycles            "both SIADs will reach 10 deg in a similar number of cycles":
                            cycles from Mach 2.8 to the crossing, integral of omega_n dt / 2 pi,
                            within 15 % of each other
  restoring_moment          "the static restoring moment is stronger for the isotensoid": the
                            moment q S d C_m_alpha (coefficient read as referenced to each
                            configuration's own S and d, as Eq. 4 uses it) larger for iso
  restoring_coefficient     the same statement read on the coefficient C_m_alpha itself (iso
                            more negative): reported, see docs/calibration.md
  iso_damps_faster          "the isotensoid is quicker to damp out the initial oscillation":
                            smaller harmonic amplitude at Mach 2.8
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "siad_sim_nodes"))

from siad_sim_nodes.batch.engine import run_batch  # noqa: E402
from siad_sim_nodes.batch.trajectory import integrate_flight  # noqa: E402
from siad_sim_nodes.core import CaseConfig, DampingParameterization  # noqa: E402
from siad_sim_nodes.core.pitch import harmonic_envelope  # noqa: E402
from siad_sim_nodes.core.reconstruction import TableVariant  # noqa: E402
from siad_sim_nodes.core.simulation import build_vehicle  # noqa: E402

SIADS = ("isotensoid", "tension_cone")
SWEEPS = {
    "cmq_max": [0.18, 0.3, 0.45, 0.6, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5, 2.7],
    "scale": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
    "delta_mach": [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5],
    "delta_alpha_deg": [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0],
}
PAPER = {"isotensoid": 2.37, "tension_cone": 2.15}
TOLERANCE = {
    "nominal": 0.06,
    "nominal_envelope": 0.04,
    "cap": 0.1,
    "delta_mach_relative": 0.2,
    "monotone": 0.01,
    "frequency_ratio": 1.30,
    "cycles_relative": 0.15,
}


@dataclass
class Check:
    name: str
    statement: str
    tolerance: str
    value: str
    ok: bool


def variants(candidate: dict | None) -> dict[str, TableVariant]:
    """Per SIAD: the TableVariant of a candidate (factors on the packaged parameters)."""
    c = candidate or {}
    common = {k: c[k] for k in ("cmq_shoulder_scale", "cmq_edge_scale", "cmq_core_width_scale") if k in c}
    return {
        "isotensoid": TableVariant(siad_cm_alpha_scale=c.get("iso_cm_alpha_scale", 1.0), **common),
        "tension_cone": TableVariant(siad_cm_alpha_scale=c.get("tc_cm_alpha_scale", 1.0), **common),
    }


def evaluate(candidate: dict | None = None) -> tuple[list[Check], dict]:
    """Every constraint for a candidate (None: the packaged tables)."""
    var = variants(candidate)
    cases, labels = [], []
    for siad in SIADS:
        for name, values in SWEEPS.items():
            for value in values:
                damping = DampingParameterization(**{name: value})
                config = CaseConfig(siad=siad, damping=damping, tables=var[siad])
                cases.append(config)
                labels.append((siad, name, value))
        cases.append(CaseConfig(siad=siad, tables=var[siad]))
        labels.append((siad, "nominal", 0.0))
    results = run_batch(cases)
    m = {lab: r.mach_alpha_limit for lab, r in zip(labels, results)}
    env = {lab: r.mach_alpha_limit_envelope for lab, r in zip(labels, results)}
    nominal = {s: m[(s, "nominal", 0.0)] for s in SIADS}
    facts = {"nominal": nominal, "nominal_envelope": {s: env[(s, "nominal", 0.0)] for s in SIADS}}
    checks: list[Check] = []

    def fmt(x):
        return "never" if x is None else f"{x:.3f}"

    for s, short in (("isotensoid", "iso"), ("tension_cone", "tc")):
        envelope = env[(s, "nominal", 0.0)]
        ok = (
            nominal[s] is not None
            and envelope is not None
            and abs(nominal[s] - PAPER[s]) <= TOLERANCE["nominal"]
            and abs(envelope - PAPER[s]) <= TOLERANCE["nominal_envelope"]
        )
        checks.append(
            Check(
                f"nominal_{short}",
                f"M_alpha=10 = {PAPER[s]} ({s.replace('_', ' ')})",
                f"envelope +-{TOLERANCE['nominal_envelope']}, instantaneous +-{TOLERANCE['nominal']}",
                f"{fmt(envelope)} envelope, {fmt(nominal[s])} instantaneous",
                ok,
            )
        )
    worst_cap = 0.0
    for s in SIADS:
        for cap in (1.5, 2.0):
            x = m[(s, "cmq_max", cap)]
            worst_cap = max(worst_cap, math.inf if x is None else abs(x - nominal[s]))
    checks.append(
        Check(
            "cap_1.5",
            "little benefit from C_mq,max above 1.5",
            f"|dM| <= {TOLERANCE['cap']} (caps 1.5, 2.0)",
            f"max |dM| {worst_cap:.3f}",
            worst_cap <= TOLERANCE["cap"],
        )
    )
    murman = m[("tension_cone", "cmq_max", 0.18)]
    checks.append(
        Check(
            "murman_0.18",
            "tension cone, C_mq,max = 0.18: below 10 deg until subsonic",
            "M_alpha=10 < 1 or never",
            fmt(murman),
            murman is None or murman < 1.0,
        )
    )
    worst_dm, text = 0.0, []
    for s in SIADS:
        for dm in (0.5, 1.0):
            x = m[(s, "delta_mach", dm)]
            drop = math.inf if x is None or nominal[s] is None else nominal[s] - x
            worst_dm = max(worst_dm, abs(drop - dm) / dm)
            text.append(f"{drop:.3f}")
    checks.append(
        Check(
            "delta_mach",
            "M_alpha=10 falls by very near Delta Mach (0.5, 1.0)",
            f"within {TOLERANCE['delta_mach_relative']:.0%} of Delta Mach",
            "drops iso " + "/".join(text[:2]) + ", tc " + "/".join(text[2:]),
            worst_dm <= TOLERANCE["delta_mach_relative"],
        )
    )
    for name, key, sign, statement in (
        ("delta_alpha", "delta_alpha_deg", -1.0, "larger Delta alpha, lower M_alpha=10"),
        ("lambda", "scale", 1.0, "M_alpha=10 non-decreasing in lambda (like capping)"),
    ):
        worst = 0.0
        for s in SIADS:
            series = [m[(s, key, v)] if m[(s, key, v)] is not None else 0.0 for v in SWEEPS[key]]
            steps = np.diff(series) * sign  # positive = the stated direction
            worst = max(worst, float(-np.min(steps)) if steps.size else 0.0)
        checks.append(
            Check(
                name,
                statement,
                f"against the trend by <= {TOLERANCE['monotone']}",
                f"largest step against the trend {max(worst, 0.0):.3f}",
                worst <= TOLERANCE["monotone"],
            )
        )
    violations = []
    for name, values in SWEEPS.items():
        for v in values:
            a, b = m[("isotensoid", name, v)], m[("tension_cone", name, v)]
            if b is not None and (a is None or b >= a):
                violations.append(f"{name}={v}")
    checks.append(
        Check(
            "tc_below_iso",
            "tension cone below the isotensoid at every swept value",
            "all 37 values",
            "holds" if not violations else "fails at " + ", ".join(violations),
            not violations,
        )
    )
    # qualitative: frequency, cycles, moment, damping after deployment
    ratio, moment_ratio, coefficient = frequency_facts(var)
    facts["frequency_ratio"] = ratio
    checks.append(
        Check(
            "frequency_ratio",
            "isotensoid: slightly higher frequency (Mach 5, inflated)",
            f"1 < omega_iso / omega_tc <= {TOLERANCE['frequency_ratio']:.2f}",
            f"{ratio:.3f}",
            1.0 < ratio <= TOLERANCE["frequency_ratio"],
        )
    )
    cycles, amplitude = cycle_facts(var, nominal)
    facts["cycles"], facts["amplitude_2_8_deg"] = cycles, amplitude
    if cycles["isotensoid"] is not None and cycles["tension_cone"] is not None:
        spread = abs(cycles["isotensoid"] / cycles["tension_cone"] - 1.0)
        value = f"iso {cycles['isotensoid']:.2f}, tc {cycles['tension_cone']:.2f} (ratio {1 + spread:.2f})"
    else:
        spread, value = math.inf, "no crossing"
    checks.append(
        Check(
            "similar_cycles",
            "similar number of cycles from Mach 2.8 to 10 deg",
            f"within {TOLERANCE['cycles_relative']:.0%}",
            value,
            spread <= TOLERANCE["cycles_relative"],
        )
    )
    checks.append(
        Check(
            "restoring_moment",
            "static restoring moment stronger for the isotensoid (q S d C_m_alpha)",
            "ratio iso / tc > 1",
            f"{moment_ratio:.3f}",
            moment_ratio > 1.0,
        )
    )
    checks.append(
        Check(
            "restoring_coefficient",
            "the same, read on C_m_alpha itself (each referenced to its own S, d)",
            "C_m_alpha,iso / C_m_alpha,tc > 1",
            f"{coefficient:.3f}",
            coefficient > 1.0,
        )
    )
    checks.append(
        Check(
            "iso_damps_faster",
            "isotensoid quicker to damp the initial oscillation",
            "smaller amplitude at Mach 2.8",
            f"iso {amplitude['isotensoid']:.4f} deg, tc {amplitude['tension_cone']:.4f} deg",
            amplitude["isotensoid"] < amplitude["tension_cone"],
        )
    )
    return checks, facts


def frequency_facts(var: dict[str, TableVariant]) -> tuple[float, float, float]:
    """(omega_iso / omega_tc, moment ratio, coefficient ratio) of the inflated SIADs at Mach 5."""
    q = {}
    coefficient = {}
    for s in SIADS:
        vehicle = build_vehicle(CaseConfig(siad=s, tables=var[s]))
        aero = vehicle.aero_state(5.0, 1.0)
        q[s] = -aero.reference_area * aero.reference_diameter * aero.cm_alpha  # moment per q
        coefficient[s] = aero.cm_alpha
        q[s] = (q[s], aero.iyy)
    ratio = math.sqrt(
        (q["isotensoid"][0] / q["isotensoid"][1]) / (q["tension_cone"][0] / q["tension_cone"][1])
    )
    moment = q["isotensoid"][0] / q["tension_cone"][0]
    return ratio, moment, coefficient["isotensoid"] / coefficient["tension_cone"]


def cycle_facts(var: dict[str, TableVariant], nominal: dict) -> tuple[dict, dict]:
    """Cycles from Mach 2.8 to the crossing (integral of omega_n dt / 2 pi) and the harmonic
    amplitude at Mach 2.8 (deg), per SIAD, nominal damping."""
    cycles, amplitude = {}, {}
    for s in SIADS:
        config = CaseConfig(siad=s, tables=var[s])
        group = integrate_flight(config)
        result = run_batch([config], histories=True)[0]
        i28 = int(np.searchsorted(-group.mach, -2.8))
        omega = np.sqrt(np.maximum(group.stiffness, 0.0))
        if result.time_alpha_limit is None:
            cycles[s] = None
        else:
            j = int(np.searchsorted(group.time, result.time_alpha_limit))
            cycles[s] = float(np.trapezoid(omega[i28:j], group.time[i28:j]) / (2 * math.pi))
        alpha = np.radians(result.alpha_deg[i28])
        rate = np.radians(result.alpha_dot_deg[i28])
        amplitude[s] = math.degrees(harmonic_envelope(float(alpha), float(rate), float(group.stiffness[i28])))
    return cycles, amplitude


def table(checks: list[Check]) -> str:
    lines = ["| constraint | paper's statement | tolerance | value | holds |", "|---|---|---|---|---|"]
    for c in checks:
        cells = [c.name, c.statement, c.tolerance, c.value, "yes" if c.ok else "NO"]
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines)


def admissible_ranges(steps: dict[str, list[float]]) -> dict[str, tuple[float, float]]:
    """One at a time, the interval around 1 of each uq table factor over which every
    constraint that the packaged tables meet still holds (factors on the packaged
    parameters): walking out from 1 on the given grid until the first value that breaks one."""
    base = {c.name for c in evaluate()[0] if c.ok}
    out = {}
    for name, values in steps.items():

        def holds(v, name=name):
            candidate = {name: v}
            if name == "siad_cm_alpha_scale":
                candidate = {"iso_cm_alpha_scale": v, "tc_cm_alpha_scale": v}
            checks, _ = evaluate(candidate)
            broken = sorted(base - {c.name for c in checks if c.ok})
            print(f"  {name} = {v}: {'holds' if not broken else 'breaks ' + ', '.join(broken)}", flush=True)
            return not broken

        lower = [v for v in sorted(values) if v < 1.0][::-1]
        upper = [v for v in sorted(values) if v > 1.0]
        lo = hi = 1.0
        for v in lower:
            if not holds(v):
                break
            lo = v
        for v in upper:
            if not holds(v):
                break
            hi = v
        out[name] = (lo, hi)
        print(f"{name}: admissible [{lo}, {hi}]", flush=True)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print the constraint table")
    parser.add_argument("--ranges", action="store_true", help="admissible ranges of the uq table factors")
    parser.add_argument(
        "--candidate",
        default="",
        metavar="K=V,...",
        help="factors on the packaged parameters, e.g. iso_cm_alpha_scale=0.7,cmq_shoulder_scale=1.02",
    )
    args = parser.parse_args(argv)
    candidate = {k: float(v) for k, v in (item.split("=") for item in args.candidate.split(",") if item)}
    checks, facts = evaluate(candidate or None)
    print(table(checks))
    print(f"\nfacts: {facts}")
    if args.ranges:
        admissible_ranges(
            {
                "cmq_shoulder_scale": [
                    0.94,
                    0.95,
                    0.96,
                    0.97,
                    0.98,
                    0.99,
                    1.0,
                    1.01,
                    1.02,
                    1.03,
                    1.04,
                    1.05,
                    1.06,
                ],
                "cmq_edge_scale": [0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.25, 1.3],
                "cmq_core_width_scale": [0.33, 0.5, 0.67, 0.83, 1.0, 1.33, 1.67, 2.0, 2.5, 3.0],
                "siad_cm_alpha_scale": [0.9, 0.92, 0.94, 0.96, 0.98, 1.0, 1.02, 1.04, 1.06, 1.08, 1.1],
            }
        )
    return 0 if all(c.ok for c in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
