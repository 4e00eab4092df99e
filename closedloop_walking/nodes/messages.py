"""Every conversion between ROS messages (common_interfaces only) and the core's types.

One function each way per topic; each conversion is lossless: float64 values travel as
float64 (CDR is IEEE 754, so ``inf`` and every bit pattern survive) and times travel as
integer nanoseconds. The topic names and QoS profiles live here too, so that a publisher and
its subscribers cannot disagree.

Every topic name is relative (``joint_states``, not ``/joint_states``): a node resolves it in
its namespace, so ``--ros-args -r __ns:=/robot1`` moves the node's whole interface to
``/robot1/joint_states`` and so on. The tables below write them as resolved in the root
namespace. One exception is rclpy's own: a node on ``use_sim_time`` reads the absolute
``/clock``, so a node in a namespace whose clock is the bridge's ``<ns>/clock`` also gets
``-r /clock:=<ns>/clock`` (bringup gives it; :func:`clock_remapping`).

Message contract. Frames: ``world`` is the REP-105 world frame with REP-103 axes (x forward,
y left, z up); SI units; t⁰ is the MPC time, the stamp of the state an update runs on; Δt the
MPC period, δ_d the ZMP delay of (19), C the number of MPC samples (Sec. III-B).

``/pendulum/state`` — sensor_msgs/JointState ⇄ :class:`MpcState`, every Δt, STATE_QOS::

    header.stamp      t⁰, sim time [ns]            header.frame_id   world
    name              com_x com_y zmp_x zmp_y zmp_command_x zmp_command_y, then per sole
                      on the ground (left first): F_contact_x F_contact_y F_contact_yaw
                      F_contact_since (F = left, right)
    position          CoM [m], measured ZMP [m], ZMP command already sent x_z^* [m] (21);
                      the sole's estimated pose x, y [m], yaw [rad] and its touchdown time
                      [s] (−inf: on the ground since the start)
    velocity          CoM velocity [m/s] on com_x, com_y; 0 (unused) on the others
    effort            [] (unused)
    decoding          by name: any order, extra channels ignored; NaN passes (the MPC refuses it);
                      a sole is on the ground when its four contact channels are all there

``/footsteps``, ``/footsteps/optimized`` — trajectory_msgs/JointTrajectory ⇄
:class:`FootstepPlan`, on change, PLAN_QOS::

    header.stamp      publication time (optimized: t⁰) [ns]    header.frame_id   world
    joint_names       foot x y yaw t_ds t_s
    points[0]         plan row  [-1, starts_from_stance (0/1), ends_standing (0/1), 0, 0,
                                 start_s [s] (inf for a standing plan)]
    points[1]         left stance sole   [0, x [m], y [m], yaw [rad], 0, 0]
    points[2]         right stance sole  [1, x [m], y [m], yaw [rad], 0, 0]
    points[3 + i]     step i  [foot (0 left, 1 right), x [m], y [m], yaw [rad],
                               t_ds^i [s], t_s^i [s]]
    each point        positions only; time_from_start = 0 (unused)

``/mpc/zmp_reference`` — geometry_msgs/PointStamped ⇄ x_z,r of (22), every Δt, OUTPUT_QOS::

    header.stamp      t⁰ of the state it answers [ns]          header.frame_id   world
    point.x, point.y  ZMP reference for [t⁰, t⁰ + Δt] [m]      point.z           0

``/mpc/prediction`` — trajectory_msgs/JointTrajectory ⇄ :class:`MpcPrediction`, every Δt,
OUTPUT_QOS::

    header.stamp      t⁰ [ns]                                  header.frame_id   world
    joint_names       zmp_x zmp_y com_x com_y dcm_x dcm_y
    points[k]         k = 0..C: modelled ZMP, CoM, DCM [m] at t^k = t⁰ + δ_d + kΔt (20)
    time_from_start   t^k − t⁰ [ns]; the CoM velocity is ω (DCM − CoM), (2)

``/footsteps/gait`` — sensor_msgs/JointState ⇄ :class:`GaitIntent`, every Δt, PIPELINE_QOS:
what the footstep reference stage decided at the update besides the plan::

    header.stamp      t⁰ [ns]                                  header.frame_id   world
    name              recovering_until_s stopping
    position          end of the standing recovery's steps [s] (−inf: none); 1 while a
                      planner closes the gait on a zero command, else 0

``/diagnostics`` — diagnostic_msgs/DiagnosticArray, OUTPUT_QOS: one DiagnosticStatus per
node, its counters as KeyValue strings.

``/cmd_vel`` — geometry_msgs/Twist ⇄ :class:`~closedloop_walking.core.footstep_planner.
VelocityCommand`, CMD_VEL_QOS (best effort, depth 10): linear.x, linear.y [m/s],
angular.z [rad/s] in the robot's heading frame; the other components are ignored.

``/footsteps/command`` — geometry_msgs/TwistStamped, OUTPUT_QOS, frame ``base_link``: the
command the planner follows (``/cmd_vel`` accepted, zero once stale, or the scripted one),
before the planner's clamp to the robot's range; published when it changes, stamped with
the first update (planner node) or tick (walking controller node) that follows it.

Simulation topics (``sim_bridge_node``), all OUTPUT_QOS, stamped in sim time [ns]; frames:
``world`` as above, ``base_link`` the robot's base body (``model.base_body``), ``left_sole`` /
``right_sole`` the sole frames (sole centre on the sole surface, x forward, z up out of the
sole, :mod:`sim_bridge.robot_builder`), the IMU frame named after ``model.imu_body``::

    /clock               rosgraph_msgs/Clock         clock = sim time
    /joint_states        sensor_msgs/JointState      name = Simulator.joint_names, position [rad],
                                                     velocity [rad/s], effort = servo torque [N m];
                                                     frame_id ''
    /left_foot/wrench    geometry_msgs/WrenchStamped ground reaction on the sole at the sole
    /right_foot/wrench                               centre [N], [N m], frame left_sole/right_sole
    /imu                 sensor_msgs/Imu             orientation (x, y, z, w) of the IMU frame in
                                                     world, gyro [rad/s] and proper acceleration
                                                     [m/s²] in the IMU frame; covariances 0
                                                     (unknown; the readings are noise-free)
    /ground_truth/odom   nav_msgs/Odometry           frame world, child base_link: base pose in
                                                     world, twist of the base origin in
                                                     base_link axes (REP-105); covariances 0
    /joint_commands      sensor_msgs/JointState      positions [rad] by name, every joint once,
                                                     any order; velocity and effort ignored;
                                                     header.stamp = the tick it answers (or 0);
                                                     no joints at all: the release of tick 0
                                                     (stamp 0, frame_id the bridge's run id;
                                                     it commands nothing)
    /sim/hold            std_msgs/Bool               true while a known restart is in progress:
                                                     the lockstep bridge does not time out
    /push                geometry_msgs/WrenchStamped frame_id = the body pushed; force [N] and
                                                     torque [N m] in world axes at the body's
                                                     CoM; header.stamp = start (0: now); the
                                                     duration is the receiver's parameter

The robot's types are the core's (:mod:`closedloop_walking.core.robot_io`: joint readings
and commands, the IMU, the base state), so that a controller node runs with a robot driver
as with the simulator and needs nothing of MuJoCo; quaternions are (w, x, y, z) in them and
(x, y, z, w) in the messages. ``/ground_truth/odom`` is the simulator's, for evaluation
(bringup's summary, bag reports): no controller node reads it. ``/push`` is the simulator's
too; its conversion lives with the bridge (:mod:`sim_bridge.sim_bridge_node`).

Why these types (common_interfaces has no pendulum or footstep message, and custom .msg
packages are fragile with the wheels): JointState is the one stamped message with named
float64 channels and a velocity array, so the whole pendulum snapshot is one message with
one stamp; the DCM is not sent (it is CoM + CoM velocity / ω, a second copy could disagree)
and neither is the support phase (the MPC derives it from the plan and t⁰). JointTrajectory
is the stamped message with named float64 columns and any number of rows, so a plan keeps
exact float64 phase times, ``inf`` included (Duration and nav_msgs/Path would round them to
nanoseconds and cannot hold ``inf``, and Path's quaternions would not give the yaw back
bit-exactly). Its header row carries the plan-level fields; ``start_s`` sits in the t_s
column because it plays the role of t_s^{−1}, the end of the standing phase that the first
double support leaves (Fig. 5).

Times: sim time is an integer number of nanoseconds. ``t_s = ns / 1e9`` (correctly rounded)
and ``ns = nearest integer to t_s · 1e9`` (computed exactly), so ns → s → ns is exact for
|t| < 2^52 ns (52 days) and s → ns → s is exact for every time on the nanosecond grid, which
is where every stamp of the graph lies. ``builtin_interfaces/Time`` and ``Duration`` hold
``sec = ns // 10^9`` (floor) and ``0 <= nanosec < 10^9``; a Duration may be negative, a Time
(a stamp) may not: rclpy's ``Time.from_msg`` refuses it, so no stamp is before t = 0.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import (
    Point,
    PointStamped,
    Pose,
    PoseWithCovariance,
    Quaternion,
    Twist,
    TwistStamped,
    TwistWithCovariance,
    Vector3,
    Wrench,
    WrenchStamped,
)
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from closedloop_walking.core.config import ConfigError, RobotConfig, config_from_dict
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import (
    Foot,
    Footstep,
    FootstepPlan,
    PlanError,
    SoleContact,
    SolePose,
    Stance,
)
from closedloop_walking.core.gait_mode import GaitIntent
from closedloop_walking.core.ismpc import IsMpc, MpcSolution, MpcState
from closedloop_walking.core.robot_io import BaseState, ImuReading, JointCommand, JointReadings

# --- topics and QoS -------------------------------------------------------------------------

WORLD_FRAME = "world"
PENDULUM_STATE_TOPIC = "pendulum/state"
FOOTSTEPS_TOPIC = "footsteps"
OPTIMIZED_FOOTSTEPS_TOPIC = "footsteps/optimized"
FEASIBLE_FOOTSTEPS_TOPIC = "footsteps/feasible"
STANCE_TOPIC = "footsteps/stance"
GAIT_TOPIC = "footsteps/gait"
FOOT_REFERENCES_TOPIC = "force_distribution/references"
ZMP_REFERENCE_TOPIC = "mpc/zmp_reference"
PREDICTION_TOPIC = "mpc/prediction"
DIAGNOSTICS_TOPIC = "diagnostics"
CLOCK_TOPIC = "clock"
JOINT_STATES_TOPIC = "joint_states"
JOINT_COMMANDS_TOPIC = "joint_commands"
FOOT_WRENCH_TOPICS = ("left_foot/wrench", "right_foot/wrench")
"""Per foot, in the order of ``sim_bridge.robot_builder.FEET`` (left, right)."""
IMU_TOPIC = "imu"
ODOM_TOPIC = "ground_truth/odom"
PUSH_TOPIC = "push"
HOLD_TOPIC = "sim/hold"
BASE_FRAME = "base_link"
SOLE_FRAMES = ("left_sole", "right_sole")
"""Frame ids of the foot wrenches, in the order of :data:`FOOT_WRENCH_TOPICS`."""


def namespace_name(namespace: str) -> str:
    """A node namespace in its canonical form: ``/`` or ``/a/b`` (no trailing slash);
    ValueError naming it if it is not one (empty parts, characters ROS refuses)."""
    text = "/" + namespace.strip("/") if namespace not in ("", "/") else "/"
    parts = text.strip("/").split("/") if text != "/" else []
    for part in parts:
        if (
            not part
            or not (part[0].isalpha() or part[0] == "_")
            or not all(c.isalnum() or c == "_" for c in part)
        ):
            raise ValueError(
                f"namespace {namespace!r}: each part must be letters, digits and '_', "
                "not starting with a digit"
            )
    return text


def resolved_topic(topic: str, namespace: str = "/") -> str:
    """The absolute name of a relative ``topic`` in ``namespace`` (an absolute one as is)."""
    if topic.startswith("/"):
        return topic
    namespace = namespace_name(namespace)
    return f"{namespace.rstrip('/')}/{topic}"


def relative_topic(name: str, namespace: str = "/") -> str:
    """An absolute topic ``name`` relative to ``namespace`` (``/robot1/imu`` → ``imu`` in
    ``/robot1``); a name outside the namespace stays absolute."""
    prefix = namespace_name(namespace).rstrip("/") + "/"
    return name[len(prefix) :] if name.startswith(prefix) else name


def clock_remapping(namespace: str) -> list[str]:
    """The ``--ros-args`` remapping that makes a node's sim time (rclpy's ``/clock``) the
    clock of ``namespace`` (none in the root namespace)."""
    clock = resolved_topic(CLOCK_TOPIC, namespace)
    return [] if clock == "/" + CLOCK_TOPIC else ["-r", f"/{CLOCK_TOPIC}:={clock}"]


STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Pendulum state: reliable, because in lockstep every state must reach the MPC (a lost
state is a lost update and a different walk); depth 1, because if a consumer falls behind
only the newest state is worth solving. Its publishers must be reliable too."""

