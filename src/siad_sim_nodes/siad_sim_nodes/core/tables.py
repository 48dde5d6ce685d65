"""Data tables with provenance headers, and their interpolation.

File format (CSV with a commented header), for example::

    # title: Aeroshell static aerodynamics, 70 deg sphere-cone
    # reconstructed: yes -- <what is reconstructed and why>
    # extrapolation: hold the end values outside the Mach range
    # units.mach: 1
    # source.mach: grid
    # source.cd: formula -- modified Newtonian ...
    mach,cd
    0.5,1.21

Rules checked on load (TableError otherwise): every data column has a
`source.<column>` and a `units.<column>` entry; an `extrapolation` entry states
the policy outside the axis range; axes are strictly increasing; all values are
finite. Tables are read once and cached.
"""

from __future__ import annotations

import bisect
import csv
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import TableError

DATA_PACKAGE = "siad_sim_nodes.data"


@dataclass(frozen=True)
class Table:
    """A CSV table: named float columns plus the header metadata."""

    path: str
    columns: dict[str, np.ndarray]
    metadata: dict[str, str] = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise TableError(
                f"table {self.path}: no column {name!r}; it has {', '.join(self.columns)}"
            ) from None


def data_path(name: str) -> Path:
    """Path of a packaged data file (siad_sim_nodes/data/<name>)."""
    return Path(str(resources.files(DATA_PACKAGE).joinpath(name)))


def read_table(
    path: str | Path, required_columns: Sequence[str] = (), require_provenance: bool = False
) -> Table:
    """Read a commented CSV table; check columns, finiteness and (optionally) provenance."""
    path = Path(path)
    if not path.is_file():
        raise TableError(f"table {path}: file not found")
    metadata: dict[str, str] = {}
    rows: list[list[str]] = []
    header: list[str] | None = None
    with path.open(newline="") as handle:
        for line_number, line in enumerate(handle, start=1):
            stripped = line.strip()
            if not stripped:
                continue
            if stripped.startswith("#"):
                key, sep, value = stripped[1:].partition(":")
                if sep:
                    metadata[key.strip()] = value.strip()
                continue
            cells = next(csv.reader([stripped]))
            if header is None:
                header = [c.strip() for c in cells]
                continue
            if len(cells) != len(header):
                raise TableError(
                    f"table {path}, line {line_number}: {len(cells)} values, expected {len(header)}"
                )
            rows.append(cells)
    if header is None or not rows:
        raise TableError(f"table {path}: no header row or no data rows")
    try:
        data = np.array(rows, dtype=float)
    except ValueError as exc:
        raise TableError(f"table {path}: non-numeric value ({exc})") from None
    if not np.all(np.isfinite(data)):
        raise TableError(f"table {path}: contains non-finite values")
    columns = {name: data[:, i].copy() for i, name in enumerate(header)}
    missing = [c for c in required_columns if c not in columns]
    if missing:
        raise TableError(f"table {path}: missing columns {', '.join(missing)}")
    if require_provenance:
        check_provenance(path, header, metadata)
    return Table(str(path), columns, metadata)


def check_provenance(path: str | Path, header: Sequence[str], metadata: dict[str, str]) -> None:
    """Raise TableError unless every column has source and units, and extrapolation is stated."""
    problems = [f"source.{c}" for c in header if not metadata.get(f"source.{c}")]
    problems += [f"units.{c}" for c in header if f"units.{c}" not in metadata]
    if not metadata.get("extrapolation"):
        problems.append("extrapolation")
    if "reconstructed" not in metadata:
        problems.append("reconstructed")
    if problems:
        raise TableError(f"table {path}: header lacks {', '.join(problems)}")


def require_increasing(path: str | Path, name: str, axis: np.ndarray) -> None:
    if axis.size < 2 or not np.all(np.diff(axis) > 0):
        raise TableError(f"table {path}: axis {name} must be strictly increasing")


@dataclass(frozen=True)
class MachTable:
    """Coefficients tabulated against Mach; linear interpolation, end values held outside."""

    path: str
    mach: np.ndarray
    values: dict[str, np.ndarray]
    metadata: dict[str, str]

    def __call__(self, name: str, mach: float) -> float:
        return float(np.interp(mach, self.mach, self.values[name]))

    def evaluate(self, mach: float) -> dict[str, float]:
        return {name: float(np.interp(mach, self.mach, v)) for name, v in self.values.items()}


@functools.cache
def load_mach_table(path: str | Path, columns: tuple[str, ...]) -> MachTable:
    """Load a Mach table (column 'mach' plus `columns`) with provenance checks."""
    table = read_table(path, required_columns=("mach",) + tuple(columns), require_provenance=True)
    mach = table.column("mach")
    require_increasing(path, "mach", mach)
    return MachTable(str(path), mach, {c: table.column(c) for c in columns}, table.metadata)


@dataclass(frozen=True)
class GridTable:
    """A full 2-D grid value(mach, alpha_deg) in long format, bilinear interpolation."""

    path: str
    mach: np.ndarray  # 1, strictly increasing
    alpha_deg: np.ndarray  # deg, strictly increasing
    values: np.ndarray  # shape (mach.size, alpha_deg.size)
    metadata: dict[str, str]


@functools.cache
def load_grid_table(path: str | Path, value_column: str) -> GridTable:
    """Load a long-format (mach, alpha_deg, value) grid; every (mach, alpha) pair must be present."""
    table = read_table(path, required_columns=("mach", "alpha_deg", value_column), require_provenance=True)
    mach_col, alpha_col = table.column("mach"), table.column("alpha_deg")
    mach, mach_index = np.unique(mach_col, return_inverse=True)
    alpha, alpha_index = np.unique(alpha_col, return_inverse=True)
    if mach_col.size != mach.size * alpha.size:
        raise TableError(
            f"table {path}: {mach_col.size} rows do not form a full grid of "
            f"{mach.size} Mach x {alpha.size} alpha values"
        )
    grid = np.full((mach.size, alpha.size), np.nan)
    grid[mach_index, alpha_index] = table.column(value_column)
    if np.isnan(grid).any():
        raise TableError(f"table {path}: duplicate (mach, alpha_deg) rows leave grid holes")
    require_increasing(path, "mach", mach)
    require_increasing(path, "alpha_deg", alpha)
    return GridTable(str(path), mach, alpha, grid, table.metadata)


class ScalarInterpolator:
    """Linear interpolation of several columns at one scalar x, end values held.

    Pure-Python bisection: per call it is several times cheaper than np.interp
    on a scalar, which matters in the per-step trajectory loop. For arrays use
    np.interp, which gives the same values.
    """

    def __init__(self, x: Sequence[float] | np.ndarray, columns: Sequence[Sequence[float] | np.ndarray]):
        self._x = [float(v) for v in x]
        self._cols = [[float(v) for v in c] for c in columns]
        self._last = len(self._x) - 1

    def __call__(self, x: float) -> list[float]:
        xs = self._x
        if x <= xs[0]:
            return [c[0] for c in self._cols]
        if x >= xs[-1]:
            return [c[-1] for c in self._cols]
        i = bisect.bisect_right(xs, x) - 1
        dx = x - xs[i]
        span = xs[i + 1] - xs[i]
        # np.interp's own formula, so scalar and array paths round alike.
        return [(c[i + 1] - c[i]) / span * dx + c[i] for c in self._cols]
