"""Deploy logic: the SIAD and parachute deployment state machine (pure Python, no ROS).

Inputs are sensed air data only (`core.sensors.SensedAirData` or anything with
its fields: step, time, mach, mach_valid, alpha [rad], alpha_valid); the logic
never sees truth. Outputs are latched commands: each command type is issued at
most once per flight, with its reason and the sensed values it was based on.

Use
---
    logic = DeployStateMachine(DeployLogicParameters(policy="combined"))
    for every physics step k:                       # t_k = k dt
        commands = logic.step(k, t_k, sample_k)     # sample_k: delivered at k, or None

`step` feeds the sample to the input monitors (`on_air_data`) and, on the
logic's rate ticks (k % (1 / (logic_rate_hz dt)) == 0; default 20 Hz, every 5th
step), runs the state machine (`update`) on the latest delivered data. A ROS
node can call `on_air_data` from its subscription and `update` on its ticks
instead, in that order within a step.

States and transitions (evaluated on logic ticks; several may chain in one tick)
--------------------------------------------------------------------------------
    CRUISE        -> SIAD_ARMED      sensed Mach <= siad_arm_mach (5.5), persistent
    SIAD_ARMED    -> SIAD_DEPLOYED   sensed Mach <= siad_mach (5.0), persistent: SIAD_DEPLOY
    SIAD_DEPLOYED -> CHUTE_ARMED     sensed Mach <= chute_window_max_mach (2.6), persistent
    CHUTE_ARMED   -> CHUTE_DEPLOYED  the parachute policy fires: PARACHUTE_DEPLOY
    any but CHUTE_DEPLOYED -> SAFE   the Mach input is disqualified (stale, frozen, implausible)
    SAFE          -> SAFE            siad_backup_time_s after the logic's start: SIAD_DEPLOY
                                     (if not yet issued)
    SAFE          -> CHUTE_DEPLOYED  chute_backup_delay_s after the SIAD command: PARACHUTE_DEPLOY

"Persistent" is the persistence filter: the condition holds on N consecutive
logic ticks that each saw a new valid sample (siad_persistence, chute_persistence;
default 3). A tick with a new valid sample that fails the condition resets the
count; a tick without a new valid sample neither counts nor resets, so a slow
sensor cannot be counted twice. A single noise spike below the threshold
therefore never fires a command.

Every command's reason starts with its trigger, a keyword and a colon:
siad_mach, alpha_guard, mach_target, window_floor, alpha_lost, backup_timer.

Parachute policies (in CHUTE_ARMED, i.e. sensed Mach inside the window)
-----------------------------------------------------------------------
- mach_target: open at sensed Mach <= mach_target (persistent).
- alpha_guard: open as soon as the sensed alpha envelope reaches alpha_guard_deg
  (the envelope "nears" the 10 deg limit); if it never does, open at the
  window's floor (sensed Mach <= chute_window_min_mach, persistent).
- combined: the first of alpha_guard and mach_target (floor as a last resort).
mach_target and combined need chute_window_min_mach <= mach_target <= chute_window_max_mach.

Alpha envelope estimator: each valid |alpha| sample first goes through a
median-of-`spike_filter_samples` (3) filter over the latest valid samples, which
removes single-sample spikes, then a peak hold over a sliding window of
envelope_window_s (1.0 s). One second is about one pitch period of the inflated
isotensoid in the parachute window (0.9 s at Mach 2.6, 1.06 s at Mach 2.2 in
this simulator) and more than half the tension cone's (1.5-1.7 s); since |alpha|
peaks twice per period, a window of at least half a period always holds the
latest peak, and a longer one only adds lag when the amplitude decays.

Input monitors (per input, Mach and alpha)
------------------------------------------
- staleness watchdog: no valid sample received for more than staleness_limit_s
  (0.5 s) -> the input is disqualified ("stale"). Before the first sample the
  age counts from the logic's first call.
- frozen detector: frozen_samples (25) identical consecutive valid samples ->
  disqualified ("frozen"); a real sensor's output moves by at least its noise
  or its quantum from sample to sample, a frozen one repeats itself bit for bit.
  0 disables it. An input that is exactly constant in truth and noise-free
  is indistinguishable from a frozen one.
- Mach plausibility: a valid Mach sample further from the last accepted one
  than mach_jump_limit + mach_max_rate * (time between them) (0.1 + 1.0/s x dt)
  is rejected as an outlier: it is not used, refreshes no watchdog and counts
  for no persistence filter, so a single wild spike is simply dropped.
  mach_jump_samples (5) consecutive rejections -> disqualified ("implausible"):
  the sensor has stepped. At 50 Hz this catches bias steps above ~0.2
  (0.1 + 1.0/s x 0.1 s); smaller steps are absorbed by the rate allowance and,
  like any bias a single-string sensor cannot see, shift the deployment.
A disqualified input stays disqualified for the rest of the flight (latched):
flight software does not re-trust a sensor it has caught misbehaving.

Fallbacks (the FAULT/SAFE semantics)
------------------------------------
- Mach disqualified before the parachute command -> SAFE: sensed Mach is no
  longer used; the remaining commands come from backup timers: the SIAD at
  siad_backup_time_s after the logic's start (default 7.2 s: the nominal
  Table-1 trajectory reaches Mach 5 at 7.15 s), immediately if that time has
  passed, and the parachute chute_backup_delay_s after the SIAD command
  (default 11.0 s: Mach ~2.55 on the nominal trajectories of both SIADs, just
  inside the window's top, where the amplitude is still small).
- Alpha disqualified, policy alpha_guard or combined -> the alpha guard is
  blind, so the parachute opens at once when the window is entered (or at
  once, if already inside): the earliest qualified Mach is where the
  oscillation, which grows below Mach 2.8, is smallest. The state stays
  nominal (Mach is still good). With mach_target, alpha is not used and its
  loss is only reported.

Default parachute window [1.1, 2.6] (chute_window_min/max_mach)
---------------------------------------------------------------
Heritage Viking-type disk-gap-band parachutes were qualified for roughly
Mach 1.1-2.2 (Viking BLDT flight tests Mach 0.5-2.0; MSL qualified for
deployment up to Mach 2.2). A window capped at 2.2 would leave the alpha
guard nothing to act on for a SIAD vehicle: the paper's nominal isotensoid
exceeds 10 deg at Mach 2.37 and the tension cone at 2.15, so by the time the
vehicle is inside a 2.2-capped window the limit is already exceeded or about
to be. The upper bound must sit above the Mach at which the amplitude reaches
the guard level (hence the issue's ">= 2.5"), yet below the Mach 2.8 onset of
the instability, above which opening early buys nothing. 2.6 is the highest
Mach with DGB heritage: a reefed 12.2 m DGB deployed in flight at Mach 2.58
(NASA TN D-6469, 1971), Viking DGB scale models tested through Mach 2.6
(NASA CR-149377), MSL subscale DGB wind-tunnel tests at Mach 2-2.5. Using
2.2-2.6 requires extending the parachute's qualification, which this
simulator's campaigns are meant to motivate. The floor 1.1 is the heritage
lower bound (Viking deployed at Mach ~1.1).

Guard level alpha_guard_deg = 5.0. The guard can only act on |alpha| it has
seen, and near Mach 2.3-2.6 the amplitude grows by up to ~1.8x from one |alpha|
peak to the next (half a pitch period) under dispersed pitch damping: a peak
just under the guard can be followed by one 1.8x larger, which the logic then
catches mid-rise, 50-90 ms late (one 20 Hz tick, the median filter's sample,
the sensor latency), while alpha moves at up to ~70 deg/s. 5.0 x 1.8 = 9 deg
leaves ~1 deg for sensed-alpha error (noise ~0.2 deg, bias ~0.2-0.5 deg) below
the 10 deg Phoenix limit. Checked on a grid of 72 dispersed cases (both SIADs,
C_mq scale 0.8-1.3, Mach shift -0.2..0.2, density 0.9-1.1, alpha_0 1-3 deg,
0.2 deg sensor noise): worst |alpha_true| at the command 9.4 deg with 5.0;
a 6.0 deg guard already lets 10.6 deg through.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, fields
from enum import IntEnum, StrEnum

from ..config import schema
from ..core.sensors import SensedAirData, rate_steps
from ..errors import ConfigurationError

DEG = math.pi / 180.0


class State(StrEnum):
    CRUISE = "CRUISE"
    SIAD_ARMED = "SIAD_ARMED"
    SIAD_DEPLOYED = "SIAD_DEPLOYED"
    CHUTE_ARMED = "CHUTE_ARMED"
    CHUTE_DEPLOYED = "CHUTE_DEPLOYED"
    SAFE = "SAFE"


class CommandType(IntEnum):
    """Values match siad_msgs/msg/DeployCommand's constants."""

    SIAD_DEPLOY = 1
    PARACHUTE_DEPLOY = 2


