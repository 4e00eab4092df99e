"""Velocity-command footstep planner: reached velocity, (29)-(31), (48), clamping, start, stop
and the replanning rule, under perfect execution (each update walks the previous plan)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footstep_planner import (
    DEFAULT_START_DELAY_S,
    STOP_SETTLED_M,
    FootstepPlanner,
    PlannerOutput,
    VelocityCommand,
    pose_in_frame,
)
from closedloop_walking.core.footsteps import (
    Foot,
    Footstep,
    FootstepPlan,
    SolePose,
    Stance,
    mean_angle,
)
from closedloop_walking.core.zmp_constraints import kinematic_bounds, rectangle_axes

ROBOT = load_robot_config("jvrc1")
STEPS = ROBOT.steps
T_P = ROBOT.mpc.preview_horizon_s
DT_S = ROBOT.mpc.dt_s
PERIOD_S = STEPS.nominal_step_s
L = STEPS.lateral_offset_m
STANCE = Stance(left=SolePose(0.3, 0.5 + 0.5 * L, 0.0), right=SolePose(0.3, 0.5 - 0.5 * L, 0.0))
ZERO = VelocityCommand()
FORWARD = VelocityCommand(0.2, 0.0, 0.0)


def make_planner(steps=STEPS) -> FootstepPlanner:
    return FootstepPlanner(steps, T_P)


# ---------------------------------------------------------------------- plan inspection
def touchdown_s(plan: FootstepPlan, i: int) -> float:
    """When step i touches down: t_s^{i-1} (step 0 is on the ground from the start)."""
    return -math.inf if i == 0 else plan.steps[i - 1].t_s_s


def last_landed(plan: FootstepPlan, t_s: float) -> int:
    return max(i for i in range(len(plan.steps)) if touchdown_s(plan, i) <= t_s)


def latest_soles(plan: FootstepPlan, t_s: float) -> dict[Foot, SolePose]:
    """The latest sole of each foot on the ground at or before ``t_s``."""
    soles = {Foot.LEFT: plan.stance.left, Foot.RIGHT: plan.stance.right}
    for i, step in enumerate(plan.steps):
        if touchdown_s(plan, i) <= t_s:
            soles[step.foot] = step.pose
    return soles


def swinging_step(plan: FootstepPlan, t_s: float) -> Footstep | None:
    """The step being swung to at ``t_s`` (single support on the latest landed step)."""
    if not plan.steps:
        return None
    j = last_landed(plan, t_s)
    if j + 1 < len(plan.steps) and t_s >= plan.steps[j].t_ds_s:
        return plan.steps[j + 1]
    return None


def live_steps(plan: FootstepPlan, t_s: float) -> tuple[Footstep, ...]:
    """p_f^{-1} (unless from stance), the landed support and the swinging step at ``t_s``."""
    j = last_landed(plan, t_s)
    end = j + 2 if swinging_step(plan, t_s) is not None else j + 1
    first = 0 if (plan.starts_from_stance and j == 0) else max(j - 1, 0)
    return plan.steps[first:end]


def kinematic_violations(plan: FootstepPlan, steps=STEPS) -> list[str]:
    """Consecutive steps outside the box of (29)-(31) (recomputed in the previous sole's frame
    with ``kinematic_bounds``) or beyond the yaw limit."""
    found = []
    for i in range(1, len(plan.steps)):
        prev, step = plan.steps[i - 1], plan.steps[i]
        lower, upper = kinematic_bounds(prev.foot, steps.box_x_m, steps.box_y_m, L)
        local = rectangle_axes(prev.pose.yaw_rad)[0] @ (step.xy - prev.xy)
        if np.any(local < lower) or np.any(local > upper):
            found.append(f"step {i}: {local} outside [{lower}, {upper}]")
        dyaw = math.remainder(step.pose.yaw_rad - prev.pose.yaw_rad, 2.0 * math.pi)
        if abs(dyaw) > steps.max_yaw_rad:
            found.append(f"step {i}: yaw change {dyaw:.3f} rad")
    return found


def duration_violations(plan: FootstepPlan, steps=STEPS, tol=1e-9) -> list[str]:
    """Phases outside (48): double support, single support and whole step of each step."""
    found = []

    def check(name, value, low, high):
        if not (low - tol <= value <= high + tol):
            found.append(f"{name} = {value:.4f} s outside [{low}, {high}]")

    for i, step in enumerate(plan.steps):
        check(f"SS {i}", step.t_s_s - step.t_ds_s, steps.single_support_min_s,
              steps.single_support_max_s)  # fmt: skip
        start = plan.start_s if plan.starts_from_stance and i == 0 else touchdown_s(plan, i)
        if math.isfinite(start):
            check(f"DS {i}", step.t_ds_s - start, steps.double_support_min_s,
                  steps.double_support_max_s)  # fmt: skip
        if i >= 1:
            check(f"step {i}", step.t_s_s - start, steps.step_min_s, steps.step_max_s)
    return found


def revalidated(plan: FootstepPlan) -> FootstepPlan:
    """The plan rebuilt field by field, so that FootstepPlan's own checks run again."""
    return FootstepPlan(
        plan.stance, plan.start_s, plan.steps, plan.ends_standing, plan.starts_from_stance
    )


