"""A floating-base MuJoCo humanoid from a packaged model file and the robot's YAML.

:func:`build_robot` edits the model with :class:`mujoco.MjSpec` so that it behaves like the
position-controlled humanoids of the paper (Sec. VI–VII):

- a free joint on the root body (URDF imports are fixed-base; an MJCF free joint is kept);
- URDF: every ``visual`` and ``collision`` element is dropped (MuJoCo reads neither
  ``package://`` paths nor DAE meshes; the dynamics only need the inertias), ``fusestatic``
  is off so that jointless links (sensor frames, sole plates) stay bodies; MJCF: the model's
  own actuators, sensors, keyframes and world geoms (a floor) are removed and its geoms stop
  colliding;
- joints of ``model.locked_joints`` are welded at zero (JVRC-1's finger mimic joints);
- a position servo on every other joint, ``tau = kp (q_cmd - q) - kd q_dot``, control range =
  joint range, with the armature of ``model.armature``;
- per foot, a massless jointless *sole plate* body at the sole frame with the only colliding
  geom of the robot: a box whose bottom face is the sole rectangle of the YAML
  (``feet.sole_length_m`` x ``feet.sole_width_m``), the controller's support polygon; a site
  at the sole centre carries ``force`` and ``torque`` sensors. MuJoCo reports the wrench the
  foot exerts on the plate, in the site frame; the plate being massless, the ground reaction
  on the sole is exactly its negative (:mod:`sim_bridge.simulator` reports that);
- an IMU site (``framequat``, ``gyro``, ``accelerometer``) on ``model.imu_body``;
- the half-sitting posture as initial state, soles level on the ground, centred on the origin.

Collision filtering: soles have ``contype=1, conaffinity=0``, terrain ``contype=0,
conaffinity=1``, every other geom ``0, 0``: only sole–terrain contacts exist, as the
controller assumes. Sole geoms have ``priority=1``, so their friction and ``solref`` /
``solimp`` decide each contact (:mod:`sim_bridge.terrain` sets them for soft ground).

A file that cannot be built raises :class:`ModelBuildError` naming the file and why.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from closedloop_walking.core.config import RobotConfig
from closedloop_walking.core.robot_description import RobotDescription
from sim_bridge.terrain import Terrain, add_terrain, apply_soft_ground

FEET = ("left", "right")
"""Foot order of every per-foot tuple of this package."""
SOLE_PLATE_THICKNESS_M = 0.01
"""Height of the sole contact box above the sole surface [m] (its bottom face is the sole)."""
SIM_PREFIX = "sim_"
"""Prefix of every element the builder adds (sites, sensors, bodies), avoiding name clashes."""


class ModelBuildError(ValueError):
    """A model file that cannot become a simulated robot: ``"<file>: <reason>"``."""

    def __init__(self, source: str | Path, reason: str) -> None:
        super().__init__(str(source), reason)
        self.source = str(source)
        self.reason = reason

    def __str__(self) -> str:
        return f"{self.source}: {self.reason}"


@dataclass(frozen=True)
class BuiltRobot:
    """A compiled robot and the indices the simulator reads it through.

    Per-foot tuples are in :data:`FEET` order. ``joint_names`` is the order of every command
    and joint vector; actuator ``i`` drives joint ``joint_names[i]``.
    """

    model: mujoco.MjModel
    source: Path
    joint_names: tuple[str, ...]
    qpos_addresses: np.ndarray
    """``qpos`` index of each commanded joint."""
    dof_addresses: np.ndarray
    """``qvel`` index of each commanded joint."""
    control_range_rad: np.ndarray
    """(n, 2) lower and upper joint limit [rad] (±inf if unlimited)."""
    half_sitting_rad: np.ndarray
    """Half-sitting joint angles [rad], the default command."""
    initial_qpos: np.ndarray
    """Full ``qpos`` of the robot standing in half-sitting, soles on z = 0."""
    base_body_id: int
    imu_site_id: int
    sole_site_ids: tuple[int, int]
    sole_geom_ids: tuple[int, int]
    sole_body_ids: tuple[int, int]
    foot_body_ids: tuple[int, int]

    @property
    def mass_kg(self) -> float:
        """Total mass of the robot [kg]."""
        return float(self.model.body_subtreemass[0])

    def sensor_slice(self, name: str) -> slice:
        """The ``sensordata`` range of the sensor this builder added as ``name``."""
        sensor = self.model.sensor(SIM_PREFIX + name)
        start = int(sensor.adr[0])
        return slice(start, start + int(sensor.dim[0]))


# --- loading ----------------------------------------------------------------------------------


def _urdf_for_mujoco(path: Path, locked: tuple[str, ...]) -> str:
    """The URDF text MuJoCo can import: no meshes, locked joints fixed, fusestatic off."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as error:
        raise ModelBuildError(path, f"cannot read the URDF ({error})") from None
    if root.tag != "robot":
        raise ModelBuildError(path, f"not a URDF: top element <{root.tag}>, expected <robot>")
    for link in root.iter("link"):
        for element in link.findall("visual") + link.findall("collision"):
            link.remove(element)
    joints = {joint.get("name"): joint for joint in root.iter("joint")}
    for name in locked:
        if name not in joints:
            raise ModelBuildError(path, f"model.locked_joints: no joint {name!r} in the model")
        joints[name].set("type", "fixed")
    for joint in joints.values():
        for mimic in joint.findall("mimic"):
            if joint.get("type") == "fixed" or mimic.get("joint") in locked:
                joint.remove(mimic)
    for old in root.findall("mujoco"):
        root.remove(old)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", fusestatic="false", discardvisual="true")
    return ET.tostring(root, encoding="unicode")


