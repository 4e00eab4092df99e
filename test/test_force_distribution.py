"""Force distribution of Sec. V-A, (53)-(59), against ground truth: numerical integration of
the delayed first-order model (53), least squares for the QP (59), and the modelled net ZMP
(56) against the MPC's ZMP over whole double supports carried cycle to cycle."""

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize

from closedloop_walking.core.config import GRAVITY_MPS2, load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan, SolePose, Stance
from closedloop_walking.core.force_distribution import (
    ContactPhase,
    ForceDistribution,
    ForceDistributionInput,
    planned_zmp_samples,
)
from closedloop_walking.core.force_distribution_models import (
    ContactModelState,
    FootModelState,
    delayed_first_order_coefficients,
    delayed_first_order_response,
    delayed_first_order_samples,
    force_references,
    references_from_samples,
    vertical_forces,
)
from closedloop_walking.core.ismpc import IsMpc, MpcState
from closedloop_walking.core.zmp_dynamics import ZmpModel
from closedloop_walking.pendulum.gait import velocity_plan

ROBOT = load_robot_config("jvrc1")
MASS_KG = ROBOT.body.mass_kg
WEIGHT_N = MASS_KG * GRAVITY_MPS2
DT_S = ROBOT.mpc.dt_s
HALF_SOLE_M = 0.5 * np.array([ROBOT.feet.sole_length_m, ROBOT.feet.sole_width_m])
NET_ZMP_TOLERANCE_M = 2e-3  # "Done when" of issue 3

# (λ [1/s], δ_d [s], Δt [s]): jvrc1, HRP-4 λ_c (Table I), the tuning start value, no delay,
# a delay close to Δt
MODELS = [(10.0, 0.025, 0.05), (15.0, 0.035, 0.05), (40.0, 0.03, 0.05), (15.0, 0.0, 0.05),
          (5.0, 0.049, 0.05)]  # fmt: skip


# ------------------------------------------------------------------------------ helpers
def integrate_53(lam, delay, dt, x0, applied, refs, t_eval):
    """x(t⁰ + t) by solve_ivp of (53), ẋ = −λ (x − x_r(t − δ_d)): x_r(t − δ_d) is x^* on
    [0, δ_d) and r^i on [iΔt + δ_d, (i+1)Δt + δ_d); the last reference is held after."""
    switches = [0.0] + [delay + i * dt for i in range(len(refs))] + [t_eval.max() + 1.0]
    drives = [applied] + list(refs)
    out = np.full((len(t_eval),) + np.shape(x0), np.nan)
    x = np.array(x0, dtype=float).ravel()
    for lo, hi, r in zip(switches[:-1], switches[1:], drives, strict=True):
        if hi <= lo:
            continue
        mask = (t_eval >= lo) & (t_eval < hi)
        target = np.ravel(r)
        sol = scipy.integrate.solve_ivp(
            lambda _t, s, r=target: -lam * (s - r), (lo, hi), x, method="DOP853",
            t_eval=np.concatenate([t_eval[mask], [hi]]), rtol=1e-13, atol=1e-15,
        )  # fmt: skip
        out[mask] = sol.y[:, :-1].T.reshape((-1,) + np.shape(x0))
        x = sol.y[:, -1]
    return out


def rotation(yaw_rad):
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s], [s, c]])


def initial_state(loaded: Foot) -> ContactModelState:
    """The loaded foot carries the robot (it was the support), the other just touched down."""
    full, empty = FootModelState.loaded(WEIGHT_N), FootModelState.loaded(0.0)
    return ContactModelState(full, empty) if loaded is Foot.LEFT else ContactModelState(empty, full)


def sliding_zmp(t_s, start_xy, end_xy, duration_s, wiggle_m=(0.0, 0.0)):
    """ZMP sliding from ``start_xy`` to ``end_xy`` over [0, duration] along a smoothstep,
    plus a transverse wiggle that vanishes at both ends [m]."""
    s = np.clip(np.asarray(t_s) / duration_s, 0.0, 1.0)
    smooth = s * s * (3.0 - 2.0 * s)
    bump = np.sin(math.pi * s)
    return (
        start_xy
        + smooth[:, None] * (np.asarray(end_xy) - start_xy)
        + bump[:, None] * np.asarray(wiggle_m)
    )


