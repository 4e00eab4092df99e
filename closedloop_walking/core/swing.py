"""Swing-foot trajectory: from the lift-off sole pose to the planned landing pose (Sec. VII,
task 4 of the whole-body QP: "swing foot position, speed and acceleration during
single-support phases").

Over [t_0, t_1] (lift-off t_ds, touchdown t_s of the plan, Fig. 5), T = t_1 − t_0, with
a take-off T_t, a landing T_l and an apex plateau T_p (all 0 by default):

- horizontal position and yaw follow the minimum-jerk quintic s(τ) = 10τ³ − 15τ⁴ + 6τ⁵
  from the start to the target (yaw along the shortest arc) over [t_0 + T_t, t_1 − T_l];
- the height rises with the same quintic over [t_0, t_0 + T_r], T_r = (T − T_p) / 2, from
  the start height to the apex z_a = max(z_0, z_1) + h, stays there for T_p, and falls with
  it over the last T_r to the target height.

Position, velocity and acceleration are therefore continuous, zero velocity and acceleration
at lift-off, at the apex (vertically) and at touchdown, and the apex is exactly z_a (each
piece is monotone). The largest horizontal speed is 1.875 D / (T − T_t − T_l) (D the
horizontal distance), the largest vertical one 1.875 (z_a − z_i) / T_r.

Why take-off, landing and plateau: on ground the robot does not see, a sole meets a bump
higher than its target during the descent and stops there (early touchdown: the whole-body
controller switches it to support on the measured force). Moving horizontally to the end,
JVRC-1's soles stopped 2-3 cm short of their planned steps on 3 cm obstacles (5, 9, then
39 cm on a 5° slope), where the IS-MPC did not expect them. With a landing phase the sole
is above its landing spot while still well above its target height (with T_t, T_l, T_p =
0.15, 0.25, 0.2 T: 5-7 mm short on the obstacles, within 13 mm on the slope); a take-off
keeps a sole that then moves faster forward from catching an obstacle with its toe. The
phases are off in :class:`~closedloop_walking.core.wbc.WbcConfig` (see there why).

Re-planned steps (the feasibility solver moves a step or its time while it swings):
:meth:`SwingTrajectory.retargeted` continues from the current reference position, velocity
and acceleration with quintics that meet the same conditions at the new target and time, so
the reference stays twice differentiable.

Late touchdown: after t_1 the foot keeps descending at ``descent_speed_mps`` (constant
velocity, zero acceleration) until the controller detects contact.

Sole tilt. The sole's roll and pitch are a tilt t = (t_x, t_y) [rad], the horizontal
components of the rotation vector that turns the world's vertical into the sole's normal
(the sole's rotation is exp([t_x, t_y, 0]) R_z(yaw)). The tilt moves from the sole's at
lift-off to ``target_tilt_rad`` with the horizontal quintic; both zero by default (a level
sole over level ground). The walking controller gives a step the tilt of the ground plane
it estimates from the soles (:class:`~closedloop_walking.core.wbc_io.SwingStep`
``target_tilt_rad``), so that on a slope the sole lands flat, not on its toe or heel.

Positions [m], yaw and tilt [rad] are in the world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import pinocchio as pin

from closedloop_walking.core.errors import InvalidInputError, require_finite

_SHORTEST_SEGMENT_S = 1e-3


@dataclass(frozen=True)
class Quintic:
    """The quintic from (p₀, ṗ₀, p̈₀) at t₀ to (p₁, ṗ₁, p̈₁) at t₁ (any number of axes);
    held at its end values outside [t₀, t₁]."""

    t0_s: float
    t1_s: float
    coefficients: np.ndarray  # (6, axes): p(τ) = Σ c_i τ^i, τ = (t − t₀)/(t₁ − t₀)

    @staticmethod
    def between(t0_s, t1_s, start, end) -> Quintic:
        """``start``, ``end``: (position, velocity, acceleration), each of the axes' shape."""
        T = t1_s - t0_s
        p0, v0, a0 = (np.atleast_1d(np.asarray(x, dtype=float)) for x in start)
        p1, v1, a1 = (np.atleast_1d(np.asarray(x, dtype=float)) for x in end)
        dp, v0, v1, a0, a1 = p1 - p0, v0 * T, v1 * T, a0 * T * T, a1 * T * T
        c3 = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1
        c4 = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1
        c5 = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1
        return Quintic(t0_s, t1_s, np.array([p0, v0, 0.5 * a0, c3, c4, c5]))

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t_s`` (the end values outside [t₀, t₁])."""
        p, v, a = self.sample_floats(t_s)
        return np.array(p), np.array(v), np.array(a)

    def sample_floats(self, t_s: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`sample` as one float per axis (Horner's scheme on each axis' coefficients:
        the same IEEE operations as on the arrays, without their per-call cost)."""
        T = self.t1_s - self.t0_s
        tau = min(max((t_s - self.t0_s) / T, 0.0), 1.0)
        T2 = T**2
        p, v, a = [], [], []
        for c0, c1, c2, c3, c4, c5 in self._axes:
            p.append(c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5)))))
            v.append(
                (c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))) / T
            )
            a.append((2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))) / T2)
        return p, v, a

    @cached_property
    def _axes(self) -> list[list[float]]:
        """The coefficients per axis, as floats (the same IEEE operations as on arrays)."""
        return np.asarray(self.coefficients, dtype=float).T.tolist()


