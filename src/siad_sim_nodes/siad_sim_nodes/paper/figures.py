"""Regenerate the paper's figures and a results table: `siad-sim paper --out DIR`.

Outside the physics core (it imports matplotlib, Agg backend). Every number comes from the
core: run_case for the time histories, sweeps.run_sweep for Figs. 10-13 (values
sweeps.FIGURE_VALUES unless `values` says otherwise) and validation.solve_numerically for
Fig. 6. The cases run in a process pool (2 workers by default); the figures are drawn in
the calling process.

Files written to out_dir:

    fig05_composite_cmq.png   composite aeroshell C_mq(Mach, alpha) (paper Fig. 5)
    fig06_cauchy_euler.png    numeric vs analytic Cauchy-Euler, three C_mq (Fig. 6)
    fig07_aeroshell_alpha.png aeroshell-only alpha(t), Mach lines (Fig. 7)
    fig09_nominal_alpha.png   tension cone (left) and isotensoid (right), nominal (Fig. 9)
    fig10_cmq_cap.png ... fig13_cmq_dalpha.png
                              M_alpha=10 vs the parameter (left) and the example modified
                              C_mq surface (right): cap 0.6, lambda 0.5, Delta Mach 1.0,
                              Delta alpha 1.0 deg, as in the paper (Figs. 10-13)
    results.md, results.csv   the paper's numbers and statements beside ours
"""

from __future__ import annotations

import csv
import io
import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..batch.cases import PARAMETERS
from ..core import CaseConfig, DampingParameterization, run_case
from ..core.damping import PitchDampingModel
from ..core.pitch import pitch_terms
from ..core.simulation import build_vehicle
from ..core.validation import BallisticRangeProblem, solve_numerically
from .sweeps import FIGURE_VALUES, run_sweep

PAPER_NOMINAL = {"isotensoid": 2.37, "tension_cone": 2.15}
SIAD_LABEL = {"isotensoid": "isotensoid", "tension_cone": "tension cone", None: "aeroshell only"}
SIAD_COLOR = {"isotensoid": "#1f77b4", "tension_cone": "#d62728", None: "#2b2b2b"}

# Fig. 6: the ballistic-range shot used throughout siad-sim's validation (the paper's
# Ref. 15 parameters are not public); C_mq values as in the paper's three curves.
CAUCHY_EULER_SHOT = dict(
    mass=0.08,
    iyy=1.0e-5,
    diameter=0.05,
    density=1.2,
    ca=1.6,
    cm_alpha=-0.15,
    v0=850.0,
    v1=425.0,
    alpha0_deg=5.0,
)
CAUCHY_EULER_CMQ = (-0.5, 0.0, 0.2)

# The example surfaces of the right-hand panels, as in the paper's Figs. 10-13.
FIGURES = {
    # parameter: (file, x label, example, example title, plotted |alpha| and Mach window,
    #             C_mq level of the dashed nominal contour, or None)
    "cmq-max": (
        "fig10_cmq_cap.png",
        r"$C_{mq,max}$",
        DampingParameterization(cmq_max=0.6),
        r"capped at $C_{mq,max}$ = 0.6",
        20.0,
        (0.5, 6.5),
        0.6,
    ),
    "cmq-scale": (
        "fig11_cmq_scale.png",
        r"scale factor $\lambda$",
        DampingParameterization(scale=0.5),
        r"scaled by $\lambda$ = 0.5",
        20.0,
        (0.5, 6.5),
        None,
    ),
    "cmq-dmach": (
        "fig12_cmq_dmach.png",
        r"$\Delta$Mach",
        DampingParameterization(delta_mach=1.0),
        r"shifted by $\Delta$Mach = 1.0",
        20.0,
        (0.5, 6.5),
        0.0,
    ),
    "cmq-dalpha": (
        "fig13_cmq_dalpha.png",
        r"$\Delta\alpha$ (deg)",
        DampingParameterization(delta_alpha_deg=1.0),
        r"shifted by $\Delta\alpha$ = 1.0 deg",
        4.0,
        (2.0, 3.2),
        1.75,
    ),
}
SIADS = ("isotensoid", "tension_cone")


