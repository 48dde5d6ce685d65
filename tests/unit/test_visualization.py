"""The pure parts of the Rerun views: plot geometry and clipping, ranges, crossings, decimation,
histograms, and the campaign engine's opt-in history capture. No Rerun stream is opened here.

Expected values are worked out by hand from the definitions (each test says how); the
tolerances are float64 rounding of a few operations (1e-9 in view units of a 1000-unit plot).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.visualization.campaign_view import decimate, histogram
from siad_sim_nodes.visualization.machplot import CHAR_WIDTH, alpha_mach_plot, label_anchor, marker_text
from siad_sim_nodes.visualization.plot2d import Axis, Plot2D, nice_step
from siad_sim_nodes.visualization.trace import (
    Marker,
    RunTrace,
    alpha_range_deg,
    first_crossing,
    mach_range,
    trace_from_arrays,
)

TOL = 1e-9


def plot(width=1000.0, height=500.0) -> Plot2D:
    # Mach 2..6 reversed (6 on the left), alpha -15..15
    return Plot2D(
        "/p",
        Axis(2.0, 6.0, 0.5, "Mach", reversed=True),
        Axis(-15.0, 15.0, 5.0, "alpha"),
        width=width,
        height=height,
    )


def test_axis_maps_ticks_and_labels():
    axis = Axis(2.0, 6.0, 0.5, "Mach", reversed=True)
    np.testing.assert_allclose(axis.unit([6.0, 4.0, 2.0]), [0.0, 0.5, 1.0], atol=TOL)
    np.testing.assert_allclose(axis.ticks(), np.arange(2.0, 6.01, 0.5), atol=TOL)
    assert [axis.label(v) for v in (2.0, 2.5, 0.0)] == ["2.0", "2.5", "0"]
    assert Axis(-15, 15, 5, "a").label(-10.0) == "-10"
    with pytest.raises(ValueError):
        Axis(1.0, 1.0, 0.5, "empty")
    assert nice_step(30.0, 6) == 5.0 and nice_step(4.0, 8) == 0.5 and nice_step(2.7, 8) == 0.5


def test_xy_puts_positive_alpha_up_and_high_mach_left():
    p = plot()
    np.testing.assert_allclose(
        p.xy([6.0, 2.0, 4.0], [15.0, -15.0, 0.0]), [[0, 0], [1000, 500], [500, 250]], atol=TOL
    )


def test_strips_cut_at_the_frame_and_at_nan():
    p = plot()
    # Mach 6 -> 2 at alpha 0, rising above +15 between Mach 4 and 3: leaves the frame at alpha 15
    mach = np.array([6.0, 5.0, 4.0, 3.0, 2.5, 2.0])
    alpha = np.array([0.0, 0.0, 0.0, 30.0, 0.0, 0.0])
    strips = p.strips(mach, alpha)
    assert len(strips) == 2
    # the segment (4, 0) -> (3, 30) crosses alpha 15 halfway: Mach 3.5 -> x = 625, y = 0
    np.testing.assert_allclose(strips[0][-1], [625.0, 0.0], atol=TOL)
    # and comes back on (3, 30) -> (2.5, 0) at Mach 2.75 -> x = 812.5
    np.testing.assert_allclose(strips[1][0], [812.5, 0.0], atol=TOL)
    assert all(
        np.all((s[:, 0] >= -TOL) & (s[:, 0] <= 1000 + TOL) & (s[:, 1] >= -TOL) & (s[:, 1] <= 500 + TOL))
        for s in strips
    )
    # stop_at_exit: only the part before the first exit
    (first,) = p.strips(mach, alpha, stop_at_exit=True)
    np.testing.assert_allclose(first, strips[0], atol=TOL)
    # NaN is a gap, not a line to zero
    gap = p.strips([6.0, 5.0, 4.0, 3.0, 2.0], [0.0, 1.0, np.nan, 1.0, 0.0])
    assert [len(s) for s in gap] == [2, 2]
    assert p.strips([6.0, 5.0], [40.0, 50.0]) == []


def test_alpha_range_comes_from_the_model_part_only():
    # peak 6.1 deg up to the parachute command, 40 deg after it: the axes span +-15 (1.25 x 10
    # rounded up to 5), not +-45
    t = np.linspace(0.0, 21.0, 2101)
    alpha = np.where(t <= 20.1, 6.1 * np.sin(t), 40.0 * np.sin(t))
    trace = trace_from_arrays("r", t, 6.0 - 0.18 * t, alpha, model_end_s=20.1)
    assert trace.time_s[-1] <= 20.1 and abs(trace.peak_alpha_deg() - 6.1) < 1e-3
    assert alpha_range_deg([trace], 10.0) == 15.0
    # a peak of 14 deg: 1.08 x 14 = 15.1 -> 20
    assert alpha_range_deg([trace_from_arrays("r", t, 6 - 0.18 * t, 14 * np.sin(t))], 10.0) == 20.0
    assert mach_range([trace]) == (2.0, 6.0)  # 6 .. 2.22 (run end), rounded out to 0.5


def test_first_crossing_interpolates_linearly():
    # |alpha| 8 -> 12 between t = 1 and 2: 10 deg at t = 1.5, Mach halfway 3 -> 2.8 = 2.9
    assert first_crossing([0.0, 1.0, 2.0], [3.2, 3.0, 2.8], [0.0, -8.0, -12.0], 10.0) == pytest.approx(
        (1.5, 2.9)
    )
    assert first_crossing([0.0, 1.0], [3.0, 2.9], [1.0, 2.0], 10.0) == (None, None)
    trace = trace_from_arrays("r", [0.0, 1.0, 2.0], [3.2, 3.0, 2.8], [0.0, -8.0, -12.0])
    assert trace.mach_alpha_10 == pytest.approx(2.9)
    crossing = trace.marker("alpha_limit_exceeded")
    assert crossing is not None and crossing.alpha_deg == -10.0  # on the limit, with alpha's sign


def test_marker_labels_name_the_value_and_stay_inside_the_plot():
    trace = RunTrace(
        "r",
        np.zeros(1),
        np.zeros(1),
        np.zeros(1),
        markers=[Marker("alpha_limit_exceeded", 20.5, 2.345, 10.0)],
    )
    assert marker_text(trace, "alpha_limit_exceeded", 2.345) == "M_alpha=10 = 2.345"
    trace.model_end_s = 20.1  # the crossing came after the parachute command (older recordings)
    assert marker_text(trace, "alpha_limit_exceeded", 2.345).endswith("(after the parachute command)")
    assert marker_text(trace, "siad_deploy_command", 4.98, "A: ") == "A: SIAD deploy command, Mach 4.980"
    p = alpha_mach_plot([trace_from_arrays("r", [0, 1], [6.0, 2.2], [1.0, 1.0])], 10.0)
    text = "M_alpha=10 = 2.345"
    x, y = label_anchor(p, 1000.0, "alpha_limit_exceeded", text)
    assert x == pytest.approx(1000.0 - 0.5 * CHAR_WIDTH * len(text))  # clamped: the text stays over the plot
    assert y < 0  # above the frame, where no data line can cross it
    # the second run's labels two rows higher
    first, second = (label_anchor(p, 500.0, "siad_deploy_command", "x", i)[1] for i in (0, 1))
    assert second < first < 0


def test_decimate_keeps_the_peaks():
    # 100 Hz sine, 0.05 s bins: every peak of the 2 Hz oscillation (1 per 0.25 s) survives
    t = np.arange(0.0, 10.0, 0.01)
    v = np.sin(2 * math.pi * 2.0 * t)
    keep = decimate(t, v, 0.05)
    assert keep[0] == 0 and keep[-1] == len(t) - 1 and np.all(np.diff(keep) > 0)
    assert len(keep) <= 3 * math.ceil(10.0 / 0.05) + 1
    assert np.max(v[keep]) == np.max(v) and np.min(v[keep]) == np.min(v)
    np.testing.assert_array_equal(decimate(t[:3], v[:3], 0.05), [0, 1, 2])


def test_histogram_splits_pass_and_fail():
    centres, good, bad = histogram(
        [2.0, 2.02, 2.07, None, 2.3], [True, False, True, True, False], 2.0, 2.3, 0.05
    )
    np.testing.assert_allclose(centres, [2.025, 2.075, 2.125, 2.175, 2.225, 2.275], atol=TOL)
    assert good.tolist() == [1, 1, 0, 0, 0, 0] and bad.tolist() == [1, 0, 0, 0, 0, 1]  # 2.3 in the last bin


def test_passed_band_is_min_median_max_over_the_runs_still_flying():
    from siad_sim_nodes.visualization.campaign_view import passed_band

    dt = 0.01
    # three passed runs ending (parachute) at steps 2, 3 and 4; one failed run that must not count
    runs = {
        i: trace_from_arrays(f"r{i}", np.arange(n) * dt, np.full(n, 3.0), np.arange(n) * (i + 1.0))
        for i, n in enumerate((3, 4, 5, 6))
    }
    rows = [{"run": i, "passed": i < 3} for i in runs]
    t, lo, mid, hi = passed_band(runs, rows, dt)
    np.testing.assert_allclose(t, [0.0, 0.01, 0.02, 0.03, 0.04], atol=TOL)
    # step 1: alphas 1, 2, 3; step 3: runs 1 and 2 only (6, 9); step 4: run 2 only (12)
    np.testing.assert_array_equal(lo, [0, 1, 2, 6, 12])
    np.testing.assert_array_equal(mid, [0, 2, 4, 7.5, 12])
    np.testing.assert_array_equal(hi, [0, 3, 6, 9, 12])


def test_campaign_engine_keeps_a_history_only_when_asked():
    from siad_sim_nodes.campaign import load_scenario
    from siad_sim_nodes.campaign.engine import HISTORY_KEYS, simulate, simulate_with_history

    spec = load_scenario("scenarios/nominal_iso_noise.yaml").run(0)
    plain, kept = simulate(spec), simulate_with_history(spec)
    assert plain.history is None
    assert set(kept.history) == set(HISTORY_KEYS)
    lengths = {len(v) for v in kept.history.values()}
    assert lengths == {kept.end_step + 1}  # one sample per step, 0 .. end_step
    assert kept.history["time_s"][-1] == kept.end_time and kept.history["time_s"][0] == 0.0
    # the history does not change the run
    assert (kept.end_step, kept.mach_alpha_10, [c.time for c in kept.commands]) == (
        plain.end_step,
        plain.mach_alpha_10,
        [c.time for c in plain.commands],
    )
    chute = next(c for c in kept.commands if c.command == "PARACHUTE_DEPLOY")
    assert kept.history["alpha_deg"][-1] == pytest.approx(math.degrees(chute.true_alpha), abs=1e-12)