def ds_input(t0, left, right, zmp, state, end_s, staying, reference=None):
    phase = ContactPhase(left, right, None, end_s, staying)
    reference = zmp[0] if reference is None else reference
    return ForceDistributionInput(t0, phase, zmp, reference, state, MASS_KG)


def assert_inside_soles(solution, tol=1e-7):
    for plan in (solution.left, solution.right):
        assert np.all(np.abs(plan.cop_in_sole_xy_m) <= HALF_SOLE_M + tol), plan.cop_in_sole_xy_m


def assert_weight_balance(solution, tol=1e-6):
    np.testing.assert_allclose(solution.left.force_n + solution.right.force_n, WEIGHT_N, atol=tol)
    np.testing.assert_allclose(
        solution.left.force_reference_n + solution.right.force_reference_n, WEIGHT_N, atol=tol
    )
    for plan in (solution.left, solution.right):
        assert np.all(plan.force_reference_n >= -tol)
        assert np.all(plan.force_reference_n <= WEIGHT_N + tol)


def walk_double_support(fd, left, right, staying, duration_s, wiggle_m=(0.0, 0.0)):
    """Run every Δt of one double support (receding horizon, state carried by
    ``next_state``); return the inputs and the solutions."""
    leaving = staying.other
    poses = {Foot.LEFT: left, Foot.RIGHT: right}
    start, end = poses[leaving].xy, poses[staying].xy
    state = initial_state(leaving)
    inputs, solutions = [], []
    for cycle in range(int(round(duration_s / DT_S))):
        t0 = cycle * DT_S
        times = t0 + DT_S * np.arange(fd.zmp_samples)
        zmp = sliding_zmp(times, start, end, duration_s, wiggle_m)
        inputs.append(ds_input(t0, left, right, zmp, state, duration_s, staying))
        solution = fd.solve(inputs[-1])
        if solutions:  # the state is the previous prediction
            np.testing.assert_allclose(solution.net_zmp_xy_m[0], solutions[-1].net_zmp_xy_m[1])
        solutions.append(solution)
        state = solution.next_state
    return inputs, solutions


# ------------------------------------------------------------------------------ (53)-(55), (58)
@pytest.mark.parametrize("lam, delay, dt", MODELS)
def test_58_matches_integration_of_53(lam, delay, dt):
    """(58) at t^i = t⁰ + iΔt equals solve_ivp of (53) with piecewise-constant references
    delayed by δ_d, for 2-D CoPs (≤ 1e-9 m)."""
    rng = np.random.default_rng(3)
    refs = rng.uniform(-0.1, 0.1, size=(7, 2))
    x0, applied = np.array([0.02, -0.01]), np.array([-0.03, 0.04])
    samples = delayed_first_order_samples(x0, applied, refs, lam, dt, delay)
    t = dt * np.arange(len(refs) + 1)
    np.testing.assert_allclose(samples, integrate_53(lam, delay, dt, x0, applied, refs, t),
                               rtol=0, atol=1e-9)  # fmt: skip


@pytest.mark.parametrize("lam, delay, dt", MODELS)
def test_54_55_response_matches_integration(lam, delay, dt):
    """(54)/(55): the response over [t⁰, t⁰ + δ_d + Δt] equals solve_ivp of (53) (≤ 1e-9)."""
    x0, applied, reference = 300.0, 450.0, 120.0  # a vertical force [N]
    t = np.linspace(0.0, delay + dt, 37)
    closed = delayed_first_order_response(t, x0, applied, reference, lam, delay)
    numeric = integrate_53(lam, delay, dt, x0, applied, [reference], t)
    np.testing.assert_allclose(closed, numeric, rtol=0, atol=1e-9)
    # at t^1 = t⁰ + Δt it is the first sample of (58)
    sample = delayed_first_order_samples(x0, applied, np.array([reference]), lam, dt, delay)[1]
    at_t1 = delayed_first_order_response(np.array([dt]), x0, applied, reference, lam, delay)
    assert at_t1[0] == pytest.approx(sample, abs=1e-9)


def test_58_coefficients_sum_to_one_and_refuse_a_delay_of_dt():
    alpha, beta, a = delayed_first_order_coefficients(10.0, 0.05, 0.025)
    assert alpha + beta + a == pytest.approx(1.0, abs=1e-15)
    assert alpha == pytest.approx((math.exp(10.0 * 0.025) - 1.0) * math.exp(-0.5), rel=1e-14)
    with pytest.raises(InvalidInputError):
        delayed_first_order_coefficients(10.0, 0.05, 0.05)