POLICIES = schema.POLICIES
ALPHA_POLICIES = ("alpha_guard", "combined")
MACH_POLICIES = ("mach_target", "combined")


@dataclass(frozen=True)
class DeployLogicParameters:
    """Thresholds and timers of the deploy logic; validated on construction.

    Units: Mach 1, angles deg, times s, rates Hz. See the module docstring
    for what each does and why the defaults are what they are.
    """

    policy: str = "combined"  # mach_target | alpha_guard | combined
    logic_rate_hz: float = 20.0  # Hz, the logic's tick rate
    physics_dt: float = 0.01  # s, lockstep step
    siad_arm_mach: float = 5.5
    siad_mach: float = 5.0
    siad_persistence: int = 3  # logic ticks
    mach_target: float = 2.0
    chute_window_min_mach: float = 1.1
    chute_window_max_mach: float = 2.6
    chute_persistence: int = 3  # logic ticks
    alpha_guard_deg: float = 5.0  # deg
    envelope_window_s: float = 1.0  # s
    spike_filter_samples: int = 3  # median length, odd
    staleness_limit_s: float = 0.5  # s
    frozen_samples: int = 25  # identical consecutive valid samples; 0 = off
    mach_jump_limit: float = 0.1  # 1
    mach_max_rate: float = 1.0  # 1/s
    mach_jump_samples: int = 5  # consecutive implausible samples that disqualify Mach
    siad_backup_time_s: float = 7.2  # s after the logic's start
    chute_backup_delay_s: float = 11.0  # s after the SIAD command

    def __post_init__(self) -> None:
        """Each value against its entry of the parameter schema (config/schema.py, which holds
        the accepted ranges once), then the relations between them."""
        p = "deploy_logic."
        for f in fields(self):
            if f.name in ("physics_dt", "logic_rate_hz"):
                continue
            object.__setattr__(self, f.name, schema.param(p + f.name).check(getattr(self, f.name)))
        if not (isinstance(self.physics_dt, float) and 1e-4 <= self.physics_dt <= 1.0):
            raise ConfigurationError(f"{p}physics_dt={self.physics_dt!r}: accepted is a step in [1e-4, 1] s")
        rate_steps(self.logic_rate_hz, self.physics_dt, p + "logic_rate_hz")
        if self.siad_arm_mach < self.siad_mach:
            raise ConfigurationError(
                f"{p}siad_arm_mach={self.siad_arm_mach!r} < siad_mach="
                f"{self.siad_mach!r}: accepted is siad_arm_mach >= siad_mach"
            )
        if self.chute_window_min_mach > self.chute_window_max_mach:
            raise ConfigurationError(
                f"{p}chute_window_min_mach={self.chute_window_min_mach!r} > chute_window_max_mach="
                f"{self.chute_window_max_mach!r}: accepted is min <= max"
            )
        if self.chute_window_max_mach >= self.siad_mach:
            raise ConfigurationError(
                f"{p}chute_window_max_mach={self.chute_window_max_mach!r}: accepted is a Mach below "
                f"siad_mach={self.siad_mach!r}"
            )
        if self.policy in MACH_POLICIES and not (
            self.chute_window_min_mach <= self.mach_target <= self.chute_window_max_mach
        ):
            raise ConfigurationError(
                f"{p}mach_target={self.mach_target!r}: accepted is a Mach inside the parachute window "
                f"[{self.chute_window_min_mach:g}, {self.chute_window_max_mach:g}] for policy "
                f"{self.policy}"
            )
        if self.spike_filter_samples % 2 == 0:
            raise ConfigurationError(
                f"{p}spike_filter_samples={self.spike_filter_samples!r}: "
                "accepted is an odd integer in [1, 15]"
            )
        logic_period = self.logic_period_steps * self.physics_dt
        if self.staleness_limit_s < logic_period - 1e-12:
            raise ConfigurationError(
                f"{p}staleness_limit_s={self.staleness_limit_s!r}: accepted is at least one logic "
                f"period ({logic_period:g} s)"
            )

    @property
    def logic_period_steps(self) -> int:
        return rate_steps(self.logic_rate_hz, self.physics_dt, "deploy_logic.logic_rate_hz")

    def to_parameters(self) -> dict:
        """Flat {name: value} (ROS node parameters); floats, ints and one string."""
        return asdict(self)

    @classmethod
    def from_parameters(cls, params: dict) -> DeployLogicParameters:
        names = {f.name: f for f in fields(cls)}
        unknown = sorted(set(params) - set(names))
        if unknown:
            raise ConfigurationError(
                f"deploy_logic.{unknown[0]}: unknown key; accepted are {', '.join(names)}"
            )
        values = {}
        for key, value in params.items():
            default = getattr(cls, key)
            if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            values[key] = value
        return cls(**values)


