"""The Simulator's contract: integer time, determinism, copies, and refused commands."""

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from sim_bridge.disturbances import Push
from sim_bridge.simulator import InvalidCommandError, Simulator
from sim_bridge.terrain import Terrain


@pytest.fixture(scope="module")
def jvrc1():
    return load_robot_config("jvrc1")


@pytest.fixture
def sim(jvrc1):
    return Simulator(jvrc1)


def commands(sim: Simulator, ticks: int) -> list[np.ndarray]:
    """Half-sitting with the waist and arms swinging: a non-trivial command sequence."""
    swinging = [sim.joint_names.index(name) for name in ("WAIST_Y", "R_SHOULDER_P", "L_ELBOW_P")]
    sequence = []
    for k in range(ticks):
        command = sim.half_sitting
        command[swinging] += 0.2 * np.sin(0.05 * k)
        sequence.append(command)
    return sequence


def run(sim: Simulator, ticks: int = 200) -> np.ndarray:
    sim.schedule_push(Push.from_impulse("PELVIS_S", 0.2, 0.1, (6.0, 4.0, 0.0)))
    return np.stack([sim.step(command).as_vector() for command in commands(sim, ticks)])


def test_time_is_an_integer_count_of_physics_steps(sim):
    assert sim.steps_per_control == 5 and sim.physics_dt_ns == 1_000_000
    for _ in range(3):
        observation = sim.step()
    assert observation.time_ns == sim.time_ns == 15_000_000
    assert isinstance(observation.time_ns, int)
    assert sim.data.time == pytest.approx(0.015)


def test_same_seed_and_commands_give_bit_identical_observations(jvrc1):
    terrain = Terrain("uneven")
    first = run(Simulator(jvrc1, terrain, seed=5))
    second = run(Simulator(jvrc1, terrain, seed=5))
    assert first.tobytes() == second.tobytes()
    again = Simulator(jvrc1, terrain, seed=5)
    run(again, 50)
    again.reset()
    assert run(again).tobytes() == first.tobytes()  # reset restores the initial state


def test_observations_are_frozen_copies(sim):
    observation = sim.step()
    saved = observation.as_vector().copy()
    assert not np.shares_memory(observation.joint_positions_rad, sim.data.qpos)
    assert not np.shares_memory(observation.left_foot.force_n, sim.data.sensordata)
    with pytest.raises(ValueError):
        observation.joint_positions_rad[0] = 1.0
    sim.step(sim.half_sitting + 0.01 * (sim.built.control_range_rad[:, 1] > 0.01))
    sim.step()
    assert observation.as_vector().tobytes() == saved.tobytes()
    assert sim.observe() is not observation


@pytest.mark.parametrize(
    ("mutate", "fragment"),
    [
        (lambda c: np.append(c, 0.0), "shape"),
        (lambda c: c[:-1], "shape"),
        (lambda c: np.where(np.arange(c.size) == 3, np.nan, c), "not finite"),
        (lambda c: np.where(np.arange(c.size) == 3, 10.0, c), "outside"),
        (lambda c: ["a"] * c.size, "not numeric"),
    ],
)
def test_bad_command_is_refused_and_nothing_changes(sim, mutate, fragment):
    sim.step()
    before = sim.observe().as_vector().copy()
    with pytest.raises(InvalidCommandError, match=fragment):
        sim.step(mutate(sim.half_sitting))
    assert sim.rejected_commands == 1
    assert sim.observe().as_vector().tobytes() == before.tobytes()
    held = sim.step(None)  # the last valid command is held
    assert np.array_equal(held.command_rad, sim.half_sitting)


def test_out_of_range_message_names_the_joint(sim):
    command = sim.half_sitting
    command[sim.joint_names.index("R_KNEE")] = -0.5
    with pytest.raises(InvalidCommandError, match="R_KNEE = -0.5 rad is outside"):
        sim.validate_command(command)


