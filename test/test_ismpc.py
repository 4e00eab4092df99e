"""Closed-loop IS-MPC, Sec. III (24)-(40): every solve of closed-loop walks on the pendulum
plant is checked against independent recomputations of its constraints, its stability
equality, its cost (38) and its predicted trajectories; plus bad input, infeasibility and
the dense QP on problems with known solutions."""

import functools
import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot, FootstepPlan
from closedloop_walking.core.ismpc import ExternalForce, IsMpc, MpcSolution, MpcState
from closedloop_walking.core.qp import DenseQp, InfeasibleQpError, QpProblem
from closedloop_walking.core.zmp_dynamics import ZmpModel
from closedloop_walking.pendulum.gait import stance_at, velocity_plan
from closedloop_walking.pendulum.plant import PendulumPlant, PlantParams

TOL = 1e-8  # constraint and equality tolerance [m]
START_S = 0.5  # walking starts after 0.5 s of standing [s]
DURATION_S = 5.0  # closed-loop run: standing, the walk (ends standing at 4.3 s), standing
PLANS = {  # (vx [m/s], vy [m/s], wz [rad/s], steps)
    "standing": (0.0, 0.0, 0.0, 0),
    "forward": (0.2, 0.0, 0.0, 3),
    "sideways": (0.0, 0.05, 0.0, 3),
    "turning": (0.1, 0.0, 0.3, 3),
}
ROBOTS = ("rhps1", "jvrc1")


# ---------------------------------------------------------------------------- set-up
@functools.cache
def robot(name: str):
    return load_robot_config(name)


def zmp_model(name: str) -> ZmpModel:
    r = robot(name)
    return ZmpModel(r.zmp_model.lambda_per_s, r.zmp_model.delay_s)


def make_mpc(name: str, tail: str | None = None, model: ZmpModel | None = None, **cfg) -> IsMpc:
    """The robot's IS-MPC with its ZMP model; ``tail`` and ``cfg`` override MpcConfig."""
    r = robot(name)
    cfg = cfg | ({} if tail is None else {"tail": tail})
    return IsMpc(replace(r.mpc, **cfg), r.omega_per_s, model or zmp_model(name), r.feet, r.steps)


def make_plan(name: str, plan: str, x=0.0, y=0.0, yaw=0.0) -> FootstepPlan:
    r = robot(name)
    vx, vy, wz, n = PLANS[plan]
    s = r.steps
    return velocity_plan(
        stance_at(x, y, yaw, s.lateral_offset_m), START_S, vx, vy, wz, n,
        s.nominal_single_support_s, s.nominal_double_support_s, s.lateral_offset_m,
    )  # fmt: skip


def plant_for(name: str, start_xy, lam: float | None = None) -> PendulumPlant:
    r = robot(name)
    lam = r.zmp_model.lambda_per_s if lam is None else lam
    params = PlantParams(
        r.omega_per_s, r.body.mass_kg, lam, r.zmp_model.delay_s,
        r.feet.sole_length_m, r.feet.sole_width_m, physics_dt_s=0.001,
    )  # fmt: skip
    return PendulumPlant(params, start_xy, start_xy)


@functools.cache
def closed_loop(name: str, plan_name: str, tail: str | None = None, lam: float | None = None):
    """Run the IS-MPC in closed loop on the pendulum plant (same λ, δ_d as the model; λ
    overridden by ``lam``) for DURATION_S; the optimized plan is fed back. Returns the MPC,
    the final plant state, the final plan and every (state, plan given, solution)."""
    model = None if lam is None else ZmpModel(lam, robot(name).zmp_model.delay_s)
    mpc = make_mpc(name, tail, model)
    plan = make_plan(name, plan_name)
    plant = plant_for(name, plan.stance.midpoint_xy, lam)
    command = plan.stance.midpoint_xy.copy()
    ticks = round(mpc.dt / plant.params.physics_dt_s)
    records = []
    for _ in range(round(DURATION_S / mpc.dt)):
        s = plant.state()
        state = MpcState(s.t_s, s.com_xy_m, s.com_velocity_xy_mps, s.zmp_xy_m, command)
        sol = mpc.solve(state, plan)
        records.append((state, plan, sol))
        command, plan = sol.zmp_reference_xy_m, sol.plan
        for _ in range(ticks):
            plant.step(command, [c.pose for c in plan.contacts_at(plant.t_s)])
    return mpc, plant.state(), plan, records


def phase(plan: FootstepPlan, t: float) -> str:
    """Phase of Fig. 5 at t: standing, first DS, SS, DS, final DS, standing again."""
    steps = plan.steps
    if not steps or t < plan.start_s:
        return "standing"
    if t >= plan.end_s:
        return "standing again"
    if t < steps[0].t_ds_s:
        return "first DS"
    if t >= steps[-2].t_s_s:
        return "final DS"
    return "SS" if len(plan.contacts_at(t)) == 1 else "DS"


# ---------------------------------------------------------------------------- independent model
@functools.cache
def _expm_20(omega: float, lam: float, h: float) -> np.ndarray:
    """e^{M h} of (20) augmented with a held reference: state (x_c, ẋ_c, x_z, x_z,r)."""
    m = np.zeros((4, 4))
    m[0, 1], m[1, 0], m[1, 2], m[2, 2], m[2, 3] = 1.0, omega**2, -(omega**2), -lam, lam
    return scipy.linalg.expm(m * h)