def assert_update_invariants(t_s: float, previous: FootstepPlan, plan: FootstepPlan, steps=STEPS):
    """Everything a planner output must satisfy, whatever the command."""
    assert revalidated(plan) == plan
    assert kinematic_violations(plan, steps) == []
    assert duration_violations(plan, steps) == []
    if plan.steps and not plan.ends_standing:  # walking: the plan covers T_p
        assert plan.steps[-1].t_s_s >= t_s + T_P - 1e-9  # the planner's time tolerance
    if plan.steps and not plan.starts_from_stance:  # trimmed: nothing older than p_f^{-1}
        assert plan.steps[0].t_s_s <= t_s + 1e-9
        assert len(plan.steps) <= 2 or plan.steps[1].t_s_s > t_s - 1e-9
    # replanning rule: landed and swinging contacts are kept bit for bit (a phase time within
    # the planner's tolerance of 1e-9 s after t_s counts as reached)
    t_s = t_s + 1e-9
    assert latest_soles(plan, t_s) == latest_soles(previous, t_s)
    previous_ended = previous.ends_standing and t_s >= previous.end_s  # standing again
    if plan.steps and previous.steps and not previous_ended:
        live = live_steps(previous, t_s)
        assert plan.steps[: len(live)] == live
    swinging = swinging_step(previous, t_s)
    if swinging is not None:
        assert swinging_step(plan, t_s) == swinging


def simulate(commands, duration_s, planner=None, plan=None, t0_s=0.0, steps=STEPS):
    """Perfect execution: update every Δt with the previous plan; check every output.

    ``commands`` maps the time [s] to a command. Returns (t, output) per tick.
    """
    planner = planner or make_planner(steps)
    plan = plan if plan is not None else FootstepPlan.standing(STANCE)
    records = []
    for k in range(round(duration_s / DT_S) + 1):
        t_s = t0_s + k * DT_S
        out = planner.update(t_s, plan, commands(t_s))
        assert isinstance(out, PlannerOutput)
        assert_update_invariants(t_s, plan, out.plan, steps)
        records.append((t_s, out))
        plan = out.plan
    return records


def midpoint_and_heading(plan: FootstepPlan, t_s: float) -> tuple[np.ndarray, float]:
    soles = latest_soles(plan, t_s)
    left, right = soles[Foot.LEFT], soles[Foot.RIGHT]
    return 0.5 * (left.xy + right.xy), mean_angle(left.yaw_rad, right.yaw_rad)


def average_velocity(records, window_s: float) -> np.ndarray:
    """(v_x, v_y, ω_z) of the stance soles' midpoint over the last ``window_s``, the linear
    part accumulated in the heading frame of each previous sample."""
    t_end = records[-1][0]
    samples = [midpoint_and_heading(out.plan, t) for t, out in records if t >= t_end - window_s]
    total = np.zeros(3)
    for (p0, h0), (p1, h1) in zip(samples[:-1], samples[1:], strict=True):
        total[:2] += rectangle_axes(h0)[0] @ (p1 - p0)
        total[2] += math.remainder(h1 - h0, 2.0 * math.pi)
    return total / window_s


