"""Unit tests of core.validity: the |alpha| ranges of the models and tables, and the monitor
that says when a run leaves them (issue 13: "Any run whose |alpha| leaves a table's or a
model's range says so ... first time and maximum")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.aerodynamics import StaticShape
from siad_sim_nodes.core.validity import RangeMonitor, model_ranges, range_report, ranges_left

DEG = math.pi / 180.0


def test_ranges_of_each_static_model():
    linear = {r.name: r.limit_deg for r in model_ranges("linear", 30.0, True)}
    assert linear == {"cmq_table": 30.0, "linear_static": StaticShape.aeroshell().linear_range_deg()}
    newton = {r.name: r.limit_deg for r in model_ranges("newtonian", 30.0, True)}
    assert set(newton) == {"cmq_table", "newtonian_static", "siad_static_extrapolation"}
    assert newton["newtonian_static"] == 90.0
    assert "siad_static_extrapolation" not in {r.name for r in model_ranges("newtonian", 30.0, False)}


def test_linear_range_is_where_the_linear_moment_departs_by_10_percent():
    """From the packaged Newtonian table: C_m(alpha) / (C_m_alpha alpha) >= 0.9 up to 22.5 deg
    (0.25 deg grid); 0.898 at 22.75 deg."""
    shape = StaticShape.aeroshell()
    limit = shape.linear_range_deg(0.1)
    assert limit == 22.5
    assert shape.moment(math.radians(limit)) / math.radians(limit) >= 0.9
    assert shape.moment(math.radians(limit + 0.25)) / math.radians(limit + 0.25) < 0.9


def test_ranges_left_is_strict_and_knows_siad_only_ranges():
    ranges = model_ranges("newtonian", 30.0, True)
    assert ranges_left(22.5 * DEG, ranges) == []  # at the limit is inside
    assert [r.name for r in ranges_left(25.0 * DEG, ranges)] == ["siad_static_extrapolation"]
    names = [r.name for r in ranges_left(31.0 * DEG, ranges)]
    assert names == ["cmq_table", "siad_static_extrapolation"]
    assert [r.name for r in ranges_left(-31.0 * DEG, ranges, siad_active=False)] == ["cmq_table"]


def test_monitor_reports_the_first_time_interpolated_and_the_maximum():
    monitor = RangeMonitor(model_ranges("linear", 30.0, False))
    assert monitor.update(0.0, 3.0, 20.0 * DEG) == []
    new = monitor.update(1.0, 2.9, 24.0 * DEG)  # linear_static (22.5) left between samples
    assert [r.name for r in new] == ["linear_static"]
    row = {r["name"]: r for r in monitor.summary()}["linear_static"]
    # linear in time between 20 and 24 deg: 22.5 deg at t = 0.625, Mach 3 - 0.0625
    assert row["first_time_s"] == pytest.approx(0.625) and row["first_mach"] == pytest.approx(2.9375)
    # a peak between samples beyond the C_mq table counts at the peak's time
    new = monitor.update(2.0, 2.8, 25.0 * DEG, peaks=[(1.5, -31.0 * DEG)])
    assert [r.name for r in new] == ["cmq_table"]
    summary = {r["name"]: r for r in monitor.summary()}
    assert summary["cmq_table"]["first_time_s"] == 1.5 and summary["cmq_table"]["max_abs_alpha_deg"] == 31.0
    assert summary["linear_static"]["max_abs_alpha_deg"] == 31.0
    assert monitor.max_abs_alpha_deg == 31.0
    assert monitor.update(3.0, 2.7, math.nan) == []  # outside the model (parachute): ignored


def test_range_report_of_a_history_matches_the_monitor():
    t = np.linspace(0.0, 10.0, 1001)
    alpha = np.radians(40.0 * t / 10.0 * np.sin(3.0 * t))
    mach = 3.0 - 0.1 * t
    ranges = model_ranges("linear", 30.0, False)
    report = {r["name"]: r for r in range_report(t, mach, alpha, ranges)}
    monitor = RangeMonitor(ranges)
    for tk, mk, ak in zip(t, mach, alpha):
        monitor.update(float(tk), float(mk), float(ak))
    for row in monitor.summary():
        other = report[row["name"]]
        assert other["exceeded"] and row["exceeded"]
        assert other["first_time_s"] == pytest.approx(row["first_time_s"], abs=1e-12)
        assert other["max_abs_alpha_deg"] == pytest.approx(row["max_abs_alpha_deg"], abs=1e-12)
