"""Unit tests of core.tables and of the packaged data tables.

Rules come from the core/tables.py docstring (provenance header, monotone axes,
finite values) and the physics notes ("Each table is a data file with a header saying
where every number comes from ... said plainly").
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from siad_sim_nodes.core.tables import (
    ScalarInterpolator,
    check_provenance,
    data_path,
    load_grid_table,
    load_mach_table,
    read_table,
)
from siad_sim_nodes.errors import ConfigurationError, TableError

DATA_DIR = data_path("aeroshell_static.csv").parent
PACKAGED = sorted(p.name for p in DATA_DIR.glob("*.csv"))
STATIC = ("aeroshell_static.csv", "isotensoid_static.csv", "tension_cone_static.csv")
GRID = ("msl_composite_cmq.csv",)
ANGLE = ("aeroshell_large_alpha.csv",)  # indexed by alpha only (the large-angle static model)
# The simulated flight starts at Mach 6 (paper Table 1) and runs to Mach 0.8 (EndConditions);
# the tables must cover the brief's 0.5-6.5 or say what happens outside.
MACH_SPAN = (0.5, 6.5)

GOOD_HEADER = """# title: test table
# reconstructed: no -- test data
# extrapolation: hold the end values
# units.mach: 1
# units.cd: 1
# source.mach: grid
# source.cd: test
"""


def test_every_packaged_table_is_known_to_these_tests():
    """A new table must be added to STATIC, GRID or ANGLE so that its checks below run."""
    assert set(PACKAGED) == set(STATIC) | set(GRID) | set(ANGLE)


@pytest.mark.parametrize("name", PACKAGED)
def test_packaged_table_has_provenance_header(name):
    table = read_table(data_path(name), require_provenance=True)
    header = list(table.columns)
    check_provenance(table.path, header, table.metadata)  # raises TableError if anything lacks
    assert table.metadata.get("title")
    assert table.metadata["reconstructed"].strip(), "the header must say whether it is reconstructed"
    for column in header:
        assert table.metadata[f"source.{column}"].strip()
        assert f"units.{column}" in table.metadata


@pytest.mark.parametrize("name", STATIC)
def test_static_table_loads_with_monotone_mach_and_covers_the_flight(name):
    table = load_mach_table(str(data_path(name)), ("cd", "cl_alpha", "cm_alpha"))
    assert np.all(np.diff(table.mach) > 0.0)
    for column in ("cd", "cl_alpha", "cm_alpha"):
        assert np.all(np.isfinite(table.values[column]))
    covers = table.mach[0] <= MACH_SPAN[0] and table.mach[-1] >= MACH_SPAN[1]
    assert covers or "extrapolation" in table.metadata


@pytest.mark.parametrize("name", GRID)
def test_grid_table_loads_as_a_full_monotone_grid(name):
    grid = load_grid_table(str(data_path(name)), "cmq")
    assert np.all(np.diff(grid.mach) > 0.0) and np.all(np.diff(grid.alpha_deg) > 0.0)
    assert grid.values.shape == (grid.mach.size, grid.alpha_deg.size)
    assert np.all(np.isfinite(grid.values))
    covers = grid.mach[0] <= MACH_SPAN[0] and grid.mach[-1] >= MACH_SPAN[1]
    assert covers or "extrapolation" in grid.metadata
    assert grid.alpha_deg[0] == 0.0  # indexed by |alpha|


@pytest.mark.parametrize("name", STATIC + GRID)
def test_stated_mach_range_matches_the_data(name):
    """The extrapolation line names a Mach range ('outside Mach A-B'); it must be the table's."""
    table = read_table(data_path(name))
    match = re.search(r"Mach ([0-9.]+)\s*-\s*([0-9.]+)", table.metadata["extrapolation"])
    assert match, table.metadata["extrapolation"]
    mach = table.column("mach")
    assert (float(match.group(1)), float(match.group(2))) == (mach.min(), mach.max())


