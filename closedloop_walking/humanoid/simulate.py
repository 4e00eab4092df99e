"""The humanoid closed loop in one process: MuJoCo robot + walking controller, no DDS.

Every control period δ: the simulator's observation becomes the controller's sensor sample
(joint angles and rates, IMU orientation and gyro, both soles' F/T wrenches — nothing from
the simulator's ground truth), the controller answers joint position commands, the
simulator advances one period. Ground truth (base pose, CoM, contacts) is only recorded, for
the summary and the checks. Same spec and seed ⇒ the same run bit for bit.

A run *falls* when the base drops below 60 % of its starting height or tilts more than 30°;
the run then stops.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.estimation import zmp_of_wrenches
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import Foot, SolePose
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.sensor_map import SensorMap, rotation_of_wxyz
from closedloop_walking.core.support_polygon import distance_outside_polygon, support_polygon
from closedloop_walking.core.walking_controller import (
    ControllerOptions,
    ControllerOutput,
    WalkingController,
)
from sim_bridge.disturbances import Push
from sim_bridge.simulator import Observation, Simulator
from sim_bridge.terrain import Terrain

FALL_HEIGHT_RATIO = 0.6
FALL_TILT_DEG = 30.0
LOADED_FORCE_N = 1.0
"""A sole counts in the measured ZMP when its normal force exceeds this [N]."""


@dataclass(frozen=True)
class SimPush:
    """A push of ``force_n`` (world, at the body's CoM) on ``body`` from ``start_s`` for
    ``duration_s``; ``body`` empty: the robot's base body."""

    start_s: float
    force_n: tuple[float, float, float]
    duration_s: float
    body: str = ""

    @property
    def impulse_n_s(self) -> float:
        return float(np.linalg.norm(self.force_n)) * self.duration_s

    @staticmethod
    def parse(text: str) -> SimPush:
        """``T:FX,FY,FZ:DUR[:BODY]`` [s, N, s]."""
        parts = text.split(":")
        if len(parts) not in (3, 4):
            raise InvalidInputError(f"push {text!r}: expected T:FX,FY,FZ:DUR[:BODY]")
        try:
            force = tuple(float(v) for v in parts[1].split(","))
            start, duration = float(parts[0]), float(parts[2])
        except ValueError as exc:
            raise InvalidInputError(f"push {text!r}: {exc}") from exc
        if len(force) != 3:
            raise InvalidInputError(f"push {text!r}: the force needs three components")
        return SimPush(start, force, duration, parts[3] if len(parts) == 4 else "")


@dataclass(frozen=True)
class SimulationSpec:
    """What to run. The velocity command holds from t = 0 until ``stop_s`` (default: 3 s
    before the end), then is zero."""

    robot: object  # RobotConfig
    scheme: str = "closed-loop"
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    wz_radps: float = 0.0
    duration_s: float = 10.0
    stop_s: float | None = None
    pushes: tuple[SimPush, ...] = ()
    terrain: Terrain = field(default_factory=Terrain)
    seed: int = 0
    options: ControllerOptions = field(default_factory=ControllerOptions)
    robot_file: str | None = None
    step_in_place: bool = False  # keep stepping while the command holds, even at zero speed

    @property
    def command_end_s(self) -> float:
        return self.duration_s - 3.0 if self.stop_s is None else self.stop_s

    def command_at(self, t_s: float) -> VelocityCommand:
        if t_s < self.command_end_s:
            return VelocityCommand(self.vx_mps, self.vy_mps, self.wz_radps, self.step_in_place)
        return VelocityCommand()


@dataclass
class SimulationResult:
    summary: dict
    series: dict[str, np.ndarray]
    soles: list[tuple[SolePose, str]]  # where the soles touched down (ground truth)


def _feet(obs: Observation) -> dict[Foot, object]:
    return {Foot.LEFT: obs.left_foot, Foot.RIGHT: obs.right_foot}


def _sole_pose(state) -> pin.SE3:
    rotation = rotation_of_wxyz(state.sole_quat_wxyz)
    return pin.SE3(rotation, np.array(state.sole_position_m, dtype=float))


def _tilt_deg(quat_wxyz) -> float:
    z_axis = rotation_of_wxyz(quat_wxyz)[:, 2]
    return math.degrees(math.acos(float(np.clip(z_axis[2], -1.0, 1.0))))


def commanded_final_xy(spec: SimulationSpec, start_xy: np.ndarray, start_yaw: float) -> np.ndarray:
    """Where the velocity command leads from the start (unicycle integration of the command,
    clamped to the robot's limits, over [0, command end])."""
    command = VelocityCommand(spec.vx_mps, spec.vy_mps, spec.wz_radps)
    duration_s = max(min(spec.command_end_s, spec.duration_s), 0.0)
    return integrate_commands([(duration_s, command)], spec.robot.steps, start_xy, start_yaw)


def integrate_commands(
    segments: Sequence[tuple[float, VelocityCommand]],
    steps,
    start_xy: np.ndarray,
    start_yaw: float,
) -> np.ndarray:
    """Where a sequence of velocity commands leads from ``start_xy`` [m] heading
    ``start_yaw`` [rad]: unicycle integration at 1 ms of each ``(duration [s], command)`` in
    turn, each command clamped to the robot's limits (``steps``, a StepConfig)."""
    xy, yaw, dt = np.array(start_xy, dtype=float), start_yaw, 0.001
    for duration_s, command in segments:
        vx = float(np.clip(command.vx_mps, -steps.max_vx_mps, steps.max_vx_mps))
        vy = float(np.clip(command.vy_mps, -steps.max_vy_mps, steps.max_vy_mps))
        wz = float(np.clip(command.wz_radps, -steps.max_wz_radps, steps.max_wz_radps))
        for _ in range(round(duration_s / dt)):
            c, s = math.cos(yaw), math.sin(yaw)
            xy += dt * np.array([c * vx - s * vy, s * vx + c * vy])
            yaw += dt * wz
    return xy


def is_fall(base_z_m: float, start_z_m: float, tilt_deg: float) -> bool:
    """The fall rule of the module docstring: the base below FALL_HEIGHT_RATIO of its
    starting height, or tilted more than FALL_TILT_DEG."""
    return base_z_m < FALL_HEIGHT_RATIO * start_z_m or tilt_deg > FALL_TILT_DEG


def run_simulation(
    spec: SimulationSpec,
    progress: bool = False,
    on_tick: Callable[[ControllerOutput], None] | None = None,
    video=None,
    viewer: bool = False,
) -> SimulationResult:
    """Run the spec; see the module docstring. ``on_tick`` is called with every tick's
    controller output (to look inside the controller without recording it). ``video`` (a
    :class:`~closedloop_walking.humanoid.video.VideoSpec`) writes an MP4 of the run,
    ``viewer`` opens MuJoCo's viewer on it (:mod:`closedloop_walking.humanoid.video`; the
    summary gets their entries; ViewerUnavailableError without a display)."""
    robot = spec.robot
    sim = Simulator(robot, terrain=spec.terrain, seed=spec.seed, robot_file=spec.robot_file)
    controller = WalkingController(robot, spec.scheme, spec.options, spec.robot_file)
    mapping = SensorMap(sim.joint_names, controller.joint_names)
    obs = sim.reset(seed=spec.seed)
    for push in spec.pushes:
        body = push.body or robot.model.base_body
        sim.schedule_push(Push(body, push.start_s, push.duration_s, force_n=push.force_n))
    controller.reset(mapping.sensors(sim.readings(obs)))  # anchored on its own estimate
    start_z = float(obs.base.position_m[2])
    start_xy = np.array(obs.base.position_m[:2])
    start_yaw = float(pin.rpy.matrixToRpy(rotation_of_wxyz(obs.base.quat_wxyz))[2])
    rows: dict[str, list] = {key: [] for key in _SERIES}
    timings: dict[str, list[float]] = {k: [] for k in ("feasibility", "mpc", "force_distribution",
                                                        "wbc", "estimator")}  # fmt: skip
    soles = [(_planar(_sole_pose(s)), f.value) for f, s in _feet(obs).items()]
    errors: list[str] = []
    fell, touchdowns, relaxed = False, 0, 0
    n_ticks = round(spec.duration_s / controller.period_s)
    observers = _observers(sim, spec, video, viewer)
    for observer in observers:
        observer.observe(obs, None, _true_zmp(obs, list(_feet(obs)), robot.feet)[0])
    wall_start, next_report = time.perf_counter(), 5.0
    for _ in range(n_ticks):
        sensors = mapping.sensors(sim.readings(obs))
        out = controller.step(sensors, spec.command_at(sensors.t_s))
        if on_tick is not None:
            on_tick(out)
        if out.error is not None and (not errors or errors[-1] != out.error):
            errors.append(f"t={sensors.t_s:.3f} s: {out.error}")
        for key, value in out.timings_ms.items():
            timings.setdefault(key, []).append(value)
        if out.layer is not None:
            for key, value in out.layer.timings_ms.items():
                timings[key].append(value)
        if out.wbc is not None and out.wbc.touchdown is not None:
            touchdowns += 1
        solution = out.layer.solution if out.layer is not None else None
        relaxed += solution is not None and solution.stability_slack is not None
        obs = sim.step(mapping.command(obs.command_rad, out.joint_positions_rad))
        contacts = [f for f, s in _feet(obs).items() if s.in_contact]
        for foot in contacts:
            if out.wbc is not None and out.wbc.touchdown is foot:
                soles.append((_planar(_sole_pose(_feet(obs)[foot])), foot.value))
        tilt = _tilt_deg(obs.base.quat_wxyz)
        zmp_true, outside = _true_zmp(obs, contacts, robot.feet)
        _record(rows, obs, out, sim, zmp_true, outside, tilt)
        for observer in observers:
            observer.observe(obs, out, zmp_true)
        if is_fall(obs.base.position_m[2], start_z, tilt):
            fell = True
            break
        if progress and time.perf_counter() - wall_start > next_report:
            now = obs.time_ns * 1e-9
            print(f"  {robot.name} {spec.scheme}: t={now:.1f}/{spec.duration_s:.1f} s",
                  file=sys.stderr)  # fmt: skip
            next_report += 5.0
    wall = time.perf_counter() - wall_start
    series = {key: np.array(value) for key, value in rows.items()}
    commanded = commanded_final_xy(spec, start_xy, start_yaw)
    summary = {
        "robot": robot.name,
        "scheme": spec.scheme,
        **walk_summary(series, start_xy, commanded, fell, touchdowns),
        "timings_ms": {key: _stats(value) for key, value in timings.items()},
        "real_time_factor": obs.time_ns * 1e-9 / wall if wall > 0 else math.inf,
        "command": {
            "vx_mps": spec.vx_mps,
            "vy_mps": spec.vy_mps,
            "wz_radps": spec.wz_radps,
            "until_s": spec.command_end_s,
        },  # fmt: skip
        "pushes": [p.__dict__ | {"impulse_n_s": p.impulse_n_s} for p in spec.pushes],
        "terrain": spec.terrain.__dict__,
        "seed": spec.seed,
        "controller_errors": errors[:20],
        "relaxed_updates": relaxed,  # solved with (36) relaxed (IsMpc._relaxed)
        "mujoco_warnings": sim.warnings(),
        **{observer.name: observer.close() for observer in observers},
    }
    sim.close()
    return SimulationResult(summary, series, soles)


def _observers(sim: Simulator, spec: SimulationSpec, video, viewer: bool) -> list:
    """The video and the viewer of a run, as asked."""
    if video is None and not viewer:
        return []
    from closedloop_walking.humanoid.video import SimulationVideo, SimulationViewer

    return ([SimulationVideo(video, sim, spec)] if video is not None else []) + (
        [SimulationViewer(sim)] if viewer else []
    )


_SERIES = (
    "t_s", "base_xyz_m", "base_rpy_rad", "base_tilt_deg", "com_xyz_m", "com_truth_xyz_m",
    "com_xy_m", "dcm_xy_m", "zmp_xy_m", "zmp_outside_support_m", "zmp_estimated_xy_m",
    "zmp_command_xy_m", "zmp_centre_xy_m", "com_reference_m", "mode", "support",
    "normal_forces_n", "in_contact",
)  # fmt: skip


def walk_summary(
    series: dict[str, np.ndarray],
    start_xy: np.ndarray,
    commanded_xy: np.ndarray,
    fell: bool,
    steps_completed: int,
) -> dict:
    """The summary entries that follow from a run's series (rows of ``t_s``,
    ``base_xyz_m``, ``base_tilt_deg``, ``zmp_outside_support_m``), the base's start ``start_xy``
    [m] and where the command leads, ``commanded_xy`` [m]; no rows: still at the start."""
    rows = len(series["t_s"])
    final_xy = series["base_xyz_m"][-1, :2] if rows else np.asarray(start_xy, dtype=float)
    return {
        "fell": fell,
        "duration_s": float(series["t_s"][-1]) if rows else 0.0,
        "distance_m": float(np.linalg.norm(final_xy - start_xy)),
        "final_base_xy": final_xy.tolist(),
        "commanded_final_xy": np.asarray(commanded_xy).tolist(),
        "final_error_m": float(np.linalg.norm(final_xy - commanded_xy)),
        "max_base_tilt_deg": float(np.max(series["base_tilt_deg"], initial=0.0)),
        "steps_completed": steps_completed,
        "max_zmp_outside_support_m": float(np.max(series["zmp_outside_support_m"], initial=0.0)),
    }


def base_rpy_rad(quat_wxyz) -> np.ndarray:
    """Roll, pitch, yaw [rad] of a base orientation (w, x, y, z)."""
    return pin.rpy.matrixToRpy(rotation_of_wxyz(quat_wxyz))


def zmp_rectangle_centre(plan, t_s: float) -> np.ndarray:
    """Centre of the plan's ZMP rectangle at ``t_s`` [s] (world, [m])."""
    w, _, _ = plan.zmp_rectangles(np.array([t_s]))
    return (w @ plan.points_xy())[0]


def _record(rows, obs: Observation, out, sim: Simulator, zmp_true, outside, tilt) -> None:
    est = out.estimate
    com = est.com_m if est is not None else np.full(3, np.nan)
    dcm = est.dcm_xy_m if est is not None else np.full(2, np.nan)
    zmp_est = est.zmp_xy_m if est is not None and est.zmp_xy_m is not None else np.full(2, np.nan)
    plan = out.layer.plan if out.layer is not None else None
    centre = zmp_rectangle_centre(plan, out.t_s) if plan is not None else np.full(2, np.nan)
    rows["t_s"].append(obs.time_ns * 1e-9)
    rows["base_xyz_m"].append(np.array(obs.base.position_m))
    rows["base_rpy_rad"].append(base_rpy_rad(obs.base.quat_wxyz))
    rows["base_tilt_deg"].append(tilt)
    rows["com_xyz_m"].append(com)
    rows["com_truth_xyz_m"].append(np.array(sim.data.subtree_com[0]))
    rows["com_xy_m"].append(com[:2])
    rows["dcm_xy_m"].append(dcm)
    rows["zmp_xy_m"].append(zmp_true if zmp_true is not None else np.full(2, np.nan))
    rows["zmp_outside_support_m"].append(outside)
    rows["zmp_estimated_xy_m"].append(zmp_est)
    rows["zmp_command_xy_m"].append(out.zmp_command_xy_m)
    rows["zmp_centre_xy_m"].append(centre)
    rows["com_reference_m"].append(out.com_reference_m)
    rows["mode"].append(out.mode.value)
    rows["support"].append(len(out.wbc.support) if out.wbc is not None else -1)
    feet = _feet(obs)
    rows["normal_forces_n"].append([feet[f].force_n[2] for f in Foot])
    rows["in_contact"].append([feet[f].in_contact for f in Foot])


def _true_zmp(obs: Observation, contacts: list[Foot], feet) -> tuple[np.ndarray | None, float]:
    """ZMP from the soles' F/T wrenches at their true poses, and how far it lies outside the
    soles in contact [m]."""
    poses = {f: _sole_pose(s) for f, s in _feet(obs).items()}
    wrenches = {f: SoleWrench(np.array(s.force_n), np.array(s.torque_nm))
                for f, s in _feet(obs).items()}  # fmt: skip
    return measured_zmp(poses, wrenches, contacts, feet)


def measured_zmp(
    poses: dict[Foot, pin.SE3], wrenches: dict[Foot, SoleWrench], contacts, feet
) -> tuple[np.ndarray | None, float]:
    """ZMP [m] (world) of the soles' ground reaction ``wrenches`` (sole frames) at their
    world ``poses``, over the soles of ``contacts`` that carry more than LOADED_FORCE_N, and
    how far it lies outside those soles (``feet``: the robot's FeetConfig) [m]; (None, 0)
    when no sole is loaded."""
    loaded = [f for f in contacts if wrenches[f].normal_force_n > LOADED_FORCE_N]
    zmp = zmp_of_wrenches(poses, wrenches, loaded)
    if zmp is None:
        return None, 0.0
    polygon = support_polygon([_planar(poses[f]) for f in loaded], feet.sole_length_m,
                              feet.sole_width_m)  # fmt: skip
    return zmp, float(distance_outside_polygon(zmp, polygon))


def _planar(pose: pin.SE3) -> SolePose:
    rotation = pose.rotation
    return SolePose(float(pose.translation[0]), float(pose.translation[1]),
                    float(math.atan2(rotation[1, 0], rotation[0, 0])))  # fmt: skip


def _stats(samples: list[float]) -> dict:
    if not samples:
        return {"median": None, "p95": None, "samples": 0}
    a = np.array(samples)
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "samples": len(a)}
