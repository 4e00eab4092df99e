"""Feasibility region of Theorem 1, Sec. IV-A/B ((41)-(47)).

**Region (41)-(46).** With constant normals N̄ (the orientation of the current support,
Fig. 7) and the ZMP constraint ``N̄ p_z(t) <= O(t)`` piecewise constant over pieces
``[t_k, t_{k+1}]``, Theorem 1 says the stability condition (4) can be met iff

    N̄ p_u^0 <= O_u = Σ_k O_k (μ_k − μ_{k+1}),   μ_k = e^{−ω (t_k − t⁰)},  μ_0 = 1, μ_∞ = 0.

This is (44) multiplied by e^{ω t⁰}. The paper's μ^{i,j} = e^{−ω t^{i,j}} is 1e-15 at
t = 10 s (ω ≈ 3.4 1/s), and 0 (underflow) past t ≈ 210 s; the rescaled μ lies in (0, 1], is 1
at t⁰ and depends only on times relative to t⁰. The paper's μ <= e^{−ω t⁰} becomes μ <= 1,
and the slack s is in metres of DCM.

The pieces after t⁰ (Sec. IV-A/B): the *first constraint* over the current phase, the
largest N̄-aligned rectangle inside the current support (single support: the sole's ZMP
rectangle dx × dy; double support or standing: :func:`double_support_rectangle`); the
single support on a sole already on the ground that follows a current double support, on
that sole's ZMP rectangle made N̄-aligned; every later one a square of side s_y/√2 (it fits
in the sole under any yaw) sliding from contact i−1 to i at N_ds positions α_j = j/N_ds,
each held over [t^{i,j}, t^{i,j+1}], t^{i,j} = t_s^{i−1} + α_j (t_ds^i − t_s^{i−1}) as in
(43), (45), (50), then held on contact i for its single support. A plan that ends standing
ends with the truncated tail (46): the last double support slides halfway, to the midpoint
of the last two contacts, and stays there; one that does not holds its last contact (both
as the plan's own ZMP track, :mod:`closedloop_walking.core.footsteps`). All rectangles share
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from closedloop_walking.core.footsteps import SolePose, mean_angle

_SIGNS = np.array([[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]])  # rows of (26)
_TWICE = np.array([0, 1, 0, 1])  # (x, y) -> (x, y, x, y)


# ---------------------------------------------------------------------------- geometry
def inscribed_half_size(half_size_m: np.ndarray, angle_rad: float) -> np.ndarray:
    """Half sizes [m] of the largest centred rectangle aligned with a frame rotated by
    ``angle_rad`` from a rectangle of half sizes ``half_size_m`` (the rectangle itself at 0).

    Corners (±X, ±Y) are inside iff X|c| + Y|s| <= a and X|s| + Y|c| <= b; the maximum of XY
    is at one line's own maximum or at their intersection.
    """
    a, b = (float(v) for v in half_size_m)
    c, s = abs(math.cos(angle_rad)), abs(math.sin(angle_rad))
    if s < 1e-12:
        return np.array([a, b])
    if c < 1e-12:
        return np.array([b, a])
    candidates = [(a / (2 * c), a / (2 * s)), (b / (2 * s), b / (2 * c))]
    det = c * c - s * s
    if abs(det) > 1e-12:
        candidates.append(((a * c - b * s) / det, (b * c - a * s) / det))
    feasible = [
        (x, y)
        for x, y in candidates
        if x > 0 and y > 0 and x * c + y * s <= a * (1 + 1e-12) and x * s + y * c <= b * (1 + 1e-12)
    ]
    return np.array(max(feasible, key=lambda xy: xy[0] * xy[1]))


def hull_rectangle_half_size(half_size_m: np.ndarray, half_offset_m: np.ndarray) -> np.ndarray:
    """Half sizes (X, Y) [m] of the largest rectangle, centred at the midpoint and aligned
    with them, inside the convex hull of two equal aligned rectangles (half sizes A, B) whose
    centres are ±(δx, δy) from it.

    The hull is a hexagon; the corner (−X, Y) is bounded by its edge through (δx − A, δy + B)
    and (−δx − A, −δy + B): Y <= B + (δy/δx)(A − X) for X in [A − δx, A + δx]. XY is largest
    on that edge at X = (B δx/δy + A)/2, clipped to the edge: X = A − δx, Y = B + δy (the
    IS-MPC's standing rectangle; always for soles side by side, δx = 0) or X = A + δx,
    Y = B − δy (δy = 0: soles one behind the other).
    """
    a, b = (float(v) for v in half_size_m)
    dx, dy = (abs(float(v)) for v in half_offset_m)
    if dy == 0.0:
        return np.array([a + dx, b])
    x = 0.5 * (b * dx / dy + a)
    if x <= a - dx:
        return np.array([a - dx, b + dy])
    if x >= a + dx:
        return np.array([a + dx, b - dy])
    return np.array([x, 0.5 * (b + a * dy / dx)])


def double_support_rectangle(
    first: SolePose, second: SolePose, zmp_half_size_m: np.ndarray
) -> tuple[np.ndarray, float, np.ndarray]:
    """First constraint in double support (Sec. IV-B, Fig. 7): centre [m], yaw [rad] (that of
    N̄: the mean sole yaw) and half sizes [m] of a rectangle inside the convex hull of both
    soles' ZMP rectangles (dx × dy): each made N̄-aligned by :func:`inscribed_half_size`, then
    :func:`hull_rectangle_half_size` (the largest one for parallel soles)."""
    yaw = mean_angle(first.yaw_rad, second.yaw_rad)
    half = np.minimum(
        inscribed_half_size(zmp_half_size_m, first.yaw_rad - yaw),
        inscribed_half_size(zmp_half_size_m, second.yaw_rad - yaw),
    )
    offset = _axes(yaw) @ (second.xy - first.xy)
    return 0.5 * (first.xy + second.xy), yaw, hull_rectangle_half_size(half, 0.5 * offset)


def _axes(yaw_rad: float) -> np.ndarray:
    """R(ψ)ᵀ: rows are the x and y axes of a frame of yaw ψ in the world (as
    :func:`~closedloop_walking.core.zmp_constraints.rectangle_axes`, for one yaw)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, s], [-s, c]])


