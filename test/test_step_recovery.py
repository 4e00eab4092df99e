"""Stepping recovery while standing, Sec. IV-E: support-foot rules and a recovered push."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.feasibility import FeasibilitySolver
from closedloop_walking.core.footsteps import Foot, FootstepPlan, SolePose, Stance
from closedloop_walking.core.step_recovery import StandingRecovery, choose_support_foot
from closedloop_walking.core.support_polygon import distance_outside_polygon, support_polygon
from closedloop_walking.pendulum.episode import EpisodeSpec, run_episode
from closedloop_walking.pendulum.plant import Push

STANCE = Stance(left=SolePose(0.0, 0.1), right=SolePose(0.0, -0.1))


def test_frontal_violation_picks_the_closest_foot_lateral_the_furthest():
    """Sec. VII-C: a frontal push → support on the foot closest to the DCM; a lateral one
    → the foot furthest from it."""
    frontal = np.array([0.05, -1.0, -1.0, -1.0])  # x+ violated
    foot, is_frontal = choose_support_foot(STANCE, np.array([0.3, 0.02]), frontal)
    assert is_frontal and foot is Foot.LEFT
    lateral = np.array([-1.0, -1.0, -1.0, 0.05])  # y+ violated
    foot, is_frontal = choose_support_foot(STANCE, np.array([0.0, 0.3]), lateral)
    assert not is_frontal and foot is Foot.RIGHT


def test_no_recovery_while_the_dcm_is_inside_the_standing_region():
    """A DCM at the stance midpoint, at rest: standing is feasible, nothing is planned; a DCM
    2 cm beyond the standing region triggers a plan that ends standing, steps forward and
    whose region contains it."""
    robot = load_robot_config("jvrc1")
    solver = FeasibilitySolver(robot.omega_per_s, robot.feet, robot.steps)
    recovery = StandingRecovery(solver, robot.steps)
    assert recovery.update(0.0, STANCE, np.zeros(2), np.zeros(2), robot.omega_per_s) is None
    region = solver.region(FootstepPlan.standing(STANCE), 0.0)
    dcm = np.array([region.centre_xy_m[0] + region.half_size_m[0] + 0.02, 0.0])
    triggered = recovery.update(0.0, STANCE, dcm, np.zeros(2), robot.omega_per_s)
    assert triggered is not None and triggered.frontal
    assert triggered.plan.ends_standing and len(triggered.plan.steps) == 3
    # the solver stops on the region's boundary (exact penalty): inside to rounding (1e-9 m)
    assert triggered.result.feasible and triggered.result.region_after.contains(dcm, -1e-9)
    assert triggered.plan.steps[1].pose.x_m > 0.05  # the recovery step goes forward


def slow_zmp_jvrc1():
    """JVRC-1 with a 10 1/s ZMP response (model and plant), the pendulum setting these checks
    were measured in; the humanoid's 40 1/s (jvrc1.yaml) gives the ankle alone enough
    authority to absorb 20 N s without stepping."""
    robot = load_robot_config("jvrc1")
    return replace(robot, zmp_model=replace(robot.zmp_model, lambda_per_s=10.0))


def test_a_forward_push_while_standing_is_caught_by_recovery_steps():
    """Standing JVRC-1 (slow ZMP), a 20 N s forward push: without recovery the pendulum
    falls; with it, recovery steps are taken and the pendulum comes to rest with its DCM
    inside the new support, ahead of where it started."""
    robot = slow_zmp_jvrc1()
    push = (Push(start_s=1.0, duration_s=0.1, force_x_n=200.0, force_y_n=0.0),)
    without = run_episode(EpisodeSpec(robot=robot, duration_s=6.0, pushes=push))
    assert without.summary["fell"]
    episode = run_episode(EpisodeSpec(robot=robot, duration_s=6.0, pushes=push, recovery=True))
    s = episode.summary
    assert not s["fell"] and s["recoveries"] and s["steps"] >= 1
    final = episode.plan.final_stance()
    polygon = support_polygon(
        [final.left, final.right], robot.feet.sole_length_m, robot.feet.sole_width_m
    )
    dcm = np.array(s["final_dcm_xy_m"])
    assert distance_outside_polygon(dcm, polygon) == 0.0
    assert dcm[0] > 0.1  # it stepped forward
    assert np.linalg.norm(episode.series["com_xy_m"][-1] - dcm) < 0.005  # at rest