@pytest.mark.parametrize("name", ANGLE)
def test_angle_table_states_its_alpha_range_and_grid(name):
    """The large-angle table's extrapolation line names its end ('beyond A deg'), its alpha
    grid is uniform from 0 and the step is the one its header states."""
    table = read_table(data_path(name), require_provenance=True)
    alpha = table.column("alpha_deg")
    end = re.search(r"beyond ([0-9.]+) deg", table.metadata["extrapolation"])
    step = re.search(r"([0-9.]+) deg steps", table.metadata["source.alpha_deg"])
    assert alpha[0] == 0.0 and float(end.group(1)) == pytest.approx(alpha.max())
    np.testing.assert_allclose(np.diff(alpha), float(step.group(1)), rtol=0, atol=1e-9)
    assert table.metadata["reconstructed"].startswith("no")  # a formula, said plainly


def test_cmq_header_states_the_alpha_grid_it_has():
    table = read_table(data_path("msl_composite_cmq.csv"))
    alpha = np.unique(table.column("alpha_deg"))
    stated_end = re.search(r"\|alpha\| = ([0-9.]+) deg", table.metadata["extrapolation"])
    stated_step = re.search(r"([0-9.]+) deg steps", table.metadata["source.alpha_deg"])
    assert float(stated_end.group(1)) == pytest.approx(alpha.max())
    assert float(stated_step.group(1)) == pytest.approx(np.diff(alpha)[0])


def test_reconstructed_tables_say_so_plainly():
    """The SIAD and C_mq tables are reconstructions: their headers must say 'yes' and 'calibrated'."""
    for name in ("isotensoid_static.csv", "tension_cone_static.csv", "msl_composite_cmq.csv"):
        meta = read_table(data_path(name)).metadata
        assert meta["reconstructed"].startswith("yes")
        assert "calibrated" in meta["reconstructed"].lower()


# --- the loader on malformed input -------------------------------------------------------------


