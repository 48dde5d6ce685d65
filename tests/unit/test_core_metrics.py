"""Unit tests of core.metrics: the helpers behind M_alpha=10, the Mach number at which |alpha|
first exceeds 10 deg (the paper's figure of merit, Sec. III.B)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.metrics import (
    EnvelopeCrossing,
    SampledEnvelope,
    envelope_crossing_time,
    envelope_reach_time,
    first_crossing_time,
    peaks_from_samples,
    running_peak,
    value_at,
)


def test_value_at_interpolates_and_passes_none():
    times, values = [0.0, 1.0, 2.0], [6.0, 5.0, 3.0]
    assert value_at(None, times, values) is None
    assert value_at(0.5, times, values) == pytest.approx(5.5)
    assert value_at(1.75, times, values) == pytest.approx(3.5)
    assert value_at(5.0, times, values) == 3.0  # held at the end


def test_first_crossing_time_interpolates_linearly():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    alpha = np.array([0.0, 5.0, -15.0, 20.0])
    # |alpha| goes 5 -> 15 between t = 1 and 2: 10 is reached halfway
    assert first_crossing_time(t, alpha, 10.0) == pytest.approx(1.5, abs=1e-15)
    assert first_crossing_time(t, alpha, 25.0) is None
    assert first_crossing_time(t, np.array([12.0, 1.0, 1.0, 1.0]), 10.0) == 0.0
    assert first_crossing_time(t, alpha, 5.0) == 1.0  # reaching the threshold counts


def test_first_crossing_time_on_a_sampled_growing_oscillation():
    """alpha = 2 deg e^(t/2) sin(2 pi t) sampled at 100 Hz; the linear interpolation between
    samples is within one sample interval of the exact first crossing (found on a fine grid)."""
    fine = np.linspace(0.0, 5.0, 500_001)
    coarse = fine[::5000]

    def f(t):
        return 2.0 * np.exp(t / 2.0) * np.sin(2 * math.pi * t)

    exact = first_crossing_time(fine, f(fine), 10.0)
    found = first_crossing_time(coarse, f(coarse), 10.0)
    assert exact is not None and abs(found - exact) < 0.01


def test_running_peak():
    np.testing.assert_array_equal(running_peak([0.1, -0.3, 0.2, 0.5, -0.1]), [0.1, 0.3, 0.3, 0.5, 0.5])


# --- the envelope figure of merit (core.metrics module docstring) ------------------------------


def test_envelope_is_log_linear_between_peaks():
    """Peaks 2 then 8 one second apart: the envelope 2 * 4^t reaches 4 at t = 0.5 exactly."""
    assert envelope_reach_time(0.0, 2.0, 1.0, 8.0, 4.0) == pytest.approx(0.5, abs=1e-15)
    tracker = EnvelopeCrossing(4.0, 0.0, 1.0)
    assert tracker.add_peak(1.0, -2.0) is None  # below: no crossing, the sign does not matter
    assert tracker.add_peak(2.0, 8.0) == pytest.approx(1.5, abs=1e-15)
    assert tracker.add_peak(3.0, 100.0) == pytest.approx(1.5)  # the first crossing stays
    assert EnvelopeCrossing(4.0, 0.0, 5.0).time == 0.0  # beyond the limit at the start


def test_envelope_crossing_moves_continuously_when_a_peak_passes_the_limit():
    """The instantaneous figure jumps when a peak passes the threshold; the envelope's does
    not: at peak = threshold both interpolations give the peak's time."""
    before = EnvelopeCrossing(10.0, 0.0, 1.0)
    before.add_peak(1.0, 5.0)
    at_just_above = before.add_peak(2.0, 10.0 + 1e-9)
    after = EnvelopeCrossing(10.0, 0.0, 1.0)
    after.add_peak(1.0, 5.0)
    after.add_peak(2.0, 10.0 - 1e-9)
    at_just_below = after.add_peak(3.0, 20.0)
    assert abs(at_just_above - at_just_below) < 1e-6


def test_peaks_of_a_sampled_growing_oscillation():
    """alpha = e^(t/2) sin(2 pi t) sampled at 100 Hz: the Hermite extrema match the exact ones
    (found on a fine grid) to 1e-6 relative, the (omega dt)^4 / 384 of the docstring being
    4e-7 here; the times to 1e-5 s."""
    t = np.arange(0.0, 3.0, 0.01)
    w = 2 * math.pi
    a = np.exp(t / 2) * np.sin(w * t)
    r = np.exp(t / 2) * (0.5 * np.sin(w * t) + w * np.cos(w * t))
    tp, ap = peaks_from_samples(t, a, r)
    fine = np.linspace(0.0, 3.0, 600_001)
    af = np.exp(fine / 2) * np.sin(w * fine)
    i = np.nonzero(np.diff(np.sign(np.diff(af))))[0] + 1
    assert tp.size == i.size == 6
    np.testing.assert_allclose(tp, fine[i], atol=1e-5)
    np.testing.assert_allclose(ap, af[i], rtol=1e-6)


def test_sampled_envelope_matches_the_history_function():
    t = np.arange(0.0, 5.0, 0.01)
    w = 2 * math.pi
    a = 0.01 * np.exp(t) * np.cos(w * t)
    r = 0.01 * np.exp(t) * (np.cos(w * t) - w * np.sin(w * t))
    whole = envelope_crossing_time(t, a, r, 0.5, amplitude0=0.01)
    stream = SampledEnvelope(0.5, t[0], a[0], r[0], 0.01)
    found = [stream.update(tk, ak, rk) for tk, ak, rk in zip(t[1:], a[1:], r[1:])]
    assert whole is not None and stream.time == whole and found[-1] == whole
    # the extrema of 0.01 e^t cos(wt) lie on 0.01 e^t w / sqrt(1 + w^2) (where tan(wt) = 1/w),
    # an exponential, so the log-linear envelope is that curve and reaches 0.5 at
    # t = ln(50 sqrt(1 + w^2) / w); tolerance: the Hermite peak error, 1e-6 relative -> 1e-6 s
    assert whole == pytest.approx(math.log(50.0 * math.sqrt(1 + w * w) / w), abs=1e-5)