_ZERO_TILT = (0.0, 0.0)


@dataclass(frozen=True)
class SwingSample:
    """The swing sole at one time: world position [m], velocity [m/s], acceleration [m/s²],
    yaw [rad] and its rates [rad/s], [rad/s²]; tilt (t_x, t_y) [rad] and its rates (module
    docstring)."""

    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    yaw_rad: float
    yaw_rate_radps: float
    yaw_acceleration_radps2: float
    tilt_rad: np.ndarray = field(default_factory=lambda: np.zeros(2))
    tilt_rate_radps: np.ndarray = field(default_factory=lambda: np.zeros(2))
    tilt_acceleration_radps2: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def rotation(self) -> np.ndarray:
        """World ← sole rotation of the reference: exp([t_x, t_y, 0]) R_z(yaw)."""
        return sole_rotation(self.yaw_rad, self.tilt_rad)


def sole_rotation(yaw_rad: float, tilt_rad) -> np.ndarray:
    """World ← sole rotation of a yaw [rad] and a tilt (t_x, t_y) [rad]: exp([t_x, t_y, 0])
    R_z(yaw)."""
    return tilt_rotation(tilt_rad) @ pin.rpy.rpyToMatrix(0.0, 0.0, yaw_rad)


def tilt_rotation(tilt_rad) -> np.ndarray:
    """exp([t_x, t_y, 0]): the rotation of a tilt (module docstring) [-]."""
    tx, ty = (float(v) for v in tilt_rad)
    return pin.exp3(np.array([tx, ty, 0.0]))


