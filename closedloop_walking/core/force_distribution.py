"""Double-support force distribution, Sec. V-A (53)-(59).

The IS-MPC plans one ZMP; the feet need one vertical force and one CoP each. Each foot's CoP
c follows its reference c_r through the first-order delayed model (53) (rate λ_c, delay δ_d:
the per-foot twin of (19)), and each vertical force f its reference f_r through the same
model with rate λ_f (55). Every Δt, over the rest of the current double support:

1. (57) splits the weight m g between the soles by where the MPC's modelled ZMP p_z^i lies
   on the segment between them, at the samples t^i = t⁰ + iΔt;
2. the force references are the ones that make the modelled forces reach those values:
   (58), written for forces, solved for its newest reference (:func:`force_references`);
3. the QP (59) places the modelled CoPs inside their soles so that their force-weighted
   mean (56) is p_z^i, with the smallest offsets from the sole origins (ankle moments);
   the CoP references follow from (58) (:func:`references_from_samples`).

Samples (δ_d < Δt). References r^i are held over [t^i, t^{i+1}) for i = 0..K−1, with
K = ⌊(t_ds^0 − t⁰)/Δt⌋ + 1 (the paper's i ∈ [0, ⌊(t_ds^0 − t⁰)/Δt⌋]), capped at the QP size
(the longest double support; standing has t_ds^0 = ∞). Because of δ_d, r^i acts on
[t^i + δ_d, t^{i+1} + δ_d), so the modelled values x^1..x^K at t^1..t^K determine r^0..r^{K−1}
one to one (the matrix of (58) is lower triangular with β > 0 on its diagonal). The QP
therefore takes the modelled CoPs as variables — the same minimiser as (59) over the
references — and its box constraints are the soles themselves. Samples after the lift-off
t_ds^0 are single support: all the weight on the staying foot (force balance, the first-order
model does not describe a foot leaving the ground).

Single support (Sec. V-A): the support foot carries m g and its CoP reference is the MPC's
ZMP reference, which may lie outside the sole.

State (:class:`ContactModelState`): per foot the current CoP c^0 and the reference being
applied c^* (in the sole frame, so that it survives the swing), the current force f^0 and
its reference f^*. On the pendulum plant these are the modelled values carried by
``solution.next_state``; on a robot c^0 and f^0 are the measured ones (closed loop, like
x_z^0 in (21)).

Where this departs from the printed equations:

- (58) prints λ; it is λ_c for the CoPs (λ_f for the forces). Otherwise the printed recursion
  is the exact integration of (53) over Δt with the delay (both of its cases).
- (59) is printed with plain norms, the sums inside them and a difference of the two feet's
  offsets in the second term. We minimise Σ_i of squared norms, and the second term per foot,
  ‖R_L(c_L^i − p_L)‖² + ‖R_R(c_R^i − p_R)‖²: the stated intent (small ankle moments). The
  difference would only make both offsets equal, wherever they are.
- The soles bound the modelled CoPs at the samples, as printed; references, like the ZMP
  reference in single support, may leave the sole.
- The reference forces are (58) solved for them, clipped to [0, m g] (the printed text only
  says they are "set by (55)"); p_L, p_R ("ankles") are the sole origins.
- Lift-off: samples after t_ds^0, and single support, use the force balance (m g on the
  support foot, 0 on the other) instead of (55).

Positions [m] in the world frame unless named ``_in_sole``; forces [N]; moments [N m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from closedloop_walking.core.config import GRAVITY_MPS2
from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.footsteps import Foot, FootstepPlan, SolePose
from closedloop_walking.core.force_distribution_models import (
    ContactModelState,
    FootModelState,
    delayed_first_order_coefficients,
    delayed_first_order_samples,
    force_references,
    references_from_samples,
    vertical_forces,
)
from closedloop_walking.core.qp import DenseQp, QpProblem
from closedloop_walking.core.zmp_dynamics import ZmpModel, zmp_trajectory

_TIME_EPS_S = 1e-9
_MOMENT_SIGN = np.array([1.0, -1.0])


# ---------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class ContactPhase:
    """Soles at t⁰ (world) and the phase.

    ``support`` is the single-support foot (None in double support; the other sole is then
    only the frame of its zero wrench). In double support, ``double_support_end_s`` is
    t_ds^0 [s] (∞ while standing) and ``staying_foot`` the foot that carries the robot after
    it.
    """

    left_sole: SolePose
    right_sole: SolePose
    support: Foot | None = None
    double_support_end_s: float = math.inf
    staying_foot: Foot | None = None

    def sole(self, foot: Foot) -> SolePose:
        return self.left_sole if foot is Foot.LEFT else self.right_sole

    @staticmethod
    def from_plan(plan: FootstepPlan, t_s: float) -> ContactPhase:
        """The phase of ``plan`` at ``t_s`` (:meth:`FootstepPlan.contacts_at`)."""
        contacts = plan.contacts_at(t_s + _TIME_EPS_S)  # a touchdown at t⁰ counts
        if len(contacts) == 1:
            support = contacts[0]
            swing = _previous_sole(plan, support.point - 2, support.foot.other)
            soles = {support.foot: support.pose, support.foot.other: swing}
            return ContactPhase(soles[Foot.LEFT], soles[Foot.RIGHT], support=support.foot)
        soles = {c.foot: c.pose for c in contacts}
        end_s, staying = math.inf, None
        incoming = max(c.point for c in contacts) - 2  # index of the later contact's step
        if plan.steps and incoming < 0:  # the stance, before the first double support ends
            end_s, staying = plan.steps[0].t_ds_s, plan.steps[0].foot
        elif plan.steps and not (plan.ends_standing and incoming == len(plan.steps) - 1):
            end_s, staying = plan.steps[incoming].t_ds_s, plan.steps[incoming].foot
        return ContactPhase(soles[Foot.LEFT], soles[Foot.RIGHT], None, end_s, staying)


def _previous_sole(plan: FootstepPlan, step: int, foot: Foot) -> SolePose:
    """Where ``foot`` left the ground before single support on step ``step``."""
    if step >= 1:
        return plan.steps[step - 1].pose
    if not plan.starts_from_stance and len(plan.steps) > 1:
        return plan.steps[1].pose
    return plan.stance.sole(foot)


@dataclass(frozen=True)
class ForceDistributionInput:
    """One update at t⁰ = ``t_s`` [s].

    ``zmp_xy_m`` (>= K+1, 2): the MPC's modelled ZMP p_z(t^i) at t^i = t⁰ + iΔt, i = 0, 1, …
    (:func:`planned_zmp_samples`; :attr:`ForceDistribution.zmp_samples` rows always
    suffice). ``zmp_reference_xy_m`` (2,): the MPC's ZMP reference over [t⁰, t⁰ + Δt] (used
    in single support). ``mass_kg``: m [kg] (possibly estimated, Sec. V-B).
    """

    t_s: float
    phase: ContactPhase
    zmp_xy_m: np.ndarray
    zmp_reference_xy_m: np.ndarray
    state: ContactModelState
    mass_kg: float


# ---------------------------------------------------------------------------- outputs
@dataclass(frozen=True)
class FootForcePlan:
    """One foot over the horizon. References (K rows) are held over [t^i, t^{i+1});
    modelled values (K+1 rows) are at t^0..t^K (row 0 is the state at t⁰). ``sole`` is the
    foot's sole pose in the world; the world-frame CoPs and the moments are derived from it
    on first access.
    """

    foot: Foot
    sole: SolePose
    force_reference_n: np.ndarray
    cop_reference_in_sole_xy_m: np.ndarray
    force_target_n: np.ndarray  # (K+1,) desired by (57) (row 0: the state)
    force_n: np.ndarray
    cop_in_sole_xy_m: np.ndarray

    @cached_property
    def moment_reference_in_sole_nm(self) -> np.ndarray:
        """(K, 2): (τ_x, τ_y) = (y f_r, −x f_r) [N m] about the sole origin in the sole
        frame, for the CoP reference (x, y) in the sole frame; with ``force_reference_n``
        the reference wrench of the admittance control (13)."""
        cop = self.cop_reference_in_sole_xy_m
        return cop[:, ::-1] * (self.force_reference_n[:, None] * _MOMENT_SIGN)

    @cached_property
    def cop_reference_xy_m(self) -> np.ndarray:
        return _sole_to_world(self.sole, self.cop_reference_in_sole_xy_m)

    @cached_property
    def cop_xy_m(self) -> np.ndarray:
        return _sole_to_world(self.sole, self.cop_in_sole_xy_m)


def _sole_to_world(sole: SolePose, points_in_sole_xy_m: np.ndarray) -> np.ndarray:
    c, s = math.cos(sole.yaw_rad), math.sin(sole.yaw_rad)
    return sole.xy + points_in_sole_xy_m @ np.array([[c, s], [-s, c]])


@dataclass(frozen=True)
class ForceDistributionSolution:
    """One update; ``zmp_target_xy_m`` (K+1, 2) is the MPC's ZMP at ``sample_times_s``,
    ``net_zmp_xy_m`` its modelled realisation."""

    t_s: float
    double_support: bool
    reference_times_s: np.ndarray
    sample_times_s: np.ndarray
    left: FootForcePlan
    right: FootForcePlan
    zmp_target_xy_m: np.ndarray
    next_state: ContactModelState
    problem: QpProblem | None = field(default=None, repr=False)

    def foot(self, foot: Foot) -> FootForcePlan:
        return self.left if foot is Foot.LEFT else self.right

    @cached_property
    def net_zmp_xy_m(self) -> np.ndarray:
        """(56): the force-weighted mean of the two modelled CoPs (K+1, 2) [m]."""
        left, right = self.left, self.right
        total = left.force_n + right.force_n
        weighted = left.force_n[:, None] * left.cop_xy_m + right.force_n[:, None] * right.cop_xy_m
        return weighted / np.where(total > 0.0, total, 1.0)[:, None]


def planned_zmp_samples(
    zmp0_xy_m: np.ndarray,
    zmp_command_xy_m: np.ndarray,
    inputs_xy_m: np.ndarray,
    zmp_model: ZmpModel,
    dt_s: float,
    n_samples: int,
) -> np.ndarray:
    """The IS-MPC's modelled ZMP (21)/(23) at t⁰ + iΔt, i = 0..n−1, (n, 2) [m], from the
    MPC state's ZMP and command and the solution's inputs u^k (C, 2)."""
    t = dt_s * np.arange(n_samples)
    columns = [
        zmp_trajectory(t, zmp0_xy_m[a], zmp_command_xy_m[a], inputs_xy_m[:, a], dt_s,
                       zmp_model.lambda_per_s, zmp_model.delay_s)
        for a in range(2)
    ]  # fmt: skip
    return np.stack(columns, axis=1)


# ---------------------------------------------------------------------------- the QP
class ForceDistribution:
    """Sec. V-A for a robot (:class:`~closedloop_walking.core.config.RobotConfig`).

    QP (59), built once for n = ⌊Δt_ds,M / Δt⌋ + 1 samples (the longest double support):

        Variables    x = (d_L^j, d_R^j), j = 1..n: modelled CoPs at t^j in their sole
                     frames [m], 4 per sample (c^j = p + R d^j)
        Objective    Σ_j w_z ‖φ_L^j (p_L + R_L d_L^j) + φ_R^j (p_R + R_R d_R^j) − p_z^j‖²
                       + w_d (‖d_L^j‖² + ‖d_R^j‖²),   φ = f / (f_L + f_R) modelled (56)
                     (‖R (c − p)‖ = ‖d‖: the ankle-moment term of (59), squared per foot)
        Constraints  −half sole <= d^j <= half sole, each foot (the contact polygons)

    Samples j > K (beyond the current double support) have φ = 0: w_d pins them at 0.
    ``zmp_weight`` w_z and ``moment_weight`` w_d (w_d ≪ w_z) are dimensionless.
    """

    def __init__(self, robot, zmp_weight: float = 1.0, moment_weight: float = 1e-3):
        fd = robot.force_distribution
        self.dt = robot.mpc.dt_s
        self.delay = robot.zmp_model.delay_s
        self.cop_lambda = fd.cop_lambda_per_s
        self.force_lambda = fd.force_lambda_per_s
        self.force_coefficients = delayed_first_order_coefficients(
            self.force_lambda, self.dt, self.delay
        )
        self.n = n = int(math.floor(robot.steps.double_support_max_s / self.dt + 1e-9)) + 1
        self.zmp_samples = n + 1
        self.w_z, self.w_d = zmp_weight, moment_weight
        self.half_sole_m = 0.5 * np.array([robot.feet.sole_length_m, robot.feet.sole_width_m])
        self._build_recursion()
        self._build_qp_blocks()
        self._qp = DenseQp(4 * n, 0, 4 * n)

    # ------------------------------------------------------------------ constant blocks
    def _build_recursion(self) -> None:
        """(58) as x^{1..n} = M r^{0..n−1} + m_0 x^0 + m_* x^*: CoPs (λ_c, and M^{−1}) and
        forces (λ_f)."""
        model = (self.cop_lambda, self.dt, self.delay)
        n = self.n
        self.cop_matrix = delayed_first_order_samples(0.0, 0.0, np.eye(n), *model)[1:]
        self.cop_free0 = delayed_first_order_samples(1.0, 0.0, np.zeros(n), *model)[1:]
        self.cop_free_applied = delayed_first_order_samples(0.0, 1.0, np.zeros(n), *model)[1:]
        self.cop_inverse = np.linalg.inv(self.cop_matrix)
        model = (self.force_lambda, self.dt, self.delay)
        self.force_matrix = delayed_first_order_samples(0.0, 0.0, np.eye(n), *model)[1:]
        self.force_free0 = delayed_first_order_samples(1.0, 0.0, np.zeros(n), *model)[1:]
        self.force_free_applied = delayed_first_order_samples(0.0, 1.0, np.zeros(n), *model)[1:]

    def _build_qp_blocks(self) -> None:
        n = self.n
        self._sample_index = np.arange(n + 1)
        rows = 4 * np.arange(n)[:, None, None] + np.arange(4)[None, :, None]
        self._block_flat = (rows * 4 * n + rows.transpose(0, 2, 1)).reshape(n, 16)
        self._block_basis = np.zeros((3, 4, 4))  # J^T J = φ_L² E_L + φ_R² E_R + φ_L φ_R E_LR
        self._block_basis[0, :2, :2] = self._block_basis[1, 2:, 2:] = np.eye(2)
        self._h_moment = 2.0 * self.w_d * np.eye(4 * n)  # w_d ‖d‖², both feet
        self._c = np.eye(4 * n)  # the variables themselves are bounded
        bound = np.tile(self.half_sole_m, 2 * n)
        self._lower, self._upper = -bound, bound
        self._a_eq, self._b_eq = np.zeros((0, 4 * n)), np.zeros(0)

    # ------------------------------------------------------------------ one update
    def solve(self, inputs: ForceDistributionInput) -> ForceDistributionSolution:
        """Force and CoP references from t⁰ to the end of the double support (or the next
        Δt in single support). Raises :class:`InvalidInputError` on bad input and
        :class:`~closedloop_walking.core.qp.InfeasibleQpError` if the QP fails."""
        _validate(inputs)
        if inputs.phase.support is not None:
            return self._single_support(inputs)
        return self._double_support(inputs)

    def horizon(self, t_s: float, double_support_end_s: float) -> int:
        """K: references from t⁰ to the one held across t_ds^0, capped at the QP size."""
        if not math.isfinite(double_support_end_s):
            return self.n
        remaining = math.floor((double_support_end_s - t_s) / self.dt + _TIME_EPS_S)
        return min(max(remaining + 1, 1), self.n)

    def _double_support(self, inputs: ForceDistributionInput) -> ForceDistributionSolution:
        phase, state, t0 = inputs.phase, inputs.state, float(inputs.t_s)
        k = self.horizon(t0, phase.double_support_end_s)
        if len(inputs.zmp_xy_m) < k + 1:
            raise InvalidInputError(f"need {k + 1} MPC ZMP samples, got {len(inputs.zmp_xy_m)}")
        weight = inputs.mass_kg * GRAVITY_MPS2
        times = t0 + self.dt * self._sample_index[: k + 1]
        zmp = np.asarray(inputs.zmp_xy_m[: k + 1], dtype=float)
        origins, rotations = _sole_frames(phase)
        lifted = times > phase.double_support_end_s + _TIME_EPS_S
        targets, force_refs, forces = self._forces(zmp, origins, lifted, inputs, weight)
        samples, problem = self._cops(zmp[1:], origins, rotations, forces[:, 1:], k)
        c0 = np.concatenate([state.left.cop_in_sole_xy_m, state.right.cop_in_sole_xy_m])
        c_applied = np.concatenate(
            [state.left.cop_reference_in_sole_xy_m, state.right.cop_reference_in_sole_xy_m]
        )
        refs = references_from_samples(
            samples, c0, c_applied, self.cop_inverse, self.cop_free0, self.cop_free_applied
        )[:k]  # (K, 4): c_L,r, c_R,r in their sole frames
        modelled = np.empty((k + 1, 4))
        modelled[0], modelled[1:] = c0, samples[:k]
        feet, next_feet = [], []
        for i, foot in enumerate(Foot):
            cols = slice(2 * i, 2 * i + 2)
            sole = phase.sole(foot)
            feet.append(FootForcePlan(foot, sole, force_refs[i], refs[:, cols], targets[i],
                                      forces[i], modelled[:, cols]))  # fmt: skip
            next_feet.append(
                FootModelState(modelled[1, cols].copy(), refs[0, cols].copy(),
                               float(forces[i, 1]), float(force_refs[i, 0]))
            )  # fmt: skip
        return _solution(inputs, True, times, zmp, feet, next_feet, problem)

    def _forces(self, zmp, origins, lifted, inputs, weight):
        """(57) targets, (55)/(58) references and modelled forces; rows (left, right)."""
        k = len(zmp) - 1
        left, right = inputs.state.left, inputs.state.right
        targets = np.empty((2, k + 1))
        targets[:, 0] = left.force_n, right.force_n
        targets[0, 1:] = vertical_forces(zmp[1:], origins[0], origins[1], weight)[0]
        lifting = lifted.any()
        if lifting:  # after t_ds^0 the staying foot carries everything
            targets[0, lifted] = weight if inputs.phase.staying_foot is Foot.LEFT else 0.0
        targets[1, 1:] = weight - targets[0, 1:]
        refs = np.empty((2, k))
        forces = np.empty((2, k + 1))
        refs[0], forces[0] = force_references(
            targets[0, 1:], left.force_n, left.force_reference_n, self.force_coefficients,
            0.0, weight,
        )  # fmt: skip
        refs[1] = weight - refs[0]  # f_L,r + f_R,r = m g
        forces[1, 0] = right.force_n  # (58) in matrix form
        forces[1, 1:] = (
            self.force_matrix[:k, :k] @ refs[1]
            + self.force_free0[:k] * right.force_n
            + self.force_free_applied[:k] * right.force_reference_n
        )
        if lifting:
            forces[:, lifted] = targets[:, lifted]
        return targets, refs, forces

    def _cops(self, zmp, origins, rotations, forces, k):
        """QP (59): modelled CoPs (d_L, d_R) at t^1..t^n in the sole frames, (n, 4)."""
        n = self.n
        total = forces[0] + forces[1]
        if total.min() <= 0.0:  # no force at all (a bad measurement): split evenly
            forces, total = np.where(total > 0.0, forces, 1.0), np.where(total > 0.0, total, 2.0)
        share = np.zeros((n, 2))  # φ_L, φ_R of (56); 0 beyond the horizon
        share[:k] = (forces / total).T
        relative = rotations[0].T @ rotations[1]  # R_L^T R_R
        basis = self._block_basis.copy()  # J^T J of J = [φ_L R_L, φ_R R_R], per sample
        basis[2, 2:, :2], basis[2, :2, 2:] = relative.T, relative
        coefficients = np.empty((n, 3))  # φ_L², φ_R², φ_L φ_R
        coefficients[:, :2] = share * share
        coefficients[:, 2] = share[:, 0] * share[:, 1]
        h = self._h_moment.copy()
        h.reshape(-1)[self._block_flat] += (2.0 * self.w_z) * (coefficients @ basis.reshape(3, 16))
        residual = np.zeros((n, 2))  # b = p_z − φ_L p_L − φ_R p_R
        residual[:k] = zmp[:k] - share[:k] @ origins
        g = (residual @ rotations.transpose(1, 0, 2).reshape(2, 4)) * np.repeat(share, 2, axis=1)
        g *= -2.0 * self.w_z  # −2 w_z J^T b
        problem = QpProblem(h, g.ravel(), self._a_eq, self._b_eq, self._c, self._lower, self._upper)
        x = self._qp.solve(problem, name="force distribution (59)")
        return x.reshape(n, 4), problem

    def _single_support(self, inputs: ForceDistributionInput) -> ForceDistributionSolution:
        """All the weight on the support foot, its CoP reference the MPC's ZMP reference."""
        weight = inputs.mass_kg * GRAVITY_MPS2
        times = float(inputs.t_s) + self.dt * np.arange(2)
        origins, rotations = _sole_frames(inputs.phase)
        feet, next_feet = [], []
        for index, foot in enumerate(Foot):
            s = inputs.state.foot(foot)
            c0 = np.asarray(s.cop_in_sole_xy_m, dtype=float)
            if foot is inputs.phase.support:
                zmp_reference = np.asarray(inputs.zmp_reference_xy_m, dtype=float)
                ref = ((zmp_reference - origins[index]) @ rotations[index])[None]
                modelled = delayed_first_order_samples(
                    c0, np.asarray(s.cop_reference_in_sole_xy_m, dtype=float), ref,
                    self.cop_lambda, self.dt, self.delay,
                )  # fmt: skip
                force = weight
                next_feet.append(FootModelState(modelled[1], ref[0], weight, weight))
            else:  # in the air: no force, the model restarts from the sole origin
                ref, modelled, force = np.zeros((1, 2)), np.vstack([c0, np.zeros(2)]), 0.0
                next_feet.append(FootModelState.loaded(0.0))
            forces = np.array([s.force_n, force])
            sole = inputs.phase.sole(foot)
            feet.append(FootForcePlan(foot, sole, forces[1:], ref, forces, forces, modelled))
        zmp = np.asarray(inputs.zmp_xy_m[:2], dtype=float)
        return _solution(inputs, False, times, zmp, feet, next_feet, None)


