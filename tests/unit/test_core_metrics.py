"""Unit tests of core.metrics: the helpers behind M_alpha=10, the Mach number at which |alpha|
first exceeds 10 deg (the paper's figure of merit, Sec. III.B)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.metrics import first_crossing_time, running_peak, value_at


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