def test_58_matrix_form_and_its_inverse():
    """x^{1..n} = M r + m_0 x^0 + m_* x^* is (58), and references_from_samples inverts it."""
    fd = ForceDistribution(ROBOT)
    rng = np.random.default_rng(5)
    refs = rng.uniform(-0.1, 0.1, size=(fd.n, 4))
    x0, applied = rng.uniform(-0.05, 0.05, 4), rng.uniform(-0.05, 0.05, 4)
    model = (ROBOT.force_distribution.cop_lambda_per_s, DT_S, ROBOT.zmp_model.delay_s)
    samples = delayed_first_order_samples(x0, applied, refs, *model)[1:]
    matrix_form = (
        fd.cop_matrix @ refs + np.outer(fd.cop_free0, x0) + np.outer(fd.cop_free_applied, applied)
    )
    np.testing.assert_allclose(matrix_form, samples, atol=1e-14)
    back = references_from_samples(
        samples, x0, applied, fd.cop_inverse, fd.cop_free0, fd.cop_free_applied
    )
    np.testing.assert_allclose(back, refs, atol=1e-10)


# ------------------------------------------------------------------------------ (57), forces
def test_57_puts_all_weight_on_the_foot_under_the_zmp():
    left, right = np.array([0.0, 0.1]), np.array([0.3, -0.1])
    zmp = np.array([left, right, 0.5 * (left + right), left - 0.1, right + [0.1, 0.0]])
    f_left, f_right = vertical_forces(zmp, left, right, WEIGHT_N)
    np.testing.assert_allclose(f_left, [WEIGHT_N, 0.0, 0.5 * WEIGHT_N, WEIGHT_N, 0.0], atol=1e-9)
    np.testing.assert_allclose(f_left + f_right, WEIGHT_N, atol=1e-9)
    # a transverse offset does not move the split (a projection on p_R − p_L)
    normal = np.array([0.2, 0.3]) / np.hypot(0.2, 0.3)
    shifted = vertical_forces(zmp[2:3] + 0.04 * normal, left, right, WEIGHT_N)
    assert shifted[0][0] == pytest.approx(0.5 * WEIGHT_N, abs=1e-9)


def test_force_references_reach_reachable_targets_and_clip_the_others():
    """A slow ramp is reached exactly through (58); a jump saturates at [0, m g] and the
    modelled forces are those the clipped references produce."""
    coefficients = delayed_first_order_coefficients(ROBOT.force_distribution.force_lambda_per_s,
                                                    DT_S, ROBOT.zmp_model.delay_s)  # fmt: skip
    model = (ROBOT.force_distribution.force_lambda_per_s, DT_S, ROBOT.zmp_model.delay_s)
    ramp = WEIGHT_N * (0.5 + 0.02 * np.arange(1, 8))
    refs, forces = force_references(ramp, 0.5 * WEIGHT_N, 0.5 * WEIGHT_N, coefficients, 0.0,
                                    WEIGHT_N)  # fmt: skip
    np.testing.assert_allclose(forces[1:], ramp, atol=1e-9)
    np.testing.assert_allclose(
        delayed_first_order_samples(0.5 * WEIGHT_N, 0.5 * WEIGHT_N, refs, *model), forces
    )
    jump = np.zeros(5)
    refs, forces = force_references(jump, WEIGHT_N, WEIGHT_N, coefficients, 0.0, WEIGHT_N)
    np.testing.assert_allclose(refs, 0.0)
    assert np.all(np.diff(forces) < 0.0) and forces[-1] > 0.0  # as fast as the model allows
    np.testing.assert_allclose(delayed_first_order_samples(WEIGHT_N, WEIGHT_N, refs, *model),
                               forces)  # fmt: skip


# ------------------------------------------------------------------------------ net ZMP (56)
CONFIGURATIONS = {
    "side by side": (SolePose(0.0, 0.095), SolePose(0.0, -0.095), (0.03, 0.0)),
    "right ahead": (SolePose(0.0, 0.095), SolePose(0.25, -0.095), (0.0, 0.0)),
    "left ahead": (SolePose(0.3, 0.095), SolePose(0.0, -0.095), (-0.02, -0.01)),
    "rotated feet": (SolePose(0.0, 0.1, 0.3), SolePose(0.15, -0.09, -0.25), (0.02, 0.0)),
    "turning": (SolePose(0.1, 0.12, 0.6), SolePose(0.2, -0.06, 0.2), (0.0, 0.02)),
}