def _validate(inputs: ForceDistributionInput) -> None:
    """Every number finite (one vectorised check, then the named one), shapes, mass > 0."""
    phase, state = inputs.phase, inputs.state
    scalars = [inputs.t_s, inputs.mass_kg]
    for sole in (phase.left_sole, phase.right_sole):
        scalars += (sole.x_m, sole.y_m, sole.yaw_rad)
    arrays = [np.asarray(inputs.zmp_xy_m, dtype=float), np.asarray(inputs.zmp_reference_xy_m)]
    for s in (state.left, state.right):
        scalars += (s.force_n, s.force_reference_n)
        arrays += (np.asarray(s.cop_in_sole_xy_m), np.asarray(s.cop_reference_in_sole_xy_m))
    try:
        values = np.concatenate([np.array(scalars, dtype=float)] + [a.ravel() for a in arrays])
    except (TypeError, ValueError) as error:
        raise InvalidInputError(f"force distribution input is not numeric: {error}") from None
    if not np.isfinite(values).all():
        _name_non_finite(inputs)
    if arrays[0].ndim != 2 or arrays[0].shape[1] != 2 or len(arrays[0]) < 2:
        raise InvalidInputError(f"MPC ZMP samples must be (>= 2, 2), got {arrays[0].shape}")
    if any(a.shape != (2,) for a in arrays[1:]):
        raise InvalidInputError("ZMP reference and CoP states must be 2-vectors")
    if not inputs.mass_kg > 0.0:
        raise InvalidInputError(f"mass must be > 0 kg (got {inputs.mass_kg})")
    if phase.support is None and math.isnan(phase.double_support_end_s):
        raise InvalidInputError("double support end time is NaN")
    ends = phase.support is None and math.isfinite(phase.double_support_end_s)
    if ends and phase.staying_foot is None:
        raise InvalidInputError("a double support that ends needs its staying foot")


