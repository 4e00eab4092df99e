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
- with ``model.ankle_compliance`` (the rubber bush of HRP feet, Sec. II-C, VII-D), per foot
  instead: ankle → a massless jointless *sensor body* at the sole frame carrying the F/T site
  → a sole plate of ``plate_mass_kg`` (taken from the foot body's mass) on three passive
  spring-dampers pivoting at the sole centre, :data:`BUSH_JOINTS` (a vertical slide, a roll
  and a pitch hinge, no servo) → the sole geom. The sensor sits between the ankle and the
  bush, as on HRP robots: it reads the ground reaction minus the plate's weight and inertia,
  in the sole frame of the controller's rigid model; the bush slides start at their standing
  deflection;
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

from closedloop_walking.core.config import AnkleComplianceConfig, RobotConfig
from closedloop_walking.core.robot_description import RobotDescription
from sim_bridge.terrain import Terrain, add_terrain, apply_soft_ground

FEET = ("left", "right")
"""Foot order of every per-foot tuple of this package."""
SOLE_PLATE_THICKNESS_M = 0.01
"""Height of the sole contact box above the sole surface [m] (its bottom face is the sole)."""
SIM_PREFIX = "sim_"
"""Prefix of every element the builder adds (sites, sensors, bodies), avoiding name clashes."""
BUSH_JOINTS = (
    ((0.0, 0.0, 1.0), "vertical", mujoco.mjtJoint.mjJNT_SLIDE),
    ((1.0, 0.0, 0.0), "roll", mujoco.mjtJoint.mjJNT_HINGE),
    ((0.0, 1.0, 0.0), "pitch", mujoco.mjtJoint.mjJNT_HINGE),
)
"""The bush's joints between the F/T sensor body and the sole plate, in kinematic order:
(axis in the sole frame, kind, type); joint ``sim_<foot>_bush_<kind>``, no servo."""
PLATE_CONTACT_TIMECONST_STEPS = 2.0
"""Contact time constant of a compliant sole plate, in physics steps (``solref[0]``; MuJoCo's
stiffest without its safety clamp). MuJoCo's default 0.02 s is a floor about as stiff as the
bush under the light plate (7e5 N/m for JVRC-1's two soles) and, with it, the robot bounced
on its soles at 12 Hz between 0 and 2 m g; at 2 ms (JVRC-1, 1 ms physics) the floor is
3.6e7 N/m, rigid next to the bush, and the bounce is gone in 50 ms."""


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
    """The F/T sites, at the sole frame of the foot body (the controller's sole frame)."""
    sole_geom_ids: tuple[int, int]
    """The colliding sole boxes."""
    sole_body_ids: tuple[int, int]
    """The bodies of the sole boxes (with ankle compliance: the sole plates below the bush)."""
    foot_body_ids: tuple[int, int]
    """The foot bodies (``model.*_foot_body``) that carry the F/T sensors."""

    @property
    def mass_kg(self) -> float:
        """Total mass of the robot [kg]."""
        return float(self.model.body_subtreemass[0])

    @property
    def mass_below_sensors_kg(self) -> float:
        """Mass below the two F/T sensors [kg] (the sole plates of ``model.ankle_compliance``;
        0 with rigid ankles): standing at rest, the sensors read (m − this) g together."""
        bodies = self.model.site_bodyid[list(self.sole_site_ids)]
        return float(self.model.body_subtreemass[bodies].sum())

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
    """A position servo per hinge/slide joint of the model file, in joint order; returns the
    joint names."""
    names = []
    for joint in spec.joints:
        if joint.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            continue
        if joint.name.startswith(SIM_PREFIX):  # the builder's own passive joints (the bush)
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


def add_compliant_plate(
    sensor_body: mujoco.MjsBody,
    foot_body: mujoco.MjsBody,
    compliance: AnkleComplianceConfig,
    foot: str,
    path: Path,
) -> mujoco.MjsBody:
    """The sole plate hanging from the F/T sensor body on the bush's three spring-dampers
    (``model.ankle_compliance``), pivots at the sole centre; its mass comes out of the foot
    body (mass and inertia scaled alike), so the robot's total mass is unchanged."""
    plate_kg = compliance.plate_mass_kg
    if not foot_body.mass > plate_kg:
        key = "model.ankle_compliance.plate_mass_kg"
        reason = f"{key}: must be below the mass of {foot_body.name} ({foot_body.mass:g} kg)"
        raise ModelBuildError(path, f"{reason}, which carries the sole plate")
    scale = (foot_body.mass - plate_kg) / foot_body.mass
    foot_body.mass -= plate_kg
    foot_body.fullinertia = scale * np.asarray(foot_body.fullinertia)
    foot_body.inertia = scale * np.asarray(foot_body.inertia)
    plate = sensor_body.add_body(name=f"{SIM_PREFIX}{foot}_sole")
    for axis, kind, joint_type in BUSH_JOINTS:
        stiffness, damping, armature = compliance_joint_values(compliance, kind)
        plate.add_joint(
            name=f"{SIM_PREFIX}{foot}_bush_{kind}", type=joint_type, axis=axis,
            stiffness=[stiffness, 0.0, 0.0], damping=[damping, 0.0, 0.0], armature=armature,
        )  # fmt: skip
    return plate


def compliance_joint_values(
    compliance: AnkleComplianceConfig, kind: str
) -> tuple[float, float, float]:
    """(stiffness, damping, armature) of one bush joint, ``kind`` in ``BUSH_JOINTS``:
    [N/m, N·s/m, kg] for the vertical slide, [N·m/rad, N·m·s/rad, kg·m²] for the hinges."""
    if kind == "vertical":
        return (compliance.vertical_stiffness_n_per_m, compliance.vertical_damping_n_s_per_m,
                compliance.vertical_armature_kg)  # fmt: skip
    stiffness = getattr(compliance, f"{kind}_stiffness_n_m_per_rad")
    damping = getattr(compliance, f"{kind}_damping_n_m_s_per_rad")
    return stiffness, damping, compliance.hinge_armature_kg_m2


def _add_sole(
    spec: mujoco.MjSpec, robot: RobotConfig, foot: str, path: Path, physics_dt_s: float
) -> None:
    model = robot.model
    foot_body = _body(spec, getattr(model, f"{foot}_foot_body"), f"model.{foot}_foot_body", path)
    position = getattr(model, f"{foot}_sole_position_m")
    compliance = model.ankle_compliance
    if compliance is None:
        plate = sensor_body = foot_body.add_body(name=f"{SIM_PREFIX}{foot}_sole", pos=position)
    else:
        sensor_body = foot_body.add_body(name=f"{SIM_PREFIX}{foot}_ft", pos=position)
        plate = add_compliant_plate(sensor_body, foot_body, compliance, foot, path)
    half = [0.5 * robot.feet.sole_length_m, 0.5 * robot.feet.sole_width_m]
    geom = plate.add_geom(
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
    if compliance is not None:
        geom.mass = compliance.plate_mass_kg
        geom.solref = [PLATE_CONTACT_TIMECONST_STEPS * physics_dt_s, 1.0]
    site = sensor_body.add_site(name=f"{SIM_PREFIX}{foot}_sole")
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
        _add_sole(spec, robot, foot, path, physics_dt_s)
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
    """qpos of the half-sitting robot with the sole centres' midpoint at (0, 0, 0), the bush
    slides (if any) at their standing deflection."""
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    qpos[robot.qpos_addresses] = robot.half_sitting_rad
    for address, value in robot.bush_preload_m:
        qpos[address] = value
    free = robot.free_qpos_address
    qpos[free : free + 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    soles = data.xpos[list(robot.sole_body_ids)]
    qpos[free : free + 2] -= soles[:, :2].mean(axis=0)
    qpos[free + 2] -= soles[:, 2].min()
    return qpos


def _bush_preload_m(model: mujoco.MjModel, robot: RobotConfig) -> tuple[tuple[int, float], ...]:
    """(qpos address, deflection [m]) of each vertical bush slide standing on both soles: half
    the weight above the sole plates over K_z (none without ``model.ankle_compliance``)."""
    compliance = robot.model.ankle_compliance
    if compliance is None:
        return ()
    above_n = (model.body_subtreemass[0] - len(FEET) * compliance.plate_mass_kg) * float(
        np.linalg.norm(model.opt.gravity)
    )
    deflection_m = above_n / len(FEET) / compliance.vertical_stiffness_n_per_m
    joints = (model.joint(f"{SIM_PREFIX}{foot}_bush_vertical").id for foot in FEET)
    return tuple((int(model.jnt_qposadr[j]), deflection_m) for j in joints)


@dataclass(frozen=True)
class BuiltRobotParts:
    """Indices found in the compiled model, before the standing posture is computed."""

    qpos_addresses: np.ndarray
    dof_addresses: np.ndarray
    half_sitting_rad: np.ndarray
    free_qpos_address: int
    sole_body_ids: tuple[int, int]
    bush_preload_m: tuple[tuple[int, float], ...]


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
    sole_geoms = tuple(model.geom(f"{SIM_PREFIX}{foot}_sole").id for foot in FEET)
    sole_bodies = tuple(int(model.geom_bodyid[g]) for g in sole_geoms)
    parts = BuiltRobotParts(qpos_addresses, dof_addresses, half_sitting,
                            int(model.jnt_qposadr[free_joint]), sole_bodies,
                            _bush_preload_m(model, robot))  # fmt: skip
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
        sole_geom_ids=sole_geoms,
        sole_body_ids=sole_bodies,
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
