"""State estimation for the closed loop: the measured pendulum state the IS-MPC runs on.

The closed-loop IS-MPC (Sec. III) consumes the measured CoM, CoM velocity and ZMP; the
force distribution and the admittance tasks (Sec. II-C, V) the measured foot wrenches. On
a position-controlled humanoid none of them is measured directly:

- **Floating base.** Orientation: the IMU's tilt (roll, pitch), with the heading (yaw) of
  the anchor (below), since an IMU's yaw drifts; position: where it must be for the support
  soles to be where they landed (leg kinematics from the anchor); linear velocity: what
  keeps the support soles still, given the gyro and the joint velocities. The anchor is the
  support soles' world poses, captured from the estimate when each one has touched down
  (normal force above a threshold) and taken the load (its normal force the largest), and
  averaged with their normal-force weights while both are on the ground, so that the base
  moves smoothly through double support.
- **CoM and CoM velocity**: the model's centre of mass at the estimated configuration and
  J_com v; the velocity low-pass filtered (first order, time constant in the parameters).
- **ZMP** from both feet's wrenches: the point of the horizontal plane at the support soles'
  mean height where the total moment of the ground reaction has no horizontal component,
  x = (h f_x − τ_y)/f_z, y = (h f_y + τ_x)/f_z with τ about the world origin; a foot whose
  normal force is below the threshold is not in contact and does not count.
- **DCM** x_u = c + ċ/ω (2) with the pendulum's constant ω (1), as in the IS-MPC.
- **Mass** from the summed normal forces, filtered with a period of at least 10 s (Sec. V-B).

Wrenches (:class:`~closedloop_walking.core.force_control.SoleWrench`) are the ground reaction
on each foot, at its sole frame, in the sole frame (+f_z pushes the foot up), as an ankle F/T
sensor reads after transforming to the sole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.external_forces import MassEstimator
from closedloop_walking.core.footsteps import Foot, SolePose
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_model import RobotModel
from closedloop_walking.core.sole_anchor import planned_sole_poses, standing_sole_poses


@dataclass(frozen=True)
class EstimatorParams:
    """Tuning of the estimator (filter constants; the paper's mc_rtc implies them).

    ``contact_force_n``: normal force above which a sole counts as on the ground [N].
    ``com_velocity_time_constant_s``: first-order filter of the CoM velocity (0: none) [s].
    ``mass_filter_period_s``: time constant of the mass filter, >= 10 s (Sec. V-B).
    """

    contact_force_n: float = 30.0
    com_velocity_time_constant_s: float = 0.0
    mass_filter_period_s: float = 10.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.contact_force_n) and self.contact_force_n > 0.0):
            raise InvalidInputError(f"contact_force_n must be > 0 (got {self.contact_force_n})")
        if not (math.isfinite(self.com_velocity_time_constant_s)
                and self.com_velocity_time_constant_s >= 0.0):  # fmt: skip
            raise InvalidInputError(
                f"com_velocity_time_constant_s must be >= 0 (got "
                f"{self.com_velocity_time_constant_s})"
            )


@dataclass(frozen=True)
class Sensors:
    """One sample of the robot's sensors at ``t_s`` [s].

    Joint positions [rad] and velocities [rad/s] in the model's joint order
    (:attr:`RobotModel.joint_names`); the IMU's orientation in the world (3×3 rotation
    world ← IMU) and angular velocity [rad/s] in the IMU frame; one wrench per foot.
    """

    t_s: float
    joint_positions_rad: np.ndarray
    joint_velocities_radps: np.ndarray
    imu_rotation: np.ndarray
    imu_angular_velocity_radps: np.ndarray
    wrenches: dict[Foot, SoleWrench]


@dataclass(frozen=True)
class Estimate:
    """The estimated state at ``t_s`` [s], world frame (x forward, z up).

    ``q``, ``v``: pinocchio configuration and velocity (base velocity in the base frame).
    ``zmp_xy_m`` is None when no sole is on the ground. ``sole_poses``: world pose of each
    sole frame (pinocchio SE3 copies); ``contacts``: which soles are on the ground.
    """

    t_s: float
    q: np.ndarray
    v: np.ndarray
    com_m: np.ndarray
    com_velocity_mps: np.ndarray
    zmp_xy_m: np.ndarray | None
    dcm_xy_m: np.ndarray
    normal_forces_n: dict[Foot, float]
    contacts: dict[Foot, bool]
    sole_poses: dict[Foot, pin.SE3] = field(repr=False)
    mass_kg: float = 0.0


class StateEstimator:
    """Floating base, CoM, ZMP and DCM from the IMU, the joints and the foot wrenches.

    ``model`` is the estimator's own :class:`RobotModel` (not the controller's control
    robot); ``imu_body`` the frame with the IMU's axes (on the base or above joints);
    ``omega_per_s``
    the pendulum's ω (1). :meth:`reset` anchors the estimate: the soles where the model's
    half-sitting puts them, or at given poses.
    """

    def __init__(
        self,
        model: RobotModel,
        imu_body: str,
        omega_per_s: float,
        mass_kg: float,
        params: EstimatorParams | None = None,
    ):
        self.model = model
        self.params = params or EstimatorParams()
        if not model.model.existFrame(imu_body):
            raise InvalidInputError(f"no frame {imu_body!r} in the model for the IMU")
        self._imu_frame = model.model.getFrameId(imu_body)
        self.omega = float(omega_per_s)
        self._mass = MassEstimator(mass_kg, self.params.mass_filter_period_s)
        self._anchors: dict[Foot, pin.SE3] = {}
        self._com_velocity: np.ndarray | None = None
        self._last_t: float | None = None
        self.reset()

    def reset(self, sole_poses: dict[Foot, pin.SE3] | None = None) -> None:
        """Forget the history; both soles on the ground at ``sole_poses`` (default: the
        model's half-sitting, soles level around the world origin)."""
        if sole_poses is None:
            self.model.update(self.model.half_sitting_q, np.zeros(self.model.nv))
            sole_poses = {foot: self.model.sole_placement(foot) for foot in Foot}
        self._anchors = {foot: pin.SE3(pose) for foot, pose in sole_poses.items()}
        self._com_velocity = None
        self._last_t = None

    def standing_soles(self, sensors: Sensors) -> dict[Foot, pin.SE3]:
        """Where the soles of the robot standing on both are, in the start frame the joints
        and the IMU define (:mod:`~closedloop_walking.core.sole_anchor`): the anchor of a
        start without ground truth. Raises InvalidInputError on a non-finite sample."""
        return standing_sole_poses(self.model, self._imu_frame, *self._posture(sensors))

    def planned_soles(
        self, sensors: Sensors, planned: dict[Foot, SolePose], ground_height_m: float = 0.0
    ) -> dict[Foot, pin.SE3]:
        """Where the soles of ``planned`` (the plan's soles on the ground, world planar
        poses) are mid-walk, tilted as the joints and the IMU say, at ``ground_height_m``
        [m] (:func:`~closedloop_walking.core.sole_anchor.planned_sole_poses`): the anchor of
        a restart on the plan in force. Raises InvalidInputError on a non-finite sample."""
        joints, imu_rotation = self._posture(sensors)
        return planned_sole_poses(
            self.model, self._imu_frame, joints, imu_rotation, planned, ground_height_m
        )

    def _posture(self, sensors: Sensors) -> tuple[np.ndarray, np.ndarray]:
        """The sample's joint positions [rad] and IMU orientation, checked finite."""
        n = len(self.model.joint_names)
        joints = require_finite("joint positions", sensors.joint_positions_rad, (n,))
        imu_rotation = require_finite("IMU orientation", sensors.imu_rotation, (3, 3))
        return joints, imu_rotation

    # ------------------------------------------------------------------ per tick
    def update(self, sensors: Sensors) -> Estimate:
        """One estimate from one sensor sample; raises InvalidInputError on a non-finite or
        ill-shaped sample (the caller holds its last command) and leaves the state as it
        was."""
        n = len(self.model.joint_names)
        joints = require_finite("joint positions", sensors.joint_positions_rad, (n,))
        joint_velocities = require_finite("joint velocities", sensors.joint_velocities_radps, (n,))
        imu_rotation = require_finite("IMU orientation", sensors.imu_rotation, (3, 3))
        gyro = require_finite("IMU angular velocity", sensors.imu_angular_velocity_radps, (3,))
        wrenches = {}
        for foot in Foot:
            if foot not in sensors.wrenches:
                raise InvalidInputError(f"no wrench for the {foot.value} foot")
            wrenches[foot] = sensors.wrenches[foot].validated(f"{foot.value} foot")
        forces = {foot: wrenches[foot].normal_force_n for foot in Foot}
        on_ground = {foot: forces[foot] > self.params.contact_force_n for foot in Foot}
        # the anchored soles on the ground carry the base; a sole that just touched down is
        # anchored after this estimate; with none on the ground, the last anchors stay
        support = [foot for foot in Foot if on_ground[foot] and foot in self._anchors]
        if not support:
            support = [foot for foot in Foot if foot in self._anchors]
        weights = _support_weights(support, forces)

        # the IMU's orientation in the base at these joint angles (it may sit above joints,
        # as on Talos' or H1's torso), hence the base's in the world
        q = self.model.half_sitting_q.copy()
        q[self.model.joint_q_index] = joints
        q[:7] = pin.SE3ToXYZQUAT(pin.SE3.Identity())
        self.model.update(q, np.zeros(self.model.nv))
        base_rotation = imu_rotation @ self.model.placement(self._imu_frame).rotation.T
        q[3:7] = pin.Quaternion(base_rotation).coeffs()
        self.model.update(q, np.zeros(self.model.nv))
        # heading from the anchor: rotate the base about z so that the support soles' yaw
        # matches the anchor's (weighted mean of the yaw errors)
        soles = {foot: self.model.sole_placement(foot) for foot in support}
        yaw_error = sum(
            weights[f] * _yaw_of(self._anchors[f].rotation @ soles[f].rotation.T) for f in support
        )
        heading = pin.rpy.rpyToMatrix(0.0, 0.0, yaw_error)
        base_rotation, imu_rotation = heading @ base_rotation, heading @ imu_rotation
        q[3:7] = pin.Quaternion(base_rotation).coeffs()
        self.model.update(q, np.zeros(self.model.nv))
        soles = {foot: self.model.sole_placement(foot) for foot in support}
        offset = sum(
            weights[f] * (self._anchors[f].translation - soles[f].translation) for f in support
        )
        q[:3] = offset
        # base velocity: the IMU turning at the gyro's rate, the support soles still, given
        # the joint velocities (the base's angular and linear rows of J are R_base)
        v = np.zeros(self.model.nv)
        v[self.model.joint_v_index] = joint_velocities
        self.model.update(q, v)
        imu_angular = self.model.velocity(self._imu_frame)[3:]  # from the joints alone
        v[3:6] = base_rotation.T @ (imu_rotation @ gyro - imu_angular)
        self.model.update(q, v)
        sole_velocity = sum(
            weights[foot] * self.model.jacobian(self.model.sole_frames[foot])[:3] @ v
            for foot in support
        )  # fmt: skip
        v[:3] = -base_rotation.T @ sole_velocity
        self.model.update(q, v)

        com, com_velocity = self.model.com_m.copy(), self.model.com_velocity_mps.copy()
        dt = 0.0 if self._last_t is None else max(sensors.t_s - self._last_t, 0.0)
        tau = self.params.com_velocity_time_constant_s
        if self._com_velocity is not None and tau > 0.0:
            blend = 1.0 - math.exp(-dt / tau)
            com_velocity = self._com_velocity + blend * (com_velocity - self._com_velocity)
        poses = {foot: pin.SE3(self.model.sole_placement(foot)) for foot in Foot}
        zmp = zmp_of_wrenches(poses, wrenches, [f for f in Foot if on_ground[f]])
        total = sum(forces[f] for f in Foot if on_ground[f])
        mass = self._mass.update(total, dt) if dt > 0.0 else self._mass.mass_kg

        # commit: a sole that touched down is anchored where it is once it carries the most
        # load (until then it may still be rolling flat onto the ground: anchored at first
        # contact, JVRC-1's estimate climbed 2.5 mm per step); a lifted sole is forgotten
        anchored_load = max((forces[f] for f in support if on_ground[f]), default=-math.inf)
        for foot in Foot:
            if on_ground[foot] and foot not in self._anchors:
                if forces[foot] >= anchored_load:
                    self._anchors[foot] = poses[foot]
            elif not on_ground[foot] and any(on_ground.values()):
                self._anchors.pop(foot, None)
        self._com_velocity, self._last_t = com_velocity, float(sensors.t_s)
        return Estimate(
            t_s=float(sensors.t_s),
            q=q,
            v=v,
            com_m=com,
            com_velocity_mps=com_velocity,
            zmp_xy_m=zmp,
            dcm_xy_m=com[:2] + com_velocity[:2] / self.omega,
            normal_forces_n=forces,
            contacts=on_ground,
            sole_poses=poses,
            mass_kg=mass,
        )


def _support_weights(support: list[Foot], forces: dict[Foot, float]) -> dict[Foot, float]:
    """Normal-force weights of the support soles (equal if the forces are not positive)."""
    if not support:
        raise InvalidInputError("no sole on the ground and no anchor: call reset() first")
    positive = {foot: max(forces[foot], 0.0) for foot in support}
    total = sum(positive.values())
    if total <= 0.0:
        return {foot: 1.0 / len(support) for foot in support}
    return {foot: positive[foot] / total for foot in support}


def _yaw_of(rotation: np.ndarray) -> float:
    """Heading of a rotation: the angle of its x axis in the world's xy plane [rad]."""
    return float(math.atan2(rotation[1, 0], rotation[0, 0]))


def zmp_of_wrenches(poses, wrenches, contacts: list[Foot]) -> np.ndarray | None:
    """ZMP of the soles in ``contacts`` on the plane at their mean height [m], world frame:
    ``poses`` the soles' world poses (SE3), ``wrenches`` their SoleWrenches; None without
    normal force."""
    if not contacts:
        return None
    force, moment = np.zeros(3), np.zeros(3)
    for foot in contacts:
        pose, wrench = poses[foot], wrenches[foot]
        f = pose.rotation @ wrench.force_n
        force += f
        moment += np.cross(pose.translation, f) + pose.rotation @ wrench.torque_nm
    if force[2] <= 0.0:
        return None
    height = float(np.mean([poses[foot].translation[2] for foot in contacts]))
    return np.array(
        [(height * force[0] - moment[1]) / force[2], (height * force[1] + moment[0]) / force[2]]
    )
