"""The closed-loop IS-MPC on the pendulum plant: walking with a wrong model, pushes, the
paper's comparison of Sec. VI-B, determinism and fault handling."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.schemes import PendulumController, PendulumMeasurement
from closedloop_walking.pendulum.episode import EpisodeSpec, run_episode
from closedloop_walking.pendulum.plant import Push, SensorNoise
from closedloop_walking.pendulum.sweep import SweepSetup, largest_survived_impulse, survives

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`


def _dcm_spread(series) -> float:
    """Largest distance between the DCM and the centre of the ZMP rectangle [m]."""
    return float(np.linalg.norm(series["dcm_xy_m"] - series["zmp_centre_xy_m"], axis=1).max())


@pytest.mark.parametrize("robot_name", ["rhps1", "jvrc1"])
@pytest.mark.parametrize(
    "lambda_factor, delay_factor", [(0.7, 0.7), (1.3, 1.3), (0.7, 1.3), (1.3, 0.7)]
)
def test_walks_20_s_with_plant_zmp_dynamics_30_percent_off(robot_name, lambda_factor, delay_factor):
    """20 s of walking with the plant's λ and delay ±30 % off the model: no fall, DCM
    bounded, the real ZMP never pushes against the soles' edges and stays in the MPC's
    rectangle, and the walk ends standing where commanded."""
    robot = load_robot_config(robot_name)
    spec = EpisodeSpec(
        robot=robot,
        vx_mps=0.2,
        duration_s=20.0,
        plant_lambda_per_s=lambda_factor * robot.zmp_model.lambda_per_s,
        plant_delay_s=delay_factor * robot.zmp_model.delay_s,
    )
    episode = run_episode(spec)
    s = episode.summary
    assert not s["fell"]
    assert s["steps"] >= 18
    assert _dcm_spread(episode.series) < 0.25
    assert s["max_zmp_outside_sole_m"] == 0.0
    assert s["max_zmp_violation_m"] < 0.005
    assert np.linalg.norm(np.subtract(s["final_dcm_xy_m"], s["commanded_final_xy_m"])) < 0.01
    assert s["mpc_failures"] == 0


@pytest.mark.parametrize("vx, vy, wz", [(0.0, 0.05, 0.0), (0.1, 0.0, 0.3), (0.0, 0.0, 0.0)])
def test_walks_sideways_turns_and_stands(vx, vy, wz):
    """Sideways, turning and standing still: no fall, ends at the commanded final stance."""
    robot = load_robot_config("jvrc1")
    episode = run_episode(
        EpisodeSpec(robot=robot, vx_mps=vx, vy_mps=vy, wz_radps=wz, duration_s=12.0)
    )
    s = episode.summary
    assert not s["fell"] and s["mpc_failures"] == 0
    assert np.linalg.norm(np.subtract(s["final_dcm_xy_m"], s["commanded_final_xy_m"])) < 0.01
    if vy:
        assert s["final_com_xy_m"][1] > 0.3  # it did go left
    if wz:
        assert episode.plan.steps[-1].pose.yaw_rad > 0.5  # it did turn


def test_standing_absorbs_a_small_push_without_stepping():
    """Standing (empty plan): a 5 N s forward push is absorbed by the ZMP alone and the
    pendulum returns to rest over the stance midpoint."""
    robot = load_robot_config("jvrc1")
    push = Push(start_s=1.0, duration_s=0.1, force_x_n=50.0, force_y_n=0.0)
    episode = run_episode(EpisodeSpec(robot=robot, duration_s=6.0, pushes=(push,)))
    s = episode.summary
    assert not s["fell"] and s["steps"] == 0
    assert np.abs(episode.series["dcm_xy_m"][:, 0]).max() > 0.02  # the push did move it
    assert np.linalg.norm(s["final_dcm_xy_m"]) < 0.005


def test_same_seed_same_walk_and_noise_changes_it():
    """Seeded and deterministic: the same seed gives bit-identical series; another noise
    seed gives a different (still standing) walk."""
    robot = load_robot_config("jvrc1")
    noise = SensorNoise(com_m=0.001, com_velocity_mps=0.005, zmp_m=0.002)
    spec = EpisodeSpec(robot=robot, vx_mps=0.2, duration_s=8.0, noise=noise, seed=3)
    a, b = run_episode(spec), run_episode(spec)
    c = run_episode(dataclasses.replace(spec, seed=4))
    for key in a.series:
        np.testing.assert_array_equal(a.series[key], b.series[key])
    assert not np.array_equal(a.series["zmp_command_xy_m"], c.series["zmp_command_xy_m"])
    assert not a.summary["fell"] and not c.summary["fell"]


def test_the_papers_claim_closed_loop_survives_a_strictly_larger_lateral_push():
    """Sec. VI-B, measured: with λ_plant = 8 1/s and δ = 25 ms (RHPS1), the closed-loop
    IS-MPC survives a strictly larger lateral impulse than both stabilizer schemes."""
    robot = load_robot_config("rhps1")
    assert robot.zmp_model.lambda_per_s == 8.0 and robot.zmp_model.delay_s == 0.025
    setup = SweepSetup(robot=robot, direction="lateral-swing", iterations=4)
    ours = largest_survived_impulse(setup, "closed-loop")
    for baseline in ("dcm-closed-loop-stabilizer", "open-loop-stabilizer"):
        assert ours > largest_survived_impulse(setup, baseline)
    assert ours >= 10.0  # a real push, not a tie broken by noise
    assert not survives(setup, "closed-loop", 2.0 * ours)  # and the bisection bracket is real


def test_an_impossible_push_makes_it_fall_and_the_loop_reports_without_nan():
    """A push no step can catch: the MPC becomes infeasible, the controller holds its last
    finite command and reports, and the episode says it fell."""
    robot = load_robot_config("jvrc1")
    push = Push(start_s=3.0, duration_s=0.1, force_x_n=0.0, force_y_n=800.0)
    episode = run_episode(EpisodeSpec(robot=robot, vx_mps=0.2, duration_s=10.0, pushes=(push,)))
    s = episode.summary
    assert s["fell"]
    assert s["mpc_failures"] >= 1 and "IS-MPC" in s["first_failure"]
    assert np.all(np.isfinite(episode.series["zmp_command_xy_m"]))


def test_the_summary_counts_the_updates_solved_with_36_relaxed():
    """The impossible push again, the IS-MPC relaxing (36) when infeasible (as on the robot):
    ``relaxed_updates`` is the number of solutions that carry a stability slack, counted
    here at the MPC itself; with (36) hard the same push counts none and fails instead."""
    robot = load_robot_config("jvrc1")
    push = Push(start_s=3.0, duration_s=0.1, force_x_n=0.0, force_y_n=800.0)
    spec = EpisodeSpec(robot=robot, vx_mps=0.2, duration_s=6.0, pushes=(push,))
    controller = PendulumController("closed-loop", robot)
    controller.mpc.relax_when_infeasible = True
    solve, slacks = controller.mpc.solve, []

    def counted(*args, **kwargs):
        solution = solve(*args, **kwargs)
        slacks.append(solution.stability_slack is not None)
        return solution

    controller.mpc.solve = counted
    relaxed = run_episode(spec, controller=controller).summary
    assert relaxed["relaxed_updates"] == sum(slacks) > 0
    hard = run_episode(spec).summary
    assert hard["relaxed_updates"] == 0 and hard["mpc_failures"] >= 1


def test_controller_holds_its_command_on_a_nan_measurement():
    """A NaN measurement is refused with a reason and the previous command is repeated."""
    robot = load_robot_config("jvrc1")
    controller = PendulumController("closed-loop", robot)
    plan = EpisodeSpec(robot=robot, vx_mps=0.2, duration_s=10.0).plan()
    ok = PendulumMeasurement(0.0, np.zeros(2), np.zeros(2), np.zeros(2))
    first = controller.step(ok, plan)
    bad = PendulumMeasurement(0.05, np.array([np.nan, 0.0]), np.zeros(2), np.zeros(2))
    held = controller.step(bad, plan)
    assert held.error is not None and "CoM" in held.error
    np.testing.assert_array_equal(held.zmp_command_xy_m, first.zmp_command_xy_m)