def _load_spec(description: RobotDescription, locked: tuple[str, ...]) -> mujoco.MjSpec:
    path = description.path
    try:
        if description.format == "urdf":
            spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(path, locked))
        else:
            spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as error:  # mujoco's parse errors
        raise ModelBuildError(path, f"MuJoCo cannot load it: {error}") from None
    spec.compiler.fusestatic = False
    if description.format == "mjcf":
        _strip_mjcf(spec, path, locked)
    return spec


def _strip_mjcf(spec: mujoco.MjSpec, path: Path, locked: tuple[str, ...]) -> None:
    """Remove what the simulation replaces: actuators, sensors, keyframes, floors; lock."""
    for element in list(spec.actuators) + list(spec.sensors) + list(spec.keys):
        spec.delete(element)
    for geom in list(spec.worldbody.geoms):
        spec.delete(geom)
    joints = {joint.name: joint for joint in spec.joints}
    for name in locked:
        if name not in joints:
            raise ModelBuildError(path, f"model.locked_joints: no joint {name!r} in the model")
        spec.delete(joints[name])
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0


# --- editing ----------------------------------------------------------------------------------


def _body(spec: mujoco.MjSpec, name: str, key: str, path: Path) -> mujoco.MjsBody:
    body = spec.body(name) if name else None
    if body is None:
        bodies = ", ".join(b.name for b in spec.bodies if b.name)
        raise ModelBuildError(path, f"{key}: no body {name!r} in the model (bodies: {bodies})")
    return body


def _add_free_joint(spec: mujoco.MjSpec, path: Path) -> None:
    tops = list(spec.worldbody.bodies)
    if len(tops) != 1:
        raise ModelBuildError(path, f"expected one root body, found {[b.name for b in tops]}")
    top = tops[0]
    if not any(joint.type == mujoco.mjtJoint.mjJNT_FREE for joint in top.joints):
        top.add_freejoint(name=SIM_PREFIX + "root")