@dataclass(frozen=True)
class Command:
    """One latched deployment command."""

    command: CommandType
    reason: str
    state: str  # logic state after issuing
    sensed_mach: float  # 1 (latest valid; NaN if none)
    sensed_alpha: float  # rad (latest valid; NaN if none)
    sensed_alpha_envelope: float  # rad (NaN if unknown)
    sim_time: float  # s
    step: int

    @property
    def name(self) -> str:
        return self.command.name

    def as_dict(self) -> dict:
        d = asdict(self)
        d["command"] = self.command.name
        return d


@dataclass(frozen=True)
class DeployStatus:
    """The DeployLogicStatus message's fields."""

    step: int
    time: float
    state: str
    sensed_mach: float
    sensed_alpha_envelope: float
    input_stale: bool
    siad_commanded: bool
    parachute_commanded: bool
    siad_command_time: float
    parachute_command_time: float
    fault: str

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Transition:
    step: int
    time: float
    state: str  # state entered
    reason: str


class InputMonitor:
    """Latest valid value, staleness, frozen detection and disqualification of one input."""

    def __init__(self, name: str, frozen_samples: int):
        self.name = name
        self.frozen_samples = frozen_samples
        self.value = math.nan  # latest valid value
        self.time: float | None = None  # receive time of the latest valid value
        self.fresh = False  # a new valid sample arrived since the last logic tick
        self.repeats = 0  # length of the current run of identical valid samples
        self.rejected = 0  # consecutive samples rejected as implausible
        self.fault: str | None = None  # why it was disqualified (latched), None while healthy

    @property
    def healthy(self) -> bool:
        return self.fault is None

    def accept(self, time: float, value: float) -> bool:
        """A valid sample; False if the input is (or just became) disqualified."""
        if self.fault is not None:
            return False
        self.repeats = self.repeats + 1 if value == self.value else 1
        self.value, self.time, self.fresh = value, time, True
        if self.frozen_samples and self.repeats >= self.frozen_samples:
            self.fault = (
                f"{self.name} frozen: {self.repeats} identical samples ({self.value:.6g}) by t={time:.2f} s"
            )
            return False
        return True

    def age(self, now: float, start: float) -> float:
        return now - (self.time if self.time is not None else start)


