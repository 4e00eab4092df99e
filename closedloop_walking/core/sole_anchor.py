"""Where the soles are in the world, by forward kinematics of the controller's model: from a
known base pose (to evaluate a run), at the start from the joints and the IMU alone, or
mid-walk from them and the plan in force (a controller that restarts).

**The start frame.** A robot that starts standing on both soles has no ground truth, and
its IMU's heading is arbitrary: the controller's world frame (REP-105 ``odom``) is the one
the robot defines by standing there. Its origin is midway between the two sole centres, on
their mean height (the ground); its z axis is the IMU's up (the base tilted as the IMU
says); its x axis is the base's heading. The estimator anchors there
(:meth:`~closedloop_walking.core.estimation.StateEstimator.reset`), so that everything the
controller estimates afterwards follows from its own sensors. The simulator builds its
robot in the same frame (sole centres' midpoint at the origin on z = 0, base heading along
x), so that in simulation the estimate and the ground truth share their origin (to 3e-16 m
for JVRC-1, Talos, G1, H1; with ``model.ankle_compliance`` the simulated sole sites start
1.0 mm lower, the bushes' standing deflection, which the controller's rigid model lacks).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from closedloop_walking.core.footsteps import Foot, SolePose
from closedloop_walking.core.robot_io import BaseState
from closedloop_walking.core.robot_model import RobotModel, frame_yaw_rad


def base_pose(base: BaseState) -> pin.SE3:
    """The base body's pose in the world (world ← base) of a :class:`BaseState`."""
    w, x, y, z = (float(v) for v in base.quat_wxyz)
    rotation = pin.Quaternion(w, x, y, z).normalized().matrix()
    return pin.SE3(rotation, np.asarray(base.position_m, dtype=float))


def sole_poses_at(
    model: RobotModel, joint_positions_rad, world_to_base: pin.SE3
) -> dict[Foot, pin.SE3]:
    """Both soles' world poses when the base body (``model.base_frame``) is at
    ``world_to_base`` and the joints at ``joint_positions_rad`` (model order): the floating
    root placed so that the base frame lands there."""
    q = model.half_sitting_q.copy()
    q[model.joint_q_index] = joint_positions_rad
    q[:7] = pin.SE3ToXYZQUAT(pin.SE3.Identity())
    model.update(q, np.zeros(model.nv))
    root_to_base = pin.SE3(model.placement(model.base_frame))
    q[:7] = pin.SE3ToXYZQUAT(world_to_base * root_to_base.inverse())
    model.update(q, np.zeros(model.nv))
    return {foot: pin.SE3(model.sole_placement(foot)) for foot in Foot}


def _level_soles(
    model: RobotModel, imu_frame: int, joint_positions_rad, imu_rotation: np.ndarray
) -> dict[Foot, pin.SE3]:
    """Both soles' poses with the base at the origin, tilted as the IMU says (3×3, world ←
    IMU frame ``imu_frame`` of ``model``) and turned about z to heading 0."""
    q = model.half_sitting_q.copy()
    q[model.joint_q_index] = joint_positions_rad
    q[:7] = pin.SE3ToXYZQUAT(pin.SE3.Identity())
    model.update(q, np.zeros(model.nv))
    imu_in_root = model.placement(imu_frame).rotation
    base_in_root = model.placement(model.base_frame).rotation
    base_rotation = np.asarray(imu_rotation, dtype=float) @ imu_in_root.T @ base_in_root
    heading = math.atan2(base_rotation[1, 0], base_rotation[0, 0])
    level = pin.rpy.rpyToMatrix(0.0, 0.0, -heading) @ base_rotation
    return sole_poses_at(model, joint_positions_rad, pin.SE3(level, np.zeros(3)))


def standing_sole_poses(
    model: RobotModel, imu_frame: int, joint_positions_rad, imu_rotation: np.ndarray
) -> dict[Foot, pin.SE3]:
    """The soles' poses in the start frame of the module docstring, from the joint angles
    [rad] (model order) and the IMU's orientation in the world (3×3, world ← IMU frame
    ``imu_frame`` of ``model``), the robot standing on both soles."""
    soles = _level_soles(model, imu_frame, joint_positions_rad, imu_rotation)
    centre = np.mean([pose.translation for pose in soles.values()], axis=0)
    return {foot: pin.SE3(pose.rotation, pose.translation - centre) for foot, pose in soles.items()}


def planned_sole_poses(
    model: RobotModel,
    imu_frame: int,
    joint_positions_rad,
    imu_rotation: np.ndarray,
    planned: dict[Foot, SolePose],
    ground_height_m: float = 0.0,
) -> dict[Foot, pin.SE3]:
    """The poses of the soles on the ground mid-walk, for a controller that restarts on the
    plan in force: each sole of ``planned`` (world x, y [m], yaw [rad], as the plan holds
    where it stands) at ``ground_height_m`` [m] (the start frame's ground unless told
    otherwise), tilted as the joints and the IMU put it (as in :func:`standing_sole_poses`)."""
    soles = _level_soles(model, imu_frame, joint_positions_rad, imu_rotation)
    poses = {}
    for foot, pose in planned.items():
        rotation = soles[foot].rotation
        turn = pose.yaw_rad - frame_yaw_rad(soles[foot])
        rotation = pin.rpy.rpyToMatrix(0.0, 0.0, turn) @ rotation
        poses[foot] = pin.SE3(rotation, np.array([pose.x_m, pose.y_m, float(ground_height_m)]))
    return poses
