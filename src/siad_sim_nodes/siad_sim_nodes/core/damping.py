"""Pitch damping: the composite aeroshell C_mq(Mach, alpha) and the SIAD parameterizations.

Aeroshell: the paper's composite pitch-damping sum (its Fig. 5), the MSL
ballistic-range data in the AerospaceComputing reduction (ref. 7, Fig. 1)
extended subsonically with Mitcheltree's blunt-body data (ref. 6). The numbers
behind those figures are not public; siad_sim_nodes/data/msl_composite_cmq.csv
is a reconstruction whose header says how it was built and calibrated. It is a
full grid over Mach and |alpha| (deg), interpolated bilinearly, with end values
held outside the grid.

SIAD phase (the paper's four parameterizations, Figs. 10-13), applied in this
order to the aeroshell table, and only to the SIAD-augmented configuration:

1. shift in Mach by delta_mach: C_mq,SIAD(M, a) = C_mq,MSL(M + delta_mach, a), so the
   onset of instability moves from Mach 2.8 down to 2.8 - delta_mach;
2. shift in alpha by delta_alpha: C_mq,SIAD(M, a) = C_mq,MSL(M, ||a| - delta_alpha|), so
   the zero-alpha peak moves to |a| = delta_alpha. Between 0 and delta_alpha the
   table is reflected about |a| = delta_alpha (the MSL table is even in alpha, and
   so is the shifted one); this keeps C_mq continuous, and a small oscillation now
   sees the weaker C_mq,MSL(delta_alpha), which is why larger shifts lower
   M_alpha=10 (paper Fig. 13);
3. scale by lambda (Eq. 16): C_mq,SIAD = lambda C_mq,MSL;
4. cap at C_mq,max: C_mq,SIAD = min(C_mq,SIAD, C_mq,max).

All values are the pitch-damping sum C_mq + C_m_alphadot, non-dimensionalised by
q d / (2 V), with positive values dynamically unstable.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError
from .numbers import Floats
from .reconstruction import CMQ_ALPHA_GRID_DEG, CMQ_MACH_GRID, TableVariant
from .tables import GridTable, data_path, load_grid_table

CMQ_TABLE_FILE = "msl_composite_cmq.csv"


@dataclass(frozen=True)
class DampingParameterization:
    """The four SIAD pitch-damping parameterizations of the paper; defaults are nominal.

    cmq_max: cap on C_mq (1); None = no cap.
    scale: lambda of Eq. 16 (1); 1 = nominal, 0 = neutral damping.
    delta_mach: Mach shift (1); the instability onset moves to 2.8 - delta_mach.
    delta_alpha_deg: alpha shift of the zero-alpha peak, deg.
    """

    cmq_max: float | None = None
    scale: float = 1.0
    delta_mach: float = 0.0
    delta_alpha_deg: float = 0.0

    def __post_init__(self) -> None:
        checks = {
            "cmq_max": (self.cmq_max is None or (math.isfinite(self.cmq_max)), "a finite number"),
            "scale": (math.isfinite(self.scale) and 0.0 <= self.scale <= 10.0, "a number in [0, 10]"),
            "delta_mach": (
                math.isfinite(self.delta_mach) and -3.0 <= self.delta_mach <= 3.0,
                "a number in [-3, 3]",
            ),
            "delta_alpha_deg": (
                math.isfinite(self.delta_alpha_deg) and 0.0 <= self.delta_alpha_deg <= 20.0,
                "a number in [0, 20] deg",
            ),
        }
        for name, (ok, accepted) in checks.items():
            if not ok:
                raise ConfigurationError(f"damping.{name}={getattr(self, name)!r}: accepted is {accepted}")

    @property
    def is_nominal(self) -> bool:
        return (
            self.cmq_max is None
            and self.scale == 1.0
            and self.delta_mach == 0.0
            and self.delta_alpha_deg == 0.0
        )


class PitchDampingModel:
    """C_mq(Mach, |alpha|) of the aeroshell and of the parameterized SIAD phase.

    The pitch integrator needs C_mq as a function of alpha at the current flight
    condition, so the model hands out *slices*: C_mq on the table's uniform
    alpha grid (`alpha_grid_deg`) at one Mach number. `curve(slice, alpha)`
    interpolates a slice linearly in |alpha|.
    """

    def __init__(self, table: GridTable | None = None):
        self.table = table if table is not None else load_grid_table(str(data_path(CMQ_TABLE_FILE)), "cmq")
        alpha = self.table.alpha_deg
        steps = np.diff(alpha)
        if alpha[0] != 0.0 or not np.allclose(steps, steps[0], rtol=0, atol=1e-9):
            raise ConfigurationError(
                f"table {self.table.path}: alpha_deg must start at 0 and be uniformly spaced"
            )
        self.alpha_grid_deg = alpha
        self.alpha_step_deg = float(steps[0])
        self._mach = self.table.mach
        self._mach_list = [float(v) for v in self._mach]
        self._values = self.table.values

    @classmethod
    def for_variant(cls, variant: TableVariant) -> PitchDampingModel:
        """The packaged table, or the table rebuilt from its formula with the variant's
        free parameters (reconstruction.TableVariant)."""
        if variant.cmq_is_packaged:
            return cls()
        return _variant_model(variant.cmq_part)

    @classmethod
    def constant(cls, cmq: float) -> PitchDampingModel:
        """C_mq independent of Mach and alpha (validation problems)."""
        return cls(
            GridTable(
                "constant", np.array([0.0, 100.0]), np.array([0.0, 90.0]), np.full((2, 2), float(cmq)), {}
            )
        )

    def aeroshell_slices(self, mach: Floats) -> np.ndarray:
        """C_mq of the aeroshell on the alpha grid, one row per Mach number (1)."""
        m = self._mach
        mach = np.clip(np.atleast_1d(np.asarray(mach, dtype=float)), m[0], m[-1])
        i = np.clip(np.searchsorted(m, mach, side="right") - 1, 0, m.size - 2)
        w = ((mach - m[i]) / (m[i + 1] - m[i]))[:, None]
        return (1.0 - w) * self._values[i] + w * self._values[i + 1]

    def siad_slices(self, mach: Floats, parameters: DampingParameterization) -> np.ndarray:
        """C_mq of the SIAD-augmented vehicle on the alpha grid, one row per Mach number (1)."""
        values = self.aeroshell_slices(np.asarray(mach, dtype=float) + parameters.delta_mach)
        return self._parameterize(values, parameters)

    def _parameterize(self, values: np.ndarray, parameters: DampingParameterization) -> np.ndarray:
        if parameters.delta_alpha_deg > 0.0:
            position = np.abs(self.alpha_grid_deg - parameters.delta_alpha_deg)
            position = position / self.alpha_step_deg
            j = np.minimum(position.astype(int), self.alpha_grid_deg.size - 2)
            u = position - j
            values = (1.0 - u) * values[:, j] + u * values[:, j + 1]
        if parameters.scale != 1.0:
            values = parameters.scale * values
        if parameters.cmq_max is not None:
            values = np.minimum(values, parameters.cmq_max)
        return values

    def aeroshell_slice(self, mach: float) -> np.ndarray:
        """C_mq of the aeroshell on the alpha grid at one Mach number (1).

        Same arithmetic as aeroshell_slices, without the array set-up (per-step path)."""
        m = self._mach_list
        mach = min(max(mach, m[0]), m[-1])
        i = min(max(bisect.bisect_right(m, mach) - 1, 0), len(m) - 2)
        w = (mach - m[i]) / (m[i + 1] - m[i])
        return (1.0 - w) * self._values[i] + w * self._values[i + 1]

    def siad_slice(self, mach: float, parameters: DampingParameterization) -> np.ndarray:
        """C_mq of the SIAD-augmented vehicle on the alpha grid at one Mach number (1)."""
        values = self.aeroshell_slice(mach + parameters.delta_mach)[None, :]
        return self._parameterize(values, parameters)[0]

    def curve(self, values: np.ndarray, alpha: float) -> float:
        """Interpolate a slice at angle of attack alpha (rad); |alpha| beyond the grid holds the end."""
        return interpolate_slice(values, abs(alpha) * (180.0 / math.pi) / self.alpha_step_deg)


@functools.lru_cache(maxsize=8)
def _variant_model(variant: TableVariant) -> PitchDampingModel:
    table = GridTable(
        f"{CMQ_TABLE_FILE} rebuilt with {variant!r}",
        CMQ_MACH_GRID,
        CMQ_ALPHA_GRID_DEG,
        variant.cmq_values(),
        {},
    )
    return PitchDampingModel(table)


def interpolate_slice(values: Sequence[float] | np.ndarray, alpha_index: float) -> float:
    """Linear interpolation of values[] at fractional index alpha_index >= 0 (end value held)."""
    last = len(values) - 1
    if alpha_index >= last:
        return float(values[last])
    j = int(alpha_index)
    u = alpha_index - j
    return float(values[j] + u * (values[j + 1] - values[j]))
