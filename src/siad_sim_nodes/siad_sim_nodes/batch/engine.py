"""The batch engine: many cases of the trajectory + pitch problem advanced at once.

    results = run_batch(configs)                  # list of BatchResult, in input order
    results = run_batch(configs, histories=True)  # also time, Mach and alpha per node

Same equations, nodes and coefficient interpolation as the reference
(`core.simulation.run_case`); what differs is how the pitch equation is
integrated (see docs/batch_engine.md for the measurements behind each choice):

1. Trajectory: one lean, bitwise-identical Euler trajectory per group of cases
   that fly the same trajectory (batch/trajectory.py).
2. Pitch: Butcher's 6-stage 5th-order Runge-Kutta method with a fixed step of
   four node intervals (40 ms at the default dt = 0.01 s), vectorized over the
   cases with numpy. Its stages fall at t_k, t_k+1 (twice), t_k+2, t_k+3 and
   t_k+4, i.e. on nodes, where the coefficients of Eq. (5) are known without
   time interpolation, so each stage needs C_mq at one node only. Two kinds of
   steps are refined, for every case of the block at once:
   - a step with a strong coefficient kink inside (the reference interpolates
     linearly in time between nodes, so a kink sits at every node; the large
     ones are where a case's Mach crosses the C_mq jump at the Mach 2.8 onset,
     and the start and end of the inflation) is done node interval by node
     interval (REFINE, stages between nodes interpolated in time as the
     reference does);
   - a step where omega * step > FAST_Z for some case (omega^2 = stiffness: the
     inflated isotensoid near Mach 4-5, omega ~ 11 rad/s) is done as two steps
     of two intervals (FAST).
   Measured against a converged solution, peak amplitudes before the crossing
   are then within 4e-5 (relative), the reference's own accuracy; without the
   refinements 1.8e-3 (docs/batch_engine.md). The state is beta = alpha in
   alpha-grid steps: Eq. (9) is linear in alpha, so beta obeys the same
   equation and |beta| indexes the C_mq tables directly.
3. C_mq per case and stage: the reference builds, at each node, the slice of
   C_mq on the alpha grid (Mach interpolation of the table, alpha shift,
   scale, cap, blend during the inflation) and interpolates it linearly in
   |alpha|. Here the alpha-shifted table is built once per distinct
   delta_alpha (both operations are linear in the table, so they commute with
   the Mach interpolation), and a stage gathers the four table entries around
   (Mach, |alpha|) of each case, interpolates them in Mach, scales and caps
   the two grid values and interpolates in |alpha| -- the reference's slice
   value at that |alpha|, up to rounding. During the inflation both the
   aeroshell and the SIAD values are gathered and blended, as the reference
   blends slices.
4. M_alpha=10: the first time |alpha| reaches the limit, found on each
   step from the cubic Hermite interpolant of (alpha, alpha_dot) at both ends,
   including a peak that crosses the limit and returns inside one step; its
   Mach is interpolated in the node Mach history as the reference does.
5. Cases that crossed the limit leave the batch at the next chunk boundary
   when no histories are wanted, and the batch stops when no case is left.

A case's result does not depend on the other cases of its batch (every
operation is elementwise per case), so it is bitwise the same alone, in any
block, locally or on a cluster.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.damping import PitchDampingModel
from ..core.metrics import value_at
from ..core.simulation import CaseConfig
from ..errors import ConfigurationError, IntegrationError
from .trajectory import group_key, integrate_group

DEG = math.pi / 180.0
CHUNK_STEPS = 128  # steps per chunk (coefficient rows precomputed per chunk)
MAX_BLOCK = 512  # cases integrated together; larger batches are split
MAX_TABLES = 64  # distinct alpha shifts per block (each shifted C_mq table takes ~1.2 MB)
KINK_FLOOR = 20.0  # C_mq slope change in Mach (1/Mach) from which a table point is a kink ...
KINK_FRACTION = 0.05  # ... if it is also at least this fraction of the table's largest
REFINE = "rk4x1"  # the scheme of a step with a kink inside: one step per node interval
FAST = "rk5x2"  # the scheme of a step at a high pitch frequency: two steps per 4 intervals
FAST_Z = 0.4  # omega * step above which the default step is halved (omega^2 = stiffness)


@dataclass
class BatchResult:
    """Figures of merit of one case (and, on demand, its node histories)."""

    config: CaseConfig
    mach_alpha_limit: float | None  # 1, M_alpha=10
    time_alpha_limit: float | None  # s
    mach_final: float
    time_final: float
    end_reason: str
    deploy_time: float | None
    deploy_mach: float | None
    max_abs_alpha_deg: float | None  # over the nodes; None when the run stopped at the crossing
    time: np.ndarray | None = field(default=None, repr=False)  # s, node times
    mach: np.ndarray | None = field(default=None, repr=False)  # 1, at the nodes
    alpha_deg: np.ndarray | None = field(default=None, repr=False)  # deg, at the nodes
    alpha_dot_deg: np.ndarray | None = field(default=None, repr=False)  # deg/s, at the nodes

    def summary(self) -> dict:
        """The numbers of CaseResult.summary() (max_abs_alpha_deg only with full runs)."""
        return {
            "siad": self.config.siad or "none",
            "mach_alpha_10": self.mach_alpha_limit,
            "time_alpha_10_s": self.time_alpha_limit,
            "mach_final": self.mach_final,
            "time_final_s": self.time_final,
            "end_reason": self.end_reason,
            "deploy_time_s": self.deploy_time,
            "deploy_mach": self.deploy_mach,
            "max_abs_alpha_deg": self.max_abs_alpha_deg,
            "alpha_limit_deg": self.config.alpha_limit_deg,
        }


# Explicit Runge-Kutta schemes whose stages fall on trajectory nodes: c (in node
# intervals from the step start), A (lower triangle, per node interval), b.
SCHEMES = {
    # classical RK4 over two node intervals: stages at k, k+1, k+1, k+2
    "rk4x2": (2, (0, 1, 1, 2), ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), (1 / 6, 1 / 3, 1 / 3, 1 / 6)),
    # classical RK4 over four node intervals: stages at k, k+2, k+2, k+4
    "rk4x4": (4, (0, 2, 2, 4), ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), (1 / 6, 1 / 3, 1 / 3, 1 / 6)),
    # Kutta's 3/8-rule RK4 over three node intervals: stages at k, k+1, k+2, k+3
    "rk38x3": (
        3,
        (0, 1, 2, 3),
        ((), (1 / 3,), (-1 / 3, 1.0), (1.0, -1.0, 1.0)),
        (1 / 8, 3 / 8, 3 / 8, 1 / 8),
    ),
    # Butcher's 6-stage 5th-order method over four node intervals: stages at k, k+1, k+1,
    # k+2, k+3, k+4
    "rk5x4": (
        4,
        (0, 1, 1, 2, 3, 4),
        (
            (),
            (1 / 4,),
            (1 / 8, 1 / 8),
            (0.0, -1 / 2, 1.0),
            (3 / 16, 0.0, 0.0, 9 / 16),
            (-3 / 7, 2 / 7, 12 / 7, -12 / 7, 8 / 7),
        ),
        (7 / 90, 0.0, 32 / 90, 12 / 90, 32 / 90, 7 / 90),
    ),
    # one node interval per step, stages between nodes interpolated in time (two lookups)
    "rk4x1": (1, (0, 0.5, 0.5, 1), ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), (1 / 6, 1 / 3, 1 / 3, 1 / 6)),
    "rk5x1": (
        1,
        (0, 0.25, 0.25, 0.5, 0.75, 1),
        (
            (),
            (1 / 4,),
            (1 / 8, 1 / 8),
            (0.0, -1 / 2, 1.0),
            (3 / 16, 0.0, 0.0, 9 / 16),
            (-3 / 7, 2 / 7, 12 / 7, -12 / 7, 8 / 7),
        ),
        (7 / 90, 0.0, 32 / 90, 12 / 90, 32 / 90, 7 / 90),
    ),
    "rk5x2": (
        2,
        (0, 0.5, 0.5, 1, 1.5, 2),
        (
            (),
            (1 / 4,),
            (1 / 8, 1 / 8),
            (0.0, -1 / 2, 1.0),
            (3 / 16, 0.0, 0.0, 9 / 16),
            (-3 / 7, 2 / 7, 12 / 7, -12 / 7, 8 / 7),
        ),
        (7 / 90, 0.0, 32 / 90, 12 / 90, 32 / 90, 7 / 90),
    ),
    "rk5x8": (
        8,
        (0, 2, 2, 4, 6, 8),
        (
            (),
            (1 / 4,),
            (1 / 8, 1 / 8),
            (0.0, -1 / 2, 1.0),
            (3 / 16, 0.0, 0.0, 9 / 16),
            (-3 / 7, 2 / 7, 12 / 7, -12 / 7, 8 / 7),
        ),
        (7 / 90, 0.0, 32 / 90, 12 / 90, 32 / 90, 7 / 90),
    ),
}
DEFAULT_SCHEME = "rk5"  # Butcher's method, step ~40 ms (4 node intervals at dt = 0.01 s)
STEP_S = 0.04  # the default scheme's step: 4 intervals of the default dt = 0.01 s


def butcher(m: int):
    """Butcher's 5th-order scheme over m node intervals (m a multiple of 4)."""
    q = m // 4
    a, c, b = SCHEMES["rk5x4"][2], SCHEMES["rk5x4"][1], SCHEMES["rk5x4"][3]
    return (m, tuple(q * x for x in c), a, b)


