"""The report of ``closedloop-walking simulate`` rebuilt from a recorded bag (``plot BAG``,
``summary BAG``).

A run recorded over DDS (``bringup --record``, or any graph around ``sim_bridge_node`` with
a ``recorder_node``) is read with rosbags, a reader independent of the recorder (CDR decoded
with its ROS 2 Jazzy typestore); every message goes through the conversions of
:mod:`closedloop_walking.nodes.messages`, and the rows, soles and summary are made with the
functions the in-process loop uses (:func:`~.simulate.measured_zmp`,
:func:`~.simulate.zmp_rectangle_centre`, :func:`~.simulate.walk_summary`,
:func:`~.simulate.integrate_commands`, :func:`~.simulate.is_fall`), so that
:mod:`~closedloop_walking.humanoid.report` writes the same plots and summary.

**Rows.** One per tick of the plant: each stamp at which ``/ground_truth/odom``,
``/joint_states`` and both foot wrenches are in the bag (the bridge stamps them alike), in
order, up to ``until_s`` and up to a fall (its row included, as in process). As in process,
the row of t_k holds the plant at t_k and the controller's answer to t_k − δ: the footstep
plan and the ZMP reference in force then.

Topics (any other is ignored; an optional one that is missing leaves its series or entry
out, and the summary says so)::

    /ground_truth/odom     required  base_xyz_m, base_rpy_rad, base_tilt_deg; fall, distance
    /joint_states          required  with the odometry, the soles' world poses, by forward
                                     kinematics of the controller's model at the true base
                                     pose (core.sole_anchor.sole_poses_at)
    /left_foot/wrench,     required  normal_forces_n; zmp_xy_m, zmp_outside_support_m (the
    /right_foot/wrench               measured ZMP at those poses); the landings
    /footsteps/optimized   optional  zmp_centre_xy_m
    /mpc/zmp_reference     optional  zmp_command_xy_m (the IS-MPC's reference (22): the ZMP
                                     the closed-loop scheme sends; mpc_node publishes it)
    /footsteps/command     optional  commanded_final_xy, command_segments (the command the
                                     planner followed, from the update that followed it)
    /cmd_vel               optional  the same, as received, when /footsteps/command is absent
    /diagnostics           optional  the robot (hardware_id), the nodes' last diagnostics,
                                     mujoco_warnings, relaxed_updates (the sum of the nodes'
                                     last counts: mpc_node's, walking_controller_node's; the
                                     last message came up to a second of wall time before
                                     the end)
    /push                  optional  pushes

What the bag cannot give is left out, never made up: the estimator's CoM, DCM and ZMP, the
simulator's CoM and contact flags, the whole-body QP's references, the timings, the scheme
(``not_in_bag`` and ``series_not_in_bag`` of the summary name each, with the reason). What
is rebuilt differently:

- ``steps_completed`` and the soles: the whole-body QP's touchdown switch is not published.
  A landing is a sole whose measured normal force reaches the QP's touchdown threshold
  (``touchdown_force_ratio`` m g) after the sole was unloaded (≤ ``LOADED_FORCE_N``) having
  carried that much before (the soles settling at tick 0 is no step): the QP's rule, the
  unloading standing for its "past the swing apex". The sole is drawn where it is
  one tick later, as in process.
- ``commanded_final_xy``: of the commands the planner followed (``/footsteps/command``,
  zero before the first): bringup's scripted command, the same path as in its summary.
  A bag without that topic falls back on the ``/cmd_vel`` commands as received.
- the start is the first row of the bag (t = 0 for bringup, whose bridge waits for the
  recorder before tick 0), as in bringup's summary.
"""

from __future__ import annotations