def _add_servos(spec: mujoco.MjSpec, robot: RobotConfig) -> list[str]:
    """A position servo per hinge/slide joint, in joint order; returns the joint names."""
    names = []
    for joint in spec.joints:
        if joint.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            continue
        kp, kd = robot.model.servo_gains(joint.name)
        joint.armature = robot.model.armature
        actuator = spec.add_actuator(name=SIM_PREFIX + joint.name, target=joint.name)
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.set_to_position(kp=kp, kv=kd)
        limited = joint.limited == mujoco.mjtLimited.mjLIMITED_TRUE or (
            joint.limited == mujoco.mjtLimited.mjLIMITED_AUTO and joint.range[0] < joint.range[1]
        )
        if limited:
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            actuator.ctrlrange = joint.range
        names.append(joint.name)
    return names


def _add_sole(spec: mujoco.MjSpec, robot: RobotConfig, foot: str, path: Path) -> None:
    model = robot.model
    foot_body = _body(spec, getattr(model, f"{foot}_foot_body"), f"model.{foot}_foot_body", path)
    plate = foot_body.add_body(
        name=f"{SIM_PREFIX}{foot}_sole", pos=getattr(model, f"{foot}_sole_position_m")
    )
    half = [0.5 * robot.feet.sole_length_m, 0.5 * robot.feet.sole_width_m]
    plate.add_geom(
        name=f"{SIM_PREFIX}{foot}_sole",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[*half, 0.5 * SOLE_PLATE_THICKNESS_M],
        pos=[0.0, 0.0, 0.5 * SOLE_PLATE_THICKNESS_M],
        density=0.0,
        contype=1,
        conaffinity=0,
        condim=3,
        priority=1,
        friction=[model.sole_friction, 0.005, 0.0001],
        rgba=[0.2, 0.6, 0.9, 1.0],
    )
    site = plate.add_site(name=f"{SIM_PREFIX}{foot}_sole")
    for kind, sensor_type in (("force", "mjSENS_FORCE"), ("torque", "mjSENS_TORQUE")):
        spec.add_sensor(
            name=f"{SIM_PREFIX}{foot}_sole_{kind}",
            type=getattr(mujoco.mjtSensor, sensor_type),
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=site.name,
        )


def _add_imu(spec: mujoco.MjSpec, robot: RobotConfig, path: Path) -> None:
    name = robot.model.imu_body or robot.model.base_body
    body = _body(spec, name, "model.imu_body", path) if name else list(spec.worldbody.bodies)[0]
    body.add_site(name=SIM_PREFIX + "imu", pos=robot.model.imu_position_m)
    for kind, sensor_type in (
        ("imu_quat", "mjSENS_FRAMEQUAT"),
        ("imu_gyro", "mjSENS_GYRO"),
        ("imu_accelerometer", "mjSENS_ACCELEROMETER"),
    ):
        spec.add_sensor(
            name=SIM_PREFIX + kind,
            type=getattr(mujoco.mjtSensor, sensor_type),
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=SIM_PREFIX + "imu",
        )


def _set_options(spec: mujoco.MjSpec, physics_dt_s: float) -> None:
    """1 ms implicit-in-velocity physics, elliptic friction cones (see terrain.py)."""
    spec.option.timestep = physics_dt_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0


def build_spec(
    robot: RobotConfig, description: RobotDescription, physics_dt_s: float
) -> tuple[mujoco.MjSpec, list[str]]:
    """The edited robot (no terrain yet) and its commanded joint names."""
    path = description.path
    spec = _load_spec(description, robot.model.locked_joints)
    _add_free_joint(spec, path)
    for foot in FEET:
        _add_sole(spec, robot, foot, path)
    _add_imu(spec, robot, path)
    if robot.model.base_body:
        _body(spec, robot.model.base_body, "model.base_body", path)
    joint_names = _add_servos(spec, robot)
    known = set(joint_names)
    for key in ("half_sitting", "servo_kp_per_joint", "servo_kd_per_joint"):
        for joint, _ in getattr(robot.model, key):
            if joint not in known:
                reason = f"model.{key}.{joint}: no such (unlocked) joint in the model"
                raise ModelBuildError(path, reason)
    _set_options(spec, physics_dt_s)
    return spec, joint_names