def default_intervals(dt: float) -> int:
    """Node intervals per step of the default scheme: a multiple of 4 whose step is closest to
    STEP_S without exceeding it (at least 4: coarser nodes give a step of 4 dt)."""
    return 4 * max(1, int(STEP_S / (4 * dt) + 1e-9))


class _Tables:
    """The C_mq tables of a batch: table 0 is the aeroshell's, then one alpha-shifted
    table per distinct delta_alpha. Column (t, i, j) of `quads` (shape (4, T rows cols))
    holds C_mq(M_i, a_j), C_mq(M_i, a_j+1) and their Mach differences to row i + 1
    (the last alpha column is repeated past the grid's end)."""

    def __init__(self, model: PitchDampingModel, shifts):
        self.model = model
        values = model.table.values
        self.mach = model.table.mach
        self.rows, self.cols = values.shape
        self.to_index = 1.0 / (DEG * model.alpha_step_deg)
        self.last = self.cols - 1
        shifts = sorted(set(float(s) for s in shifts if s > 0.0))
        self.index = {0.0: 0}
        quads = np.empty((4, len(shifts) + 1, self.rows, self.cols))
        base = quads[0]
        base[0] = values
        for t, s in enumerate(shifts, 1):
            # DampingParameterization's alpha shift (damping.py, _parameterize), table-wide
            self.index[s] = t
            position = np.abs(model.alpha_grid_deg - s) / model.alpha_step_deg
            j = np.minimum(position.astype(int), self.cols - 2)
            u = position - j
            np.multiply(values.take(j, axis=1), 1.0 - u, out=base[t])
            base[t] += u * values.take(j + 1, axis=1)
        quads[1, :, :, :-1] = base[:, :, 1:]
        quads[1, :, :, -1] = base[:, :, -1]
        np.subtract(base[:, 1:], base[:, :-1], out=quads[2, :, :-1])
        quads[2, :, -1] = 0.0
        quads[3, :, :, :-1] = quads[2, :, :, 1:]
        quads[3, :, :, -1] = quads[2, :, :, -1]
        self.quads = quads.reshape(4, -1)
        self.table_size = self.rows * self.cols
        # Mach points where C_mq's slope in Mach changes abruptly (the jump at the Mach 2.8
        # onset): a step whose nodes straddle one is refined (see _PitchBatch.run)
        slope = np.diff(values, axis=0) / np.diff(self.mach)[:, None]
        change = np.abs(np.diff(slope, axis=0)).max(axis=1)
        strong = change >= max(KINK_FLOOR, KINK_FRACTION * change.max()) if change.size else []
        self.kinks = self.mach[1:-1][strong] if change.size else np.empty(0)

    def locate(self, mach):
        """(row index i, weight w) of the Mach interpolation, as aeroshell_slices does."""
        m = self.mach
        mach = np.clip(mach, m[0], m[-1])
        i = np.clip(np.searchsorted(m, mach, side="right") - 1, 0, m.size - 2)
        w = (mach - m[i]) / (m[i + 1] - m[i])
        return i, w