def test_command_from_names_reorders_and_refuses_bad_sets(sim):
    names = list(reversed(sim.joint_names))
    positions = list(reversed(sim.half_sitting))
    assert np.array_equal(sim.command_from_names(names, positions), sim.half_sitting)
    with pytest.raises(InvalidCommandError, match="unknown joint names"):
        sim.command_from_names(names[:-1] + ["R_THUMB_TYPO"], positions)
    with pytest.raises(InvalidCommandError, match="missing"):
        sim.command_from_names(names[:-1], positions[:-1])
    with pytest.raises(InvalidCommandError, match="repeated"):
        sim.command_from_names(names[:-1] + names[:1], positions)
    with pytest.raises(InvalidCommandError, match="positions"):
        sim.command_from_names(names, positions[:-1])


def test_joint_names_exclude_locked_fingers_and_half_sitting_is_the_yaml(sim, jvrc1):
    assert len(sim.joint_names) == 32
    assert not set(jvrc1.model.locked_joints) & set(sim.joint_names)
    posture = jvrc1.model.half_sitting_rad
    for name, value in zip(sim.joint_names, sim.half_sitting, strict=True):
        assert value == posture.get(name, 0.0)
    assert np.array_equal(sim.reset().joint_positions_rad, sim.half_sitting)


@pytest.mark.parametrize(
    ("push", "fragment"),
    [
        (Push("NO_SUCH_BODY", 0.1, 0.1, (1.0, 0.0, 0.0)), "no body 'NO_SUCH_BODY'"),
        (Push("PELVIS_S", 0.1, 0.0005, (1.0, 0.0, 0.0)), "whole number of physics steps"),
        (Push("PELVIS_S", 0.0105, 0.1, (1.0, 0.0, 0.0)), "whole number of physics steps"),
    ],
)
def test_bad_push_is_refused(sim, push, fragment):
    with pytest.raises(InvalidInputError, match=fragment):
        sim.schedule_push(push)


def test_push_in_the_past_is_refused(sim):
    sim.step()
    with pytest.raises(InvalidInputError, match="before the current time"):
        sim.schedule_push(Push("PELVIS_S", 0.0, 0.1, (1.0, 0.0, 0.0)))


def test_push_parse_forms():
    push = Push.parse("PELVIS_S:1.5:0,30,0:0.1")
    assert (push.body, push.start_s, push.duration_s, push.force_n) == (
        "PELVIS_S", 1.5, 0.1, (0.0, 30.0, 0.0)
    )  # fmt: skip
    impulse = Push.parse("PELVIS_S:1:3,0,0,0,0,1:0.1", impulse=True)
    assert impulse.force_n == pytest.approx((30.0, 0.0, 0.0))
    assert impulse.torque_nm == pytest.approx((0.0, 0.0, 10.0))
    assert impulse.impulse_n_s == pytest.approx([3.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match="BODY:T:FX,FY,FZ"):
        Push.parse("PELVIS_S:1:3,0:0.1")


def test_control_period_must_be_whole_physics_steps(jvrc1):
    with pytest.raises(InvalidInputError, match="whole number of physics steps"):
        Simulator(jvrc1, control_period_s=0.0025)
    assert Simulator(jvrc1, control_period_s=0.002).control_period_ns == 2_000_000


def test_terrain_parse():
    assert Terrain.parse("soft:2e5,1000") == Terrain(
        "soft", stiffness_n_per_m=2e5, damping_n_s_per_m=1000.0
    )
    assert Terrain.parse("slope:-4").slope_deg == -4.0
    assert Terrain.parse("bumpy:0.02,0.3") == Terrain("bumpy", max_height_m=0.02, bump_length_m=0.3)
    for bad in ("grass", "slope:a", "flat:1", "uneven:0.5", "bumpy:0.01,5", "bumpy:1,2,3"):
        with pytest.raises(InvalidInputError):
            Terrain.parse(bad)
