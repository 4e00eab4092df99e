"""Force distribution in the pendulum loop: the plant's two modelled feet (56) in double
support, driven by the per-foot references of Sec. V-A."""

from __future__ import annotations

import math

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.footsteps import Foot, SolePose
from closedloop_walking.pendulum.episode import EpisodeSpec, run_episode
from closedloop_walking.pendulum.feet import DoubleSupportFeet, FootReferences

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

SOLES = {Foot.LEFT: SolePose(0.1, 0.1, 0.3), Foot.RIGHT: SolePose(0.0, -0.1, 0.0)}


def test_each_foot_follows_its_reference_first_order_after_the_delay():
    """A held reference is reached as r + (x0 − r) e^{−λ (t − δ)} for CoP and force, the
    CoP stays inside its sole and the net ZMP is the force-weighted CoP (56)."""
    dt, delay_steps, lam_c, lam_f = 0.001, 25, 12.0, 8.0
    feet = DoubleSupportFeet(lam_c, lam_f, delay_steps, dt, 0.24, 0.14)
    feet.start(np.array([0.0, -0.1]), SOLES, 600.0, Foot.RIGHT)
    target = FootReferences(np.array([0.12, 0.11]), np.array([0.05, -0.08]), 250.0, 350.0)
    for _ in range(delay_steps):  # nothing moves during the delay
        zmp = feet.step(target, SOLES)
    np.testing.assert_allclose(zmp, [0.0, -0.1], atol=1e-12)
    n = 200
    for _ in range(n):
        zmp = feet.step(target, SOLES)
    decay_f = math.exp(-lam_f * dt * n)
    assert math.isclose(feet.forces[Foot.LEFT], 250.0 * (1.0 - decay_f), rel_tol=1e-12)
    right_cop = np.array([0.05, -0.08]) + (np.array([0.0, -0.1]) - [0.05, -0.08]) * math.exp(
        -lam_c * dt * n
    )
    np.testing.assert_allclose(feet.cops[Foot.RIGHT], right_cop, atol=1e-12)
    f_l, f_r = feet.forces[Foot.LEFT], feet.forces[Foot.RIGHT]
    expected = (f_l * feet.cops[Foot.LEFT] + f_r * feet.cops[Foot.RIGHT]) / (f_l + f_r)
    np.testing.assert_allclose(zmp, expected, atol=1e-15)
    outside = FootReferences(np.array([1.0, 1.0]), np.array([0.0, -0.1]), 300.0, 300.0)
    for _ in range(2000):
        feet.step(outside, SOLES)
    c, s = math.cos(0.3), math.sin(0.3)
    local = np.array([[c, s], [-s, c]]) @ (feet.cops[Foot.LEFT] - SOLES[Foot.LEFT].xy)
    assert np.all(np.abs(local) <= [0.12 + 1e-12, 0.07 + 1e-12])


def test_walks_with_the_force_distribution_driving_two_modelled_feet():
    """JVRC-1 walks 20 s with per-foot references in double support: no fall, no failed
    update, ends within 1 cm of the commanded stance; the MPC's one-λ model now differs
    from the plant (a few mm of DCM prediction error, none without the feet model)."""
    robot = load_robot_config("jvrc1")
    spec = EpisodeSpec(robot=robot, vx_mps=0.2, duration_s=20.0, force_distribution=True)
    s = run_episode(spec).summary
    assert not s["fell"] and s["steps"] >= 18 and s["mpc_failures"] == 0
    assert np.linalg.norm(np.subtract(s["final_dcm_xy_m"], s["commanded_final_xy_m"])) < 0.01
    assert 1e-4 < s["max_dcm_error_m"] < 0.01


def test_planner_feasibility_mpc_and_force_distribution_in_one_loop():
    """Issue 3, item 8: the velocity-command planner re-plans every Δt, the feasibility
    solver adapts, the IS-MPC and the force distribution run on the pendulum with two
    modelled feet: 0.2 m/s is reached within 10 % over 10 s, and it stops standing."""
    robot = load_robot_config("jvrc1")
    spec = EpisodeSpec(
        robot=robot, vx_mps=0.2, duration_s=16.0, planner=True, adapt=True,
        force_distribution=True,
    )  # fmt: skip
    episode = run_episode(spec)
    s, series = episode.summary, episode.series
    assert not s["fell"] and s["mpc_failures"] == 0 and s["steps"] >= 12
    t, com = series["t_s"], series["com_xy_m"]
    k0, k1 = np.searchsorted(t, 3.0), np.searchsorted(t, 13.0)
    velocity = (com[k1] - com[k0]) / (t[k1] - t[k0])
    assert abs(velocity[0] - 0.2) < 0.02 and abs(velocity[1]) < 0.02
    assert episode.plan.is_standing_plan
    assert np.linalg.norm(series["com_xy_m"][-1] - series["dcm_xy_m"][-1]) < 0.005  # at rest