PLAN_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Footstep plans: the latest plan is kept for late joiners (a restarted MPC, a recorder).
Publisher and subscribers must both be transient-local: a volatile publisher does not match
a transient-local subscriber."""

OUTPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Stamped outputs (sensors, commands, pipeline messages, diagnostics): reliable, with five
seconds of the bridge's ticks as slack for a slow reader such as a recorder (a reliable
writer only resends what its history still holds: with a depth of 10 a recorder starved for
0.1 s on a loaded CI machine lost 18 ticks; with 200, one starved for ~1 s by concurrent
builds lost 22)."""


PIPELINE_QOS = OUTPUT_QOS
"""Every topic of the lockstep pipeline (:mod:`~closedloop_walking.nodes.pipeline`): each
stamp's message is needed, by the next stage and by a recorder, so reliable and deep; volatile,
because a restarted stage must not answer old states (the whole-body node re-sends the one it
waits for)."""


class MessageError(ValueError):
    """A message that does not follow the contract of this module (names, sizes, codes)."""


# --- time -----------------------------------------------------------------------------------

_NS_PER_S = 1_000_000_000
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1


def nanoseconds_from_seconds(t_s: float) -> int:
    """Nearest integer number of nanoseconds to ``t_s`` [s], computed without rounding."""
    if not math.isfinite(t_s):
        raise MessageError(f"time must be finite to become nanoseconds, got {t_s}")
    return round(Fraction(t_s) * _NS_PER_S)


