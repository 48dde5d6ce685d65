"""The plug-in host: runs a DeployLogic exactly the same way in every engine.

The deploy-logic ROS node, the lockstep helper for a team's own rclpy node (fsw/ros.py) and
the in-process campaign engine all drive a plug-in through one `PluginHost`, so a plug-in gives
the same commands at the same steps whichever engine runs it:

    host = PluginHost(logic, period_steps=5, dt=0.01, tick_timeout_s=1.0, name="team_rule.py:TeamRule")
    host.deliver(step, mach, mach_valid, alpha_deg, alpha_valid, sample_time_s)  # each delivery
    if host.is_tick(k):
        issued = host.tick(k)        # IssuedCommand list, validated against the contract

The host enforces the contract: a tick returns a list of Command (anything else is garbage),
each kind is issued at most once (latched), the parachute only after the SIAD, a reason is a
short string, and a tick takes at most `tick_timeout_s` of wall time -- a plug-in caught in an
endless loop is interrupted (SIGALRM, on the main thread) and reported. Every violation raises
FlightSoftwareError naming the plug-in and the tick.

A delivery in which neither channel is valid (every channel dropped out) is not a delivery:
the plug-in's sample does not change (the sensors node still publishes the slot, so that a
lockstep participant knows it has passed).
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any

from ..errors import FlightSoftwareError
from .protocol import MAX_REASON, Command, CommandKind, DeployLogic, Sample, Status


@dataclass(frozen=True)
class IssuedCommand:
    """A command as issued at a tick, with what it was based on (the DeployCommand fields)."""

    command: str  # "SIAD_DEPLOY" | "PARACHUTE_DEPLOY"
    reason: str
    state: str  # the plug-in's state after the tick ("" if it reports none)
    sensed_mach: float  # 1
    sensed_alpha: float  # rad
    sensed_alpha_envelope: float  # rad (NaN if unknown)
    sim_time: float  # s
    step: int

    def as_dict(self) -> dict:
        return asdict(self)


def _canonical(value: float) -> float:
    """math.nan for any NaN, so that records compare equal (NaN == NaN only by identity)."""
    return math.nan if math.isnan(value) else value


class _TickTimeout(Exception):
    pass


@contextmanager
def _deadline(seconds: float) -> Iterator[None]:
    """Interrupt the block after SECONDS of wall time (main thread only; elsewhere: measured)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum: int, frame: Any) -> None:
        raise _TickTimeout()

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


