"""Sensor models (core/sensors.py): timing, error model, seeding and fault injection."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from siad_sim_nodes.core.sensors import AirDataSensor, ChannelConfig, FaultWindow, SensorConfig
from siad_sim_nodes.errors import ConfigurationError

DT = 0.01
DEG = math.pi / 180.0


def truth(step):
    """A smooth synthetic truth: decelerating Mach, oscillating alpha (rad)."""
    t = step * DT
    return 6.0 - 0.1 * t, math.radians(3.0) * math.sin(2.0 * math.pi * t)


def run(config, steps=400):
    sensor = AirDataSensor(config)
    out = []
    for k in range(steps):
        mach, alpha = truth(k)
        out.append(sensor.sample(k, k * DT, mach, alpha))
    return out


def ideal(rate=100.0, latency=0.0, **kw):
    return ChannelConfig(rate_hz=rate, latency_s=latency, **kw)


def test_ideal_sensor_reproduces_truth():
    samples = run(SensorConfig(ideal(), ideal()), 50)
    for k, s in enumerate(samples):
        mach, alpha = truth(k)
        assert s.step == k and s.time == pytest.approx(k * DT) and s.sample_time == pytest.approx(k * DT)
        assert s.mach_valid and s.alpha_valid
        assert s.mach == mach
        assert s.alpha == pytest.approx(alpha, abs=1e-15)


def test_rate_and_latency_deliver_older_samples_on_ticks_only():
    config = SensorConfig(ideal(rate=20.0, latency=0.03), ideal(rate=20.0, latency=0.03))
    samples = run(config, 60)
    for k, s in enumerate(samples):
        if k % 5 != 0 or k < 3:
            assert s is None, k
            continue
        assert s.step == k
        assert s.sample_time == pytest.approx((k - 3) * DT)
        assert s.mach == truth(k - 3)[0]


def test_channels_keep_their_own_rates():
    config = SensorConfig(ideal(rate=50.0), ideal(rate=10.0))
    samples = run(config, 40)
    for k, s in enumerate(samples):
        if k % 2:
            assert s is None
        else:
            assert s.mach_valid
            assert s.alpha_valid == (k % 10 == 0)
            assert math.isnan(s.alpha) != s.alpha_valid


def test_bias_and_scale_factor_are_exact_without_noise():
    config = SensorConfig(
        ideal(bias=0.02, scale_factor_error=0.01), ideal(bias=0.5, scale_factor_error=-0.02)
    )
    for k, s in enumerate(run(config, 30)):
        mach, alpha = truth(k)
        assert s.mach == pytest.approx(1.01 * mach + 0.02, abs=1e-12)
        assert s.alpha_deg == pytest.approx(0.98 * math.degrees(alpha) + 0.5, abs=1e-9)


def test_quantization_rounds_to_the_resolution():
    config = SensorConfig(ideal(quantization=0.01, white_sigma=0.003), ideal(quantization=0.1))
    for s in run(config, 100):
        assert s.mach / 0.01 == pytest.approx(round(s.mach / 0.01), abs=1e-9)
        assert s.alpha_deg / 0.1 == pytest.approx(round(s.alpha_deg / 0.1), abs=1e-6)


def noise_series(channel: ChannelConfig, steps: int, seed: int = 3) -> np.ndarray:
    sensor = AirDataSensor(SensorConfig(channel, ideal(), seed=seed))
    return np.array([sensor.sample(k, k * DT, 2.0, 0.0).mach - 2.0 for k in range(steps)])


def test_white_noise_statistics():
    errors = noise_series(ideal(white_sigma=0.05, bias=0.01), 20000)
    assert errors.mean() == pytest.approx(0.01, abs=0.002)
    assert errors.std() == pytest.approx(0.05, rel=0.03)
    lag1 = np.corrcoef(errors[:-1], errors[1:])[0, 1]
    assert abs(lag1) < 0.03


def test_gauss_markov_noise_is_time_correlated_with_its_tau():
    tau = 0.5
    errors = noise_series(ideal(gm_sigma=0.05, gm_tau_s=tau), 40000)
    assert errors.std() == pytest.approx(0.05, rel=0.1)
    phi = math.exp(-DT / tau)
    lag1 = np.corrcoef(errors[:-1], errors[1:])[0, 1]
    assert lag1 == pytest.approx(phi, abs=0.01)
    lag50 = np.corrcoef(errors[:-50], errors[50:])[0, 1]
    assert lag50 == pytest.approx(phi**50, abs=0.1)


def test_seeded_and_reproducible():
    noisy = ChannelConfig(white_sigma=0.01, gm_sigma=0.01)
    a = run(SensorConfig(noisy, noisy, seed=11))
    b = run(SensorConfig(noisy, noisy, seed=11))
    c = run(SensorConfig(noisy, noisy, seed=12))
    assert a == b
    assert [s.mach for s in a if s] != [s.mach for s in c if s]


def test_one_channel_never_shifts_the_other_channels_stream():
    noisy = ChannelConfig(white_sigma=0.01)
    base = run(SensorConfig(noisy, noisy, seed=5))
    other = run(SensorConfig(noisy, replace(noisy, white_sigma=0.5, rate_hz=10.0), seed=5))
    assert [s.mach for s in base if s] == [s.mach for s in other if s]


def test_dropout_marks_the_channel_invalid_and_both_channels_mean_no_output():
    noisy = ChannelConfig(white_sigma=0.01)
    one = SensorConfig(noisy, noisy, (FaultWindow("dropout", "mach", 1.0, 1.5),), seed=2)
    both = SensorConfig(noisy, noisy, (FaultWindow("dropout", "both", 1.0, 1.5),), seed=2)
    clean = run(SensorConfig(noisy, noisy, seed=2))
    for k, (s1, s2, s0) in enumerate(zip(run(one), run(both), clean)):
        if s0 is None:
            continue
        inside = 1.0 <= k * DT < 1.5 - 1e-9
        if inside:
            assert not s1.mach_valid and math.isnan(s1.mach) and s1.alpha_valid
            assert s2 is None
        else:
            assert s1 == s0 and s2 == s0  # outside the window nothing changes, not even the noise


def test_frozen_output_sticks_at_the_last_value_with_valid_flag():
    noisy = ChannelConfig(white_sigma=0.2)
    faulty = SensorConfig(noisy, noisy, (FaultWindow("frozen", "alpha", 1.0, 2.0),), seed=4)
    clean = run(SensorConfig(noisy, noisy, seed=4))
    samples = run(faulty)
    last_before = [s for s in clean if s and s.time < 1.0 - 1e-9][-1].alpha
    for s, s0 in zip(samples, clean):
        if s is None:
            continue
        if 1.0 - 1e-9 <= s.time < 2.0 - 1e-9:
            assert s.alpha_valid and s.alpha == last_before
            assert s.mach == s0.mach
        else:
            assert s == s0


def test_bias_step_adds_the_bias_from_its_start():
    noisy = ChannelConfig(white_sigma=0.01)
    faulty = SensorConfig(noisy, noisy, (FaultWindow("bias_step", "mach", 2.0, None, -0.3),), seed=8)
    clean = run(SensorConfig(noisy, noisy, seed=8))
    for s, s0 in zip(run(faulty), clean):
        if s is None:
            continue
        expected = -0.3 if s.time >= 2.0 - 1e-9 else 0.0
        assert s.mach - s0.mach == pytest.approx(expected, abs=1e-12)
        assert s.alpha == s0.alpha


def test_sample_must_be_called_every_step_in_order():
    sensor = AirDataSensor(SensorConfig())
    sensor.sample(0, 0.0, 5.0, 0.0)
    with pytest.raises(ValueError, match="step 2 out of order"):
        sensor.sample(2, 0.02, 5.0, 0.0)


@pytest.mark.parametrize(
    "config, key",
    [
        (lambda: SensorConfig(mach=ChannelConfig(rate_hz=30.0)), "sensors.mach.rate_hz"),
        (lambda: SensorConfig(alpha=ChannelConfig(rate_hz=200.0)), "sensors.alpha.rate_hz"),
        (lambda: SensorConfig(mach=ChannelConfig(latency_s=0.015)), "sensors.mach.latency_s"),
        (lambda: SensorConfig(alpha=ChannelConfig(white_sigma=-0.1)), "sensors.alpha.white_sigma"),
        (lambda: SensorConfig(mach=ChannelConfig(gm_tau_s=0.0)), "sensors.mach.gm_tau_s"),
        (lambda: SensorConfig(faults=(FaultWindow("stuck", "mach", 1.0),)), "sensors.faults[0].kind"),
        (lambda: SensorConfig(faults=(FaultWindow("dropout", "mach", 2.0, 1.0),)), "sensors.faults[0].end_s"),
        (lambda: SensorConfig(faults=(FaultWindow("dropout", "gps", 1.0),)), "sensors.faults[0].channel"),
        (lambda: SensorConfig(seed=-1), "seed"),
    ],
)
def test_invalid_configuration_names_the_key(config, key):
    with pytest.raises(ConfigurationError, match=key.replace("[", r"\[").replace("]", r"\]")):
        config()


def test_parameters_round_trip():
    config = SensorConfig(
        ChannelConfig(white_sigma=0.01, bias=0.002),
        ChannelConfig(rate_hz=20.0),
        (FaultWindow("frozen", "alpha", 3.0), FaultWindow("bias_step", "mach", 1.0, 2.0, 0.1)),
        seed=99,
    )
    assert SensorConfig.from_parameters(config.to_parameters()) == config
    with pytest.raises(ConfigurationError, match="mach.noise"):
        SensorConfig.from_parameters({"mach.noise": 1.0})