# --- work done in the pool (top-level functions: picklable) --------------------------------


@dataclass
class History:
    siad: str | None
    time: np.ndarray
    mach: np.ndarray
    alpha_deg: np.ndarray
    envelope_deg: np.ndarray
    mach_alpha_10: float | None
    time_alpha_10: float | None
    deploy_time: float | None
    mach_alpha_10_envelope: float | None = None
    cycles_from_2_8: float | None = None  # integral of omega_n dt / 2 pi, Mach 2.8 to the crossing
    max_abs_alpha_deg: float = 0.0
    model_ranges: list | None = None  # CaseResult.model_range_report()


def _case(siad):
    result = run_case(CaseConfig(siad=siad))
    tr = result.trajectory
    omega = np.sqrt(np.maximum(pitch_terms(tr.density, tr.velocity, tr.aero).stiffness, 0.0))
    cycles = None
    if result.time_alpha_limit is not None:
        i28 = int(np.argmax(tr.mach <= 2.8))
        j = int(np.searchsorted(tr.time, result.time_alpha_limit))
        cycles = float(np.trapezoid(omega[i28:j], tr.time[i28:j]) / (2 * math.pi))
    return History(
        siad,
        result.time,
        result.mach,
        result.alpha_deg,
        result.alpha_envelope_deg,
        result.mach_alpha_limit,
        result.time_alpha_limit,
        result.trajectory.deploy_time,
        result.mach_alpha_limit_envelope,
        cycles,
        float(np.max(np.abs(result.alpha_deg))),
        result.model_range_report(),
    )


def _sweep_point(parameter, value, siad):
    return run_sweep(parameter, [value], [siad])[0]


def _validation(cmq):
    result = solve_numerically(BallisticRangeProblem(cmq=cmq, **CAUCHY_EULER_SHOT))
    step = max(1, result.time.size // 2000)  # 2000 points are plenty for a figure
    return (
        cmq,
        result.time[::step],
        result.alpha_numeric_deg[::step],
        result.alpha_analytic_deg[::step],
        result.max_abs_error_deg,
        result.cycles,
    )


def _run_all(values, workers, progress):
    """Every case of the paper in a process pool; returns (histories, sweeps, validations)."""
    jobs = [("case", (siad,)) for siad in ("isotensoid", "tension_cone", None)]
    jobs += [
        ("sweep", (parameter, float(v), siad))
        for parameter, vals in values.items()
        for siad in SIADS
        for v in vals
    ]
    jobs += [("validation", (cmq,)) for cmq in CAUCHY_EULER_CMQ]
    functions = {"case": _case, "sweep": _sweep_point, "validation": _validation}
    histories, sweeps, validations = {}, {p: [] for p in values}, []
    done = 0

    def collect(kind, result):
        nonlocal done
        if kind == "case":
            histories[result.siad] = result
        elif kind == "sweep":
            sweeps[result.parameter].append(result)
        else:
            validations.append(result)
        done += 1
        if progress:
            progress(done, len(jobs))

    if workers <= 1:
        for kind, args in jobs:
            collect(kind, functions[kind](*args))
    else:
        try:
            context = multiprocessing.get_context("fork")
        except ValueError:  # platforms without fork
            context = multiprocessing.get_context()
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            futures = [(kind, pool.submit(functions[kind], *args)) for kind, args in jobs]
            for kind, future in futures:
                collect(kind, future.result())
    for points in sweeps.values():
        points.sort(key=lambda p: (p.siad, p.value))
    validations.sort(key=lambda v: v[0])
    return histories, sweeps, validations


# --- figures -------------------------------------------------------------------------------


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "font.size": 10,
            "axes.titlesize": 11,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "savefig.dpi": 150,
            "figure.dpi": 100,
            "legend.fontsize": 9,
        }
    )
    return plt


def _cmq_norm():
    from matplotlib.colors import TwoSlopeNorm

    return TwoSlopeNorm(vmin=-0.5, vcenter=0.0, vmax=2.7)