def seconds_from_nanoseconds(ns: int) -> float:
    """``ns / 1e9`` [s], correctly rounded (Python's integer true division)."""
    return int(ns) / _NS_PER_S


def _sec_nanosec(ns: int, what: str) -> tuple[int, int]:
    sec, nanosec = divmod(int(ns), _NS_PER_S)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise MessageError(f"{what} of {ns} ns does not fit the int32 seconds of the message")
    return sec, nanosec


def time_to_msg(ns: int) -> Time:
    """``builtin_interfaces/Time`` of ``ns`` >= 0 nanoseconds (floor seconds, 0 <= nanosec <
    1e9); :class:`MessageError` for a negative time (module docstring: times)."""
    if ns < 0:
        raise MessageError(f"time of {ns} ns is before t = 0: a stamp cannot be negative")
    sec, nanosec = _sec_nanosec(ns, "time")
    return Time(sec=sec, nanosec=nanosec)


def time_from_msg(msg: Time) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return msg.sec * _NS_PER_S + msg.nanosec


def duration_to_msg(ns: int) -> Duration:
    """``builtin_interfaces/Duration`` of ``ns`` nanoseconds, laid out as :func:`time_to_msg`."""
    sec, nanosec = _sec_nanosec(ns, "duration")
    return Duration(sec=sec, nanosec=nanosec)