class PluginHost:
    """Drives one DeployLogic through a run (see the module docstring)."""

    def __init__(
        self,
        logic: DeployLogic,
        period_steps: int,
        dt: float,
        tick_timeout_s: float = 1.0,
        name: str = "",
        factory: Callable[[], DeployLogic] | None = None,
    ) -> None:
        if period_steps < 1:
            raise ValueError("period_steps must be >= 1")
        self.logic = logic
        self.period = int(period_steps)
        self.dt = float(dt)
        self.tick_timeout_s = float(tick_timeout_s)
        self.name = name or type(logic).__name__
        self._factory = factory
        self._start()

    def _start(self) -> None:
        self.issued: list[IssuedCommand] = []
        self._latest: tuple | None = (
            None  # (step, time, mach, mach_valid, alpha_deg, alpha_valid, sample_time)
        )
        self._fresh = False
        self._states: list[tuple[int, float, str]] = []
        self._faults: list[str] = []
        self.last_status = Status()
        self.busy_seconds = 0.0
        self.worst_tick_s = 0.0

    def reset(self) -> None:
        """Prepare for a new run: the plug-in's reset() if it has one, else a new instance."""
        reset = getattr(self.logic, "reset", None)
        if callable(reset):
            self._call("reset", reset)
        elif self._factory is not None:
            self.logic = self._factory()
        else:
            raise FlightSoftwareError(f"plug-in {self.name}: has no reset() and cannot be re-created")
        self._start()

    # --- inputs ---------------------------------------------------------------------------

    def deliver(
        self,
        step: int,
        mach: float,
        mach_valid: bool,
        alpha_deg: float,
        alpha_valid: bool,
        sample_time_s: float,
    ) -> None:
        """One AirData delivery (every one, in step order). Its time is step * dt, computed here, so
        that every engine hands the plug-in the same numbers to the last bit."""
        time_s = step * self.dt
        mach_valid = bool(mach_valid) and math.isfinite(mach)
        alpha_valid = bool(alpha_valid) and math.isfinite(alpha_deg)
        if not (mach_valid or alpha_valid):
            return
        self._latest = (
            step,
            time_s,
            mach if mach_valid else math.nan,
            mach_valid,
            alpha_deg if alpha_valid else math.nan,
            alpha_valid,
            sample_time_s,
        )
        self._fresh = True
        sample = Sample(
            step, time_s, self._latest[2], self._latest[4], mach_valid, alpha_valid, True, step, sample_time_s
        )
        self._call(f"on_sample at step {step}", self.logic.on_sample, sample)

    def is_tick(self, step: int) -> bool:
        return step % self.period == 0

    def sample_at(self, step: int) -> Sample:
        """The sample a tick at STEP sees."""
        t = step * self.dt
        if self._latest is None:
            return Sample(step, t, math.nan, math.nan, False, False, False, -1, math.nan)
        k, _, mach, mach_valid, alpha_deg, alpha_valid, sample_time = self._latest
        return Sample(step, t, mach, alpha_deg, mach_valid, alpha_valid, self._fresh, k, sample_time)

    # --- the tick -------------------------------------------------------------------------

    def tick(self, step: int) -> list[IssuedCommand]:
        """Run the plug-in's tick at STEP; the commands it issued, checked against the contract."""
        sample = self.sample_at(step)
        self._fresh = False
        returned = self._call(f"step at step {step}", self.logic.step, sample)
        status = self.status(step)
        if returned is None:
            returned = []
        if not isinstance(returned, (list, tuple)):
            raise self._fault(step, f"returned {type(returned).__name__}, not a list of Command")
        issued = []
        for command in returned:
            issued.append(self._check(step, sample, status, command))
        self._record_state(step, status.state)
        return issued

    def status(self, step: int | None = None) -> Status:
        where = "status" if step is None else f"status at step {step}"
        status = self._call(where, self.logic.status)
        if status is None:
            status = Status()
        if not isinstance(status, Status):
            raise self._fault(step, f"status() returned {type(status).__name__}, not a Status")
        if not isinstance(status.state, str) or not isinstance(status.fault, str):
            raise self._fault(step, "status() returned a Status whose state or fault is not a string")
        if status.fault and status.fault not in self._faults:
            self._faults.append(status.fault[:MAX_REASON])
        self.last_status = status
        return status

    def _check(self, step: int, sample: Sample, status: Status, command: Any) -> IssuedCommand:
        if not isinstance(command, Command):
            raise self._fault(
                step,
                f"returned {type(command).__name__} in its list, not a Command "
                "(build commands with Command.siad(reason) / Command.parachute(reason))",
            )
        try:
            kind = CommandKind(command.kind)
        except ValueError:
            raise self._fault(
                step,
                f"returned a command of kind {command.kind!r}; accepted are SIAD_DEPLOY and PARACHUTE_DEPLOY",
            ) from None
        reason = command.reason
        if not isinstance(reason, str) or not reason.strip() or len(reason) > MAX_REASON or "\x00" in reason:
            raise self._fault(
                step,
                f"gave {kind.value} a reason that is not a non-empty string of at most "
                f"{MAX_REASON} characters",
            )
        earlier = next((c for c in self.issued if c.command == kind.value), None)
        if earlier is not None:
            raise self._fault(
                step,
                f"issued a second {kind.value} (the first at step {earlier.step}); "
                "commands are latched: each kind once per run",
            )
        if kind is CommandKind.PARACHUTE_DEPLOY and not any(c.command == "SIAD_DEPLOY" for c in self.issued):
            raise self._fault(
                step, "issued PARACHUTE_DEPLOY before SIAD_DEPLOY; the contract requires the SIAD first"
            )
        sensed = {}
        for name, fallback in (
            ("sensed_mach", sample.mach),
            ("sensed_alpha_deg", sample.alpha_deg),
            ("sensed_alpha_envelope_deg", status.sensed_alpha_envelope_deg),
        ):
            value = getattr(command, name)
            value = fallback if value is None else value
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self._fault(step, f"gave {kind.value} a {name} that is not a number")
            sensed[name] = float(value)
        record = IssuedCommand(
            kind.value,
            reason,
            status.state,
            _canonical(sensed["sensed_mach"]),
            _canonical(math.radians(sensed["sensed_alpha_deg"])),
            _canonical(math.radians(sensed["sensed_alpha_envelope_deg"])),
            step * self.dt,
            step,
        )
        self.issued.append(record)
        return record

    # --- records --------------------------------------------------------------------------

    def _record_state(self, step: int, state: str) -> None:
        if state and (not self._states or self._states[-1][2] != state):
            self._states.append((step, step * self.dt, state))

    def history(self) -> list[tuple[int, float, str]]:
        """(step, time, state entered) of the run: the plug-in's history() if it has one."""
        own = getattr(self.logic, "history", None)
        if callable(own):
            return [(int(s), float(t), str(state)) for s, t, state in own()]
        return list(self._states)

    def faults(self) -> list[str]:
        own = getattr(self.logic, "faults", None)
        if callable(own):
            return [str(f) for f in own()]
        return list(self._faults)

    # --- calling the plug-in ----------------------------------------------------------------

    def _call(self, what: str, function: Callable, *args: Any) -> Any:
        started = time.perf_counter()
        try:
            with _deadline(self.tick_timeout_s):
                return function(*args)
        except _TickTimeout:
            raise FlightSoftwareError(
                f"plug-in {self.name}: {what} took longer than {self.tick_timeout_s:g} s "
                "(run.fsw_tick_timeout_s); interrupted"
            ) from None
        except FlightSoftwareError:
            raise
        except Exception as exc:
            first = str(exc).splitlines()[0] if str(exc) else ""
            raise FlightSoftwareError(
                f"plug-in {self.name}: {what} raised {type(exc).__name__}: {first}"[:400]
            ) from exc
        finally:
            spent = time.perf_counter() - started
            self.busy_seconds += spent
            self.worst_tick_s = max(self.worst_tick_s, spent)
            if spent > self.tick_timeout_s and threading.current_thread() is not threading.main_thread():
                raise FlightSoftwareError(
                    f"plug-in {self.name}: {what} took {spent:.3f} s, more than {self.tick_timeout_s:g} s "
                    "(run.fsw_tick_timeout_s)"
                )

    def _fault(self, step: int | None, what: str) -> FlightSoftwareError:
        at = "" if step is None else f" at step {step}"
        return FlightSoftwareError(f"plug-in {self.name}{at}: {what}")
