"""The driver's joints onto the controller model's, by name: readings in, commands out.

A robot driver (or the simulator) names its joints in its own order, and may have joints
the controller's model does not (locked fingers, a head): :class:`SensorMap` picks the
model's joints out of a :class:`~closedloop_walking.core.robot_io.SensorReadings` to make the
estimator's :class:`~closedloop_walking.core.estimation.Sensors`, and puts the model's joint
commands back into a full command in the driver's order, every other joint held at the
value it is commanded now.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.estimation import Sensors
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_io import SensorReadings

SECONDS_PER_NS = 1e-9
"""The controller's time [s] of a stamp [ns] is ``stamp_ns * SECONDS_PER_NS``: the in-process
loop and the node graph both convert through this map, so both see the same bits."""


def rotation_of_wxyz(quat_wxyz) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z), normalized first."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return pin.Quaternion(w, x, y, z).normalized().matrix()


def _copy(wrench: SoleWrench) -> SoleWrench:
    force, torque = wrench.force_n, wrench.torque_nm
    return SoleWrench(np.array(force, dtype=float), np.array(torque, dtype=float))


class SensorMap:
    """Readings of the driver's joints ``driver_joints`` → the controller's sensor sample in
    the model's joint order ``model_joints``, and the model's commands back.

    Raises :class:`InvalidInputError` naming the model's joints the driver lacks.
    """

    def __init__(self, driver_joints: tuple[str, ...], model_joints: tuple[str, ...]):
        missing = sorted(set(model_joints) - set(driver_joints))
        if missing:
            raise InvalidInputError(f"joints of the controller's model not simulated: {missing}")
        index = {name: i for i, name in enumerate(driver_joints)}
        self.to_model = np.array([index[name] for name in model_joints])
        """Index in the driver's order of each model joint."""
        self.driver_joints = tuple(driver_joints)

    def sensors(self, readings: SensorReadings) -> Sensors:
        """The estimator's sample of one tick; raises
        :class:`InvalidInputError` if the readings name other joints than the driver's."""
        joints = readings.joints
        if joints.names != self.driver_joints:
            raise InvalidInputError(
                f"joint readings name {len(joints.names)} joints, not the "
                f"{len(self.driver_joints)} this map was made for"
            )
        imu = readings.imu
        return Sensors(
            t_s=readings.stamp_ns * SECONDS_PER_NS,
            joint_positions_rad=np.asarray(joints.positions_rad, dtype=float)[self.to_model],
            joint_velocities_radps=np.asarray(joints.velocities_radps, dtype=float)[self.to_model],
            imu_rotation=rotation_of_wxyz(imu.orientation_wxyz),
            imu_angular_velocity_radps=np.array(imu.angular_velocity_radps, dtype=float),
            wrenches={foot: _copy(wrench) for foot, wrench in readings.wrenches.items()},
        )

    def command(self, in_force_rad: np.ndarray, model_positions_rad: np.ndarray) -> np.ndarray:
        """The full command [rad] in the driver's order: the model's joints at
        ``model_positions_rad`` (model order), every other joint at its value in
        ``in_force_rad`` (the driver's order: the command in force)."""
        command = np.array(in_force_rad, dtype=float)
        command[self.to_model] = model_positions_rad
        return command