def write(tmp_path: Path, text: str, name="bad.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


MALFORMED = {
    "ragged_row": (GOOD_HEADER + "mach,cd\n1.0,1.5\n2.0\n", "2 values|1 values"),
    "non_numeric": (GOOD_HEADER + "mach,cd\n1.0,abc\n", "non-numeric"),
    "nan_value": (GOOD_HEADER + "mach,cd\n1.0,nan\n2.0,1.0\n", "non-finite"),
    "no_rows": (GOOD_HEADER + "mach,cd\n", "no data rows"),
    "empty": ("", "no header row"),
    "missing_source": (GOOD_HEADER.replace("# source.cd: test\n", "") + "mach,cd\n1,1\n2,1\n", "source.cd"),
    "missing_units": (GOOD_HEADER.replace("# units.mach: 1\n", "") + "mach,cd\n1,1\n2,1\n", "units.mach"),
    "missing_extrapolation": (
        GOOD_HEADER.replace("# extrapolation: hold the end values\n", "") + "mach,cd\n1,1\n2,1\n",
        "extrapolation",
    ),
    "missing_reconstructed": (
        GOOD_HEADER.replace("# reconstructed: no -- test data\n", "") + "mach,cd\n1,1\n2,1\n",
        "reconstructed",
    ),
    "decreasing_axis": (GOOD_HEADER + "mach,cd\n2.0,1.0\n1.0,1.0\n", "strictly increasing"),
    "repeated_axis": (GOOD_HEADER + "mach,cd\n1.0,1.0\n1.0,1.0\n", "strictly increasing"),
    "missing_column": (GOOD_HEADER.replace("cd", "cl") + "mach,cl\n1,1\n2,1\n", "missing columns"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_mach_table_raises_table_error_naming_the_file(tmp_path, case):
    text, what = MALFORMED[case]
    path = write(tmp_path, text, name=f"{case}.csv")
    with pytest.raises(TableError) as info:
        load_mach_table(str(path), ("cd",))
    message = str(info.value)
    assert f"{case}.csv" in message
    assert re.search(what, message), message
    assert "\n" not in message  # one line, printable by the CLI as is


def test_missing_file_raises_table_error_naming_it(tmp_path):
    with pytest.raises(TableError, match="nowhere.csv: file not found"):
        read_table(tmp_path / "nowhere.csv")


GRID_HEADER = """# title: grid
# reconstructed: no
# extrapolation: hold
# units.mach: 1
# units.alpha_deg: deg
# units.cmq: 1
# source.mach: grid
# source.alpha_deg: grid
# source.cmq: test
mach,alpha_deg,cmq
"""


def test_grid_with_a_missing_pair_is_rejected(tmp_path):
    path = write(tmp_path, GRID_HEADER + "1,0,0.1\n1,1,0.2\n2,0,0.3\n", "holey.csv")
    with pytest.raises(TableError, match="holey.csv.*full grid"):
        load_grid_table(str(path), "cmq")


def test_grid_with_a_duplicate_pair_is_rejected(tmp_path):
    path = write(tmp_path, GRID_HEADER + "1,0,0.1\n1,0,0.2\n2,0,0.3\n2,1,0.4\n", "dup.csv")
    with pytest.raises(TableError, match="dup.csv.*duplicate"):
        load_grid_table(str(path), "cmq")


def test_grid_loads_in_any_row_order(tmp_path):
    path = write(tmp_path, GRID_HEADER + "2,1,0.4\n1,0,0.1\n2,0,0.3\n1,1,0.2\n", "shuffled.csv")
    grid = load_grid_table(str(path), "cmq")
    np.testing.assert_array_equal(grid.values, [[0.1, 0.2], [0.3, 0.4]])


def test_table_error_is_a_configuration_error():
    """The CLI maps ConfigurationError to exit status 2; a bad table must take that path."""
    assert issubclass(TableError, ConfigurationError) and issubclass(TableError, ValueError)


def test_missing_column_lookup_names_the_file(tmp_path):
    table = read_table(write(tmp_path, GOOD_HEADER + "mach,cd\n1,1\n2,1\n", "ok.csv"))
    with pytest.raises(TableError, match="ok.csv: no column 'cm'"):
        table.column("cm")


def test_comments_and_blank_lines_are_skipped(tmp_path):
    text = GOOD_HEADER + "\nmach,cd\n\n1.0,1.5\n# a comment between rows\n2.0,1.7\n"
    table = read_table(write(tmp_path, text, "blank.csv"), require_provenance=True)
    np.testing.assert_array_equal(table.column("cd"), [1.5, 1.7])
    assert table.metadata["source.cd"] == "test"


# --- interpolation ---------------------------------------------------------------------------


def test_mach_table_interpolates_linearly_and_holds_the_ends(tmp_path):
    path = write(tmp_path, GOOD_HEADER + "mach,cd\n1.0,1.0\n2.0,3.0\n4.0,2.0\n", "interp.csv")
    table = load_mach_table(str(path), ("cd",))
    assert table("cd", 1.5) == pytest.approx(2.0, abs=1e-15)
    assert table("cd", 3.0) == pytest.approx(2.5, abs=1e-15)
    assert table("cd", 0.2) == 1.0 and table("cd", 9.0) == 2.0
    assert table.evaluate(1.25) == {"cd": pytest.approx(1.5, abs=1e-15)}


def test_scalar_interpolator_equals_np_interp():
    """The docstring promises np.interp's own formula, so both paths round alike: bit for bit."""
    rng = np.random.default_rng(20240601)
    x = np.cumsum(rng.uniform(0.05, 0.3, 40))
    cols = [rng.normal(size=40), rng.normal(size=40)]
    interp = ScalarInterpolator(x, cols)
    queries = np.concatenate([rng.uniform(x[0] - 1, x[-1] + 1, 500), x])
    for q in queries:
        got = interp(float(q))
        for c, value in zip(cols, got):
            assert value == np.interp(q, x, c)