def run_batch(
    configs,
    histories: bool = False,
    model: PitchDampingModel | None = None,
    scheme: str = DEFAULT_SCHEME,
    refine: bool = True,
) -> list[BatchResult]:
    """Run the cases with the batch engine; results in input order (see the module doc).

    histories: also return time, Mach and alpha (deg) at every node of every case,
    and integrate every case to its end (otherwise a case stops once it crossed).
    """
    configs = list(configs)
    if not configs:
        return []
    if scheme not in SCHEMES and scheme != "rk5":
        raise ConfigurationError(f"scheme {scheme!r}: accepted are rk5, {', '.join(SCHEMES)}")
    model = model or PitchDampingModel()
    groups: dict = {}
    group_of = []
    for config in configs:
        if not isinstance(config, CaseConfig):
            raise ConfigurationError(f"run_batch: {config!r} is not a CaseConfig")
        key = group_key(config)
        if key not in groups:
            groups[key] = len(groups)
        group_of.append(groups[key])
    trajectories = [None] * len(groups)
    for g in groups.values():
        first = next(c for c, gi in zip(configs, group_of) if gi == g)
        trajectories[g] = integrate_group(first)
    results: list = [None] * len(configs)
    for block in _blocks(configs, group_of):
        # cases that refine the same steps next to each other: the refined cases of a step
        # are then a few contiguous runs (refinement depends on the group and the Mach
        # shift; _PitchBatch.run)
        block.sort(key=lambda i: (group_of[i], configs[i].damping.delta_mach, i))
        solved = _PitchBatch(
            model,
            [configs[i] for i in block],
            [trajectories[group_of[i]] for i in block],
            histories,
            scheme,
            refine,
        ).run()
        for i, result in zip(block, solved):
            results[i] = result
    return results


def _blocks(configs, group_of):
    """Case indices in blocks of one dt, at most MAX_BLOCK cases and MAX_TABLES alpha shifts,
    cases of equal shift together (a shifted table serves every SIAD)."""
    shift = [float(c.damping.delta_alpha_deg) for c in configs]
    dt = [float(c.dt) for c in configs]
    order = sorted(range(len(configs)), key=lambda i: (dt[i], shift[i], group_of[i], i))
    blocks, block, tables = [], [], set()
    for i in order:
        new = shift[i] > 0.0 and shift[i] not in tables
        if block and (
            len(block) >= MAX_BLOCK or dt[i] != dt[block[0]] or (new and len(tables) >= MAX_TABLES)
        ):
            blocks.append(block)
            block, tables = [], set()
        block.append(i)
        if shift[i] > 0.0:
            tables.add(shift[i])
    if block:
        blocks.append(block)
    return blocks


def _segments(mode):
    """Per step: [(slice or None, mode)], the runs of equal mode over the cases (None: one
    run over all of them)."""
    out = []
    n = mode.shape[1]
    changes = mode[:, 1:] != mode[:, :-1]
    any_change = changes.any(axis=1).tolist()
    first = mode[:, 0].tolist()
    for s, changed in enumerate(any_change):
        if not changed:
            out.append([(None, first[s])])
            continue
        cuts = [0] + (np.flatnonzero(changes[s]) + 1).tolist() + [n]
        row = mode[s]
        out.append([(slice(a, b), int(row[a])) for a, b in zip(cuts[:-1], cuts[1:])])
    return out