def duration_from_msg(msg: Duration) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Duration``."""
    return msg.sec * _NS_PER_S + msg.nanosec


def _stamped(stamp_ns: int, frame_id: str) -> Header:
    return Header(stamp=time_to_msg(stamp_ns), frame_id=frame_id)


def _header(stamp_ns: int) -> Header:
    return _stamped(stamp_ns, WORLD_FRAME)


def _check_frame(header: Header, what: str) -> None:
    if header.frame_id != WORLD_FRAME:
        raise MessageError(f"{what}: frame_id must be {WORLD_FRAME!r}, got {header.frame_id!r}")


def _floats(values: Sequence[float] | np.ndarray) -> list[float]:
    """Python floats for a float64[] field (an ndarray is not a Sequence to rosidl)."""
    return np.asarray(values, dtype=float).reshape(-1).tolist()


# --- pendulum state -------------------------------------------------------------------------

STATE_CHANNELS = ("com_x", "com_y", "zmp_x", "zmp_y", "zmp_command_x", "zmp_command_y")


CONTACT_CHANNELS = ("contact_x", "contact_y", "contact_yaw", "contact_since")
"""Per sole on the ground, prefixed ``left_`` / ``right_``: its SoleContact."""


def mpc_state_to_msg(state: MpcState) -> JointState:
    """``/pendulum/state`` of an :class:`MpcState`; ``t_s`` is rounded to the nanosecond."""
    msg = JointState(header=_header(nanoseconds_from_seconds(state.t_s)))
    names = list(STATE_CHANNELS)
    contacts = []
    for contact in state.contacts:
        names += [f"{contact.foot.value}_{channel}" for channel in CONTACT_CHANNELS]
        pose = contact.pose
        contacts += [pose.x_m, pose.y_m, pose.yaw_rad, contact.since_s]
    msg.name = names
    msg.position = _floats(
        np.concatenate(
            [
                np.reshape(state.com_xy_m, 2),
                np.reshape(state.zmp_xy_m, 2),
                np.reshape(state.zmp_command_xy_m, 2),
                np.asarray(contacts, dtype=float),
            ]
        )
    )
    msg.velocity = _floats(
        np.concatenate([np.reshape(state.com_velocity_xy_mps, 2), np.zeros(len(names) - 2)])
    )
    return msg


def mpc_state_from_msg(msg: JointState) -> MpcState:
    """:class:`MpcState` of a ``/pendulum/state`` message; channels are looked up by name.

    Non-finite values are passed through: refusing them is the MPC's job
    (:class:`~closedloop_walking.core.errors.InvalidInputError`).
    """
    _check_frame(msg.header, PENDULUM_STATE_TOPIC)
    n = len(msg.name)
    if len(msg.position) != n or len(msg.velocity) != n:
        raise MessageError(
            f"{PENDULUM_STATE_TOPIC}: {n} names but {len(msg.position)} positions and "
            f"{len(msg.velocity)} velocities"
        )
    index = {name: i for i, name in enumerate(msg.name)}
    missing = [name for name in STATE_CHANNELS if name not in index]
    if missing:
        raise MessageError(f"{PENDULUM_STATE_TOPIC}: missing channels {', '.join(missing)}")
    position = np.asarray(msg.position, dtype=float)
    velocity = np.asarray(msg.velocity, dtype=float)

    def pair(values: np.ndarray, prefix: str) -> np.ndarray:
        return values[[index[f"{prefix}_x"], index[f"{prefix}_y"]]]

    contacts = []
    for foot in Foot:
        channels = [f"{foot.value}_{channel}" for channel in CONTACT_CHANNELS]
        if all(name in index for name in channels):
            x, y, yaw, since = (float(position[index[name]]) for name in channels)
            contacts.append(SoleContact(foot, since, SolePose(x, y, yaw)))
    return MpcState(
        t_s=seconds_from_nanoseconds(time_from_msg(msg.header.stamp)),
        com_xy_m=pair(position, "com"),
        com_velocity_xy_mps=pair(velocity, "com"),
        zmp_xy_m=pair(position, "zmp"),
        zmp_command_xy_m=pair(position, "zmp_command"),
        contacts=tuple(contacts),
    )


# --- footstep plan --------------------------------------------------------------------------

PLAN_COLUMNS = ("foot", "x", "y", "yaw", "t_ds", "t_s")
PLAN_ROW_CODE = -1.0
"""Foot code of row 0, the plan-level row."""
FOOT_CODES = {Foot.LEFT: 0.0, Foot.RIGHT: 1.0}
_FEET_BY_CODE = {code: foot for foot, code in FOOT_CODES.items()}


def _row(values: Sequence[float]) -> JointTrajectoryPoint:
    return JointTrajectoryPoint(positions=[float(v) for v in values])


def _sole_row(foot: Foot, pose: SolePose, t_ds_s: float = 0.0, t_s_s: float = 0.0) -> list:
    return [FOOT_CODES[foot], pose.x_m, pose.y_m, pose.yaw_rad, t_ds_s, t_s_s]


def plan_to_msg(plan: FootstepPlan, stamp_ns: int = 0) -> JointTrajectory:
    """``/footsteps`` (or ``/footsteps/optimized``) message of a plan; see the module table."""
    flags = [PLAN_ROW_CODE, float(plan.starts_from_stance), float(plan.ends_standing)]
    rows = [flags + [0.0, 0.0, plan.start_s]]
    rows.append(_sole_row(Foot.LEFT, plan.stance.left))
    rows.append(_sole_row(Foot.RIGHT, plan.stance.right))
    rows += [_sole_row(s.foot, s.pose, s.t_ds_s, s.t_s_s) for s in plan.steps]
    return JointTrajectory(
        header=_header(stamp_ns),
        joint_names=list(PLAN_COLUMNS),
        points=[_row(values) for values in rows],
    )


def _flag(value: float, name: str) -> bool:
    if value not in (0.0, 1.0):
        raise MessageError(f"{FOOTSTEPS_TOPIC}: {name} must be 0 or 1, got {value}")
    return value == 1.0


def _foot(code: float, row: int) -> Foot:
    if code not in _FEET_BY_CODE:
        raise MessageError(f"{FOOTSTEPS_TOPIC}: row {row}: foot code must be 0 or 1, got {code}")
    return _FEET_BY_CODE[code]


def _plan_rows(msg: JointTrajectory) -> list[dict[str, float]]:
    """Rows of a plan message as ``{column: value}``, columns looked up by name."""
    _check_frame(msg.header, FOOTSTEPS_TOPIC)
    names = list(msg.joint_names)
    if sorted(names) != sorted(PLAN_COLUMNS):
        raise MessageError(
            f"{FOOTSTEPS_TOPIC}: joint_names must be {', '.join(PLAN_COLUMNS)}, got {names}"
        )
    if len(msg.points) < 3:
        raise MessageError(f"{FOOTSTEPS_TOPIC}: needs the plan row and two stance rows")
    rows = []
    for i, point in enumerate(msg.points):
        if len(point.positions) != len(names):
            raise MessageError(
                f"{FOOTSTEPS_TOPIC}: row {i} has {len(point.positions)} values, not {len(names)}"
            )
        rows.append(dict(zip(names, point.positions, strict=True)))
    return rows


def _pose(row: Mapping[str, float]) -> SolePose:
    return SolePose(x_m=row["x"], y_m=row["y"], yaw_rad=row["yaw"])


def plan_from_msg(msg: JointTrajectory) -> FootstepPlan:
    """:class:`FootstepPlan` of a ``/footsteps`` message; raises :class:`MessageError`."""
    header, left, right, *steps = _plan_rows(msg)
    if header["foot"] != PLAN_ROW_CODE:
        raise MessageError(f"{FOOTSTEPS_TOPIC}: row 0 must be the plan row (foot code -1)")
    if _foot(left["foot"], 1) is not Foot.LEFT or _foot(right["foot"], 2) is not Foot.RIGHT:
        raise MessageError(f"{FOOTSTEPS_TOPIC}: rows 1 and 2 must be the left, then right sole")
    try:
        return FootstepPlan(
            stance=Stance(left=_pose(left), right=_pose(right)),
            start_s=header["t_s"],
            steps=tuple(
                Footstep(_foot(row["foot"], 3 + i), _pose(row), row["t_ds"], row["t_s"])
                for i, row in enumerate(steps)
            ),
            ends_standing=_flag(header["y"], "ends_standing (row 0, column y)"),
            starts_from_stance=_flag(header["x"], "starts_from_stance (row 0, column x)"),
        )
    except PlanError as error:
        raise MessageError(f"{FOOTSTEPS_TOPIC}: invalid plan: {error}") from error


# --- MPC outputs ----------------------------------------------------------------------------


def zmp_reference_to_msg(zmp_reference_xy_m: np.ndarray, stamp_ns: int) -> PointStamped:
    """``/mpc/zmp_reference``: the reference x_z,r [m] for [t⁰, t⁰ + Δt], stamped t⁰."""
    x, y = _floats(np.reshape(zmp_reference_xy_m, 2))
    return PointStamped(header=_header(stamp_ns), point=Point(x=x, y=y, z=0.0))


def zmp_reference_from_msg(msg: PointStamped) -> tuple[int, np.ndarray]:
    """``(stamp [ns], reference xy [m])`` of a ``/mpc/zmp_reference`` message."""
    _check_frame(msg.header, ZMP_REFERENCE_TOPIC)
    return time_from_msg(msg.header.stamp), np.array([msg.point.x, msg.point.y])


PREDICTION_CHANNELS = ("zmp_x", "zmp_y", "com_x", "com_y", "dcm_x", "dcm_y")
INPUT_CHANNELS = ("zmp_input_x", "zmp_input_y", "zmp_reference_x", "zmp_reference_y")
"""Optional channels of /mpc/prediction: the inputs u^k and references x_z,r^k of (22),
k = 0..C−1 (the last point, k = C, holds NaN: there is no input after the horizon)."""


@dataclass(frozen=True)
class MpcPrediction:
    """The modelled trajectory of one MPC update, as ``/mpc/prediction`` carries it.

    Sample ``k`` is at ``stamp_ns + sample_offsets_ns[k]`` = t⁰ + δ_d + kΔt [ns]; the arrays
    are (K, 2), columns x, y [m].
    """

    stamp_ns: int
    sample_offsets_ns: tuple[int, ...]
    zmp_xy_m: np.ndarray
    com_xy_m: np.ndarray
    dcm_xy_m: np.ndarray
    inputs_xy_m: np.ndarray | None = None
    """(C, 2) inputs u^k [m] (with :data:`INPUT_CHANNELS`), else None."""
    references_xy_m: np.ndarray | None = None
    """(C, 2) ZMP references x_z,r^k [m]; row 0 is the command of the update."""

    @property
    def failed(self) -> bool:
        """The empty prediction of a failed update (no points: the last command holds)."""
        return not self.sample_offsets_ns

    @property
    def sample_times_s(self) -> np.ndarray:
        """Absolute sample times [s] (each rounded from integer nanoseconds)."""
        return np.array(
            [seconds_from_nanoseconds(self.stamp_ns + dt) for dt in self.sample_offsets_ns]
        )


def prediction_from_solution(solution: MpcSolution) -> MpcPrediction:
    """The prediction of an MPC update; sample times are rounded to the nanosecond."""
    stamp_ns = nanoseconds_from_seconds(solution.t_s)
    offsets = tuple(nanoseconds_from_seconds(t) - stamp_ns for t in solution.sample_times_s)
    return MpcPrediction(
        stamp_ns=stamp_ns,
        sample_offsets_ns=offsets,
        zmp_xy_m=np.array(solution.zmp_xy_m, dtype=float),
        com_xy_m=np.array(solution.com_xy_m, dtype=float),
        dcm_xy_m=np.array(solution.dcm_xy_m, dtype=float),
        inputs_xy_m=np.array(solution.inputs_xy_m, dtype=float),
        references_xy_m=np.array(solution.references_xy_m, dtype=float),
    )


def failed_prediction(stamp_ns: int) -> MpcPrediction:
    """The /mpc/prediction of an update that failed at ``stamp_ns``: no points."""
    empty = np.zeros((0, 2))
    return MpcPrediction(stamp_ns, (), empty, empty, empty)


def prediction_to_msg(prediction: MpcPrediction) -> JointTrajectory:
    """``/mpc/prediction`` of an :class:`MpcPrediction`; see the module table."""
    p = prediction
    columns = np.hstack([p.zmp_xy_m, p.com_xy_m, p.dcm_xy_m])  # order of PREDICTION_CHANNELS
    names = list(PREDICTION_CHANNELS)
    if p.inputs_xy_m is not None:
        pad = np.full((1, 4), np.nan)
        columns = np.hstack(
            [columns, np.vstack([np.hstack([p.inputs_xy_m, p.references_xy_m]), pad])]
        )
        names += INPUT_CHANNELS
    points = [
        JointTrajectoryPoint(positions=_floats(row), time_from_start=duration_to_msg(offset))
        for row, offset in zip(columns, p.sample_offsets_ns, strict=True)
    ]
    return JointTrajectory(header=_header(p.stamp_ns), joint_names=names, points=points)


def prediction_from_msg(msg: JointTrajectory) -> MpcPrediction:
    """:class:`MpcPrediction` of a ``/mpc/prediction`` message; channels looked up by name."""
    _check_frame(msg.header, PREDICTION_TOPIC)
    index = {name: i for i, name in enumerate(msg.joint_names)}
    missing = [name for name in PREDICTION_CHANNELS if name not in index]
    if missing:
        raise MessageError(f"{PREDICTION_TOPIC}: missing channels {', '.join(missing)}")
    if any(len(point.positions) != len(index) for point in msg.points):
        raise MessageError(f"{PREDICTION_TOPIC}: every point needs one value per channel")
    values = np.array([p.positions for p in msg.points], dtype=float).reshape(-1, len(index))

    def pair(prefix: str) -> np.ndarray:
        return values[:, [index[f"{prefix}_x"], index[f"{prefix}_y"]]]

    inputs = references = None
    if all(name in index for name in INPUT_CHANNELS) and len(values):
        inputs, references = pair("zmp_input")[:-1], pair("zmp_reference")[:-1]
    return MpcPrediction(
        stamp_ns=time_from_msg(msg.header.stamp),
        sample_offsets_ns=tuple(duration_from_msg(p.time_from_start) for p in msg.points),
        zmp_xy_m=pair("zmp"),
        com_xy_m=pair("com"),
        dcm_xy_m=pair("dcm"),
        inputs_xy_m=inputs,
        references_xy_m=references,
    )


def modelled_next_state(prediction: MpcPrediction, mpc: IsMpc) -> np.ndarray | None:
    """The (c, ċ, z) (3, 2) that the update of ``prediction`` models at t⁰ + Δt, as its
    solution's ``next_state``: (20) from its first sample (t⁰ + δ_d; ċ = ω (x_u − c), (2))
    under its first reference, by ``mpc``'s model. None for a failed update or a
    prediction without references."""
    if prediction.failed or prediction.references_xy_m is None:
        return None
    com, dcm = prediction.com_xy_m[0], prediction.dcm_xy_m[0]
    state = np.stack([com, mpc.omega * (dcm - com), prediction.zmp_xy_m[0]])
    return mpc.next_state(state, prediction.references_xy_m[0])


# --- force distribution -----------------------------------------------------------------------

FOOT_REFERENCE_CHANNELS = (
    "t", "left_force_z", "left_cop_x", "left_cop_y", "right_force_z", "right_cop_x",
    "right_cop_y",
)  # fmt: skip


def foot_references_to_msg(references, stamp_ns: int) -> JointTrajectory:
    """``/force_distribution/references`` of a
    :class:`~closedloop_walking.core.walking_controller.FootReferences` (None: single
    support, no points); see the module table."""
    msg = JointTrajectory(header=_header(stamp_ns), joint_names=list(FOOT_REFERENCE_CHANNELS))
    if references is None:
        return msg
    columns = [references.times_s]
    for foot in Foot:
        columns += [references.force_n[foot], *references.cop_in_sole_xy_m[foot].T]
    msg.points = [_row(row) for row in np.column_stack(columns)]
    return msg


def foot_references_from_msg(msg: JointTrajectory):
    """``(stamp [ns], FootReferences or None)`` of a ``/force_distribution/references``."""
    from closedloop_walking.core.walking_controller import FootReferences

    _check_frame(msg.header, FOOT_REFERENCES_TOPIC)
    stamp_ns = time_from_msg(msg.header.stamp)
    if list(msg.joint_names) != list(FOOT_REFERENCE_CHANNELS):
        raise MessageError(
            f"{FOOT_REFERENCES_TOPIC}: joint_names must be {', '.join(FOOT_REFERENCE_CHANNELS)}"
        )
    if not msg.points:
        return stamp_ns, None
    if any(len(p.positions) != len(FOOT_REFERENCE_CHANNELS) for p in msg.points):
        raise MessageError(f"{FOOT_REFERENCES_TOPIC}: every point needs one value per channel")
    v = np.array([p.positions for p in msg.points], dtype=float)
    force = {Foot.LEFT: v[:, 1].copy(), Foot.RIGHT: v[:, 4].copy()}
    cop = {Foot.LEFT: v[:, 2:4].copy(), Foot.RIGHT: v[:, 5:7].copy()}
    return stamp_ns, FootReferences(v[:, 0].copy(), force, cop)


# --- simulation -----------------------------------------------------------------------------


def clock_to_msg(time_ns: int) -> Clock:
    """``/clock`` at sim time ``time_ns`` [ns]."""
    return Clock(clock=time_to_msg(time_ns))


def clock_from_msg(msg: Clock) -> int:
    """Sim time [ns] of a ``/clock`` message."""
    return time_from_msg(msg.clock)


def _vector3(values: Sequence[float] | np.ndarray, kind: type = Vector3) -> Vector3 | Point:
    x, y, z = _floats(np.reshape(values, 3))
    return kind(x=x, y=y, z=z)


def _array3(vector: Vector3 | Point) -> np.ndarray:
    return np.array([vector.x, vector.y, vector.z])


def _quaternion(wxyz: Sequence[float] | np.ndarray) -> Quaternion:
    """ROS quaternion (x, y, z, w) of MuJoCo's (w, x, y, z)."""
    w, x, y, z = _floats(np.reshape(wxyz, 4))
    return Quaternion(x=x, y=y, z=z, w=w)


