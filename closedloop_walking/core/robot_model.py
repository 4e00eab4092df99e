"""The whole-body controller's kinematic model of the robot (pinocchio, floating base).

mc_rtc-style position control (Sec. VII) integrates the QP's accelerations on the
controller's own *control robot*; this module is that robot's kinematics: a free-flyer
pinocchio model built from a URDF or MJCF file, with

- named joints locked at their half-sitting value (``buildReducedModel``): JVRC-1's twelve
  finger joints, ten of which are URDF ``<mimic>`` joints pinocchio cannot load as such;
- one operational frame per sole (``left_sole``, ``right_sole``), rigidly attached to the
  foot body at a given offset (the robot file's ``model.*_sole_position_m``; JVRC-1: the
  centre of the ankle-pitch collision mesh's bounding box, x in [−0.095, 0.157] m, y in
  [−0.05, 0.05] m, bottom 0.1077 m below the link frame: (0.031, 0, −0.1077) m);
- the chest (torso) body frame, for the chest orientation task;
- the half-sitting configuration, base oriented so that the soles are level (their mean
  orientation is the world's) and placed so that their midpoint is at the world origin.

Conventions. Configurations ``q`` (nq) and velocities ``v`` (nv) are pinocchio's: the base
velocity is in the base frame, the base position in the world. Spatial quantities returned
here are in pinocchio's LOCAL_WORLD_ALIGNED convention: linear part (rows 0-2, the frame
origin's velocity in the world frame) then angular part (rows 3-5, world frame). A
*drift* is J̇ v, the classical acceleration with zero joint accelerations, so that a frame's
classical acceleration is ``J a + drift`` and the CoM's ``J_com a + com_drift``.

Per tick, :meth:`RobotModel.update` runs one kinematics pass (forward kinematics with
velocities, joint Jacobians, frame placements, CoM and its Jacobian); frame Jacobians,
velocities and drifts are then read out of it, each at most once per update.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from closedloop_walking.core.config import ConfigError, ModelConfig, RobotConfig, load_robot_config
from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.robot_description import resolve_model_file

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
SOLE_FRAME_NAMES = {Foot.LEFT: "left_sole", Foot.RIGHT: "right_sole"}
"""Names of the operational sole frames added to the model."""


@dataclass(frozen=True)
class RobotModelSpec:
    """Everything robot-specific the model needs, as plain values.

    ``foot_bodies`` maps each foot to the body (link) its sole is attached to; the sole frame
    is that body's frame translated by ``sole_offsets_in_foot_m[foot]`` [m] (in the body
    frame), with the body's orientation. ``half_sitting_rad`` gives joint angles [rad] by
    name (missing joints: 0); ``locked_joints`` are removed from the model, held at their
    half-sitting value. ``chest_body`` is the body of the chest orientation task,
    ``base_body`` the floating base's (the pelvis; empty: the root joint's frame).
    """

    model_path: str
    foot_bodies: Mapping[Foot, str]
    sole_offsets_in_foot_m: Mapping[Foot, tuple[float, float, float]]
    chest_body: str
    half_sitting_rad: Mapping[str, float] = field(default_factory=dict)
    locked_joints: tuple[str, ...] = ()
    name: str = ""
    base_body: str = ""

    @staticmethod
    def from_config(model: ModelConfig, name: str = "", robot_file=None) -> RobotModelSpec:
        """The spec of a robot file's ``model`` section (its model file found by
        :func:`~closedloop_walking.core.robot_description.resolve_model_file`, or
        ``robot_file``); the chest is ``model.chest_body``, else ``model.base_body``."""
        description = resolve_model_file(model, robot_file)
        return RobotModelSpec(
            str(description.path),
            {Foot.LEFT: model.left_foot_body, Foot.RIGHT: model.right_foot_body},
            {Foot.LEFT: model.left_sole_position_m, Foot.RIGHT: model.right_sole_position_m},
            model.chest_body or model.base_body,
            dict(model.half_sitting),
            tuple(model.locked_joints),
            name,
            model.base_body,
        )


def model_spec(robot: str | RobotConfig, robot_file=None) -> RobotModelSpec:
    """The model arguments of a robot: a name of ``config/robots/`` or a loaded robot file."""
    config = load_robot_config(robot) if isinstance(robot, str) else robot
    return RobotModelSpec.from_config(config.model, config.name, robot_file)


def load_floating_base_model(model_path: str | Path) -> pin.Model:
    """A pinocchio model whose first joint is a free flyer, from a URDF or MJCF file.

    A URDF gets a free-flyer root joint; an MJCF keeps its own ``<freejoint>`` if it has one
    (Menagerie humanoids do), else gets one.
    """
    path = Path(model_path)
    if not path.is_file():
        raise ConfigError("model_path", f"no such model file: {path}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".urdf":
            return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        if suffix == ".xml":
            model = pin.buildModelFromMJCF(str(path))
            if model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer":
                return model
            return pin.buildModelFromMJCF(str(path), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as exc:
        raise ConfigError("model_path", f"pinocchio cannot load {path}: {exc}") from exc
    raise ConfigError("model_path", f"expected a .urdf or MJCF .xml file, got {path.name}")


class RobotModel:
    """Floating-base kinematics of the control robot; see the module docstring."""

    def __init__(self, spec: RobotModelSpec):
        self.spec = spec
        full = load_floating_base_model(spec.model_path)
        self.model = self._reduced(full, spec)
        self.sole_frames = {foot: self._add_sole_frame(foot, spec) for foot in Foot}
        self.chest_frame = self._frame_id(spec.chest_body, "chest_body")
        self.base_frame = (
            self._frame_id(spec.base_body, "base_body") if spec.base_body else self._root_frame()
        )
        self.data = self.model.createData()
        self.joint_names = tuple(self.model.names[2:])
        self._check_joints()
        self._q_index = np.array([self.model.joints[j].idx_q for j in range(2, self.model.njoints)])
        self._v_index = np.array([self.model.joints[j].idx_v for j in range(2, self.model.njoints)])
        self.mass_kg = float(pin.computeTotalMass(self.model))
        self._zero_v = np.zeros(self.model.nv)
        self._frame_cache: dict[str, dict[int, np.ndarray]] = {"J": {}, "v": {}, "a": {}}
        self.half_sitting_q = self._half_sitting(spec.half_sitting_rad)
        self.update(self.half_sitting_q, self._zero_v)

    # ------------------------------------------------------------------ construction
    @staticmethod
    def _reduced(full: pin.Model, spec: RobotModelSpec) -> pin.Model:
        unknown = [name for name in spec.locked_joints if not full.existJointName(name)]
        if unknown:
            raise ConfigError("locked_joints", f"no such joint in the model: {unknown}")
        reference = pin.neutral(full)
        for name, angle in spec.half_sitting_rad.items():
            if full.existJointName(name) and full.joints[full.getJointId(name)].nq == 1:
                reference[full.joints[full.getJointId(name)].idx_q] = angle
        locked = [full.getJointId(name) for name in spec.locked_joints]
        return pin.buildReducedModel(full, locked, reference) if locked else full

    def _frame_id(self, body: str, key: str) -> int:
        if not self.model.existFrame(body):
            raise ConfigError(key, f"no frame {body!r} in the model")
        return self.model.getFrameId(body)

    def _root_frame(self) -> int:
        """The first frame on the floating base (its joint frame)."""
        return next(i for i, f in enumerate(self.model.frames) if f.parentJoint == 1)

    def _add_sole_frame(self, foot: Foot, spec: RobotModelSpec) -> int:
        if foot not in spec.foot_bodies or foot not in spec.sole_offsets_in_foot_m:
            raise ConfigError("foot_bodies", f"no body or sole offset for the {foot.value} foot")
        try:
            offset = require_finite("sole offset", spec.sole_offsets_in_foot_m[foot], (3,))
        except InvalidInputError as exc:
            raise ConfigError("sole_offsets_in_foot_m", str(exc)) from None
        body = self.model.frames[self._frame_id(spec.foot_bodies[foot], "foot_bodies")]
        placement = body.placement * pin.SE3(np.eye(3), offset)
        frame = pin.Frame(
            SOLE_FRAME_NAMES[foot], body.parentJoint, placement, pin.FrameType.OP_FRAME
        )
        return self.model.addFrame(frame)

    def _check_joints(self) -> None:
        for j in range(2, self.model.njoints):
            if self.model.joints[j].nq != 1 or self.model.joints[j].nv != 1:
                name = self.model.names[j]
                raise ConfigError("model_path", f"joint {name!r}: only 1-DoF joints supported")

    def _half_sitting(self, posture_rad: Mapping[str, float]) -> np.ndarray:
        locked = set(self.spec.locked_joints)
        unknown = [n for n in posture_rad if n not in self.joint_names and n not in locked]
        if unknown:
            raise ConfigError("half_sitting_rad", f"no such joint in the model: {unknown}")
        q = pin.neutral(self.model)
        for name, angle in posture_rad.items():
            if name in self.joint_names:
                q[self.model.joints[self.model.getJointId(name)].idx_q] = float(angle)
        # level the soles (mean orientation: identity), then put their midpoint at the
        # origin and their mean height at zero
        pin.framesForwardKinematics(self.model, self.data, q)
        soles = [self.data.oMf[self.sole_frames[foot]] for foot in Foot]
        mean_rotation = pin.exp3(0.5 * (pin.log3(soles[0].rotation) + pin.log3(soles[1].rotation)))
        q[3:7] = pin.Quaternion(mean_rotation.T).coeffs()
        pin.framesForwardKinematics(self.model, self.data, q)
        soles = [self.data.oMf[self.sole_frames[foot]].translation for foot in Foot]
        q[:3] -= 0.5 * (soles[0] + soles[1])
        return q

    # ------------------------------------------------------------------ per tick
    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """One kinematics pass at configuration ``q`` and velocity ``v`` (zero acceleration,
        so that accelerations read afterwards are drifts J̇ v)."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q, v, self._zero_v)
        pin.computeJointJacobians(m, d)
        pin.updateFramePlacements(m, d)
        pin.centerOfMass(m, d, pin.KinematicLevel.ACCELERATION, False)
        pin.jacobianCenterOfMass(m, d, False)
        self.q, self.v = q, v
        for cache in self._frame_cache.values():
            cache.clear()

    @property
    def com_m(self) -> np.ndarray:
        """CoM position in the world [m]."""
        return self.data.com[0]

    @property
    def com_velocity_mps(self) -> np.ndarray:
        return self.data.vcom[0]

    @property
    def com_jacobian(self) -> np.ndarray:
        """J_com (3, nv): CoM velocity = J_com v."""
        return self.data.Jcom

    @property
    def com_drift_mps2(self) -> np.ndarray:
        """J̇_com v [m/s²]: the CoM's acceleration at zero joint accelerations."""
        return self.data.acom[0]

    def placement(self, frame: int) -> pin.SE3:
        """Pose of ``frame`` in the world (the object is pinocchio's: copy to keep it)."""
        return self.data.oMf[frame]

    def jacobian(self, frame: int) -> np.ndarray:
        """(6, nv) LOCAL_WORLD_ALIGNED Jacobian of ``frame`` (linear rows, angular rows)."""
        return self._cached("J", frame, pin.getFrameJacobian)

    def velocity(self, frame: int) -> np.ndarray:
        """(6,) LOCAL_WORLD_ALIGNED velocity of ``frame``: origin [m/s], angular [rad/s]."""
        return self._cached("v", frame, _frame_velocity)

    def drift(self, frame: int) -> np.ndarray:
        """(6,) J̇ v: classical acceleration of ``frame`` at zero joint accelerations."""
        return self._cached("a", frame, _frame_drift)

    def _cached(self, kind: str, frame: int, compute) -> np.ndarray:
        cache = self._frame_cache[kind]
        value = cache.get(frame)
        if value is None:
            value = cache[frame] = compute(self.model, self.data, frame, _LWA)
        return value

    def sole_placement(self, foot: Foot) -> pin.SE3:
        return self.placement(self.sole_frames[foot])

    # ------------------------------------------------------------------ joints
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_q_index(self) -> np.ndarray:
        """Indices in ``q`` of :attr:`joint_names` (in that order)."""
        return self._q_index

    @property
    def joint_v_index(self) -> np.ndarray:
        """Indices in ``v`` of :attr:`joint_names` (in that order)."""
        return self._v_index

    @property
    def lower_limits_rad(self) -> np.ndarray:
        return self.model.lowerPositionLimit[self._q_index]

    @property
    def upper_limits_rad(self) -> np.ndarray:
        return self.model.upperPositionLimit[self._q_index]

    @property
    def velocity_limits_radps(self) -> np.ndarray:
        """Joint speed limits [rad/s]; ``inf`` where the model file gives none."""
        limits = self.model.velocityLimit[self._v_index].copy()
        limits[~(limits > 0.0) | (limits > 1e10)] = np.inf
        return limits

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """The joint angles of ``q`` [rad], in :attr:`joint_names` order."""
        return q[self._q_index]

    def integrate(self, q: np.ndarray, v_dt: np.ndarray) -> np.ndarray:
        """q ⊕ v_dt on the configuration manifold (the base on SE(3))."""
        return pin.integrate(self.model, q, v_dt)


def _frame_velocity(model, data, frame: int, reference) -> np.ndarray:
    return pin.getFrameVelocity(model, data, frame, reference).vector


def _frame_drift(model, data, frame: int, reference) -> np.ndarray:
    return pin.getFrameClassicalAcceleration(model, data, frame, reference).vector


def frame_yaw_rad(placement: pin.SE3) -> float:
    """Heading of a frame: the angle of its x axis projected on the world's xy plane [rad]."""
    rotation = placement.rotation
    return math.atan2(rotation[1, 0], rotation[0, 0])  # np.arctan2's value, on floats