def _shifted(values: np.ndarray, first: float) -> np.ndarray:
    """``values`` one place later, ``first`` in front: (first, v_0, ..., v_{n−2})."""
    out = np.empty_like(values)
    out[:1], out[1:] = first, values[:-1]
    return out


def _previous(values: np.ndarray) -> np.ndarray:
    """``(1, v_0, ..., v_{n−2})``: each entry's previous one, 1 for the first (``values /
    _previous(values)`` is ``values / _shifted(values, 1.0)``, bit for bit)."""
    out = np.empty_like(values)
    out[:1], out[1:] = 1.0, values[:-1]
    return out


_add_reduce = np.add.reduce  # ndarray.sum without its Python wrapper (the same reduction)
_max_reduce = np.maximum.reduce
_min_reduce = np.minimum.reduce


def _offsets(normals: np.ndarray, half_m: np.ndarray, centre_xy_m: np.ndarray) -> np.ndarray:
    """O = ½(dx, dy, dx, dy) + N̄ c of (45) for half sizes ``half_m`` (..., 2)."""
    return half_m.take(_TWICE, axis=-1) + centre_xy_m @ normals.T


# ---------------------------------------------------------------------------- region
@dataclass(frozen=True, eq=False)
class FeasibilityRegion:
    """The DCM feasibility region (41)/(44) of a plan at ``t_s``: ``normals @ p <= offsets_m``.

    ``normals`` is N̄ (4, 2), rows (x+, y−, x−, y+) of (26) in the frame of yaw ``yaw_rad``;
    the region is the rectangle of ``half_size_m`` around ``centre_xy_m`` in that frame, with
    ``vertices_xy_m`` (4, 2) counter-clockwise. ``first_*``: the first ZMP constraint (the
    red rectangle of Fig. 7). ``zmp_*``: every piece of O(t): start time [s], centre [m],
    half sizes [m] in the N̄ frame. The centre, the vertices and the start times are found
    on first access (the control loop reads the offsets only); ``piece_mu`` is μ_k of the
    pieces (rescaled, :func:`mu_from_timings`) and ``omega_per_s`` ω.
    """

    t_s: float
    yaw_rad: float
    normals: np.ndarray
    offsets_m: np.ndarray
    half_size_m: np.ndarray
    first_centre_xy_m: np.ndarray
    first_half_size_m: np.ndarray
    zmp_centres_xy_m: np.ndarray
    zmp_half_sizes_m: np.ndarray
    piece_mu: np.ndarray = field(repr=False)
    omega_per_s: float = field(repr=False)

    @cached_property
    def _local_bounds(self) -> tuple[float, float, float, float]:
        """x_hi, y_lo, x_lo, y_hi [m] in the N̄ frame (rows (x+, y−, x−, y+) of (26))."""
        offsets = self.offsets_m
        return offsets[0], -offsets[1], -offsets[2], offsets[3]

    @property
    def _axes(self) -> np.ndarray:
        return _axes(self.yaw_rad)

    @cached_property
    def centre_xy_m(self) -> np.ndarray:
        x_hi, y_lo, x_lo, y_hi = self._local_bounds
        return self._axes.T @ np.array([0.5 * (x_hi + x_lo), 0.5 * (y_hi + y_lo)])

    @cached_property
    def vertices_xy_m(self) -> np.ndarray:
        x_hi, y_lo, x_lo, y_hi = self._local_bounds
        local = np.array([[x_hi, y_lo], [x_hi, y_hi], [x_lo, y_hi], [x_lo, y_lo]])
        return local @ self._axes

    @cached_property
    def zmp_start_s(self) -> np.ndarray:
        """(47) of μ_k: t⁰ − ln(μ_k) / ω [s] (μ floored at 1e-300: a piece past ~200 s)."""
        return self.t_s - np.log(np.maximum(self.piece_mu, 1e-300)) / self.omega_per_s

    def violation_m(self, point_xy_m: np.ndarray) -> np.ndarray:
        """N̄ p − O_u per row [m]: positive where the point is outside."""
        return self.normals @ np.asarray(point_xy_m, dtype=float) - self.offsets_m

    def contains(self, point_xy_m: np.ndarray, margin_m: float = 0.0) -> bool:
        """Whether the point is inside, ``margin_m`` away from every edge (negative: outside
        by at most that much)."""
        return bool(_max_reduce(self.violation_m(point_xy_m)) <= -margin_m)  # NaN: False


def timings_from_mu(mu: np.ndarray, omega_per_s: float, t0_s: float) -> np.ndarray:
    """(47) for the rescaled μ = e^{−ω (t − t⁰)}: t = t⁰ − ln(μ) / ω [s]."""
    return t0_s - np.log(np.asarray(mu, dtype=float)) / omega_per_s


def mu_from_timings(t_s: np.ndarray, omega_per_s: float, t0_s: float) -> np.ndarray:
    """μ = e^{−ω (t − t⁰)}: the μ^{i,j} = e^{−ω t^{i,j}} of (44) times e^{ω t⁰}."""
    return np.exp(-omega_per_s * (np.asarray(t_s, dtype=float) - t0_s))
