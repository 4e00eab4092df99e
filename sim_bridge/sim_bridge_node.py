"""``sim_bridge_node``: the MuJoCo :class:`~sim_bridge.simulator.Simulator` as a ROS 2 node.

The plant of the graph (issue 4, item 5). It publishes the simulated robot's sensors and the
sim clock, takes joint position commands and pushes, and is the only clock of the graph:
every other node runs with ``use_sim_time``. Field layouts and frames of every message:
:mod:`closedloop_walking.nodes.messages` (one conversion function each way).

Topics (all reliable, volatile, depth 10; stamped in sim time; δ = the control period),
relative names shown resolved in the root namespace (``-r __ns:=/robot1`` moves them all,
the clock included, to ``/robot1/...``)::

    /left_foot/wrench    geometry_msgs/WrenchStamped   out  every wrench_period_s (δ), left_sole
    /right_foot/wrench   geometry_msgs/WrenchStamped   out  every wrench_period_s (δ), right_sole
    /imu                 sensor_msgs/Imu               out  every imu_period_s (δ), IMU frame
    /joint_states        sensor_msgs/JointState        out  every joint_states_period_s (δ)
    /clock               rosgraph_msgs/Clock           out  every clock_period_s (δ)
    /ground_truth/odom   nav_msgs/Odometry             out  every odom_period_s (δ), world/base_link
    /diagnostics         diagnostic_msgs/DiagnosticArray out every diagnostics_period_s (wall
                                                            time) and on each rejected message
    /joint_commands      sensor_msgs/JointState        in   positions by name
    /push                geometry_msgs/WrenchStamped   in   frame_id = body name
    /sim/hold            std_msgs/Bool                 in   true: a known restart, no timeout

After each tick the topics due go out in the order above: the robot driver's first,
``/joint_states`` last of them, so a controller that answers ``/joint_states`` has the tick's
other sensors on their way already, then the simulator's own (``/clock``, the ground truth)
while the controller already works on the tick.

**Lockstep** (``lockstep: true``, the default). After publishing the observation of tick
t_k the node does not step until a valid ``/joint_commands`` message *answers* t_k: its
``header.stamp`` is t_k or later, or it is unstamped (stamp 0: "any new command" releases
one tick). Each answering command advances exactly one control period, in its subscription
callback (so a fast controller sets the pace; one step of JVRC-1 is about 2 ms). A valid
command stamped before t_k (late, e.g. the answer to a tick the timeout already passed) is
taken as the command in force but releases nothing (counted as ``late_commands``). If no
answer comes within ``command_timeout_s`` of wall time, the node holds the last valid
command, advances one tick, logs it (throttled) and counts it (``timeouts``); it goes on
doing so every ``command_timeout_s`` while no controller answers. A slow machine therefore
gives a slower run, never a different one, as long as no timeout fires.

**The start** (``wait_for_release: true``, as ``bringup`` runs it, in either mode): tick 0 is
not published
at start-up (it would go out before anyone has matched, and be lost) but after the
*release* — a ``/joint_commands`` message with no joints
(:func:`~closedloop_walking.nodes.messages.release_to_msg`, stamp 0), or the first valid
command, which steps nothing — once each sensor topic has ``min_readers`` matched
subscriptions; so every reader gets tick 0 and the walk starts at t = 0, as the in-process
loop does. A command repeated before that counts as late. A release commands nothing and
never steps: its copies that come later (a sender repeats it until it sees ``/clock``) are
counted (``releases``) and ignored.

**Whose graph** (``run_id``, as ``bringup`` runs it). A release carries the run id of the
bridge it releases (:func:`~closedloop_walking.nodes.messages.release_to_msg`); with a
``run_id`` set, a release of another run (another bringup on the same graph) is ignored and
counted (``foreign_releases``), and only the run's release releases tick 0. The run id is on
``/diagnostics`` and in the ready line. Every :data:`GRAPH_CHECK_PERIOD_S` the node looks at
the publishers of its clock: another one (a stray simulator in the same domain and
namespace) is an ERROR line and a WARN on ``/diagnostics`` (``other_clock_publishers``), for
as long as it is there: two clocks make every sim-time reader's time meaningless.

**Restarts** (lockstep). While ``/sim/hold`` is true (bringup sets it while it respawns a
node) the lockstep timeout does not advance: sim time waits for the restart. When the number
of ``/joint_states`` readers grows while the node still waits on the same tick (a restarted
controller subscribed), that tick is published again after :data:`REPUBLISH_MARGIN_S`
(``republished_ticks``, :mod:`sim_bridge.restart_watch`): the new controller never received
it. Each timeout publishes ``/diagnostics`` at once.

**Free running** (``lockstep: false``), as a robot driver runs: a wall-clock timer every
δ / ``real_time_factor`` steps, with the newest valid command, the ticks that sim time owes
the wall clock (so that timer jitter does not slow the run down); when more than
``MAX_CATCH_UP_TICKS`` are owed, the machine is too slow: it counts an ``overrun`` and runs
on from there, without a burst. ``real_time_factor: 0.0``: one tick per timer call, as fast
as the executor can (JVRC-1: about 900 ticks/s here). It never waits; ``/diagnostics`` says
how many ticks were answered before the step past them (``tick_on_time_ratio``) and the
sensor-to-command latency (wall time from a tick's sensors out to the command stamped with
it in, median and p99), and ``latency_file`` gets every latency at exit. With
``wait_for_release`` the clock starts once the command answering tick 0 came (the
controller's start: its first update, while its solvers warm up). The two behaviours are the
strategies of :mod:`sim_bridge.stepping`.

**Pushes.** A ``/push`` message is a :class:`~sim_bridge.disturbances.Push` on the body named
in ``frame_id``: force [N] and torque [N·m] in *world* axes at the body's CoM, constant for
``push_duration_s`` (a parameter, 0.1 s by default; the message has no duration field). It
starts at ``header.stamp`` if that lies ahead, else at the current sim time, rounded up to the
physics step; so a push stamped ahead of time is applied at the same instant in every run.
A push whose force exceeds ``push_max_force_n`` (5000 N: 8 times JVRC-1's weight, 20 times
the 25.6 N s over 0.1 s that the push sweeps reach; 1e6 N makes MuJoCo's accelerations
blow up) or whose torque exceeds ``push_max_torque_nm`` (1000 N m), in norm, is refused.
The conversions of ``/push`` live here (:func:`push_to_msg`, :func:`push_from_msg`): a
push is the simulator's, not the controller's.

**Bad input.** A command with NaN/inf, unknown or repeated names, a wrong count (names vs
positions, or not every joint exactly once) or a value outside the joint's control range is
refused: one log line (throttled to one per second), the last valid command held, its kind
counted on ``/diagnostics`` (``wrong_count``, ``bad_names``, ``non_finite``,
``out_of_range``). A push on an unknown body, with NaN or inf, or beyond the bounds above is
refused the same way (``rejected_pushes``). No message can end the node.

Parameters: the robot's file (``--ros-args --params-file config/robots/jvrc1.yaml``), built
into a :class:`~closedloop_walking.core.config.RobotConfig` as ``mpc_node`` does, plus the
node's own, all read-only, with the defaults of :data:`NODE_PARAMETERS`: ``terrain.*`` (the
fields of :class:`~sim_bridge.terrain.Terrain`: ``terrain.kind`` flat/uneven/bumpy/slope/soft,
...), ``seed``, ``physics_dt_s``, ``control_period_s`` (0: the robot's
``force_control.wbc_period_s``), ``robot_file`` (a model file replacing the packaged one),
``lockstep``, ``command_timeout_s``, ``real_time_factor``, ``push_duration_s``,
``push_max_force_n``, ``push_max_torque_nm``,
``diagnostics_period_s`` and the five publication periods (0: every tick; else a whole
number of control periods). A bad value ends the process with one line and exit code 1;
Ctrl-C or SIGTERM with exit code 0. All timers run on the steady clock, never on sim time.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool

from closedloop_walking.core.config import ConfigError, RobotConfig
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.executor import LeanEndpoints
from closedloop_walking.nodes.process import node_main
from sim_bridge.disturbances import Push
from sim_bridge.restart_watch import ReturningReader
from sim_bridge.robot_builder import ModelBuildError
from sim_bridge.simulator import InvalidCommandError, Observation, Simulator
from sim_bridge.stepping import FreeRunningStepping, LockstepStepping
from sim_bridge.terrain import Terrain

NODE_NAME = "sim_bridge_node"
WARNING_THROTTLE_S = 1.0
REJECTION_KINDS = ("wrong_count", "bad_names", "non_finite", "out_of_range")
COUNTERS = (
    "ticks",
    "commands",
    "late_commands",
    "timeouts",
    "overruns",
    "releases",
    "foreign_releases",
    "republished_ticks",
    "pushes",
    "rejected_pushes",
)
"""Counters on ``/diagnostics`` (besides one per rejection kind and their sum)."""
GRAPH_CHECK_PERIOD_S = 0.2
"""Steady-clock period of the checks of the graph: other /clock publishers, a reader that
(re)subscribed while lockstep waits (:mod:`sim_bridge.restart_watch`) [s]."""
REPUBLISH_MARGIN_S = 0.5
"""Wall time between a new /joint_states reader seen and the tick waited on sent again [s]."""
PUBLISHED = ("wrench", "imu", "joint_states", "clock", "odom")
"""Publication groups, in publication order (each has a ``<group>_period_s`` parameter)."""

_TERRAIN_DEFAULTS = {f"terrain.{f.name}": f.default for f in dataclasses.fields(Terrain)}
NODE_PARAMETERS: dict[str, tuple[object, str]] = {
    **{
        name: (default, f"{name.split('.')[1]} of sim_bridge.terrain.Terrain")
        for name, default in _TERRAIN_DEFAULTS.items()
    },
    "seed": (0, "seed of the terrain (uneven ground)"),
    "physics_dt_s": (0.001, "physics step [s]"),
    "control_period_s": (0.0, "control period [s]; 0: force_control.wbc_period_s"),
    "robot_file": ("", "model file replacing the packaged one ('' = packaged)"),
    "lockstep": (True, "step only when the tick's command came (else free running)"),
    "command_timeout_s": (0.5, "lockstep: wall time to wait for a tick's command [s]"),
    "wait_for_release": (
        False,
        "publish tick 0 only after a first command (free running: and "
        "start the clock once it is answered)",
    ),
    "run_id": ("", "the run this bridge belongs to: only a release carrying it counts"),
    "min_readers": (0, "with wait_for_release: matched readers each sensor topic needs first"),
    "real_time_factor": (1.0, "free running: sim seconds per wall second (0: no limit)"),
    "latency_file": (
        "",
        "free running: at exit, the on-time ticks and sensor-to-command "
        "latencies as JSON here ('' = none)",
    ),
    "push_duration_s": (0.1, "duration of a /push [s]"),
    "push_max_force_n": (5000.0, "largest |force| of a /push accepted [N]"),
    "push_max_torque_nm": (1000.0, "largest |torque| of a /push accepted [N m]"),
    "diagnostics_period_s": (1.0, "wall-time period of /diagnostics [s]"),
    **{
        f"{group}_period_s": (0.0, f"sim-time period of {group} [s]; 0: every tick")
        for group in PUBLISHED
    },
}
"""The node's own parameters: name → (default, description); the rest is the robot file."""