@pytest.mark.parametrize("name", sorted(CONFIGURATIONS))
@pytest.mark.parametrize("staying", [Foot.LEFT, Foot.RIGHT])
def test_net_zmp_tracks_the_mpc_zmp_over_double_support(name, staying):
    """Every Δt of a 0.3 s double support with the ZMP sliding across (and off the segment
    between the soles): the modelled net ZMP (56) is the target within 2 mm at every sample
    up to t_ds^0, the modelled CoPs stay in their soles, the weight is balanced, and the
    reference wrench is the reference CoP under the reference force."""
    left, right, wiggle = CONFIGURATIONS[name]
    fd = ForceDistribution(ROBOT)
    _, solutions = walk_double_support(fd, left, right, staying, 0.3, wiggle)
    for solution in solutions:
        in_double_support = solution.sample_times_s <= 0.3 + 1e-9
        error = np.linalg.norm(solution.net_zmp_xy_m - solution.zmp_target_xy_m, axis=1)
        assert np.max(error[in_double_support]) < NET_ZMP_TOLERANCE_M, (solution.t_s, error)
        assert_inside_soles(solution)
        assert_weight_balance(solution)
        for plan, sole in ((solution.left, left), (solution.right, right)):
            x, y = plan.cop_reference_in_sole_xy_m.T
            f = plan.force_reference_n
            np.testing.assert_allclose(plan.moment_reference_in_sole_nm, np.column_stack(
                [y * f, -x * f]))  # fmt: skip
            np.testing.assert_allclose(
                plan.cop_xy_m, sole.xy + plan.cop_in_sole_xy_m @ rotation(sole.yaw_rad).T
            )
    last = solutions[-1]
    assert last.foot(staying).force_n[-1] == pytest.approx(WEIGHT_N)  # lifted off: all weight


def test_standing_splits_the_weight_and_keeps_the_zmp():
    """Standing (t_ds^0 = ∞): the full horizon, the weight split by (57), the ZMP held."""
    fd = ForceDistribution(ROBOT)
    left, right = SolePose(0.0, 0.095), SolePose(0.0, -0.095)
    zmp = np.tile([0.01, 0.02], (fd.zmp_samples, 1))
    solution = fd.solve(ds_input(0.0, left, right, zmp, ContactModelState.standing(MASS_KG),
                                 math.inf, None))  # fmt: skip
    assert len(solution.reference_times_s) == fd.n
    np.testing.assert_allclose(solution.net_zmp_xy_m[1:], zmp[1:], atol=NET_ZMP_TOLERANCE_M)
    expected_left = WEIGHT_N * (1.0 - (0.095 - 0.02) / 0.19)  # γ: from the left sole
    np.testing.assert_allclose(solution.left.force_n[-1], expected_left, rtol=1e-3)


def guideline_jvrc1(lambda_per_s: float = 40.0):
    """JVRC-1 with λ = λ_f = λ_c (the guideline's step 1 and 7)."""
    fd = replace(ROBOT.force_distribution, force_lambda_per_s=lambda_per_s,
                 cop_lambda_per_s=lambda_per_s)  # fmt: skip
    return replace(ROBOT, zmp_model=replace(ROBOT.zmp_model, lambda_per_s=lambda_per_s),
                   force_distribution=fd)  # fmt: skip


