"""Closed-loop IS-MPC with the first-order delayed ZMP model, Sec. III (24)-(38).

At each Δt the MPC takes the *measured* pendulum state — CoM, CoM velocity and ZMP — plus
the ZMP command already sent, and returns the ZMP reference for the next Δt. Its model of
the ZMP is (19): the ZMP follows the reference with rate λ after a delay δ_d, so the plan
stays feasible for the real robot without a stabilizer.

QP layout (x and y are coupled only by the rotated ZMP and step rectangles):

    Variables    U_x, U_y (C each): reference increments u^k of (22)
                 P_x, P_y (M each): positions of the steps that touch down inside the
                                    horizon (unused slots are pinned to 0 by the cost)
    Objective    (38): β_z ‖P_z − P_z,obj‖² + β_ż ‖Ṗ_z‖² + β_f ‖P_f − P̂_f‖²
                       + β_u ‖P_u − P_u,obj‖² + β_u̇ ‖Ṗ_u − Ṗ_u,obj‖² (β_u, β_u̇ standing only)
                 P_z,obj is the centre of the sliding ZMP rectangle, linear in P_f.
    Equalities   stability (36) / (37) (or (40) under a known external force), per axis
    Inequalities ZMP in its sliding rectangle at t⁰ + δ_d + kΔt, k = 1..C   (24)-(28)
                 each step in the kinematic box of the previous one          (29)-(31)

Samples: the modelled state is predicted exactly (20) at t⁰ + δ_d + kΔt, k = 0..C.

What it does when (36) cannot hold: the equality is hard, and an infeasible problem raises
InfeasibleQpError (the pendulum experiments then hold the last command). With
``relax_when_infeasible`` — set on the robot: the humanoid's walking controller and the MPC
node of the node graph — the same update is solved again with (36) relaxed, A x + σ = b
with σ penalized by STABILITY_SLACK_WEIGHT ‖σ‖² and the ZMP and step constraints kept hard
(:meth:`IsMpc._relaxed`); the solution carries σ (``stability_slack``), so its plan no
longer guarantees a bounded CoM. Every summary counts such updates (``relaxed_updates``:
pendulum episodes, the humanoid's summary.json, a bag's summary from ``/diagnostics``), and
the MPC node reports them on ``/diagnostics``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from closedloop_walking.core.errors import require_finite
from closedloop_walking.core.footsteps import Foot, FootstepPlan, SoleContact
from closedloop_walking.core.lipm import delayed_zmp_lipm_transition
from closedloop_walking.core.qp import ActiveSetQp, DenseQp, InfeasibleQpError, QpProblem
from closedloop_walking.core.stability import (
    LinearTerm,
    StabilityCondition,
    stable_dcm_piecewise_constant,
)
from closedloop_walking.core.zmp_constraints import (
    kinematic_bounds,
    rectangle_axes,
    zmp_rectangle_half_size,
)
from closedloop_walking.core.zmp_dynamics import ZmpModel

_FREE = 1e20
_add_reduce = np.add.reduce  # ndarray.sum without its Python wrapper (the same reduction)
_FLOAT = np.dtype(float)
STABILITY_SLACK_WEIGHT = 1e8
"""Weight of ‖σ‖² [1/m²] when (36) is relaxed: 1 mm of slack outweighs any ZMP tracking cost."""


@dataclass(frozen=True)
class MpcState:
    """Pendulum state at t⁰ [s]: CoM [m], CoM velocity [m/s], ZMP [m] (measured in closed
    loop) and the ZMP command already sent, x_z^* [m], which drives [t⁰, t⁰ + δ_d] (21);
    ``contacts``: the soles measured on the ground (SoleContact; empty: not measured)."""

    t_s: float
    com_xy_m: np.ndarray
    com_velocity_xy_mps: np.ndarray
    zmp_xy_m: np.ndarray
    zmp_command_xy_m: np.ndarray
    contacts: tuple[SoleContact, ...] = ()


@dataclass(frozen=True)
class ExternalForce:
    """A disturbance of known duration δ_p [s] seen as κ x_z − Δx'_c by the pendulum, (39)."""

    kappa: float
    offset_xy_m: np.ndarray
    duration_s: float