class RejectedCommandError(InvalidInputError):
    """A ``/joint_commands`` message the node refused, with its kind (REJECTION_KINDS)."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


@dataclass(frozen=True)
class BridgeSettings:
    """The node's own parameters, validated (see :data:`NODE_PARAMETERS`)."""

    terrain: Terrain
    seed: int
    physics_dt_s: float
    control_period_s: float | None
    robot_file: str | None
    lockstep: bool
    command_timeout_s: float
    real_time_factor: float
    push_duration_s: float
    diagnostics_period_s: float
    periods_s: dict[str, float]
    wait_for_release: bool = False
    min_readers: int = 0
    push_max_force_n: float = 5000.0
    push_max_torque_nm: float = 1000.0
    run_id: str = ""
    latency_file: str = ""


def _typed(name: str, default: object, value: object) -> object:
    """``value`` with the type of ``default`` (an integer is accepted for a float)."""
    kind = type(default)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if type(value) is not kind:
        raise ConfigError(name, f"expected a {kind.__name__}, got {value!r}")
    return value


def settings_from_parameters(values: dict[str, object]) -> BridgeSettings:
    """:class:`BridgeSettings` of the node's parameter values; ConfigError naming the key."""
    v = {
        name: _typed(name, default, values[name]) for name, (default, _) in NODE_PARAMETERS.items()
    }
    positive = ("physics_dt_s", "command_timeout_s", "push_duration_s", "diagnostics_period_s",
                "push_max_force_n", "push_max_torque_nm")  # fmt: skip
    for name in positive:
        if not v[name] > 0.0:
            raise ConfigError(name, f"must be > 0, got {v[name]}")
    for name in ("control_period_s", "real_time_factor", *(f"{g}_period_s" for g in PUBLISHED)):
        if not v[name] >= 0.0:
            raise ConfigError(name, f"must be >= 0, got {v[name]}")
    if v["min_readers"] < 0:
        raise ConfigError("min_readers", f"must be >= 0, got {v['min_readers']}")
    try:
        terrain = Terrain(**{name.split(".")[1]: v[name] for name in _TERRAIN_DEFAULTS})
    except InvalidInputError as error:
        raise ConfigError("terrain", str(error)) from None
    return BridgeSettings(
        terrain=terrain,
        seed=v["seed"],
        physics_dt_s=v["physics_dt_s"],
        control_period_s=v["control_period_s"] or None,
        robot_file=v["robot_file"] or None,
        lockstep=v["lockstep"],
        command_timeout_s=v["command_timeout_s"],
        wait_for_release=v["wait_for_release"],
        min_readers=v["min_readers"],
        real_time_factor=v["real_time_factor"],
        push_duration_s=v["push_duration_s"],
        push_max_force_n=v["push_max_force_n"],
        push_max_torque_nm=v["push_max_torque_nm"],
        diagnostics_period_s=v["diagnostics_period_s"],
        latency_file=v["latency_file"],
        run_id=v["run_id"],
        periods_s={group: v[f"{group}_period_s"] for group in PUBLISHED},
    )