def _wxyz(q: Quaternion) -> np.ndarray:
    return np.array([q.w, q.x, q.y, q.z])


def rotation_from_wxyz(wxyz: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z): child axes in the parent."""
    w, x, y, z = np.reshape(np.asarray(wxyz, dtype=float), 4)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def joint_state_to_msg(stamp_ns: int, joints: JointReadings) -> JointState:
    """``/joint_states`` of a driver's joint readings taken at ``stamp_ns`` [ns]."""
    msg = JointState(header=_stamped(stamp_ns, ""), name=list(joints.names))
    msg.position = _floats(joints.positions_rad)
    msg.velocity = _floats(joints.velocities_radps)
    msg.effort = _floats(joints.efforts_nm)
    return msg


def joint_state_from_msg(msg: JointState) -> tuple[int, JointReadings]:
    """``(stamp [ns], joint readings)`` of a ``/joint_states`` message; raises
    :class:`MessageError` if the position, velocity and effort arrays do not have one value
    per name."""
    n = len(msg.name)
    if not len(msg.position) == len(msg.velocity) == len(msg.effort) == n:
        raise MessageError(
            f"{JOINT_STATES_TOPIC}: {n} names but {len(msg.position)} positions, "
            f"{len(msg.velocity)} velocities and {len(msg.effort)} efforts"
        )
    return time_from_msg(msg.header.stamp), JointReadings(
        names=tuple(msg.name),
        positions_rad=np.array(msg.position, dtype=float),
        velocities_radps=np.array(msg.velocity, dtype=float),
        efforts_nm=np.array(msg.effort, dtype=float),
    )


