"""Feasibility region and step position/timing solver, Sec. IV (Theorem 1, (41)-(52)).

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
N̄: the DCM region is the rectangle of half sizes Σ_k h_k Δμ_k around Σ_k c_k Δμ_k.

**Solver (51)-(52) by block coordinate descent (Sec. IV-D).** Free: the positions of every
contact not yet on the ground; the end of the current phase (after t⁰) and the phase ends
of the next ``timing_steps`` steps; later phase ends keep their durations after the last
free one (a rigid tail: their μ are fixed multiples of its μ). Past times and contacts stay.
A reference that breaks (48) is first brought inside it (durations clamped, in time order).
(44) is bilinear: O_k is affine in the positions, the μ's multiply it. With the times fixed,
O_u = H + N̄ (C_0 + Σ_i w_i p_f^i), w_i = Σ_k g_{k,i} Δμ_k, is affine in the positions (QPs 1
and 3); with the positions fixed, O_u = Σ_k μ_k (O_k − O_{k−1}) is linear in the piece
starts μ_k: the free μ's (phase ends), multiples of one (rigid tail) or, inside a double
support, μ_a^{1−α} μ_b^α (uniform in time), linearized at the current iterate (QPs 2 and 4).
Each update is kept only if the exact cost (51) does not increase, with a halving line
search (all constraints are linear in P_f and in μ: every part of a step is feasible), so
the costs after the four QPs never increase. A plan already feasible (DCM inside, (29) and
(48) met) is returned as it is.

Readings of and deviations from the printed formulas, each explained where it is used:
(48)/(49) lost their sub/superscripts: min <= duration <= max. The first term of (51) is
Σ (μ̂ − μ)² over the free phase ends (the DS positions t^{i,j} follow (43), so that the
region of the output plan is the one optimized), plus ε (μ/μ̂ − 1)² (far phase ends are
otherwise undetermined). The step term of (51) uses 1 − μ^{i,0}/μ^{i−1,0} = 1 − e^{−ω T_i}
instead of μ^{i,0} − μ^{i−1,0} (which also shrinks when steps only come later), on every
step (μ^{0,0} = 1). The slack is also penalized linearly, w_1 Σ s with s >= 0 (an exact
penalty: no slack when the push can be absorbed, which the IS-MPC needs).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan, SolePose, mean_angle
from closedloop_walking.core.qp import ActiveSetQp, InfeasibleQpError
from closedloop_walking.core.zmp_constraints import kinematic_bounds
from closedloop_walking.core.zmp_dynamics import ZmpModel

_INF = 1e20
_SIGNS = np.array([[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]])  # rows of (26)
_MIN_REMAINING_S = 1e-6  # the current phase ends after t⁰, so the new plan keeps its phase
_TOL_M = 1e-5  # region and slack tolerance [m] (the timings QP linearizes the DS pieces)
_TOL_S = 1e-9  # duration tolerance [s]
_KIN_TOL_M = 1e-6  # kinematic tolerance [m] (the QPs meet their bounds within 1e-7)
_ROW_SCALE = 1e3  # (44) rows scaled: their multipliers, ~ w_1 + 2 w_s s, become O(10)
_ACTIVE_TOL = 1e-6  # a bound counts as active within this [m] or [s]
# T of the step weight of (52) floored at this [s]: K_s^i ∝ 1/(1 − e^{−ω T̂_i})² diverges when
# the first free contact lands at t⁰ (touchdown instants, T̂_1 ~ 1e-16 s gave 1e25 in the
# timings QP Hessian, which proxsuite then never solved, warm or cold)
_STEP_WEIGHT_MIN_T_S = 0.1
_PHASES = ("double_support", "single_support", "step")
_TWICE = np.array([0, 1, 0, 1])  # (x, y) -> (x, y, x, y)


class FeasibilityError(InvalidInputError):
    """A plan, bound or state that the feasibility solver refuses (Sec. IV)."""


@dataclass(frozen=True)
class FeasibilityParams:
    """Tuning of the feasibility solver (not printed in the paper; defaults documented).

    ``n_ds``: N_ds, ZMP positions per double support (43); 4 puts them Δt = 0.05 s apart in
    the nominal 0.2 s double support. ``slack_weight_per_m2``: w_s >> 1 of (51).
    ``slack_linear_weight_per_m``: w_1 of a term w_1 Σ s, s >= 0, added to it (not in the
    paper): with w_s ‖s‖² alone an active row keeps a slack λ / (2 w_s) (40 µm seen for a
    3 cm push), and the IS-MPC is then infeasible; an exact penalty makes s = 0 whenever
    the multiplier λ < w_1, so s is "non-zero only when the constraints are not
    satisfied" (Sec. IV-C).
    ``step_weight_per_m2``: K_s of (52). ``timing_weight``: weight of the μ term of (51) (1 in
    the paper). ``timing_relative_weight``: ε of a term ε (μ/μ̂ − 1)² ≈ ε (ω Δt)² added to it
    (not in the paper): a phase end 3 s ahead has e^{−2ω·3} ≈ 1e-9 of the weight of the next
    one in Σ (μ̂ − μ)², which leaves it undetermined. ``timing_steps``: steps after the
    current one whose phase times are free.
    ``square_side_m``: side of the later ZMP squares (Sec. IV-B; None: s_y/√2).
    """

    n_ds: int = 4
    slack_weight_per_m2: float = 1e6
    slack_linear_weight_per_m: float = 1e4
    step_weight_per_m2: float = 1.0
    timing_weight: float = 1.0
    timing_relative_weight: float = 1e-4
    timing_steps: int = 3
    square_side_m: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.n_ds, int) and self.n_ds >= 1):
            raise FeasibilityError(f"n_ds must be an integer >= 1 (got {self.n_ds!r})")
        if not (isinstance(self.timing_steps, int) and self.timing_steps >= 1):
            raise FeasibilityError(f"timing_steps must be an integer >= 1 ({self.timing_steps!r})")
        names = ("slack_weight_per_m2", "step_weight_per_m2", "timing_weight")
        names += ("slack_linear_weight_per_m",)
        for name in names + ("timing_relative_weight",):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise FeasibilityError(f"{name} must be finite and > 0 (got {value})")
        side = self.square_side_m
        if side is not None and not (math.isfinite(side) and side > 0.0):
            raise FeasibilityError(f"square_side_m must be finite and > 0 (got {side})")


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


# ---------------------------------------------------------------------------- solver output
@dataclass(frozen=True)
class ActiveConstraints:
    """Constraints at their limits in the output plan ("slack variables s ... to retrieve the
    parameters bound with the activated constraints", Sec. IV-A).

    ``stability_rows``: rows (0: x+, 1: y−, 2: x−, 3: y+) of (44) with non-zero slack;
    ``kinematic``: (step, "x"|"y", "min"|"max") of (29) in the previous sole's frame;
    ``timing``: (step, "double_support"|"single_support"|"step", "min"|"max") of (48).
    """

    stability_rows: tuple[int, ...]
    kinematic: tuple[tuple[int, str, str], ...]
    timing: tuple[tuple[int, str, str], ...]


@dataclass(frozen=True, eq=False)
class FeasibilityResult:
    """One feasibility update at t⁰.

    ``plan`` is the input object itself when it was already feasible (``changed`` false).
    ``costs``: the exact cost (51) after each of the four QPs (empty when unchanged);
    ``step_fractions``: the part of each QP's step that was kept (1: all of it, 0: none);
    ``failed_qps``: QPs (0-3) that the solver could not solve (their block
    kept the previous point).
    ``slack_m``: per row of (44), how far the DCM stays outside ``region_after`` [m];
    ``feasible``: the DCM is inside ``region_after``; ``active``: the constraints at their
    limits, found on first access (a diagnostic the control loop does not need each Δt).
    """

    plan: FootstepPlan
    changed: bool
    feasible: bool
    region_before: FeasibilityRegion
    region_after: FeasibilityRegion
    slack_m: np.ndarray
    costs: tuple[float, ...]
    step_fractions: tuple[float, ...]
    failed_qps: tuple[int, ...] = ()
    _find_active: Callable[[], ActiveConstraints] | None = field(default=None, repr=False)

    @cached_property
    def active(self) -> ActiveConstraints:
        """Stability rows with slack, (29) and (48) bounds met within 1 µm / 1 µs."""
        if self._find_active is None:
            return ActiveConstraints((), (), ())
        return self._find_active()


@dataclass
class _Workspace:
    """One QP size: its solver and matrices (constant blocks filled once), in DAQP's form
    (``lower <= c x <= upper``, ``sense`` 0: inequalities), passed to it without copies;
    ``h_diag`` is a view of the diagonal of ``h``. Both QPs of a block (stages 0 and 2, 1
    and 3) share one: ``owner`` is the :class:`_Problem` whose constant rows (bounds, (29),
    (49)) it holds, written by its first QP; ``views``: the QP's own views of its blocks."""

    qp: ActiveSetQp
    h: np.ndarray
    g: np.ndarray
    c: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    sense: np.ndarray
    h_diag: np.ndarray
    owner: object = None
    views: tuple = ()


@dataclass(eq=False, slots=True)
class _Problem:
    """Reference and constant data of one BCD solve; n free contacts, V free times."""

    chain: _Chain
    target: np.ndarray  # N̄ p_u (4,)
    target_list: list  # the same, as floats
    m_hat: np.ndarray  # reference μ of the free times (V,)
    m_hat_list: list  # the same, as floats
    xy_hat: np.ndarray  # reference positions (n, 2) [m]
    steps_hat: _Steps  # the reference positions as the start of the BCD
    td_scale: np.ndarray  # the one non-zero of each row of td_r: td_r @ μ = td_scale μ[td_col]
    td_col: np.ndarray  # its column in each row (the layout's)
    neg_td_r: np.ndarray  # −td_r; td_r @ μ: μ of the touchdown of each free contact (n, V)
    f_hat: np.ndarray  # reference max(1 − μ^{i,0}/μ^{i−1,0}, f_min) of (52) (n,)
    f_min: float  # 1 − e^{−ω T_min}, T_min = _STEP_WEIGHT_MIN_T_S: the floor of f and f̂
    m_lo: np.ndarray  # lower bounds on μ from the boxes on the times (V,)
    m_hi: np.ndarray  # upper bounds (V,)
    kin_rows: np.ndarray  # (29) rows on the positions (2n, 2n)
    kin_lower: np.ndarray  # (2n,) [m]
    kin_upper: np.ndarray  # (2n,) [m]
    # timings QP blocks fixed by the reference (μ̂ scales ν = μ / μ̂), built once per solve
    nu_box: np.ndarray  # (2, V)
    pair_rows: np.ndarray  # (49) (2 pairs, V)
    time_h: np.ndarray  # (V,): the diagonal Hessian of the μ terms of (51) in ν
    time_g: np.ndarray  # (V,)
    td_before: np.ndarray  # td_r shifted (n, V)
    step_k: np.ndarray  # K_s / f̂² (n,)
    neg_xy_hat: np.ndarray  # −P̂_f flattened (2n,) [m]


@dataclass(eq=False, slots=True)
class _Iterate:
    """The free phase ends θ [s] of one BCD iterate and what (44), (51) and (52) need of
    them, computed once for the QPs, the line searches and the region that use them: μ of
    the free ends ``m``, of the piece starts ``mu`` and Δμ_k ``dmu``, the step weights
    K_s^i (1 − μ^{i,0}/μ^{i−1,0})², the timing terms of (51), and Σ_k Δμ_k of the pieces'
    half sizes, centre constants and centre weights (O_u of (44) is affine in P_f)."""

    theta: np.ndarray
    m: np.ndarray
    mu: np.ndarray
    dmu: np.ndarray
    weights: np.ndarray
    time_cost: float
    half: np.ndarray
    centre_c: np.ndarray
    centre_w: np.ndarray
    td: np.ndarray  # μ^{i,0} of the touchdown of each free contact (n,)
    before: np.ndarray  # μ^{i−1,0}: that of the one before (1, t⁰, for the first) (n,)
    f0: np.ndarray  # 1 − μ^{i,0}/μ^{i−1,0} before the floor (n,)


@dataclass(eq=False, slots=True)
class _Steps:
    """The step positions P_f (n, 2) [m] of one BCD iterate and ‖p_f^i − p̂_f^i‖² (n,) [m²]
    of (51), which the timings QP and its line search read for every candidate."""

    xy: np.ndarray
    squares: np.ndarray
    centres: np.ndarray | None = None  # the pieces' centres (P, 2) [m], once a QP needs them


def steps_for_lagged_zmp(steps, zmp_model: ZmpModel):
    """``steps`` (a StepConfig) with no double support shorter than ~2 (δ_d + 1/λ) (capped
    at the nominal one): the region (44) assumes a ZMP without lag, while the real one
    needs about that long to slide from one sole to the other (19)."""
    shortest = min(
        max(steps.double_support_min_s, 2.0 * zmp_model.response_s),
        steps.nominal_double_support_s,
    )
    return replace(steps, double_support_min_s=shortest)


class FeasibilitySolver:
    """Feasibility region and the block coordinate descent solver of Sec. IV for one robot.

    ``omega_per_s`` ω of (1). ``feet`` (:class:`~closedloop_walking.core.config.FeetConfig`)
    gives the ZMP rectangle dx × dy, the sole and s_y. ``steps``
    (:class:`~closedloop_walking.core.config.StepConfig`) gives the kinematic box (29)-(31)
    and the duration bounds (48). What a plan's shape fixes (:class:`_Layout`) is built
    once per shape, and the QP workspaces, with their constant blocks, once per problem
    size.
    """

    def __init__(self, omega_per_s: float, feet, steps, params: FeasibilityParams | None = None):
        self.omega = float(require_finite("omega", omega_per_s))
        if self.omega <= 0.0:
            raise FeasibilityError(f"omega must be > 0 (got {self.omega})")
        self.params = params or FeasibilityParams()
        self.zmp_half = 0.5 * np.array([feet.zmp_rect_x_m, feet.zmp_rect_y_m], dtype=float)
        self.sole_size = np.array([feet.sole_length_m, feet.sole_width_m], dtype=float)
        side = self.params.square_side_m or feet.sole_width_m / math.sqrt(2.0)
        self.square_half = np.full(2, 0.5 * side)
        self.box = (float(steps.box_x_m), float(steps.box_y_m), float(steps.lateral_offset_m))
        self.bounds = _duration_bounds(steps)
        self._kinematic = {foot: kinematic_bounds(foot, *self.box) for foot in Foot}
        # 1 − e^{−ω T_min}, the floor of the step term of (52)
        self._f_min = -math.expm1(-self.omega * _STEP_WEIGHT_MIN_T_S)
        p = self.params  # the weights of (51)-(52), read by every cost evaluation
        self._w_t, self._eps = p.timing_weight, p.timing_relative_weight
        self._w_step = p.step_weight_per_m2
        self._w_slack, self._w_slack_linear = p.slack_weight_per_m2, p.slack_linear_weight_per_m
        self._workspaces: dict = {}
        self._layouts: dict = {}
        self._pairs: dict = {}
        self._kinematic_memo: dict = {}  # layout -> (yaws, rows, bounds) of its last plan
        self._duration_memo: dict = {}  # shape -> durations checked by _durations_hold
        self._normals_memo: tuple | None = None  # (yaw, N̄) of the last update

    # ------------------------------------------------------------------ region
    def region(self, plan: FootstepPlan, t_s: float) -> FeasibilityRegion:
        """The feasibility region (44)-(46) of ``plan`` at ``t_s`` (any plan, even empty)."""
        t0 = float(require_finite("time", t_s))
        self._check_plan(plan)
        chain = self._chain(plan, t0)
        theta = _theta(chain, plan)
        return self._region(chain, *self._dmu(chain, theta), _free_xy(chain, plan))

    def _chain(self, plan: FootstepPlan, t0: float) -> _Chain:
        return _build_chain(plan, t0, self)

    def _normals(self, yaw_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """N̄ = rows (26) of the frame of yaw ψ (4, 2), read only, and its views N̄ᵀ and
        N̄[:, None, :]; the last ones kept (the support, hence ψ, stays for a whole phase)."""
        kept = self._normals_memo
        if kept is None or kept[0] != yaw_rad:
            normals = _SIGNS @ _axes(yaw_rad)
            normals.flags.writeable = False  # shared by the regions of every update
            kept = self._normals_memo = (yaw_rad, normals, normals.T, normals[:, None, :])
        return kept[1:]

    def _layout(self, shape: tuple) -> _Layout:
        """The :class:`_Layout` of a plan shape, built on first use."""
        layout = self._layouts.get(shape)
        if layout is None:
            layout = _layout(shape, self.params, self.bounds, self.omega, self.square_half)
            self._layouts[shape] = layout
        return layout

    def _dmu(self, chain: _Chain, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """μ_k of every piece start (rescaled, μ_0 = 1) and Δμ_k = μ_k − μ_{k+1}."""
        mu = np.exp(-self.omega * (chain.node_c + chain.node_a @ theta - chain.t0))
        mu[0] = 1.0
        dmu = mu.copy()
        dmu[:-1] -= mu[1:]  # μ_k − μ_{k+1}, μ_P = 0
        return mu, dmu

    def _region(self, chain: _Chain, mu, dmu, xy: np.ndarray, centres=None) -> FeasibilityRegion:
        """The region (44) for the piece starts ``mu`` (and their Δμ ``dmu``) of :meth:`_dmu`
        and the free positions ``xy`` [m] (the pieces' centres ``centres`` there, if known)."""
        if centres is None:
            centres = chain.centre_c + chain.centre_w @ xy
        half = dmu @ chain.half
        return FeasibilityRegion(
            t_s=chain.t0,
            yaw_rad=chain.yaw,
            normals=chain.normals,
            offsets_m=half.take(_TWICE) + (dmu @ centres) @ chain.normals_t,  # _offsets
            half_size_m=half,
            first_centre_xy_m=chain.first_centre,
            first_half_size_m=chain.first_half,
            zmp_centres_xy_m=centres,
            zmp_half_sizes_m=chain.half,
            piece_mu=mu,
            omega_per_s=self.omega,
        )

    # ------------------------------------------------------------------ solver
    def solve(self, plan: FootstepPlan, t_s: float, dcm_xy_m: np.ndarray) -> FeasibilityResult:
        """Make ``plan`` (the reference P̂_f, T̂_s) feasible for the DCM ``dcm_xy_m`` at ``t_s``:
        unchanged if it already is, else (51) by block coordinate descent (Sec. IV-D).

        Raises :class:`FeasibilityError` on an empty plan (standing has no steps to adapt,
        Sec. IV-E), crossing or overlapping soles, and
        :class:`~closedloop_walking.core.errors.InvalidInputError` on a non-finite input.
        """
        finite_float = isinstance(t_s, float) and math.isfinite(t_s)
        t0 = float(t_s) if finite_float else float(require_finite("time", t_s))
        if (
            type(dcm_xy_m) is np.ndarray
            and dcm_xy_m.dtype == np.float64
            and dcm_xy_m.shape == (2,)
            and math.isfinite(dcm_xy_m[0] + dcm_xy_m[1])  # a finite sum: finite entries
        ):
            dcm = dcm_xy_m  # what require_finite returns for it, without its checks
        else:
            dcm = require_finite("DCM", dcm_xy_m).reshape(2)
        if plan.is_standing_plan:
            raise FeasibilityError(
                "the empty plan is standing: there are no steps to adapt "
                "(use region() and the standing recovery of Sec. IV-E)"
            )
        self._check_plan(plan)
        chain = self._chain(plan, t0)
        theta_hat, xy_hat = _theta(chain, plan), _free_xy(chain, plan)
        mu_hat = self._dmu(chain, theta_hat)
        before = self._region(chain, *mu_hat, xy_hat)
        repaired = self._repair(plan, t0, chain.located)
        feasible = (
            before.contains(dcm, -_TOL_M)
            and repaired is plan
            and self._kinematics_hold(chain, plan)
        )
        if feasible or not (chain.free or chain.n_vars):
            return self._result(plan, plan, t0, dcm, before, before, (), (), ())
        if repaired is not plan:
            chain = self._chain(repaired, t0)
        problem = self._problem(chain, repaired, dcm, theta_hat, xy_hat)
        if repaired is plan:  # the start is the reference, whose μ the region used
            point = self._iterate(problem, theta_hat, mu_hat, problem.m_hat)
        else:
            point = self._iterate(problem, _theta(chain, repaired))
        positions = problem.steps_hat
        costs, fractions, cost = [], [], None
        failed = []
        for stage, block in enumerate(("positions", "timings", "positions", "timings")):
            try:
                if block == "timings":
                    candidate = self._timings_qp(problem, point, positions, stage)
                elif chain.free:
                    candidate = self._positions_qp(problem, point, stage)
                else:
                    candidate = positions.xy
            except InfeasibleQpError:  # numerically failed twice: keep the current point
                failed.append(stage)
                candidate = positions.xy if block == "positions" else point.theta
            step = self._accept(problem, block, (point, positions), candidate, cost)
            (point, positions), cost, fraction = step
            costs.append(cost)
            fractions.append(0.0 if stage in failed else fraction)
        xy = positions.xy
        new_plan, times = self._plan(chain, repaired, point.theta, xy)
        # = region(new_plan, t0): same phase at t⁰
        after = self._region(chain, point.mu, point.dmu, xy, positions.centres)
        clamped = self._repair(new_plan, t0, phase_times=times)  # QPs meet (48) to a tolerance
        if clamped is not new_plan:  # report the region and cost of the plan returned
            new_plan, after = clamped, self.region(clamped, t0)
            clamped_point = self._iterate(problem, _theta(chain, clamped))
            costs[-1] = self._cost(problem, clamped_point, self._steps(problem, xy))
        if failed and not self._kinematics_hold(chain, new_plan):
            new_plan, after = plan, before  # the first QP failed on a plan that breaks (29)
        result = (tuple(costs), tuple(fractions), tuple(failed))
        return self._result(plan, new_plan, t0, dcm, before, after, *result)

    def _accept(self, problem: _Problem, block: str, current, candidate, cost: float | None):
        """Keep the largest part (1, ½, ¼, ⅛ or none) of a block update that does not
        increase the exact cost; the first update (from a reference that may break (29))
        is always kept. Both blocks' constraints are linear in P_f and in μ: every part is
        feasible. ``current`` is (:class:`_Iterate`, :class:`_Steps`); returns the new one,
        its cost and the part kept."""
        point0, xy0 = current
        timings = block == "timings"
        if timings:
            t0, omega = problem.chain.t0, self.omega
            m0 = point0.m
            dm = np.exp(-omega * (candidate - t0)) - m0  # :meth:`_mu` of the candidate − m0
        else:
            d_xy = candidate - xy0.xy
        tol = None if cost is None else cost + 1e-12 * max(1.0, abs(cost))
        bound = None if tol is None else (tol, xy0)
        step = dm if timings else d_xy
        for fraction in (1.0, 0.5, 0.25, 0.125):
            part = step if fraction == 1.0 else fraction * step  # 1.0 × step is step, bit for bit
            if timings:  # (47)
                theta = t0 - np.log(m0 + part) / omega
                point, xy = self._iterate(problem, theta, bound=bound), xy0
                if point is None:  # its cost is above tol
                    continue
            else:
                point, xy = point0, self._steps(problem, xy0.xy + part)
            new_cost = self._cost(problem, point, xy)
            if tol is None or new_cost <= tol:
                return (point, xy), new_cost, fraction
        return (point0, xy0), cost, 0.0

    def _mu(self, chain: _Chain, theta: np.ndarray) -> np.ndarray:
        """:func:`mu_from_timings` of the free phase ends θ [s]."""
        return np.exp(-self.omega * (theta - chain.t0))

    def _problem(self, chain, plan, dcm, theta_hat, xy_hat) -> _Problem:
        """Reference μ̂ (50), the touchdown μ's and K_s^i of (52), bounds, (29) rows."""
        layout, t0 = chain.layout, chain.t0
        n = len(layout.free)
        const, coef = chain.s_c[layout.touchdown], layout.td_coef  # a unit coefficient each
        td_scale = np.exp(-self.omega * const)  # const: offset of the rigid tail
        td_r = coef * td_scale[:, None]
        col = layout.td_col  # coef @ θ̂ = θ̂[col], bit for bit (one unit entry per row)
        td_hat = np.exp(-self.omega * (const + theta_hat[col] - t0))
        f_min = self._f_min
        f_hat = np.maximum(1.0 - td_hat / _previous(td_hat), f_min)
        box = np.array(chain.box, dtype=float).reshape(-1, 2)
        m_box = np.exp(-self.omega * (box[:, ::-1] - t0))
        # (29)-(31): R(ψ^{i−1})ᵀ (p^i − p^{i−1}) in [lo, hi], p^{i−1} fixed for the first one
        first = plan.steps[layout.support]  # the first free contact's previous one
        kin_rows, kin_lower, kin_upper = self._kinematic_rows(layout, plan, first)
        scale = self._mu(chain, theta_hat)
        a, b, mu_min, mu_max = layout.pair_arrays
        ratio = scale[a] / scale[b]
        pair_rows = layout.pair_rows.copy()  # the unit entries of μ_b
        flat, (lo_index, hi_index) = pair_rows.reshape(-1), layout.pair_flat_index
        flat[lo_index], flat[hi_index] = -mu_min * ratio, -mu_max * ratio  # [rows (+ 1), a]
        w_t, eps = self.params.timing_weight, self.params.timing_relative_weight
        squares = scale**2 + eps
        target = chain.normals @ dcm
        td_before = np.zeros(td_r.shape)
        td_before[1:] = td_r[:-1]
        return _Problem(
            chain=chain, target=target, target_list=target.tolist(), m_hat=scale,
            m_hat_list=scale.tolist(),
            xy_hat=xy_hat, steps_hat=_Steps(xy_hat.copy(), np.zeros(n)),
            td_scale=td_scale, td_col=col, neg_td_r=-td_r, f_hat=f_hat, f_min=f_min,
            m_lo=m_box[:, 0].copy(), m_hi=m_box[:, 1].copy(),
            kin_rows=kin_rows, kin_lower=kin_lower, kin_upper=kin_upper,
            nu_box=(m_box / scale[:, None]).T, pair_rows=pair_rows,
            time_h=2.0 * w_t * squares, time_g=-2.0 * w_t * squares, td_before=td_before,
            step_k=self.params.step_weight_per_m2 / f_hat**2, neg_xy_hat=-xy_hat.ravel(),
        )  # fmt: skip

    def _kinematic_rows(self, layout: _Layout, plan: FootstepPlan, first: Footstep):
        """(29)-(31) on the free contacts: the rows (blocks R(ψ^{i−1})ᵀ on p^i, −R(ψ^{i−1})ᵀ
        on p^{i−1}) and the bounds [m] (2n,), the first contact's moved by R(ψ^{i−1})ᵀ p^{i−1}
        (p^{i−1} = ``first``, on the ground). They depend on the yaws, the feet and that
        contact only: the last ones of each layout are kept (one walking phase), read only."""
        yaw = plan.points_yaw()[layout.touchdown_point]
        pose = first.pose
        key = (first.foot, tuple(yaw.tolist()), pose.x_m, pose.y_m)
        kept = self._kinematic_memo.get(layout)
        if kept is None or kept[0] != key:
            n = len(layout.free)
            c, si = np.cos(yaw), np.sin(yaw)
            kin_rows = np.zeros((2 * n, 2 * n))
            kin_rows[layout.kin_index] = np.concatenate(
                [c, si, -si, c, -c[1:], -si[1:], si[1:], -c[1:]]
            )  # blocks R(ψ^{i−1})ᵀ on p^i, −R(ψ^{i−1})ᵀ on p^{i−1}
            after_right = layout.odd != (first.foot is Foot.RIGHT)  # the feet alternate
            left, right = self._kinematic[Foot.LEFT], self._kinematic[Foot.RIGHT]
            lo = np.where(after_right[:, None], right[0], left[0])
            hi = np.where(after_right[:, None], right[1], left[1])
            if n:
                shift = np.array([[c[0], si[0]], [-si[0], c[0]]]) @ first.xy
                lo[0], hi[0] = lo[0] + shift, hi[0] + shift
            arrays = (kin_rows, lo.ravel(), hi.ravel())
            for array in arrays:
                array.flags.writeable = False
            kept = self._kinematic_memo[layout] = (key, *arrays)
        return kept[1:]

    def _iterate(
        self, problem: _Problem, theta: np.ndarray, piece_mu=None, m=None, bound=None
    ) -> _Iterate | None:
        """θ and what the QPs, (51) and the region need of it (:class:`_Iterate`);
        ``piece_mu``: :meth:`_dmu` of θ and ``m``: :meth:`_mu` of θ, if known (both are
        written out: the line searches call this up to five times per update). ``bound``:
        (cost, steps) of a line search: None, before the pieces' terms, when the timing and
        step terms of (51) at ``steps`` already exceed that cost (the slack terms only add
        to them, so :meth:`_accept` would reject the point).

        The step scale max(1 − μ^{i,0}/μ^{i−1,0}, f_min) of every free contact: a step
        landing within T_min of the previous touchdown (or of t⁰) weighs as one landing
        T_min after it. The step term of (51)-(52) is K_s^i this², K_s^i = K_s / (1 −
        μ̂^{i,0}/μ̂^{i−1,0})². 1 − μ^{i,0}/μ^{i−1,0} = 1 − e^{−ω T_i}, T_i the time from the
        previous touchdown (t⁰ for the first step): the paper's (μ^{i,0} − μ^{i−1,0})² is
        this times (μ^{i−1,0})², which also shrinks when a step only comes later; with it the
        BCD buys cheap step moves with later and longer steps. This one only rewards shorter
        steps."""
        chain, omega, t0 = problem.chain, self.omega, problem.chain.t0
        if m is None:
            m = np.exp(-omega * (theta - t0))
        m_hat = problem.m_hat
        if len(m) < 8:  # in floats: numpy sums fewer than 8 terms in order, bit for bit the same
            eps, total = self._eps, 0.0
            for a, b in zip(m.tolist(), problem.m_hat_list, strict=False):  # both (V,)
                d = a - b
                r = a / b - 1.0
                total += d * d + eps * (r * r)
            time_cost = self._w_t * total
        else:
            relative = self._eps * (m / m_hat - 1.0) ** 2
            time_cost = self._w_t * float(_add_reduce((m - m_hat) ** 2 + relative))
        td = problem.td_scale * m[problem.td_col]  # = td_r @ m, bit for bit
        before = _previous(td)  # μ of the touchdown before (t⁰ for the first)
        f0 = 1.0 - td / before
        scale = np.maximum(f0, problem.f_min)
        weights = (scale / problem.f_hat) ** 2
        if self._w_step != 1.0:  # K_s (1 × x is x, bit for bit)
            weights = self._w_step * weights
        if bound is not None and time_cost + float(weights @ bound[1].squares) > bound[0]:
            return None  # as _cost's first sum
        if piece_mu is None:
            mu = np.exp(-omega * (chain.node_c + chain.node_a @ theta - t0))
            mu[0] = 1.0
            dmu = mu.copy()
            dmu[:-1] -= mu[1:]  # μ_k − μ_{k+1}, μ_P = 0
        else:
            mu, dmu = piece_mu
        return _Iterate(
            theta, m, mu, dmu, weights, time_cost,
            dmu @ chain.half, dmu @ chain.centre_c, dmu @ chain.centre_w, td, before, f0,
        )  # fmt: skip

    @staticmethod
    def _steps(problem: _Problem, xy: np.ndarray) -> _Steps:
        d = xy - problem.xy_hat
        return _Steps(xy, _add_reduce(d * d, axis=1))

    def _cost(self, problem: _Problem, point: _Iterate, steps: _Steps) -> float:
        """(51) at (P_f, θ), rescaled, with the smallest slack that satisfies (44). (Its sums
        are kept as they are: w_1 = 1e4 times the rounding of O_u, ~1e-16 m, is at the line
        searches' 1e-12 threshold when the cost is small, and any other order of the same
        sums flips some of their decisions.)"""
        cost = point.time_cost + float(point.weights @ steps.squares)
        centre = point.centre_c + point.centre_w @ steps.xy
        # O_u = ½(dx, dy, dx, dy) + N̄ c (_offsets), then N̄ p_u − O_u, in floats: the same
        # IEEE sums as numpy's on the 4 rows
        u0, u1, u2, u3 = (centre @ problem.chain.normals_t).tolist()
        h0, h1 = point.half.tolist()
        n0, n1, n2, n3 = problem.target_list
        v0, v1, v2, v3 = n0 - (h0 + u0), n1 - (h1 + u1), n2 - (h0 + u2), n3 - (h1 + u3)
        if v0 <= 0.0 and v1 <= 0.0 and v2 <= 0.0 and v3 <= 0.0:  # NaN: not here
            return cost  # no slack: both slack terms are + 0.0 (cost >= 0)
        # max(v, 0) as np.maximum (v >= 0 or NaN: v); Σ s in order as numpy's (4 terms)
        s0, s1, s2, s3 = (v if v >= 0.0 or v != v else 0.0 for v in (v0, v1, v2, v3))
        slack = np.array((s0, s1, s2, s3))  # O_u of (44) above
        return (
            cost + self._w_slack * float(slack @ slack) + self._w_slack_linear * (s0 + s1 + s2 + s3)
        )

    def _workspace(self, key, n_var: int, n_in: int, init=None) -> _Workspace:
        """Solver and matrices of one QP of the BCD (its stage 0-3 and size), constant blocks
        filled once."""
        ws = self._workspaces.get(key)
        if ws is None:
            h = np.zeros((n_var, n_var))
            ws = _Workspace(
                qp=ActiveSetQp(), h=h, g=np.zeros(n_var), c=np.zeros((n_in, n_var)),
                lower=np.full(n_in, -_INF), upper=np.full(n_in, _INF),
                sense=np.zeros(n_in, dtype=np.int32), h_diag=h.reshape(-1)[:: n_var + 1],
            )  # fmt: skip
            ws.h[-4:, -4:] = 2.0 * self.params.slack_weight_per_m2 * np.eye(4)  # w_s ‖s‖²
            ws.g[-4:] = self.params.slack_linear_weight_per_m  # + w_1 Σ s
            ws.c[:4, -4:] = _ROW_SCALE * np.eye(4)  # (44) rows: ... + s >= N̄ p_u
            ws.c[-4:, -4:], ws.lower[-4:] = np.eye(4), 0.0  # last rows: s >= 0
            if init is not None:
                init(ws)
            self._workspaces[key] = ws
        return ws

    def _solve(self, ws: _Workspace, name: str) -> np.ndarray:
        """The exact optimum of one QP (a dual active-set method: the QPs mix slack weights
        of 1e6 with timing weights of 1e-4, which proxsuite's proximal iterations took up to
        thousands of iterations to resolve, warm or cold), on the workspace's arrays."""
        return ws.qp.solve_rows(ws.h, ws.g, ws.c, ws.lower, ws.upper, ws.sense, name)

    def _positions_qp(self, problem: _Problem, point: _Iterate, stage: int) -> np.ndarray:
        """Step positions with the times fixed (Sec. IV-D, QPs 1 and 3).

        Variables    P_f (2n: x_1, y_1, ..., x_n, y_n), s (4)
        Objective    Σ_i K_s^i (1 − μ^{i,0}/μ^{i−1,0})² ‖p̂_f^i − p_f^i‖²
                     + w_s ‖s‖² + w_1 Σ s                                         (51), (52)
        Constraints  N̄ Σ_i w_i p_f^i + s >= N̄ p_u − H − N̄ C_0               (44), rescaled
                     lo <= R(ψ^{i−1})ᵀ (p_f^i − p_f^{i−1}) <= hi              (29)-(31)
                     s >= 0

        The (44) rows are scaled by 1e3 (their multipliers, ~ w_1, become O(10)). The
        Hessian block of P_f is diagonal: only its diagonal is written.
        """
        chain, n = problem.chain, len(problem.chain.free)
        ws = self._workspaces.get(("positions", n))
        if ws is None:
            ws = self._workspace(("positions", n), 2 * n + 4, 8 + 2 * n)
            rows = ws.c[:4, : 2 * n].reshape(4, n, 2)  # (44) rows per contact and axis
            if not np.shares_memory(rows, ws.c):
                raise AssertionError("the (44) rows are not a view of the workspace")
            ws.views = (ws.h_diag[: 2 * n], ws.g[: 2 * n], rows, ws.lower[:4])
        h_diag, g, rows, lower = ws.views
        if ws.owner is not problem:  # (29)-(31): each step in the box of the previous one
            kin = slice(4, 4 + 2 * n)
            ws.c[kin, : 2 * n] = problem.kin_rows
            ws.lower[kin], ws.upper[kin] = problem.kin_lower, problem.kin_upper
            ws.owner = problem
        np.multiply(2.0, point.weights.repeat(2), out=h_diag)  # ρ
        np.multiply(h_diag, problem.neg_xy_hat, out=g)  # −ρ P̂_f
        # (44): the region's centre is C_0 + Σ_i w_i p_f^i, w_i = Σ_k g_{k,i} Δμ_k
        np.multiply(_ROW_SCALE, chain.normals3 * point.centre_w[:, None], out=rows)
        fixed = point.half.take(_TWICE) + point.centre_c @ chain.normals_t  # _offsets
        np.multiply(_ROW_SCALE, problem.target - fixed, out=lower)
        x = self._solve(ws, "feasibility positions QP")
        return x[: 2 * n].reshape(n, 2)

    def _timings_qp(self, problem: _Problem, point: _Iterate, steps: _Steps, stage: int):
        """Phase times with the positions fixed (Sec. IV-D, QPs 2 and 4), as μ (47).

        Variables    ν = μ / μ̂ of the free phase ends (V), s (4)
        Objective    Σ (μ̂ − μ)² + ε (μ/μ̂ − 1)² + Σ_i K_s^i ‖p̂_f^i − p_f^i‖² (1 − μ^{i,0}/μ^{i−1,0})²
                     + w_s ‖s‖² + w_1 Σ s                                         (51), (52)
        Constraints  Σ_k (O_k − O_{k−1}) μ_k(μ) + s >= N̄ p_u, μ_k linearized    (44), rescaled
                     μ_{X,M} μ_a <= μ_b <= μ_{X,m} μ_a for two free ends, / μ̂_b     (49)
                     box from past phase times, and μ <= 1 (no end before t⁰)    (49), (51)
                     s >= 0

        μ spans 1 down to ~1e-5 over the free times; ν ≈ 1 keeps the QP well scaled. The
        linearization point is the current iterate μ⁰; the step term is linearized there
        too (Gauss-Newton).
        """
        chain = problem.chain
        v = len(chain.layout.var_keys)
        n_pairs = len(problem.pair_rows) // 2
        key = ("timings", chain.phase, v, n_pairs)
        ws = self._workspaces.get(key)
        if ws is None:
            ws = self._workspace(key, v + 4, 8 + v + 2 * n_pairs, lambda ws: _timing_rows(ws, v))
            ws.views = (ws.c[:4, :v], ws.lower[:4], ws.h[:v, :v], ws.h_diag[:v], ws.g[:v])
        c4, lower, h, h_diag, g = ws.views
        if ws.owner is not problem:  # boxes on the free ends, then (49) for each pair a < b
            ws.lower[4 : 4 + v], ws.upper[4 : 4 + v] = problem.nu_box
            ws.c[4 + v : -4, :v] = problem.pair_rows
            ws.owner = problem
        mu, m0, scale = point.mu, point.m, problem.m_hat
        centres = steps.centres
        if centres is None:  # kept for the region of the output plan
            centres = steps.centres = chain.centre_c + chain.centre_w @ steps.xy
        half4 = chain.half4
        if half4 is None:  # the half sizes in rows of (45)
            half4 = chain.half4 = chain.half.take(_TWICE, axis=-1)
        pieces = half4 + centres @ chain.normals_t
        jumps = pieces.copy()
        np.subtract(pieces[1:], pieces[:-1], out=jumps[1:])  # O_k − O_{k−1}, O_{−1} = 0
        # (44): ∂μ_k/∂μ_v = a_kv μ_k / μ_v, exact for phase ends and the rigid tail, the tangent
        # of μ_a^{1−α} μ_b^α inside a double support
        jumps_t = jumps.T
        jacobian = jumps_t @ (chain.node_a * mu[:, None])  # times μ_v / μ⁰_v
        np.multiply(_ROW_SCALE * jacobian, scale / m0, out=c4)
        sums = problem.target - jumps_t @ mu + _add_reduce(jacobian, axis=1)
        np.multiply(_ROW_SCALE, sums, out=lower)
        # step term, Gauss-Newton: f_i = 1 − μ^{i,0}/μ^{i−1,0} ≈ f_i⁰ + ∇f_i (μ − μ⁰)
        td = point.td
        before = point.before
        grad = problem.neg_td_r / before[:, None]
        grad += (td / (before * before))[:, None] * problem.td_before
        f0 = point.f0  # 1 − td / before
        if _min_reduce(f0) < problem.f_min:  # max(f, f_min) is flat where floored
            floored = f0 < problem.f_min
            grad[floored] = 0.0
            offset = np.where(floored, problem.f_min, f0 - grad @ m0)
        else:  # NaN: as unfloored
            offset = f0 - grad @ m0
        k = problem.step_k * steps.squares
        grad *= scale
        weighted = 2.0 * (grad.T * k)
        # cost, quadratic in ν with the positions fixed: the μ terms (diagonal), the step term
        h[:] = weighted @ grad
        h_diag += problem.time_h
        np.add(problem.time_g, weighted @ offset, out=g)
        x = self._solve(ws, "feasibility timings QP")
        m_new = np.minimum(np.maximum(x[:v] * scale, problem.m_lo), problem.m_hi)
        return chain.t0 - np.log(m_new) / self.omega  # (47)

    # ------------------------------------------------------------------ plans
    def _plan(self, chain: _Chain, plan: FootstepPlan, theta, xy):
        """The plan with the new positions and times (past times kept bit for bit), and its
        phase times (t_ds, t_s) [s] as arrays (a time that does not move is ``const + 0``)."""
        layout = chain.layout
        times = chain.ds_c + chain.ds_a @ theta, chain.s_c + chain.s_a @ theta
        t_ds, t_s = times[0].tolist(), times[1].tolist()
        moving_ds, moving_s = layout.moving_ds, layout.moving_s
        first = layout.free[0] if layout.free else len(plan.steps)
        steps = list(plan.steps[:first])
        moved = zip(plan.steps[first:], xy.tolist(), strict=True)
        for i, (step, (x, y)) in enumerate(moved, start=first):
            steps.append(Footstep(
                step.foot, SolePose(x, y, step.pose.yaw_rad),
                t_ds[i] if moving_ds[i] else step.t_ds_s,
                t_s[i] if moving_s[i] else step.t_s_s,
            ))  # fmt: skip
        for i in layout.moving_fixed:  # the current contact's phase ends may move
            step = steps[i]
            ds = t_ds[i] if moving_ds[i] else step.t_ds_s
            s = t_s[i] if moving_s[i] else step.t_s_s
            steps[i] = Footstep(step.foot, step.pose, ds, s)
        new_plan = FootstepPlan(  # replace(plan, steps=...) without its field lookups
            plan.stance, plan.start_s, tuple(steps), plan.ends_standing, plan.starts_from_stance
        )
        return new_plan, times

    def _repair(self, plan: FootstepPlan, t0: float, located=None, phase_times=None):
        """The plan with every future duration clamped into (48) by a forward pass (the
        current phase ending after t⁰); the same object when nothing needs it. ``located``:
        :func:`_locate` of the plan at t⁰ and ``phase_times`` its (t_ds, t_s), if known."""
        phase, c = located or _locate(plan, t0)
        if phase in ("standing", "final") or self._durations_hold(plan, phase, c, phase_times):
            return plan
        steps, last = plan.steps, len(plan.steps) - 1
        times = {(i, k): (s.t_ds_s if k == "ds" else s.t_s_s)
                 for i, s in enumerate(steps) for k in ("ds", "s")}  # fmt: skip
        times[(-1, "s")] = plan.start_s
        new = dict(times)
        (ds_lo, ds_hi), (ss_lo, ss_hi), (st_lo, st_hi) = (self.bounds[p] for p in _PHASES)
        keys = ([(c, "ds")] if phase == "double" else []) + [(c, "s")]
        keys += [(i, k) for i in range(c + 1, last + 1) for k in ("ds", "s")]
        for i, kind in keys:
            if (i, kind) == (last, "s"):
                new[(i, kind)] = new[(i, "ds")] + (times[(i, "s")] - times[(i, "ds")])
                continue
            has_before = i > 0 or plan.starts_from_stance
            if kind == "ds":
                start = (i - 1, "s")
                lo, hi = ds_lo, ds_hi
                if i != last:
                    lo, hi = max(lo, st_lo - ss_hi), min(hi, st_hi - ss_lo)
            else:
                start = (i, "ds")
                lo, hi = ss_lo, ss_hi
                if has_before:
                    ds = new[(i, "ds")] - new[(i - 1, "s")]
                    lo, hi = max(lo, st_lo - ds), min(hi, st_hi - ds)
            duration = times[(i, kind)] - times[start]
            value = times[(i, kind)]
            if new[start] != times[start] or not (lo - _TOL_S <= duration <= hi + _TOL_S):
                value = new[start] + min(max(duration, lo), hi)
            if (i, kind) == keys[0] and value != times[keys[0]]:
                value = max(value, t0 + _MIN_REMAINING_S)  # the current phase, if overdue
            new[(i, kind)] = value
        if all(new[key] == times[key] for key in keys):
            return plan
        return replace(plan, steps=tuple(
            replace(s, t_ds_s=new[(i, "ds")], t_s_s=new[(i, "s")]) for i, s in enumerate(steps)
        ))  # fmt: skip

    def _durations_hold(self, plan: FootstepPlan, phase: str, c: int, phase_times=None) -> bool:
        """Whether every duration that :meth:`_repair` would clamp is inside (48), within half
        its tolerance (then the forward pass, which also bounds a double support by the step
        bounds less the single support's, would change nothing): the durations of
        :meth:`_duration_checks`, all at once."""
        t_ds, t_s = phase_times or plan.phase_times()
        n = len(t_ds)
        found = self._duration_memo.get((phase, c, n, plan.starts_from_stance))
        end, start, lo, hi = found or self._duration_checks(phase, c, n, plan.starts_from_stance)
        times = np.concatenate((t_ds, t_s, (plan.start_s,)))
        d = times[end] - times[start]  # NaN-free: (48) fails on NaN below, as min/max did
        return bool(np.logical_and.reduce((d >= lo) & (d <= hi)))

    def _duration_checks(self, phase: str, c: int, n: int, starts_from_stance: bool):
        """Indices (end, start) into (t_ds (n), t_s (n), start_s) of the durations checked by
        :meth:`_durations_hold`, and their bounds (48) widened by half the tolerance: the
        double supports from that of the current phase (from the next one in single
        support), the single supports and steps from the current contact's on, none that
        starts before the plan (a plan under way); by the shape, once."""
        key = (phase, c, n, starts_from_stance)
        found = self._duration_memo.get(key)
        if found is None:
            tol = 0.5 * _TOL_S
            ends, starts, los, his = [], [], [], []

            def add(end, start, phase_name):
                lo, hi = self.bounds[phase_name]
                ends.append(end), starts.append(start), los.append(lo - tol), his.append(hi + tol)

            def before(i):  # index of t_s^{i−1}, or of the plan's start (None: no start)
                if i > 0:
                    return n + i - 1
                return 2 * n if starts_from_stance else None

            for i in range(c if phase == "double" else c + 1, n):
                if before(i) is not None:
                    add(i, before(i), "double_support")
            for i in range(c, n - 1):
                add(n + i, i, "single_support")
            for i in range(c, n - 1):
                if before(i) is not None:
                    add(n + i, before(i), "step")
            found = (np.array(ends, dtype=int), np.array(starts, dtype=int), np.array(los),
                     np.array(his))  # fmt: skip
            self._duration_memo[key] = found
        return found

    def _step_offsets(self, plan: FootstepPlan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """R(ψ^{i−1})ᵀ (p^i − p^{i−1}) for steps i = 1..S−1, and its bounds (29)-(31) [m]."""
        xy, yaw = plan.points_xy()[2:], plan.points_yaw()[2:]
        d = xy[1:] - xy[:-1]
        c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
        after_right = np.array([step.foot is Foot.RIGHT for step in plan.steps[:-1]])[:, None]
        lo = np.where(after_right, self._kinematic[Foot.RIGHT][0], self._kinematic[Foot.LEFT][0])
        hi = np.where(after_right, self._kinematic[Foot.RIGHT][1], self._kinematic[Foot.LEFT][1])
        return local, lo, hi

    def _kinematics_hold(self, chain: _Chain, plan: FootstepPlan) -> bool:
        """(29)-(31) for every contact not yet on the ground."""
        if not chain.free:
            return True
        local, lo, hi = self._step_offsets(plan)
        future = slice(chain.free[0] - 1, None)
        return bool(np.all(local[future] >= lo[future] - _KIN_TOL_M) and
                    np.all(local[future] <= hi[future] + _KIN_TOL_M))  # fmt: skip

    def _check_plan(self, plan: FootstepPlan) -> None:
        """Finite times and positions; consecutive soles neither crossed nor overlapping
        (:func:`_crossed_or_overlapping`)."""
        xy, yaw = plan.points_xy(), plan.points_yaw()
        t_ds, t_s = plan.phase_times()
        start_s = plan.start_s if plan.starts_from_stance and plan.steps else 0.0
        # a finite sum has finite terms (an overflowing one falls to the checks per entry)
        total = _add_reduce(xy, axis=None) + _add_reduce(yaw) + _add_reduce(t_ds)
        if not math.isfinite(total + _add_reduce(t_s) + start_s):
            finite = np.isfinite(xy).all() and np.isfinite(yaw).all() and math.isfinite(start_s)
            if not (finite and np.isfinite(t_ds).all() and np.isfinite(t_s).all()):
                require_finite("footstep positions", xy)  # raises, naming what is not finite
                require_finite("footstep yaws", yaw)
                times = [t for s in plan.steps for t in (s.t_ds_s, s.t_s_s)]
                times += [start_s] if plan.starts_from_stance else []
                require_finite("phase times", times)
        pairs, following, following_left, sign, (at, after) = self._contact_pairs(plan)
        xy_a, yaw_a = xy[at], yaw[at]  # slices when the pairs are consecutive points
        d = xy[after] - xy_a
        width = self.sole_size[1] * (1.0 - 1e-9)
        # the side of _crossed_or_overlapping (where(left, side, −side) = side × ±1): both
        # checks pass when every pair is at least a sole width to its side
        side = (np.cos(yaw_a) * d[:, 1] - np.sin(yaw_a) * d[:, 0]) * sign  # the same bits
        if not side.size or _min_reduce(side) >= width:
            return
        crossed, overlap = _crossed_or_overlapping(
            xy_a, yaw_a, xy[following], yaw[following], following_left, self.sole_size[1]
        )
        if not (crossed.any() or overlap.any()):
            return
        for name, bad in (("crosses", crossed), ("overlaps", overlap)):
            if np.any(bad):
                k = int(pairs[np.argmax(bad)]) + 1
                what = "stance right sole" if k == 1 else f"step {k - 2}"
                raise FeasibilityError(f"self-intersecting plan: the {what} {name} the sole "
                                       "before it")  # fmt: skip

    def _contact_pairs(self, plan: FootstepPlan) -> tuple[np.ndarray, ...]:
        """Plan points k with (k, k + 1) consecutive contacts of opposite feet, the points
        k + 1, whether they are left soles (and that as ±1), and indices of both (slices when
        the k are consecutive); by the plan's shape (its steps alternate feet), once."""
        key = (len(plan.steps), plan.steps[0].foot if plan.steps else None)
        key += (plan.starts_from_stance,)
        found = self._pairs.get(key)
        if found is None:
            left = np.array([True, False] + [s.foot is Foot.LEFT for s in plan.steps])
            pairs = np.flatnonzero(left[1:] != left[:-1])  # (k, k + 1): consecutive contacts
            if not plan.starts_from_stance:
                pairs = pairs[pairs >= 2]  # a plan under way: its stance is not its past
            following_left = left[pairs + 1]
            sign = np.where(following_left, 1.0, -1.0)
            index = (pairs, pairs + 1)
            if len(pairs) and np.array_equal(pairs, np.arange(pairs[0], pairs[-1] + 1)):
                first, end = int(pairs[0]), int(pairs[-1]) + 1
                index = (slice(first, end), slice(first + 1, end + 1))
            found = self._pairs[key] = (pairs, pairs + 1, following_left, sign, index)
        return found

    def _result(self, plan, new_plan, t0, dcm, before, after, costs, fractions, failed):
        slack = np.maximum(after.violation_m(dcm), 0.0)
        return FeasibilityResult(
            plan=new_plan,
            changed=new_plan is not plan,
            feasible=bool(_max_reduce(slack) <= _TOL_M),
            region_before=before,
            region_after=after,
            slack_m=slack,
            _find_active=lambda: self._active(new_plan, t0, slack),
            costs=costs,
            step_fractions=fractions,
            failed_qps=failed,
        )

    def _active(self, plan: FootstepPlan, t0: float, slack: np.ndarray) -> ActiveConstraints:
        """Stability rows with slack; (29) and (48) bounds met within 1 µm / 1 µs."""
        kinematic, timing = [], []
        if len(plan.steps) > 1:
            local, lo, hi = self._step_offsets(plan)
            future = np.array([s.t_s_s > t0 for s in plan.steps[:-1]])[:, None]
            for name, bound in (("min", lo), ("max", hi)):
                hits = np.argwhere(future & (np.abs(local - bound) <= _ACTIVE_TOL))
                kinematic += [(int(i) + 1, "xy"[a], name) for i, a in hits]
        kinematic.sort()
        t_ds = np.array([s.t_ds_s for s in plan.steps])
        t_s = np.array([s.t_s_s for s in plan.steps])
        before = np.append(plan.start_s if plan.starts_from_stance else np.nan, t_s[:-1])
        inner = np.arange(len(t_s)) < len(t_s) - 1  # the last contact has no single support
        spans = {
            "double_support": (t_ds - before, t_ds > t0),
            "single_support": (t_s - t_ds, inner & (t_s > t0)),
            "step": (t_s - before, inner & (t_s > t0)),
        }
        for phase, (duration, future) in spans.items():
            for name, bound in zip(("min", "max"), self.bounds[phase], strict=True):
                hits = np.flatnonzero(future & (np.abs(duration - bound) <= _ACTIVE_TOL))
                timing += [(int(i), phase, name) for i in hits]
        timing.sort()
        rows = tuple(int(r) for r in np.flatnonzero(slack > _TOL_M))
        return ActiveConstraints(rows, tuple(kinematic), tuple(timing))


def _crossed_or_overlapping(xy_a, yaw_a, xy_b, yaw_b, b_is_left, width_m):
    """For pairs of consecutive soles a -> b (arrays over pairs): b on the wrong side of a
    (the feet cross), or b's centre less than a sole width ``width_m`` to a's side (the
    soles overlap). (29)-(31) keep b at least l − dy_f/2 >= s_y to the side (checked by the
    robot configuration), so the solver's outputs always pass; they bound the centres
    only, and soles turned by Δψ may still touch at a corner (not checked)."""
    d = xy_b - xy_a
    side = -np.sin(yaw_a) * d[:, 0] + np.cos(yaw_a) * d[:, 1]
    side = np.where(b_is_left, side, -side)  # > 0 on the correct side
    return side <= 0.0, (side > 0.0) & (side < width_m * (1.0 - 1e-9))


# ---------------------------------------------------------------------------- plan layout
@dataclass(frozen=True, eq=False)
class _Layout:
    """What the *shape* of a plan at t⁰ fixes of :class:`_Chain`, built once per shape and
    solver: the phase at t⁰ and its contact c, the step count, ``ends_standing`` and
    ``starts_from_stance`` (:meth:`FeasibilitySolver._layout`). The control loop re-plans
    one shape for a whole phase, so only the plan's values are read each Δt.

    Times (:func:`_time_expressions`): the variables ``var_keys``, the unit coefficients
    ``ds_a``/``s_a``; the steps whose t_ds/t_s is a variable (``ds_free``/``s_free``, their
    constant is 0); the rigid tail (times from ``first_tail`` on minus the last variable's
    reference ``anchor``). (48)/(49): ``box_sources`` (variable, kind "ds"/"s"/"start" and
    step of its past start, min [s], max [s]; ``box_bounded``: those variables);
    ``pair_arrays`` (a, b, e^{−ω min}, e^{−ω max}) and ``pair_rows`` (their unit entries) of
    the pairs of variables, ``pair_flat_index`` the flat indices of their entries of μ_a
    (rows ``pair_row_index`` and the next ones). Pieces
    (:func:`_pieces`): ``node_a``, ``centre_w``; the later pieces' starts mix
    ``s_c[piece_prev]`` and ``ds_c[piece_next]`` by ``1 − a`` and ``a``; their half sizes
    ``half_tail``; ``centre_beta``: the weights of contact c in the pieces of step c + 1 (the
    only fixed contact among the later pieces). (52) and (29): the ``touchdown`` contacts
    (before each free one; ``touchdown_point``: their plan points), ``td_coef`` =
    ``s_a[touchdown]`` (one unit entry per row, in column ``td_col``), ``odd`` (the feet
    alternate), and the (row, column) of the kinematic rows' entries.
    """

    phase: str
    support: int | None
    free: tuple[int, ...] = ()
    var_keys: tuple[tuple[int, str], ...] = ()
    ds_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    s_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    ds_free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    s_free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    anchor: tuple[int, str] | None = None
    first_tail: int = 0
    box_sources: tuple = ()
    box_bounded: tuple[int, ...] = ()
    pair_arrays: tuple = (np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0), np.zeros(0))
    pair_rows: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    pair_row_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    pair_flat_index: tuple = (np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    node_a: np.ndarray = field(default_factory=lambda: np.zeros((1, 0)))
    centre_w: np.ndarray = field(default_factory=lambda: np.zeros((1, 0)))
    piece_prev: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), dtype=int))
    piece_next: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), dtype=int))
    a: np.ndarray = field(default_factory=lambda: np.zeros(0))
    one_minus_a: np.ndarray = field(default_factory=lambda: np.zeros(0))
    half_tail: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    centre_beta: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    touchdown: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    touchdown_point: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    td_coef: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    td_col: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    odd: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    kin_index: tuple = (np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    moving_ds: tuple[bool, ...] = ()
    moving_s: tuple[bool, ...] = ()
    moving_fixed: tuple[int, ...] = ()

    @property
    def n_vars(self) -> int:
        return len(self.var_keys)

    @property
    def first_piece(self) -> int:
        """Index of the first piece of step c + 1 (after the first constraint, and the
        single support on c that follows a current double support)."""
        return 2 if self.phase == "double" else 1


def _layout(shape: tuple, params: FeasibilityParams, bounds: dict, omega: float, square_half):
    """The :class:`_Layout` of ``shape`` = (phase, c, steps, ends_standing,
    starts_from_stance)."""
    phase, c, n_steps, ends_standing, starts_from_stance = shape
    if phase in ("standing", "final"):  # one constraint forever: the region is that rectangle
        return _Layout(phase, c)
    times = _time_expressions(phase, c, n_steps, params.timing_steps)
    durations = _time_bounds(times, n_steps, starts_from_stance, bounds, omega)
    pieces = _pieces(phase, c, n_steps, ends_standing, times, params.n_ds, square_half)
    return _Layout(phase, c, **times, **durations, **pieces, **_step_rows(c, n_steps, times))


def _time_expressions(phase: str, c: int, n_steps: int, timing_steps: int) -> dict:
    """Free: the end of the current phase and the phase ends of the next ``timing_steps``
    steps. Later phase ends keep their durations after the last free one (rigid tail).
    Earlier ones are past and stay."""
    last = n_steps - 1
    keys = ([(c, "ds")] if phase == "double" else []) + [(c, "s")]
    keys += [(i, k) for i in range(c + 1, min(last, c + timing_steps) + 1) for k in ("ds", "s")]
    var_keys = tuple(key for key in keys if key != (last, "s"))
    v = len(var_keys)
    ds_a, s_a = np.zeros((last + 1, v)), np.zeros((last + 1, v))
    for index, (i, kind) in enumerate(var_keys):
        (ds_a if kind == "ds" else s_a)[i, index] = 1.0
    first_tail = c + timing_steps + 1  # rigid tail: the reference time minus the last free one's
    if first_tail <= last:
        ds_a[first_tail:, v - 1] = 1.0
        s_a[first_tail:last, v - 1] = 1.0
    s_a[-1] = ds_a[-1]  # the last contact's single support end is derived from its t_ds
    return {
        "free": tuple(range(c + 1, n_steps)),
        "var_keys": var_keys,
        "ds_a": ds_a,
        "s_a": s_a,
        "ds_free": np.array([i for i, k in var_keys if k == "ds"], dtype=int),
        "s_free": np.array([i for i, k in var_keys if k == "s"], dtype=int),
        "anchor": var_keys[-1],
        "first_tail": first_tail,
        "moving_ds": tuple(bool(x) for x in ds_a.any(axis=1)),
        "moving_s": tuple(bool(x) for x in s_a.any(axis=1)),
        "moving_fixed": tuple(
            i for i in range(c + 1) if ds_a[i].any() or s_a[i].any()
        ),  # steps on the ground (up to c) with a free phase end
    }


def _time_bounds(times: dict, n_steps: int, starts_from_stance: bool, bounds, omega) -> dict:
    """(48)/(49) on every duration that ends at a free time: a past start gives a box on the
    free end (:func:`_chain_times`), a free start a pair; no free time before t⁰ (μ <= 1 of
    (51))."""
    var_keys, last = times["var_keys"], n_steps - 1
    index = {key: k for k, key in enumerate(var_keys)}
    until = var_keys[-1][0]

    def role(key):  # variable index, past time (kind, step), or None (derived, tail, none)
        if key in index:
            return index[key]
        if key == (-1, "s"):
            return ("start", -1) if starts_from_stance else None
        i, kind = key
        return (kind, i) if 0 <= i <= until and key != (last, "s") else None

    sources, pairs = [], []
    for _, _, start, end, (lo, hi) in _durations(n_steps, starts_from_stance, bounds, until):
        a, b = role(start), role(end)
        if not isinstance(b, int):
            continue  # past, or inside the rigid tail (constant durations)
        if isinstance(a, tuple):
            sources.append((b, a[0], a[1], lo, hi))
        elif isinstance(a, int):
            pairs.append((a, b, lo, hi))
    pairs = np.array(pairs, dtype=float).reshape(-1, 4)
    a, b = pairs[:, 0].astype(int), pairs[:, 1].astype(int)
    rows = 2 * np.arange(len(a))
    pair_rows = np.zeros((2 * len(a), len(var_keys)))
    pair_rows[rows, b] = pair_rows[rows + 1, b] = 1.0
    width = len(var_keys)
    return {
        "box_sources": tuple(sources),
        "box_bounded": tuple(sorted({source[0] for source in sources})),
        "pair_arrays": (a, b, np.exp(-omega * pairs[:, 2]), np.exp(-omega * pairs[:, 3])),
        "pair_rows": pair_rows,
        "pair_row_index": rows,
        "pair_flat_index": (rows * width + a, (rows + 1) * width + a),
    }


def _pieces(phase, c, n_steps, ends_standing, times, n_ds: int, square_half) -> dict:
    """Pieces of O(t) after t⁰: the first constraint, then (45) and the tail (46).

    Every later step i contributes N_ds + 1 pieces starting at (1 − a) t_s^{i−1} + a t_ds^i,
    a = 0, 1/N_ds, ..., (N_ds − 1)/N_ds, 1, centred at (1 − α) p^{i−1} + α p^i with α = a,
    or α = a/2 on the tail (46). Here the parts fixed by the shape: how the starts depend on
    θ and the centres on P_f; :func:`_build_chain` adds the plan's values.
    """
    last, ds_a, s_a = n_steps - 1, times["ds_a"], times["s_a"]
    v, n = len(times["var_keys"]), len(times["free"])
    weights = np.zeros((n_steps, n))
    weights[c + 1 :] = np.eye(n)
    node_a, centre_w = [np.zeros(v)], [np.zeros(n)]
    if phase == "double":  # single support on contact c, already on the ground
        node_a.append(ds_a[c])
        centre_w.append(weights[c])
    i = np.arange(c + 1, last + 1)
    a = np.append(np.arange(n_ds) / n_ds, 1.0)
    alpha = np.tile(a, (len(i), 1))
    if ends_standing and len(i):
        alpha[-1] *= 0.5
    b, beta = (1 - a)[None, :, None], (1 - alpha)[:, :, None]
    later_a = b * s_a[i - 1, None] + a[None, :, None] * ds_a[i, None]
    later_w = beta * weights[i - 1, None] + alpha[:, :, None] * weights[i, None]
    return {
        "node_a": np.vstack([node_a, later_a.reshape(alpha.size, v)]),
        "centre_w": np.vstack([centre_w, later_w.reshape(alpha.size, n)]),
        "piece_prev": (i - 1)[:, None],
        "piece_next": i[:, None],
        "a": a,
        "one_minus_a": 1 - a,
        "half_tail": np.tile(square_half, (alpha.size, 1)),
        "centre_beta": beta[0] if len(i) else np.zeros((0, 1)),
    }


def _step_rows(c: int, n_steps: int, times: dict) -> dict:
    """Index arrays of (52) (the touchdown of each free contact, at t_s^{i−1}) and of the
    (29) rows R(ψ^{i−1})ᵀ (p^i − p^{i−1}): per free contact k, the 2 × 2 block R(ψ^{i−1})ᵀ on
    its own columns and −R(ψ^{i−1})ᵀ on the previous free contact's (from k = 1)."""
    n = n_steps - 1 - c
    touchdown = np.arange(c, n_steps - 1)  # contact i lands at t_s^{i−1}
    k = np.arange(n)
    rows = [2 * k, 2 * k, 2 * k + 1, 2 * k + 1]  # entries (0, 0), (0, 1), (1, 0), (1, 1)
    cols = [2 * k, 2 * k + 1, 2 * k, 2 * k + 1]
    rows += [r[1:] for r in rows]
    cols += [q[1:] - 2 for q in cols]
    td_coef = times["s_a"][touchdown]
    td_col = td_coef.argmax(axis=1) if td_coef.size else np.zeros(n, dtype=int)
    if not np.array_equal(td_coef, np.eye(td_coef.shape[1])[td_col]):  # by construction
        raise AssertionError("a touchdown time is not one free phase end")
    return {
        "touchdown": touchdown,
        "touchdown_point": touchdown + 2,
        "td_coef": td_coef,
        "td_col": td_col,
        "odd": k % 2 == 1,
        "kin_index": (np.concatenate(rows), np.concatenate(cols)),
    }


@dataclass(eq=False, slots=True)
class _Chain:
    """The plan at t⁰ as functions of the decision variables: its :class:`_Layout` and the
    plan's values.

    Times: θ (V,) are the free phase ends [s]; plan time ``(i, "ds"|"s")`` is
    ``const + coef @ θ`` (``ds_c``, ``ds_a``, ``s_c``, ``s_a``). Positions: the ``free``
    steps (n,). Pieces k = 0..P−1 of O(t): start ``node_c[k] + node_a[k] @ θ`` (piece k
    ends where k+1 starts, the last one never), half sizes ``half[k]`` in the N̄ frame,
    centre ``centre_c[k] + centre_w[k] @ P_f``. ``box``: per variable [earliest, latest] [s].
    """

    layout: _Layout
    located: tuple[str, int | None]
    t0: float
    yaw: float
    normals: np.ndarray
    first_centre: np.ndarray
    first_half: np.ndarray
    ds_c: np.ndarray
    s_c: np.ndarray
    node_c: np.ndarray
    half: np.ndarray
    centre_c: np.ndarray
    box: list
    half4: np.ndarray | None = None  # ½(dx, dy, dx, dy) of every piece (P, 4), once needed
    normals_t: np.ndarray | None = None  # N̄ᵀ (a view)
    normals3: np.ndarray | None = None  # N̄[:, None, :] (4, 1, 2) (a view)

    phase = property(lambda self: self.layout.phase)
    support = property(lambda self: self.layout.support)
    free = property(lambda self: self.layout.free)
    var_keys = property(lambda self: self.layout.var_keys)
    n_vars = property(lambda self: self.layout.n_vars)
    ds_a = property(lambda self: self.layout.ds_a)
    s_a = property(lambda self: self.layout.s_a)
    node_a = property(lambda self: self.layout.node_a)
    centre_w = property(lambda self: self.layout.centre_w)


def _build_chain(plan: FootstepPlan, t0: float, solver: FeasibilitySolver) -> _Chain:
    """Locate the phase at t⁰, the first constraint, then the plan's values on the layout of
    its shape: the times (:func:`_chain_times`) and the pieces' starts, sizes and centres."""
    zmp_half = solver.zmp_half
    located = phase, c = _locate(plan, t0)
    steps = plan.steps
    if phase == "standing":
        stance = plan.final_stance() if steps else plan.stance
        first = double_support_rectangle(stance.left, stance.right, zmp_half)
    elif phase == "single" or phase == "final":
        pose = steps[c].pose
        first = (pose.xy, pose.yaw_rad, zmp_half.copy())
    else:
        first = double_support_rectangle(_previous_pose(plan, c), steps[c].pose, zmp_half)
    if phase == "double" and c == len(steps) - 1 and plan.ends_standing:
        phase = "final"  # the last double support, then standing on the same two soles
    layout = solver._layout((phase, c, len(steps), plan.ends_standing, plan.starts_from_stance))
    yaw, first_centre, first_half = float(first[1]), np.asarray(first[0], dtype=float), first[2]
    normals, normals_t, normals3 = solver._normals(yaw)
    first_half = np.asarray(first_half)
    if phase in ("standing", "final"):
        empty = np.zeros(0)
        return _Chain(
            layout, located, t0, yaw, normals, first_centre, first_half, empty, empty,
            np.array([t0]), first_half[None], first_centre[None], [],
            normals_t=normals_t, normals3=normals3,
        )  # fmt: skip
    ds_c, s_c, box = _chain_times(layout, plan, t0)
    k0 = layout.first_piece
    node_c = np.empty(len(layout.node_a))
    node_c[0] = t0
    half = np.empty((len(node_c), 2))
    half[0], half[k0:] = first_half, layout.half_tail
    centre_c = np.zeros((len(node_c), 2))
    centre_c[0] = first_centre
    xy_c = first_centre if phase == "single" else steps[c].xy  # single: the same sole
    if k0 == 2:  # single support on contact c, already on the ground, after the current DS
        node_c[1] = ds_c[c]
        half[1] = inscribed_half_size(zmp_half, steps[c].pose.yaw_rad - yaw)
        centre_c[1] = xy_c
    # (43): later pieces start at (1 − a) t_s^{i−1} + a t_ds^i; only contact c is fixed there
    later = layout.one_minus_a * s_c[layout.piece_prev] + layout.a * ds_c[layout.piece_next]
    node_c[k0:] = later.ravel()
    centre_c[k0 : k0 + len(layout.centre_beta)] = layout.centre_beta * xy_c
    return _Chain(
        layout, located, t0, yaw, normals, first_centre, first_half, ds_c, s_c, node_c, half,
        centre_c, box, normals_t=normals_t, normals3=normals3,
    )  # fmt: skip


def _chain_times(layout: _Layout, plan: FootstepPlan, t0: float):
    """The constants ``ds_c``, ``s_c`` of the plan's times (``const + coef @ θ``) and the box
    [earliest, latest] [s] of each variable from (48) on durations that start in the past."""
    ds_c, s_c = plan.phase_times()
    reference = {"ds": ds_c.tolist(), "s": s_c.tolist()}  # the reference times [s]
    i_a, k_a = layout.anchor
    anchor_s = reference[k_a][i_a]
    ds_c[layout.ds_free], s_c[layout.s_free] = 0.0, 0.0  # the variables themselves
    last = len(ds_c) - 1
    if layout.first_tail <= last:
        ds_c[layout.first_tail :] -= anchor_s
        s_c[layout.first_tail : last] -= anchor_s
    held = 0.0 if plan.ends_standing else plan.steps[-1].t_s_s - plan.steps[-1].t_ds_s
    s_c[-1] = ds_c[-1] + held
    earliest = t0 + _MIN_REMAINING_S
    box = [[earliest, math.inf] for _ in range(layout.n_vars)]
    for b, kind, i, lo, hi in layout.box_sources:
        start = float(plan.start_s) if kind == "start" else reference[kind][i]
        box[b][0], box[b][1] = max(box[b][0], start + lo), min(box[b][1], start + hi)
    for b in layout.box_bounded:  # the others are [earliest, inf]
        limits = box[b]
        limits[1] = max(limits[1], limits[0])  # an overdue current phase ends now
    return ds_c, s_c, box


def _theta(chain: _Chain, plan: FootstepPlan) -> np.ndarray:
    """The plan's values of the free phase ends [s]."""
    steps = plan.steps
    return np.array([steps[i].t_ds_s if k == "ds" else steps[i].t_s_s for i, k in chain.var_keys])


def _free_xy(chain: _Chain, plan: FootstepPlan) -> np.ndarray:
    """The plan's positions of the free contacts (n, 2) [m]."""
    return plan.points_xy()[2 + len(plan.steps) - len(chain.free) :]


def _locate(plan: FootstepPlan, t0: float) -> tuple[str, int | None]:
    """The phase at t⁰, as :meth:`FootstepPlan.contacts_at`: ``standing`` (no plan, or
    after its end), ``double`` onto contact c (also while standing before the plan starts),
    ``single`` on c, or ``final``: on the last contact forever."""
    steps = plan.steps
    if not steps or t0 >= plan.end_s:
        return "standing", None
    if plan.starts_from_stance and t0 < steps[0].t_ds_s:
        return "double", 0
    last = len(steps) - 1
    for i in range(1, last + 1):
        if t0 < steps[i - 1].t_s_s:
            return "single", i - 1
        if t0 < steps[i].t_ds_s:
            return "double", i
    return "final", last


def _previous_pose(plan: FootstepPlan, c: int) -> SolePose:
    if c == 0:
        return plan.stance.sole(plan.steps[0].foot.other)
    return plan.steps[c - 1].pose


def _durations(n_steps: int, starts_from_stance: bool, bounds: dict, until: int | None = None):
    """(step, phase, start key, end key, (min, max)) of every duration bounded by (48), of
    steps up to ``until`` (all by default); key (−1, "s") is the plan's start. The last
    contact has no single support (it is the final stance, or held)."""
    last = n_steps - 1
    out = []
    for i in range(min(last, last if until is None else until) + 1):
        before = (i - 1, "s") if i > 0 or starts_from_stance else None
        if before is not None:
            out.append((i, "double_support", before, (i, "ds"), bounds["double_support"]))
        if i != last:
            out.append((i, "single_support", (i, "ds"), (i, "s"), bounds["single_support"]))
            if before is not None:
                out.append((i, "step", before, (i, "s"), bounds["step"]))
    return out


def _timing_rows(ws: _Workspace, v: int) -> None:
    """Constant parts of the timings QP rows: identity boxes on ν, then the (49) pairs as
    ``row <= 0`` (duration >= min) and ``row >= 0`` (duration <= max)."""
    ws.c[4 : 4 + v, :v] = np.eye(v)
    ws.upper[4 + v : -4 : 2] = 0.0
    ws.lower[5 + v : -4 : 2] = 0.0


def _duration_bounds(steps) -> dict[str, tuple[float, float]]:
    """(48) as {phase: (min [s], max [s])}, checked: 0 < min <= max, and consistent (some
    double support leaves room for a single support inside the step bounds)."""
    bounds = {
        "double_support": (steps.double_support_min_s, steps.double_support_max_s),
        "single_support": (steps.single_support_min_s, steps.single_support_max_s),
        "step": (steps.step_min_s, steps.step_max_s),
    }
    for phase, (lo, hi) in bounds.items():
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise FeasibilityError(
                f"{phase} duration bounds must satisfy 0 < min <= max (got [{lo}, {hi}] s)"
            )
    (ds_lo, ds_hi), (ss_lo, ss_hi), (st_lo, st_hi) = (bounds[p] for p in _PHASES)
    if max(ds_lo, st_lo - ss_hi) > min(ds_hi, st_hi - ss_lo):
        raise FeasibilityError(
            f"inconsistent duration bounds: no double support in [{ds_lo}, {ds_hi}] s leaves "
            f"a single support in [{ss_lo}, {ss_hi}] s inside a step of [{st_lo}, {st_hi}] s"
        )
    return bounds


def timings_from_mu(mu: np.ndarray, omega_per_s: float, t0_s: float) -> np.ndarray:
    """(47) for the rescaled μ = e^{−ω (t − t⁰)}: t = t⁰ − ln(μ) / ω [s]."""
    return t0_s - np.log(np.asarray(mu, dtype=float)) / omega_per_s


def mu_from_timings(t_s: np.ndarray, omega_per_s: float, t0_s: float) -> np.ndarray:
    """μ = e^{−ω (t − t⁰)}: the μ^{i,j} = e^{−ω t^{i,j}} of (44) times e^{ω t⁰}."""
    return np.exp(-omega_per_s * (np.asarray(t_s, dtype=float) - t0_s))