@pytest.mark.parametrize("robot, tolerance_m", [
    (guideline_jvrc1(), NET_ZMP_TOLERANCE_M),
    # identified (λ 39.4, λ_f 32.3, λ_c 31.6 1/s): feet slower than the ZMP model, 3.2 mm
    (ROBOT, 3.5e-3),
])  # fmt: skip
def test_walking_with_the_is_mpc(robot, tolerance_m):
    """The IS-MPC (on its own modelled state) plans a turning walk; the force distribution
    follows its modelled ZMP within 2 mm over every double support when the feet respond
    as fast as the ZMP model (λ_c = λ_f = λ), CoPs inside the soles."""
    model = ZmpModel(robot.zmp_model.lambda_per_s, robot.zmp_model.delay_s)
    mpc = IsMpc(robot.mpc, robot.omega_per_s, model, robot.feet, robot.steps)
    fd = ForceDistribution(robot)
    stance = Stance(SolePose(0.0, 0.095), SolePose(0.0, -0.095))
    plan = velocity_plan(stance, 0.5, 0.2, 0.0, 0.2, 4, 0.7, 0.2, 0.19)
    zero = np.zeros(2)
    state = MpcState(0.0, zero, zero, zero, zero)
    model_state = ContactModelState.standing(MASS_KG)
    worst, double_supports = 0.0, 0
    for cycle in range(int(round((plan.end_s + 0.5) / DT_S))):
        t0 = cycle * DT_S
        state = replace(state, t_s=t0)
        mpc_solution = mpc.solve(state, plan)
        inputs_xy_m = mpc_solution.inputs_xy_m
        zmp = planned_zmp_samples(state.zmp_xy_m, state.zmp_command_xy_m, inputs_xy_m, model,
                                  DT_S, fd.zmp_samples)  # fmt: skip
        phase = ContactPhase.from_plan(plan, t0)
        solution = fd.solve(ForceDistributionInput(t0, phase, zmp,
                                                   mpc_solution.zmp_reference_xy_m,
                                                   model_state, MASS_KG))  # fmt: skip
        if solution.double_support:
            double_supports += 1
            in_ds = solution.sample_times_s <= phase.double_support_end_s + 1e-9
            error = np.linalg.norm(solution.net_zmp_xy_m - solution.zmp_target_xy_m, axis=1)
            worst = max(worst, float(np.max(error[in_ds])))
            assert_inside_soles(solution)
            assert_weight_balance(solution)
        model_state = solution.next_state
        s = mpc_solution.next_state
        state = MpcState(t0 + DT_S, s[0], s[1], s[2], mpc_solution.zmp_reference_xy_m)
    assert double_supports > 20
    assert worst < tolerance_m


# ------------------------------------------------------------------------------ the QP (59)
def qp_least_squares(solution, left, right, fd, bounded):
    """The objective of (59) per sample as a stacked least-squares problem in the modelled
    sole-frame CoPs (d_L, d_R), solved by lstsq or, with the soles, by lsq_linear."""
    out = []
    origins = np.array([left.xy, right.xy])
    jac_feet = [rotation(left.yaw_rad), rotation(right.yaw_rad)]
    for i in range(1, len(solution.sample_times_s)):
        f = np.array([solution.left.force_n[i], solution.right.force_n[i]])
        share = f / f.sum()
        jac = np.hstack([share[0] * jac_feet[0], share[1] * jac_feet[1]])
        b = solution.zmp_target_xy_m[i] - share @ origins
        a = np.vstack([math.sqrt(fd.w_z) * jac, math.sqrt(fd.w_d) * np.eye(4)])
        rhs = np.concatenate([math.sqrt(fd.w_z) * b, np.zeros(4)])
        if bounded:
            bound = np.tile(HALF_SOLE_M, 2)
            out.append(scipy.optimize.lsq_linear(a, rhs, bounds=(-bound, bound), tol=1e-14).x)
        else:
            out.append(np.linalg.lstsq(a, rhs, rcond=None)[0])
    return np.array(out)


def modelled_cops(solution):
    return np.hstack([solution.left.cop_in_sole_xy_m[1:], solution.right.cop_in_sole_xy_m[1:]])


def test_qp_interior_solution_is_the_least_squares_minimum():
    fd = ForceDistribution(ROBOT)
    left, right, wiggle = CONFIGURATIONS["rotated feet"]
    solution = walk_double_support(fd, left, right, Foot.RIGHT, 0.3, wiggle)[1][0]
    expected = qp_least_squares(solution, left, right, fd, bounded=False)
    assert np.all(np.abs(expected) < 0.5 * np.tile(HALF_SOLE_M, 2))  # the soles are not active
    np.testing.assert_allclose(modelled_cops(solution), expected, atol=1e-7)