def joint_command_to_msg(
    joint_names: Sequence[str], positions_rad: Sequence[float] | np.ndarray, stamp_ns: int = 0
) -> JointState:
    """``/joint_commands``: ``positions_rad[i]`` for ``joint_names[i]``, stamped with the tick
    it answers (0: unstamped)."""
    msg = JointState(header=_stamped(stamp_ns, ""), name=list(joint_names))
    msg.position = _floats(positions_rad)
    return msg


def release_to_msg(run_id: str = "") -> JointState:
    """The release of a lockstep simulation waiting to publish its tick 0: a
    ``/joint_commands`` message with no joints, stamped 0, its frame_id the run id of the
    simulation it releases (module table; a bridge of another run ignores it)."""
    return JointState(header=_stamped(0, run_id))


def release_run_id(msg: JointState) -> str:
    """The run id a release carries ('' for none)."""
    return msg.header.frame_id


def is_release(msg: JointState) -> bool:
    """Whether a ``/joint_commands`` message is the release (no joints, no positions)."""
    return not msg.name and not msg.position


def joint_command_from_msg(msg: JointState) -> JointCommand:
    """:class:`JointCommand` of a ``/joint_commands`` message; raises :class:`MessageError`
    when names and positions differ in number. Names and values are not checked against a
    robot here (``Simulator.command_from_names`` and ``validate_command`` do it); NaN passes."""
    if len(msg.name) != len(msg.position):
        raise MessageError(
            f"{JOINT_COMMANDS_TOPIC}: {len(msg.name)} names but {len(msg.position)} positions"
        )
    return JointCommand(
        stamp_ns=time_from_msg(msg.header.stamp),
        names=tuple(msg.name),
        positions_rad=np.array(msg.position, dtype=float),
    )


@dataclass(frozen=True, eq=False)
class StampedWrench:
    """The content of a WrenchStamped: force [N] and torque [N m] in ``frame_id``."""

    stamp_ns: int
    frame_id: str
    force_n: np.ndarray
    torque_nm: np.ndarray