def every_ticks(name: str, period_s: float, control_period_ns: int) -> int:
    """A publication period as a whole number of control ticks (0 s: every tick)."""
    if period_s == 0.0:
        return 1
    ticks = round(period_s * 1e9 / control_period_ns)
    if ticks < 1 or abs(ticks * control_period_ns - period_s * 1e9) > 1e-3 * control_period_ns:
        raise ConfigError(
            name,
            f"{period_s:g} s is not a whole number of control periods ({control_period_ns} ns)",
        )
    return ticks


def push_to_msg(push: Push) -> WrenchStamped:
    """``/push`` of a :class:`Push`: body in frame_id, start in the stamp (rounded to the
    nanosecond); its duration is not in the message (the receiver's ``push_duration_s``)."""
    start_ns = m.nanoseconds_from_seconds(push.start_s)
    return m.wrench_to_msg(np.array(push.force_n), np.array(push.torque_nm), start_ns, push.body)


def push_from_msg(msg: WrenchStamped, duration_s: float) -> Push:
    """The :class:`Push` of a ``/push`` message lasting ``duration_s`` [s] from its stamp.

    Raises :class:`~closedloop_walking.core.errors.InvalidInputError` (empty body name, NaN or
    inf force or torque, a negative stamp, non-positive duration).
    """
    wrench = m.wrench_from_msg(msg)
    return Push(
        body=wrench.frame_id,
        start_s=m.seconds_from_nanoseconds(wrench.stamp_ns),
        duration_s=duration_s,
        force_n=tuple(wrench.force_n),
        torque_nm=tuple(wrench.torque_nm),
    )