@dataclass(frozen=True)
class MpcSolution:
    """One IS-MPC update. Arrays over samples are indexed k = 0..C at ``sample_times_s``
    = t⁰ + δ_d + kΔt; ``references_xy_m[k]`` is the reference held over [t^k, t^{k+1}]."""

    t_s: float
    zmp_reference_xy_m: np.ndarray
    inputs_xy_m: np.ndarray
    references_xy_m: np.ndarray
    sample_times_s: np.ndarray
    zmp_xy_m: np.ndarray
    com_xy_m: np.ndarray
    com_velocity_xy_mps: np.ndarray
    dcm_xy_m: np.ndarray
    zmp_centres_xy_m: np.ndarray
    zmp_yaw_rad: np.ndarray
    plan: FootstepPlan
    optimized_steps: tuple[int, ...]
    standing: bool
    next_state: np.ndarray  # modelled (x_c, ẋ_c, x_z) at t⁰ + Δt, rows; columns x, y
    problem: QpProblem = field(repr=False)
    stability_slack: np.ndarray | None = None
    """Set when the hard problem was infeasible and the update was solved with the stability
    condition (36) relaxed: the residual of its two rows (x, y) [m]; None otherwise."""


@dataclass
class _Cycle:
    """What one update derives from its state and plan before building the QP."""

    t0: float
    times: np.ndarray  # t⁰ + δ_d + kΔt, k = 0..C [s]
    plan: FootstepPlan
    decision: list[int]  # steps whose positions are variables (slots 0..)
    standing: bool
    w_dec: np.ndarray  # (C, M) rectangle-centre weights of the decision steps
    centre_fixed: np.ndarray  # (C, 2) rectangle centres from the fixed points [m]
    yaw: np.ndarray  # (C,) rectangle yaws [rad]
    half_size: np.ndarray  # (C, 2) rectangle half sizes [m]
    tail_centres: np.ndarray  # ZMP objective beyond the horizon [m]
    s_delay: np.ndarray  # (3, 2) state at t⁰ + δ_d, (21)-(22)
    free: np.ndarray  # (C, 3, 2) input-free prediction of (20)

    @property
    def zmp_bar0(self) -> np.ndarray:
        return self.s_delay[2]