def wrench_to_msg(
    force_n: np.ndarray, torque_nm: np.ndarray, stamp_ns: int, frame_id: str
) -> WrenchStamped:
    """A WrenchStamped (a foot's ground reaction: ``SoleWrench.force_n``, ``torque_nm`` in
    :data:`SOLE_FRAMES`)."""
    return WrenchStamped(
        header=_stamped(stamp_ns, frame_id),
        wrench=Wrench(force=_vector3(force_n), torque=_vector3(torque_nm)),
    )


def wrench_from_msg(msg: WrenchStamped) -> StampedWrench:
    """:class:`StampedWrench` of a WrenchStamped."""
    return StampedWrench(
        stamp_ns=time_from_msg(msg.header.stamp),
        frame_id=msg.header.frame_id,
        force_n=_array3(msg.wrench.force),
        torque_nm=_array3(msg.wrench.torque),
    )


def imu_to_msg(imu: ImuReading, stamp_ns: int, frame_id: str) -> Imu:
    """``/imu`` of an :class:`ImuReading` (``frame_id``: the IMU frame)."""
    return Imu(
        header=_stamped(stamp_ns, frame_id),
        orientation=_quaternion(imu.orientation_wxyz),
        angular_velocity=_vector3(imu.angular_velocity_radps),
        linear_acceleration=_vector3(imu.linear_acceleration_mps2),
    )


def imu_from_msg(msg: Imu) -> tuple[int, ImuReading]:
    """``(stamp [ns], reading)`` of an ``/imu`` message."""
    return time_from_msg(msg.header.stamp), ImuReading(
        orientation_wxyz=_wxyz(msg.orientation),
        angular_velocity_radps=_array3(msg.angular_velocity),
        linear_acceleration_mps2=_array3(msg.linear_acceleration),
    )


def odometry_to_msg(base: BaseState, stamp_ns: int) -> Odometry:
    """``/ground_truth/odom`` of a :class:`BaseState`: pose in ``world``, twist rotated from
    world axes into ``base_link`` axes (``R(q)ᵀ v``), as nav_msgs/Odometry wants it."""
    world_from_base = rotation_from_wxyz(base.quat_wxyz)
    twist = Twist(
        linear=_vector3(world_from_base.T @ base.linear_velocity_mps),
        angular=_vector3(world_from_base.T @ base.angular_velocity_radps),
    )
    return Odometry(
        header=_stamped(stamp_ns, WORLD_FRAME),
        child_frame_id=BASE_FRAME,
        pose=PoseWithCovariance(
            pose=Pose(
                position=_vector3(base.position_m, Point), orientation=_quaternion(base.quat_wxyz)
            )
        ),
        twist=TwistWithCovariance(twist=twist),
    )


def odometry_from_msg(msg: Odometry) -> tuple[int, BaseState]:
    """``(stamp [ns], base state)`` of a ``/ground_truth/odom`` message, the twist rotated
    back into world axes (exact up to the two rotations' rounding, ~1e-16 relative)."""
    _check_frame(msg.header, ODOM_TOPIC)
    if msg.child_frame_id != BASE_FRAME:
        raise MessageError(
            f"{ODOM_TOPIC}: child_frame_id must be {BASE_FRAME!r}, got {msg.child_frame_id!r}"
        )
    pose, twist = msg.pose.pose, msg.twist.twist
    quat_wxyz = _wxyz(pose.orientation)
    world_from_base = rotation_from_wxyz(quat_wxyz)
    return time_from_msg(msg.header.stamp), BaseState(
        position_m=_array3(pose.position),
        quat_wxyz=quat_wxyz,
        linear_velocity_mps=world_from_base @ _array3(twist.linear),
        angular_velocity_radps=world_from_base @ _array3(twist.angular),
    )


# --- serialized readers (an observer of every tick) --------------------------------------------

_CDR_LE = 1
"""Byte 1 of the CDR encapsulation header of little-endian plain CDR (ROS 2's default)."""


def _cdr_le(data: bytes, what: str) -> None:
    if len(data) < 12 or data[1] != _CDR_LE:
        raise MessageError(f"{what}: not a little-endian CDR message")


def clock_ns_from_cdr(data: bytes) -> int:
    """The time [ns] of a serialized ``/clock`` message (rosgraph_msgs/Clock), read from its
    bytes: the same as :func:`clock_from_msg` of the deserialized message, without building
    it (a raw subscription)."""
    _cdr_le(data, CLOCK_TOPIC)
    sec, nanosec = struct.unpack_from("<iI", data, 4)
    return sec * _NS_PER_S + nanosec


def odometry_pose_from_cdr(data: bytes) -> tuple[int, np.ndarray, np.ndarray]:
    """``(stamp [ns], base position [m], orientation (w, x, y, z))`` of a serialized
    ``/ground_truth/odom`` message (nav_msgs/Odometry), read from its bytes: the pose of
    :func:`odometry_from_msg`, exactly, without building the message. CDR aligns each field
    to its size, counted from the payload after the 4-byte encapsulation header."""
    _cdr_le(data, ODOM_TOPIC)
    sec, nanosec, frame_length = struct.unpack_from("<iII", data, 4)
    offset = 12 + frame_length  # payload offset of child_frame_id, before alignment
    offset += -offset % 4
    (child_length,) = struct.unpack_from("<I", data, 4 + offset)
    offset += 4 + child_length
    offset += -offset % 8
    values = np.frombuffer(data, dtype="<f8", count=7, offset=4 + offset)
    x, y, z, w = values[3:]
    return sec * _NS_PER_S + nanosec, values[:3].copy(), np.array([w, x, y, z])


# --- robot parameters -----------------------------------------------------------------------

NODE_PARAMETERS = ("use_sim_time", "start_type_description_service")
"""Parameters every rclpy node declares itself; they are not part of a robot file."""
_NODE_PARAMETER_PREFIXES = ("qos_overrides.",)


def flatten_parameters(nested: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    """``{'body': {'mass_kg': 62.4}}`` → ``{'body.mass_kg': 62.4}``, as rclpy names them."""
    flat: dict[str, object] = {}
    for key, value in nested.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_parameters(value, f"{dotted}."))
        else:
            flat[dotted] = value
    return flat