def _surface(ax, mach, alpha_deg, values, alpha_max, title, reference=None, level=0.0, mach_range=None):
    """Filled contours of C_mq over (Mach, alpha), mirrored to negative alpha; C_mq = 0 bold;
    `reference` (same grid) drawn as a dashed contour at `level`."""
    alpha = np.concatenate([-alpha_deg[:0:-1], alpha_deg])
    keep = np.abs(alpha) <= alpha_max + 1e-9

    def mirror(v):
        return np.concatenate([v[:, :0:-1], v], axis=1)[:, keep].T

    levels = np.concatenate([np.linspace(-0.5, 0.0, 6), np.linspace(0.25, 2.75, 11)])
    filled = ax.contourf(
        mach, alpha[keep], mirror(values), levels=levels, cmap="RdBu_r", norm=_cmq_norm(), extend="both"
    )
    ax.contour(mach, alpha[keep], mirror(values), levels=[0.0], colors="k", linewidths=1.2)
    if reference is not None:
        ax.contour(
            mach, alpha[keep], mirror(reference), levels=[level], colors="k", linewidths=0.9, linestyles="--"
        )
    ax.set_xlabel("Mach number")
    ax.set_ylabel(r"angle of attack $\alpha$ (deg)")
    ax.set_title(title)
    ax.set_xlim(*(mach_range or (mach[0], mach[-1])))
    ax.grid(False)
    return filled


def _colorbar(fig, filled, ax):
    bar = fig.colorbar(filled, ax=ax, pad=0.02)
    bar.set_label(r"$C_{m_q} + C_{m_{\dot\alpha}}$   (> 0: unstable)")
    bar.set_ticks([-0.5, -0.25, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    return bar


def _mach_lines(ax, history, step=0.5):
    """Vertical lines where Mach crosses integer and half values, labelled on a top axis
    (half values only where they do not crowd the integer labels)."""
    mach, time = history.mach, history.time
    marks = np.arange(math.floor(mach[0] / step) * step, mach[-1], -step)
    marks = marks[(marks <= mach[0] + 1e-9) & (marks >= mach[-1])]
    times = np.interp(-marks, -mach, time)
    integer = np.abs(marks - np.round(marks)) < 1e-9
    for t, whole in zip(times, integer):
        ax.axvline(t, color="0.55", lw=0.8 if whole else 0.5, ls="-" if whole else ":", zorder=0)
    span = ax.get_xlim()[1] - ax.get_xlim()[0]
    kept = list(times[integer])
    for t in times[~integer]:
        if all(abs(t - k) > 0.035 * span for k in kept):
            kept.append(t)
    labelled = sorted(kept)
    top = ax.twiny()
    top.set_xlim(ax.get_xlim())
    top.set_xticks(labelled)
    top.set_xticklabels([f"{marks[np.argmin(np.abs(times - t))]:g}" for t in labelled], fontsize=8)
    top.set_xlabel("Mach number", fontsize=9)
    top.grid(False)
    return top


def fig05(plt, path, model):
    mach = model.table.mach
    fig, ax = plt.subplots(figsize=(8.0, 4.6), layout="constrained")
    filled = _surface(
        ax,
        mach,
        model.alpha_grid_deg,
        model.table.values,
        25.0,
        "Composite aeroshell pitch damping (reconstructed MSL form, cf. paper Fig. 5)",
    )
    _colorbar(fig, filled, ax)
    ax.annotate(
        "stable: -0.46 at Mach 2.8,\n-0.40 at Mach 6.5",
        xy=(4.6, 12),
        ha="center",
        fontsize=9,
        bbox=dict(boxstyle="round", fc="white", alpha=0.8),
    )
    ax.annotate(
        "unstable band: +2.7 at\n"
        r"$\alpha$ = 0 just below Mach 2.8,"
        "\n"
        "weaker and wider as Mach falls",
        xy=(2.79, 0.0),
        xytext=(1.45, 16.5),
        fontsize=9,
        ha="center",
        arrowprops=dict(arrowstyle="->", lw=0.8),
        bbox=dict(boxstyle="round", fc="white", alpha=0.8),
    )
    fig.savefig(path)
    plt.close(fig)


def fig06(plt, path, validations):
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.8), sharey=True, layout="constrained")
    for ax, (cmq, t, numeric, analytic, error, _cycles) in zip(axes, validations):
        ax.plot(t * 1e3, analytic, color="0.2", lw=2.4, alpha=0.45, label="analytic (Eq. 12)")
        ax.plot(t * 1e3, numeric, color="#1f77b4", lw=1.0, ls="--", label="numeric (Euler + RK45)")
        ax.set_title(rf"$C_{{m_q}}$ = {cmq:+.1f}:  max error {error:.1e} deg")
        ax.set_xlabel("time (ms)")
    axes[0].set_ylabel(r"$\alpha$ (deg)")
    axes[0].legend(loc="upper left")
    fig.suptitle(
        "Cauchy-Euler validation: m = 0.08 kg, Iyy = 1e-5 kg m$^2$, d = 0.05 m, "
        r"$\rho$ = 1.2 kg/m$^3$, $C_A$ = 1.6, $C_{m_\alpha}$ = -0.15 /rad, "
        "V 850 to 425 m/s",
        fontsize=10,
    )
    fig.savefig(path)
    plt.close(fig)


