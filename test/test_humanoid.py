"""JVRC-1 in MuJoCo, closed loop (issue 5): walking checks of the in-process simulation.

Each walking check asserts what the issue asks: not fallen (base above 60 % of its start
height, tilt under 30°), max base tilt < 10°, final base position within 0.3 m of where the
velocity command leads. The controller sees only the IMU, the joints and the foot F/T
sensors; the simulator's ground truth is used here to judge it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.footstep_planner import STOP_SETTLED_M
from closedloop_walking.humanoid.simulate import SimPush, SimulationSpec, run_simulation
from sim_bridge.terrain import Terrain

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`


@pytest.fixture(scope="module")
def jvrc1():
    return load_robot_config("jvrc1")


def assert_walk(summary: dict, tilt_deg: float = 10.0, final_m: float = 0.3) -> None:
    assert not summary["fell"], summary
    assert summary["max_base_tilt_deg"] < tilt_deg, summary
    assert summary["final_error_m"] < final_m, summary
    assert summary["controller_errors"] == [], summary["controller_errors"]


def runs(modes: np.ndarray) -> list[str]:
    return [m for i, m in enumerate(modes.tolist()) if i == 0 or m != modes[i - 1]]


@pytest.fixture(scope="module")
def forward(jvrc1):
    """0.2 m/s for 20 s (command until 17 s): the run several checks read."""
    return run_simulation(SimulationSpec(robot=jvrc1, vx_mps=0.2, duration_s=20.0))


def test_stands_10_s(jvrc1):
    result = run_simulation(SimulationSpec(robot=jvrc1, duration_s=10.0))
    assert_walk(result.summary)
    assert result.summary["steps_completed"] == 0
    assert runs(result.series["mode"]) == ["standing"]


def test_steps_in_place_20_s(jvrc1):
    result = run_simulation(SimulationSpec(robot=jvrc1, duration_s=20.0, step_in_place=True))
    assert_walk(result.summary)
    assert result.summary["steps_completed"] >= 16  # 0.9 s steps over 17 s of command
    assert result.summary["distance_m"] < 0.1


def test_walks_forward_at_0_2_mps_for_20_s_then_stops(forward):
    """Starts and stops on command: standing, walking, stopping, standing; 3.4 m commanded
    (0.2 m/s for 17 s)."""
    s, series = forward.summary, forward.series
    assert_walk(s)
    assert runs(series["mode"]) == ["standing", "walking", "stopping", "standing"]
    t = series["t_s"]
    assert t[series["mode"] == "stopping"][0] >= 17.0
    still = series["base_xyz_m"][t > 19.0, :2]
    assert np.ptp(still, axis=0).max() < 0.03  # settling: 1.6 cm over the last second
    assert s["steps_completed"] >= 17


def test_the_estimator_follows_ground_truth_while_walking(forward):
    """The estimated CoM (IMU + leg kinematics anchored at the soles) against MuJoCo's,
    and the ZMP from the F/T wrenches at the estimated sole poses against the one at the true
    poses, over the whole 20 s walk. Measured: CoM within 6 mm (median 2 mm); ZMP median
    3.8-4.2 mm, 90 % within 7.7-10 mm (its tail, up to 7 cm, is at touchdowns, when a sole's
    anchor is not settled yet). Stated tolerances: CoM 1 cm; ZMP median 5 mm, 90 % 1.5 cm."""
    series = forward.series
    com_error = np.linalg.norm(
        series["com_xyz_m"][:, :2] - series["com_truth_xyz_m"][:, :2], axis=1
    )
    assert np.max(com_error) < 0.01
    zmp_error = np.linalg.norm(series["zmp_estimated_xy_m"] - series["zmp_xy_m"], axis=1)
    zmp_error = zmp_error[np.isfinite(zmp_error)]
    assert np.median(zmp_error) < 5e-3 and np.percentile(zmp_error, 90) < 1.5e-2


def test_walks_up_a_5_degree_slope(jvrc1):
    """0.2 m/s for 20 s (command until 17 s), flat until x = 0.5 m, then 5° uphill: the
    swing lands on the ground plane the controller estimates from its soles (F/T, IMU,
    joints; docs/terrain-diagnosis.md, fourth pass). Measured: 3.41 m, final error 0.01 m,
    max tilt 1.3° (3.62 m, 0.24 m, 1.9° before the seventh pass's touchdown keys); before
    the fourth pass, it fell at 6.7 s after 8 steps. The base ends about
    0.27 m higher (the slope's rise over the 3.1 m walked on it)."""
    terrain = Terrain(kind="slope", slope_deg=5.0)
    spec = SimulationSpec(robot=jvrc1, vx_mps=0.2, duration_s=20.0, terrain=terrain)
    result = run_simulation(spec)
    assert_walk(result.summary)
    base_z = result.series["base_xyz_m"][:, 2]
    assert base_z[-1] - base_z[0] > 0.2
    assert result.summary["steps_completed"] >= 17


def test_walks_down_a_5_degree_slope(jvrc1):
    """The same, 5° downhill: the CoM is held above the ground plane under it (below the
    lagging ground height), so the knees stay bent. Measured: 3.64 m, final error 0.24 m,
    max tilt 1.1°; before, it fell at 5.0 s (and with the swing fix alone it walked with
    both knees straight and the pelvis rolling by 14.5°)."""
    terrain = Terrain(kind="slope", slope_deg=-5.0)
    spec = SimulationSpec(robot=jvrc1, vx_mps=0.2, duration_s=20.0, terrain=terrain)
    result = run_simulation(spec)
    assert_walk(result.summary)
    base_z = result.series["base_xyz_m"][:, 2]
    assert base_z[0] - base_z[-1] > 0.2


def test_walks_on_soft_ground_with_the_soft_ground_identification():
    """0.2 m/s for 20 s (command until 17 s) on the ``soft`` terrain (1e5 N/m, 4e3 N s/m
    under both soles) with jvrc1_soft.yaml: jvrc1.yaml with K_z doubled and λ, δ_d, λ_f, λ_c
    identified by stepping in place on that ground (Sec. VII-A, VII-D; docs/terrain-diagnosis.md,
    soft ground). Measured: 3.45 m, final error 0.05 m, max tilt 1.0°; with jvrc1.yaml's
    rigid-ground values it falls at 3.7 s."""
    robot = load_robot_config("jvrc1_soft")
    terrain = Terrain(kind="soft", stiffness_n_per_m=1.0e5, damping_n_s_per_m=4.0e3)
    result = run_simulation(SimulationSpec(robot=robot, vx_mps=0.2, duration_s=20.0,
                                           terrain=terrain))  # fmt: skip
    assert_walk(result.summary)
    assert result.summary["steps_completed"] >= 17
    assert runs(result.series["mode"]) == ["standing", "walking", "stopping", "standing"]


def test_walks_over_a_random_1_cm_floor(jvrc1):
    """0.2 m/s for 20 s over ``uneven:0.01`` (seed 0: boxes 2-10 mm high, 6-30 cm wide,
    random yaw, from x = 0.5 m), blind: early touchdowns are unloaded and comply, the
    landed step is pinned in the plan, the swing rises 8 cm (docs/terrain-diagnosis.md,
    seventh pass). Measured: 3.54 m, final error 0.17 m, max tilt 1.4°; seeds 0-13: 11 of 14
    do not fall. Before that pass it fell at 8.5 s (3 of 14 seeds did not fall)."""
    terrain = Terrain(kind="uneven", max_height_m=0.01)
    result = run_simulation(
        SimulationSpec(robot=jvrc1, vx_mps=0.2, duration_s=20.0, terrain=terrain, seed=0)
    )
    assert_walk(result.summary)
    assert result.summary["distance_m"] > 3.0


def assert_walks_10_s_at_0_15_mps(robot, scheme: str) -> None:
    """The walking criteria for 10 s at 0.15 m/s, commanded throughout, and 8 steps."""
    spec = SimulationSpec(robot=robot, scheme=scheme, vx_mps=0.15, duration_s=10.0, stop_s=10.0)
    summary = run_simulation(spec).summary
    assert_walk(summary)
    assert summary["steps_completed"] >= 8


def test_the_dcm_stabilizer_baseline_walks_10_s_at_0_15_mps(jvrc1):
    """The semi-closed-loop baseline of Sec. VI-B (IS-MPC on the measured DCM with the
    instantaneous ZMP model, DCM stabilizer every δ; its tuned gains in jvrc1.yaml's
    ``stabilizer:`` section), commanded for the whole 10 s."""
    assert_walks_10_s_at_0_15_mps(jvrc1, "dcm-closed-loop-stabilizer")


def test_the_open_loop_stabilizer_baseline_walks_10_s_at_0_15_mps(jvrc1):
    """The pattern-generator baseline of Sec. VI-B (IS-MPC on its own prediction, its CoM
    reference restarted from it, DCM stabilizer every δ; gains of jvrc1.yaml, not tuned),
    commanded for the whole 10 s. Measured: 1.40 m, final error 0.12 m, max tilt 1.9°; it
    fell at 5.9 s while its CoM reference restarted from the new solution (Δt ahead). It
    does not stand with these gains: from a standing start it falls at 3.1 s, after a stop
    at 7 s at 12.8 s (the sagittal DCM oscillation grows)."""
    assert_walks_10_s_at_0_15_mps(jvrc1, "open-loop-stabilizer")


def test_walks_sideways(jvrc1):
    """0.1 m/s to the left (a few IS-MPC updates may need (36) relaxed: at most 3)."""
    result = run_simulation(SimulationSpec(robot=jvrc1, vy_mps=0.1, duration_s=12.0))
    assert_walk(result.summary)
    assert result.summary["relaxed_updates"] <= 3
    assert result.summary["distance_m"] > 0.6  # 0.1 m/s for 9 s


def test_turns_in_place(jvrc1):
    """0.2 rad/s for 9 s: the base turns by 1.8 rad (within 0.3 rad) and stays put."""
    result = run_simulation(SimulationSpec(robot=jvrc1, wz_radps=0.2, duration_s=12.0))
    assert_walk(result.summary)
    yaw = np.unwrap(result.series["base_rpy_rad"][:, 2])
    assert yaw[-1] - yaw[0] == pytest.approx(0.2 * 9.0, abs=0.3)


def test_a_lateral_push_while_walking(jvrc1):
    """10 N s sideways (100 N for 0.1 s on the pelvis, mid single support) at 0.2 m/s."""
    push = SimPush(4.3, (0.0, 100.0, 0.0), 0.1)
    result = run_simulation(SimulationSpec(robot=jvrc1, vx_mps=0.2, duration_s=12.0,
                                           pushes=(push,)))  # fmt: skip
    assert_walk(result.summary)
    assert math.isclose(result.summary["pushes"][0]["impulse_n_s"], 10.0)


def test_a_lateral_push_just_before_a_stop(jvrc1):
    """6 N s to the right (60 N for 0.1 s on the pelvis at 4.6 s), the command zero from 5 s:
    the solver moves the stop's closing step, and the stop steps on until a closing step
    lands where planned (footstep_planner, STOP_SETTLED_M). With a single closing step this
    fell at 6.0 s; the robot ends standing, soles side by side to STOP_SETTLED_M (5 cm)."""
    push = SimPush(4.6, (0.0, -60.0, 0.0), 0.1)
    result = run_simulation(SimulationSpec(robot=jvrc1, vx_mps=0.2, duration_s=9.0,
                                           stop_s=5.0, pushes=(push,)))  # fmt: skip
    assert_walk(result.summary)
    assert result.series["mode"][-1] == "standing"
    last = {foot: p for p, foot in result.soles}  # each foot's last touchdown
    dx, dy = last["left"].x_m - last["right"].x_m, last["left"].y_m - last["right"].y_m
    settled = STOP_SETTLED_M
    assert abs(dx) < settled and abs(dy - jvrc1.steps.lateral_offset_m) < settled, (dx, dy)


def test_same_seed_same_run(jvrc1):
    """Determinism: the same spec twice gives the same run. Not bit for bit: proxsuite's
    dense solver gives the same QP answers only to ~1e-12 from one workspace to the next
    (its vectorized kernels depend on memory alignment), which the walk carries to ~1e-9 m
    in 3 s; the mode sequence, step count and fall flag are identical."""
    spec = SimulationSpec(robot=jvrc1, vx_mps=0.2, duration_s=3.0)
    a, b = run_simulation(spec), run_simulation(spec)
    for key in a.series:
        if a.series[key].dtype.kind == "f":
            np.testing.assert_allclose(a.series[key], b.series[key], rtol=0, atol=1e-7,
                                       err_msg=key)  # fmt: skip
        else:
            np.testing.assert_array_equal(a.series[key], b.series[key], err_msg=key)
    for key in ("fell", "steps_completed", "controller_errors", "mujoco_warnings"):
        assert a.summary[key] == b.summary[key], key
    assert a.summary["distance_m"] == pytest.approx(b.summary["distance_m"], abs=1e-7)


def test_a_forward_push_while_standing_is_caught_by_recovery_steps(jvrc1):
    """25.5 N s forward (255 N for 0.1 s on the pelvis at 2 s) while standing, inside the
    push sweep's survived 25.55 N s (README): beyond what the ankles absorb (about 20 N s),
    so the standing recovery (Sec. IV-E) steps; the robot ends standing where its steps put
    it (the midpoint of the soles' last touchdowns). Survival is not monotone in the
    impulse above 22 N s (24 and 26 N s fall, 28 N s survives): a point check."""
    push = SimPush(2.0, (255.0, 0.0, 0.0), 0.1)
    result = run_simulation(SimulationSpec(robot=jvrc1, duration_s=6.0, pushes=(push,)))
    s, series = result.summary, result.series
    assert math.isclose(s["pushes"][0]["impulse_n_s"], 25.5)
    assert not s["fell"] and s["max_base_tilt_deg"] < 10.0, s
    assert "recovery" in runs(series["mode"]) and s["steps_completed"] >= 1, s
    assert series["mode"][-1] == "standing"
    last = {foot: np.array([p.x_m, p.y_m]) for p, foot in result.soles}  # the last of each
    midpoint = 0.5 * (last["left"] + last["right"])
    assert np.linalg.norm(np.array(s["final_base_xy"]) - midpoint) < 0.3, (s, midpoint)
    assert midpoint[0] > 0.1  # it stepped forward