class _Rows:
    """Coefficient rows of a chunk: per quantity a list of (cases,) arrays, one per node.

    q: base (flat table offset), w (Mach weight), ds (damping x scale), dcap (damping x cap),
    heave, stiffness; blend: per node, whether some case inflates there; extra (blending
    nodes only): the SIAD-phase and aeroshell-phase values and f."""

    __slots__ = ("base", "w", "ds", "dcap", "heave", "stiff", "blend", "extra")

    def __init__(self, q, blend, extra):
        self.base, self.w, self.ds, self.dcap, self.heave, self.stiff = q
        self.blend = blend
        self.extra = extra


class _State:
    """Stage buffers (beta, beta', beta'') of a block: state y = stage[0][:2]; the
    derivative of stage i's state is stage[i][1:]."""

    def __init__(self, width: int, stages: int = 6):
        self.stages = [np.empty((3, width)) for _ in range(stages)]
        self.ys = [b[:2] for b in self.stages]
        self.ks = [b[1:] for b in self.stages]
        self.y = self.ys[0]
        self.tmp = np.empty((2, width))
        self.tmp2 = np.empty((2, width))

    def segment(self, cs: slice) -> _State:
        """The same buffers restricted to the cases cs (views: updates reach this state)."""
        view = _State.__new__(_State)
        view.stages = [b[:, cs] for b in self.stages]
        view.ys = [b[:2] for b in view.stages]
        view.ks = [b[1:] for b in view.stages]
        view.y = view.ys[0]
        view.tmp, view.tmp2 = self.tmp[:, cs], self.tmp2[:, cs]
        return view


class _Scheme:
    """A Runge-Kutta scheme over m node intervals (SCHEMES), with its coefficients times the
    step."""

    def __init__(self, m, c, a, b, dt):
        self.m = m
        self.c = c
        h = m * dt
        self.h = h
        self.a_terms = [[(h * x, j) for j, x in enumerate(row) if x] for row in a]
        self.b_terms = [(h * x, j) for j, x in enumerate(b) if x]
        if len(c) == 6:  # Butcher's tableau: stage nodes and the step's fractions
            self.q = (c[1], c[3], c[4], c[5])
            self.h4, self.h8, self.h2 = h / 4, h / 8, h / 2
            self.h16_3, self.h16_9, self.h7, self.h90 = 3 * h / 16, 9 * h / 16, h / 7, h / 90