import bisect
import math
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from closedloop_walking.core.config import GRAVITY_MPS2, ConfigError, load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import Foot, FootstepPlan
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_io import BaseState, JointReadings
from closedloop_walking.core.robot_model import RobotModel, model_spec
from closedloop_walking.core.sensor_map import SensorMap
from closedloop_walking.core.sole_anchor import base_pose, sole_poses_at
from closedloop_walking.core.wbc import WbcConfig
from closedloop_walking.humanoid.simulate import (
    LOADED_FORCE_N,
    SimulationResult,
    _planar,
    _tilt_deg,
    base_rpy_rad,
    integrate_commands,
    is_fall,
    measured_zmp,
    walk_summary,
    zmp_rectangle_centre,
)
from closedloop_walking.nodes import messages as m

REQUIRED_TOPICS = (m.ODOM_TOPIC, m.JOINT_STATES_TOPIC, *m.FOOT_WRENCH_TOPICS)
TOPIC_TYPES = {
    m.ODOM_TOPIC: "nav_msgs/msg/Odometry",
    m.JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
    **dict.fromkeys(m.FOOT_WRENCH_TOPICS, "geometry_msgs/msg/WrenchStamped"),
    m.OPTIMIZED_FOOTSTEPS_TOPIC: "trajectory_msgs/msg/JointTrajectory",
    m.ZMP_REFERENCE_TOPIC: "geometry_msgs/msg/PointStamped",
    m.CMD_VEL_TOPIC: "geometry_msgs/msg/Twist",
    m.FOLLOWED_COMMAND_TOPIC: "geometry_msgs/msg/TwistStamped",
    m.DIAGNOSTICS_TOPIC: "diagnostic_msgs/msg/DiagnosticArray",
    m.PUSH_TOPIC: "geometry_msgs/msg/WrenchStamped",
}
"""The topics this report reads, with their message types."""

SERIES_NOT_IN_BAG = {
    "com_xyz_m": "the estimator's CoM is not published",
    "com_xy_m": "the estimator's CoM is not published",
    "dcm_xy_m": "the estimator's DCM is not published",
    "zmp_estimated_xy_m": "the estimator's ZMP is not published (zmp_xy_m: the measured one)",
    "com_truth_xyz_m": "the simulator's CoM is not published",
    "com_reference_m": "the whole-body QP's CoM reference is not published",
    "mode": "the pendulum layer's mode is only in /diagnostics, once a second of wall time",
    "support": "the whole-body QP's support feet are not published",
    "in_contact": "MuJoCo's contact flags are not published, and a sole can touch with zero "
    "force, so they do not follow from the wrenches",
}
NOT_IN_BAG = {
    "scheme": "a parameter of walking_controller_node, not published",
    "timings_ms": "not published (/diagnostics has the controller's tick and wait medians)",
    "real_time_factor": "the bag's log times are sim time (rosbags does not read the MCAP "
    "publish times, the publishers' wall clock)",
    "command": "the scenario is not in the bag: command_segments are the commands followed",
    "terrain": "a parameter of sim_bridge_node, not published",
    "seed": "a parameter of sim_bridge_node, not published",
    "controller_errors": "not published one by one (/diagnostics has the walking "
    "controller's count and last problem)",
}


class BagReportError(ValueError):
    """A bag that cannot be reported on: missing, not a rosbag2 bag, unreadable, without
    the simulator's topics, or of a robot that is not known."""


# --- reading --------------------------------------------------------------------------------


