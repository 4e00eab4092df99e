"""Swing-foot trajectory: from the lift-off sole pose to the planned landing pose (Sec. VII,
task 4 of the whole-body QP: "swing foot position, speed and acceleration during
single-support phases").

Over [t_0, t_1] (lift-off t_ds, touchdown t_s of the plan, Fig. 5), with τ = (t − t_0)/T:

- horizontal position and yaw follow the minimum-jerk quintic s(τ) = 10τ³ − 15τ⁴ + 6τ⁵
  from the start to the target (yaw along the shortest arc);
- the height rises with the same quintic over the first half, from the start height to the
  apex z_a = max(z_0, z_1) + h, and falls with it over the second half to the target height.

Position, velocity and acceleration are therefore continuous, zero velocity and acceleration
at lift-off, at the apex (vertically) and at touchdown, and the apex is exactly z_a (each
half is monotone). The largest horizontal speed is 1.875 D / T (D the horizontal distance),
the largest vertical one 3.75 (z_a − z_i) / T.

Late touchdown: after t_1 the foot keeps descending at ``descent_speed_mps`` (constant
velocity, zero acceleration) until the controller detects contact.

Positions [m] and yaw [rad] are in the world frame; the sole stays parallel to the ground
plane (no roll, no pitch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.errors import InvalidInputError, require_finite


def min_jerk(tau: float) -> tuple[float, float, float]:
    """s, ds/dτ, d²s/dτ² of s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, clamped to [0, 1] outside it."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    return (
        t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
        30.0 * t2 * (1.0 - tau) ** 2,
        60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
    )


@dataclass(frozen=True)
class SwingSample:
    """The swing sole at one time: world position [m], velocity [m/s], acceleration [m/s²],
    yaw [rad] and its rates [rad/s], [rad/s²]."""

    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    yaw_rad: float
    yaw_rate_radps: float
    yaw_acceleration_radps2: float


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

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_m", require_finite("swing start", self.start_m, (3,)))
        object.__setattr__(self, "target_m", require_finite("swing target", self.target_m, (3,)))
        values = (self.start_yaw_rad, self.target_yaw_rad, self.start_s, self.end_s)
        require_finite("swing yaw and times", values + (self.apex_height_m,))
        if not self.end_s > self.start_s:
            raise InvalidInputError(
                f"swing must end after it starts ({self.start_s:g} s >= {self.end_s:g} s)"
            )
        if self.apex_height_m < 0.0 or self.descent_speed_mps < 0.0:
            raise InvalidInputError("swing apex height and descent speed must be >= 0")

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    @property
    def apex_m(self) -> float:
        """z_a [m]: the highest sole height of the swing."""
        return max(self.start_m[2], self.target_m[2]) + self.apex_height_m

    @property
    def yaw_change_rad(self) -> float:
        return math.remainder(self.target_yaw_rad - self.start_yaw_rad, 2.0 * math.pi)

    def sample(self, t_s: float) -> SwingSample:
        """Position, velocity and acceleration at ``t_s`` (clamped before the start)."""
        T = self.duration_s
        s, ds, dds = min_jerk((t_s - self.start_s) / T)
        delta = self.target_m - self.start_m
        position = self.start_m + s * delta
        velocity = (ds / T) * delta
        acceleration = (dds / T**2) * delta
        position[2], velocity[2], acceleration[2] = self._height(t_s)
        dyaw = self.yaw_change_rad
        return SwingSample(
            position, velocity, acceleration,
            self.start_yaw_rad + s * dyaw, ds / T * dyaw, dds / T**2 * dyaw,
        )  # fmt: skip

    def _height(self, t_s: float) -> tuple[float, float, float]:
        """z, ż, z̈: two min-jerk halves through the apex, then the late-touchdown descent."""
        z0, z1, za = self.start_m[2], self.target_m[2], self.apex_m
        if t_s > self.end_s:
            return z1 - self.descent_speed_mps * (t_s - self.end_s), -self.descent_speed_mps, 0.0
        half = 0.5 * self.duration_s
        rising = t_s < self.start_s + half
        low, t_from = (z0, self.start_s) if rising else (z1, self.end_s)
        # the falling half is the rising one run backwards from touchdown
        tau = (t_s - t_from) / half if rising else (t_from - t_s) / half
        s, ds, dds = min_jerk(tau)
        direction = 1.0 if rising else -1.0
        return low + s * (za - low), direction * ds / half * (za - low), dds / half**2 * (za - low)