class _Kernel:
    """Eq. (9) on stage buffers, and the steps of the schemes.

    Every method takes cs, a slice of the block's cases (a contiguous segment), or None
    for all of them."""

    def __init__(self, tables: _Tables):
        self.take = tables.quads.take
        self.last = float(tables.last)

    def damping_cmq(self, rows: _Rows, r: int, j, u, cs):
        """damping * C_mq at node row r for alpha-grid position j + u (the slice value)."""
        if rows.blend[r]:
            return self._blend(rows, r, j, u, cs)
        if cs is None:
            base, w, ds, dcap = rows.base[r], rows.w[r], rows.ds[r], rows.dcap[r]
        else:
            base, w, ds, dcap = rows.base[r][cs], rows.w[r][cs], rows.ds[r][cs], rows.dcap[r][cs]
        q = self.take(j + base, axis=1)
        z = q[2:] * w
        z += q[:2]
        z *= ds
        np.minimum(z, dcap, out=z)
        dc = z[0]
        c1 = z[1]
        c1 -= dc
        c1 *= u
        dc += c1
        return dc

    def _blend(self, rows, r, j, u, cs):
        base_s, w_s, ds_s, dcap_s, base_a, w_a, d_a, f = (
            x[r] if cs is None else x[r][cs] for x in rows.extra
        )
        qs = self.take(j + base_s, axis=1)
        zs = np.minimum((qs[2:] * w_s + qs[:2]) * ds_s, dcap_s)
        qa = self.take(j + base_a, axis=1)
        za = (qa[2:] * w_a + qa[:2]) * d_a
        z = za + f * (zs - za)
        return z[0] + u * (z[1] - z[0])

    def derivative(self, rows: _Rows, r, stage, cs=None) -> None:
        """stage = (beta, beta', beta''): fill beta'' of Eq. (9) at node row r,
        beta'' = (heave + damping C_mq(|beta|)) beta' - stiffness beta. A fractional r
        (stages between nodes) interpolates linearly in time, as the reference does."""
        beta, rate, acc = stage[0], stage[1], stage[2]
        x = np.absolute(beta)
        np.minimum(x, self.last, out=x)
        j = x.astype(np.intp)
        u = np.subtract(x, j, out=x)
        if isinstance(r, int):
            dc = self.damping_cmq(rows, r, j, u, cs)
            dc += rows.heave[r] if cs is None else rows.heave[r][cs]
            stiff = rows.stiff[r] if cs is None else rows.stiff[r][cs]
        else:
            k = int(r)
            w = r - k
            dc = (1.0 - w) * self.damping_cmq(rows, k, j, u, cs) + w * self.damping_cmq(rows, k + 1, j, u, cs)
            h0, h1, s0, s1 = rows.heave[k], rows.heave[k + 1], rows.stiff[k], rows.stiff[k + 1]
            if cs is not None:
                h0, h1, s0, s1 = h0[cs], h1[cs], s0[cs], s1[cs]
            dc += (1.0 - w) * h0 + w * h1
            stiff = (1.0 - w) * s0 + w * s1
        dc *= rate
        np.multiply(beta, stiff, out=acc)
        np.subtract(dc, acc, out=acc)

    def step(self, rows: _Rows, r0, st: _State, scheme: _Scheme, cs=None) -> None:
        """One step of any scheme from node row r0 (state st.y, updated in place)."""
        y, ys, ks, tmp = st.y, st.ys, st.ks, st.tmp
        self.derivative(rows, r0, st.stages[0], cs)
        for i in range(1, len(scheme.c)):
            yi = ys[i]
            yi[...] = y
            for coef, jj in scheme.a_terms[i]:
                np.multiply(ks[jj], coef, out=tmp)
                yi += tmp
            self.derivative(rows, r0 + scheme.c[i], st.stages[i], cs)
        for coef, jj in scheme.b_terms:
            np.multiply(ks[jj], coef, out=tmp)
            y += tmp

    def butcher_step(self, rows: _Rows, r0: int, st: _State, sc: _Scheme, cs=None) -> None:
        """Butcher's 5th-order step, stages at nodes r0 + (0, 1, 1, 2, 3, 4) m / 4 (the same
        arithmetic as step(), written out to save numpy calls)."""
        multiply, add, subtract, derivative = np.multiply, np.add, np.subtract, self.derivative
        y, ys, tmp, tmp2, stages = st.y, st.ys, st.tmp, st.tmp2, st.stages
        k1, k2, k3, k4, k5, k6 = st.ks
        q1, q2, q3, q4 = sc.q
        derivative(rows, r0, stages[0], cs)
        yi = ys[1]
        multiply(k1, sc.h4, out=yi)
        yi += y
        derivative(rows, r0 + q1, stages[1], cs)
        yi = ys[2]
        add(k1, k2, out=tmp)
        multiply(tmp, sc.h8, out=yi)
        yi += y
        derivative(rows, r0 + q1, stages[2], cs)
        yi = ys[3]
        multiply(k3, sc.h, out=yi)
        multiply(k2, sc.h2, out=tmp)
        yi -= tmp
        yi += y
        derivative(rows, r0 + q2, stages[3], cs)
        yi = ys[4]
        multiply(k1, sc.h16_3, out=yi)
        multiply(k4, sc.h16_9, out=tmp)
        yi += tmp
        yi += y
        derivative(rows, r0 + q3, stages[4], cs)
        yi = ys[5]
        subtract(k3, k4, out=tmp)
        tmp *= 12.0
        multiply(k2, 2.0, out=tmp2)
        tmp += tmp2
        multiply(k5, 8.0, out=tmp2)
        tmp += tmp2
        multiply(k1, 3.0, out=tmp2)
        tmp -= tmp2
        multiply(tmp, sc.h7, out=yi)
        yi += y
        derivative(rows, r0 + q4, stages[5], cs)
        add(k1, k6, out=tmp)
        tmp *= 7.0
        add(k3, k5, out=tmp2)
        tmp2 *= 32.0
        tmp += tmp2
        multiply(k4, 12.0, out=tmp2)
        tmp += tmp2
        tmp *= sc.h90
        y += tmp