def fig07(plt, path, history):
    fig, ax = plt.subplots(figsize=(9.0, 4.2), layout="constrained")
    ax.plot(history.time, history.alpha_deg, color=SIAD_COLOR[None], lw=0.8)
    ax.set_xlim(history.time[0], history.time[-1])
    limit = max(12.0, 1.05 * np.max(np.abs(history.alpha_deg)))
    ax.set_ylim(-limit, limit)
    onset = float(np.interp(-2.8, -history.mach, history.time))
    ax.axvline(onset, color="#d62728", lw=1.2, ls="--")
    ax.annotate(
        "Mach 2.8: damping turns unstable",
        xy=(onset, 0.8 * limit),
        xytext=(onset - 3.0, 0.8 * limit),
        ha="right",
        va="center",
        fontsize=9,
        color="#d62728",
        arrowprops=dict(arrowstyle="->", color="#d62728", lw=0.8),
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"$\alpha$ (deg)")
    ax.set_title(
        f"Aeroshell only, from Mach 6 (cf. paper Fig. 7); the run ends at Mach {history.mach[-1]:.2f}", pad=28
    )
    _mach_lines(ax, history)
    fig.savefig(path)
    plt.close(fig)


def fig09(plt, path, histories):
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.4), sharey=True, layout="constrained")
    limit = max(12.0, 1.05 * max(np.max(np.abs(histories[s].alpha_deg)) for s in SIADS))
    for ax, siad in zip(axes, ("tension_cone", "isotensoid")):
        h = histories[siad]
        ax.plot(h.time, h.alpha_deg, color=SIAD_COLOR[siad], lw=0.8)
        ax.set_xlim(h.time[0], h.time[-1])
        ax.set_ylim(-limit, limit)
        for sign in (-1, 1):
            ax.axhline(sign * 10.0, color="0.3", lw=0.8, ls="--")
        if h.time_alpha_10 is not None:
            ax.axvspan(h.time_alpha_10, h.time[-1], color="#f2c14e", alpha=0.3, lw=0)
            ax.annotate(
                rf"|$\alpha$| > 10 deg from Mach {h.mach_alpha_10:.2f}"
                f"\n(paper: {PAPER_NOMINAL[siad]:.2f})",
                xy=(h.time_alpha_10, -0.84 * limit),
                xytext=(6, 0),
                textcoords="offset points",
                fontsize=9,
                va="center",
                bbox=dict(boxstyle="round", fc="white", ec="0.6", alpha=0.9),
            )
        if h.deploy_time is not None:
            ax.annotate(
                "SIAD deploy",
                xy=(h.deploy_time, 0.85 * limit),
                xytext=(4, 0),
                textcoords="offset points",
                fontsize=8,
                color="0.3",
            )
        ax.set_xlabel("time (s)")
        ax.set_title(SIAD_LABEL[siad].capitalize() + ", nominal MSL pitch damping", pad=28)
        _mach_lines(ax, h)
    axes[0].set_ylabel(r"$\alpha$ (deg)")
    fig.savefig(path)
    plt.close(fig)