# ---------------------------------------------------------------------- velocity tracking
@pytest.mark.parametrize(
    "command",
    [
        VelocityCommand(0.2, 0.0, 0.0),
        VelocityCommand(0.0, 0.05, 0.0),
        VelocityCommand(0.0, 0.0, 0.3),
        VelocityCommand(0.2, 0.05, 0.3),
        VelocityCommand(-0.1, -0.05, -0.2),
    ],
    ids=["forward", "lateral", "turning", "combined", "backward-right"],
)
def test_commanded_average_velocity_is_reached_within_10_percent(command):
    records = simulate(lambda t: command, 20.0)
    measured = average_velocity(records, 10.0)
    wanted = np.array([command.vx_mps, command.vy_mps, command.wz_radps])
    for axis in range(3):
        if wanted[axis] == 0.0:
            assert abs(measured[axis]) <= 0.01, (axis, measured)
        else:
            assert abs(measured[axis] - wanted[axis]) <= 0.1 * abs(wanted[axis]), (axis, measured)
    assert all(out.command_used == command and not out.clamped for _, out in records)


def test_velocity_measure_detects_a_wrong_speed():
    """The measurement is sharp enough to fail: half the command is far outside 10 %."""
    records = simulate(lambda t: VelocityCommand(0.1, 0.0, 0.0), 20.0)
    assert abs(average_velocity(records, 10.0)[0] - 0.2) > 0.02


def test_constant_command_replans_its_own_steps_bit_for_bit():
    records = simulate(lambda t: VelocityCommand(0.15, 0.03, 0.2), 6.0)
    for (_, before), (_, after) in zip(records[:-1], records[1:], strict=True):
        old, new = before.plan.steps, after.plan.steps
        shift = next(i for i, step in enumerate(old) if step == new[0])
        overlap = min(len(old) - shift, len(new))
        assert new[:overlap] == old[shift : shift + overlap]


# ---------------------------------------------------------------------- limits
def test_checkers_report_violations():
    """The kinematic and duration checks used above can fail."""
    steps = (
        Footstep(Foot.RIGHT, STANCE.right, 0.2, 0.9),
        Footstep(Foot.LEFT, SolePose(0.3, 0.5 + 0.5 * L + 0.3, 0.6), 0.95, 1.1),  # wide, yawed
        Footstep(Foot.RIGHT, SolePose(0.3, 0.5 + 0.5 * L + 0.4, 0.6), 1.3, 2.0),  # crossed
    )
    plan = FootstepPlan(STANCE, 0.0, steps, ends_standing=False)
    kinematic = kinematic_violations(plan)
    assert len(kinematic) == 3 and "yaw" in kinematic[1]
    durations = duration_violations(plan)
    assert any(v.startswith("DS 1") for v in durations)
    assert any(v.startswith("SS 1") for v in durations)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_huge_command_is_clamped_and_reported(sign):
    huge = VelocityCommand(sign * 1e6, sign * 1e6, sign * 1e6)
    records = simulate(lambda t: huge, 12.0)  # every step checked against (29)-(31), (48)
    for _, out in records:
        used = out.command_used
        assert out.clamped
        assert abs(used.vx_mps) <= STEPS.max_vx_mps
        assert abs(used.vy_mps) <= STEPS.max_vy_mps
        assert abs(used.wz_radps) <= STEPS.max_wz_radps
        assert np.sign([used.vx_mps, used.vy_mps, used.wz_radps]).tolist() == [sign] * 3
        assert len(out.reasons) == 3
        for name in ("vx_mps", "vy_mps", "wz_radps"):
            assert any(
                reason.startswith(f"{name}={sign * 1e6:g} clamped") for reason in out.reasons
            )
    measured = average_velocity(records, 10.0)
    used = records[-1][1].command_used
    np.testing.assert_allclose(measured, [used.vx_mps, used.vy_mps, used.wz_radps], rtol=0.1)