class _PitchBatch:
    """A node-aligned explicit Runge-Kutta scheme over a block of cases (module docstring)."""

    def __init__(self, model, configs, trajectories, histories, scheme, refine=True):
        dts = {tr.dt for tr in trajectories}
        if len(dts) != 1:
            raise ConfigurationError("run_batch: all cases of a block need the same dt")
        if scheme == "rk5":
            self.m, self.c, self.a, self.b = butcher(default_intervals(next(iter(dts))))
        else:
            self.m, self.c, self.a, self.b = SCHEMES[scheme]
        self.butcher = scheme in ("rk5", "rk5x4", "rk5x8")
        self.refine = refine and self.m > 1
        self.configs = configs
        self.histories = histories
        self.dt = dts.pop()
        self.tables = _Tables(model, [c.damping.delta_alpha_deg for c in configs])
        unique = list(dict.fromkeys(id(tr) for tr in trajectories))
        self.groups = [next(tr for tr in trajectories if id(tr) == u) for u in unique]
        self.gidx = np.array([unique.index(id(tr)) for tr in trajectories])
        self.count = np.array([g.count for g in self.groups])[self.gidx]  # nodes per case
        width = int(self.count.max()) + CHUNK_STEPS * self.m + 1
        # group node arrays padded with their last value (coefficients beyond a group's
        # end never reach its results)
        # (nodes, groups), so that picking the cases' columns gives contiguous node rows
        self.pad = {
            name: np.stack(
                [
                    np.concatenate([getattr(g, name), np.full(width - g.count, getattr(g, name)[-1])])
                    for g in self.groups
                ],
                axis=1,
            )
            for name in ("mach", "fraction", "heave", "damping", "stiffness")
        }
        # the aeroshell phase's Mach interpolation depends on the group only
        i_a, w_a = self.tables.locate(self.pad["mach"])
        self.pad["base_a"] = i_a * self.tables.cols
        self.pad["w_a"] = w_a
        d = [c.damping for c in configs]
        self.shift_mach = np.array([p.delta_mach for p in d])
        self.scale = np.array([p.scale for p in d])
        self.cap = np.array([math.inf if p.cmq_max is None else p.cmq_max for p in d])
        self.table = np.array(
            [self.tables.index[float(p.delta_alpha_deg)] if p.delta_alpha_deg > 0 else 0 for p in d]
        )
        self.threshold = np.array([c.alpha_limit_deg * DEG for c in configs])
        self.alpha0 = np.array([math.radians(c.initial.alpha_deg) for c in configs])
        self.rate0 = np.array([math.radians(c.initial.alpha_dot_deg) for c in configs])
        self.n = len(configs)

    # --- per-chunk coefficient rows ---------------------------------------------------------

    def _rows(self, k0: int, k1: int, cases):
        """Coefficient rows for nodes k0..k1 (inclusive) of the active cases (a _Rows), and
        per step and case whether the step is refined: (rows, kink (steps, cases),
        fast (steps, cases))."""
        g = self.gidx[cases]
        sl = slice(k0, k1 + 1)
        pad = self.pad
        tab = self.tables
        f = pad["fraction"][sl][:, g]
        dmp = pad["damping"][sl][:, g]
        mach = pad["mach"][sl][:, g]
        stiff = pad["stiffness"][sl][:, g]
        siad = f >= 1.0
        all_siad, any_siad = bool(siad.all()), bool((f > 0.0).any())
        blend = ((f > 0.0) & ~siad).any(axis=1)
        if any_siad:  # SIAD phase: shifted Mach, the case's table, scale and cap
            i_s, w_s = tab.locate(mach + self.shift_mach[cases])
            base_s = i_s * tab.cols
            base_s += self.table[cases] * tab.table_size
            ds_s = dmp * self.scale[cases]
            dcap_s = dmp * self.cap[cases]
        if not all_siad:  # aeroshell phase: table 0, scale 1, no cap
            base_a, w_a = pad["base_a"][sl][:, g], pad["w_a"][sl][:, g]
        if all_siad:
            base, w, ds, dcap = base_s, w_s, ds_s, dcap_s
        elif not any_siad:
            base, w, ds, dcap = base_a, w_a, dmp, np.full_like(dmp, math.inf)
        else:
            base = np.where(siad, base_s, base_a)
            w = np.where(siad, w_s, w_a)
            ds = np.where(siad, ds_s, dmp)
            dcap = np.where(siad, dcap_s, math.inf)
        extra = None
        if blend.any():
            extra = [list(x) for x in (base_s, w_s, ds_s, dcap_s, base_a, w_a, dmp, f)]
        rows = _Rows(
            [list(x) for x in (base, w, ds, dcap, pad["heave"][sl][:, g], stiff)], blend.tolist(), extra
        )
        m = self.m
        steps = (f.shape[0] - 1) // m
        kink = self._kinks(f, mach, cases).reshape(steps, m, -1).any(axis=1)
        omega2 = np.maximum(stiff[: steps * m + 1], 0.0)
        peak = np.maximum(omega2[:-1].reshape(steps, m, -1).max(axis=1), omega2[m::m])
        fast = (np.sqrt(peak) * (m * self.dt) > FAST_Z) & ~kink
        return rows, kink, fast

    def _kinks(self, f, mach, cases):
        """Per node interval and case: True if the interval holds a strong coefficient kink.

        The reference interpolates the coefficients linearly in time between nodes, so
        they have a kink at every node; a multi-interval step integrates small ones to the
        scheme's order, but not a large one inside the step: the nodes around the crossing
        of a strong C_mq kink in Mach (_Tables.kinks, shifted by the case's delta_mach in the
        SIAD phase) and the start and end of the inflation (f' jumps)."""
        flag = np.zeros((f.shape[0] - 1, f.shape[1]), dtype=bool)
        shifted = mach + self.shift_mach[cases]
        for kink in self.tables.kinks:
            for lookup, phase in ((mach, f < 1.0), (shifted, f > 0.0)):
                side = lookup >= kink
                flag |= (side[1:] != side[:-1]) & (phase[1:] | phase[:-1])
        flag |= (f[1:] > 0.0) & (f[:-1] <= 0.0)  # inflation starts
        flag |= (f[1:] >= 1.0) & (f[:-1] < 1.0)  # inflation ends
        return flag

    # --- the integration ----------------------------------------------------------------------

    def run(self) -> list[BatchResult]:
        m, dt = self.m, self.dt
        tab = self.tables
        # The state is y = (beta, beta') with beta = alpha in alpha-grid steps (alpha
        # times to_index): Eq. (9) is linear in alpha, so beta obeys the same equation and
        # |beta| indexes the C_mq tables directly.
        to_index = tab.to_index
        kernel = _Kernel(tab)
        n = self.n
        active = np.arange(n)
        y = np.stack([self.alpha0, self.rate0]) * to_index  # (2, cases)
        crossing = np.full(n, np.nan)
        peak = np.abs(self.alpha0)
        crossing[np.abs(self.alpha0) >= self.threshold] = 0.0  # beyond the limit at the start
        steps_needed = (self.count - 1 + m - 1) // m  # steps to reach each case's last node
        hist = [y[:, None, :].copy()] if self.histories else None
        H = m * dt
        main = _Scheme(self.m, self.c, self.a, self.b, dt)
        kink_scheme = _Scheme(*SCHEMES[REFINE], dt)
        fast_scheme = _Scheme(*SCHEMES[FAST], dt)
        refine = self.refine and m > 1
        use_fast = refine and m % fast_scheme.m == 0 and m > fast_scheme.m
        step = 0
        max_steps = int(steps_needed.max())
        while step < max_steps and active.size:
            chunk = min(CHUNK_STEPS, max_steps - step)
            k0 = step * m
            rows, kink, fast = self._rows(k0, k0 + chunk * m, active)
            # per step and case: 0 the default step, 1 two half steps, 2 interval by interval
            mode = np.zeros(kink.shape, dtype=np.int8)
            if use_fast:
                mode[fast] = 1
            if refine:
                mode[kink] = 2
            segments = _segments(mode)
            ch = np.empty((2, chunk + 1, active.size))
            ch[:, 0] = y
            state = _State(active.size)
            state.y[...] = y
            y = state.y
            for s in range(chunk):
                r0 = s * m
                for cs, kind in segments[s]:
                    st = state if cs is None else state.segment(cs)
                    if kind == 0:
                        if self.butcher:
                            kernel.butcher_step(rows, r0, st, main, cs)
                        else:
                            kernel.step(rows, r0, st, main, cs)
                    else:
                        sub = fast_scheme if kind == 1 else kink_scheme
                        for r in range(r0, r0 + m, sub.m):
                            kernel.step(rows, r, st, sub, cs)
                ch[:, s + 1] = y
            y = y.copy()
            if not np.all(np.isfinite(y)):
                bad = active[~np.all(np.isfinite(y), axis=0)][0]
                raise IntegrationError(
                    f"pitch integration became non-finite (case {int(bad)}) "
                    f"near t={(k0 + chunk * m) * dt:.3f} s"
                )
            ch_a = ch[0] / to_index
            ch_r = ch[1] / to_index
            # crossings inside this chunk, for cases that have not crossed yet
            t_first = self._first_crossings(ch_a, ch_r, k0 * dt, H, active, crossing)
            hit = ~np.isnan(t_first)
            crossing[active[hit]] = t_first[hit]
            # running peak of |alpha| over the nodes up to each case's end
            peak[active] = np.maximum(peak[active], self._chunk_peak(ch_a, ch_r, step, H, active))
            if self.histories:
                hist.append(ch[:, 1:])
            step += chunk
            if not self.histories:
                keep = np.isnan(crossing[active]) & (steps_needed[active] > step)
                if not keep.all():
                    active, y = active[keep], y[:, keep]
        if self.histories:
            full = np.concatenate(hist, axis=1) / to_index
            hist_a, hist_r = full[0], full[1]
        else:
            hist_a = hist_r = None
        return self._results(crossing, peak, hist_a, hist_r, H)

    def _chunk_peak(self, ch_a, ch_r, step, H, active):
        """max |alpha| over the nodes of this chunk (the intermediate nodes of a step from
        the Hermite interpolant, as the histories have them), up to each case's last node."""
        m = self.m
        last_node = (self.count[active] - 1)[None, :]
        node0 = step * m
        rows = np.arange(ch_a.shape[0])[:, None]
        best = np.max(np.where(node0 + m * rows <= last_node, np.abs(ch_a), 0.0), axis=0)
        if m > 1:
            a0, a1, d0, d1 = ch_a[:-1], ch_a[1:], ch_r[:-1] * H, ch_r[1:] * H
            for q in range(1, m):
                x = q / m
                val = _hermite(a0, a1, d0, d1, x)
                ok = node0 + m * rows[:-1] + q <= last_node
                best = np.maximum(best, np.max(np.where(ok, np.abs(val), 0.0), axis=0))
        return best

    def _first_crossings(self, ch_a, ch_r, t_start, H, active, crossing):
        """First time in this chunk at which |alpha| reaches each active case's threshold
        (NaN if none, or if the case crossed before); limited to the case's last node."""
        out = np.full(active.size, np.nan)
        todo = np.isnan(crossing[active])
        if not todo.any():
            return out
        thr = self.threshold[active]
        t_end = (self.count[active] - 1) * self.dt
        a0, a1 = ch_a[:-1], ch_a[1:]
        r0, r1 = ch_r[:-1] * H, ch_r[1:] * H  # derivatives in the step's unit time
        # candidate steps: an end at or above the limit, or an interior extremum that may be
        amax = np.maximum(np.abs(a0), np.abs(a1))
        bound = amax + 0.25 * np.maximum(np.abs(r0), np.abs(r1))  # Hermite overshoot bound
        cand = (bound >= thr) & todo
        if not cand.any():
            return out
        steps, cases = np.nonzero(cand)
        # process per case, in step order: the first step with a real crossing wins
        order = np.lexsort((steps, cases))
        steps, cases = steps[order], cases[order]
        done = np.zeros(active.size, dtype=bool)
        for s, c in zip(steps.tolist(), cases.tolist()):
            if done[c]:
                continue
            t0 = t_start + s * H
            if t0 >= t_end[c] - 1e-12:
                done[c] = True
                continue
            theta = _hermite_first_reach(a0[s, c], a1[s, c], r0[s, c], r1[s, c], thr[c])
            if theta is None:
                continue
            t = t0 + theta * H
            done[c] = True
            if t <= t_end[c] + 1e-12:
                out[c] = t
        return out

    def _results(self, crossing, peak, hist_a, hist_r, H):
        results = []
        if self.histories:
            A, R = hist_a, hist_r  # (steps + 1, n) at every m-th node
        for c, config in enumerate(self.configs):
            g = self.groups[self.gidx[c]]
            t_cross = None if np.isnan(crossing[c]) else float(crossing[c])
            m_cross = value_at(t_cross, g.time, g.mach)
            deploy_mach = value_at(g.deploy_time, g.time, g.mach)
            times = mach = alpha_deg = rate_deg = None
            max_alpha = None
            if self.histories:
                alpha_nodes, rate_nodes = _nodes_from_steps(A[:, c], R[:, c], self.m, H, g.count)
                times, mach = g.time, g.mach
                alpha_deg, rate_deg = alpha_nodes / DEG, rate_nodes / DEG
                max_alpha = float(np.max(np.abs(alpha_deg)))
            elif t_cross is None:
                max_alpha = float(peak[c] / DEG)
            results.append(
                BatchResult(
                    config,
                    m_cross,
                    t_cross,
                    float(g.mach[-1]),
                    float(g.time[-1]),
                    g.end_reason,
                    g.deploy_time,
                    deploy_mach,
                    max_alpha,
                    times,
                    mach,
                    alpha_deg,
                    rate_deg,
                )
            )
        return results


