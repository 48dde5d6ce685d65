"""One case: trajectory, SIAD deployment and pitch oscillation, end to end.

This is the reference ("oracle") path of siad-sim: the Euler trajectory of
trajectory.py, then the RK45 pitch solution of pitch.py over the same nodes.
The node graph must reproduce it. Defaults are the paper's Table 1 initial
state (Mach 6, h = 13.5 km, gamma = 0, alpha = 2 deg, alpha-dot = 0) and its
nominal SIAD deployment at Mach 5.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ConfigurationError
from .aerodynamics import StaticShape
from .atmosphere import Atmosphere, make_atmosphere
from .damping import DampingParameterization
from .metrics import running_peak, value_at
from .pitch import DEG, PitchNodes, PitchSolution, harmonic_envelope, integrate_pitch, pitch_terms
from .reconstruction import PACKAGED, TableVariant
from .trajectory import EndConditions, MachTrigger, TrajectoryHistory, TrajectoryState, integrate_trajectory
from .validity import model_ranges, range_report
from .vehicle import CONFIG_AEROSHELL, MASS_READINGS, Vehicle, resolve_siad

STATIC_MODELS = ("linear", "newtonian")


@dataclass(frozen=True)
class InitialState:
    """Paper Table 1."""

    mach: float = 6.0  # 1
    altitude: float = 13_500.0  # m
    flight_path_angle_deg: float = 0.0  # deg
    alpha_deg: float = 2.0  # deg
    alpha_dot_deg: float = 0.0  # deg/s


@dataclass(frozen=True)
class CaseConfig:
    """Everything that defines one case (SI units, angles in deg where suffixed)."""

    siad: str | None = "isotensoid"
    damping: DampingParameterization = field(default_factory=DampingParameterization)
    initial: InitialState = field(default_factory=InitialState)
    dt: float = 0.01  # s, trajectory step and coefficient node spacing
    deploy_mach: float = 5.0  # 1
    deploy_check_every: int = 1  # steps between deploy-logic evaluations
    inflation_duration: float = 1.0  # s
    end: EndConditions = field(default_factory=EndConditions)
    atmosphere: str = "glenn"
    atmosphere_table: str | None = None
    density_scale: float = 1.0
    alpha_limit_deg: float = 10.0  # deg
    tables: TableVariant = PACKAGED  # the reconstructed tables (reconstruction.TableVariant)
    mass_reading: str = MASS_READINGS[0]  # does the aeroshell's 3500 kg include the stowed SIAD
    static_model: str = "linear"  # "linear" (the paper's Eq. 4) or "newtonian" (large alpha)

    def __post_init__(self) -> None:
        siad = resolve_siad(self.siad)
        object.__setattr__(self, "siad", siad.name if siad else None)
        if self.mass_reading not in MASS_READINGS:
            raise ConfigurationError(
                f"mass_reading={self.mass_reading!r}: accepted are {', '.join(MASS_READINGS)}"
            )
        if self.static_model not in STATIC_MODELS:
            raise ConfigurationError(
                f"static_model={self.static_model!r}: accepted are {', '.join(STATIC_MODELS)}"
            )
        if not (math.isfinite(self.alpha_limit_deg) and 0.0 < self.alpha_limit_deg < 90.0):
            raise ConfigurationError(
                f"alpha_limit_deg={self.alpha_limit_deg!r}: accepted is a number in (0, 90)"
            )
        if not (math.isfinite(self.initial.mach) and 0.5 < self.initial.mach <= 10.0):
            raise ConfigurationError(f"initial mach={self.initial.mach!r}: accepted is a number in (0.5, 10]")

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class CaseResult:
    """Full histories and figures of merit of one case."""

    config: CaseConfig
    trajectory: TrajectoryHistory
    pitch: PitchSolution
    time_alpha_limit: float | None  # s
    mach_alpha_limit: float | None  # 1
    time_alpha_limit_envelope: float | None = None  # s, by the oscillation envelope
    mach_alpha_limit_envelope: float | None = None  # 1
    cmq_limit_deg: float = 30.0  # deg, the end of the C_mq table's alpha axis

    @property
    def time(self) -> np.ndarray:
        return self.trajectory.time

    @property
    def mach(self) -> np.ndarray:
        return self.trajectory.mach

    @property
    def alpha_deg(self) -> np.ndarray:
        return self.pitch.alpha / DEG

    @property
    def alpha_envelope_deg(self) -> np.ndarray:
        tr = self.trajectory
        stiffness = pitch_terms(tr.density, tr.velocity, tr.aero).stiffness
        return harmonic_envelope(self.pitch.alpha, self.pitch.alpha_dot, stiffness) / DEG

    @property
    def max_abs_alpha_deg(self) -> np.ndarray:
        return running_peak(self.pitch.alpha) / DEG

    @property
    def deploy_mach(self) -> float | None:
        return value_at(self.trajectory.deploy_time, self.time, self.mach)

    def model_range_report(self) -> list[dict]:
        """validity.range_report of this run: per |alpha| range, whether and when it was left."""
        ranges = model_ranges(self.config.static_model, self.cmq_limit_deg, self.config.siad is not None)
        siad_active = self.trajectory.aero.configuration != CONFIG_AEROSHELL
        return range_report(
            self.pitch.time,
            self.mach[: self.pitch.time.size],
            self.pitch.alpha,
            ranges,
            siad_active[: self.pitch.time.size],
            self.pitch.peak_time,
            self.pitch.peak_alpha,
        )

    def summary(self) -> dict:
        """The numbers `siad-sim case --json` prints."""
        ranges = self.model_range_report()
        return {
            "siad": self.config.siad or "none",
            "mach_alpha_10": self.mach_alpha_limit,
            "time_alpha_10_s": self.time_alpha_limit,
            "mach_alpha_10_envelope": self.mach_alpha_limit_envelope,
            "time_alpha_10_envelope_s": self.time_alpha_limit_envelope,
            "mach_final": float(self.mach[-1]),
            "time_final_s": float(self.time[-1]),
            "end_reason": self.trajectory.end_reason,
            "deploy_time_s": self.trajectory.deploy_time,
            "deploy_mach": self.deploy_mach,
            "max_abs_alpha_deg": float(np.max(np.abs(self.alpha_deg))),
            "alpha_limit_deg": self.config.alpha_limit_deg,
            "static_model": self.config.static_model,
            "model_range_exceeded": [r["name"] for r in ranges if r["exceeded"]],
            "model_ranges": ranges,
        }


def build_vehicle(config: CaseConfig) -> Vehicle:
    return Vehicle(
        config.siad,
        config.damping,
        config.inflation_duration,
        tables=config.tables,
        mass_reading=config.mass_reading,
    )


def initial_trajectory_state(config: CaseConfig, atmosphere: Atmosphere) -> TrajectoryState:
    init = config.initial
    sound = atmosphere(init.altitude).speed_of_sound
    return TrajectoryState(0.0, init.mach * sound, math.radians(init.flight_path_angle_deg), init.altitude)


def static_shape(config: CaseConfig) -> StaticShape | None:
    """The large-angle shapes of the "newtonian" static model, None for the paper's linear one."""
    return StaticShape.aeroshell() if config.static_model == "newtonian" else None


