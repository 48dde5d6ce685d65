"""Sensor models of the flight software's air data: sensed Mach and sensed angle of attack.

Pure numpy, no ROS. One `AirDataSensor` holds two independent channels, "mach"
(navigation- or air-data-derived Mach number, unit 1) and "alpha" (angle of
attack; configured in deg, delivered in rad). The deploy logic only ever sees
the output of this model; truth stays on its own topics.

Timing (the ROS graph's lockstep, dt = 0.01 s by default): `sample()` must be
called at every step k with the truth of step k. A channel delivers an output
only on its output-rate ticks, k % (1 / (rate_hz dt)) == 0, and the value it
delivers at step k is the measurement of step k - latency_s / dt (a truth
buffer holds the older steps; during the first latency steps it delivers
nothing). Both the output period and the latency must be whole multiples of dt.

Error model of one channel at an output tick, in the channel's unit
(Mach: 1, alpha: deg), with x the (delayed) true value:

    y = (1 + scale_factor_error) x + bias + bias_step(t) + g + w
    g <- phi g + gm_sigma sqrt(1 - phi^2) n1,   phi = exp(-T / gm_tau_s)   (first-order
         Gauss-Markov, T the output period; g starts from its stationary N(0, gm_sigma^2))
    w  = white_sigma n2
    y <- quantization * round(y / quantization)      (if quantization > 0)

n1, n2 are standard normal draws from the channel's own numpy Generator,
seeded from (seed, channel index); two draws are taken at every output tick
whatever the configuration and the faults, so a fault or a change of one
channel never shifts the random stream of the other channel or of other
ticks. Same seed, same configuration: the same outputs, bit for bit.

Fault injection (time windows [start_s, end_s) on the delivery time t_k;
end_s = None means to the end of the run):

- dropout: the channel delivers nothing. In a `SensedAirData` its value is
  NaN and its valid flag False; when no channel delivers at a step there is
  no output at all (`sample()` returns None, no AirData message is published).
- frozen: the channel repeats its last delivered value, bit for bit, with the
  valid flag still True -- the dangerous case, since nothing in the message
  says the data are bad. If nothing was delivered before the window, the
  first output in the window is the value that sticks.
- bias_step: `bias` (channel unit) is added to every output from start_s on
  (until end_s, if given).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from ..errors import ConfigurationError

CHANNELS = ("mach", "alpha")
"""Channel names, in the order of their random streams."""

CHANNEL_UNITS = {"mach": "1", "alpha": "deg"}
FAULT_KINDS = ("dropout", "frozen", "bias_step")
FAULT_CHANNELS = ("mach", "alpha", "both")
DEG = math.pi / 180.0
_BLOCK = 512  # normal draws fetched from the Generator at a time (pairs per tick)
_TOL = 1e-9


def _finite(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def steps_of(seconds: float, dt: float, key: str, accepted: str, allow_zero: bool) -> int:
    """seconds as a whole number of steps of dt, or ConfigurationError naming key."""
    if not _finite(seconds) or seconds < 0.0 or (seconds == 0.0 and not allow_zero):
        raise ConfigurationError(f"{key}={seconds!r}: accepted is {accepted}")
    n = round(seconds / dt)
    if abs(n * dt - seconds) > _TOL * max(1.0, seconds) or (n == 0 and not allow_zero):
        raise ConfigurationError(
            f"{key}={seconds!r}: accepted is {accepted}, a whole multiple of dt = {dt:g} s"
        )
    return int(n)


def rate_steps(rate_hz: float, dt: float, key: str) -> int:
    """Steps between two outputs of a rate (the period 1 / rate_hz must be a multiple of dt)."""
    top = 1.0 / dt
    if not _finite(rate_hz) or rate_hz <= 0.0 or rate_hz > top * (1 + _TOL):
        raise ConfigurationError(
            f"{key}={rate_hz!r}: accepted is a rate in (0, {top:g}] Hz whose "
            f"period is a whole multiple of dt = {dt:g} s"
        )
    n = round(1.0 / (rate_hz * dt))
    if n < 1 or abs(n * rate_hz * dt - 1.0) > 1e-6:
        examples = ", ".join(f"{top / k:g}" for k in (1, 2, 4, 5, 10, 20))
        raise ConfigurationError(
            f"{key}={rate_hz!r}: accepted is a rate whose period is a whole "
            f"multiple of dt = {dt:g} s, e.g. {examples} Hz"
        )
    return int(n)


@dataclass(frozen=True)
class ChannelConfig:
    """Error model, rate and latency of one channel. Values in the channel's unit
    (Mach channel: 1; alpha channel: deg); validated by SensorConfig."""

    rate_hz: float = 50.0  # output rate, Hz
    latency_s: float = 0.02  # transport + processing delay, s
    white_sigma: float = 0.0  # white noise, 1-sigma per output
    gm_sigma: float = 0.0  # first-order Gauss-Markov noise, steady-state 1-sigma
    gm_tau_s: float = 10.0  # Gauss-Markov correlation time, s
    bias: float = 0.0  # constant bias
    scale_factor_error: float = 0.0  # fractional scale factor error (0.01 = +1 %)
    quantization: float = 0.0  # output resolution; 0 = none

    def validate(self, prefix: str, dt: float) -> tuple[int, int]:
        """Check every field; returns (output period in steps, latency in steps)."""
        unit = CHANNEL_UNITS.get(prefix.rsplit(".", 1)[-1], "channel unit")
        for name in ("white_sigma", "gm_sigma", "quantization"):
            value = getattr(self, name)
            if not _finite(value) or value < 0.0:
                raise ConfigurationError(f"{prefix}.{name}={value!r}: accepted is a number >= 0 ({unit})")
        if not _finite(self.gm_tau_s) or self.gm_tau_s <= 0.0:
            raise ConfigurationError(f"{prefix}.gm_tau_s={self.gm_tau_s!r}: accepted is a number > 0 s")
        if not _finite(self.bias):
            raise ConfigurationError(f"{prefix}.bias={self.bias!r}: accepted is a finite number ({unit})")
        if not _finite(self.scale_factor_error) or not -0.5 <= self.scale_factor_error <= 0.5:
            raise ConfigurationError(
                f"{prefix}.scale_factor_error={self.scale_factor_error!r}: "
                "accepted is a fraction in [-0.5, 0.5]"
            )
        period = rate_steps(self.rate_hz, dt, f"{prefix}.rate_hz")
        latency = steps_of(self.latency_s, dt, f"{prefix}.latency_s", "a delay in [0, 5] s", True)
        if self.latency_s > 5.0:
            raise ConfigurationError(
                f"{prefix}.latency_s={self.latency_s!r}: accepted is a delay in [0, 5] s"
            )
        return period, latency


@dataclass(frozen=True)
class FaultWindow:
    """One injected fault; times are delivery (sim) times in s."""

    kind: str  # "dropout" | "frozen" | "bias_step"
    channel: str  # "mach" | "alpha" | "both"
    start_s: float
    end_s: float | None = None  # None: until the end of the run
    bias: float = 0.0  # bias_step only, channel unit (Mach 1, alpha deg)

    def validate(self, prefix: str) -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigurationError(f"{prefix}.kind={self.kind!r}: accepted are {', '.join(FAULT_KINDS)}")
        if self.channel not in FAULT_CHANNELS:
            raise ConfigurationError(
                f"{prefix}.channel={self.channel!r}: accepted are {', '.join(FAULT_CHANNELS)}"
            )
        if not _finite(self.start_s) or self.start_s < 0.0:
            raise ConfigurationError(f"{prefix}.start_s={self.start_s!r}: accepted is a time >= 0 s")
        if self.end_s is not None and (not _finite(self.end_s) or self.end_s <= self.start_s):
            raise ConfigurationError(
                f"{prefix}.end_s={self.end_s!r}: accepted is a time > start_s "
                f"= {self.start_s!r} s, or null (until the end of the run)"
            )
        if not _finite(self.bias):
            raise ConfigurationError(f"{prefix}.bias={self.bias!r}: accepted is a finite number")
        if self.kind != "bias_step" and self.bias != 0.0:
            raise ConfigurationError(
                f"{prefix}.bias={self.bias!r}: only a bias_step fault takes a "
                f"bias; accepted for a {self.kind} is 0 or no bias key"
            )
        if self.kind == "bias_step" and self.channel == "both":
            raise ConfigurationError(
                f"{prefix}.channel='both': a bias_step has a unit; accepted are mach and alpha"
            )

    def active(self, time: float) -> bool:
        return time >= self.start_s - _TOL and (self.end_s is None or time < self.end_s - _TOL)

    def applies_to(self, channel: str) -> bool:
        return self.channel == channel or self.channel == "both"


@dataclass(frozen=True)
class SensorConfig:
    """Both channels, the injected faults, the physics step and the seed."""

    mach: ChannelConfig = field(default_factory=ChannelConfig)
    alpha: ChannelConfig = field(default_factory=ChannelConfig)
    faults: tuple = ()
    dt: float = 0.01  # s, lockstep step
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "faults", tuple(self.faults))
        if not _finite(self.dt) or not 1e-4 <= self.dt <= 1.0:
            raise ConfigurationError(f"dt={self.dt!r}: accepted is a step in [1e-4, 1] s")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, (int, np.integer))
            or not 0 <= int(self.seed) < 2**63
        ):
            raise ConfigurationError(f"seed={self.seed!r}: accepted is an integer in [0, 2^63)")
        for name in CHANNELS:
            channel = getattr(self, name)
            if not isinstance(channel, ChannelConfig):
                raise ConfigurationError(f"sensors.{name}: accepted is a ChannelConfig")
            channel.validate(f"sensors.{name}", self.dt)
        for i, fault in enumerate(self.faults):
            if not isinstance(fault, FaultWindow):
                raise ConfigurationError(f"sensors.faults[{i}]: accepted is a FaultWindow")
            fault.validate(f"sensors.faults[{i}]")

    def output_period(self, channel: str) -> float:
        """Seconds between two outputs of a channel."""
        return rate_steps(getattr(self, channel).rate_hz, self.dt, channel) * self.dt

    # --- flat parameter form ---------------------------------------------------------------

    def to_parameters(self) -> dict:
        """Flat {name: value} form: "seed", "dt", "mach.white_sigma", ..., and "faults", a list
        of {kind, channel, start_s, end_s (None: until the end), bias} mappings."""
        out: dict = {"seed": int(self.seed), "dt": float(self.dt)}
        for name in CHANNELS:
            channel = getattr(self, name)
            for f in fields(ChannelConfig):
                out[f"{name}.{f.name}"] = float(getattr(channel, f.name))
        out["faults"] = [
            {
                "kind": f.kind,
                "channel": f.channel,
                "start_s": float(f.start_s),
                "end_s": None if f.end_s is None else float(f.end_s),
                "bias": float(f.bias),
            }
            for f in self.faults
        ]
        return out

    @classmethod
    def from_parameters(cls, params: dict) -> SensorConfig:
        """Inverse of to_parameters (missing names take their defaults); validates."""
        known = {"seed", "dt", "faults"} | {f"{c}.{f.name}" for c in CHANNELS for f in fields(ChannelConfig)}
        unknown = sorted(set(params) - known)
        if unknown:
            raise ConfigurationError(
                f"sensor parameter {unknown[0]!r}: unknown; accepted are {', '.join(sorted(known))}"
            )
        channels = {}
        for name in CHANNELS:
            values = {
                f.name: float(params[f"{name}.{f.name}"])
                for f in fields(ChannelConfig)
                if f"{name}.{f.name}" in params
            }
            channels[name] = ChannelConfig(**values)
        windows = params.get("faults", [])
        if not isinstance(windows, (list, tuple)) or not all(isinstance(w, dict) for w in windows):
            raise ConfigurationError("faults: accepted is a list of {kind, channel, start_s, end_s, bias}")
        faults = tuple(
            FaultWindow(
                w.get("kind", ""),
                w.get("channel", ""),
                w.get("start_s", 0.0),
                w.get("end_s"),
                w.get("bias", 0.0),
            )
            for w in windows
        )
        return cls(
            channels["mach"],
            channels["alpha"],
            faults,
            float(params.get("dt", 0.01)),
            int(params.get("seed", 0)),
        )


@dataclass(frozen=True)
class SensedAirData:
    """One output of the air-data sensor (the AirData message's content).

    time is the delivery time (the message stamp), sample_time the oldest
    measurement time among the channels it carries. A channel without data in
    this output has value NaN and valid False.
    """

    step: int
    time: float  # s, delivery
    mach: float  # 1
    mach_valid: bool
    alpha: float  # rad
    alpha_valid: bool
    sample_time: float  # s

    @property
    def alpha_deg(self) -> float:
        return self.alpha / DEG


class _Channel:
    """Runtime state of one channel (see the module docstring for the model)."""

    def __init__(
        self,
        name: str,
        config: ChannelConfig,
        faults: Sequence[FaultWindow],
        dt: float,
        seed: int,
        index: int,
    ):
        self.name = name
        self.config = config
        self.period, self.latency = config.validate(f"sensors.{name}", dt)
        self.faults = [f for f in faults if f.applies_to(name)]
        self.to_unit = 1.0 / DEG if name == "alpha" else 1.0
        self.rng = np.random.default_rng([int(seed), index])
        self._draws: list[float] = []
        self._next = 0
        period_s = self.period * dt
        self.phi = math.exp(-period_s / config.gm_tau_s)
        self.gm_drive = config.gm_sigma * math.sqrt(max(0.0, 1.0 - self.phi * self.phi))
        self.gm: float | None = None
        self.buffer = [math.nan] * (self.latency + 1)
        self.last_output: float | None = None  # channel unit, last delivered value

    def _normal_pair(self) -> tuple[float, float]:
        if self._next + 2 > len(self._draws):
            self._draws = self.rng.standard_normal(_BLOCK).tolist()
            self._next = 0
        i = self._next
        self._next = i + 2
        return self._draws[i], self._draws[i + 1]

    def store(self, step: int, value: float) -> None:
        self.buffer[step % (self.latency + 1)] = value * self.to_unit

    def output(self, step: int, time: float) -> float | None:
        """The channel's output at this step (channel unit), or None (no tick, warm-up, dropout)."""
        if step % self.period != 0 or step < self.latency:
            return None
        cfg = self.config
        n1, n2 = self._normal_pair()
        if self.gm is None:
            self.gm = cfg.gm_sigma * n1
        else:
            self.gm = self.phi * self.gm + self.gm_drive * n1
        true = self.buffer[(step - self.latency) % (self.latency + 1)]
        if math.isnan(true):  # nothing to measure (outside the pitch model, after the parachute)
            return None
        value = (1.0 + cfg.scale_factor_error) * true + cfg.bias + self.gm + cfg.white_sigma * n2
        frozen = False
        for fault in self.faults:
            if fault.active(time):
                if fault.kind == "dropout":
                    return None
                if fault.kind == "frozen":
                    frozen = True
                else:
                    value += fault.bias
        if cfg.quantization > 0.0:
            value = cfg.quantization * round(value / cfg.quantization)
        if frozen and self.last_output is not None:
            return self.last_output
        self.last_output = value
        return value


class AirDataSensor:
    """Sensed Mach and sensed alpha from truth, seeded; see the module docstring.

    sample(step, time, true_mach, true_alpha) must be called at every step,
    in order, from step 0; it returns the SensedAirData delivered at that step
    or None. true_alpha in rad.
    """

    def __init__(self, config: SensorConfig | None = None):
        self.config = config = config or SensorConfig()
        self.dt = config.dt
        self._channels = [
            _Channel(name, getattr(config, name), config.faults, config.dt, config.seed, index)
            for index, name in enumerate(CHANNELS)
        ]
        self._mach, self._alpha = self._channels
        self._last_step: int | None = None

    def sample(self, step: int, time: float, true_mach: float, true_alpha: float) -> SensedAirData | None:
        expected = 0 if self._last_step is None else self._last_step + 1
        if step != expected:
            raise ValueError(
                f"AirDataSensor.sample: step {step} out of order; expected step "
                f"{expected} (call it at every step, in order, from step 0)"
            )
        self._last_step = step
        mach_ch, alpha_ch = self._mach, self._alpha
        mach_ch.store(step, true_mach)
        alpha_ch.store(step, true_alpha)
        mach = mach_ch.output(step, time)
        alpha = alpha_ch.output(step, time)
        if mach is None and alpha is None:
            return None
        mach_ok = mach is not None and math.isfinite(mach)
        alpha_ok = alpha is not None and math.isfinite(alpha)
        ages = []
        if mach is not None:
            ages.append(mach_ch.latency)
        if alpha is not None:
            ages.append(alpha_ch.latency)
        sample_time = (step - max(ages)) * self.dt
        return SensedAirData(
            step,
            time,
            mach if mach is not None and mach_ok else math.nan,
            mach_ok,
            alpha * DEG if alpha is not None and alpha_ok else math.nan,
            alpha_ok,
            sample_time,
        )