def read_bag(path: Path | str) -> tuple[list[tuple[str, int, Any]], dict[str, int]]:
    """``(topic, log time [ns], message)`` of the topics of :data:`TOPIC_TYPES` in log-time
    order, read and decoded with rosbags (Jazzy typestore), and the message count of every
    topic of the bag. A message rosbags cannot decode comes as ``(None, log time, topic)``.
    Topic names are relative to the namespace the bag was recorded in (``joint_states`` for
    ``/robot1/joint_states`` in ``/robot1``); a topic outside it keeps its absolute name."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.serde import SerdeError
    from rosbags.typesys import Stores, get_typestore

    from closedloop_walking.bag import BagError, bag_namespace, read_metadata

    path = Path(path)
    if not path.exists():
        raise BagReportError(f"{path}: no such file or directory")
    if not (path / "metadata.yaml").is_file():
        raise BagReportError(f"{path}: not a rosbag2 bag (no metadata.yaml in a directory)")
    try:
        namespace = bag_namespace(read_metadata(path))
    except BagError as error:
        raise BagReportError(str(error)) from None
    messages, counts = [], {}
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            topics = {c.id: m.relative_topic(c.topic, namespace) for c in reader.connections}
            for connection in reader.connections:
                topic = topics[connection.id]
                counts[topic] = counts.get(topic, 0) + connection.msgcount
                expected = TOPIC_TYPES.get(topic, connection.msgtype)
                if connection.msgtype != expected:
                    raise BagReportError(
                        f"{path}: {connection.topic} is {connection.msgtype}, not {expected}"
                    )
            used = [c for c in reader.connections if topics[c.id] in TOPIC_TYPES]
            for connection, log_ns, raw in reader.messages(used) if used else ():
                topic = topics[connection.id]
                try:
                    msg = reader.deserialize(raw, connection.msgtype)
                except (SerdeError, ValueError, IndexError, struct.error):
                    messages.append((None, log_ns, topic))
                    continue
                messages.append((topic, log_ns, msg))
    except (AnyReaderError, OSError, SerdeError) as error:
        raise BagReportError(f"{path}: cannot read the bag ({error})") from None
    return messages, counts


@dataclass
class Recording:
    """The topics of :data:`TOPIC_TYPES` decoded with :mod:`~closedloop_walking.nodes.
    messages`; plant samples by stamp [ns], plans and references by stamp, commands and
    pushes by log time [ns]."""

    bases: dict[int, BaseState] = field(default_factory=dict)
    joints: dict[int, JointReadings] = field(default_factory=dict)
    wrenches: dict[Foot, dict[int, m.StampedWrench]] = field(
        default_factory=lambda: {foot: {} for foot in Foot}
    )
    plans: list[tuple[int, FootstepPlan]] = field(default_factory=list)
    zmp_references: list[tuple[int, np.ndarray]] = field(default_factory=list)
    commands: list[tuple[int, VelocityCommand]] = field(default_factory=list)
    followed_commands: list[tuple[int, VelocityCommand]] = field(default_factory=list)
    pushes: list[dict] = field(default_factory=list)
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)
    hardware_ids: set[str] = field(default_factory=set)
    unreadable: dict[str, int] = field(default_factory=dict)

    def add(self, topic: str, log_ns: int, msg: Any) -> None:
        """Decode one message of a topic of :data:`TOPIC_TYPES`; count it if it breaks the
        message contract."""
        try:
            _DECODERS[topic](self, log_ns, msg)
        except (m.MessageError, InvalidInputError, ValueError):
            self.unreadable[topic] = self.unreadable.get(topic, 0) + 1


def _odometry(rec: Recording, log_ns: int, msg) -> None:
    stamp_ns, base = m.odometry_from_msg(msg)
    rec.bases[stamp_ns] = base


def _joint_states(rec: Recording, log_ns: int, msg) -> None:
    stamp_ns, joints = m.joint_state_from_msg(msg)
    rec.joints[stamp_ns] = joints


def _wrench(foot: Foot):
    def decode(rec: Recording, log_ns: int, msg) -> None:
        wrench = m.wrench_from_msg(msg)
        rec.wrenches[foot][wrench.stamp_ns] = wrench

    return decode


def _plan(rec: Recording, log_ns: int, msg) -> None:
    rec.plans.append((m.time_from_msg(msg.header.stamp), m.plan_from_msg(msg)))


def _zmp_reference(rec: Recording, log_ns: int, msg) -> None:
    rec.zmp_references.append(m.zmp_reference_from_msg(msg))


def _cmd_vel(rec: Recording, log_ns: int, msg) -> None:
    rec.commands.append((log_ns, m.velocity_command_from_twist(msg)))


def _followed_command(rec: Recording, log_ns: int, msg) -> None:
    rec.followed_commands.append(m.followed_command_from_msg(msg))


def _push(rec: Recording, log_ns: int, msg) -> None:
    w = m.wrench_from_msg(msg)
    rec.pushes.append({
        "received_s": m.seconds_from_nanoseconds(log_ns), "body": w.frame_id,
        "start_s": m.seconds_from_nanoseconds(w.stamp_ns),  # 0: on receipt
        "force_n": w.force_n.tolist(), "torque_nm": w.torque_nm.tolist(),
    })  # fmt: skip


def _diagnostics(rec: Recording, log_ns: int, msg) -> None:
    for status in msg.status:
        rec.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}
        if status.hardware_id:
            rec.hardware_ids.add(status.hardware_id)


_DECODERS = {
    m.ODOM_TOPIC: _odometry,
    m.JOINT_STATES_TOPIC: _joint_states,
    **{topic: _wrench(foot) for topic, foot in zip(m.FOOT_WRENCH_TOPICS, Foot, strict=True)},
    m.OPTIMIZED_FOOTSTEPS_TOPIC: _plan,
    m.ZMP_REFERENCE_TOPIC: _zmp_reference,
    m.CMD_VEL_TOPIC: _cmd_vel,
    m.FOLLOWED_COMMAND_TOPIC: _followed_command,
    m.PUSH_TOPIC: _push,
    m.DIAGNOSTICS_TOPIC: _diagnostics,
}


def recording_of(messages: Iterable[tuple[str | None, int, Any]]) -> Recording:
    """The :class:`Recording` of ``(topic, log time [ns], message)`` triples (topic None: a
    message that could not be decoded, its topic in place of the message)."""
    rec = Recording()
    for topic, log_ns, msg in messages:
        if topic is None:
            rec.unreadable[msg] = rec.unreadable.get(msg, 0) + 1
        elif topic in _DECODERS:
            rec.add(topic, log_ns, msg)
    return rec


# --- the rows -------------------------------------------------------------------------------


class _Landings:
    """Landings measured on the wrenches (module docstring)."""

    def __init__(self, threshold_n: float):
        self.threshold_n = threshold_n
        self.airborne = dict.fromkeys(Foot, False)
        self.carried = dict.fromkeys(Foot, False)  # loaded once: the start's settling is no step

    def update(self, wrenches: dict[Foot, SoleWrench]) -> list[Foot]:
        landed = []
        for foot, wrench in wrenches.items():
            if wrench.normal_force_n <= LOADED_FORCE_N:
                self.airborne[foot] = self.carried[foot]
            elif wrench.normal_force_n >= self.threshold_n:
                self.carried[foot] = True
                if self.airborne[foot]:
                    self.airborne[foot] = False
                    landed.append(foot)
        return landed


class _Timeline:
    """Values by stamp [ns]: what is in force at a time."""

    def __init__(self, entries: list[tuple[int, Any]]):
        entries = sorted(entries, key=lambda entry: entry[0])
        self.stamps = [stamp for stamp, _ in entries]
        self.values = [value for _, value in entries]

    def at(self, t_ns: int) -> Any:
        """The value of the latest entry stamped at or before ``t_ns``; None before any."""
        i = bisect.bisect_right(self.stamps, t_ns) - 1
        return self.values[i] if i >= 0 else None


@dataclass
class Rows:
    """The series (lists, one entry per row), the soles (initial, then landed) and what the
    rows say: landings counted, fell."""

    series: dict[str, list] = field(default_factory=dict)
    soles: list[tuple] = field(default_factory=list)
    landings: int = 0
    fell: bool = False

    def add(self, **values) -> None:
        for key, value in values.items():
            self.series.setdefault(key, []).append(value)


def plant_stamps(rec: Recording, until_s: float | None = None) -> list[int]:
    """Stamps [ns] of the ticks with every required topic, up to ``until_s`` [s]."""
    stamps = set(rec.bases) & set(rec.joints)
    for foot in Foot:
        stamps &= set(rec.wrenches[foot])
    end_ns = math.inf if until_s is None else m.nanoseconds_from_seconds(until_s)
    return sorted(t for t in stamps if t <= end_ns)


def build_rows(rec: Recording, robot, stamps: list[int], robot_file=None) -> Rows:
    """The series and soles of the module docstring, one row per stamp up to a fall."""
    model = RobotModel(model_spec(robot, robot_file))
    landings = _Landings(WbcConfig().touchdown_force_ratio * model.mass_kg * GRAVITY_MPS2)
    period_ns = m.nanoseconds_from_seconds(robot.force_control.wbc_period_s)
    plans, references = _Timeline(rec.plans), _Timeline(rec.zmp_references)
    rows, mappings, landed, start_z = Rows(), {}, [], rec.bases[stamps[0]].position_m[2]
    for t_ns in stamps:
        base, joints = rec.bases[t_ns], rec.joints[t_ns]
        if joints.names not in mappings:
            mappings[joints.names] = _joint_index(joints.names, model.joint_names)
        joint_positions_rad = joints.positions_rad[mappings[joints.names]]
        poses = sole_poses_at(model, joint_positions_rad, base_pose(base))
        wrenches = {foot: SoleWrench(w[t_ns].force_n, w[t_ns].torque_nm)
                    for foot, w in rec.wrenches.items()}  # fmt: skip
        if not rows.series:
            rows.soles += [(_planar(poses[foot]), foot.value) for foot in Foot]
        rows.soles += [(_planar(poses[foot]), foot.value) for foot in landed]
        landed = landings.update(wrenches)
        rows.landings += len(landed)
        zmp, outside = measured_zmp(poses, wrenches, list(Foot), robot.feet)
        tilt = _tilt_deg(base.quat_wxyz)
        rows.add(t_s=m.seconds_from_nanoseconds(t_ns), base_xyz_m=np.array(base.position_m),
                 base_rpy_rad=base_rpy_rad(base.quat_wxyz), base_tilt_deg=tilt,
                 zmp_xy_m=_or_nan(zmp), zmp_outside_support_m=outside,
                 normal_forces_n=[wrenches[foot].normal_force_n for foot in Foot])  # fmt: skip
        _add_controller_row(rows, plans, references, t_ns - period_ns)
        if is_fall(base.position_m[2], start_z, tilt):
            rows.fell = True
            break
    return rows


def _add_controller_row(rows: Rows, plans: _Timeline, references: _Timeline, t_ns: int):
    """The controller's side of a row: the plan's ZMP rectangle centre and the ZMP reference
    in force at the tick ``t_ns`` whose answer made the row (for the topics in the bag)."""
    if plans.stamps:
        plan = plans.at(t_ns)
        centre = (
            None if plan is None else zmp_rectangle_centre(plan, m.seconds_from_nanoseconds(t_ns))
        )
        rows.add(zmp_centre_xy_m=_or_nan(centre))
    if references.stamps:
        rows.add(zmp_command_xy_m=_or_nan(references.at(t_ns)))


def _or_nan(xy: np.ndarray | None) -> np.ndarray:
    return np.full(2, np.nan) if xy is None else xy


def _joint_index(names: tuple[str, ...], model_joints: tuple[str, ...]) -> np.ndarray:
    try:
        return SensorMap(names, model_joints).to_model
    except InvalidInputError:
        missing = sorted(set(model_joints) - set(names))
        raise BagReportError(
            f"{m.JOINT_STATES_TOPIC} lacks {len(missing)} joints of the robot's model "
            f"({', '.join(missing[:3])}, ...): a bag of another robot?"
        ) from None


# --- the summary ----------------------------------------------------------------------------


def command_segments(rec: Recording, end_ns: int) -> list[tuple[int, VelocityCommand]]:
    """:func:`timed_segments` of ``/footsteps/command`` (from its stamp) if the bag has it,
    else of the ``/cmd_vel`` commands received (from their log time)."""
    return timed_segments(rec.followed_commands or rec.commands, end_ns)


def timed_segments(
    timed: Iterable[tuple[int, VelocityCommand]], end_ns: int
) -> list[tuple[int, VelocityCommand]]:
    """``(from [ns], command)`` up to ``end_ns`` of commands each timed [ns], each kept
    until the next different one."""
    segments: list[tuple[int, VelocityCommand]] = []
    for from_ns, command in sorted(timed, key=lambda entry: entry[0]):
        if from_ns <= end_ns and (not segments or segments[-1][1] != command):
            segments.append((from_ns, command))
    return segments


def commanded_path(
    segments: list[tuple[int, VelocityCommand]], end_ns: int, steps, start: BaseState
) -> tuple[np.ndarray, list[dict]]:
    """Where the commands of ``segments`` (:func:`timed_segments`) lead the base from
    ``start`` until ``end_ns`` (``steps``: the robot's StepConfig, for its limits), and the
    segments as a summary lists them; no segments: the start (commanded to stand)."""
    ends = [t for t, _ in segments[1:]] + [end_ns] if segments else []
    timed = [(m.seconds_from_nanoseconds(max(e - max(t, 0), 0)), c)
             for (t, c), e in zip(segments, ends, strict=True)]  # fmt: skip
    start_xy, start_yaw = np.array(start.position_m[:2]), float(base_rpy_rad(start.quat_wxyz)[2])
    listed = [{"from_s": m.seconds_from_nanoseconds(t), "vx_mps": c.vx_mps, "vy_mps": c.vy_mps,
               "wz_radps": c.wz_radps} for t, c in segments]  # fmt: skip
    return integrate_commands(timed, steps, start_xy, start_yaw), listed


def _mujoco_warnings(diagnostics: dict[str, dict[str, str]]) -> dict[str, int] | None:
    """The bridge's ``mujoco_warnings`` (``"name: count, ..."``) as in process, or None."""
    for values in diagnostics.values():
        if "mujoco_warnings" in values:
            text = values["mujoco_warnings"]
            pairs = (item.rsplit(":", 1) for item in text.split(", ") if item)
            return {name.strip(): int(count) for name, count in pairs}
    return None


def _relaxed_updates(diagnostics: dict[str, dict[str, str]]) -> int | None:
    """The IS-MPC updates solved with (36) relaxed, summed over the nodes' last
    ``relaxed_updates`` counts; None if no node reported one."""
    counts = [int(values["relaxed_updates"]) for values in diagnostics.values()
              if "relaxed_updates" in values]  # fmt: skip
    return sum(counts) if counts else None


def bag_result(rec: Recording, robot, counts: dict[str, int], path: Path | str,
               until_s: float | None = None, robot_file=None) -> SimulationResult:  # fmt: skip
    """The run's summary, series and soles (module docstring)."""
    require_topics(counts, path)
    stamps = plant_stamps(rec, until_s)
    if not stamps:
        raise BagReportError(f"{path}: no tick with all of {', '.join(REQUIRED_TOPICS)}"
                             + ("" if until_s is None else f" up to {until_s:g} s"))  # fmt: skip
    try:
        rows = build_rows(rec, robot, stamps, robot_file)
    except BagReportError as error:
        raise BagReportError(f"{path}: {error}") from None
    series = {key: np.array(values) for key, values in rows.series.items()}
    end_ns = m.nanoseconds_from_seconds(float(series["t_s"][-1]))
    start = rec.bases[stamps[0]]
    segments = command_segments(rec, end_ns)
    commanded, segments = commanded_path(segments, end_ns, robot.steps, start)
    not_in_bag = dict(NOT_IN_BAG)
    if not segments:
        not_in_bag["command_segments"] = (
            f"no {m.FOLLOWED_COMMAND_TOPIC} or {m.CMD_VEL_TOPIC} in the bag: commanded to stand"
        )
    warnings = _mujoco_warnings(rec.diagnostics)
    if warnings is None:
        not_in_bag["mujoco_warnings"] = "no diagnostics of sim_bridge_node in the bag"
    relaxed = _relaxed_updates(rec.diagnostics)
    if relaxed is None:
        not_in_bag["relaxed_updates"] = "no relaxed_updates on /diagnostics in the bag"
    absent = {key: why for key, why in SERIES_NOT_IN_BAG.items() if key not in series}
    for key, topic in (("zmp_centre_xy_m", m.OPTIMIZED_FOOTSTEPS_TOPIC),
                       ("zmp_command_xy_m", m.ZMP_REFERENCE_TOPIC)):  # fmt: skip
        if key not in series:
            absent[key] = f"no {topic} in the bag"
    summary = {
        "robot": robot.name,
        "graph": "bag",
        **walk_summary(series, start.position_m[:2], commanded, rows.fell, rows.landings),
        "first_tick_s": float(series["t_s"][0]),
        "command_segments": segments,
        "command_source": m.FOLLOWED_COMMAND_TOPIC if rec.followed_commands else m.CMD_VEL_TOPIC,
        "pushes": rec.pushes,
        **({} if warnings is None else {"mujoco_warnings": warnings}),
        **({} if relaxed is None else {"relaxed_updates": relaxed}),
        "diagnostics": rec.diagnostics,
        "bag": {"path": str(path), "message_counts": counts, "unreadable": rec.unreadable},
        "not_in_bag": not_in_bag,
        "series_not_in_bag": absent,
    }
    return SimulationResult(summary, series, rows.soles)


def require_topics(counts: dict[str, int], path: Path | str) -> None:
    """:class:`BagReportError` unless every topic of :data:`REQUIRED_TOPICS` has messages."""
    missing = [t for t in REQUIRED_TOPICS if not counts.get(t)]
    if missing:
        from closedloop_walking.bag import BagError, bag_namespace, read_metadata

        try:
            namespace = bag_namespace(read_metadata(path))
        except BagError:
            namespace = "/"
        missing = [m.resolved_topic(t, namespace) for t in missing]
        raise BagReportError(f"{path}: no messages on {', '.join(missing)} (no "
                             "sim_bridge_node recorded?)")  # fmt: skip


def robot_of(rec: Recording, path: Path | str):
    """The RobotConfig named by the bag's ``/diagnostics`` (``hardware_id``)."""
    if len(rec.hardware_ids) != 1:
        found = ", ".join(sorted(rec.hardware_ids)) or "none"
        raise BagReportError(f"{path}: /diagnostics name {len(rec.hardware_ids)} robots "
                             f"({found}): give --robot or --robot-config")  # fmt: skip
    name = next(iter(rec.hardware_ids))
    try:
        return load_robot_config(name)
    except ConfigError as error:
        raise BagReportError(f"{path}: robot {name!r} of /diagnostics: {error}") from None


def load_bag_run(path: Path | str, robot=None, until_s: float | None = None,
                 robot_file=None) -> tuple[object, SimulationResult]:  # fmt: skip
    """``(robot, result)`` of the bag at ``path``: ``robot`` a RobotConfig, or None for the
    one the bag names; ``until_s`` [s] ends the rows (default: the bag's last tick)."""
    messages, counts = read_bag(path)
    require_topics(counts, path)
    rec = recording_of(messages)
    robot = robot if robot is not None else robot_of(rec, path)
    return robot, bag_result(rec, robot, counts, path, until_s, robot_file)
