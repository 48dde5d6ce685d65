"""Deploy state machine on synthetic sensor sequences (no physics, no ROS)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from siad_sim_nodes.core.sensors import SensedAirData
from siad_sim_nodes.errors import ConfigurationError
from siad_sim_nodes.flight_software import CommandType, DeployLogicParameters, DeployStateMachine, State

DT = 0.01
DEG = math.pi / 180.0


def mach_profile(t):
    """Sensed-Mach-like profile: 6.0 at t = 0, Mach 5 at t = 10 s, Mach 2.6 at 22 s, 1.1 at 29.5 s."""
    return 6.0 - 0.1 * t if t <= 10.0 else 5.0 - 0.2 * (t - 10.0)


def sample(step, mach=math.nan, alpha=math.nan, mach_valid=None, alpha_valid=None):
    t = step * DT
    mv = math.isfinite(mach) if mach_valid is None else mach_valid
    av = math.isfinite(alpha) if alpha_valid is None else alpha_valid
    return SensedAirData(step, t, mach, mv, alpha, av, t)


def fly(logic, steps, mach=mach_profile, alpha=None, every=1, skip=None):
    """Feed the logic a sample at every `every`-th step; skip(t) -> True drops that sample.

    alpha(t) in rad; defaults to a small changing signal so that it is never frozen.
    Returns (commands with the step they were returned at, status history).
    """
    alpha = alpha or (lambda t: 0.001 * math.sin(7.0 * t) + 1e-4 * t)
    issued, states = [], []
    for k in range(steps):
        t = k * DT
        s = None
        if k % every == 0 and not (skip and skip(t)):
            s = sample(k, mach(t), alpha(t))
        for command in logic.step(k, t, s):
            issued.append((k, command))
        states.append(logic.state)
    return issued, states


def by_type(issued, kind):
    return [c for _, c in issued if c.command == kind]


# --- SIAD trigger and persistence --------------------------------------------------------------


def test_nominal_sequence_walks_every_state_in_order():
    logic = DeployStateMachine(DeployLogicParameters(policy="mach_target", mach_target=2.0))
    issued, _ = fly(logic, 3000)
    assert [t.state for t in logic.history] == [
        "CRUISE",
        "SIAD_ARMED",
        "SIAD_DEPLOYED",
        "CHUTE_ARMED",
        "CHUTE_DEPLOYED",
    ]
    (siad,) = by_type(issued, CommandType.SIAD_DEPLOY)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    # first tick with Mach <= 5 is t = 10.00 s; persistence 3 at 20 Hz -> t = 10.10 s
    assert siad.sim_time == pytest.approx(10.10)
    assert siad.sensed_mach == pytest.approx(mach_profile(10.10))
    assert chute.reason.startswith("mach_target")
    assert chute.sensed_mach <= 2.0 and chute.sim_time == pytest.approx(25.10)


def test_noise_spikes_do_not_trigger_the_siad_before_the_persistence_filter_is_met():
    params = DeployLogicParameters(siad_persistence=3)
    # plausible spikes (within mach_jump_limit of the trend) on logic ticks: step -> Mach
    spikes = {950: 4.98, 960: 4.97, 965: 4.97, 975: 4.96, 980: 4.96}

    def mach(t):
        k = round(t / DT)
        return spikes.get(k, mach_profile(t))

    logic = DeployStateMachine(params)
    issued, states = fly(logic, 1200, mach=mach)
    (siad,) = by_type(issued, CommandType.SIAD_DEPLOY)
    assert siad.sim_time == pytest.approx(10.10)  # not at 9.50, 9.65 or 9.80 s
    assert all(s != State.SIAD_DEPLOYED for s in states[:1010])
    assert not logic.faults
    # the filter is not over-eager either: three consecutive low ticks do trigger
    spikes.update({985: 4.99})  # 9.75, 9.80, 9.85 s: three in a row
    logic = DeployStateMachine(params)
    issued, _ = fly(logic, 1200, mach=mach)
    assert by_type(issued, CommandType.SIAD_DEPLOY)[0].sim_time == pytest.approx(9.85)


def test_a_wild_spike_is_rejected_as_an_outlier_without_disqualifying_mach():
    logic = DeployStateMachine(DeployLogicParameters())
    issued, _ = fly(logic, 1200, mach=lambda t: 3.0 if round(t / DT) in (400, 405) else mach_profile(t))
    (siad,) = by_type(issued, CommandType.SIAD_DEPLOY)
    assert siad.sim_time == pytest.approx(10.10) and not logic.faults
    assert [t.state for t in logic.history][:3] == ["CRUISE", "SIAD_ARMED", "SIAD_DEPLOYED"]


def test_a_slow_sensor_is_not_counted_twice_by_the_persistence_filter():
    # one sample every 10 steps (10 Hz) against 20 Hz logic: ticks without a new sample hold
    logic = DeployStateMachine(DeployLogicParameters(siad_persistence=3))
    issued, _ = fly(logic, 1300, every=10)
    (siad,) = by_type(issued, CommandType.SIAD_DEPLOY)
    assert siad.sim_time == pytest.approx(10.20)  # samples at 10.0, 10.1, 10.2


# --- staleness watchdog and its fallback ---------------------------------------------------------


def test_a_dropout_after_the_siad_triggers_the_backup_timer():
    params = DeployLogicParameters(staleness_limit_s=0.5, chute_backup_delay_s=11.0)
    logic = DeployStateMachine(params)
    issued, states = fly(logic, 2500, skip=lambda t: 12.0 <= t < 14.0)
    (siad,) = by_type(issued, CommandType.SIAD_DEPLOY)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    safe = [t for t in logic.history if t.state == "SAFE"]
    assert len(safe) == 1
    assert safe[0].time == pytest.approx(12.50)  # last sample 11.99 s, first tick with age > 0.5 s
    assert "mach stale" in safe[0].reason
    # data came back at 14 s, but SAFE is latched: the parachute comes from the timer
    assert chute.reason.startswith("backup_timer")
    assert chute.sim_time == pytest.approx(siad.sim_time + 11.0)
    assert logic.state == State.CHUTE_DEPLOYED


def test_a_dropout_before_the_siad_deploys_it_on_the_siad_backup_timer():
    params = DeployLogicParameters(siad_backup_time_s=7.2, chute_backup_delay_s=11.0)
    logic = DeployStateMachine(params)
    issued, _ = fly(logic, 2000, skip=lambda t: t >= 3.0)  # data never come back
    (siad,) = by_type(issued, CommandType.SIAD_DEPLOY)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    assert siad.reason.startswith("backup_timer") and siad.sim_time == pytest.approx(7.2)
    assert siad.state == "SAFE"
    assert chute.sim_time == pytest.approx(18.2) and chute.reason.startswith("backup_timer")


def test_a_dropout_shorter_than_the_staleness_limit_changes_nothing():
    reference, _ = fly(DeployStateMachine(DeployLogicParameters()), 2800)
    logic = DeployStateMachine(DeployLogicParameters(staleness_limit_s=0.5))
    issued, states = fly(logic, 2800, skip=lambda t: 12.0 <= t < 12.4)
    assert State.SAFE not in states
    assert [(k, c.command, c.reason) for k, c in issued] == [(k, c.command, c.reason) for k, c in reference]


def test_status_reports_staleness_and_the_fault():
    logic = DeployStateMachine(DeployLogicParameters())
    fly(logic, 1300, skip=lambda t: t >= 12.0)
    status = logic.status()
    assert status.input_stale and status.state == "SAFE"
    assert status.siad_commanded and not status.parachute_commanded
    assert math.isnan(status.parachute_command_time)
    assert status.siad_command_time == pytest.approx(10.10)
    assert "stale" in status.fault
    assert set(status.as_dict()) == {
        "step",
        "time",
        "state",
        "sensed_mach",
        "sensed_alpha_envelope",
        "input_stale",
        "siad_commanded",
        "parachute_commanded",
        "siad_command_time",
        "parachute_command_time",
        "fault",
    }


# --- frozen sensor and implausible jumps ---------------------------------------------------------


def test_a_frozen_mach_sensor_is_detected():
    params = DeployLogicParameters(frozen_samples=25)
    logic = DeployStateMachine(params)

    def mach(t):
        return mach_profile(min(t, 12.0))  # sticks at Mach 4.6 from t = 12 s, valid flag still true

    issued, states = fly(logic, 1400, mach=mach)
    (safe,) = [t for t in logic.history if t.state == "SAFE"]
    # 25 identical samples: 12.00 .. 12.24 s; the next tick (12.25 s) acts
    assert safe.time == pytest.approx(12.25)
    assert "frozen" in safe.reason
    assert logic.faults and "mach frozen" in logic.faults[0]


def test_a_frozen_alpha_sensor_makes_the_alpha_guard_open_at_window_entry():
    params = DeployLogicParameters(policy="alpha_guard", frozen_samples=25)

    def growing(t):  # an oscillation that would pass the guard at ~Mach 2.0 (t ~ 25 s)
        return 6.0 * DEG * math.exp(0.4 * (t - 25.0)) * math.sin(6.0 * t)

    clean, _ = fly(DeployStateMachine(params), 4000, alpha=growing)
    (chute_clean,) = by_type(clean, CommandType.PARACHUTE_DEPLOY)
    assert chute_clean.reason.startswith("alpha_guard")

    logic = DeployStateMachine(params)
    frozen_value = growing(15.0)
    issued, _ = fly(logic, 4000, alpha=lambda t: growing(t) if t < 15.0 else frozen_value)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    assert chute.reason.startswith("alpha_lost") and "frozen" in chute.reason
    window_entry = next(t.time for t in logic.history if t.state == "CHUTE_ARMED")
    assert chute.sim_time == pytest.approx(window_entry)
    assert chute.sensed_mach <= params.chute_window_max_mach
    assert logic.state == State.CHUTE_DEPLOYED  # Mach is healthy: not SAFE
    assert State.SAFE.value not in [t.state for t in logic.history]


def test_frozen_detection_can_be_disabled():
    logic = DeployStateMachine(DeployLogicParameters(frozen_samples=0))
    fly(logic, 1400, mach=lambda t: mach_profile(min(t, 12.0)))
    assert logic.state != State.SAFE and not logic.faults


def test_an_implausible_mach_jump_is_detected_and_a_plausible_change_is_not():
    logic = DeployStateMachine(DeployLogicParameters(mach_jump_limit=0.1, mach_max_rate=1.0))
    fly(logic, 1400, mach=lambda t: mach_profile(t) - (0.5 if t >= 12.0 else 0.0))
    assert logic.state == State.SAFE and "implausible" in logic.faults[0]
    logic = DeployStateMachine(DeployLogicParameters(mach_jump_limit=0.1, mach_max_rate=1.0))
    fly(logic, 1400, mach=lambda t: mach_profile(t) - (0.05 if t >= 12.0 else 0.0))
    assert logic.state == State.SIAD_DEPLOYED and not logic.faults


# --- every command exactly once ---------------------------------------------------------------------


@pytest.mark.parametrize("policy", ["mach_target", "alpha_guard", "combined"])
def test_each_command_is_issued_exactly_once(policy):
    logic = DeployStateMachine(DeployLogicParameters(policy=policy))
    issued, _ = fly(logic, 4000, mach=lambda t: max(mach_profile(t), 0.5))  # conditions keep holding
    assert [c.command for _, c in issued] == [CommandType.SIAD_DEPLOY, CommandType.PARACHUTE_DEPLOY]
    assert logic.commands == [c for _, c in issued]
    for k in range(4000, 4100):  # more ticks, even repeated at the same step: nothing new
        assert logic.update(k, k * DT) == []
        assert logic.update(k, k * DT) == []
    assert len(logic.commands) == 2


def test_each_command_is_issued_exactly_once_in_safe_too():
    logic = DeployStateMachine(DeployLogicParameters())
    issued, _ = fly(logic, 4000, skip=lambda t: t >= 3.0)
    assert [c.command for _, c in issued] == [CommandType.SIAD_DEPLOY, CommandType.PARACHUTE_DEPLOY]


# --- parachute policies ---------------------------------------------------------------------------


def grow_at(t0, rate=0.8, base=1.0):
    """alpha(t) whose amplitude grows exponentially, base deg at t0."""
    return lambda t: base * DEG * math.exp(rate * (t - t0)) * math.sin(6.3 * t) + 1e-5 * t


def test_alpha_guard_opens_when_the_envelope_reaches_the_guard_inside_the_window():
    params = DeployLogicParameters(policy="alpha_guard", alpha_guard_deg=5.0)
    logic = DeployStateMachine(params)
    alpha = grow_at(24.0)  # 5 deg amplitude ~2 s later, at Mach ~1.8
    issued, _ = fly(logic, 3500, alpha=alpha)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    assert chute.reason.startswith("alpha_guard")
    assert chute.sensed_alpha_envelope >= 5.0 * DEG
    # the envelope is a peak of |alpha| seen within the last envelope window
    peaks = [abs(alpha(k * DT)) for k in range(chute.step - 99, chute.step + 1)]
    assert chute.sensed_alpha_envelope <= max(peaks) + 1e-12
    assert 1.1 <= chute.sensed_mach <= 2.6


def test_alpha_guard_waits_for_the_window_then_opens_at_once():
    logic = DeployStateMachine(DeployLogicParameters(policy="alpha_guard"))
    issued, _ = fly(logic, 3500, alpha=lambda t: 8.0 * DEG * math.sin(6.3 * t) + 1e-5 * t)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    entry = next(t for t in logic.history if t.state == "CHUTE_ARMED")
    assert chute.sim_time == pytest.approx(entry.time) and chute.reason.startswith("alpha_guard")
    assert chute.sensed_mach <= 2.6


def test_alpha_guard_opens_at_the_window_floor_if_alpha_stays_small():
    logic = DeployStateMachine(DeployLogicParameters(policy="alpha_guard"))
    issued, _ = fly(logic, 4000)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    assert chute.reason.startswith("window_floor") and chute.sensed_mach <= 1.1


def test_combined_takes_the_earlier_of_guard_and_target():
    late = grow_at(27.0)  # would reach the guard after Mach 2.0 (t = 25 s)
    early = grow_at(22.0)
    for alpha, expected in ((late, "mach_target"), (early, "alpha_guard")):
        logic = DeployStateMachine(DeployLogicParameters(policy="combined", mach_target=2.0))
        issued, _ = fly(logic, 3500, alpha=alpha)
        (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
        assert chute.reason.startswith(expected)


def test_the_envelope_estimator_rejects_a_single_sample_spike():
    logic = DeployStateMachine(DeployLogicParameters(policy="alpha_guard"))

    def alpha(t):
        return (20.0 * DEG if round(t / DT) == 2300 else 0.5 * DEG * math.sin(6.3 * t)) + 1e-5 * t

    issued, _ = fly(logic, 3500, alpha=alpha)
    (chute,) = by_type(issued, CommandType.PARACHUTE_DEPLOY)
    assert chute.reason.startswith("window_floor")


def test_command_carries_its_reason_and_the_sensed_values():
    logic = DeployStateMachine(DeployLogicParameters(policy="mach_target"))
    issued, _ = fly(logic, 2000)
    ((k, siad),) = [(k, c) for k, c in issued if c.command == CommandType.SIAD_DEPLOY]
    assert siad.step == k and siad.sim_time == pytest.approx(k * DT)
    assert siad.sensed_mach == mach_profile(k * DT)
    assert math.isfinite(siad.sensed_alpha) and siad.state == "SIAD_DEPLOYED"
    assert siad.as_dict()["command"] == "SIAD_DEPLOY" and siad.reason.startswith("siad_mach")


# --- parameters -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "changes, key",
    [
        ({"policy": "sometimes"}, "deploy_logic.policy"),
        ({"chute_window_min_mach": 2.7}, "deploy_logic.chute_window_min_mach"),
        ({"mach_target": 3.0}, "deploy_logic.mach_target"),
        ({"logic_rate_hz": 30.0}, "deploy_logic.logic_rate_hz"),
        ({"staleness_limit_s": -1.0}, "deploy_logic.staleness_limit_s"),
        ({"siad_persistence": 0}, "deploy_logic.siad_persistence"),
        ({"spike_filter_samples": 2}, "deploy_logic.spike_filter_samples"),
        ({"alpha_guard_deg": 0.0}, "deploy_logic.alpha_guard_deg"),
        ({"siad_arm_mach": 4.0}, "deploy_logic.siad_arm_mach"),
    ],
)
def test_invalid_parameters_name_the_key(changes, key):
    with pytest.raises(ConfigurationError, match=key):
        replace(DeployLogicParameters(), **changes)


def test_parameters_round_trip_and_reject_unknown_names():
    params = DeployLogicParameters(policy="alpha_guard", alpha_guard_deg=4.0)
    assert DeployLogicParameters.from_parameters(params.to_parameters()) == params
    with pytest.raises(ConfigurationError, match="deploy_logic.guard"):
        DeployLogicParameters.from_parameters({"guard": 1.0})


def test_default_window_top_is_at_least_mach_2_5():
    params = DeployLogicParameters()
    assert params.chute_window_max_mach >= 2.5
    assert params.chute_window_min_mach <= params.mach_target <= params.chute_window_max_mach