class PersistenceFilter:
    """Counts consecutive logic ticks with a new valid sample on which a condition held."""

    def __init__(self, required: int):
        self.required = required
        self.count = 0

    def update(self, fresh: bool, condition: bool) -> bool:
        if fresh:
            self.count = self.count + 1 if condition else 0
        return self.count >= self.required

    def reset(self) -> None:
        self.count = 0


class AlphaEnvelope:
    """Median-filtered peak hold of |alpha| over a sliding time window (rad)."""

    def __init__(self, window_s: float, median_samples: int):
        self.window = window_s
        self.median_samples = median_samples
        self._recent: deque = deque(maxlen=median_samples)
        self._peaks: deque = deque()  # (time, value), values decreasing: sliding maximum

    def add(self, time: float, alpha: float) -> None:
        self._recent.append(abs(alpha))
        if len(self._recent) < self.median_samples:
            return
        value = sorted(self._recent)[self.median_samples // 2]
        peaks = self._peaks
        while peaks and peaks[-1][1] <= value:
            peaks.pop()
        peaks.append((time, value))

    def value(self, now: float) -> float:
        peaks = self._peaks
        while peaks and peaks[0][0] <= now - self.window + 1e-9:
            peaks.popleft()
        return peaks[0][1] if peaks else math.nan


class DeployStateMachine:
    """The deploy logic; see the module docstring for states, transitions and fallbacks."""

    def __init__(self, parameters: DeployLogicParameters | None = None):
        self.p = p = parameters or DeployLogicParameters()
        self.period = p.logic_period_steps
        self.state = State.CRUISE
        self.mach = InputMonitor("mach", p.frozen_samples)
        self.alpha = InputMonitor("alpha", p.frozen_samples)
        self.envelope = AlphaEnvelope(p.envelope_window_s, p.spike_filter_samples)
        self.commands: list[Command] = []
        self.history: list[Transition] = []
        self.faults: list[str] = []
        self.start_time: float | None = None
        self.step_index = 0
        self.time = 0.0
        self.siad_time: float | None = None
        self.chute_time: float | None = None
        self._filters = {
            name: PersistenceFilter(n)
            for name, n in (
                ("arm", p.siad_persistence),
                ("siad", p.siad_persistence),
                ("chute_arm", p.chute_persistence),
                ("target", p.chute_persistence),
                ("floor", p.chute_persistence),
            )
        }
        self._handlers = {
            State.CRUISE: self._cruise,
            State.SIAD_ARMED: self._siad_armed,
            State.SIAD_DEPLOYED: self._siad_deployed,
            State.CHUTE_ARMED: self._chute_armed,
            State.CHUTE_DEPLOYED: self._done,
            State.SAFE: self._safe,
        }
        self._alpha_guard_rad = p.alpha_guard_deg * DEG
        self._reported: set = set()
        self._new: list[Command] = []

    # --- inputs -------------------------------------------------------------------------------

    def on_air_data(self, sample: SensedAirData) -> None:
        """Feed one delivered sample to the input monitors (every sample, not only on ticks)."""
        t = float(sample.time)
        if self.start_time is None:
            self.start_time = t
        if sample.mach_valid and math.isfinite(sample.mach):
            m = float(sample.mach)
            mon = self.mach
            plausible = True
            if mon.healthy and mon.time is not None:
                allowed = self.p.mach_jump_limit + self.p.mach_max_rate * (t - mon.time)
                plausible = abs(m - mon.value) <= allowed
                mon.rejected = 0 if plausible else mon.rejected + 1
                if mon.rejected >= self.p.mach_jump_samples:
                    mon.fault = (
                        f"mach implausible: {mon.rejected} consecutive samples off the last "
                        f"accepted one, {m - mon.value:+.3f} in {t - mon.time:.2f} s at "
                        f"t={t:.2f} s (limit {allowed:.3f})"
                    )
            if plausible:
                mon.accept(t, m)
        if sample.alpha_valid and math.isfinite(sample.alpha):
            a = float(sample.alpha)
            if self.alpha.accept(t, a):
                self.envelope.add(t, a)

    def step(self, step: int, time: float, sample: SensedAirData | None = None) -> list[Command]:
        """One physics step: feed the sample (if any), then run a logic tick if this is one."""
        if sample is not None:
            self.on_air_data(sample)
        if step % self.period == 0:
            return self.update(step, time)
        return []

    def is_tick(self, step: int) -> bool:
        return step % self.period == 0

    # --- the state machine --------------------------------------------------------------------

    def update(self, step: int, time: float) -> list[Command]:
        """One logic tick at sim time `time`; returns the commands issued at this tick."""
        if self.start_time is None:
            self.start_time = time
        if not self.history:
            self.history.append(Transition(step, time, self.state.value, "start"))
        self.step_index, self.time = step, time
        self._new = []
        for mon in (self.mach, self.alpha):
            if mon.healthy and mon.age(time, self.start_time) > self.p.staleness_limit_s:
                since = "the start" if mon.time is None else f"t={mon.time:.2f} s"
                mon.fault = (
                    f"{mon.name} stale: no valid sample since {since} "
                    f"(> {self.p.staleness_limit_s:g} s) at t={time:.2f} s"
                )
            if mon.fault is not None and mon.name not in self._reported:
                self._reported.add(mon.name)
                self.faults.append(mon.fault)
        if not self.mach.healthy and self.state not in (State.SAFE, State.CHUTE_DEPLOYED):
            self._enter(State.SAFE, f"Mach input lost ({self.mach.fault}): backup timers")
        for _ in range(len(State)):
            before = self.state
            self._handlers[self.state]()
            if self.state == before:
                break
        self.mach.fresh = self.alpha.fresh = False
        return self._new

    def _enter(self, state: State, reason: str) -> None:
        self.state = state
        self.history.append(Transition(self.step_index, self.time, state.value, reason))

    def _issue(self, kind: CommandType, reason: str, next_state: State) -> None:
        if any(c.command == kind for c in self.commands):
            return  # latched: never twice
        if next_state != self.state:
            self._enter(next_state, reason)
        command = Command(
            kind,
            reason,
            self.state.value,
            self.mach.value,
            self.alpha.value,
            self.envelope_value(),
            self.time,
            self.step_index,
        )
        self.commands.append(command)
        self._new.append(command)
        if kind == CommandType.SIAD_DEPLOY:
            self.siad_time = self.time
        else:
            self.chute_time = self.time

    def _mach_gate(self, name: str, threshold: float) -> bool:
        mon = self.mach
        return self._filters[name].update(mon.fresh, mon.value <= threshold)

    def _cruise(self) -> None:
        if self._mach_gate("arm", self.p.siad_arm_mach):
            self._enter(State.SIAD_ARMED, f"sensed Mach {self.mach.value:.3f} <= {self.p.siad_arm_mach:g}")

    def _siad_armed(self) -> None:
        p = self.p
        if self._mach_gate("siad", p.siad_mach):
            self._issue(
                CommandType.SIAD_DEPLOY,
                f"siad_mach: sensed Mach {self.mach.value:.3f} <= {p.siad_mach:g} on "
                f"{p.siad_persistence} consecutive ticks",
                State.SIAD_DEPLOYED,
            )

    def _siad_deployed(self) -> None:
        p = self.p
        if self._mach_gate("chute_arm", p.chute_window_max_mach):
            self._enter(
                State.CHUTE_ARMED,
                f"sensed Mach {self.mach.value:.3f} <= window top {p.chute_window_max_mach:g}",
            )

    def _chute_armed(self) -> None:
        p = self.p
        mach = self.mach.value
        # every filter sees every tick, whichever condition fires
        target = self._mach_gate("target", p.mach_target)
        floor = self._mach_gate("floor", p.chute_window_min_mach)
        envelope = self.envelope_value()
        reason = None
        if p.policy in ALPHA_POLICIES and not self.alpha.healthy:
            reason = (
                f"alpha_lost: alpha guard blind ({self.alpha.fault}); opening inside the "
                f"window at sensed Mach {mach:.3f}"
            )
        elif p.policy in ALPHA_POLICIES and envelope >= self._alpha_guard_rad:
            reason = (
                f"alpha_guard: sensed alpha envelope {envelope / DEG:.2f} deg >= "
                f"{p.alpha_guard_deg:g} deg at sensed Mach {mach:.3f}"
            )
        elif p.policy in MACH_POLICIES and target:
            reason = f"mach_target: sensed Mach {mach:.3f} <= {p.mach_target:g}"
        elif floor:
            reason = f"window_floor: sensed Mach {mach:.3f} <= {p.chute_window_min_mach:g}"
        if reason is not None:
            self._issue(CommandType.PARACHUTE_DEPLOY, reason, State.CHUTE_DEPLOYED)

    def _safe(self) -> None:
        p = self.p
        start = self.start_time if self.start_time is not None else self.time
        if self.siad_time is None and self.time - start >= p.siad_backup_time_s - 1e-9:
            self._issue(
                CommandType.SIAD_DEPLOY,
                f"backup_timer: {self.time - start:.2f} s >= "
                f"siad_backup_time_s {p.siad_backup_time_s:g} s (SAFE)",
                State.SAFE,
            )
        if (
            self.siad_time is not None
            and self.chute_time is None
            and self.time - self.siad_time >= p.chute_backup_delay_s - 1e-9
        ):
            self._issue(
                CommandType.PARACHUTE_DEPLOY,
                f"backup_timer: {self.time - self.siad_time:.2f} s after the SIAD command "
                f">= chute_backup_delay_s {p.chute_backup_delay_s:g} s (SAFE)",
                State.CHUTE_DEPLOYED,
            )

    def _done(self) -> None:
        pass

    # --- outputs ------------------------------------------------------------------------------

    def envelope_value(self) -> float:
        """Sensed alpha envelope (rad) at the latest tick; NaN if unknown or alpha disqualified."""
        if not self.alpha.healthy:
            return math.nan
        return self.envelope.value(self.time)

    @property
    def siad_commanded(self) -> bool:
        return self.siad_time is not None

    @property
    def parachute_commanded(self) -> bool:
        return self.chute_time is not None

    def status(self) -> DeployStatus:
        """Fields of siad_msgs/DeployLogicStatus at the latest tick."""
        start = self.start_time if self.start_time is not None else self.time
        stale = any(m.age(self.time, start) > self.p.staleness_limit_s for m in (self.mach, self.alpha))
        return DeployStatus(
            step=self.step_index,
            time=self.time,
            state=self.state.value,
            sensed_mach=self.mach.value,
            sensed_alpha_envelope=self.envelope_value(),
            input_stale=stale,
            siad_commanded=self.siad_commanded,
            parachute_commanded=self.parachute_commanded,
            siad_command_time=math.nan if self.siad_time is None else self.siad_time,
            parachute_command_time=math.nan if self.chute_time is None else self.chute_time,
            fault=self.faults[-1] if self.faults else "",
        )