def _nodes_from_steps(a, r, m, H, count):
    """alpha, alpha_dot at every node from the step ends (cubic Hermite in between)."""
    if m == 1:
        return a[:count].copy(), r[:count].copy()
    steps = a.size - 1
    out_a = np.empty(steps * m + 1)
    out_r = np.empty(steps * m + 1)
    out_a[::m], out_r[::m] = a, r
    a0, a1, d0, d1 = a[:-1], a[1:], r[:-1] * H, r[1:] * H
    for q in range(1, m):
        x = q / m
        h00 = 2 * x**3 - 3 * x**2 + 1
        h10 = x**3 - 2 * x**2 + x
        h01 = -2 * x**3 + 3 * x**2
        h11 = x**3 - x**2
        out_a[q::m] = h00 * a0 + h10 * d0 + h01 * a1 + h11 * d1
        g00 = 6 * x**2 - 6 * x
        g10 = 3 * x**2 - 4 * x + 1
        g01 = -6 * x**2 + 6 * x
        g11 = 3 * x**2 - 2 * x
        out_r[q::m] = (g00 * a0 + g10 * d0 + g01 * a1 + g11 * d1) / H
    return out_a[:count], out_r[:count]


def _hermite(a0, a1, d0, d1, x):
    return (
        (2 * x**3 - 3 * x**2 + 1) * a0
        + (x**3 - 2 * x**2 + x) * d0
        + (-2 * x**3 + 3 * x**2) * a1
        + (x**3 - x**2) * d1
    )


