"""Unit tests of core.reconstruction: the packaged tables are the formulas and parameters that
it holds (tools/reconstruct_tables.py writes them), and a TableVariant moves exactly the free
parameter it names."""

from __future__ import annotations

import numpy as np
import pytest

from siad_sim_nodes.core import reconstruction as rc
from siad_sim_nodes.core.aerodynamics import StaticAeroTable
from siad_sim_nodes.core.damping import PitchDampingModel
from siad_sim_nodes.core.tables import data_path, load_grid_table
from siad_sim_nodes.errors import ConfigurationError

ROUNDING = 1.0000001e-6  # the tables are written with 6 decimals


def test_packaged_cmq_table_is_the_formula():
    grid = load_grid_table(str(data_path("msl_composite_cmq.csv")), "cmq")
    np.testing.assert_array_equal(grid.mach, rc.CMQ_MACH_GRID)
    np.testing.assert_array_equal(grid.alpha_deg, rc.CMQ_ALPHA_GRID_DEG)
    values = rc.cmq_surface(rc.CMQ_MACH_GRID, rc.CMQ_ALPHA_GRID_DEG)
    assert np.max(np.abs(values - grid.values)) <= ROUNDING / 2 + 1e-12


@pytest.mark.parametrize(
    "siad,file", [("isotensoid", "isotensoid_static.csv"), ("tension_cone", "tension_cone_static.csv")]
)
def test_packaged_siad_tables_are_the_knots(siad, file):
    table = StaticAeroTable.from_file(file).table
    columns = rc.siad_static_columns(siad)
    np.testing.assert_array_equal(table.mach, np.round(columns["mach"], 2))
    for name in ("cd", "cl_alpha", "cm_alpha"):
        assert np.max(np.abs(table.values[name] - columns[name])) <= ROUNDING / 2 + 1e-12


def test_the_paper_values_of_the_cmq_table():
    """-0.46 just above the Mach 2.8 onset, about -0.4 at high Mach, +2.7 at alpha = 0 just below
    (paper Sec. II.G, III.C): fixed, not calibrated. The onset value is 2.668: the core knot
    is 2.7 and the shoulder's logistic edge at 4 deg takes 0.018 of the shoulder off (the
    paper quotes one digit after the point)."""
    grid = load_grid_table(str(data_path("msl_composite_cmq.csv")), "cmq")
    row = {round(float(m), 2): i for i, m in enumerate(grid.mach)}
    assert grid.values[row[2.8], 0] == -0.46 and grid.values[row[6.5], 0] == -0.40
    assert grid.values[row[2.79], 0] == pytest.approx(2.7, abs=0.05)


def test_variant_factors_move_only_their_parameter():
    packaged = PitchDampingModel()
    variant = rc.TableVariant(cmq_shoulder_scale=1.04)
    model = PitchDampingModel.for_variant(variant)
    above = packaged.table.mach >= rc.CMQ["onset_mach"]
    # above the onset the stable values are the paper's: unchanged
    np.testing.assert_allclose(model.table.values[above], packaged.table.values[above], atol=ROUNDING)
    # below it, the shoulder (at 2 deg, inside every band) rises by 4 %; the +2.7 onset core stays
    j = int(round(2.0 / 0.1))
    i = int(np.searchsorted(packaged.table.mach, 2.5))
    assert model.table.values[i, j] > packaged.table.values[i, j] * 1.03
    onset = int(np.searchsorted(packaged.table.mach, 2.79))
    assert model.table.values[onset, 0] == pytest.approx(packaged.table.values[onset, 0], abs=0.01)
    assert PitchDampingModel.for_variant(rc.TableVariant(siad_cm_alpha_scale=1.1)).table is packaged.table
    assert rc.TableVariant(siad_cm_alpha_scale=1.1, cmq_edge_scale=0.9).cmq_part == rc.TableVariant(
        cmq_edge_scale=0.9
    )


def test_static_factors_scale_their_columns():
    base = StaticAeroTable.from_file("isotensoid_static.csv")
    scaled = base.scaled(cm_alpha=1.1, cl_alpha=0.9)
    np.testing.assert_allclose(scaled.table.values["cm_alpha"], 1.1 * base.table.values["cm_alpha"])
    np.testing.assert_allclose(scaled.table.values["cl_alpha"], 0.9 * base.table.values["cl_alpha"])
    np.testing.assert_array_equal(scaled.table.values["cd"], base.table.values["cd"])
    assert base.scaled() is base


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), 100.0])
def test_bad_factor_is_a_configuration_error(value):
    with pytest.raises(ConfigurationError, match="tables.cmq_edge_scale"):
        rc.TableVariant(cmq_edge_scale=value)