def _name_non_finite(inputs: ForceDistributionInput) -> None:
    """Raise :class:`InvalidInputError` naming the first non-finite input."""
    require_finite("force distribution time", inputs.t_s)
    require_finite("mass", inputs.mass_kg)
    for name, sole in (("left", inputs.phase.left_sole), ("right", inputs.phase.right_sole)):
        require_finite(f"{name} sole pose", (sole.x_m, sole.y_m, sole.yaw_rad))
    require_finite("MPC ZMP samples", inputs.zmp_xy_m)
    require_finite("MPC ZMP reference", inputs.zmp_reference_xy_m)
    for foot in Foot:
        s = inputs.state.foot(foot)
        require_finite(f"{foot.value} CoP state", s.cop_in_sole_xy_m)
        require_finite(f"{foot.value} CoP reference state", s.cop_reference_in_sole_xy_m)
        require_finite(f"{foot.value} force state", (s.force_n, s.force_reference_n))


def _sole_frames(phase: ContactPhase) -> tuple[np.ndarray, np.ndarray]:
    """Sole origins p_L, p_R (2, 2) [m] and rotations sole -> world R_L, R_R (2, 2, 2)."""
    soles = (phase.left_sole, phase.right_sole)
    origins = np.array([[s.x_m, s.y_m] for s in soles])
    cos_sin = [(math.cos(s.yaw_rad), math.sin(s.yaw_rad)) for s in soles]
    rotations = np.array([[[c, -s], [s, c]] for c, s in cos_sin])
    return origins, rotations


def _solution(inputs, double_support, times, zmp, feet, next_feet, problem):
    return ForceDistributionSolution(
        t_s=float(inputs.t_s),
        double_support=double_support,
        reference_times_s=times[:-1],
        sample_times_s=times,
        left=feet[0],
        right=feet[1],
        zmp_target_xy_m=zmp,
        next_state=ContactModelState(*next_feet),
        problem=problem,
    )