def pitch_nodes(
    trajectory: TrajectoryHistory, vehicle: Vehicle, shape: StaticShape | None = None
) -> PitchNodes:
    terms = pitch_terms(trajectory.density, trajectory.velocity, trajectory.aero)
    return PitchNodes.from_terms(
        float(trajectory.time[0]),
        trajectory.dt,
        terms,
        trajectory.aero.cmq_slice,
        vehicle.damping.alpha_step_deg,
        shape,
    )


def run_case(config: CaseConfig | None = None) -> CaseResult:
    """Run one case with the reference integrators."""
    config = config or CaseConfig()
    atmosphere = make_atmosphere(config.atmosphere, config.density_scale, config.atmosphere_table)
    vehicle = build_vehicle(config)
    trigger = MachTrigger(config.deploy_mach, config.deploy_check_every)
    trajectory = integrate_trajectory(
        vehicle, atmosphere, initial_trajectory_state(config, atmosphere), config.dt, config.end, trigger
    )
    nodes = pitch_nodes(trajectory, vehicle, static_shape(config))
    init = config.initial
    pitch = integrate_pitch(
        nodes,
        math.radians(init.alpha_deg),
        math.radians(init.alpha_dot_deg),
        threshold_deg=config.alpha_limit_deg,
    )
    crossing = pitch.crossing_time
    envelope = pitch.envelope_crossing_time
    return CaseResult(
        config,
        trajectory,
        pitch,
        crossing,
        value_at(crossing, trajectory.time, trajectory.mach),
        envelope,
        value_at(envelope, trajectory.time, trajectory.mach),
        float(vehicle.damping.alpha_grid_deg[-1]),
    )
