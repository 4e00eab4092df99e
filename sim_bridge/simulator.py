"""The plain-Python simulator: joint position commands in, sensor readings out (no ROS).

::

    sim = Simulator(load_robot_config("jvrc1"), terrain=Terrain("flat"), seed=0)
    obs = sim.reset()                       # half-sitting, soles on the ground, t = 0
    for _ in range(1000):
        obs = sim.step(sim.half_sitting)    # one control period (robot's wbc_period_s)
    obs.left_foot.force_n, obs.imu.angular_velocity_radps, obs.time_ns

Time is an integer count of nanoseconds (:attr:`Simulator.time_ns`), advanced by
``physics_dt_ns`` per physics step; a control period is a whole number of physics steps.
Commands are joint angles [rad] in the order of :attr:`Simulator.joint_names`; a bad command
(wrong length, NaN/inf, outside the joint limits, unknown or missing joint names) raises
:class:`InvalidCommandError` before anything changes, and ``step(None)`` holds the last valid
command (what a ROS node does after refusing a message, or when no command came in time).

Observations are frozen dataclasses of read-only numpy copies, taken after the period's last
physics step and a ``mj_forward`` (so sensors, contacts and state refer to the same instant);
they never alias ``mjData``. Same robot, terrain, seed and command sequence give bit-identical
observations. Frames: ``world`` is z up (REP-103); each foot's wrench is the ground reaction
on the sole, at the sole frame origin (the sole centre), in the sole frame (+Fz up when
standing, see :mod:`sim_bridge.robot_builder`); the IMU's gyro and accelerometer are in the
IMU frame, the accelerometer measuring proper acceleration (+9.81 m/s² up at rest).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np

from closedloop_walking.core.config import RobotConfig
from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_description import resolve_model_file
from closedloop_walking.core.robot_io import BaseState, ImuReading, JointReadings, SensorReadings
from sim_bridge.disturbances import Push, ScheduledPush, whole_steps
from sim_bridge.robot_builder import FEET, BuiltRobot, build_robot
from sim_bridge.terrain import SEEDED_KINDS, Terrain

NS_PER_S = 1_000_000_000
LIMIT_TOLERANCE_RAD = 1e-9
"""Commands this far beyond a joint limit are still accepted (and clipped by MuJoCo)."""


class InvalidCommandError(InvalidInputError):
    """A joint command the simulator refused; nothing was changed."""


def _frozen(array) -> np.ndarray:
    copy = np.array(array, dtype=float, copy=True)
    copy.flags.writeable = False
    return copy


@dataclass(frozen=True, eq=False)
class FootState:
    """One foot: ground reaction wrench at its sole frame, sole pose, contact (ground truth)."""

    force_n: np.ndarray
    """Ground reaction force on the sole [N], sole frame (+z up out of the sole)."""
    torque_nm: np.ndarray
    """Ground reaction torque about the sole centre [N·m], sole frame."""
    sole_position_m: np.ndarray
    """Sole frame origin in the world frame [m]."""
    sole_quat_wxyz: np.ndarray
    """Sole frame orientation in the world frame (w, x, y, z)."""
    in_contact: bool
    """True if MuJoCo has at least one contact between this sole and the ground."""

    @property
    def cop_m(self) -> np.ndarray:
        """CoP (x, y) [m] in the sole frame from the wrench; NaN when unloaded."""
        from sim_bridge.contacts import cop_in_sole

        return cop_in_sole(self.force_n, self.torque_nm)


@dataclass(frozen=True, eq=False)
class Observation:
    """Everything measured at ``time_ns``; arrays are read-only copies."""

    time_ns: int
    """Simulation time [ns]."""
    joint_positions_rad: np.ndarray
    """Joint angles [rad], order of :attr:`Simulator.joint_names`."""
    joint_velocities_radps: np.ndarray
    """Joint velocities [rad/s]."""
    joint_torques_nm: np.ndarray
    """Servo torques [N·m] of the last physics step."""
    command_rad: np.ndarray
    """The joint command in force (the last valid one) [rad]."""
    left_foot: FootState
    right_foot: FootState
    imu: ImuReading
    """The IMU at ``model.imu_body`` (site ``sim_imu``)."""
    base: BaseState
    """Ground truth of the base body (``model.base_body``)."""

    @property
    def time_s(self) -> float:
        """Simulation time [s] (for display; use :attr:`time_ns` for arithmetic)."""
        return self.time_ns / NS_PER_S

    @property
    def feet(self) -> tuple[FootState, FootState]:
        """(left, right)."""
        return self.left_foot, self.right_foot

    def as_vector(self) -> np.ndarray:
        """Every number of the observation in one array (for bitwise comparisons)."""
        parts = [
            [float(self.time_ns)],
            self.joint_positions_rad,
            self.joint_velocities_radps,
            self.joint_torques_nm,
            self.command_rad,
        ]
        for foot in self.feet:
            parts += [foot.force_n, foot.torque_nm, foot.sole_position_m, foot.sole_quat_wxyz]
            parts.append([float(foot.in_contact)])
        parts += [self.imu.orientation_wxyz, self.imu.angular_velocity_radps]
        parts += [self.imu.linear_acceleration_mps2, self.base.position_m, self.base.quat_wxyz]
        parts += [self.base.linear_velocity_mps, self.base.angular_velocity_radps]
        return np.concatenate([np.asarray(p, dtype=float) for p in parts])


def _integer_ns(name: str, value_s: float) -> int:
    value_ns = round(value_s * NS_PER_S)
    if value_ns <= 0 or abs(value_ns - value_s * NS_PER_S) > 1e-6:
        raise InvalidInputError(f"{name} = {value_s!r} s must be a positive whole number of ns")
    return value_ns


class Simulator:
    """A MuJoCo humanoid of ``robot`` on ``terrain``, stepped one control period at a time.

    ``physics_dt_s`` is the physics step (1 ms default); ``control_period_s`` defaults to the
    robot's whole-body period ``force_control.wbc_period_s`` and must be a whole number of
    physics steps. ``seed`` seeds the terrain (uneven ground). ``robot_file`` replaces the
    packaged model file (``--robot-file``). ``viewer=True`` opens MuJoCo's passive viewer
    (needs a display). Raises :class:`~sim_bridge.robot_builder.ModelBuildError` or
    :class:`~closedloop_walking.core.config.ConfigError` if the model cannot be built.
    """

    def __init__(
        self,
        robot: RobotConfig,
        terrain: Terrain | None = None,
        seed: int = 0,
        physics_dt_s: float = 0.001,
        control_period_s: float | None = None,
        viewer: bool = False,
        robot_file: str | os.PathLike | None = None,
    ) -> None:
        self.robot = robot
        self.terrain = terrain or Terrain()
        self.physics_dt_ns = _integer_ns("physics_dt_s", physics_dt_s)
        period_s = (
            robot.force_control.wbc_period_s if control_period_s is None else control_period_s
        )
        self.steps_per_control = whole_steps("control_period_s", period_s, self.physics_dt_ns)
        if self.steps_per_control < 1:
            raise InvalidInputError(f"control_period_s = {period_s:g} s is below one physics step")
        self._description = resolve_model_file(robot.model, robot_file)
        self._viewer_requested = viewer
        self._viewer = None
        self._build(seed)
        self.reset()

    # ------------------------------------------------------------------ construction
    def _build(self, seed: int) -> None:
        self.seed = seed
        self.built: BuiltRobot = build_robot(
            self.robot, self._description, self.terrain, self.physics_dt_ns / NS_PER_S, seed
        )
        self.model = self.built.model
        self.data = mujoco.MjData(self.model)
        """The live ``mjData``; read it for ground truth, never write it."""
        names = [f"{foot}_sole_{kind}" for foot in FEET for kind in ("force", "torque")]
        names += ["imu_quat", "imu_gyro", "imu_accelerometer"]
        self._sensor_slices = {name: self.built.sensor_slice(name) for name in names}
        if self._viewer_requested:
            from mujoco import viewer

            if self._viewer is not None:
                self._viewer.close()
            self._viewer = viewer.launch_passive(self.model, self.data)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Commanded joints, in the order of every command and joint vector."""
        return self.built.joint_names

    @property
    def half_sitting(self) -> np.ndarray:
        """The half-sitting command [rad] (a copy)."""
        return self.built.half_sitting_rad.copy()

    @property
    def mass_kg(self) -> float:
        """Total mass of the simulated robot [kg]."""
        return self.built.mass_kg

    @property
    def time_ns(self) -> int:
        """Simulation time [ns]."""
        return self._step_count * self.physics_dt_ns

    @property
    def control_period_ns(self) -> int:
        """One :meth:`step` [ns]."""
        return self.steps_per_control * self.physics_dt_ns

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None) -> Observation:
        """Half-sitting at rest, soles on the ground, t = 0, pushes cleared.

        A new ``seed`` rebuilds seeded terrain (uneven, bumpy) before resetting.
        """
        if seed is not None and seed != self.seed and self.terrain.kind in SEEDED_KINDS:
            self._build(seed)
        self.seed = self.seed if seed is None else seed
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.built.initial_qpos
        self._command = self.built.half_sitting_rad.copy()
        self.data.ctrl[:] = self._command
        self._step_count = 0
        self._pushes: list[ScheduledPush] = []
        self._wrench_applied = False
        self.rejected_commands = 0
        mujoco.mj_forward(self.model, self.data)
        self._observation = self._observe()
        return self._observation

    def step(self, joint_position_command=None) -> Observation:
        """Advance one control period with ``joint_position_command`` [rad] (None: hold the
        last valid command). Raises :class:`InvalidCommandError` (state unchanged)."""
        if joint_position_command is not None:
            try:
                self._command = self.validate_command(joint_position_command)
            except InvalidCommandError:
                self.rejected_commands += 1
                raise
        model, data = self.model, self.data
        data.ctrl[:] = self._command
        for _ in range(self.steps_per_control):
            if self._pushes or self._wrench_applied:
                self._apply_pushes()
            mujoco.mj_step(model, data)
            self._step_count += 1
        mujoco.mj_forward(model, data)
        if self._viewer is not None:
            self._viewer.sync()
        self._observation = self._observe()
        return self._observation

    def observe(self) -> Observation:
        """The observation at :attr:`time_ns` (the one the last reset/step returned)."""
        return self._observation

    def readings(self, observation: Observation | None = None) -> SensorReadings:
        """What a robot driver would give the controller of ``observation`` (default: the
        last one): the joints by name, each sole's F/T wrench, the IMU; no ground truth."""
        obs = self._observation if observation is None else observation
        joints = JointReadings(
            self.joint_names, obs.joint_positions_rad, obs.joint_velocities_radps,
            obs.joint_torques_nm,
        )  # fmt: skip
        wrenches = {
            foot: SoleWrench(state.force_n, state.torque_nm)
            for foot, state in zip(Foot, obs.feet, strict=True)
        }
        return SensorReadings(obs.time_ns, joints, wrenches, obs.imu)

    # ------------------------------------------------------------------ commands
    def validate_command(self, joint_position_command) -> np.ndarray:
        """The command as a float array, or :class:`InvalidCommandError` saying why."""
        n = len(self.joint_names)
        try:
            command = require_finite("joint command", joint_position_command, (n,))
        except InvalidInputError as error:
            raise InvalidCommandError(str(error)) from None
        low, high = self.built.control_range_rad.T
        outside = (command < low - LIMIT_TOLERANCE_RAD) | (command > high + LIMIT_TOLERANCE_RAD)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise InvalidCommandError(
                f"joint command: {self.joint_names[i]} = {command[i]:.6g} rad is outside "
                f"[{low[i]:.6g}, {high[i]:.6g}] ({int(outside.sum())} joint(s) out of range)"
            )
        return command

    def command_from_names(self, names, positions) -> np.ndarray:
        """A full command vector from (name, position) lists, e.g. a JointState message.

        Every joint of :attr:`joint_names` must appear exactly once; raises
        :class:`InvalidCommandError` on unknown, missing or repeated names or a length
        mismatch. The values are not range-checked here (:meth:`step` does it).
        """
        names, positions = list(names), list(positions)
        if len(names) != len(positions):
            raise InvalidCommandError(f"{len(names)} joint names but {len(positions)} positions")
        index = {name: i for i, name in enumerate(self.joint_names)}
        unknown = [name for name in names if name not in index]
        if unknown:
            raise InvalidCommandError(f"unknown joint names: {unknown[:5]}")
        if len(set(names)) != len(names):
            raise InvalidCommandError("repeated joint names in the command")
        missing = [name for name in self.joint_names if name not in set(names)]
        if missing:
            raise InvalidCommandError(
                f"{len(missing)} joints missing from the command: {missing[:5]}"
            )
        command = np.empty(len(self.joint_names))
        for name, value in zip(names, positions, strict=True):
            command[index[name]] = value
        return command

    # ------------------------------------------------------------------ pushes
    def schedule_push(self, push: Push) -> None:
        """Apply ``push`` (see :mod:`sim_bridge.disturbances`); its start must not be past and
        its start and duration must be whole physics steps."""
        try:
            body_id = self.model.body(push.body).id
        except KeyError:
            raise InvalidInputError(f"push: no body {push.body!r} in the model") from None
        first = whole_steps("push start_s", push.start_s, self.physics_dt_ns)
        steps = whole_steps("push duration_s", push.duration_s, self.physics_dt_ns)
        if first < self._step_count:
            raise InvalidInputError(
                f"push at {push.start_s:g} s starts before the current time "
                f"{self.time_ns / NS_PER_S:g} s"
            )
        self._pushes.append(ScheduledPush(push, body_id, first, steps))

    def _apply_pushes(self) -> None:
        """Set ``xfrc_applied`` for the physics step about to run; forget ended pushes."""
        applied = self.data.xfrc_applied
        applied[:] = 0.0
        step = self._step_count
        for scheduled in self._pushes:
            if scheduled.active(step):
                applied[scheduled.body_id] += scheduled.wrench
        self._pushes = [p for p in self._pushes if step + 1 < p.first_step + p.steps]
        self._wrench_applied = bool(applied.any())

    # ------------------------------------------------------------------ health
    def warnings(self) -> dict[str, int]:
        """MuJoCo's warning counters that are non-zero (name → count) since the last reset."""
        return {
            mujoco.mjtWarning(i).name: int(w.number)
            for i, w in enumerate(self.data.warning)
            if w.number
        }

    def close(self) -> None:
        """Close the viewer, if any."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # ------------------------------------------------------------------ sensors
    def _sensor(self, name: str) -> np.ndarray:
        return self.data.sensordata[self._sensor_slices[name]]

    def _foot(self, index: int) -> FootState:
        foot, data = FEET[index], self.data
        site = self.built.sole_site_ids[index]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[site])
        geom = self.built.sole_geom_ids[index]
        contact = any(
            geom in (c.geom1, c.geom2) for c in (data.contact[i] for i in range(data.ncon))
        )
        return FootState(
            force_n=_frozen(-self._sensor(f"{foot}_sole_force")),
            torque_nm=_frozen(-self._sensor(f"{foot}_sole_torque")),
            sole_position_m=_frozen(data.site_xpos[site]),
            sole_quat_wxyz=_frozen(quat),
            in_contact=bool(contact),
        )

    def _observe(self) -> Observation:
        data, built = self.data, self.built
        twist = np.empty(6)
        mujoco.mj_objectVelocity(
            self.model, data, mujoco.mjtObj.mjOBJ_XBODY, built.base_body_id, twist, 0
        )
        return Observation(
            time_ns=self.time_ns,
            joint_positions_rad=_frozen(data.qpos[built.qpos_addresses]),
            joint_velocities_radps=_frozen(data.qvel[built.dof_addresses]),
            joint_torques_nm=_frozen(data.actuator_force),
            command_rad=_frozen(self._command),
            left_foot=self._foot(0),
            right_foot=self._foot(1),
            imu=ImuReading(
                orientation_wxyz=_frozen(self._sensor("imu_quat")),
                angular_velocity_radps=_frozen(self._sensor("imu_gyro")),
                linear_acceleration_mps2=_frozen(self._sensor("imu_accelerometer")),
            ),
            base=BaseState(
                position_m=_frozen(data.xpos[built.base_body_id]),
                quat_wxyz=_frozen(data.xquat[built.base_body_id]),
                linear_velocity_mps=_frozen(twist[3:]),
                angular_velocity_radps=_frozen(twist[:3]),
            ),
        )