def step_20(omega, lam, h, s, r):
    """Exact (20) over h from s (3, 2) with the reference r (2,) held."""
    if h == 0.0:
        return s.copy()
    if math.isinf(lam):  # the ZMP is the reference, the CoM is the LIPM (1) around it
        ch, sh = math.cosh(omega * h), math.sinh(omega * h)
        x, v = s[0] - r, s[1]
        return np.stack([r + x * ch + v / omega * sh, x * omega * sh + v * ch, r])
    return (_expm_20(omega, lam, h) @ np.vstack([s, r]))[:3]


def predict(omega, model: ZmpModel, dt, state: MpcState, references):
    """Samples k = 0..C at t⁰ + δ_d + kΔt and the state at t⁰ + Δt, forward from the state
    with x_z^* over [t⁰, t⁰ + δ_d) and reference r^k over [t^k + δ_d, t^{k+1} + δ_d)."""
    s = np.stack([state.com_xy_m, state.com_velocity_xy_mps, state.zmp_xy_m]).astype(float)
    s = step_20(omega, model.lambda_per_s, model.delay_s, s, np.asarray(state.zmp_command_xy_m))
    samples = [s]
    for r in references:
        samples.append(step_20(omega, model.lambda_per_s, dt, samples[-1], r))
    following = step_20(omega, model.lambda_per_s, dt - model.delay_s, samples[0], references[0])
    return np.array(samples), following


def zmp_bar0(model: ZmpModel, state: MpcState) -> np.ndarray:
    """x̄_z^0 of (22)."""
    keep = 1.0 if model.delay_s == 0.0 else math.exp(-model.lambda_per_s * model.delay_s)
    return state.zmp_command_xy_m + (state.zmp_xy_m - state.zmp_command_xy_m) * keep


def tail_inputs(mpc: IsMpc, plan: FootstepPlan, t0: float) -> np.ndarray:
    """Anticipative tail ũ^{C+j}: steps of the plan's ZMP track one Δt apart after the
    horizon end t⁰ + δ_d + T_c, for T_p − T_c."""
    n_tail = max(round(mpc.cfg.preview_horizon_s / mpc.dt) - mpc.n, 0)
    times = t0 + mpc.delay + mpc.dt * (mpc.n + np.arange(n_tail + 1))
    w, _, _ = plan.zmp_rectangles(times)
    return np.diff(w @ plan.points_xy(), axis=0)


def literal_stability(omega, model: ZmpModel, dt, state: MpcState, inputs, tail: str) -> np.ndarray:
    """Right-hand side of (36) (truncated or anticipative inputs appended) or (37), with
    x̄_φ of (34) in closed form: x_z^*(1 − e^{−ωδ}) + (x_z^0 − x_z^*) ω/(λ+ω)(1 − e^{−(λ+ω)δ})."""
    lam, delay = model.lambda_per_s, model.delay_s
    x0, xs = np.asarray(state.zmp_xy_m), np.asarray(state.zmp_command_xy_m)
    if math.isinf(lam):
        ratio, phi = 1.0, xs * (1.0 - math.exp(-omega * delay))
    else:
        ratio = lam / (lam + omega)
        phi = xs * (1.0 - math.exp(-omega * delay)) + (x0 - xs) * omega / (lam + omega) * (
            1.0 - math.exp(-(lam + omega) * delay)
        )
    weights = np.exp(-omega * dt * np.arange(len(inputs)))
    if tail == "periodic":
        weights[:] /= 1.0 - math.exp(-omega * dt * len(inputs))
    return math.exp(-omega * delay) * (zmp_bar0(model, state) + ratio * weights @ inputs) + phi


def rectangles(robot_cfg, plan: FootstepPlan, times):
    """Centres, yaws and half sizes of the sliding ZMP rectangles (24)-(28) at ``times``,
    from the plan, the robot's ZMP rectangle and the standing growth."""
    w, yaw, growth = plan.zmp_rectangles(times)
    half = 0.5 * np.array([robot_cfg.feet.zmp_rect_x_m, robot_cfg.feet.zmp_rect_y_m])
    return w @ plan.points_xy(), yaw, np.maximum(half + growth, 0.25 * half)


def in_frame(yaw, vectors):
    """R(ψ)ᵀ v for each row."""
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = vectors[:, 0], vectors[:, 1]
    return np.stack([c * x + s * y, -s * x + c * y], 1)


def decision_steps(plan: FootstepPlan, t0: float, t_end: float) -> tuple[int, ...]:
    return tuple(i for i in range(1, len(plan.steps)) if t0 < plan.steps[i - 1].t_s_s < t_end)


# ---------------------------------------------------------------------------- checks
def check_zmp_rectangles(name, sol: MpcSolution) -> float:
    """Every predicted ZMP sample k = 1..C inside its rectangle, recomputed from the
    solution's optimized plan; returns the smallest slack."""
    centres, yaw, half = rectangles(robot(name), sol.plan, sol.sample_times_s[1:])
    np.testing.assert_allclose(sol.zmp_centres_xy_m, centres, rtol=0, atol=1e-9)
    local = in_frame(yaw, sol.zmp_xy_m[1:] - centres)
    slack = half - np.abs(local)
    assert np.all(slack >= -TOL), (sol.t_s, slack.min())
    return float(slack.min())