def test_unreachable_zmp_gives_cops_inside_and_the_best_fit():
    """A target 0.3 m ahead of both soles: the CoPs press on the front edges, the result is
    the bounded least-squares optimum of the same objective (lsq_linear)."""
    fd = ForceDistribution(ROBOT)
    left, right = SolePose(0.0, 0.095, 0.2), SolePose(0.05, -0.095)
    zmp = np.tile([0.35, 0.0], (fd.zmp_samples, 1))
    zmp[0] = [0.0, 0.0]
    solution = fd.solve(ds_input(0.0, left, right, zmp, ContactModelState.standing(MASS_KG),
                                 0.4, Foot.LEFT))  # fmt: skip
    assert_inside_soles(solution)
    cops = modelled_cops(solution)
    np.testing.assert_allclose(cops[:, 0], HALF_SOLE_M[0], atol=1e-7)  # left front edge
    np.testing.assert_allclose(cops, qp_least_squares(solution, left, right, fd, bounded=True),
                               atol=1e-6)  # fmt: skip
    miss = np.linalg.norm(solution.net_zmp_xy_m - solution.zmp_target_xy_m, axis=1)
    assert np.all(miss[1:] > 0.1)  # the best fit is far from the target


def test_warm_start_gives_the_same_result():
    """One warm-started instance along a double support equals a fresh solver per cycle."""
    left, right, wiggle = CONFIGURATIONS["turning"]
    inputs, warm = walk_double_support(ForceDistribution(ROBOT), left, right, Foot.LEFT, 0.3,
                                       wiggle)  # fmt: skip
    for request, solution in zip(inputs, warm, strict=True):
        fresh = ForceDistribution(ROBOT).solve(request)
        for a, b in ((fresh.left, solution.left), (fresh.right, solution.right)):
            np.testing.assert_allclose(a.cop_xy_m, b.cop_xy_m, atol=1e-7)
            np.testing.assert_allclose(a.cop_reference_xy_m, b.cop_reference_xy_m, atol=1e-6)
            np.testing.assert_allclose(a.force_reference_n, b.force_reference_n)


# ------------------------------------------------------------------------------ single support
def test_single_support_puts_the_weight_and_the_mpc_reference_on_the_support_foot():
    fd = ForceDistribution(ROBOT)
    left, right = SolePose(0.2, 0.1, 0.3), SolePose(0.0, -0.1)
    reference = np.array([0.42, 0.1])  # beyond the left sole: allowed (Sec. V-A)
    phase = ContactPhase(left, right, support=Foot.LEFT)
    state = initial_state(Foot.LEFT)
    zmp = np.tile(left.xy, (2, 1))
    solution = fd.solve(ForceDistributionInput(1.0, phase, zmp, reference, state, MASS_KG))
    assert not solution.double_support and solution.problem is None
    np.testing.assert_allclose(solution.left.cop_reference_xy_m[0], reference, atol=1e-12)
    assert solution.left.force_reference_n[0] == WEIGHT_N
    assert solution.right.force_reference_n[0] == 0.0
    np.testing.assert_allclose(solution.right.moment_reference_in_sole_nm, 0.0)
    x, y = solution.left.cop_reference_in_sole_xy_m[0]
    np.testing.assert_allclose(solution.left.moment_reference_in_sole_nm[0],
                               [y * WEIGHT_N, -x * WEIGHT_N])  # fmt: skip
    # the support CoP model (53) moves towards the reference; the swing foot restarts empty
    model = (ROBOT.force_distribution.cop_lambda_per_s, DT_S, ROBOT.zmp_model.delay_s)
    expected = delayed_first_order_samples(np.zeros(2), np.zeros(2), np.array([[x, y]]), *model)
    np.testing.assert_allclose(solution.next_state.left.cop_in_sole_xy_m, expected[1])
    assert solution.next_state.left.force_n == WEIGHT_N
    swing = solution.next_state.right
    assert swing.force_n == swing.force_reference_n == 0.0
    np.testing.assert_array_equal(swing.cop_in_sole_xy_m, 0.0)


# ------------------------------------------------------------------------------ phases, input
def test_phase_from_plan():
    stance = Stance(SolePose(0.0, 0.095), SolePose(0.0, -0.095))
    step1 = SolePose(0.2, 0.095)
    steps = (
        Footstep(Foot.RIGHT, stance.right, 0.7, 1.4),
        Footstep(Foot.LEFT, step1, 1.6, 2.3),
        Footstep(Foot.RIGHT, SolePose(0.2, -0.095), 2.5, 2.5),
    )
    plan = FootstepPlan(stance=stance, start_s=0.5, steps=steps, ends_standing=True)
    before = ContactPhase.from_plan(plan, 0.2)
    assert before.support is None and before.double_support_end_s == 0.7
    assert before.staying_foot is Foot.RIGHT
    single = ContactPhase.from_plan(plan, 1.0)
    assert single.support is Foot.RIGHT and single.left_sole == stance.left
    touchdown = ContactPhase.from_plan(plan, 1.4)  # the touchdown instant is double support
    assert touchdown.support is None and touchdown.double_support_end_s == 1.6
    assert touchdown.staying_foot is Foot.LEFT and touchdown.left_sole == step1
    final = ContactPhase.from_plan(plan, 2.4)
    assert final.support is None and math.isinf(final.double_support_end_s)
    standing = ContactPhase.from_plan(FootstepPlan.standing(stance), 3.0)
    assert standing.support is None and math.isinf(standing.double_support_end_s)