def _sweep_panel(ax, points, parameter, xlabel):
    from matplotlib.lines import Line2D

    floor = 0.8
    handles = []
    for siad in SIADS:
        pts = [p for p in points if p.siad == siad]
        x = np.array([p.value for p in pts])
        y = np.array([np.nan if p.mach_alpha_10 is None else p.mach_alpha_10 for p in pts])
        handles += ax.plot(x, y, "o-", color=SIAD_COLOR[siad], ms=4, lw=1.4, label=SIAD_LABEL[siad])
        never = np.isnan(y)
        if never.any():
            ax.plot(
                x[never], np.full(never.sum(), floor), "v", color=SIAD_COLOR[siad], ms=7, mfc="none", mew=1.4
            )
    ax.axhline(floor, color="0.5", lw=0.8, ls=":")
    if any(p.mach_alpha_10 is None for p in points):
        handles.append(
            Line2D(
                [],
                [],
                ls="none",
                marker="v",
                mfc="none",
                mec="0.3",
                mew=1.4,
                ms=7,
                label="never above 10 deg (run ends at Mach 0.8)",
            )
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$M_{\alpha=10^\circ}$")
    ax.set_ylim(floor - 0.15, 3.0)
    ax.legend(handles=handles, loc="upper left" if parameter in ("cmq-max", "cmq-scale") else "upper right")
    ax.set_title(r"Mach number where |$\alpha$| first exceeds 10 deg")


def fig_sweep(plt, path, parameter, points, model):
    _, xlabel, example, example_title, alpha_max, mach_range, level = FIGURES[parameter]
    fig, (left, right) = plt.subplots(
        1, 2, figsize=(12.5, 4.4), layout="constrained", gridspec_kw={"width_ratios": [1.0, 1.15]}
    )
    _sweep_panel(left, points, parameter, xlabel)
    mach = model.table.mach
    values = model.siad_slices(mach, example)
    filled = _surface(
        right,
        mach,
        model.alpha_grid_deg,
        values,
        alpha_max,
        f"Example SIAD $C_{{m_q}}$, {example_title}",
        reference=None if level is None else model.aeroshell_slices(mach),
        level=level,
        mach_range=mach_range,
    )
    note = (
        "the $C_{m_q}$ = 0 contour is unchanged by scaling"
        if level is None
        else f"dashed: nominal (MSL) $C_{{m_q}}$ = {level:g} contour"
    )
    right.text(
        0.99,
        0.02,
        note,
        transform=right.transAxes,
        ha="right",
        va="bottom",
        fontsize=8,
        bbox=dict(boxstyle="round", fc="white", alpha=0.8),
    )
    _colorbar(fig, filled, right)
    fig.suptitle(
        f"Paper {PARAMETERS[parameter][2]}: SIAD pitch damping {example_title.split(' ')[0]} ({parameter})",
        fontsize=11,
    )
    fig.savefig(path)
    plt.close(fig)


# --- results table ---------------------------------------------------------------------------

RECONSTRUCTED_NOTE = (
    "The aerodynamic tables behind these numbers (SIAD static aerodynamics, aeroshell "
    "C_m_alpha, composite C_mq) are reconstructed and calibrated by siad-sim "
    "(tools/reconstruct_tables.py, tools/calibrate.py); they are NOT the paper's source data "
    "(MER ballistic range, Hill's SIAD database, the MSL AerospaceComputing reduction, "
    "Mitcheltree), which are not public. The nominal Mach numbers were calibration targets, so "
    "agreement there is by construction; the other rows test statements the calibration had to "
    "respect."
)


def _fmt(value, spec=".3f"):
    return "never (below Mach 0.8)" if value is None else format(value, spec)


def _lookup(sweeps, parameter, siad, value):
    for p in sweeps.get(parameter, []):
        if p.siad == siad and abs(p.value - value) < 1e-12:
            return p
    return None


def _below(a, b):
    return a is None or (b is not None and a < b)


def results_rows(histories, sweeps, validations):
    """(quantity, paper, ours, agrees, note) rows; agrees is 'yes', 'no' or 'n/a'."""
    rows = []
    nominal = {s: histories[s].mach_alpha_10 for s in SIADS}
    for siad in SIADS:
        ours = nominal[siad]
        ok = ours is not None and abs(ours - PAPER_NOMINAL[siad]) <= 0.05
        rows.append(
            (
                f"nominal M_alpha=10, {SIAD_LABEL[siad]}",
                f"{PAPER_NOMINAL[siad]:.2f}",
                _fmt(ours),
                "yes" if ok else "no",
                "calibration target; accepted within +-0.05; by the oscillation envelope "
                f"{_fmt(histories[siad].mach_alpha_10_envelope)} (the instantaneous value jumps by "
                "half a cycle, docs/calibration.md). " + _beyond(histories[siad]),
            )
        )
    iso, tc = histories["isotensoid"], histories["tension_cone"]
    ratio = _frequency_ratio()
    rows.append(
        (
            "isotensoid / tension-cone pitch frequency, Mach 5, inflated",
            "'slightly higher' for the isotensoid",
            f"{ratio:.3f}",
            "yes" if 1.0 < ratio <= 1.3 else "no",
            "accepted (1, 1.30]; sqrt of the stiffness ratio of Eq. 6b",
        )
    )
    if iso.cycles_from_2_8 is not None and tc.cycles_from_2_8 is not None:
        spread = abs(iso.cycles_from_2_8 / tc.cycles_from_2_8 - 1.0)
        rows.append(
            (
                "cycles from Mach 2.8 to 10 deg",
                "'a similar number of cycles'",
                f"isotensoid {iso.cycles_from_2_8:.2f}, tension cone {tc.cycles_from_2_8:.2f}",
                "yes" if spread <= 0.15 else "no",
                "accepted within 15 %; integral of omega_n dt / 2 pi",
            )
        )
    k = int(round(iso.deploy_time / (iso.time[1] - iso.time[0])))
    diff = float(np.max(np.abs(iso.alpha_deg[: k + 1] - tc.alpha_deg[: k + 1])))
    rows.append(
        (
            "iso and tc identical before deployment (Mach 6 to 5)",
            "identical",
            f"max |delta alpha| = {diff:.1e} deg",
            "yes" if diff < 1e-5 else "no",
            "differences are the solver's rounding in the step that straddles deployment",
        )
    )
    none = histories[None]
    onset = int(np.argmax(none.mach <= 2.8))
    damped = bool(np.all(np.diff(none.envelope_deg[: onset + 1]) <= 1e-6))
    grows = bool(none.envelope_deg[-1] > 10 * none.envelope_deg[onset])
    rows.append(
        (
            "aeroshell only: damped above Mach 2.8, unstable below",
            "unstable below 2.8 (no number given)",
            f"envelope {none.envelope_deg[0]:.2f} -> {none.envelope_deg[onset]:.2f} deg "
            f"(Mach 6 -> 2.8), {none.envelope_deg[-1]:.1f} deg at Mach {none.mach[-1]:.2f}; "
            f"M_alpha=10 = {_fmt(none.mach_alpha_10)}",
            "yes" if damped and grows else "no",
            "harmonic envelope sqrt(a^2 + a'^2/C)",
        )
    )
    worst = max(v[4] for v in validations)
    rows.append(
        (
            "Cauchy-Euler validation, C_mq = " + ", ".join(f"{v[0]:+.1f}" for v in validations),
            "'nearly perfectly'",
            f"max error {worst:.1e} deg",
            "yes" if worst < 0.01 else "no",
            "siad-sim's ballistic-range shot (the paper's Ref. 15 values are not public)",
        )
    )
    # Fig. 10: caps
    caps = sorted({p.value for p in sweeps.get("cmq-max", []) if p.value >= 1.5})
    if caps:
        moves = [
            abs(_lookup(sweeps, "cmq-max", s, c).mach_alpha_10 - nominal[s])
            for s in SIADS
            for c in caps
            if _lookup(sweeps, "cmq-max", s, c).mach_alpha_10
        ]
        largest = max(moves) if moves else math.nan
        rows.append(
            (
                "cap C_mq,max >= 1.5",
                "little benefit",
                f"largest change from nominal {largest:.3f} (caps {', '.join(f'{c:g}' for c in caps)})",
                "yes" if largest < 0.1 else "no",
                "accepted: < 0.1 in Mach",
            )
        )
    murman = _lookup(sweeps, "cmq-max", "tension_cone", 0.18)
    if murman is not None:
        ok = murman.mach_alpha_10 is None or murman.mach_alpha_10 < 1.0
        rows.append(
            (
                "tension cone, C_mq,max = 0.18 (Murman)",
                "below 10 deg until subsonic",
                _fmt(murman.mach_alpha_10),
                "yes" if ok else "no",
                "",
            )
        )
    # Fig. 12: Mach shift
    for shift in (0.5, 1.0):
        drops = [
            (s, nominal[s] - _lookup(sweeps, "cmq-dmach", s, shift).mach_alpha_10)
            for s in SIADS
            if _lookup(sweeps, "cmq-dmach", s, shift) is not None
            and _lookup(sweeps, "cmq-dmach", s, shift).mach_alpha_10 is not None
        ]
        if drops:
            ok = all(abs(d - shift) <= 0.15 for _, d in drops)
            rows.append(
                (
                    f"Delta Mach = {shift:g}",
                    f"M_alpha=10 lower by ~{shift:g}",
                    ", ".join(f"{SIAD_LABEL[s]} -{d:.3f}" for s, d in drops),
                    "yes" if ok else "no",
                    "accepted: shift +- 0.15",
                )
            )
    # Fig. 13: alpha shift
    if sweeps.get("cmq-dalpha"):
        ok, text = True, []
        for s in SIADS:
            vals = [p.mach_alpha_10 for p in sweeps["cmq-dalpha"] if p.siad == s]
            vals = [-math.inf if v is None else v for v in vals]
            ok &= all(b <= a + 1e-4 for a, b in zip(vals, vals[1:]))
            text.append(
                f"{SIAD_LABEL[s]} {_fmt(None if vals[0] == -math.inf else vals[0])} -> "
                f"{_fmt(None if vals[-1] == -math.inf else vals[-1])}"
            )
        rows.append(
            (
                "larger Delta alpha",
                "lower M_alpha=10",
                "; ".join(text) + " (monotone)" if ok else "; ".join(text) + " (NOT monotone)",
                "yes" if ok else "no",
                "non-increasing to 1e-4",
            )
        )
    # Fig. 11: scale
    if sweeps.get("cmq-scale"):
        ok, text = True, []
        for s in SIADS:
            pts = [p for p in sweeps["cmq-scale"] if p.siad == s]
            vals = [p.mach_alpha_10 for p in pts]
            ok &= all(_below(a, b) or a == b for a, b in zip(vals, vals[1:]))
            half = _lookup(sweeps, "cmq-scale", s, 0.5)
            text.append(f"{SIAD_LABEL[s]}: lambda 0.5 -> {_fmt(half.mach_alpha_10) if half else 'n/a'}")
        rows.append(
            (
                "scale lambda from 0 to 1",
                "much like capping",
                "; ".join(text) + ("; non-decreasing in lambda" if ok else "; NOT monotone"),
                "yes" if ok else "no",
                "compare the left panels of Figs. 10 and 11",
            )
        )
    # all sweeps: tension cone below isotensoid
    pairs = bad = 0
    for parameter, points in sweeps.items():
        for value in sorted({p.value for p in points}):
            a, b = (_lookup(sweeps, parameter, s, value) for s in ("tension_cone", "isotensoid"))
            if a and b:
                pairs += 1
                bad += not _below(a.mach_alpha_10, b.mach_alpha_10)
    if pairs:
        rows.append(
            (
                "tension cone reaches 10 deg at a lower Mach than the isotensoid",
                "always",
                f"{pairs - bad} of {pairs} swept values",
                "yes" if bad == 0 else "no",
                "never-exceeding counts as lower; both never: tie",
            )
        )
    return rows


def _beyond(history) -> str:
    """The largest |alpha| of a run and the model ranges it left (after the crossing)."""
    left = [r for r in history.model_ranges or [] if r["exceeded"]]
    text = f"Largest |alpha| {history.max_abs_alpha_deg:.1f} deg"
    if left:
        text += ", outside the model: " + ", ".join(
            f"{r['name']} ({r['limit_deg']:g} deg) from Mach {r['first_mach']:.2f}" for r in left
        )
    return text


def _frequency_ratio() -> float:
    """omega_iso / omega_tc of the inflated SIADs at Mach 5 (same flight condition)."""
    stiffness = {}
    for siad in SIADS:
        aero = build_vehicle(CaseConfig(siad=siad)).aero_state(5.0, 1.0)
        stiffness[siad] = -aero.reference_area * aero.reference_diameter * aero.cm_alpha / aero.iyy
    return math.sqrt(stiffness["isotensoid"] / stiffness["tension_cone"])


def write_results(out: Path, rows) -> list[Path]:
    md = out / "results.md"
    header = "| quantity | paper | siad-sim | agrees | note |\n|---|---|---|---|---|\n"

    def cell(text):
        return str(text).replace("|", "\\|")

    lines = "".join("| " + " | ".join(cell(c) for c in row) + " |\n" for row in rows)
    md.write_text(
        "# siad-sim against the paper\n\n"
        "Oscillation of Supersonic Inflatable Aerodynamic Decelerators at Mars: the "
        "paper's numbers and statements beside siad-sim's.\n\n"
        f"**Data provenance.** {RECONSTRUCTED_NOTE}\n\n" + header + lines
    )
    path_csv = out / "results.csv"
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["# " + RECONSTRUCTED_NOTE])
    writer.writerow(["quantity", "paper", "siad_sim", "agrees", "note"])
    writer.writerows(rows)
    path_csv.write_text(buffer.getvalue())
    return [md, path_csv]


