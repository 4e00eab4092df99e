"""The robot-agnostic boundary of the controller: the start frame the estimator anchors on
(core.sole_anchor), the soles at a known base pose, and the joint map (core.sensor_map).

The simulator builds its robots in the start frame (sole centres' midpoint at the origin on
z = 0, base heading along x), so the soles that the joints and the IMU alone give at t = 0
must be the simulator's true sole poses; turning the IMU's heading must change nothing
(the frame is the robot's own), tilting it must tilt the soles and keep the frame's origin
between them on the ground.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_io import ImuReading, JointReadings, SensorReadings
from closedloop_walking.core.robot_model import RobotModel, model_spec
from closedloop_walking.core.sensor_map import SensorMap
from closedloop_walking.core.sole_anchor import base_pose, sole_poses_at, standing_sole_poses
from closedloop_walking.core.walking_controller import WalkingController
from closedloop_walking.humanoid.simulate import _feet, _sole_pose
from sim_bridge.simulator import Simulator

ROBOT = load_robot_config("jvrc1")


@pytest.fixture(scope="module")
def jvrc1():
    """A simulator, the controller's model, its IMU frame and the joint index into it."""
    sim = Simulator(ROBOT)
    model = RobotModel(model_spec(ROBOT))
    imu_frame = model.model.getFrameId(ROBOT.model.imu_body)
    index = [sim.joint_names.index(name) for name in model.joint_names]
    yield sim, model, imu_frame, index
    sim.close()


def _imu_rotation(obs) -> np.ndarray:
    w, x, y, z = obs.imu.orientation_wxyz
    return pin.Quaternion(w, x, y, z).normalized().matrix()


def test_the_soles_at_the_true_base_pose_are_the_simulators(jvrc1):
    sim, model, _, index = jvrc1
    sim.reset()
    for _ in range(40):  # away from the initial posture: the base has moved and tilted
        obs = sim.step(sim.half_sitting + 0.05 * np.sin(np.arange(len(sim.joint_names))))
    soles = sole_poses_at(model, obs.joint_positions_rad[index], base_pose(obs.base))
    assert np.linalg.norm(obs.base.position_m[:2]) > 1e-4  # the base did move
    for foot, state in _feet(obs).items():
        truth = _sole_pose(state)
        np.testing.assert_allclose(soles[foot].translation, truth.translation, atol=1e-9)
        np.testing.assert_allclose(soles[foot].rotation, truth.rotation, atol=1e-9)


@pytest.mark.parametrize("robot", ["jvrc1", "talos", "g1", "h1"])
def test_the_start_frame_of_joints_and_imu_is_the_simulators_world(robot):
    """Measured: within 3e-16 m and 3e-16 (rotation entries) for all four robots."""
    config = load_robot_config(robot)
    sim = Simulator(config)
    controller = WalkingController(config)
    obs = sim.reset()
    sensors = SensorMap(sim.joint_names, controller.joint_names).sensors(sim.readings(obs))
    soles = controller.estimator.standing_soles(sensors)
    for foot, state in _feet(obs).items():
        truth = _sole_pose(state)
        np.testing.assert_allclose(soles[foot].translation, truth.translation, atol=1e-12)
        np.testing.assert_allclose(soles[foot].rotation, truth.rotation, atol=1e-12)
    estimate = controller.reset(sensors)  # no poses given: anchored on its own estimate
    for foot in Foot:
        np.testing.assert_allclose(
            estimate.sole_poses[foot].translation, soles[foot].translation, atol=1e-12
        )
    np.testing.assert_allclose(estimate.com_m, sim.data.subtree_com[0], atol=1e-9)
    sim.close()


def test_the_start_frame_ignores_the_imu_heading_and_follows_its_tilt(jvrc1):
    sim, model, imu_frame, index = jvrc1
    obs = sim.reset()
    joints, imu = obs.joint_positions_rad[index], _imu_rotation(obs)
    level = standing_sole_poses(model, imu_frame, joints, imu)
    turned = standing_sole_poses(model, imu_frame, joints, pin.rpy.rpyToMatrix(0, 0, 2.0) @ imu)
    for foot in Foot:  # an IMU's heading is arbitrary: the frame is the robot's own
        np.testing.assert_allclose(turned[foot].translation, level[foot].translation, atol=1e-12)
        np.testing.assert_allclose(turned[foot].rotation, level[foot].rotation, atol=1e-12)
    pitch = 0.1  # the robot leaning forward by 0.1 rad, as its IMU says
    tilted = standing_sole_poses(model, imu_frame, joints, pin.rpy.rpyToMatrix(0, pitch, 0) @ imu)
    centre = np.mean([tilted[foot].translation for foot in Foot], axis=0)
    np.testing.assert_allclose(centre, np.zeros(3), atol=1e-12)  # origin between the soles
    for foot in Foot:
        sole_z = tilted[foot].rotation[:, 2]
        assert math.acos(sole_z[2]) == pytest.approx(pitch, abs=1e-9)
        assert sole_z[0] > 0.0  # tilted forward, about y


def test_the_sensor_map_picks_the_models_joints_by_name_and_puts_commands_back():
    driver = ("HEAD", "B", "A", "C")
    model = ("A", "B", "C")
    mapping = SensorMap(driver, model)
    joints = JointReadings(
        driver, np.array([9.0, 2.0, 1.0, 3.0]), np.array([-9.0, -2.0, -1.0, -3.0]), np.zeros(4)
    )
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    wrench = {f: SoleWrench(np.array([0.0, 0.0, 300.0]), np.zeros(3)) for f in Foot}
    readings = SensorReadings(
        5_000_000, joints, wrench, ImuReading(identity, np.array([0.1, 0.2, 0.3]), np.zeros(3))
    )
    sensors = mapping.sensors(readings)
    assert sensors.t_s == 5_000_000 * 1e-9
    assert sensors.joint_positions_rad.tolist() == [1.0, 2.0, 3.0]
    assert sensors.joint_velocities_radps.tolist() == [-1.0, -2.0, -3.0]
    np.testing.assert_array_equal(sensors.imu_rotation, np.eye(3))
    command = mapping.command(np.array([0.5, 0.0, 0.0, 0.0]), np.array([10.0, 20.0, 30.0]))
    assert command.tolist() == [0.5, 20.0, 10.0, 30.0]  # HEAD held at its command in force
    with pytest.raises(InvalidInputError, match=r"not simulated: \['C'\]"):
        SensorMap(("A", "B"), model)
    other = SensorReadings(0, JointReadings(("A", "B", "C", "HEAD"), *[np.zeros(4)] * 3), wrench,
                           readings.imu)  # fmt: skip
    with pytest.raises(InvalidInputError, match="joint readings name"):
        mapping.sensors(other)