def test_command_within_limits_is_not_clamped():
    out = make_planner().update(0.0, FootstepPlan.standing(STANCE), FORWARD)
    assert (out.clamped, out.command_used, out.reasons) == (False, FORWARD, ())


def test_clamp_to_the_step_box_when_the_robot_limits_are_wider():
    """Velocity ranges wider than the box allows: the box and the yaw limit bind."""
    wide = replace(STEPS, max_vx_mps=5.0, max_vy_mps=5.0, max_wz_radps=5.0)
    planner = make_planner(wide)
    used, reasons = planner.limit(VelocityCommand(5.0, 5.0, 5.0))
    turn = STEPS.max_yaw_rad
    assert used.wz_radps == pytest.approx(turn / PERIOD_S)
    room_x = 0.5 * STEPS.box_x_m - 0.5 * L * math.sin(turn)
    room_y = 0.5 * STEPS.box_y_m - 0.5 * L * (1.0 - math.cos(turn))
    assert used.vx_mps == pytest.approx(room_x / PERIOD_S)
    assert used.vy_mps == pytest.approx(room_y / PERIOD_S)
    assert [r.split(" (limit of ")[1] for r in reasons] == [
        "steps.max_yaw_rad per nominal step)",
        "steps.box_x_m)",
        "steps.box_y_m)",
    ]
    simulate(lambda t: VelocityCommand(5.0, 5.0, 5.0), 6.0, planner=planner, steps=wide)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_becomes_a_reported_stop(bad):
    walking = simulate(lambda t: FORWARD, 3.0)
    t_s, plan = walking[-1][0] + DT_S, walking[-1][1].plan
    out = make_planner().update(t_s, plan, VelocityCommand(0.1, 0.0, bad))
    assert out.command_used == ZERO and out.clamped
    assert len(out.reasons) == 1 and "non-finite" in out.reasons[0]
    assert f"wz_radps={bad}" in out.reasons[0]
    assert out.plan.ends_standing
    assert_update_invariants(t_s, plan, out.plan)
    standing = FootstepPlan.standing(STANCE)
    assert make_planner().update(0.0, standing, VelocityCommand(bad, 0.0, 0.0)).plan is standing


def test_bad_time_or_stale_plan_is_an_error():
    planner = make_planner()
    with pytest.raises(InvalidInputError, match="not finite"):
        planner.update(math.nan, FootstepPlan.standing(STANCE), FORWARD)
    plan = planner.update(0.0, FootstepPlan.standing(STANCE), FORWARD).plan
    with pytest.raises(InvalidInputError, match="walking plan ended"):
        planner.update(plan.steps[-1].t_s_s, plan, FORWARD)
    with pytest.raises(ValueError, match="preview_horizon_s"):
        FootstepPlanner(STEPS, 0.0)


# ---------------------------------------------------------------------- start
@pytest.mark.parametrize(
    ("command", "first_swing"),
    [
        (VelocityCommand(0.2, 0.0, 0.0), Foot.LEFT),
        (VelocityCommand(0.0, 0.05, 0.0), Foot.LEFT),
        (VelocityCommand(0.0, -0.05, 0.0), Foot.RIGHT),
        (VelocityCommand(0.0, 0.0, 0.3), Foot.LEFT),
        (VelocityCommand(0.1, 0.0, -0.3), Foot.RIGHT),
        (VelocityCommand(0.1, -0.05, 0.3), Foot.RIGHT),  # v_y decides over ω_z
    ],
)
def test_start_from_standing(command, first_swing):
    t0 = 1.25
    plan = make_planner().update(t0, FootstepPlan.standing(STANCE), command).plan
    support = plan.steps[0]
    start_s = t0 + DEFAULT_START_DELAY_S
    assert plan.starts_from_stance and not plan.ends_standing and plan.start_s == start_s
    assert support.foot is first_swing.other and support.pose == STANCE.sole(support.foot)
    assert support.t_ds_s - start_s == pytest.approx(STEPS.nominal_double_support_s)
    assert plan.steps[1].foot is first_swing
    times = np.array([t0, start_s, support.t_ds_s])  # standing, then the DS to the support
    centres = plan.zmp_track(times)[0] @ plan.points_xy()
    np.testing.assert_allclose(centres[:2], [STANCE.midpoint_xy] * 2, atol=1e-15)
    np.testing.assert_allclose(centres[2], support.xy, atol=1e-15)
    assert {c.foot for c in plan.contacts_at(support.t_ds_s - 1e-6)} == {Foot.LEFT, Foot.RIGHT}
    assert [c.foot for c in plan.contacts_at(support.t_ds_s)] == [support.foot]
    assert kinematic_violations(plan) == [] and duration_violations(plan) == []


