"""Linear constraints of the IS-MPC: the sliding ZMP rectangle (24)-(28) and the step
kinematics (29)-(31).

Both are rectangles in a rotated frame. We write them as double-sided bounds on the
rectangle's two axes, ``lower <= R(ψ)^T (p − centre) <= upper``, which is (24)/(29) with
the four rows of N in (26)/(31) taken in opposite pairs. Positions [m], yaw [rad].
"""

from __future__ import annotations

import numpy as np

from closedloop_walking.core.footsteps import Foot


def rectangle_axes(yaw_rad: np.ndarray) -> np.ndarray:
    """R(ψ)^T for each yaw: shape (K, 2, 2); row 0 is the rectangle's x axis in the world,
    row 1 its y axis (the normals of (26) up to sign)."""
    yaw = np.asarray(yaw_rad, dtype=float)
    if yaw.ndim == 0:
        yaw = yaw.reshape(1)
    c, s = np.cos(yaw), np.sin(yaw)
    axes = np.empty(yaw.shape + (2, 2))
    axes[..., 0, 0], axes[..., 0, 1] = c, s
    axes[..., 1, 0], axes[..., 1, 1] = -s, c
    return axes


def zmp_rectangle_half_size(zmp_rect_x_m: float, zmp_rect_y_m: float) -> np.ndarray:
    """Half extents (dx/2, dy/2) of the ZMP rectangle of (27)."""
    return 0.5 * np.array([zmp_rect_x_m, zmp_rect_y_m])


def kinematic_bounds(
    previous_foot: Foot, box_x_m: float, box_y_m: float, lateral_offset_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of R(ψ^{i−1})^T (p^i − p^{i−1}), (29)-(31).

    The box (dx_f, dy_f) is centred at the nominal lateral offset ±l of the next sole
    from the previous one: +l (to the left) after a right-foot contact, −l after a left
    one, so that with dy_f < 2l the feet never cross. (The paper's (30) writes the box as
    ½(dx_f, dy_f − l, dx_f, dy_f + l), i.e. centred at l/2 for its l; our l is the distance
    between the sole centres.)
    """
    side = 1.0 if previous_foot is Foot.RIGHT else -1.0
    centre = np.array([0.0, side * lateral_offset_m])
    half = 0.5 * np.array([box_x_m, box_y_m])
    return centre - half, centre + half


def rectangle_violation(
    points_xy_m: np.ndarray,
    centres_xy_m: np.ndarray,
    yaw_rad: np.ndarray,
    half_size_m: np.ndarray,
) -> np.ndarray:
    """How far each point lies outside its rotated rectangle along the rectangle's axes
    (0 inside) [m]; the largest of the two axis violations."""
    local = np.einsum("kij,kj->ki", rectangle_axes(yaw_rad), np.asarray(points_xy_m) - centres_xy_m)
    return np.max(np.maximum(np.abs(local) - half_size_m, 0.0), axis=-1)
