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
from ..core.metrics import envelope_reach_time, value_at
from ..core.simulation import CaseConfig
from ..errors import ConfigurationError, IntegrationError
from .trajectory import (
    VECTOR_MIN_GROUPS,
    cached_groups,
    group_key,
    integrate_flights,
    integrate_group,
    vectorizable,
)

DEG = math.pi / 180.0
CHUNK_STEPS = 128  # steps per chunk (coefficient rows precomputed per chunk)
MAX_BLOCK = 512  # cases integrated together; larger batches are split
MAX_TABLES = 64  # distinct C_mq tables per block (alpha shifts, table variants; ~1.2 MB each)
VECTOR_GROUPS = 512  # trajectory groups integrated together by integrate_flights
KINK_FLOOR = 20.0  # C_mq slope change in Mach (1/Mach) from which a table point is a kink ...
KINK_FRACTION = 0.05  # ... if it is also at least this fraction of the table's largest
REFINE = "rk4x1"  # the scheme of a step with a kink inside: one step per node interval
FAST = "rk5x2"  # the scheme of a step at a high pitch frequency: two steps per 4 intervals
FAST_Z = 0.4  # omega * step above which the default step is halved (omega^2 = stiffness)
MAX_SEGMENTS = 3  # runs of equal step mode per step above which the cases are gathered by mode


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
    mach_alpha_limit_envelope: float | None = None  # 1, M_alpha=10 by the envelope (core.metrics)
    time_alpha_limit_envelope: float | None = None  # s

    def summary(self) -> dict:
        """The numbers of CaseResult.summary() (max_abs_alpha_deg only with full runs)."""
        return {
            "siad": self.config.siad or "none",
            "mach_alpha_10": self.mach_alpha_limit,
            "time_alpha_10_s": self.time_alpha_limit,
            "mach_alpha_10_envelope": self.mach_alpha_limit_envelope,
            "time_alpha_10_envelope_s": self.time_alpha_limit_envelope,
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
    """The C_mq tables of a block: one per distinct (damping model, alpha shift) of its cases,
    the unshifted table of each model included (the aeroshell phase uses it). Column
    (t, i, j) of `quads` (shape (4, T rows cols)) holds C_mq(M_i, a_j), C_mq(M_i, a_j+1) and
    their Mach differences to row i + 1 (the last alpha column is repeated past the grid's
    end). Every model must share the Mach and alpha grids (the packaged table's; a
    TableVariant rebuilds the table on the same grids)."""

    def __init__(self, models, shifts):
        first = models[0]
        self.mach = first.table.mach
        self.rows, self.cols = first.table.values.shape
        self.to_index = 1.0 / (DEG * first.alpha_step_deg)
        self.last = self.cols - 1
        self.index: dict = {}
        keys: list = []
        for model, shift in zip(models, shifts):
            if model.table.values.shape != first.table.values.shape or not np.array_equal(
                model.table.mach, self.mach
            ):
                raise ConfigurationError("run_batch: every C_mq table of a block needs the same grids")
            for key in ((id(model), 0.0), (id(model), float(shift) if shift > 0.0 else 0.0)):
                if key not in self.index:
                    self.index[key] = len(keys)
                    keys.append((model, key[1]))
        quads = np.empty((4, len(keys), self.rows, self.cols))
        base = quads[0]
        kinks = []
        for t, (model, s) in enumerate(keys):
            values = model.table.values
            if s == 0.0:
                base[t] = values
                # Mach points where C_mq's slope in Mach changes abruptly (the jump at the Mach 2.8
                # onset): a step whose nodes straddle one is refined (see _PitchBatch.run)
                slope = np.diff(values, axis=0) / np.diff(self.mach)[:, None]
                change = np.abs(np.diff(slope, axis=0)).max(axis=1)
                if change.size:
                    strong = change >= max(KINK_FLOOR, KINK_FRACTION * change.max())
                    kinks.extend(self.mach[1:-1][strong].tolist())
                continue
            # DampingParameterization's alpha shift (damping.py, _parameterize), table-wide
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
        self.kinks = np.unique(np.round(kinks, 12)) if kinks else np.empty(0)

    def table_of(self, model, shift: float) -> int:
        return self.index[(id(model), float(shift) if shift > 0.0 else 0.0)]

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
    and integrate every case to its end (otherwise a case stops once both figures of
    merit are known). model: one C_mq model for every case (default: each case's
    CaseConfig.tables, the packaged table unless a TableVariant says otherwise).
    """
    configs = list(configs)
    if not configs:
        return []
    if scheme not in SCHEMES and scheme != "rk5":
        raise ConfigurationError(f"scheme {scheme!r}: accepted are rk5, {', '.join(SCHEMES)}")
    groups: dict = {}
    group_of = []
    for config in configs:
        if not isinstance(config, CaseConfig):
            raise ConfigurationError(f"run_batch: {config!r} is not a CaseConfig")
        if config.static_model != "linear":
            raise ConfigurationError(
                f"static_model={config.static_model!r}: the batch engine integrates the paper's linear "
                "static model only; accepted is 'linear' (use the reference engine for 'newtonian')"
            )
        key = group_key(config)
        if key not in groups:
            groups[key] = len(groups)
        group_of.append(groups[key])
    models = _Models(model)
    store = _Trajectories(configs, group_of)
    blocks = _blocks(configs, group_of)
    for block in blocks:
        # cases that refine the same steps next to each other: the refined cases of a step
        # are then a few contiguous runs (refinement depends on the group and the Mach
        # shift; _PitchBatch.run); the groups in that order are also the order in which
        # integrate_flights lays out their columns, so a block reads them without a gather
        block.sort(key=lambda i: (group_of[i], configs[i].damping.delta_mach, i))
    store.prepare(group_of[i] for block in blocks for i in block)
    results: list = [None] * len(configs)
    for block in blocks:
        solved = _PitchBatch(
            [models(configs[i]) for i in block],
            [configs[i] for i in block],
            [store.get(group_of[i]) for i in block],
            histories,
            scheme,
            refine,
        ).run()
        for i, result in zip(block, solved):
            results[i] = result
        store.release(group_of[i] for i in block)
    return results


def _padded(groups, width: int, names) -> dict:
    """Per name, the groups' node arrays as (width, groups) columns, each held at its last
    value past its end. Groups from one integrate_flights call are gathered from its shared
    (nodes, flights) arrays in one step per name; others are padded one by one."""
    blocks = {id(g.block[0]) for g in groups if g.block is not None}
    if len(blocks) == 1 and all(g.block is not None for g in groups):
        shared, _ = groups[0].block
        columns = np.array([g.block[1] for g in groups])
        count = np.array([g.count for g in groups])
        every = columns.size == shared["mach"].shape[1] and bool(np.all(columns == np.arange(columns.size)))
        if every and shared["mach"].shape[0] >= width:
            # the shared arrays themselves (integrate_flights reserves rows past the longest
            # flight): hold each column at its last value past its end, in place (nothing
            # reads a flight's rows past its end but this padding)
            out = {name: shared[name][:width] for name in names}
            for i, c in enumerate(count.tolist()):
                for name in names:
                    out[name][c:, i] = out[name][c - 1, i]
            return out
    return {
        name: np.stack(
            [
                np.concatenate([getattr(g, name), np.full(width - g.count, getattr(g, name)[-1])])
                for g in groups
            ],
            axis=1,
        )
        for name in names
    }


class _Models:
    """The C_mq model of each case: the one given to run_batch, or the case's TableVariant's."""

    def __init__(self, model: PitchDampingModel | None):
        self.model = model
        self.cache: dict = {}

    def __call__(self, config: CaseConfig) -> PitchDampingModel:
        if self.model is not None:
            return self.model
        variant = config.tables.cmq_part
        found = self.cache.get(variant)
        if found is None:
            if len(self.cache) >= MAX_TABLES:
                self.cache.pop(next(iter(self.cache)))
            found = self.cache[variant] = PitchDampingModel.for_variant(variant)
        return found


class _Trajectories:
    """The trajectory of each group, computed when a block first needs it: many flights of
    one SIAD at once with integrate_flights (VECTOR_GROUPS at a time, in the order the blocks
    will need them), others with integrate_group; released when no later block needs them."""

    def __init__(self, configs, group_of):
        self.first = {}
        for config, g in zip(configs, group_of):
            self.first.setdefault(g, config)
        self.users: dict = {}
        for g in group_of:
            self.users[g] = self.users.get(g, 0) + 1
        self.done: dict = {}
        self.pending = list(self.first)  # group ids in first-use order (see prepare)

    def prepare(self, order) -> None:
        """Group ids in the order the blocks use them (vectorized batches follow it)."""
        self.pending = list(dict.fromkeys(order))

    def get(self, g):
        if g not in self.done:
            self._compute(g)
        return self.done[g]

    def _compute(self, g) -> None:
        config = self.first[g]
        key = vectorizable(config)
        todo = [
            h
            for h in self.pending
            if h not in self.done and key is not None and vectorizable(self.first[h]) == key
        ][:VECTOR_GROUPS]
        if key is None or len(todo) < VECTOR_MIN_GROUPS or group_key(config) in cached_groups():
            self.done[g] = integrate_group(config)
            return
        if g not in todo:
            todo = [g] + todo[:-1]
        for h, trajectory in zip(todo, integrate_flights([self.first[h] for h in todo])):
            self.done[h] = trajectory

    def release(self, used) -> None:
        for g in used:
            self.users[g] -= 1
            if self.users[g] == 0:
                self.done.pop(g, None)


def _blocks(configs, group_of):
    """Case indices in blocks of one dt, at most MAX_BLOCK cases and MAX_TABLES C_mq tables
    (one per distinct damping-table variant and alpha shift), cases of equal tables together
    (a shifted table serves every SIAD)."""
    shift = [float(c.damping.delta_alpha_deg) for c in configs]
    variant = [c.tables.cmq_part for c in configs]
    dt = [float(c.dt) for c in configs]
    order = sorted(range(len(configs)), key=lambda i: (dt[i], shift[i], repr(variant[i]), group_of[i], i))
    blocks, block, tables = [], [], set()
    for i in order:
        needed = {(variant[i], 0.0), (variant[i], shift[i])} - tables
        if block and (
            len(block) >= MAX_BLOCK
            or dt[i] != dt[block[0]]
            or (needed and len(tables) + len(needed) > MAX_TABLES)
        ):
            blocks.append(block)
            block, tables = [], set()
            needed = {(variant[i], 0.0), (variant[i], shift[i])}
        block.append(i)
        tables |= needed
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

    def __init__(self, models, configs, trajectories, histories, scheme, refine=True):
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
        shifts = [c.damping.delta_alpha_deg for c in configs]
        self.tables = _Tables(models, shifts)
        unique = list(dict.fromkeys(id(tr) for tr in trajectories))
        self.groups = [next(tr for tr in trajectories if id(tr) == u) for u in unique]
        self.gidx = np.array([unique.index(id(tr)) for tr in trajectories])
        self.count = np.array([g.count for g in self.groups])[self.gidx]  # nodes per case
        width = int(self.count.max()) + CHUNK_STEPS * self.m + 1
        # group node arrays padded with their last value (coefficients beyond a group's
        # end never reach its results)
        # (nodes, groups), so that picking the cases' columns gives contiguous node rows
        self.pad = _padded(self.groups, width, ("mach", "fraction", "heave", "damping", "stiffness"))
        d = [c.damping for c in configs]
        self.shift_mach = np.array([p.delta_mach for p in d])
        self.scale = np.array([p.scale for p in d])
        self.cap = np.array([math.inf if p.cmq_max is None else p.cmq_max for p in d])
        # per case: the table of its SIAD phase (its model, alpha-shifted) and of its aeroshell
        # phase (its model, unshifted)
        self.table = np.array([self.tables.table_of(m, x) for m, x in zip(models, shifts)])
        self.table_a = np.array([self.tables.table_of(m, 0.0) for m in models])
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
        if g.size == pad["mach"].shape[1] and bool(np.all(g == np.arange(g.size))):

            def columns(name):
                return pad[name][sl]

        else:

            def columns(name):
                return np.take(pad[name][sl], g, axis=1)

        f = columns("fraction")
        dmp = columns("damping")
        mach = columns("mach")
        stiff = columns("stiffness")
        siad = f >= 1.0
        all_siad, any_siad = bool(siad.all()), bool((f > 0.0).any())
        blend = ((f > 0.0) & ~siad).any(axis=1)
        if any_siad:  # SIAD phase: shifted Mach, the case's table, scale and cap
            i_s, w_s = tab.locate(mach + self.shift_mach[cases])
            base_s = i_s * tab.cols
            base_s += self.table[cases] * tab.table_size
            ds_s = dmp * self.scale[cases]
            dcap_s = dmp * self.cap[cases]
        if not all_siad:  # aeroshell phase: the case's unshifted table, scale 1, no cap
            i_a, w_a = tab.locate(mach)
            base_a = i_a * tab.cols
            if self.table_a.any():
                base_a = base_a + self.table_a[cases] * tab.table_size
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
        rows = _Rows([list(x) for x in (base, w, ds, dcap, columns("heave"), stiff)], blend.tolist(), extra)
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
        # the envelope (core.metrics): from the harmonic amplitude at t = 0, through the peaks
        stiff0 = self.pad["stiffness"][0][self.gidx]
        safe = np.where(stiff0 > 0.0, stiff0, 1.0)
        last_a = np.where(stiff0 > 0.0, np.sqrt(self.alpha0**2 + self.rate0**2 / safe), np.abs(self.alpha0))
        last_t = np.zeros(n)
        envelope = np.full(n, np.nan)
        envelope[last_a >= self.threshold] = 0.0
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
                if len(segments[s]) <= MAX_SEGMENTS:
                    for cs, kind in segments[s]:
                        st = state if cs is None else state.segment(cs)
                        self._step(kernel, rows, r0, st, kind, cs, main, fast_scheme, kink_scheme)
                else:
                    # many short runs (many trajectories, each with its kinks at its own
                    # steps): one gathered sub-block per kind instead of one call per run
                    for kind in np.unique(mode[s]).tolist():
                        idx = np.flatnonzero(mode[s] == kind)
                        st = _State(idx.size)
                        st.y[...] = y[:, idx]
                        self._step(kernel, rows, r0, st, kind, idx, main, fast_scheme, kink_scheme)
                        y[:, idx] = st.y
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
            self._envelope_crossings(ch_a, ch_r, k0 * dt, H, active, envelope, last_t, last_a)
            # running peak of |alpha| over the nodes up to each case's end
            peak[active] = np.maximum(peak[active], self._chunk_peak(ch_a, ch_r, step, H, active))
            if self.histories:
                hist.append(ch[:, 1:])
            step += chunk
            if not self.histories:
                keep = (np.isnan(crossing[active]) | np.isnan(envelope[active])) & (
                    steps_needed[active] > step
                )
                if not keep.all():
                    active, y = active[keep], y[:, keep]
        if self.histories:
            full = np.concatenate(hist, axis=1) / to_index
            hist_a, hist_r = full[0], full[1]
        else:
            hist_a = hist_r = None
        return self._results(crossing, envelope, peak, hist_a, hist_r, H)

    def _step(self, kernel, rows, r0, st, kind, cs, main, fast_scheme, kink_scheme) -> None:
        """One step of the cases cs (a slice, an index array or None: all) in mode `kind`."""
        if kind == 0:
            if self.butcher:
                kernel.butcher_step(rows, r0, st, main, cs)
            else:
                kernel.step(rows, r0, st, main, cs)
        else:
            sub = fast_scheme if kind == 1 else kink_scheme
            for r in range(r0, r0 + self.m, sub.m):
                kernel.step(rows, r, st, sub, cs)

    def _envelope_crossings(self, ch_a, ch_r, t_start, H, active, envelope, last_t, last_a):
        """Peaks of this chunk (extrema of the cubic Hermite interpolant of each step, where
        alpha_dot changes sign, as metrics.peaks_from_samples) fed to each active case's
        envelope (metrics.EnvelopeCrossing, vectorized): sets `envelope` (s) where the
        envelope reaches the threshold, else moves (last_t, last_a) to the chunk's last peak."""
        todo = np.isnan(envelope[active])
        if not todo.any():
            return
        r0, r1 = ch_r[:-1], ch_r[1:]
        change = (((r0 > 0.0) & (r1 <= 0.0)) | ((r0 < 0.0) & (r1 >= 0.0))) & todo[None, :]
        steps, cases = np.nonzero(change)
        if steps.size == 0:
            return
        x, value = _hermite_extrema(
            ch_a[steps, cases], ch_a[steps + 1, cases], r0[steps, cases] * H, r1[steps, cases] * H
        )
        t = t_start + (steps + x) * H
        t_end = (self.count[active] - 1) * self.dt
        inside = t <= t_end[cases] + 1e-12
        order = np.lexsort((t, cases))
        order = order[inside[order]]
        if order.size == 0:
            return
        c_s, t_s, a_s = cases[order], t[order], np.abs(value[order])
        thr = self.threshold[active]
        above = np.nonzero(a_s >= thr[c_s])[0]
        crossed = set()
        if above.size:
            first_cases, first_pos = np.unique(c_s[above], return_index=True)
            for c, j in zip(first_cases.tolist(), above[first_pos].tolist()):
                case = active[c]
                if j > 0 and c_s[j - 1] == c:
                    tp, ap = float(t_s[j - 1]), float(a_s[j - 1])
                else:
                    tp, ap = float(last_t[case]), float(last_a[case])
                envelope[case] = envelope_reach_time(tp, ap, float(t_s[j]), float(a_s[j]), float(thr[c]))
                crossed.add(c)
        # the last peak of each case, for the next chunk
        reverse = slice(None, None, -1)
        last_cases, last_pos = np.unique(c_s[reverse], return_index=True)
        pos = c_s.size - 1 - last_pos
        keep = np.array([c not in crossed for c in last_cases.tolist()], dtype=bool)
        last_t[active[last_cases[keep]]] = t_s[pos[keep]]
        last_a[active[last_cases[keep]]] = a_s[pos[keep]]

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

    def _results(self, crossing, envelope, peak, hist_a, hist_r, H):
        results = []
        if self.histories:
            A, R = hist_a, hist_r  # (steps + 1, n) at every m-th node
        for c, config in enumerate(self.configs):
            g = self.groups[self.gidx[c]]
            t_cross = None if np.isnan(crossing[c]) else float(crossing[c])
            m_cross = value_at(t_cross, g.time, g.mach)
            t_env = None if np.isnan(envelope[c]) else float(envelope[c])
            m_env = value_at(t_env, g.time, g.mach)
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
                    m_env,
                    t_env,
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


def _hermite_extrema(a0, a1, d0, d1):
    """(x, p(x)): the extremum in [0, 1] of the cubic Hermite p of each step (p(0) = a0,
    p(1) = a1, p'(0) = d0, p'(1) = d1, unit interval) where p' changes sign."""
    c1 = d0
    c2 = -3 * a0 - 2 * d0 + 3 * a1 - d1
    c3 = 2 * a0 + d0 - 2 * a1 + d1
    # p'(x) = 3 c3 x^2 + 2 c2 x + c1: the root of the sign change, in the stable form
    disc = np.sqrt(np.maximum(c2 * c2 - 3.0 * c3 * c1, 0.0))
    q = -(c2 + np.where(c2 >= 0.0, disc, -disc))
    with np.errstate(divide="ignore", invalid="ignore"):
        x1 = np.where(c3 != 0.0, q / (3.0 * c3), np.inf)
        x2 = np.where(q != 0.0, c1 / q, np.where(c2 != 0.0, -c1 / (2.0 * c2), 0.5))
    x = np.where((x1 >= 0.0) & (x1 <= 1.0), x1, np.clip(x2, 0.0, 1.0))
    return x, ((c3 * x + c2) * x + c1) * x + a0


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