def test_start_delay_is_a_parameter():
    planner = FootstepPlanner(STEPS, T_P, start_delay_s=0.0)
    plan = planner.update(2.0, FootstepPlan.standing(STANCE), FORWARD).plan
    assert plan.start_s == 2.0
    with pytest.raises(ValueError, match="start_delay_s"):
        FootstepPlanner(STEPS, T_P, start_delay_s=-0.1)


def test_zero_commands_while_standing_keep_the_standing_plan():
    standing = FootstepPlan.standing(STANCE)
    records = simulate(lambda t: ZERO, 2.0, plan=standing)
    assert all(out.plan is standing and not out.clamped and not out.reasons for _, out in records)


@pytest.mark.parametrize("when", ["start delay", "first double support"])
def test_zero_command_before_the_first_swing_cancels_the_start(when):
    planner = make_planner()
    plan = planner.update(0.0, FootstepPlan.standing(STANCE), FORWARD).plan
    t_s = DT_S if when == "start delay" else plan.start_s + DT_S
    assert t_s < plan.steps[0].t_ds_s
    assert planner.update(t_s, plan, ZERO).plan == FootstepPlan.standing(STANCE)


# ---------------------------------------------------------------------- stop
@pytest.mark.parametrize("command", [FORWARD, VelocityCommand(0.1, 0.05, 0.3)])
@pytest.mark.parametrize("phase_s", [0.0, 0.1, 0.3, 0.55, 0.8])
def test_stop_ends_standing_side_by_side(command, phase_s):
    t_zero = 4.0 * PERIOD_S + phase_s  # the zero command arrives at various phases of a step
    records = simulate(lambda t: command if t < t_zero - 1e-9 else ZERO, t_zero + 4.0)
    after = [(t, out.plan) for t, out in records if t >= t_zero - 1e-9]
    touchdowns = sum(
        latest_soles(p1, t1) != latest_soles(p0, t0)
        for (t0, p0), (t1, p1) in zip(after[:-1], after[1:], strict=True)
    )
    assert touchdowns <= 2
    standing_t = next(t for t, plan in after if plan.is_standing_plan)
    assert standing_t <= t_zero + 2.0 * PERIOD_S + DT_S
    assert all(plan.ends_standing for _, plan in after)
    final = after[-1][1]
    assert final.is_standing_plan and all(p is final for t, p in after if t >= standing_t + DT_S)
    x, y, yaw = pose_in_frame(final.stance.right, final.stance.left)
    assert abs(x) < 1e-9 and abs(y + L) < 1e-9 and abs(yaw) < 1e-9


