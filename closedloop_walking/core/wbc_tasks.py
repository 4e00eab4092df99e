"""Task rows of the whole-body QP of Sec. VII (Table IV) that share one shape.

Each task k gives its error, its Jacobian J_k, its desired acceleration minus the drift
ẍ_k − J̇_k v and its weight w_k; the QP (:class:`~closedloop_walking.core.wbc.WholeBodyController`)
stacks the rows into Σ_k w_k ‖J_k a + J̇_k v − ẍ_k‖², with
ẍ_k = ẍ_r + K_d (ẋ_r − ẋ) + K_p (x_r − x). Here: the CoM, the upright orientation of a
frame (chest, pelvis) and the swing foot. The contact tasks (admittance (11)-(13), FFDC
(14)-(16)) and the posture stay with the QP: they also give equality rows and constant rows.

Positions [m], angles [rad] in the world frame; accelerations [m/s²], [rad/s²].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from closedloop_walking.core.robot_model import RobotModel
from closedloop_walking.core.swing import SwingTrajectory, sole_rotation
from closedloop_walking.core.wbc_config import TaskGains
from closedloop_walking.core.wbc_io import WbcInput


class TaskRow(NamedTuple):
    """Rows of one task: J_k (m, nv), ẍ_k − J̇_k v (m,) and the weight w_k [-]."""

    jacobian: np.ndarray
    target: np.ndarray
    weight: float


def com_task(model: RobotModel, inputs: WbcInput, gains: TaskGains):
    """CoM task (3 rows) on the MPC's CoM position, velocity and acceleration references:
    its error [m] and its :class:`TaskRow`."""
    error = inputs.com_reference_m - model.com_m
    acc = inputs.com_acceleration_reference_mps2 + gains.stiffness_per_s2 * error
    acc += gains.damping_per_s * (inputs.com_velocity_reference_mps - model.com_velocity_mps)
    return error, TaskRow(model.com_jacobian, acc - model.com_drift_mps2, gains.weight)


def upright_error(model: RobotModel, frame: int, rest: np.ndarray, heading: np.ndarray):
    """Rotation vector from ``frame`` to its half-sitting orientation ``rest`` turned to
    ``heading`` (the rotation about the vertical to the soles' mean yaw) [rad], world
    frame."""
    return pin.log3(heading @ rest @ model.placement(frame).rotation.T)


def orientation_task(model: RobotModel, frame: int, error_rad: np.ndarray, gains: TaskGains):
    """Orientation task (3 rows) of ``frame`` towards a zero ``error_rad`` [rad]."""
    acc = gains.stiffness_per_s2 * error_rad - gains.damping_per_s * model.velocity(frame)[3:]
    return TaskRow(model.jacobian(frame)[3:], acc - model.drift(frame)[3:], gains.weight)


def swing_task(
    model: RobotModel, frame: int, trajectory: SwingTrajectory, t_s: float, gains: TaskGains
):
    """Swing-foot task (6 rows) of the sole ``frame``: position, yaw and tilt of the
    trajectory at ``t_s`` [s] (level unless the step has a target tilt); its position
    error [m] and its :class:`TaskRow`."""
    sole, velocity = model.placement(frame), model.velocity(frame)
    position, linear, acceleration, yaw, tilt = trajectory.sample_floats(t_s)
    error = np.array(position) - sole.translation
    rotation_error = pin.log3(sole_rotation(yaw[0], tilt[0]) @ sole.rotation.T)
    # ẍ_r + K_d (ẋ_r − ẋ) + K_p (x_r − x), on floats (the same IEEE operations per
    # component as on arrays); small tilts: the tilt's rates are the angular velocity's
    # horizontal part, the yaw's its vertical one
    kp, kd = gains.stiffness_per_s2, gains.damping_per_s
    v, e, r = velocity.tolist(), error.tolist(), rotation_error.tolist()
    acc = [acceleration[i] + kp * e[i] + kd * (linear[i] - v[i]) for i in range(3)]
    acc += [kp * r[i] - kd * v[3 + i] for i in range(3)]
    for i, (rate, acceleration_i) in enumerate(zip(tilt[1], tilt[2], strict=True)):
        acc[3 + i] += acceleration_i + kd * rate
    acc[5] += yaw[2] + kd * yaw[1]
    return error, TaskRow(model.jacobian(frame), np.array(acc) - model.drift(frame), gains.weight)