def nest_parameters(flat: Mapping[str, object]) -> dict[str, object]:
    """Inverse of :func:`flatten_parameters`: the nested dict ``config_from_dict`` takes.

    Raises :class:`~closedloop_walking.core.config.ConfigError` naming the key when a name is
    both a value and a section (``body: 1`` and ``body.mass_kg``). Array values (rclpy gives
    ``array.array`` for double arrays) become lists.
    """
    nested: dict[str, object] = {}
    for dotted, value in flat.items():
        *sections, leaf = dotted.split(".")
        node = nested
        for depth, section in enumerate(sections):
            child = node.setdefault(section, {})
            if not isinstance(child, dict):
                where = ".".join(sections[: depth + 1])
                raise ConfigError(where, f"is both a value and the section of {dotted}")
            node = child
        if isinstance(node.get(leaf), dict):
            raise ConfigError(dotted, "is both a value and a section")
        is_array = isinstance(value, Sequence) and not isinstance(value, str)
        node[leaf] = list(value) if is_array else value
    return nested


def robot_parameters(flat: Mapping[str, object]) -> dict[str, object]:
    """The nested robot configuration among a node's parameters (node-level ones dropped)."""
    return nest_parameters(
        {
            name: value
            for name, value in flat.items()
            if name not in NODE_PARAMETERS and not name.startswith(_NODE_PARAMETER_PREFIXES)
        }
    )


def robot_config_from_parameters(
    flat: Mapping[str, object], source_name: str, node_parameters: Collection[str] = ()
) -> RobotConfig:
    """The validated robot configuration among a node's parameters (``name: value``, as
    ``Node.get_parameters_by_prefix("")`` gives them); ``node_parameters`` are the node's own
    parameters, left out. Raises :class:`ConfigError` naming ``source_name`` and the key."""
    try:
        use_sim_time = flat.get("use_sim_time", False)
        if not isinstance(use_sim_time, bool):  # rclpy only logs it and goes on
            raise ConfigError("use_sim_time", f"expected a bool, got {type(use_sim_time).__name__}")
        robot = {name: v for name, v in flat.items() if name not in set(node_parameters)}
        return config_from_dict(robot_parameters(robot), source_name)
    except ConfigError as error:
        raise error.in_file(source_name) from None


# --- diagnostics ----------------------------------------------------------------------------


def diagnostics_to_msg(
    name: str, problem: str | None, hardware_id: str, values: Mapping[str, object], stamp_ns: int
):
    """``/diagnostics`` of one node: WARN with ``problem`` as its message, else OK ("ok");
    ``values`` as KeyValue strings; stamped ``stamp_ns`` (the node's last tick or update)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    status = DiagnosticStatus(
        level=DiagnosticStatus.WARN if problem else DiagnosticStatus.OK,
        name=name,
        message=problem or "ok",
        hardware_id=hardware_id,
        values=[KeyValue(key=str(key), value=str(value)) for key, value in values.items()],
    )
    array = DiagnosticArray(status=[status])
    array.header.stamp = time_to_msg(stamp_ns)
    return array


# --- velocity command -----------------------------------------------------------------------

CMD_VEL_TOPIC = "cmd_vel"
CMD_VEL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""``/cmd_vel`` subscriptions: best effort, so that every publisher matches (a best-effort
reader accepts reliable and best-effort writers, e.g. teleop tools on the default profile and
joystick drivers on the sensor-data one); only the newest command matters."""


def velocity_command_to_twist(command: VelocityCommand) -> Twist:
    """``/cmd_vel`` (geometry_msgs/Twist) of a command: linear.x = v_x, linear.y = v_y [m/s],
    angular.z = ω_z [rad/s], in the robot's heading frame (REP-103: x forward, y left, z up);
    the other three fields 0. ``step_in_place`` has no field in a Twist and is not sent."""
    return Twist(
        linear=Vector3(x=float(command.vx_mps), y=float(command.vy_mps), z=0.0),
        angular=Vector3(x=0.0, y=0.0, z=float(command.wz_radps)),
    )


def velocity_command_from_twist(msg: Twist) -> VelocityCommand:
    """The :class:`VelocityCommand` of a ``/cmd_vel`` message (``step_in_place`` false).

    linear.z, angular.x and angular.y are ignored (a walking robot does not fly or roll);
    NaN and inf pass through: refusing them is the receiver's job.
    """
    return VelocityCommand(
        vx_mps=msg.linear.x, vy_mps=msg.linear.y, wz_radps=msg.angular.z, step_in_place=False
    )


# --- gait intent ----------------------------------------------------------------------------

GAIT_CHANNELS = ("recovering_until_s", "stopping")


def gait_intent_to_msg(intent: GaitIntent, stamp_ns: int) -> JointState:
    """``/footsteps/gait`` of the reference stage's update at ``stamp_ns`` (module table)."""
    position = [float(intent.recovering_until_s), 1.0 if intent.stopping else 0.0]
    return JointState(header=_stamped(stamp_ns, WORLD_FRAME), name=list(GAIT_CHANNELS),
                      position=position)  # fmt: skip


def gait_intent_from_msg(msg: JointState) -> tuple[int, GaitIntent]:
    """``(stamp [ns], intent)`` of a ``/footsteps/gait`` message; MessageError if a channel
    is missing or the flag is not 0 or 1."""
    _check_frame(msg.header, GAIT_TOPIC)
    values = dict(zip(msg.name, msg.position, strict=False))
    if any(name not in values for name in GAIT_CHANNELS) or len(msg.position) != len(msg.name):
        raise MessageError(f"{GAIT_TOPIC}: expected the channels {GAIT_CHANNELS}, got {msg.name}")
    if values["stopping"] not in (0.0, 1.0):
        raise MessageError(f"{GAIT_TOPIC}: stopping must be 0 or 1, got {values['stopping']}")
    intent = GaitIntent(values["recovering_until_s"], values["stopping"] == 1.0)
    return time_from_msg(msg.header.stamp), intent


FOLLOWED_COMMAND_TOPIC = "footsteps/command"


def followed_command_to_msg(command: VelocityCommand, stamp_ns: int) -> TwistStamped:
    """``/footsteps/command`` of the command followed from ``stamp_ns`` on (module table)."""
    return TwistStamped(
        header=_stamped(stamp_ns, BASE_FRAME), twist=velocity_command_to_twist(command)
    )


def followed_command_from_msg(msg: TwistStamped) -> tuple[int, VelocityCommand]:
    """``(stamp [ns], command)`` of a ``/footsteps/command`` message."""
    return time_from_msg(msg.header.stamp), velocity_command_from_twist(msg.twist)