def check_push_bounds(push: Push, settings: BridgeSettings) -> None:
    """Raise :class:`~closedloop_walking.core.errors.InvalidInputError` if the push's force or
    torque exceeds, in norm, ``push_max_force_n`` or ``push_max_torque_nm``."""
    bounds = (
        ("force", push.force_n, "push_max_force_n", settings.push_max_force_n, "N"),
        ("torque", push.torque_nm, "push_max_torque_nm", settings.push_max_torque_nm, "N m"),
    )
    for what, vector, key, bound, unit in bounds:
        size = float(np.linalg.norm(vector))
        if size > bound:
            raise InvalidInputError(
                f"push on {push.body}: |{what}| = {size:.6g} {unit} is above "
                f"{key} = {bound:g} {unit}"
            )


class SimBridgeNode(LeanEndpoints):
    """``sim_bridge_node``: a :class:`Simulator` behind the topics of the module docstring.

    ``source_name`` names the parameter file(s) in configuration errors; other keyword
    arguments go to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, source_name: str = "", **kwargs) -> None:
        super().__init__(NODE_NAME, automatically_declare_parameters_from_overrides=True, **kwargs)
        source_name = source_name or self.get_fully_qualified_name()
        try:
            self.settings = self._settings(source_name)
            self.robot = self._robot_config(source_name)
            s = self.settings
            self.sim = Simulator(
                self.robot,
                terrain=s.terrain,
                seed=s.seed,
                physics_dt_s=s.physics_dt_s,
                control_period_s=s.control_period_s,
                robot_file=s.robot_file,
            )
            self.every = {
                group: every_ticks(f"{group}_period_s", period, self.sim.control_period_ns)
                for group, period in s.periods_s.items()
            }
        except (ConfigError, InvalidInputError, ModelBuildError) as error:
            self.destroy_node()
            if isinstance(error, ConfigError) and not error.source:
                raise error.in_file(source_name) from None
            raise
        self._command = self.sim.half_sitting
        self._joint_names = set(self.sim.joint_names)
        self.counters = dict.fromkeys(COUNTERS, 0)
        self.rejected = dict.fromkeys(REJECTION_KINDS, 0)
        self.last_problem = ""
        self._problem_now = False
        self._imu_frame = self.robot.model.imu_body or self.robot.model.base_body or m.BASE_FRAME
        self.held = False  # a known restart: lockstep waits without timeout
        self._returning = ReturningReader(REPUBLISH_MARGIN_S)
        self._other_clocks: list[str] = []
        self._create_endpoints()
        mode = self._create_timers()
        self._released = not s.wait_for_release
        if self._released:
            self._publish(self.sim.observe())
        else:
            mode += ", tick 0 on release"
            self._release_timer = self.create_timer(
                0.02, self._publish_first_tick, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
            self._release_timer.cancel()
        self.get_logger().info(
            f"MuJoCo {self.robot.name} ready: {len(self.sim.joint_names)} joints, "
            f"{self.sim.mass_kg:.1f} kg, {s.terrain.kind} terrain, control period "
            f"{self.sim.control_period_ns / 1e6:g} ms ({self.sim.steps_per_control} physics "
            f"steps), {mode}" + (f", run {s.run_id}" if s.run_id else "")
        )

    def _create_endpoints(self) -> None:
        qos = m.OUTPUT_QOS
        self.clock_pub = self.create_publisher(ClockMsg, m.CLOCK_TOPIC, qos)
        self.wrench_pubs = [
            self.create_publisher(WrenchStamped, t, qos) for t in m.FOOT_WRENCH_TOPICS
        ]
        self.imu_pub = self.create_publisher(Imu, m.IMU_TOPIC, qos)
        self.odom_pub = self.create_publisher(Odometry, m.ODOM_TOPIC, qos)
        self.joint_states_pub = self.create_publisher(JointState, m.JOINT_STATES_TOPIC, qos)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, m.DIAGNOSTICS_TOPIC, qos)
        self.create_subscription(JointState, m.JOINT_COMMANDS_TOPIC, self._on_command, qos)
        self.create_subscription(WrenchStamped, m.PUSH_TOPIC, self._on_push, qos)
        self.create_subscription(Bool, m.HOLD_TOPIC, self._on_hold, qos)

    def _create_timers(self) -> str:
        """Diagnostics and the stepping strategy (:mod:`sim_bridge.stepping`), on the steady
        clock; the mode, in words."""
        s = self.settings
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(s.diagnostics_period_s, self.publish_diagnostics, clock=steady)
        self.create_timer(GRAPH_CHECK_PERIOD_S, self._check_graph, clock=steady)
        if s.lockstep:
            self.stepping = LockstepStepping(self, s.command_timeout_s)
        else:
            self.stepping = FreeRunningStepping(self, s.real_time_factor, s.wait_for_release)
        return self.stepping.describe()

    # ------------------------------------------------------------------ parameters
    def _declare(self, name: str, default: object, description: str) -> object:
        """Declare one node parameter (read-only), or take the value the overrides gave."""
        if not self.has_parameter(name):
            descriptor = ParameterDescriptor(description=description, read_only=True)
            return self.declare_parameter(name, default, descriptor).value
        self._make_read_only(name, description)
        return self.get_parameter(name).value

    def _make_read_only(self, name: str, description: str) -> None:
        """Describe an already declared parameter and make it read-only (keeping its type)."""
        descriptor = ParameterDescriptor(
            description=description, type=self.get_parameter(name).type_.value, read_only=True
        )
        self.set_descriptor(name, descriptor)

    def _settings(self, source_name: str) -> BridgeSettings:
        values = {
            name: self._declare(name, default, description)
            for name, (default, description) in NODE_PARAMETERS.items()
        }
        try:
            return settings_from_parameters(values)
        except ConfigError as error:
            raise error.in_file(source_name) from None

    def _robot_config(self, source_name: str) -> RobotConfig:
        """The robot configuration from the other parameters, which become read-only."""
        flat = {name: p.value for name, p in self.get_parameters_by_prefix("").items()}
        robot = m.robot_config_from_parameters(flat, source_name, NODE_PARAMETERS)
        robot_flat = {name: v for name, v in flat.items() if name not in NODE_PARAMETERS}
        for name in m.flatten_parameters(m.robot_parameters(robot_flat)):
            self._make_read_only(name, f"robot configuration {name}, read at start-up")
        return robot

    # ------------------------------------------------------------------ stepping
    def advance(self) -> None:
        """One control period with the command in force, then publish what is due."""
        observation = self.sim.step(self._command)
        self.counters["ticks"] += 1
        self._publish(observation)

    def started(self) -> bool:
        """Tick 0 is out (after the release, once the readers matched)."""
        return self._released and not self._release_timer_active()

    def _on_hold(self, msg: Bool) -> None:
        """``sim/hold``: while true, lockstep waits however long a known restart takes."""
        if bool(msg.data) != self.held:
            self.held = bool(msg.data)
            what = "held for a restart (no timeout)" if self.held else "hold released"
            self.get_logger().info(f"t = {self.sim.time_ns / 1e9:.3f} s: {what}")

    def _check_graph(self) -> None:
        """Another publisher of this bridge's clock is told (ERROR once, WARN on
        ``/diagnostics``: the graph's time cannot be trusted); in lockstep, the tick waited
        on goes out again for a reader that (re)subscribed (:mod:`sim_bridge.restart_watch`)."""
        clocks = self.get_publishers_info_by_topic(m.CLOCK_TOPIC)
        others = sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in clocks)
        own = self.get_fully_qualified_name()
        if own in others:
            others.remove(own)  # once: a stray of the same name stays
        if len(clocks) > 1 and not self._other_clocks:
            self.note_problem(
                f"{len(clocks) - 1} other publisher(s) of {self.resolve_topic_name(m.CLOCK_TOPIC)}"
                f" (nodes {', '.join(sorted(set(others)))}): two clocks in one graph"
            )
            self.get_logger().error(self.last_problem)
            self.publish_diagnostics()
        self._other_clocks = others if len(clocks) > 1 else []
        if not (self.settings.lockstep and self.started()):
            return
        readers = self.joint_states_pub.get_subscription_count()
        if self._returning.update(time.monotonic(), readers, self.sim.time_ns):
            self.counters["republished_ticks"] += 1
            self.get_logger().info(
                f"a new reader of {m.JOINT_STATES_TOPIC} while waiting: t = "
                f"{self.sim.time_ns / 1e9:.3f} s published again"
            )
            self._publish(self.sim.observe())  # a new wait for the tick sent again

    def _publish(self, observation: Observation) -> None:
        """The topics due at this tick, the driver's first, ``/joint_states`` last of them
        (module docstring)."""
        readings = self.sim.readings(observation)  # what a robot driver publishes
        stamp_ns = readings.stamp_ns
        tick = stamp_ns // self.sim.control_period_ns
        due = {group for group, every in self.every.items() if tick % every == 0}
        if "wrench" in due:
            for pub, foot, frame in zip(self.wrench_pubs, Foot, m.SOLE_FRAMES, strict=True):
                wrench = readings.wrenches[foot]
                pub.publish(m.wrench_to_msg(wrench.force_n, wrench.torque_nm, stamp_ns, frame))
        if "imu" in due:
            self.imu_pub.publish(m.imu_to_msg(readings.imu, stamp_ns, self._imu_frame))
        if "joint_states" in due:
            self.joint_states_pub.publish(m.joint_state_to_msg(stamp_ns, readings.joints))
        self.stepping.published(stamp_ns)  # the sensors are out
        if "clock" in due:
            self.clock_pub.publish(m.clock_to_msg(stamp_ns))
        if "odom" in due:  # ground truth, for evaluation
            self.odom_pub.publish(m.odometry_to_msg(observation.base, stamp_ns))

    # ------------------------------------------------------------------ commands
    def command_from_msg(self, msg: JointState) -> np.ndarray:
        """The full, valid command vector of a message, or :class:`RejectedCommandError`."""
        try:
            command = m.joint_command_from_msg(msg)
        except m.MessageError as error:
            raise RejectedCommandError("wrong_count", str(error)) from None
        names = command.names
        try:
            vector = self.sim.command_from_names(names, command.positions_rad)
        except InvalidCommandError as error:
            good_names = set(names) <= self._joint_names and len(set(names)) == len(names)
            raise RejectedCommandError(
                "wrong_count" if good_names else "bad_names", str(error)
            ) from None
        if not np.all(np.isfinite(vector)):
            bad = [self.sim.joint_names[i] for i in np.flatnonzero(~np.isfinite(vector))]
            raise RejectedCommandError(
                "non_finite", f"{len(bad)} non-finite position(s): {bad[:5]}"
            )
        try:
            return self.sim.validate_command(vector)
        except InvalidCommandError as error:
            raise RejectedCommandError("out_of_range", str(error)) from None

    def _on_command(self, msg: JointState) -> None:
        if m.is_release(msg):
            run = m.release_run_id(msg)
            if self.settings.run_id and run != self.settings.run_id:
                self.counters["foreign_releases"] += 1
                self.note_problem(
                    f"a release of run {run or '(none)'} ignored: this bridge is run "
                    f"{self.settings.run_id} (another bringup on this graph?)"
                )
                self.warn(self.last_problem)
                return
            self.counters["releases"] += 1
            if not self._released:
                self._released = True
                self._release_timer.reset()
            return
        try:
            self._command = self.command_from_msg(msg)
        except RejectedCommandError as error:
            self.rejected[error.kind] += 1
            self.note_problem(f"{m.JOINT_COMMANDS_TOPIC} rejected ({error.kind}): {error}")
            self.get_logger().warning(
                f"{self.last_problem}; holding the last valid command",
                throttle_duration_sec=WARNING_THROTTLE_S,
            )
            self.publish_diagnostics()
            return
        self.counters["commands"] += 1
        self._problem_now = False
        if not self._released:  # the release: publish tick 0 once the readers are matched
            if self.settings.run_id:  # only the run's own release releases
                self.counters["late_commands"] += 1
                return
            self._released = True
            self._release_timer.reset()
            return
        if self._release_timer_active():
            self.counters["late_commands"] += 1  # a release repeated before tick 0 went out
            return
        self.stepping.command(m.time_from_msg(msg.header.stamp))

    def _release_timer_active(self) -> bool:
        timer = getattr(self, "_release_timer", None)
        return timer is not None and not timer.is_canceled()

    def _publish_first_tick(self) -> None:
        """After the release: tick 0, once every sensor topic has ``min_readers`` matched
        subscriptions (so that everyone receives it: the walk then starts at t = 0, as in
        process, whatever the discovery took)."""
        publishers = (self.clock_pub, *self.wrench_pubs, self.imu_pub, self.odom_pub,
                      self.joint_states_pub)  # fmt: skip
        if any(p.get_subscription_count() < self.settings.min_readers for p in publishers):
            return
        self._release_timer.cancel()
        self._publish(self.sim.observe())
        self.get_logger().info("released: tick 0 published")

    # ------------------------------------------------------------------ pushes
    def _on_push(self, msg: WrenchStamped) -> None:
        try:
            push = push_from_msg(msg, self.settings.push_duration_s)
            check_push_bounds(push, self.settings)
            dt_ns = self.sim.physics_dt_ns
            start_ns = max(m.nanoseconds_from_seconds(push.start_s), self.sim.time_ns)
            start_ns = -(-start_ns // dt_ns) * dt_ns  # up to the physics step
            push = dataclasses.replace(push, start_s=m.seconds_from_nanoseconds(start_ns))
            self.sim.schedule_push(push)
        except InvalidInputError as error:
            self.counters["rejected_pushes"] += 1
            self.note_problem(f"{m.PUSH_TOPIC} rejected: {error}")
            self.get_logger().warning(self.last_problem, throttle_duration_sec=WARNING_THROTTLE_S)
            self.publish_diagnostics()
            return
        self.counters["pushes"] += 1
        self.get_logger().info(
            f"push on {push.body}: {push.force_n} N, {push.torque_nm} N m from "
            f"t = {push.start_s:.3f} s for {push.duration_s:g} s"
        )

    # ------------------------------------------------------------------ diagnostics
    def note_problem(self, text: str) -> None:
        self.last_problem = text
        self._problem_now = True

    def warn(self, text: str) -> None:
        self.get_logger().warning(text, throttle_duration_sec=WARNING_THROTTLE_S)

    def publish_diagnostics(self) -> None:
        """WARN while the latest command was refused or the latest tick timed out, or MuJoCo
        warned; OK otherwise."""
        warnings = self.sim.warnings()
        warn = self._problem_now or bool(warnings) or bool(self._other_clocks)
        values = {
            "sim_time_s": f"{self.sim.time_ns / 1e9:.9f}",
            "mode": self.stepping.name,
            "run_id": self.settings.run_id,
            "held": self.held,
            "other_clock_publishers": ", ".join(self._other_clocks),
            **self.counters,
            **self.stepping.values(),
            "rejected_commands": sum(self.rejected.values()),
            **self.rejected,
            "last_problem": self.last_problem,
            "mujoco_warnings": ", ".join(f"{k}: {n}" for k, n in warnings.items()),
        }
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            name=f"{NODE_NAME}: MuJoCo simulation",
            message=(self.last_problem if self._problem_now else str(warnings)) if warn else "ok",
            hardware_id=self.robot.name,
            values=[KeyValue(key=key, value=str(value)) for key, value in values.items()],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = m.time_to_msg(self.sim.time_ns)
        self.diagnostics_pub.publish(array)

    def close(self) -> str:
        """Close the simulator; one line summing up the run."""
        self.sim.close()
        self.stepping.close(self.settings.latency_file)
        c = self.counters
        timing = self.stepping.values()
        on_time = f", on time {timing['tick_on_time_ratio']}" if timing else ""
        return (
            f"{NODE_NAME} stopped at t = {self.sim.time_ns / 1e9:.3f} s after {c['ticks']} ticks "
            f"({c['commands']} commands, {sum(self.rejected.values())} rejected, "
            f"{c['timeouts']} timeouts, {c['pushes']} pushes{on_time})"
        )


def main(args: list[str] | None = None) -> int:
    """Entry point of ``sim_bridge_node``: 0 after Ctrl-C or SIGTERM, 1 on bad parameters."""
    fatal = (ConfigError, ParameterException, InvalidInputError, ModelBuildError)
    return node_main(
        NODE_NAME, lambda source: SimBridgeNode(source_name=source), fatal, args,
        on_exit=SimBridgeNode.close,
    )  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