def _hermite_first_reach(a0, a1, d0, d1, thr):
    """Smallest x in (0, 1] with |p(x)| = thr for the cubic Hermite p (p(0)=a0, p(1)=a1,
    p'(0)=d0, p'(1)=d1, unit interval), or None. Assumes |a0| < thr."""
    # p(x) = c3 x^3 + c2 x^2 + c1 x + c0
    c0, c1 = a0, d0
    c2 = -3 * a0 - 2 * d0 + 3 * a1 - d1
    c3 = 2 * a0 + d0 - 2 * a1 + d1
    # breakpoints: interior extrema of p split [0, 1] into monotone pieces
    points = [0.0]
    if abs(c3) > 0:
        disc = c2 * c2 - 3 * c3 * c1
        if disc >= 0:
            sq = math.sqrt(disc)
            roots = sorted(((-c2 - sq) / (3 * c3), (-c2 + sq) / (3 * c3)))
            points += [x for x in roots if 0.0 < x < 1.0]
    elif abs(c2) > 0:
        x = -c1 / (2 * c2)
        if 0.0 < x < 1.0:
            points.append(x)
    points.append(1.0)

    def p(x):
        return ((c3 * x + c2) * x + c1) * x + c0

    for lo, hi in zip(points[:-1], points[1:]):
        p_hi = p(hi)
        if abs(p_hi) < thr:
            continue
        target = thr if p_hi > 0 else -thr
        # p is monotone on [lo, hi] and crosses target there: bisection
        f_lo = p(lo) - target
        if f_lo == 0.0:
            return lo if lo > 0.0 else None
        for _ in range(60):
            midx = 0.5 * (lo + hi)
            f_mid = p(midx) - target
            if (f_mid < 0.0) == (f_lo < 0.0):
                lo, f_lo = midx, f_mid
            else:
                hi = midx
            if hi - lo < 1e-15:
                break
        return hi
    return None
