"""Footstep plan: ZMP track weights (27)-(28), contacts and phases of Fig. 5."""

import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from closedloop_walking.core.footsteps import (
    Foot,
    Footstep,
    FootstepPlan,
    PlanError,
    SoleContact,
    SolePose,
    Stance,
)

LEFT0 = SolePose(0.0, 0.1, 0.0)
RIGHT0 = SolePose(0.0, -0.1, 0.0)
STANCE = Stance(left=LEFT0, right=RIGHT0)
START_S = 1.0


def four_step_plan() -> FootstepPlan:
    """Right stance sole, left, right, then the left closing step beside it.

    Phases: DS [1.0, 1.2] SS [1.2, 1.8] | DS [1.8, 2.0] SS [2.0, 2.6] |
    DS [2.6, 2.8] SS [2.8, 3.4] | final DS [3.4, 3.6], standing after 3.6.
    """
    steps = (
        Footstep(Foot.RIGHT, RIGHT0, 1.2, 1.8),
        Footstep(Foot.LEFT, SolePose(0.2, 0.1, 0.0), 2.0, 2.6),
        Footstep(Foot.RIGHT, SolePose(0.4, -0.1, 0.0), 2.8, 3.4),
        Footstep(Foot.LEFT, SolePose(0.4, 0.1, 0.0), 3.6, 3.6),
    )
    return FootstepPlan(stance=STANCE, start_s=START_S, steps=steps)


def centre_at(plan: FootstepPlan, t_s: float) -> np.ndarray:
    w, _ = plan.zmp_track(np.array([t_s]))
    return w[0] @ plan.points_xy()


def weights_at(plan: FootstepPlan, t_s: float) -> np.ndarray:
    return plan.zmp_track(np.array([t_s]))[0][0]


def test_weights_are_convex_combinations():
    plan = four_step_plan()
    w, _ = plan.zmp_track(np.linspace(0.0, 5.0, 501))
    assert w.shape == (501, plan.n_points)
    assert np.all(w >= -1e-15)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-15)