class IsMpc:
    """The closed-loop IS-MPC. Constant blocks are built here, once.

    ``mpc`` is a :class:`~closedloop_walking.core.config.MpcConfig`; ``feet`` and ``steps``
    give the ZMP rectangle (dx, dy) and the kinematic box (dx_f, dy_f, l); ``max_steps`` is
    the number of step slots M (default: as many as fit in T_c at the shortest step).
    """

    def __init__(
        self,
        mpc,
        omega_per_s: float,
        zmp_model: ZmpModel,
        feet,
        steps,
        max_steps: int | None = None,
    ):
        self.cfg = mpc
        self.omega = omega_per_s
        self.model = zmp_model
        self.dt = mpc.dt_s
        self.delay = zmp_model.delay_s
        self.n = n = mpc.control_samples
        self.half_zmp = zmp_rectangle_half_size(feet.zmp_rect_x_m, feet.zmp_rect_y_m)
        self.step_box = (steps.box_x_m, steps.box_y_m, steps.lateral_offset_m)
        if max_steps is None:
            max_steps = math.ceil((mpc.control_horizon_s + self.delay) / steps.step_min_s) + 1
        self.m = m = max_steps
        self.n_var = 2 * n + 2 * m
        self._build_prediction()
        self._build_costs()
        self.stability = StabilityCondition(omega_per_s, zmp_model, self.dt, n)
        self._condition = self.stability.condition(mpc.tail)
        self._a_eq = np.zeros((2, self.n_var))  # (36)/(37) on each axis' inputs, read only
        self._a_eq[0, :n] = self._a_eq[1, n : 2 * n] = self._condition.inputs
        self._a_eq.flags.writeable = False
        self.n_tail = max(int(round(mpc.preview_horizon_s / self.dt)) - n, 0)
        self._tail_weights = self.stability.tail_weights(self.n_tail)
        self._build_offsets()
        self._qp = DenseQp(self.n_var, 2, 2 * n + 2 * m)
        self._standing: bool | None = None
        self.relax_when_infeasible = False  # see _relaxed

    # ------------------------------------------------------------------ constant blocks
    def _build_prediction(self) -> None:
        """Exact prediction of (20): s_k = Φ_k s_δ + Ψ_k x̄_z^0 + Γ_k U, k = 1..C."""
        n = self.n
        a, b = delayed_zmp_lipm_transition(self.omega, self.model.lambda_per_s, self.dt)
        self.a_delay, self.b_delay = delayed_zmp_lipm_transition(
            self.omega, self.model.lambda_per_s, self.delay
        )
        self.a_rest, self.b_rest = delayed_zmp_lipm_transition(
            self.omega, self.model.lambda_per_s, self.dt - self.delay
        )
        powers = [np.eye(3)]
        for _ in range(n):
            powers.append(a @ powers[-1])
        self.phi = np.array(powers[1:])  # (C, 3, 3)
        g = np.zeros((n, 3, n))  # state k+1 <- reference r_j, j <= k
        for k in range(n):
            for j in range(k + 1):
                g[k, :, j] = powers[k - j] @ b
        self.psi = g.sum(axis=2)  # x̄_z^0 enters every reference r_j (22)
        self.gamma = g @ np.tril(np.ones((n, n)))  # r_j = x̄_z^0 + Σ_{l<=j} u^l
        self.zmp_rows = self.gamma[:, 2, :]  # equals ZmpModel.sample_matrix (23)
        self.dcm_rows = self.gamma[:, 0, :] + self.gamma[:, 1, :] / self.omega  # (2)
        self.dcm_velocity_rows = self.omega * (self.dcm_rows - self.zmp_rows)  # (3)
        diff = np.eye(n) - np.eye(n, k=-1)
        self.zmp_velocity_rows = diff @ self.zmp_rows / self.dt

    def _build_costs(self) -> None:
        """The parts of (38) that do not depend on the state or the plan: the input block of
        the Hessian (walking, standing), laid out in both axes' diagonal blocks of an
        otherwise empty Hessian, and the rows' transposes scaled by their weights."""
        c, n = self.cfg, self.n
        lz, vz = self.zmp_rows, self.zmp_velocity_rows
        walk = 2.0 * (c.beta_zmp * lz.T @ lz + c.beta_zmp_velocity * vz.T @ vz)
        du, dv = self.dcm_rows, self.dcm_velocity_rows
        stand = walk + 2.0 * (c.beta_dcm * du.T @ du + c.beta_dcm_velocity * dv.T @ dv)
        self._h_template = {}
        for standing, h_uu in ((False, walk), (True, stand)):
            h = np.zeros((self.n_var, self.n_var))
            h[:n, :n] = h[n : 2 * n, n : 2 * n] = h_uu
            self._h_template[standing] = h
        # 2 β Mᵀ of each weighted row block M of (38), built as the gradient's products use
        # them (their last bits depend on the operands' memory order: these are Fortran-ordered)
        self._zmp_gain_t = 2.0 * c.beta_zmp * lz.T
        self._zmp_coupling_t = -2.0 * c.beta_zmp * lz.T
        self._zmp_velocity_gain_t = 2.0 * c.beta_zmp_velocity * self.zmp_velocity_rows.T
        self._dcm_gain_t = 2.0 * c.beta_dcm * self.dcm_rows.T
        self._dcm_velocity_gain_t = 2.0 * c.beta_dcm_velocity * self.dcm_velocity_rows.T
        self._footstep_hessian = 2.0 * c.beta_footstep * np.eye(self.m)

    def _build_offsets(self) -> None:
        """Sample times after t⁰ + δ_d [s], the free bounds, the smallest ZMP rectangle and
        the step boxes (29)-(31) per foot of the previous step, none of which change."""
        n, m, dt = self.n, self.m, self.dt
        self._sample_offsets = dt * np.arange(n + 1)
        self._tail_offsets = dt * np.arange(self.n_tail + 1)
        self._preview_offsets = dt * np.arange(n + self.n_tail)
        self._min_half_zmp = 0.25 * self.half_zmp
        self._free_lower = np.full(2 * n + 2 * m, -_FREE)
        self._free_upper = np.full(2 * n + 2 * m, _FREE)
        self._kinematic = {foot: kinematic_bounds(foot, *self.step_box) for foot in Foot}
        self._zmp_rows4 = self.zmp_rows[None, :, None, :]  # L as (1, k, 1, column)

    # ------------------------------------------------------------------ one update
    def solve(
        self, state: MpcState, plan: FootstepPlan, external_force: ExternalForce | None = None
    ) -> MpcSolution:
        """One IS-MPC update from ``state`` for ``plan`` (the reference footsteps P̂_f).

        Raises :class:`~closedloop_walking.core.errors.InvalidInputError` on a non-finite
        state and :class:`~closedloop_walking.core.qp.InfeasibleQpError` when no ZMP
        trajectory inside the constraints satisfies the stability condition.
        """
        t0, com, com_velocity, zmp0, command = _checked_state(state)
        points = plan.points_xy()
        if not math.isfinite(_add_reduce(points, axis=None)):  # a finite sum: finite entries
            require_finite("footstep positions", points)

        n, m = self.n, self.m
        times = t0 + self.delay + self._sample_offsets
        # one look-up of the ZMP track for the horizon and, beyond it, the anticipative tail
        track_times = np.concatenate([times[1:], times[-1] + self._tail_offsets])
        weights, yaw, growth = plan.zmp_rectangles(track_times)
        tail_centres = weights[n:] @ points
        weights, yaw = weights[:n], yaw[:n]
        standing = _is_standing(plan, t0)
        decision = self._decision_steps(plan, t0, times[-1])
        dec_cols = [2 + i for i in decision]
        decision_weights = weights[:, dec_cols]
        # The standing rectangle spans both soles, a non-linear function of their positions:
        # where a sole is still a decision variable keep the plain sliding rectangle (27).
        growth = np.where((_add_reduce(decision_weights, axis=1) > 0.0)[:, None], 0.0, growth[:n])
        half_size = np.maximum(self.half_zmp + growth, self._min_half_zmp)
        w_dec = np.zeros((n, m))
        w_dec[:, : len(decision)] = decision_weights
        w_fixed = weights.copy()
        w_fixed[:, dec_cols] = 0.0
        centre_fixed = w_fixed @ points  # (C, 2)

        # free response of (20): s_δ from (21)-(22), then the input-free prediction
        s0 = np.array([com, com_velocity, zmp0])  # (3, 2): rows c, ċ, z; columns x, y
        s_delay = self.a_delay @ s0 + self.b_delay[:, None] * command  # (21)-(22)
        free = np.einsum("kij,ja->kia", self.phi, s_delay) + self.psi[:, :, None] * s_delay[2]

        cy = _Cycle(
            t0, times, plan, decision, standing, w_dec, centre_fixed, yaw, half_size,
            tail_centres, s_delay, free,
        )  # fmt: skip
        h, g = self._cost(cy)
        c_in, lower, upper = self._inequalities(cy)
        a_eq, b_eq = self._stability(cy, com, com_velocity, zmp0, command, external_force)
        problem = QpProblem(h, g, a_eq, b_eq, c_in, lower, upper)
        if standing != self._standing:  # the DCM weights change the Hessian's scale
            self._qp.reset()
            self._standing = standing
        name = f"IS-MPC at t={t0:.3f} s"
        try:
            x = self._qp.solve(problem, name=name)
        except InfeasibleQpError:
            if not self.relax_when_infeasible:
                raise
            x, slack = self._relaxed(problem, name)
            return replace(self._solution(cy, x, problem), stability_slack=slack)
        return self._solution(cy, x, problem)

    def _relaxed(self, problem: QpProblem, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The update with (36) relaxed: A x + σ = b, σ (x, y) penalized by
        :data:`STABILITY_SLACK_WEIGHT` ‖σ‖², the ZMP constraints (26) kept hard; solved by
        the exact active-set method. When a foot lands early on a bump or a slope, the
        measured DCM can leave every state from which (36) can be met inside (26) for a Δt
        or two: holding the last reference then lets it escape further, while this update
        still brings the ZMP as far as the soles allow."""
        n_var, n_eq = len(problem.g), len(problem.b)
        h = np.zeros((n_var + n_eq, n_var + n_eq))
        h[:n_var, :n_var] = problem.H
        h[n_var:, n_var:] = 2.0 * STABILITY_SLACK_WEIGHT * np.eye(n_eq)
        relaxed = QpProblem(
            h, np.concatenate([problem.g, np.zeros(n_eq)]),
            np.hstack([problem.A, np.eye(n_eq)]), problem.b,
            np.hstack([problem.C, np.zeros((len(problem.l), n_eq))]), problem.l, problem.u,
        )  # fmt: skip
        x = ActiveSetQp().solve(relaxed, f"{name} (stability relaxed)")
        return x[:n_var], x[n_var:]

    def _decision_steps(self, plan: FootstepPlan, t0: float, t_end: float) -> list[int]:
        """Steps i >= 1 not yet on the ground that touch down (t_s^{i−1}) inside the horizon."""
        steps = plan.steps
        out = [i for i in range(1, len(steps)) if t0 < steps[i - 1].t_s_s < t_end]
        return out[: self.m]

    def _cost(self, cy: _Cycle):
        """Hessian and gradient of (38): the input blocks from the template, the coupling of
        the inputs with the decision steps and the steps' own block, per axis."""
        free, zmp_bar0, centre_fixed, w_dec = cy.free, cy.zmp_bar0, cy.centre_fixed, cy.w_dec
        plan, decision, times, standing = cy.plan, cy.decision, cy.times, cy.standing
        c, n, m = self.cfg, self.n, self.m
        h = self._h_template[standing].copy()
        g = np.empty(self.n_var)
        h_up = self._zmp_coupling_t @ w_dec
        h_pp = 2.0 * c.beta_zmp * w_dec.T @ w_dec + self._footstep_hessian
        h[:n, 2 * n : 2 * n + m] = h[n : 2 * n, 2 * n + m :] = h_up
        h[2 * n : 2 * n + m, :n] = h[2 * n + m :, n : 2 * n] = h_up.T
        h[2 * n : 2 * n + m, 2 * n : 2 * n + m] = h[2 * n + m :, 2 * n + m :] = h_pp
        reference = np.zeros((m, 2))
        if decision:
            steps = plan.steps
            reference[: len(decision)] = [(steps[i].pose.x_m, steps[i].pose.y_m) for i in decision]
        footstep_pull = 2.0 * c.beta_footstep * reference
        step_coupling_t = -2.0 * c.beta_zmp * w_dec.T
        zmp_free = free[:, 2, :]
        error = zmp_free - centre_fixed  # (C, 2): ZMP minus its objective, input-free part
        velocity_free = np.concatenate((zmp_bar0[None], zmp_free))
        velocity_free = (velocity_free[1:] - velocity_free[:-1]) / self.dt
        if standing:
            dcm_free = free[:, 0, :] + free[:, 1, :] / self.omega
            # P_u,obj and Ṗ_u,obj = ω (P_u,obj − P_z,obj), (3), from the reference steps
            dcm_objective, zmp_objective = self._dcm_objective(plan, times)
            dcm_velocity_objective = self.omega * (dcm_objective - zmp_objective)
            dcm_velocity_free = self.omega * (dcm_free - zmp_free)
        for axis in range(2):
            g_u = self._zmp_gain_t @ error[:, axis]
            g_u += self._zmp_velocity_gain_t @ velocity_free[:, axis]
            if standing:  # (the errors as contiguous vectors: a matrix-vector product's bits
                # depend on the vector's memory layout)
                dcm_error = dcm_free[:, axis] - dcm_objective[:, axis]
                rate_error = dcm_velocity_free[:, axis] - dcm_velocity_objective[:, axis]
                g_u += self._dcm_gain_t @ dcm_error
                g_u += self._dcm_velocity_gain_t @ rate_error
            g[axis * n : (axis + 1) * n] = g_u
            p = 2 * n + axis * m
            g[p : p + m] = step_coupling_t @ error[:, axis] - footstep_pull[:, axis]
        return h, g

    def _dcm_objective(self, plan: FootstepPlan, times: np.ndarray) -> tuple[np.ndarray, ...]:
        """P_u,obj, the stable DCM (4) of the reference ZMP objective over the preview
        horizon, and that objective P_z,obj over the control horizon."""
        preview = times[1] + self._preview_offsets
        w, _, _ = plan.zmp_rectangles(preview)
        centres = w @ plan.points_xy()
        dcm = np.empty((len(centres) + 1, 2))
        for a in range(2):
            dcm[:, a] = stable_dcm_piecewise_constant(centres[:, a], self.dt, self.omega)
        return dcm[: self.n], centres[: self.n]

    def _inequalities(self, cy: _Cycle):
        """ZMP rectangles (24)-(28) and step boxes (29)-(31) as ``l <= C x <= u``.

        ZMP row (a, k) is axis a of R(ψ_k)ᵀ applied to the ZMP at sample k minus its centre:
        the entries R(ψ_k)ᵀ[a, b] L[k, :] on the inputs of axis b, −R(ψ_k)ᵀ[a, b] W_dec[k, :]
        on the decision steps' coordinate b."""
        zmp_free, centre_fixed, w_dec = cy.free[:, 2, :], cy.centre_fixed, cy.w_dec
        yaw, half_size, plan, decision = cy.yaw, cy.half_size, cy.plan, cy.decision
        n, m = self.n, self.m
        axes = rectangle_axes(yaw)  # (C, 2, 2)
        rows = np.zeros((2 * n + 2 * m, self.n_var))
        lower = self._free_lower.copy()
        upper = self._free_upper.copy()
        offset = np.einsum("kaj,kj->ka", axes, zmp_free - centre_fixed)  # (C, 2)
        by_row = axes.transpose(1, 0, 2)[:, :, :, None]  # (a, k, b, 1)
        # the blocks as (a, k, b, column) views of the rows
        np.multiply(by_row, self._zmp_rows4, out=rows[: 2 * n, : 2 * n].reshape(2, n, 2, n))
        steps_block = rows[: 2 * n, 2 * n :].reshape(2, n, 2, m)
        np.multiply(-by_row, w_dec[None, :, None, :], out=steps_block)
        np.subtract(-half_size, offset, out=lower[: 2 * n].reshape(2, n).T)
        np.subtract(half_size, offset, out=upper[: 2 * n].reshape(2, n).T)
        if decision:
            self._step_boxes(plan, decision, rows, lower, upper)
        return rows, lower, upper

    def _step_boxes(self, plan: FootstepPlan, decision: list[int], rows, lower, upper) -> None:
        """(29)-(31) into the step rows of ``rows``, ``lower``, ``upper``: row (slot, a) is
        axis a of R(ψ^{i−1})ᵀ (p^i − p^{i−1}) for the decision step i of that slot, p^{i−1}
        the previous slot's variables when it is one, else the plan's (a shift of the
        bounds)."""
        n, m, k = self.n, self.m, len(decision)
        previous = [plan.steps[i - 1] for i in decision]
        axes = rectangle_axes(np.array([step.pose.yaw_rad for step in previous]))  # (k, 2, 2)
        slots = np.arange(k)
        block = rows[2 * n : 2 * n + 2 * k].reshape(k, 2, self.n_var)  # (slot, axis, column)
        block[slots, :, 2 * n + slots] = axes[:, :, 0]
        block[slots, :, 2 * n + m + slots] = axes[:, :, 1]
        shift = np.zeros((k, 2))
        for slot, i in enumerate(decision):
            if slot and decision[slot - 1] == i - 1:  # p^{i−1} is the previous slot's
                block[slot, :, 2 * n + slot - 1] = -axes[slot, :, 0]
                block[slot, :, 2 * n + m + slot - 1] = -axes[slot, :, 1]
            else:  # p^{i−1} fixed by the plan
                xy = previous[slot].xy
                shift[slot] = axes[slot, 0] @ xy, axes[slot, 1] @ xy
        bounds = np.array([self._kinematic[step.foot] for step in previous])  # (k, lo/hi, 2)
        lower[2 * n : 2 * n + 2 * k] = (bounds[:, 0] + shift).ravel()
        upper[2 * n : 2 * n + 2 * k] = (bounds[:, 1] + shift).ravel()

    def _stability(self, cy: _Cycle, com, com_velocity, zmp0, command, external_force):
        """(36)/(37), or (40) under a known external force; x̃_φ from the plan's ZMP
        objective beyond the horizon for the anticipative tail."""
        n = self.n
        dcm0 = com + com_velocity / self.omega
        tail = np.zeros(2)
        if self.cfg.tail == "anticipative" and self.n_tail:
            centres = cy.tail_centres
            tail = self._tail_weights @ (centres[1:] - centres[:-1])
        if external_force is None:  # the same term on both axes: its rows are constant
            term = self._condition
            b_eq = dcm0 - term.zmp0 * zmp0 - term.command * command - term.constant - tail
            return self._a_eq, b_eq
        a_eq = np.zeros((2, self.n_var))
        b_eq = np.zeros(2)
        for axis in range(2):
            term: LinearTerm = self.stability.under_external_force(
                external_force.kappa,
                float(external_force.offset_xy_m[axis]),
                external_force.duration_s,
            )
            a_eq[axis, axis * n : (axis + 1) * n] = term.inputs
            b_eq[axis] = (
                dcm0[axis]
                - term.zmp0 * zmp0[axis]
                - term.command * command[axis]
                - term.constant
                - tail[axis]
            )
        return a_eq, b_eq

    def next_state(self, state_after_delay: np.ndarray, reference_xy_m: np.ndarray) -> np.ndarray:
        """The modelled (x_c, ẋ_c, x_z) at t⁰ + Δt, rows (3, 2): (20) from the state at
        t⁰ + δ_d under the update's first reference x_z,r^0 [m], held over Δt − δ_d."""
        return self.a_rest @ state_after_delay + np.outer(self.b_rest, reference_xy_m)

    def _solution(self, cy: _Cycle, x: np.ndarray, problem: QpProblem) -> MpcSolution:
        free, s_delay, zmp_bar0, times = cy.free, cy.s_delay, cy.zmp_bar0, cy.times
        plan, decision = cy.plan, cy.decision
        n, m = self.n, self.m
        inputs = x[: 2 * n].reshape(2, n).T.copy()  # (C, 2)
        steps_xy = x[2 * n :].reshape(2, m).T.copy()
        states = np.empty((n + 1, 3, 2))  # s_δ, then (C, 3, 2) of (20)
        states[0] = s_delay
        np.add(free, np.einsum("kil,la->kia", self.gamma, inputs), out=states[1:])
        references = zmp_bar0 + np.add.accumulate(inputs, axis=0)  # (22)
        optimized = plan  # the decision steps are consecutive: one copy of the plan
        if decision:
            optimized = plan.with_step_positions(decision[0], steps_xy[: len(decision)])
        return MpcSolution(
            t_s=cy.t0,
            zmp_reference_xy_m=references[0].copy(),
            inputs_xy_m=inputs,
            references_xy_m=references,
            sample_times_s=times,
            zmp_xy_m=states[:, 2, :],
            com_xy_m=states[:, 0, :],
            com_velocity_xy_mps=states[:, 1, :],
            dcm_xy_m=states[:, 0, :] + states[:, 1, :] / self.omega,
            zmp_centres_xy_m=cy.centre_fixed + cy.w_dec @ steps_xy,
            zmp_yaw_rad=cy.yaw,
            plan=optimized,
            optimized_steps=tuple(decision),
            standing=cy.standing,
            next_state=self.next_state(s_delay, references[0]),
            problem=problem,
        )


def _checked_state(state: MpcState) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t⁰ [s], the CoM, CoM velocity, ZMP and ZMP command of ``state`` as float arrays, or
    :class:`~closedloop_walking.core.errors.InvalidInputError` naming the first that is not
    finite or not of shape (2,)."""
    t0 = state.t_s
    vectors = (state.com_xy_m, state.com_velocity_xy_mps, state.zmp_xy_m, state.zmp_command_xy_m)
    given = isinstance(t0, float)
    for v in vectors:
        given = given and type(v) is np.ndarray and v.dtype is _FLOAT and v.shape == (2,)
    if given and math.isfinite(t0 + _add_reduce(np.concatenate(vectors))):  # finite entries
        return float(t0), *vectors
    return (
        float(require_finite("MPC state time", t0, ())),
        require_finite("CoM position", state.com_xy_m, (2,)),
        require_finite("CoM velocity", state.com_velocity_xy_mps, (2,)),
        require_finite("measured ZMP", state.zmp_xy_m, (2,)),
        require_finite("ZMP command", state.zmp_command_xy_m, (2,)),
    )


def _is_standing(plan: FootstepPlan, t_s: float) -> bool:
    """Standing phase (Sec. III-B): an empty plan, before a plan from stance starts, or after
    a plan has ended standing. The DCM weights of (38) are non-zero only then (Sec. VII)."""
    if plan.is_standing_plan or t_s >= plan.end_s:
        return True
    return plan.starts_from_stance and t_s < plan.start_s
