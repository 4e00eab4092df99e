"""The velocity command the footstep planner follows, from the ``/cmd_vel`` messages received.

Plain Python (no rclpy), on integer sim-time nanoseconds, so that a node and a test drive it
alike. Between messages and the planner (Sec. III-B) it does four things:

* **Refuse bad input.** A command with a NaN or infinite component (``non_finite``), or one
  beyond ``absurd_ratio`` times the robot's velocity limit on any axis (``absurd``: a unit or
  sign-extension error, not a wish to walk fast), is refused and counted; the last accepted
  command stays in force. Commands between the limit and that bound are accepted: clamping
  them to the robot's range is the planner's (:meth:`FootstepPlanner.limit`), and reported.
* **Stop on a stale command.** With no accepted command for more than ``timeout_s`` of sim
  time (or none yet), the target is the zero command: the planner then closes the gait and
  the robot stops standing. Refused messages do not refresh the command: a stream of
  garbage stops the robot too.
* **Limit the acceleration.** The target, first limited to the robot's range, is approached
  per update by at most ``a · Δt`` on each component (a = ``accel_mps2`` on v_x, v_y and
  ``accel_radps2`` on ω_z, Δt the time since the previous update): a command step becomes a
  ramp, and a stale command ramps to zero rather than stopping the gait at once.
* **Deadband.** A ramped component smaller than ``deadband_mps`` (``deadband_radps``) is
  sent as exactly zero, because only the exactly zero command stops the planner
  (:class:`~closedloop_walking.core.footstep_planner.VelocityCommand`). The ramp itself
  keeps the small value, so a slow ramp still gets through the deadband.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from closedloop_walking.core.config import ConfigError, StepConfig
from closedloop_walking.core.footstep_planner import VelocityCommand

REJECTION_KINDS = ("non_finite", "absurd")
"""Why a command is refused (the diagnostics' counters)."""
_NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class CommandLimits:
    """Settings of a :class:`CommandFilter`; every quantity > 0 except the deadbands (>= 0)."""

    accel_mps2: tuple[float, float]
    """Largest change per second of v_x and of v_y [m/s²]."""
    accel_radps2: float
    """Largest change per second of ω_z [rad/s²]."""
    timeout_s: float
    """Sim time without an accepted command after which the target is zero [s]."""
    absurd_ratio: float
    """A component beyond this multiple of the robot's limit is refused as absurd."""
    deadband_mps: float = 0.0
    """Ramped v_x, v_y below this are sent as 0 [m/s]."""
    deadband_radps: float = 0.0
    """Ramped ω_z below this is sent as 0 [rad/s]."""
    step_in_place: bool = False
    """A zero command from a live stream keeps stepping in place (a stale one stops)."""


@dataclass(frozen=True)
class FilteredCommand:
    """One update: the command to plan with, what it was ramping to, and why."""

    command: VelocityCommand
    """The command for the planner: ramped, deadbanded, inside the robot's range."""
    target: VelocityCommand
    """The command the ramp goes to: the last accepted one (zero when stale), limited."""
    stale: bool
    """No accepted command for more than ``timeout_s`` (or none yet)."""
    clamps: tuple[str, ...] = ()
    """The limiter's reasons when the last accepted command was out of the robot's range."""


Limiter = Callable[[VelocityCommand], tuple[VelocityCommand, tuple[str, ...]]]
"""The robot's range: command → (limited command, reasons); ``FootstepPlanner.limit``."""


class CommandFilter:
    """Accepted commands in (:meth:`receive`), the planner's command out (:meth:`update`).

    ``steps`` gives the robot's velocity limits (for ``absurd_ratio``); ``limit`` clamps a
    target into the robot's range and says why.
    """

    def __init__(self, limits: CommandLimits, steps: StepConfig, limit: Limiter) -> None:
        self.limits = limits
        self._bounds = (steps.max_vx_mps, steps.max_vy_mps, steps.max_wz_radps)
        self._limit = limit
        self._timeout_ns = round(limits.timeout_s * _NS_PER_S)
        self.accepted: VelocityCommand | None = None
        """The last accepted command (None before the first)."""
        self.accepted_ns: int | None = None
        """When it was received [ns]."""
        self.ramped = VelocityCommand()
        """The ramp's state: the last command before the deadband."""

    def receive(self, command: VelocityCommand, t_ns: int) -> tuple[str, str] | None:
        """Take ``command``, received at ``t_ns``; or refuse it: ``(kind, reason)``."""
        values = (command.vx_mps, command.vy_mps, command.wz_radps)
        names = ("linear.x", "linear.y", "angular.z")
        if not all(math.isfinite(v) for v in values):
            shown = ", ".join(f"{n}={v}" for n, v in zip(names, values, strict=True))
            return "non_finite", f"non-finite command ({shown})"
        ratio = self.limits.absurd_ratio
        for name, value, bound in zip(names, values, self._bounds, strict=True):
            if abs(value) > ratio * bound:
                return "absurd", f"{name}={value:g} is beyond {ratio:g} x the robot's {bound:g}"
        self.accepted, self.accepted_ns = command, int(t_ns)
        return None

    def is_stale(self, t_ns: int) -> bool:
        """No accepted command, or none for more than ``timeout_s`` at ``t_ns``."""
        return self.accepted_ns is None or t_ns - self.accepted_ns > self._timeout_ns

    def update(self, t_ns: int, elapsed_s: float) -> FilteredCommand:
        """The command at ``t_ns``, ``elapsed_s`` [s] after the previous update (Δt)."""
        stale = self.is_stale(t_ns)
        wanted = VelocityCommand() if stale else self.accepted
        target, clamps = self._limit(wanted)
        a = self.limits
        ax, ay = (accel * elapsed_s for accel in a.accel_mps2)
        r = self.ramped
        self.ramped = VelocityCommand(
            _toward(r.vx_mps, target.vx_mps, ax),
            _toward(r.vy_mps, target.vy_mps, ay),
            _toward(r.wz_radps, target.wz_radps, a.accel_radps2 * elapsed_s),
        )
        command = VelocityCommand(
            _deadband(self.ramped.vx_mps, a.deadband_mps),
            _deadband(self.ramped.vy_mps, a.deadband_mps),
            _deadband(self.ramped.wz_radps, a.deadband_radps),
            step_in_place=a.step_in_place and not stale,
        )
        return FilteredCommand(command, target, stale, clamps)


def _toward(value: float, target: float, max_change: float) -> float:
    """``value`` moved towards ``target`` by at most ``max_change`` (>= 0); exactly
    ``target`` once within reach."""
    if abs(target - value) <= max_change:
        return target
    return value + math.copysign(max_change, target - value)


def _deadband(value: float, band: float) -> float:
    return 0.0 if abs(value) < band else value


# --- a scripted command -----------------------------------------------------------------------

SCRIPT_PARAMETERS: dict[str, tuple[object, str]] = {
    "scripted_command": (False, "follow the script_* command, not /cmd_vel (deterministic runs)"),
    "script_vx_mps": (0.0, "scripted command: v_x [m/s]"),
    "script_vy_mps": (0.0, "scripted command: v_y [m/s]"),
    "script_wz_radps": (0.0, "scripted command: w_z [rad/s]"),
    "script_stop_s": (-1.0, "sim time from which the scripted command is zero [s]; < 0: never"),
}
"""The parameters of a :class:`ScriptedCommand`, shared by the nodes that follow commands."""


@dataclass(frozen=True)
class ScriptedCommand:
    """A command given as parameters instead of ``/cmd_vel``: ``command`` from the start, zero
    from ``stop_ns`` on (never if None), read by the planner at its update t_k as the
    in-process loop reads its scenario. A ``/cmd_vel`` message arrives when DDS and the
    machine's load let it, so a run driven by one is repeatable to a tick at best; a scripted
    one is the same run whatever the load (the lockstep pipeline's promise)."""

    command: VelocityCommand
    stop_ns: int | None = None

    def at(self, t_ns: int) -> VelocityCommand:
        if self.stop_ns is None or t_ns < self.stop_ns:
            return self.command
        return VelocityCommand()


def script_from_parameters(
    values: dict[str, object], step_in_place: bool
) -> ScriptedCommand | None:
    """The :class:`ScriptedCommand` of the :data:`SCRIPT_PARAMETERS` values (None unless
    ``scripted_command``); :class:`ConfigError` naming the key of a non-finite value."""
    if not values["scripted_command"]:
        return None
    for name in ("script_vx_mps", "script_vy_mps", "script_wz_radps", "script_stop_s"):
        if not math.isfinite(values[name]):
            raise ConfigError(name, f"must be finite, got {values[name]}")
    command = VelocityCommand(
        values["script_vx_mps"], values["script_vy_mps"], values["script_wz_radps"],
        step_in_place,
    )  # fmt: skip
    stop_s = values["script_stop_s"]
    return ScriptedCommand(command, None if stop_s < 0.0 else round(stop_s * _NS_PER_S))


class FollowedCommand:
    """The command a node follows, told when it changes: ``publish(command, t_ns)`` on the
    first and on every different one (``/footsteps/command``); :attr:`published` counts."""

    def __init__(self, publish: Callable[[VelocityCommand, int], None]) -> None:
        self._publish = publish
        self.last: VelocityCommand | None = None
        self.published = 0

    def follow(self, command: VelocityCommand, t_ns: int) -> None:
        if command != self.last:
            self._publish(command, t_ns)
            self.last = command
            self.published += 1