def test_before_start_both_stance_soles_half():
    plan = four_step_plan()
    np.testing.assert_allclose(weights_at(plan, 0.5), [0.5, 0.5, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(centre_at(plan, 0.5), [0.0, 0.0], atol=1e-15)


def test_halfway_through_first_double_support():
    plan = four_step_plan()
    w = weights_at(plan, 1.1)
    # Point 1 (stance right) and point 2 (steps[0]) are the same sole: 0.75 on it in total.
    assert w[0] == pytest.approx(0.25, abs=1e-12)
    assert w[1] + w[2] == pytest.approx(0.75, abs=1e-12)
    expected = 0.75 * RIGHT0.xy + 0.25 * LEFT0.xy
    np.testing.assert_allclose(centre_at(plan, 1.1), expected, atol=1e-12)


def test_single_support_is_exactly_the_contact():
    plan = four_step_plan()
    for t_s, point in [(1.5, 2), (2.3, 3), (3.0, 4)]:
        expected = np.zeros(plan.n_points)
        expected[point] = 1.0
        np.testing.assert_array_equal(weights_at(plan, t_s), expected)
        np.testing.assert_allclose(centre_at(plan, t_s), plan.points_xy()[point], atol=1e-15)


def test_double_support_slides_linearly_between_contacts():
    plan = four_step_plan()
    points = plan.points_xy()
    for alpha in (0.0, 0.3, 0.5, 1.0):  # (28): alpha = (t - t_s^{i-1}) / (t_ds^i - t_s^{i-1})
        t_s = 1.8 + alpha * 0.2
        expected = (1 - alpha) * points[2] + alpha * points[3]
        np.testing.assert_allclose(centre_at(plan, t_s), expected, atol=1e-12)


def test_final_double_support_slides_to_the_midpoint_of_the_last_two():
    plan = four_step_plan()
    points = plan.points_xy()
    midpoint = 0.5 * (points[4] + points[5])
    np.testing.assert_allclose(centre_at(plan, 3.5), 0.5 * (points[4] + midpoint), atol=1e-12)
    for t_s in (3.6, 4.0, 100.0):
        np.testing.assert_allclose(centre_at(plan, t_s), midpoint, atol=1e-12)
    assert plan.end_s == 3.6


def wrap(angle_rad: np.ndarray) -> np.ndarray:
    return np.remainder(np.asarray(angle_rad) + math.pi, 2 * math.pi) - math.pi


def test_yaw_interpolation_takes_the_short_arc_across_pi():
    stance = Stance(SolePose(0.0, 0.1, 3.1), SolePose(0.0, -0.1, 3.1))
    steps = (
        Footstep(Foot.RIGHT, stance.right, 1.2, 1.8),
        Footstep(Foot.LEFT, SolePose(-0.2, 0.1, -3.1), 2.0, 2.6),
        Footstep(Foot.RIGHT, SolePose(-0.2, -0.1, -3.1), 2.8, 2.8),
    )
    plan = FootstepPlan(stance=stance, start_s=1.0, steps=steps)
    arc = 2 * math.pi - 6.2  # short arc from 3.1 to -3.1, counter-clockwise [rad]
    _, yaw = plan.zmp_track(np.array([1.5, 1.85, 1.9, 1.95, 2.3]))
    expected = np.array([3.1, 3.1 + 0.25 * arc, 3.1 + 0.5 * arc, 3.1 + 0.75 * arc, -3.1])
    np.testing.assert_allclose(wrap(yaw - expected), 0.0, atol=1e-12)
    _, dense = plan.zmp_track(np.linspace(0.0, 4.0, 4001))
    assert np.max(np.abs(wrap(np.diff(dense)))) < 0.01  # never swings the long way round


def feet_and_points(contacts):
    return [(c.foot, c.point) for c in contacts]


def test_contacts_at_each_phase():
    plan = four_step_plan()
    both_stance = [(Foot.LEFT, 0), (Foot.RIGHT, 1)]
    assert feet_and_points(plan.contacts_at(0.5)) == both_stance
    assert feet_and_points(plan.contacts_at(1.1)) == both_stance  # first DS, still standing
    assert feet_and_points(plan.contacts_at(1.5)) == [(Foot.RIGHT, 2)]
    assert feet_and_points(plan.contacts_at(1.9)) == [(Foot.RIGHT, 2), (Foot.LEFT, 3)]
    assert feet_and_points(plan.contacts_at(2.3)) == [(Foot.LEFT, 3)]
    assert feet_and_points(plan.contacts_at(3.0)) == [(Foot.RIGHT, 4)]
    assert feet_and_points(plan.contacts_at(3.5)) == [(Foot.RIGHT, 4), (Foot.LEFT, 5)]
    assert feet_and_points(plan.contacts_at(10.0)) == [(Foot.RIGHT, 4), (Foot.LEFT, 5)]
    final = plan.final_stance()
    assert final == Stance(left=SolePose(0.4, 0.1, 0.0), right=SolePose(0.4, -0.1, 0.0))
    assert [c.pose for c in plan.contacts_at(10.0)] == [final.right, final.left]


def test_standing_plan_contacts_and_track():
    plan = FootstepPlan.standing(STANCE)
    assert feet_and_points(plan.contacts_at(0.0)) == [(Foot.LEFT, 0), (Foot.RIGHT, 1)]
    np.testing.assert_allclose(centre_at(plan, 3.0), [0.0, 0.0], atol=1e-15)
    assert plan.next_step_index(0.0) is None


def test_track_emits_no_floating_point_warning():  # keyframes at -inf: no inf - inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for plan in (FootstepPlan.standing(STANCE), four_step_plan()):
            plan.zmp_track(np.linspace(-1.0, 5.0, 61))
            plan.zmp_growth(np.linspace(-1.0, 5.0, 61))


def test_zmp_growth_standing_fades_over_double_support():
    plan = four_step_plan()
    # Standing on the stance: lateral distance 0.2 m, no forward offset -> (0, 0.1) [m].
    np.testing.assert_allclose(plan.zmp_growth(np.array([0.5, 1.0])), [[0, 0.1]] * 2, atol=1e-15)
    np.testing.assert_allclose(plan.zmp_growth(np.array([1.1])), [[0, 0.05]], atol=1e-12)
    np.testing.assert_allclose(plan.zmp_growth(np.array([1.5, 1.9, 2.3, 3.0])), 0.0, atol=0)
    np.testing.assert_allclose(
        plan.zmp_growth(np.array([3.5, 10.0])), [[0, 0.05], [0, 0.1]], atol=1e-12
    )
    # A forward offset between the soles shrinks the rectangle along the heading.
    staggered = Stance(SolePose(0.1, 0.1, 0.0), SolePose(-0.1, -0.1, 0.0))
    growth = FootstepPlan.standing(staggered).zmp_growth(np.array([0.0]))
    np.testing.assert_allclose(growth, [[-0.1, 0.1]], atol=1e-15)


def test_next_step_index():
    plan = four_step_plan()
    # Step i >= 1 touches down at t_s^{i-1}: 1.8, 2.6, 3.4.
    expected = {0.0: 1, 1.5: 1, 1.8: 2, 1.9: 2, 2.6: 3, 3.3: 3, 3.4: None, 5.0: None}
    for t_s, index in expected.items():
        assert plan.next_step_index(t_s) == index, t_s


def test_a_step_landed_early_takes_its_measured_pose_and_keeps_its_times():
    """Step 1 (left, lifting at 1.2 s, planned down at 1.8 s) measured on the ground since
    1.7 s: the plan moves it there, nothing else changes."""
    plan = four_step_plan()
    landed = SolePose(0.17, 0.12, 0.05)
    contacts = (SoleContact(Foot.RIGHT, -math.inf, RIGHT0), SoleContact(Foot.LEFT, 1.7, landed))
    pinned = plan.with_landed_step(1.75, contacts)
    assert pinned.steps[1] == Footstep(Foot.LEFT, landed, 2.0, 2.6)
    assert pinned.steps[:1] + pinned.steps[2:] == plan.steps[:1] + plan.steps[2:]
    assert (pinned.stance, pinned.start_s) == (plan.stance, plan.start_s)


@pytest.mark.parametrize(
    ("t_s", "since_s"),
    [
        (1.75, -math.inf),  # the left sole has not lifted (on the ground since the start)
        (1.75, 1.1),  # down since before its lift-off at 1.2 s: the previous step
        (1.75, 1.76),  # a touchdown after t_s is not measured yet
        (1.9, 1.7),  # past 1.8 s the coming step is step 2 (right): not this foot
    ],
)
def test_a_coming_step_is_not_moved_by_a_sole_that_has_not_landed_it(t_s, since_s):
    plan = four_step_plan()
    contacts = (SoleContact(Foot.LEFT, since_s, SolePose(0.17, 0.12, 0.05)),)
    assert plan.with_landed_step(t_s, contacts) is plan


def test_decreasing_times_raise():
    good = four_step_plan().steps
    bad_ds = (good[0], Footstep(Foot.LEFT, good[1].pose, 1.7, 2.6)) + good[2:]  # t_ds < t_s^0
    with pytest.raises(PlanError):
        FootstepPlan(stance=STANCE, start_s=START_S, steps=bad_ds)
    bad_ss = (good[0], Footstep(Foot.LEFT, good[1].pose, 2.0, 1.9)) + good[2:]  # t_s < t_ds
    with pytest.raises(PlanError):
        FootstepPlan(stance=STANCE, start_s=START_S, steps=bad_ss)
    with pytest.raises(PlanError):  # first t_ds before the start
        FootstepPlan(stance=STANCE, start_s=1.5, steps=good)


def test_two_consecutive_contacts_on_the_same_foot_raise():
    good = four_step_plan().steps
    same = (good[0], Footstep(Foot.RIGHT, good[1].pose, 2.0, 2.6)) + good[2:]
    with pytest.raises(PlanError):
        FootstepPlan(stance=STANCE, start_s=START_S, steps=same)


def test_first_support_not_a_stance_sole_raises():
    steps = (Footstep(Foot.RIGHT, SolePose(0.3, -0.1, 0.0), 1.2, 1.8),) + four_step_plan().steps[1:]
    with pytest.raises(PlanError):
        FootstepPlan(stance=STANCE, start_s=START_S, steps=steps)


def test_with_step_positions_moves_only_the_named_steps():
    plan = four_step_plan()
    moved = plan.with_step_positions(2, np.array([[0.5, -0.2], [0.55, 0.05]]))
    assert moved.steps[:2] == plan.steps[:2]
    assert moved.stance == plan.stance
    for i, xy in [(2, (0.5, -0.2)), (3, (0.55, 0.05))]:
        assert (moved.steps[i].pose.x_m, moved.steps[i].pose.y_m) == xy
        assert moved.steps[i].pose.yaw_rad == plan.steps[i].pose.yaw_rad
        assert (moved.steps[i].t_ds_s, moved.steps[i].t_s_s, moved.steps[i].foot) == (
            plan.steps[i].t_ds_s,
            plan.steps[i].t_s_s,
            plan.steps[i].foot,
        )
    np.testing.assert_array_equal(moved.points_xy()[:4], plan.points_xy()[:4])


def test_plan_under_way_slides_from_the_previous_support():
    steps = (
        Footstep(Foot.LEFT, SolePose(1.0, 0.1, 0.0), 0.0, 0.5),  # p_f^{-1}, support until 0.5
        Footstep(Foot.RIGHT, SolePose(1.2, -0.1, 0.0), 0.7, 1.3),
        Footstep(Foot.LEFT, SolePose(1.2, 0.1, 0.0), 1.5, 1.5),
    )
    plan = FootstepPlan(stance=STANCE, start_s=-math.inf, steps=steps, starts_from_stance=False)
    points = plan.points_xy()
    np.testing.assert_allclose(centre_at(plan, 0.2), points[2], atol=1e-15)
    np.testing.assert_allclose(centre_at(plan, 0.6), 0.5 * (points[2] + points[3]), atol=1e-12)
    np.testing.assert_allclose(centre_at(plan, 1.0), points[3], atol=1e-15)
    np.testing.assert_allclose(centre_at(plan, 2.0), 0.5 * (points[3] + points[4]), atol=1e-12)
    assert weights_at(plan, 0.2)[:2].tolist() == [0.0, 0.0]  # stance soles are unused
    assert feet_and_points(plan.contacts_at(0.2)) == [(Foot.LEFT, 2)]
    assert feet_and_points(plan.contacts_at(0.6)) == [(Foot.LEFT, 2), (Foot.RIGHT, 3)]


def test_the_controller_rebases_every_plan_on_the_landed_pose():
    """PendulumController._rebased builds the feasibility solver's plan from the reference,
    the plan executed and (in _adapt) the executed plan's coming steps: the landed pose must
    reach it from each (the executed plan's coming step once slipped through, unpinned)."""
    from closedloop_walking.core.config import load_robot_config
    from closedloop_walking.core.schemes import PendulumController

    controller = PendulumController("closed-loop", load_robot_config("jvrc1"), adapt=True)
    plan = four_step_plan()
    controller.executed = plan
    landed = SolePose(0.17, 0.12, 0.05)
    contacts = (SoleContact(Foot.RIGHT, -math.inf, RIGHT0), SoleContact(Foot.LEFT, 1.7, landed))
    for coming in (None, plan):
        rebased = controller._rebased(plan, 1.75, coming, contacts)
        assert rebased.steps[1].pose == landed
        assert [s.pose for s in rebased.steps[2:]] == [s.pose for s in plan.steps[2:]]


def test_a_set_of_feet_iterates_left_then_right_in_every_process():
    """Sets of feet (the whole-body controller's support) iterate in one order whatever the
    process's string-hash seed: left, then right. An Enum's default hash is its name's, which
    PYTHONHASHSEED changes, and with it the order the QP rows are stacked in."""
    code = (
        "from closedloop_walking.core.footsteps import Foot;"
        "print(*[f.value for f in {Foot.RIGHT, Foot.LEFT}], *[f.value for f in frozenset(Foot)])"
    )
    orders = set()
    for seed in range(8):
        env = {**os.environ, "PYTHONHASHSEED": str(seed)}
        run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)  # fmt: skip
        orders.add(run.stdout.strip())
    assert orders == {"left right left right"}