# --- entry point -------------------------------------------------------------------------------


def regenerate(out_dir, progress=None, values=None, workers: int | None = None) -> list[Path]:
    """Run the paper's cases and write its figures and results table to out_dir.

    values: {sweep parameter: [values]} for Figs. 10-13; parameters left out use
    sweeps.FIGURE_VALUES. progress(done, total) is called as cases finish.
    workers: processes (default 2, or SIAD_SIM_PAPER_WORKERS). Returns the paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    chosen = {p: list(FIGURE_VALUES[p]) for p in FIGURE_VALUES}
    for parameter, vals in (values or {}).items():
        if parameter not in FIGURE_VALUES:
            raise ValueError(f"values: unknown sweep {parameter!r}; accepted are {', '.join(FIGURE_VALUES)}")
        chosen[parameter] = [float(v) for v in vals]
    if workers is None:
        workers = int(os.environ.get("SIAD_SIM_PAPER_WORKERS", "2"))
    histories, sweeps, validations = _run_all(chosen, workers, progress)
    plt = _pyplot()
    model = PitchDampingModel()
    written = []

    def save(name, draw, *args):
        path = out / name
        draw(plt, path, *args)
        written.append(path)

    save("fig05_composite_cmq.png", fig05, model)
    save("fig06_cauchy_euler.png", fig06, validations)
    save("fig07_aeroshell_alpha.png", fig07, histories[None])
    save("fig09_nominal_alpha.png", fig09, histories)
    for parameter, (name, *_rest) in FIGURES.items():
        save(name, fig_sweep, parameter, sweeps[parameter], model)
    written += write_results(out, results_rows(histories, sweeps, validations))
    return written