def check_kinematics(name, plan: FootstepPlan, sol: MpcSolution) -> float:
    """(29)-(31): each optimized step in the box of the previous sole, in its frame, at ±l;
    the other steps untouched. Returns the smallest slack."""
    steps = robot(name).steps
    t_end = sol.sample_times_s[-1]
    assert sol.optimized_steps == decision_steps(plan, sol.t_s, t_end)
    slack = math.inf
    for i, (given, new) in enumerate(zip(plan.steps, sol.plan.steps, strict=True)):
        if i not in sol.optimized_steps:
            np.testing.assert_array_equal(new.xy, given.xy)
            continue
        previous = sol.plan.steps[i - 1]
        local = in_frame(np.array([previous.pose.yaw_rad]), (new.xy - previous.xy)[None])[0]
        side = steps.lateral_offset_m if previous.foot is Foot.RIGHT else -steps.lateral_offset_m
        margins = [0.5 * steps.box_x_m - abs(local[0]), 0.5 * steps.box_y_m - abs(local[1] - side)]
        assert min(margins) >= -TOL, (sol.t_s, i, margins)
        slack = min(slack, *margins)
    return slack


def check_trajectories(name, model: ZmpModel, state: MpcState, sol: MpcSolution) -> None:
    """Predicted samples equal an independent exact integration of (20) from the state with
    the solution's references, and the references are x̄_z^0 + Σ u (22)."""
    r = robot(name)
    bar0 = zmp_bar0(model, state)
    running = bar0 + np.cumsum(sol.inputs_xy_m, 0)
    np.testing.assert_allclose(sol.references_xy_m, running, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sol.zmp_reference_xy_m, bar0 + sol.inputs_xy_m[0], atol=1e-12)
    np.testing.assert_array_equal(sol.zmp_reference_xy_m, sol.references_xy_m[0])
    times = state.t_s + model.delay_s + r.mpc.dt_s * np.arange(r.mpc.control_samples + 1)
    np.testing.assert_allclose(sol.sample_times_s, times, rtol=0, atol=1e-12)
    samples, following = predict(r.omega_per_s, model, r.mpc.dt_s, state, sol.references_xy_m)
    np.testing.assert_allclose(sol.com_xy_m, samples[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sol.com_velocity_xy_mps, samples[:, 1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sol.zmp_xy_m, samples[:, 2], rtol=0, atol=1e-9)
    dcm = samples[:, 0] + samples[:, 1] / r.omega_per_s
    np.testing.assert_allclose(sol.dcm_xy_m, dcm, rtol=0, atol=1e-9)
    np.testing.assert_allclose(sol.next_state, following, rtol=0, atol=1e-9)


def check_stability(name, mpc: IsMpc, model, state: MpcState, plan, sol: MpcSolution) -> float:
    """The DCM equals the literal (36)/(37) of the solution's inputs (and anticipative tail);
    returns the residual [m]."""
    r = robot(name)
    inputs = sol.inputs_xy_m
    if mpc.cfg.tail == "anticipative":
        inputs = np.concatenate([inputs, tail_inputs(mpc, plan, state.t_s)])
    rhs = literal_stability(r.omega_per_s, model, mpc.dt, state, inputs, mpc.cfg.tail)
    dcm0 = state.com_xy_m + state.com_velocity_xy_mps / r.omega_per_s
    residual = float(np.max(np.abs(dcm0 - rhs)))
    assert residual <= TOL, (sol.t_s, residual)
    return residual


def objective_38(name, mpc: IsMpc, model, state: MpcState, plan, sol: MpcSolution, x) -> float:
    """The cost (38) evaluated from its definition at the QP variables x = (U_x, U_y, P_x,
    P_y), with an independent prediction; the DCM terms only standing (before the walk
    starts or after it ended), their objectives from the reference steps."""
    r, c = robot(name), mpc.cfg
    n, m = mpc.n, mpc.m
    inputs = np.stack([x[:n], x[n : 2 * n]], 1)
    steps = np.stack([x[2 * n : 2 * n + m], x[2 * n + m :]], 1)
    references = zmp_bar0(model, state) + np.cumsum(inputs, 0)
    samples, _ = predict(r.omega_per_s, model, mpc.dt, state, references)
    zmp, dcm = samples[1:, 2], samples[1:, 0] + samples[1:, 1] / r.omega_per_s
    decision = sol.optimized_steps
    candidate = plan
    for slot, i in enumerate(decision):
        candidate = candidate.with_step_positions(i, steps[slot])
    times = sol.sample_times_s
    centres, _, _ = rectangles(r, candidate, times[1:])
    velocity = np.diff(np.vstack([samples[0, 2], zmp]), axis=0) / mpc.dt
    reference_steps = np.zeros((m, 2))
    for slot, i in enumerate(decision):
        reference_steps[slot] = plan.steps[i].xy
    cost = c.beta_zmp * np.sum((zmp - centres) ** 2) + c.beta_zmp_velocity * np.sum(velocity**2)
    cost += c.beta_footstep * np.sum((steps - reference_steps) ** 2)
    if _standing(plan, state.t_s):
        n_tail = max(round(c.preview_horizon_s / mpc.dt) - n, 0)
        preview, _, _ = rectangles(r, plan, times[1] + mpc.dt * np.arange(n + n_tail))
        objective = preview.copy()  # stable DCM (4) of the preview track, held at its end
        decay = math.exp(-r.omega_per_s * mpc.dt)
        for k in range(len(preview) - 2, -1, -1):
            objective[k] = preview[k] + decay * (objective[k + 1] - preview[k])
        objective = objective[:n]
        cost += c.beta_dcm * np.sum((dcm - objective) ** 2)
        dcm_velocity = r.omega_per_s * (dcm - zmp)
        cost += c.beta_dcm_velocity * np.sum(
            (dcm_velocity - r.omega_per_s * (objective - preview[:n])) ** 2
        )
    return float(cost)


def check_cost(name, mpc, model, state, plan, sol, rng) -> None:
    """The QP objective ½xᵀHx + gᵀx equals (38) up to a constant (at the solution and at
    two random points)."""
    p = sol.problem
    x_sol = np.concatenate([sol.inputs_xy_m[:, 0], sol.inputs_xy_m[:, 1], np.zeros(2 * mpc.m)])
    for slot, i in enumerate(sol.optimized_steps):
        x_sol[2 * mpc.n + slot] = sol.plan.steps[i].xy[0]
        x_sol[2 * mpc.n + mpc.m + slot] = sol.plan.steps[i].xy[1]
    points = [x_sol, x_sol + rng.normal(scale=0.01, size=len(x_sol))]
    points.append(x_sol + rng.normal(scale=0.01, size=len(x_sol)))
    offsets = []
    for x in points:
        qp_value = 0.5 * x @ p.H @ x + p.g @ x
        offsets.append(qp_value - objective_38(name, mpc, model, state, plan, sol, x))
    scale = max(1.0, abs(qp_value))
    assert max(offsets) - min(offsets) <= 1e-9 * scale, (sol.t_s, offsets)


# ---------------------------------------------------------------------------- closed loop
@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("plan_name", list(PLANS))
def test_every_closed_loop_solve_satisfies_constraints_stability_and_model(name, plan_name):
    """Closed-loop walk: every solve meets (24)-(31), (36), the (20) predictions and (38)."""
    mpc, final, plan, records = closed_loop(name, plan_name)
    model = zmp_model(name)
    rng = np.random.default_rng(0)
    phases = set()
    for state, given, sol in records:
        phases.add(phase(given, state.t_s))
        check_zmp_rectangles(name, sol)
        check_kinematics(name, given, sol)
        check_trajectories(name, model, state, sol)
        check_stability(name, mpc, model, state, given, sol)
        check_cost(name, mpc, model, state, given, sol, rng)
        assert sol.standing == _standing(given, state.t_s)
    expected = {"standing"} if plan_name == "standing" else {
        "standing", "first DS", "SS", "DS", "final DS", "standing again"}  # fmt: skip
    assert phases == expected
    # pass/fail of the walk: 0.7 s after its end, the DCM over the final stance midpoint
    target = plan.final_stance().midpoint_xy
    assert np.linalg.norm(final.dcm_xy_m - target) < 2e-3
    assert np.linalg.norm(final.com_xy_m - target) < 1e-2


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("plan_name", list(PLANS))
def test_next_state_is_the_plant_state_one_period_later(name, plan_name):
    """next_state equals the matched plant's measured state at t⁰ + Δt (1e-12)."""
    _, _, _, records = closed_loop(name, plan_name)
    for (_, _, sol), (following, _, _) in zip(records[:-1], records[1:], strict=True):
        measured = np.stack([following.com_xy_m, following.com_velocity_xy_mps, following.zmp_xy_m])
        np.testing.assert_allclose(sol.next_state, measured, rtol=0, atol=1e-12)


def test_closed_loop_walks_with_a_zmp_slower_than_the_pendulum():
    """λ = 2/s < ω: the closed loop walks the plant and every solve passes all checks."""
    mpc, final, plan, records = closed_loop("rhps1", "turning", lam=2.0)
    model = mpc.model
    assert model.lambda_per_s == 2.0 < robot("rhps1").omega_per_s
    rng = np.random.default_rng(1)
    for state, given, sol in records:
        check_zmp_rectangles("rhps1", sol)
        check_kinematics("rhps1", given, sol)
        check_trajectories("rhps1", model, state, sol)
        check_stability("rhps1", mpc, model, state, given, sol)
        check_cost("rhps1", mpc, model, state, given, sol, rng)
    assert np.linalg.norm(final.dcm_xy_m - plan.final_stance().midpoint_xy) < 2e-3


@pytest.mark.parametrize("tail", ["truncated", "periodic"])
def test_truncated_and_periodic_tails_satisfy_36_and_37(tail):
    """Truncated (36) and periodic (37) tails: every closed-loop solve meets its equality."""
    mpc, final, plan, records = closed_loop("rhps1", "forward", tail)
    model = zmp_model("rhps1")
    for state, given, sol in records:
        check_stability("rhps1", mpc, model, state, given, sol)
        check_zmp_rectangles("rhps1", sol)
        check_kinematics("rhps1", given, sol)
    assert np.linalg.norm(final.com_xy_m - plan.final_stance().midpoint_xy) < 5e-3


def test_predictions_match_solve_ivp_of_20():
    """Predicted CoM and ZMP samples equal solve_ivp of (20) with the delayed references."""
    r = robot("rhps1")
    model = zmp_model("rhps1")
    omega, lam, delay, dt = r.omega_per_s, model.lambda_per_s, model.delay_s, r.mpc.dt_s
    _, _, _, records = closed_loop("rhps1", "turning")
    for state, _, sol in records[12::25]:
        for axis in range(2):
            s = [state.com_xy_m[axis], state.com_velocity_xy_mps[axis], state.zmp_xy_m[axis]]
            bounds = [0.0, delay] + [delay + dt * (k + 1) for k in range(mpc_n(r))]
            refs = [state.zmp_command_xy_m[axis]] + list(sol.references_xy_m[:, axis])
            out = []
            for lo, hi, ref in zip(bounds[:-1], bounds[1:], refs, strict=True):
                ivp = scipy.integrate.solve_ivp(
                    lambda _t, x, ref=ref: [x[1], omega**2 * (x[0] - x[2]), -lam * (x[2] - ref)],
                    (lo, hi), s, method="DOP853", rtol=1e-12, atol=1e-14,
                )  # fmt: skip
                s = ivp.y[:, -1]
                out.append(s)
            out = np.array(out)
            np.testing.assert_allclose(sol.com_xy_m[:, axis], out[:, 0], rtol=0, atol=1e-9)
            np.testing.assert_allclose(sol.zmp_xy_m[:, axis], out[:, 2], rtol=0, atol=1e-9)


def mpc_n(r) -> int:
    return r.mpc.control_samples


@pytest.mark.parametrize("name", ROBOTS)
def test_internal_zmp_rows_are_the_sample_matrix(name):
    """The IS-MPC's ZMP prediction rows equal ZmpModel.sample_matrix (23)."""
    mpc = make_mpc(name)
    np.testing.assert_allclose(
        mpc.zmp_rows, zmp_model(name).sample_matrix(mpc.n, mpc.dt), rtol=0, atol=1e-12
    )


# ---------------------------------------------------------------------------- properties
def at_rest(xy, t=0.0) -> MpcState:
    xy = np.asarray(xy, dtype=float)
    return MpcState(t, xy, np.zeros(2), xy, xy)


@pytest.mark.parametrize("name", ROBOTS)
def test_standing_at_rest_at_the_midpoint_needs_no_input(name):
    """At rest at the stance midpoint: zero inputs, references and CoM at the midpoint."""
    plan = make_plan(name, "standing", x=0.3, y=-0.2, yaw=0.4)
    mid = plan.stance.midpoint_xy
    sol = make_mpc(name).solve(at_rest(mid), plan)
    n = mpc_n(robot(name))
    np.testing.assert_allclose(sol.inputs_xy_m, 0.0, atol=1e-9)
    np.testing.assert_allclose(sol.references_xy_m, np.tile(mid, (n, 1)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(sol.com_xy_m, np.tile(mid, (n + 1, 1)), rtol=0, atol=1e-9)
    assert sol.standing


def test_zero_inputs_give_the_free_response():
    """At U = 0 the equality residual is the DCM's offset from (36) of the free ZMP."""
    name = "rhps1"
    r, model = robot(name), zmp_model(name)
    mpc = make_mpc(name, tail="truncated")
    plan = make_plan(name, "standing")
    state = MpcState(0.0, np.array([0.01, -0.02]), np.array([0.05, 0.02]),
                     np.array([0.0, 0.01]), np.array([0.02, -0.01]))  # fmt: skip
    sol = mpc.solve(state, plan)
    x = np.zeros(mpc.n_var)
    p = sol.problem
    free = literal_stability(r.omega_per_s, model, mpc.dt, state, np.zeros((mpc.n, 2)), "truncated")
    dcm0 = state.com_xy_m + state.com_velocity_xy_mps / r.omega_per_s
    np.testing.assert_allclose(p.A @ x - p.b, free - dcm0, rtol=0, atol=1e-12)
    assert p.residual(x) == pytest.approx(np.max(np.abs(free - dcm0)), abs=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_warm_start_gives_the_same_answer(name):
    """The same problem solved twice (warm) and by a fresh MPC (cold) gives one answer."""
    _, _, _, records = closed_loop(name, "forward")
    state, plan, _ = records[30]
    mpc = make_mpc(name)
    first = mpc.solve(state, plan)
    second = mpc.solve(state, plan)
    np.testing.assert_allclose(second.inputs_xy_m, first.inputs_xy_m, rtol=0, atol=1e-9)
    np.testing.assert_allclose(second.plan.points_xy(), first.plan.points_xy(), rtol=0, atol=1e-9)
    cold = make_mpc(name).solve(state, plan)
    np.testing.assert_allclose(cold.inputs_xy_m, first.inputs_xy_m, rtol=0, atol=1e-9)


def rotation(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def pushed_state(name, t):
    """Plan-consistent state at t (from the closed-loop forward walk) with a CoM velocity
    push, so that ZMP and step constraints become active."""
    _, _, _, records = closed_loop(name, "forward")
    state = next(s for s, _, _ in records if abs(s.t_s - t) < 1e-9)
    return replace(state, com_velocity_xy_mps=state.com_velocity_xy_mps + [0.3, 0.1])


def test_solution_is_covariant_under_rotation_and_translation_of_the_world():
    """Rotating/translating plan and state moves the solution alike, constraints active."""
    name = "rhps1"
    t = 0.8  # single support on the right sole, left foot swinging
    plan0 = make_plan(name, "forward")
    state0 = pushed_state(name, t)
    sol0 = make_mpc(name, beta_footstep=10.0).solve(state0, plan0)  # steps adapt
    assert sol0.optimized_steps == (1, 2)  # the swing step and the next one
    assert check_zmp_rectangles(name, sol0) < 1e-8 and check_kinematics(name, plan0, sol0) < 1e-8
    angle, shift = 0.7, np.array([1.5, -0.4])
    rot = rotation(angle)
    plan1 = make_plan(name, "forward", x=shift[0], y=shift[1], yaw=angle)
    np.testing.assert_allclose(plan1.points_xy(), plan0.points_xy() @ rot.T + shift, atol=1e-12)

    def moved(v, offset=True):
        return rot @ v + (shift if offset else 0.0)

    state1 = MpcState(t, moved(state0.com_xy_m), moved(state0.com_velocity_xy_mps, False),
                      moved(state0.zmp_xy_m), moved(state0.zmp_command_xy_m))  # fmt: skip
    sol1 = make_mpc(name, beta_footstep=10.0).solve(state1, plan1)
    np.testing.assert_allclose(sol1.zmp_xy_m, sol0.zmp_xy_m @ rot.T + shift, atol=1e-7)
    np.testing.assert_allclose(sol1.com_xy_m, sol0.com_xy_m @ rot.T + shift, atol=1e-7)
    np.testing.assert_allclose(
        sol1.plan.points_xy(), sol0.plan.points_xy() @ rot.T + shift, atol=1e-7
    )


def test_external_force_solution_satisfies_40():
    """Under a known force the DCM equals (39) of the solution's ZMP by quadrature."""
    name = "rhps1"
    r, model = robot(name), zmp_model(name)
    omega, lam, delay, dt = r.omega_per_s, model.lambda_per_s, model.delay_s, r.mpc.dt_s
    mpc = make_mpc(name)
    plan = make_plan(name, "standing")
    force = ExternalForce(kappa=0.95, offset_xy_m=np.array([0.02, -0.01]), duration_s=0.3)
    state = MpcState(0.0, np.zeros(2), np.array([0.05, 0.0]), np.zeros(2), np.zeros(2))
    sol = mpc.solve(state, plan, force)
    check_zmp_rectangles(name, sol)
    inputs = np.concatenate([sol.inputs_xy_m, tail_inputs(mpc, plan, 0.0)])
    kinks = [delay + k * dt for k in range(len(inputs) + 1)] + [force.duration_s]
    bar0 = zmp_bar0(model, state)
    dcm0 = state.com_xy_m + state.com_velocity_xy_mps / omega
    for axis in range(2):
        x0, xs, u = state.zmp_xy_m[axis], state.zmp_command_xy_m[axis], inputs[:, axis]

        def zmp(s, x0=x0, xs=xs, u=u, axis=axis):
            if s < delay:
                return xs + (x0 - xs) * math.exp(-lam * s)
            since = s - delay - dt * np.arange(len(u))
            return bar0[axis] + np.sum(np.where(since > 0, u * (1 - np.exp(-lam * since)), 0.0))

        def integral(f, lo, hi):
            edges = [lo] + sorted(k for k in kinks if lo < k < hi) + [hi]
            return sum(
                scipy.integrate.quad(lambda s: omega * f(s) * math.exp(-omega * s), a, b,
                                     epsabs=1e-14, epsrel=1e-12)[0]
                for a, b in zip(edges[:-1], edges[1:], strict=True)
            )  # fmt: skip

        def disturbed(s, axis=axis):
            return force.kappa * zmp(s) - force.offset_xy_m[axis]

        d = force.duration_s
        rhs = integral(disturbed, 0.0, math.inf) - integral(disturbed, d, math.inf)
        rhs += integral(zmp, d, math.inf)
        assert abs(dcm0[axis] - rhs) <= 1e-8


def test_instantaneous_model_references_satisfy_4():
    """Instantaneous model, x_z^0 ≠ x_z^*: the references satisfy (4) (regression)."""
    name = "rhps1"
    r = robot(name)
    mpc = make_mpc(name, tail="truncated", model=ZmpModel.instantaneous())
    plan = make_plan(name, "standing")
    state = MpcState(0.0, np.zeros(2), np.array([0.03, -0.02]), np.array([0.01, 0.0]),
                     np.array([-0.01, 0.02]))  # fmt: skip
    sol = mpc.solve(state, plan)
    check_trajectories(name, ZmpModel.instantaneous(), state, sol)
    refs = sol.references_xy_m
    decay = math.exp(-r.omega_per_s * mpc.dt)
    stable = refs[-1].copy()
    for k in range(len(refs) - 1, -1, -1):
        stable = refs[k] + decay * (stable - refs[k])
    dcm0 = state.com_xy_m + state.com_velocity_xy_mps / r.omega_per_s
    np.testing.assert_allclose(dcm0, stable, rtol=0, atol=1e-8)


def push_before_the_closing_step():
    """Forward walk at t = 3.7 s (single support on the last advancing step, the closing
    step still in the air) with a 0.15 m/s lateral push towards the support side (0.2 m/s
    is already infeasible with the paper's sliding rectangles)."""
    _, _, _, records = closed_loop("rhps1", "forward")
    state, plan, _ = next(r for r in records if abs(r[0].t_s - 3.7) < 1e-9)
    pushed = replace(state, com_velocity_xy_mps=state.com_velocity_xy_mps + [0.0, 0.15])
    return pushed, plan, make_mpc("rhps1").solve(pushed, plan)


def test_push_before_the_closing_step_moves_it_and_keeps_stability():
    """A push moves the closing step within its box; (36) and predictions still hold."""
    state, plan, sol = push_before_the_closing_step()
    last = len(plan.steps) - 1
    assert last in sol.optimized_steps
    moved = sol.plan.steps[last].xy - plan.steps[last].xy
    assert moved[1] > 1e-3  # towards the push
    check_kinematics("rhps1", plan, sol)
    check_trajectories("rhps1", zmp_model("rhps1"), state, sol)
    check_stability("rhps1", make_mpc("rhps1"), zmp_model("rhps1"), state, plan, sol)


def test_zmp_stays_in_the_rectangles_and_support_of_the_optimized_final_stance():
    """After the closing step moves, the ZMP stays in the optimized plan's rectangles."""
    from closedloop_walking.core.support_polygon import distance_outside_polygon, support_polygon

    _, _, sol = push_before_the_closing_step()
    feet = robot("rhps1").feet
    outside = [
        distance_outside_polygon(z, support_polygon(
            [c.pose for c in sol.plan.contacts_at(t)], feet.sole_length_m, feet.sole_width_m))
        for t, z in zip(sol.sample_times_s[1:], sol.zmp_xy_m[1:], strict=True)
    ]  # fmt: skip
    check_zmp_rectangles("rhps1", sol)
    assert max(outside) <= TOL


# ---------------------------------------------------------------------------- bad input
class _Spy:
    """A QP stand-in that records calls."""

    def __init__(self):
        self.calls = 0

    def solve(self, problem, name="QP"):
        self.calls += 1
        raise AssertionError("the QP must not be called on bad input")


@pytest.mark.parametrize("field", ["t_s", "com_xy_m", "com_velocity_xy_mps", "zmp_xy_m",
                                   "zmp_command_xy_m"])  # fmt: skip
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_state_is_refused_before_any_qp(field, bad):
    """NaN/±inf in any MpcState field → InvalidInputError; the QP is never called."""
    mpc = make_mpc("rhps1")
    spy = _Spy()
    mpc._qp = spy
    state = at_rest(make_plan("rhps1", "forward").stance.midpoint_xy)
    value = bad if field == "t_s" else np.array([0.0, bad])
    with pytest.raises(InvalidInputError):
        mpc.solve(replace(state, **{field: value}), make_plan("rhps1", "forward"))
    assert spy.calls == 0


def test_wrongly_shaped_state_is_refused_as_invalid_input():
    """A CoM of shape (3,) → InvalidInputError, and the QP is never called."""
    mpc = make_mpc("rhps1")
    spy = _Spy()
    mpc._qp = spy
    plan = make_plan("rhps1", "standing")
    state = replace(at_rest(plan.stance.midpoint_xy), com_xy_m=np.zeros(3))
    with pytest.raises(InvalidInputError):
        mpc.solve(state, plan)
    assert spy.calls == 0


def test_non_finite_footstep_is_refused_before_any_qp():
    """A NaN footstep position → InvalidInputError, and the QP is never called."""
    mpc = make_mpc("rhps1")
    spy = _Spy()
    mpc._qp = spy
    plan = make_plan("rhps1", "forward")
    plan = plan.with_step_positions(2, np.array([math.nan, 0.1]))
    with pytest.raises(InvalidInputError):
        mpc.solve(at_rest(plan.stance.midpoint_xy), plan)
    assert spy.calls == 0


def test_infeasible_problem_raises_with_a_replayable_problem(tmp_path):
    """Infeasible: the error's problem saves, loads equal, re-fails; the MPC recovers."""
    name = "rhps1"
    mpc = make_mpc(name)
    plan = make_plan(name, "standing")
    mid = plan.stance.midpoint_xy
    bad = MpcState(0.0, mid + [0.5, 0.0], np.zeros(2), mid, mid)
    with pytest.raises(InfeasibleQpError) as info:
        mpc.solve(bad, plan)
    error = info.value
    assert error.residual > 0.1 and "IS-MPC" in str(error)
    path = tmp_path / "infeasible_standing.npz"
    error.problem.save(path)
    loaded = QpProblem.load(path)
    for key in ("H", "g", "A", "b", "C", "l", "u"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(error.problem, key))
    with pytest.raises(InfeasibleQpError) as replay:
        DenseQp(mpc.n_var, 2, len(loaded.l)).solve(loaded)
    assert replay.value.status == error.status == "PROXQP_PRIMAL_INFEASIBLE"
    assert replay.value.residual == pytest.approx(error.residual, rel=1e-6)
    recovered = mpc.solve(at_rest(mid + [0.01, 0.0]), plan)
    fresh = make_mpc(name).solve(at_rest(mid + [0.01, 0.0]), plan)
    np.testing.assert_allclose(recovered.inputs_xy_m, fresh.inputs_xy_m, rtol=0, atol=1e-9)


# ---------------------------------------------------------------------------- DenseQp
def test_dense_qp_equality_constrained_least_squares():
    """DenseQp on equality-constrained least squares equals the analytic/KKT solution."""
    a = np.array([0.3, -0.2, 0.5, 1.0])
    n = len(a)
    problem = QpProblem(np.eye(n), -a, np.ones((1, n)), np.array([1.0]), np.zeros((0, n)),
                        np.zeros(0), np.zeros(0))  # fmt: skip
    x = DenseQp(n, 1, 0).solve(problem)
    np.testing.assert_allclose(x, a - (a.sum() - 1.0) / n, rtol=0, atol=1e-9)
    assert problem.residual(x) <= 1e-9
    rng = np.random.default_rng(3)
    m = rng.normal(size=(n, n))
    h, g = m @ m.T + np.eye(n), rng.normal(size=n)
    a_eq, b_eq = rng.normal(size=(2, n)), rng.normal(size=2)
    kkt = np.block([[h, a_eq.T], [a_eq, np.zeros((2, 2))]])
    expected = np.linalg.solve(kkt, np.concatenate([-g, b_eq]))[:n]
    x = DenseQp(n, 2, 0).solve(QpProblem(h, g, a_eq, b_eq, np.zeros((0, n)), np.zeros(0),
                                         np.zeros(0)))  # fmt: skip
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-9)


def test_dense_qp_box_with_an_active_bound():
    """DenseQp with box bounds equals the clip / the KKT solution with the active bound."""
    a = np.array([0.5, -2.0, 0.1])
    lower, upper = np.array([-1.0, -1.0, -1.0]), np.array([0.2, 1.0, 1.0])
    box = QpProblem(np.eye(3), -a, np.zeros((0, 3)), np.zeros(0), np.eye(3), lower, upper)
    np.testing.assert_allclose(DenseQp(3, 0, 3).solve(box), np.clip(a, lower, upper), atol=1e-9)
    h = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([-2.0, -1.0])  # unconstrained optimum (0.857, 0.571)
    x = DenseQp(2, 0, 1).solve(
        QpProblem(
            h,
            g,
            np.zeros((0, 2)),
            np.zeros(0),
            np.array([[1.0, 0.0]]),
            np.array([-10.0]),
            np.array([0.5]),
        )  # fmt: skip
    )
    # x_0 = 0.5 active: minimise over x_1: h11 x_1 + h10 0.5 + g_1 = 0
    np.testing.assert_allclose(x, [0.5, (1.0 - 0.5 * 0.5) / 1.0], rtol=0, atol=1e-9)


def test_dense_qp_warm_start_follows_changing_problems():
    """The warm-started DenseQp solves a sequence of different problems exactly."""
    rng = np.random.default_rng(4)
    warm = DenseQp(3, 0, 3)
    for _ in range(5):
        a = rng.normal(size=3)
        p = QpProblem(np.eye(3), -a, np.zeros((0, 3)), np.zeros(0), np.eye(3),
                      -0.5 * np.ones(3), 0.5 * np.ones(3))  # fmt: skip
        np.testing.assert_allclose(warm.solve(p), np.clip(a, -0.5, 0.5), atol=1e-9)


def test_dense_qp_contradictory_equalities_raise():
    """Contradictory equalities → InfeasibleQpError carrying the problem."""
    p = QpProblem(np.eye(2), np.zeros(2), np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([0.0, 1.0]),
                  np.zeros((0, 2)), np.zeros(0), np.zeros(0))  # fmt: skip
    with pytest.raises(InfeasibleQpError) as info:
        DenseQp(2, 2, 0).solve(p)
    assert info.value.problem is p and info.value.residual >= 0.4


def test_qp_problem_residual_is_the_largest_violation():
    """QpProblem.residual is the largest equality or bound violation."""
    p = QpProblem(np.eye(2), np.zeros(2), np.array([[1.0, 1.0]]), np.array([1.0]),
                  np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([0.0, -1.0]),
                  np.array([0.4, 1.0]))  # fmt: skip
    assert p.residual(np.array([0.4, 0.6])) == 0.0
    assert p.residual(np.array([0.6, 0.4])) == pytest.approx(0.2)  # x_0 above 0.4
    assert p.residual(np.array([-0.5, 0.5])) == pytest.approx(1.0)  # equality off by 1
    assert p.residual(np.array([0.0, 3.0])) == pytest.approx(2.0)


def _standing(plan, t_s) -> bool:
    """Standing phase of Sec. III-B: empty plan, before the walk starts, after it ended."""
    return not plan.steps or t_s >= plan.end_s or (plan.starts_from_stance and t_s < plan.start_s)


def test_an_infeasible_update_relaxed_keeps_the_zmp_inside_and_pushes_it_towards_the_dcm():
    """The CoM 0.5 m ahead of a standing robot: no ZMP inside the soles meets (36). Relaxed,
    the update returns a slack on (36) as small as the soles allow, its ZMP predictions stay
    inside the rectangles (26), and the ZMP goes to the front edge, towards the DCM (the
    best it can do); a feasible state is solved as before, with no slack."""
    name = "rhps1"
    mpc = make_mpc(name)
    mpc.relax_when_infeasible = True
    plan = make_plan(name, "standing")
    mid = plan.stance.midpoint_xy
    sol = mpc.solve(MpcState(0.0, mid + [0.5, 0.0], np.zeros(2), mid, mid), plan)
    assert sol.stability_slack is not None and np.abs(sol.stability_slack[0]) > 0.1
    assert check_zmp_rectangles(name, sol) < 1e-6
    front = mid[0] + 0.5 * robot(name).feet.zmp_rect_x_m
    assert sol.zmp_xy_m[-1, 0] == pytest.approx(front, abs=1e-3)
    easy = mpc.solve(at_rest(mid + [0.01, 0.0]), plan)
    assert easy.stability_slack is None
    np.testing.assert_allclose(
        easy.inputs_xy_m,
        make_mpc(name).solve(at_rest(mid + [0.01, 0.0]), plan).inputs_xy_m,
        atol=1e-9,
    )