@pytest.mark.parametrize(("moved", "another"), [(0.6, False), (1.5, True)])
def test_a_closing_step_the_solver_moved_is_followed_by_another(moved, another):
    """The feasibility solver moves the first closing step to catch a pushed DCM: as it
    leaves the ground, the second closing step is dropped if the first is still beside its
    predecessor to STOP_SETTLED_M; if not, the stop goes on beside the moved sole and ends
    once a closing step leaves the ground where it was planned. ``moved``: how far the solver
    moved it, in STOP_SETTLED_M."""
    moved_m = moved * STOP_SETTLED_M
    planner = make_planner()
    records = simulate(lambda t: FORWARD if t < 3.0 else ZERO, 3.0 + DT_S, planner)
    plan = records[-1][1].plan
    assert plan.ends_standing
    first, second = plan.steps[-2:]  # the two closing steps
    moved = replace(first, pose=replace(first.pose, x_m=first.pose.x_m + moved_m))
    executed = replace(plan, steps=plan.steps[:-2] + (moved, second))
    lift_off_s = plan.steps[-3].t_ds_s  # the first closing step starts its swing
    out = planner.update(lift_off_s + DT_S, executed, ZERO).plan
    assert_update_invariants(lift_off_s + DT_S, executed, out)
    assert out.ends_standing and moved in out.steps
    i = out.steps.index(moved)
    if not another:
        assert i == len(out.steps) - 1
        return
    after = out.steps[i + 1]  # beside the moved sole, then the rule again
    x, y, yaw = pose_in_frame(after.pose, moved.pose)
    assert after.foot is moved.foot.other
    assert abs(x) < 1e-9 and abs(abs(y) - L) < 1e-9 and abs(yaw) < 1e-9
    t_s = moved.t_ds_s + DT_S  # that one leaves the ground, where it was planned: settled
    final = planner.update(t_s, out, ZERO).plan
    assert_update_invariants(t_s, out, final)
    assert final.steps[-1] == after and final.final_stance().sole(moved.foot) == moved.pose


def test_command_during_a_committed_stop_starts_again_from_standing():
    planner = make_planner()
    records = simulate(lambda t: FORWARD if t < 3.0 else ZERO, 3.0 + 0.5 * PERIOD_S, planner)
    t_s, plan = records[-1][0], records[-1][1].plan
    while swinging_step(plan, t_s) != plan.steps[-1]:  # until the closing swing starts
        t_s += DT_S
        plan = planner.update(t_s, plan, ZERO).plan
    t_s += DT_S
    out = planner.update(t_s, plan, FORWARD)
    assert out.plan.steps == plan.steps and out.plan.ends_standing
    assert not out.clamped and "stop committed" in out.reasons[0]
    end_s = plan.end_s
    while not out.plan.starts_from_stance:
        previous = out.plan
        t_s += DT_S
        out = planner.update(t_s, previous, FORWARD)
        assert_update_invariants(t_s, previous, out.plan)
    assert t_s - DT_S < end_s <= t_s and out.plan.start_s == t_s + DEFAULT_START_DELAY_S
    assert out.plan.stance == plan.final_stance()


def test_a_new_command_before_the_closing_swing_resumes_walking():
    planner = make_planner()
    records = simulate(lambda t: FORWARD if t < 3.0 else ZERO, 3.0, planner)
    t_s, plan = records[-1][0] + DT_S, records[-1][1].plan
    assert plan.ends_standing and swinging_step(plan, t_s) != plan.steps[-1]
    out = planner.update(t_s, plan, VelocityCommand(0.0, 0.05, 0.0))
    assert not out.plan.ends_standing and out.reasons == ()


# ---------------------------------------------------------------------- replanning
def test_random_command_changes_keep_every_invariant():
    """Commands switching at random times between walking, zero, huge and NaN values."""
    rng = np.random.default_rng(7)
    switches, commands, t = [], [], 0.0
    while t < 60.0:
        switches.append(t)
        kind = rng.choice(["walk", "zero", "huge", "nan"], p=[0.55, 0.3, 0.1, 0.05])
        if kind == "walk":
            scale = np.array([STEPS.max_vx_mps, STEPS.max_vy_mps, STEPS.max_wz_radps])
            commands.append(VelocityCommand(*(rng.uniform(-1.5, 1.5, 3) * scale)))
        else:
            value = {"zero": 0.0, "huge": 1e6, "nan": math.nan}[kind]
            commands.append(VelocityCommand(value, -value, value))
        t += float(rng.uniform(0.1, 2.5))
    records = simulate(lambda t: commands[np.searchsorted(switches, t, side="right") - 1], 60.0)
    kinds = {(out.plan.is_standing_plan, out.plan.ends_standing) for _, out in records}
    assert kinds == {(True, True), (False, True), (False, False)}  # stood, stopped, walked


def test_same_inputs_give_the_same_outputs():
    command = VelocityCommand(0.12, -0.03, 0.25)
    first = simulate(lambda t: command, 5.0)
    second = simulate(lambda t: command, 5.0)
    assert [out for _, out in first] == [out for _, out in second]