# --- compiled model ---------------------------------------------------------------------------


def compile_spec(spec: mujoco.MjSpec, path: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as error:
        raise ModelBuildError(path, f"MuJoCo cannot compile it: {error}") from None


def _standing_qpos(model: mujoco.MjModel, robot: BuiltRobotParts) -> np.ndarray:
    """qpos of the half-sitting robot with the sole centres' midpoint at (0, 0, 0)."""
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    qpos[robot.qpos_addresses] = robot.half_sitting_rad
    free = robot.free_qpos_address
    qpos[free : free + 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    soles = data.site_xpos[list(robot.sole_site_ids)]
    qpos[free : free + 2] -= soles[:, :2].mean(axis=0)
    qpos[free + 2] -= soles[:, 2].min()
    return qpos


@dataclass(frozen=True)
class BuiltRobotParts:
    """Indices found in the compiled model, before the standing posture is computed."""

    qpos_addresses: np.ndarray
    dof_addresses: np.ndarray
    half_sitting_rad: np.ndarray
    free_qpos_address: int
    sole_site_ids: tuple[int, int]


def finish(
    model: mujoco.MjModel, robot: RobotConfig, joint_names: list[str], path: Path
) -> BuiltRobot:
    """The :class:`BuiltRobot` of a compiled model built by :func:`build_spec`."""
    joint_ids = [model.joint(name).id for name in joint_names]
    qpos_addresses = model.jnt_qposadr[joint_ids].copy()
    dof_addresses = model.jnt_dofadr[joint_ids].copy()
    ranges = np.where(
        model.actuator_ctrllimited[:, None].astype(bool),
        model.actuator_ctrlrange,
        np.array([-np.inf, np.inf]),
    )
    posture = robot.model.half_sitting_rad
    half_sitting = np.array([posture.get(name, 0.0) for name in joint_names])
    outside = (half_sitting < ranges[:, 0]) | (half_sitting > ranges[:, 1])
    if outside.any():
        bad = [joint_names[i] for i in np.flatnonzero(outside)]
        raise ModelBuildError(path, f"model.half_sitting: outside the joint limits: {bad}")
    free_joint = int(np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)[0])
    sole_sites = tuple(model.site(f"{SIM_PREFIX}{foot}_sole").id for foot in FEET)
    parts = BuiltRobotParts(
        qpos_addresses, dof_addresses, half_sitting, int(model.jnt_qposadr[free_joint]), sole_sites
    )
    base = robot.model.base_body
    base_id = model.body(base).id if base else int(model.jnt_bodyid[free_joint])
    return BuiltRobot(
        model=model,
        source=path,
        joint_names=tuple(joint_names),
        qpos_addresses=qpos_addresses,
        dof_addresses=dof_addresses,
        control_range_rad=ranges,
        half_sitting_rad=half_sitting,
        initial_qpos=_standing_qpos(model, parts),
        base_body_id=base_id,
        imu_site_id=model.site(SIM_PREFIX + "imu").id,
        sole_site_ids=sole_sites,
        sole_geom_ids=tuple(model.geom(f"{SIM_PREFIX}{foot}_sole").id for foot in FEET),
        sole_body_ids=tuple(model.body(f"{SIM_PREFIX}{foot}_sole").id for foot in FEET),
        foot_body_ids=tuple(int(model.body_parentid[model.site_bodyid[s]]) for s in sole_sites),
    )


def build_robot(
    robot: RobotConfig,
    description: RobotDescription,
    terrain: Terrain,
    physics_dt_s: float = 0.001,
    seed: int = 0,
) -> BuiltRobot:
    """The simulated robot standing on ``terrain`` (seeded by ``seed``)."""
    spec, joint_names = build_spec(robot, description, physics_dt_s)
    add_terrain(spec, terrain, seed)
    model = compile_spec(spec, description.path)
    built = finish(model, robot, joint_names, description.path)
    apply_soft_ground(model, terrain, built.sole_geom_ids, built.sole_body_ids)
    return built
