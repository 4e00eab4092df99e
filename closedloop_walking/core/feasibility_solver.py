"""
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

import numpy as np

from closedloop_walking.core.errors import require_finite
from closedloop_walking.core.feasibility_chain import (
    _build_chain,
    _Chain,
    _duration_bounds,
    _free_xy,
    _Layout,
    _layout,
    _theta,
)
from closedloop_walking.core.feasibility_iterate import _Iterate, _Problem, _Steps, _Workspace
from closedloop_walking.core.feasibility_plan import PlanEdits
from closedloop_walking.core.feasibility_region import (
    _SIGNS,
    _TWICE,
    FeasibilityRegion,
    _add_reduce,
    _axes,
    _min_reduce,
    _previous,
)
from closedloop_walking.core.feasibility_types import (
    _TOL_M,
    FeasibilityError,
    FeasibilityParams,
    FeasibilityResult,
)
from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan
from closedloop_walking.core.qp import ActiveSetQp, InfeasibleQpError
from closedloop_walking.core.zmp_constraints import kinematic_bounds

_INF = 1e20
_ROW_SCALE = 1e3  # (44) rows scaled: their multipliers, ~ w_1 + 2 w_s s, become O(10)
# T of the step weight of (52) floored at this [s]: K_s^i ∝ 1/(1 − e^{−ω T̂_i})² diverges when
# the first free contact lands at t⁰ (touchdown instants, T̂_1 ~ 1e-16 s gave 1e25 in the
# timings QP Hessian, which proxsuite then never solved, warm or cold)
_STEP_WEIGHT_MIN_T_S = 0.1


class FeasibilitySolver(PlanEdits):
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


def _timing_rows(ws: _Workspace, v: int) -> None:
    """Constant parts of the timings QP rows: identity boxes on ν, then the (49) pairs as
    ``row <= 0`` (duration >= min) and ``row >= 0`` (duration <= max)."""
    ws.c[4 : 4 + v, :v] = np.eye(v)
    ws.upper[4 + v : -4 : 2] = 0.0
    ws.lower[5 + v : -4 : 2] = 0.0
