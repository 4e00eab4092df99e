"""Force control of the support feet on a position-controlled robot, Sec. II-C (11)-(16).

The feet are not torque controlled: each support foot's task-space *velocity reference* is
moved by the wrench error, and an acceleration-based tracking law makes the foot follow it,
so that the foot tilts or moves until the measured wrench matches its reference.

Wrenches (:class:`SoleWrench`) are those of the ground on the foot, at the sole frame's
origin and in the sole frame: force [N], moment [N m]. A CoP (x, y) in the sole frame under
a normal force f_z has the moment (τ_x, τ_y) = (y f_z, −x f_z). Spatial velocities of a sole
are also in the sole frame, in the paper's order (ω, v): angular [rad/s], linear [m/s].

Where this departs from the printed equations: (13) is used on the two moments only (the
paper's "in two dimensions"), the vertical velocity reference comes from (14)-(16) in double
support only, and the other components' references are zero (the contact holds them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.errors import require_finite


@dataclass(frozen=True)
class SoleWrench:
    """Wrench of the ground on a sole, at the sole origin, in the sole frame."""

    force_n: np.ndarray
    torque_nm: np.ndarray

    @staticmethod
    def from_cop(normal_force_n: float, cop_in_sole_xy_m) -> SoleWrench:
        """The wrench of a pure normal force f_z [N] applied at a CoP (x, y) [m]."""
        x, y = np.asarray(cop_in_sole_xy_m, dtype=float)
        return SoleWrench(
            np.array([0.0, 0.0, normal_force_n]),
            np.array([y * normal_force_n, -x * normal_force_n, 0.0]),
        )

    @property
    def normal_force_n(self) -> float:
        return float(self.force_n[2])

    @property
    def cop_in_sole_xy_m(self) -> np.ndarray:
        """(x, y) = (−τ_y, τ_x) / f_z [m]; NaN without normal force."""
        fz = self.normal_force_n
        if fz <= 0.0:
            return np.full(2, np.nan)
        return np.array([-self.torque_nm[1], self.torque_nm[0]]) / fz

    def validated(self, name: str) -> SoleWrench:
        """This wrench with float arrays, or InvalidInputError naming ``name``."""
        return SoleWrench(
            require_finite(f"{name} force", self.force_n, (3,)),
            require_finite(f"{name} torque", self.torque_nm, (3,)),
        )


def admittance_angular_velocity(
    gain: float, measured: SoleWrench, reference: SoleWrench
) -> np.ndarray:
    """(13) in two dimensions: (ω_x,r, ω_y,r) = K_a (τ_m − τ_r) [rad/s] in the sole frame.

    ``gain`` K_a [rad/(N m s)]. A measured CoP to the left of its reference (τ_x,m > τ_x,r)
    gives ω_x > 0: the sole rolls its left edge up, which moves the pressure right.
    """
    return gain * (measured.torque_nm[:2] - reference.torque_nm[:2])


def ffdc_velocity_difference(
    gain: float,
    left_reference_n: float,
    right_reference_n: float,
    left_measured_n: float,
    right_measured_n: float,
) -> float:
    """(16): v_δf = K_z [(f_L,r − f_R,r) − (f_L,m − f_R,m)] [m/s], ``gain`` K_z [m/(N s)]."""
    return gain * ((left_reference_n - right_reference_n) - (left_measured_n - right_measured_n))


def ffdc_vertical_velocities(velocity_difference_mps: float) -> tuple[float, float]:
    """(14)-(15) from zero references: (v_L,r, v_R,r) = (−½ v_δf, +½ v_δf) [m/s]."""
    return -0.5 * velocity_difference_mps, 0.5 * velocity_difference_mps


def tracking_acceleration(
    damping_per_s: float,
    velocity: np.ndarray,
    reference_velocity: np.ndarray,
    stiffness_per_s2: float = 0.0,
    error: np.ndarray | float = 0.0,
) -> np.ndarray:
    """(11): ẍ_d = −K_d (V − V_r) [per component], plus an optional weak spring −K_p e back
    to the contact's pose (Table IV lists K_p = 1 s⁻² for the CoP task)."""
    return -damping_per_s * (velocity - reference_velocity) - stiffness_per_s2 * error
