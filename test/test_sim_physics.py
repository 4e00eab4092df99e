"""Pushes, compliant ground and terrains against closed forms (issue 4, "Done when")."""

import math

import mujoco
import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from sim_bridge.disturbances import Push
from sim_bridge.simulator import Simulator
from sim_bridge.terrain import (
    BUMPY_CELL_M,
    UNEVEN_HALF_WIDTH_M,
    UNEVEN_LENGTH_M,
    Terrain,
    bumpy_heights,
    uneven_obstacles,
)


@pytest.fixture(scope="module")
def jvrc1():
    return load_robot_config("jvrc1")


def linear_momentum(sim: Simulator) -> np.ndarray:
    """Total linear momentum of the robot [N s] (MuJoCo's subtree CoM velocity x mass)."""
    mujoco.mj_subtreeVel(sim.model, sim.data)
    root = sim.model.body_rootid[sim.built.base_body_id]
    return sim.model.body_subtreemass[root] * sim.data.subtree_linvel[root]


@pytest.mark.parametrize("body", ["PELVIS_S", "R_WRIST_Y_S"])
def test_push_impulse_changes_momentum_by_the_impulse(jvrc1, body):
    """Free floating in zero gravity, no contacts: Δp = J (the servos are internal forces)."""
    sim = Simulator(jvrc1)
    sim.model.opt.gravity[:] = 0.0
    sim.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    sim.reset()
    impulse = np.array([12.0, -5.0, 8.0])
    sim.schedule_push(Push.from_impulse(body, 0.1, 0.1, impulse))
    before = linear_momentum(sim)
    for _ in range(round(0.5 / 0.005)):
        sim.step()
    change = linear_momentum(sim) - before
    assert np.linalg.norm(change - impulse) < 0.01 * np.linalg.norm(impulse)


def test_push_acts_only_in_its_window(jvrc1):
    sim = Simulator(jvrc1)
    sim.schedule_push(Push("PELVIS_S", 0.02, 0.01, (100.0, 0.0, 0.0)))
    sim.step()  # [0, 5) ms: before the push
    assert not sim.data.xfrc_applied.any()
    for _ in range(4):  # up to 25 ms: the push ran during [20, 30) ms
        sim.step()
    assert sim.data.xfrc_applied[sim.model.body("PELVIS_S").id, 0] == 100.0
    sim.step()
    sim.step()
    assert not sim.data.xfrc_applied.any()


def mean_sinkage_m(sim: Simulator) -> float:
    """Mean penetration of the sole-corner contacts [m]."""
    soles = set(sim.built.sole_geom_ids)
    depths = [
        -c.dist for c in (sim.data.contact[i] for i in range(sim.data.ncon))
        if {c.geom1, c.geom2} & soles
    ]  # fmt: skip
    assert len(depths) == 8, "both soles flat on the ground: four corners each"
    return float(np.mean(depths))


@pytest.mark.parametrize("stiffness", [1.0e5, 3.0e5])
def test_soft_ground_static_sinkage_is_weight_over_stiffness(jvrc1, stiffness):
    terrain = Terrain("soft", stiffness_n_per_m=stiffness, damping_n_s_per_m=4.0e3)
    sim = Simulator(jvrc1, terrain)
    for _ in range(round(3.0 / 0.005)):
        observation = sim.step()
    weight = sim.mass_kg * 9.81
    assert mean_sinkage_m(sim) == pytest.approx(weight / stiffness, rel=0.10)
    total_fz = sum(foot.force_n[2] for foot in observation.feet)
    assert total_fz == pytest.approx(weight, rel=0.01)
    assert sim.warnings() == {}


def test_uneven_terrain_is_a_function_of_its_seed():
    terrain = Terrain("uneven", max_height_m=0.03)
    assert uneven_obstacles(terrain, 7) == uneven_obstacles(terrain, 7)
    assert uneven_obstacles(terrain, 7) != uneven_obstacles(terrain, 8)
    heights = [box.height_m for box in uneven_obstacles(terrain, 7)]
    assert 0.0 < min(heights) and max(heights) <= 0.03


def terrain_geoms(sim: Simulator) -> np.ndarray:
    ids = [g for g in range(sim.model.ngeom) if sim.model.geom(g).name.startswith("terrain_")]
    return np.concatenate([sim.model.geom_pos[ids], sim.model.geom_size[ids]], axis=1)