def _good_input():
    fd_samples = ForceDistribution(ROBOT).zmp_samples
    left, right = SolePose(0.0, 0.095), SolePose(0.0, -0.095)
    return ds_input(0.0, left, right, np.zeros((fd_samples, 2)),
                    ContactModelState.standing(MASS_KG), 0.2, Foot.LEFT)  # fmt: skip


@pytest.mark.parametrize(
    "change",
    [
        lambda i: replace(i, zmp_xy_m=np.full_like(i.zmp_xy_m, np.nan)),
        lambda i: replace(i, zmp_reference_xy_m=np.array([np.nan, 0.0])),
        lambda i: replace(i, phase=replace(i.phase, left_sole=SolePose(np.nan, 0.0))),
        lambda i: replace(i, phase=replace(i.phase, right_sole=SolePose(0.0, 0.0, np.inf))),
        lambda i: replace(i, mass_kg=0.0),
        lambda i: replace(i, mass_kg=np.nan),
        lambda i: replace(i, t_s=np.nan),
        lambda i: replace(i, state=replace(i.state, left=replace(i.state.left, force_n=np.nan))),
        lambda i: replace(
            i,
            state=replace(
                i.state, right=FootModelState(np.array([np.nan, 0.0]), np.zeros(2), 0.0, 0.0)
            ),
        ),  # fmt: skip
        lambda i: replace(i, phase=replace(i.phase, staying_foot=None)),
        lambda i: replace(i, zmp_xy_m=np.zeros((2, 2))),  # too few samples for 0.2 s
        lambda i: replace(i, zmp_xy_m=np.zeros(5)),
    ],
)
def test_bad_input_raises_invalid_input_error(change):
    fd = ForceDistribution(ROBOT)
    fd.solve(_good_input())
    with pytest.raises(InvalidInputError):
        fd.solve(change(_good_input()))


def test_outputs_follow_the_models_with_their_own_rates():
    """With λ_f ≠ λ_c ≠ λ, the modelled CoPs are (58) of the CoP references with λ_c and the
    modelled forces (58) of the force references with λ_f (before lift-off)."""
    rates = replace(ROBOT.force_distribution, force_lambda_per_s=20.0, cop_lambda_per_s=8.0)
    robot = replace(ROBOT, force_distribution=rates, zmp_model=replace(ROBOT.zmp_model,
                    lambda_per_s=12.0, delay_s=0.03))  # fmt: skip
    fd = ForceDistribution(robot)
    left, right, wiggle = CONFIGURATIONS["rotated feet"]
    inputs, solutions = walk_double_support(fd, left, right, Foot.LEFT, 0.3, wiggle)
    for request, solution in zip(inputs, solutions, strict=True):
        for plan in (solution.left, solution.right):
            s = request.state.foot(plan.foot)
            cops = delayed_first_order_samples(
                s.cop_in_sole_xy_m,
                s.cop_reference_in_sole_xy_m,
                plan.cop_reference_in_sole_xy_m,
                8.0,
                DT_S,
                0.03,
            )
            np.testing.assert_allclose(plan.cop_in_sole_xy_m, cops, atol=1e-9)
            forces = delayed_first_order_samples(
                s.force_n, s.force_reference_n, plan.force_reference_n, 20.0, DT_S, 0.03
            )
            before = solution.sample_times_s <= 0.3 + 1e-9
            np.testing.assert_allclose(plan.force_n[before], forces[before], atol=1e-6)
        error = np.linalg.norm(solution.net_zmp_xy_m - solution.zmp_target_xy_m, axis=1)
        assert np.max(error[solution.sample_times_s <= 0.3 + 1e-9]) < NET_ZMP_TOLERANCE_M
