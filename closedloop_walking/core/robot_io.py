"""The robot's side of the controller's boundary: what a robot driver gives the controller
every control period δ, and the joint command it takes back.

A robot driver (or the simulator, :meth:`sim_bridge.simulator.Simulator.readings`, which
converts its observation exactly as a driver would) delivers one :class:`SensorReadings` per
tick: the joint encoders (:class:`JointReadings`, in the driver's own joint order, by name),
the ground reaction wrench of each ankle F/T sensor moved to its sole
(:class:`~closedloop_walking.core.force_control.SoleWrench`) and the IMU
(:class:`ImuReading`), all taken at one instant, stamped ``stamp_ns``. The controller answers
with a :class:`JointCommand`: a position for every joint of the driver, by name, stamped with
the tick it answers. :class:`~closedloop_walking.core.sensor_map.SensorMap` maps the driver's
joints onto the controller model's.

:class:`BaseState` is the pose and twist of the base body. A driver may provide one (motion
capture, its own odometry); the simulator provides the ground truth. The controller never
reads it: the estimator (:mod:`~closedloop_walking.core.estimation`) rebuilds the base from the
IMU and the leg kinematics, and a base state serves only to evaluate a run.

Frames: ``world`` is z up (REP-103). Quaternions are (w, x, y, z). Arrays are float64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.force_control import SoleWrench


@dataclass(frozen=True, eq=False)
class JointReadings:
    """The joint encoders and servo torques, one value per name, in the driver's order."""

    names: tuple[str, ...]
    positions_rad: np.ndarray
    """Joint angles [rad]."""
    velocities_radps: np.ndarray
    """Joint velocities [rad/s]."""
    efforts_nm: np.ndarray
    """Servo torques [N·m] (informative: the controller does not use them)."""


@dataclass(frozen=True, eq=False)
class ImuReading:
    """The IMU: its frame's orientation in the world, its gyro and its accelerometer."""

    orientation_wxyz: np.ndarray
    """IMU frame orientation in the world frame (w, x, y, z)."""
    angular_velocity_radps: np.ndarray
    """Gyro [rad/s], IMU frame."""
    linear_acceleration_mps2: np.ndarray
    """Accelerometer (proper acceleration, gravity included: +9.81 m/s² up at rest) [m/s²],
    IMU frame."""


@dataclass(frozen=True, eq=False)
class BaseState:
    """Pose and twist of the base body's origin (for evaluation; the controller never reads
    it)."""

    position_m: np.ndarray
    """Base origin in the world frame [m]."""
    quat_wxyz: np.ndarray
    """Base orientation in the world frame (w, x, y, z)."""
    linear_velocity_mps: np.ndarray
    """Velocity of the base origin [m/s], world frame."""
    angular_velocity_radps: np.ndarray
    """Angular velocity of the base [rad/s], world frame."""


@dataclass(frozen=True, eq=False)
class SensorReadings:
    """Everything the controller reads at one tick, taken at ``stamp_ns`` [ns]."""

    stamp_ns: int
    joints: JointReadings
    wrenches: dict[Foot, SoleWrench]
    """Ground reaction on each foot at its sole frame, in the sole frame (+f_z up)."""
    imu: ImuReading


@dataclass(frozen=True, eq=False)
class JointCommand:
    """Joint position commands [rad] by name, answering the tick stamped ``stamp_ns`` [ns]
    (0: no particular tick)."""

    stamp_ns: int
    names: tuple[str, ...]
    positions_rad: np.ndarray