def test_uneven_models_are_identical_for_a_seed_and_differ_for_another(jvrc1):
    terrain = Terrain("uneven")
    a, b = Simulator(jvrc1, terrain, seed=3), Simulator(jvrc1, terrain, seed=3)
    assert np.array_equal(terrain_geoms(a), terrain_geoms(b))
    first = terrain_geoms(a)
    a.reset(seed=4)
    assert first.shape == terrain_geoms(a).shape
    assert not np.array_equal(first, terrain_geoms(a))


def ground_height_m(sim: Simulator, x_m: float, y_m: float = 0.0) -> float:
    """Height of the terrain under (x, y) by a downward ray from 5 m up."""
    geom = np.array([-1], dtype=np.int32)
    start = np.array([x_m, y_m, 5.0])
    distance = mujoco.mj_ray(
        sim.model, sim.data, start, np.array([0.0, 0.0, -1.0]), None, 1, -1, geom
    )
    return 5.0 - distance


@pytest.mark.parametrize("slope_deg", [8.0, -8.0])
def test_slope_rises_by_its_angle_after_its_start(jvrc1, slope_deg):
    sim = Simulator(jvrc1, Terrain("slope", slope_deg=slope_deg, start_x_m=0.5))
    assert ground_height_m(sim, 0.0) == pytest.approx(0.0, abs=1e-9)
    for run_m in (0.5, 2.0):
        expected = run_m * math.tan(math.radians(slope_deg))
        assert ground_height_m(sim, 0.5 + run_m) == pytest.approx(expected, abs=1e-9)


def test_bumpy_heights_are_smooth_seeded_and_span_zero_to_the_height():
    terrain = Terrain.parse("bumpy:0.03,0.15")
    heights = bumpy_heights(terrain, 5)
    assert np.array_equal(heights, bumpy_heights(terrain, 5))
    assert not np.array_equal(heights, bumpy_heights(terrain, 6))
    assert heights.min() == 0.0 and heights.max() == pytest.approx(0.03, rel=1e-12)
    border = np.concatenate((heights[0], heights[-1], heights[:, 0], heights[:, -1]))
    assert np.all(border == 0.0)  # meets the plane at the strip's edges
    # smooth: a 15 cm Gaussian leaves no local slope above 15° (measured: 8°, at the fade)
    gy, gx = np.gradient(heights, BUMPY_CELL_M)
    assert math.degrees(math.atan(np.hypot(gx, gy).max())) < 15.0
    wide = bumpy_heights(Terrain.parse("bumpy:0.03,0.4"), 5)
    gy, gx = np.gradient(wide, BUMPY_CELL_M)
    steep = np.hypot(*np.gradient(heights, BUMPY_CELL_M))
    assert np.median(np.hypot(gx, gy)) < np.median(steep)  # longer bumps, gentler slopes


def test_bumpy_ground_in_mujoco_is_the_height_grid(jvrc1):
    """Rays at grid nodes hit the height field at the grid's heights: rows along y, columns
    along x, from (start_x_m, −0.6 m)."""
    terrain = Terrain("bumpy", max_height_m=0.03)
    sim = Simulator(jvrc1, terrain, seed=2)
    heights = bumpy_heights(terrain, 2)
    rows, cols = heights.shape
    assert (cols - 1) * BUMPY_CELL_M == pytest.approx(UNEVEN_LENGTH_M)
    assert (rows - 1) * BUMPY_CELL_M == pytest.approx(2.0 * UNEVEN_HALF_WIDTH_M)
    rng = np.random.default_rng(0)
    cells = zip(rng.integers(5, rows - 5, 12), rng.integers(40, cols - 5, 12), strict=True)
    for row, col in cells:
        x = terrain.start_x_m + col * BUMPY_CELL_M
        y = -UNEVEN_HALF_WIDTH_M + row * BUMPY_CELL_M
        assert ground_height_m(sim, x, y) == pytest.approx(heights[row, col], abs=1e-5)
    assert ground_height_m(sim, 0.3, 0.3) == pytest.approx(0.0, abs=1e-9)  # before the strip


def test_robot_stands_at_the_origin_of_every_terrain(jvrc1):
    for terrain in ("uneven", "bumpy", "slope:-5", "slope:5"):
        observation = Simulator(jvrc1, Terrain.parse(terrain)).observe()
        midpoint = 0.5 * (
            observation.left_foot.sole_position_m + observation.right_foot.sole_position_m
        )
        assert midpoint == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