def tilt_of(normal) -> np.ndarray:
    """The tilt (t_x, t_y) [rad] that turns the world's vertical into ``normal`` (a unit
    vector, z > 0): the rotation vector about ê_z × n by the angle between them."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    axis = np.array([-n[1], n[0]])  # ê_z × n, horizontal
    sine = float(np.linalg.norm(axis))
    if sine < 1e-12:
        return np.zeros(2)
    return axis / sine * math.atan2(sine, float(n[2]))


@dataclass(frozen=True)
class SwingTrajectory:
    """Sole trajectory of one swing; see the module docstring.

    ``start_m``/``target_m`` are sole positions (x, y, z) in the world [m], ``start_yaw_rad``
    and ``target_yaw_rad`` their headings, ``apex_height_m`` h above the higher of the two.
    """

    start_m: np.ndarray
    start_yaw_rad: float
    target_m: np.ndarray
    target_yaw_rad: float
    start_s: float
    end_s: float
    apex_height_m: float
    descent_speed_mps: float = 0.0
    takeoff_s: float = 0.0
    """T_t [s]: the first part of the swing, lifting without moving horizontally."""
    landing_s: float = 0.0
    """T_l [s]: the last part of the swing, descending above the target."""
    plateau_s: float = 0.0
    """T_p [s]: how long the sole stays at the apex height, centred on mid-swing."""
    descends_through: bool = False
    """The fall reaches the target height still descending at ``descent_speed_mps`` (and
    goes on at that speed, the velocity continuous); False: at rest, then the descent."""
    start_tilt_rad: tuple[float, float] = _ZERO_TILT
    """The sole's tilt (t_x, t_y) [rad] at ``start_s`` (module docstring)."""
    target_tilt_rad: tuple[float, float] = _ZERO_TILT
    """The sole's tilt at touchdown [rad]."""
    max_rise_speed_mps: float = math.inf
    """[m/s]: a short swing rises less than ``apex_height_m``, h ≤ v T_r / 1.875 (the
    quintic's peak vertical speed is 1.875 h / T_r on level ground)."""
    segments: tuple[Quintic, ...] = field(default=(), repr=False, compare=False)
    """Horizontal and yaw quintic, then the height's (built from rest at ``start_s``)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_m", require_finite("swing start", self.start_m, (3,)))
        object.__setattr__(self, "target_m", require_finite("swing target", self.target_m, (3,)))
        values = (self.start_yaw_rad, self.target_yaw_rad, self.start_s, self.end_s)
        require_finite("swing yaw and times", values + (self.apex_height_m,))
        if not self.end_s > self.start_s:
            raise InvalidInputError(
                f"swing must end after it starts ({self.start_s:g} s >= {self.end_s:g} s)"
            )
        if min(self.apex_height_m, self.descent_speed_mps, self.max_rise_speed_mps) < 0.0:
            raise InvalidInputError("swing apex height, descent and rise speeds must be >= 0")
        phases = (self.takeoff_s, self.landing_s, self.plateau_s)
        duration = self.end_s - self.start_s
        if min(phases) < 0.0 or phases[0] + phases[1] >= duration or phases[2] >= duration:
            raise InvalidInputError(
                f"swing take-off, landing (together) and plateau must be in [0, {duration:g})"
                f" s, got {phases}"
            )
        for name in ("start_tilt_rad", "target_tilt_rad"):
            tilt = require_finite(f"swing {name}", getattr(self, name), (2,))
            object.__setattr__(self, name, (float(tilt[0]), float(tilt[1])))
        if not self.segments:
            start = np.r_[self.start_m, self.start_yaw_rad, self.start_tilt_rad]
            rest = (start, np.zeros(6), np.zeros(6))
            object.__setattr__(self, "segments", self._segments_from(self.start_s, rest))

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    @property
    def apex_m(self) -> float:
        """z_a [m]: the highest sole height of the swing."""
        height = min(self.apex_height_m, self.max_rise_speed_mps * self.rise_s / 1.875)
        return max(self.start_m[2], self.target_m[2]) + height

    @property
    def touchdown_speed_mps(self) -> float:
        """Vertical speed [m/s] downwards at t_1."""
        return self.descent_speed_mps if self.descends_through else 0.0

    @property
    def rise_s(self) -> float:
        """T_r [s]: the duration of the rise to the apex, and of the fall from it."""
        return 0.5 * (self.duration_s - self.plateau_s)

    @property
    def apex_s(self) -> float:
        """When the sole leaves the apex height and starts descending (mid-swing without a
        plateau) [s]."""
        return self.end_s - self.rise_s

    def _segments_from(self, t_s: float, state) -> tuple[Quintic, ...]:
        """Quintics from ``state`` = (p, ṗ, p̈) of (x, y, z, yaw, t_x, t_y) at ``t_s`` to the
        target at rest at ``end_s``: horizontally (and yaw, tilt) from the end of the take-off
        (or ``t_s``) to the start of the landing; vertically through the apex at rest, held
        until ``apex_s``, if not yet past it."""
        p, v, a = state
        yaw_target = p[3] + math.remainder(self.target_yaw_rad - p[3], 2.0 * math.pi)
        end = max(self.end_s, t_s + _SHORTEST_SEGMENT_S)
        planar_start = max(t_s, self.start_s + self.takeoff_s)
        planar_end = max(self.end_s - self.landing_s, planar_start + _SHORTEST_SEGMENT_S)
        axes = [0, 1, 3, 4, 5]
        planar = Quintic.between(
            planar_start, planar_end, (p[axes], v[axes], a[axes]),
            (np.r_[self.target_m[:2], yaw_target, self.target_tilt_rad], np.zeros(5),
             np.zeros(5)),
        )  # fmt: skip
        landing = (self.target_m[2], -self.touchdown_speed_mps, 0.0)
        if t_s < self.apex_s - _SHORTEST_SEGMENT_S:
            apex = (max(self.apex_m, p[2]), 0.0, 0.0)
            top_s = max(self.start_s + self.rise_s, t_s + _SHORTEST_SEGMENT_S)
            rise = Quintic.between(t_s, min(top_s, self.apex_s), (p[2], v[2], a[2]), apex)
            fall = Quintic.between(self.apex_s, end, apex, landing)
            if rise.t1_s >= self.apex_s - _SHORTEST_SEGMENT_S:
                return planar, rise, fall
            return planar, rise, Quintic.between(rise.t1_s, self.apex_s, apex, apex), fall
        return planar, Quintic.between(t_s, end, (p[2], v[2], a[2]), landing)

    def retargeted(
        self,
        t_s: float,
        target_m: np.ndarray,
        target_yaw_rad: float,
        end_s: float,
        target_tilt_rad=None,
    ) -> SwingTrajectory:
        """The same swing, from its reference at ``t_s`` to a new target, touchdown time and
        (given) tilt (position, velocity and acceleration continuous at ``t_s``)."""
        sample = self.sample(t_s)
        state = (
            np.r_[sample.position_m, sample.yaw_rad, sample.tilt_rad],
            np.r_[sample.velocity_mps, sample.yaw_rate_radps, sample.tilt_rate_radps],
            np.r_[sample.acceleration_mps2, sample.yaw_acceleration_radps2,
                  sample.tilt_acceleration_radps2],
        )  # fmt: skip
        tilt = self.target_tilt_rad if target_tilt_rad is None else tuple(target_tilt_rad)
        end_s = max(end_s, t_s + _SHORTEST_SEGMENT_S)
        scale = (end_s - self.start_s) / self.duration_s  # the phases keep their share
        moved = replace(
            self, target_m=np.asarray(target_m, dtype=float), target_yaw_rad=target_yaw_rad,
            end_s=end_s, takeoff_s=scale * self.takeoff_s, landing_s=scale * self.landing_s,
            plateau_s=scale * self.plateau_s, target_tilt_rad=tilt, segments=(None,),
        )  # fmt: skip
        object.__setattr__(moved, "segments", moved._segments_from(t_s, state))
        return moved

    def sample(self, t_s: float) -> SwingSample:
        """Position, velocity and acceleration at ``t_s`` (clamped before the start; the
        late-touchdown descent after the end)."""
        position, velocity, acceleration, yaw, tilt = self.sample_floats(t_s)
        return SwingSample(
            np.array(position), np.array(velocity), np.array(acceleration), *yaw,
            *(np.array(x) for x in tilt),
        )  # fmt: skip

    def sample_floats(self, t_s: float) -> tuple:
        """:meth:`sample` as floats: position, velocity, acceleration (3 each), the yaw and
        its two rates, and the tilt and its two rates (2 each)."""
        planar_p, planar_v, planar_a = self.segments[0].sample_floats(t_s)
        (px, py, yaw, *tilt), (vx, vy, yaw_rate, *tilt_rate) = planar_p, planar_v
        height = next(s for s in self.segments[1:] if t_s < s.t1_s or s is self.segments[-1])
        (z,), (vz,), (az,) = height.sample_floats(t_s)
        velocity = [vx, vy, vz]
        acceleration = [planar_a[0], planar_a[1], az]
        if t_s > self.end_s:
            z -= self.descent_speed_mps * (t_s - self.end_s)
            velocity, acceleration = [0.0, 0.0, -self.descent_speed_mps], [0.0, 0.0, 0.0]
        yaws = (yaw, yaw_rate, planar_a[2])
        return [px, py, z], velocity, acceleration, yaws, (tilt, tilt_rate, planar_a[3:5])
