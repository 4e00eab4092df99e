"""The whole walking controller as one ROS 2 node, in lockstep with ``sim_bridge_node``.

A thin shell over :class:`~closedloop_walking.core.walking_controller.WalkingController`
(estimator → pendulum layer: planner, recovery, feasibility, IS-MPC (24)-(38), force
distribution (Sec. V-A) → whole-body QP → joint position commands), driven over DDS exactly
as :func:`~closedloop_walking.humanoid.simulate.run_simulation` drives it in process. This
increment runs the controller in one process; splitting it into ``feasibility_node``,
``mpc_node``, ``force_distribution_node`` and ``wbc_node`` is a later increment of issue 6.

**One tick.** The robot driver (here the bridge) publishes, per control period δ, both foot
wrenches, ``/imu`` and ``/joint_states`` last, all stamped t_k. The node keeps the messages
by stamp (:mod:`~closedloop_walking.nodes.tick_assembly`); when the set for t_k is complete
(joint states, both wrenches and the IMU stamped t_k) it turns them into the controller's
:class:`~closedloop_walking.core.estimation.Sensors` with the in-process code
(:class:`~closedloop_walking.core.sensor_map.SensorMap`, so both loops see the same
numbers: every field is float64 and travels bit-exactly), calls ``step`` and publishes
``/joint_commands`` stamped t_k: the model's joints from the controller, any other simulated
joint at its half-sitting angle (``model.half_sitting``, the command the simulator starts
with and the in-process loop holds). That command releases the bridge's next tick. An
incomplete tick overtaken by a newer complete one is dropped and counted (``sensor_gaps``).

**First tick: anchoring.** The controller is reset (standing on both soles) at the first
complete tick, anchored on its own estimate: the soles where the first tick's joint angles
and IMU put them, in the start frame they define (midway between the soles on the ground,
heading along the base: :mod:`~closedloop_walking.core.sole_anchor`), as the in-process loop
does. No ground truth is read (the node does not subscribe ``/ground_truth/odom``): the
node runs on a robot as on the simulator.

**Commands.** ``/cmd_vel`` (geometry_msgs/Twist), the newest accepted message; zero before
the first and once none was accepted for ``cmd_vel_timeout_s`` of sim time (counted from the
tick at which it arrived). NaN/inf or absurd commands (beyond :data:`ABSURD_COMMAND_RATIO`
times the robot's limit) are refused and counted
(:class:`~closedloop_walking.nodes.command_filter.CommandFilter` without its ramp: the
in-process loop gives the planner the command as it is; the planner clamps it). The planner
reads the command at its updates, every Δt = ``mpc.dt_s`` from the first tick. With
``scripted_command`` the node follows ``script_vx_mps``, ``script_vy_mps``,
``script_wz_radps`` until ``script_stop_s`` instead, as the in-process loop follows its
scenario (no ``/cmd_vel`` subscription; the same run whatever the load). The command followed
goes out on ``/footsteps/command`` (geometry_msgs/TwistStamped) when it changes.

**Bad input.** A sensor message that cannot be read (malformed, joints of the model missing)
makes its tick *bad*: the last command is sent again stamped t_k (the half-sitting posture
before the first good tick), counted, logged once per kind. Non-finite readings reach the
controller, which refuses them and holds its last command (``controller_errors``); a
non-finite command is never sent.

Topics::

    /joint_states, /left_foot/wrench, /right_foot/wrench, /imu   in   stamp t_k
    /cmd_vel               geometry_msgs/Twist                  in   CMD_VEL_QOS
    /joint_commands        sensor_msgs/JointState               out  every tick, stamp t_k
    /footsteps/optimized   trajectory_msgs/JointTrajectory      out  every IS-MPC update
    /diagnostics           diagnostic_msgs/DiagnosticArray      out  every diagnostics_period_s
                                                                     (steady clock)

``/diagnostics``: the counters (``ticks``, ``sensor_gaps``, ``bad_ticks``, one
``bad_<stream>`` per kind, ``controller_errors``, ``cmd_vel``, ``cmd_vel_refused``,
``relaxed_updates``: IS-MPC updates solved with (36) relaxed), the first
and last tick, whether the command is stale, the pendulum layer's mode, the last problem,
and the wall-time medians over the last :data:`WALL_SAMPLES` ticks of a tick
(``tick_ms_median``: sensors complete → command sent) and of the wait for the next one
(``wait_ms_median``: command sent → next sensors complete, i.e. DDS both ways and the
bridge's step). WARN while the latest tick was bad or refused by the controller.

Parameters: the robot's file (``--ros-args --params-file config/robots/jvrc1.yaml``) and the
node's own (:data:`NODE_PARAMETERS`), read-only; a bad value ends the process with one line
naming the key and exit code 1; Ctrl-C or SIGTERM: exit code 0.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped, WrenchStamped
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_io import JointReadings, SensorReadings
from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.core.sensor_map import SensorMap
from closedloop_walking.core.walking_controller import (
    ControllerOptions,
    ControllerOutput,
    WalkingController,
)
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.command_filter import (
    SCRIPT_PARAMETERS,
    CommandFilter,
    CommandLimits,
    FollowedCommand,
    ScriptedCommand,
    script_from_parameters,
)
from closedloop_walking.nodes.node_base import (
    BASE_PARAMETERS,
    POSITIVE_S,
    ControllerNode,
    Param,
    checked_values,
    run,
)
from closedloop_walking.nodes.tick_assembly import BAD, TickAssembler

NODE_NAME = "walking_controller_node"
WARNING_THROTTLE_S = 1.0
ABSURD_COMMAND_RATIO = 10.0
"""A /cmd_vel component beyond this multiple of the robot's limit is refused."""
NODE_PARAMETERS: dict[str, Param] = {
    "scheme": Param("closed-loop", "pendulum-layer scheme of Sec. VI-B", choices=SCHEMES),
    "adapt": Param(True, "step position/timing adaptation (Sec. IV)"),
    "recovery": Param(True, "standing step recovery (Sec. IV-E)"),
    "force_distribution": Param(True, "force distribution in double support (Sec. V-A)"),
    "step_in_place": Param(False, "a live zero command keeps stepping in place"),
    "robot_file": Param("", "model file replacing the packaged one ('' = packaged)"),
    "cmd_vel_timeout_s": Param(0.5, "sim time without an accepted /cmd_vel before zero [s]",
                               **POSITIVE_S),
    "sensor_timeout_s": Param(1.0, "wall time without a sensor tick before holding and "
                              "warning [s]", **POSITIVE_S),
    **{name: Param(default, text) for name, (default, text) in SCRIPT_PARAMETERS.items()},
    **BASE_PARAMETERS,
}  # fmt: skip
"""The node's own parameters; the rest is the robot file."""
COUNTERS = ("ticks", "sensor_gaps", "bad_ticks", "controller_errors", "cmd_vel", "cmd_vel_refused",
            "sensor_timeouts", "held_resends", "relaxed_updates")  # fmt: skip
WALL_SAMPLES = 2000
"""Ticks over which the wall-time medians of /diagnostics are taken."""
CONNECTED_LINE = "connected to the simulation"
"""Logged once ``/joint_states`` matched a publisher and ``/joint_commands`` a subscriber."""


@dataclass(frozen=True)
class ControllerNodeSettings:
    """The node's own parameters, validated (see :data:`NODE_PARAMETERS`)."""

    scheme: str
    options: ControllerOptions
    step_in_place: bool
    robot_file: str | None
    cmd_vel_timeout_s: float
    diagnostics_period_s: float
    sensor_timeout_s: float = 1.0
    script: ScriptedCommand | None = None
    """Follow this command instead of ``/cmd_vel`` (``scripted_command``)."""


def settings_from_parameters(values: dict[str, object]) -> ControllerNodeSettings:
    """:class:`ControllerNodeSettings` of the node's parameter values; ConfigError naming
    the key."""
    v = checked_values(NODE_PARAMETERS, values)
    options = ControllerOptions(
        adapt=v["adapt"], recovery=v["recovery"], force_distribution=v["force_distribution"]
    )
    return ControllerNodeSettings(
        scheme=v["scheme"],
        options=options,
        step_in_place=v["step_in_place"],
        robot_file=v["robot_file"] or None,
        cmd_vel_timeout_s=v["cmd_vel_timeout_s"],
        diagnostics_period_s=v["diagnostics_period_s"],
        sensor_timeout_s=v["sensor_timeout_s"],
        script=script_from_parameters(v, v["step_in_place"]),
    )


def _sole_wrench(msg: WrenchStamped) -> SoleWrench:
    """The ground reaction of a foot's ``/left_foot/wrench`` or ``/right_foot/wrench``."""
    wrench = m.wrench_from_msg(msg)
    return SoleWrench(wrench.force_n, wrench.torque_nm)


# --- the node ---------------------------------------------------------------------------------


class WalkingControllerNode(ControllerNode):
    """``walking_controller_node``: a :class:`WalkingController` behind the topics of the
    module docstring.

    ``source_name`` names the parameter file(s) in configuration errors; other keyword
    arguments go to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
    """

    NAME = NODE_NAME
    PARAMETERS = NODE_PARAMETERS
    PUBLISHES_PLAN = True
    TITLE = "walking controller"

    def __init__(self, source_name: str = "", **kwargs) -> None:
        super().__init__(source_name, **kwargs)
        with self.starting():
            self.settings = s = self._settings(self.values)
            self.controller = WalkingController(self.robot, s.scheme, s.options, s.robot_file)
        r = self.robot
        limits = CommandLimits((1.0, 1.0), 1.0, s.cmd_vel_timeout_s, ABSURD_COMMAND_RATIO)
        self.commands = CommandFilter(limits, r.steps, lambda c: (c, ()))
        self.assembler = TickAssembler()
        self.counters = dict.fromkeys(COUNTERS, 0)
        self.bad_kinds: dict[str, int] = {}
        self.started = False
        self.first_tick_ns: int | None = None
        self.last_tick_ns: int | None = None
        self._mapping: SensorMap | None = None
        self._held: tuple[tuple[str, ...], np.ndarray] | None = None  # names, full command
        self._posture = np.zeros(0)  # half-sitting, order of the joint states' names
        self.wall_ms = {key: deque(maxlen=WALL_SAMPLES) for key in ("tick", "wait")}
        """Wall time [ms] of the recent ticks (sensors complete → command sent) and waits
        (command sent → the next tick's sensors complete: DDS both ways and the bridge)."""
        self._sent_at: float | None = None
        self._create_endpoints()
        steady = self.steady_clock
        self._connection_timer = self.create_timer(0.05, self._check_connection, clock=steady)
        self._tick_wall_s = time.monotonic()
        self._sensors_stale = False
        self._last_resend_s = 0.0
        self.create_timer(0.1, self._watch_sensors, clock=steady)
        self.get_logger().info(
            f"walking controller for {r.name} ready ({s.scheme}, adapt={s.options.adapt}, "
            f"recovery={s.options.recovery}, force distribution={s.options.force_distribution}"
            f", δ = {self.controller.period_s:g} s, Δt = {r.mpc.dt_s:g} s): answering "
            f"{m.JOINT_STATES_TOPIC} on {m.JOINT_COMMANDS_TOPIC}"
        )

    def _create_endpoints(self) -> None:
        qos = m.OUTPUT_QOS
        self.command_pub = self.create_publisher(JointState, m.JOINT_COMMANDS_TOPIC, qos)
        if self.PUBLISHES_PLAN:  # (wbc_node: mpc_node publishes it; a second, transient-local
            # publisher that never publishes once made a recorder pick a QoS mpc_node's
            # volatile one does not match, and record nothing of the topic)
            self.plan_pub = self.create_publisher(
                JointTrajectory, m.OPTIMIZED_FOOTSTEPS_TOPIC, m.PLAN_QOS
            )
        sensor_qos = self._sensor_qos()
        self.joint_states_sub = self.create_subscription(
            JointState, m.JOINT_STATES_TOPIC, self._on_joint_states, sensor_qos
        )
        for foot, topic in zip(Foot, m.FOOT_WRENCH_TOPICS, strict=True):
            self.create_subscription(WrenchStamped, topic, self._wrench_receiver(foot), sensor_qos)
        self.create_subscription(Imu, m.IMU_TOPIC, self._on_imu, sensor_qos)
        if self.PUBLISHES_PLAN:  # the node follows the commands (wbc_node: the planner node)
            followed_pub = self.create_publisher(
                TwistStamped, m.FOLLOWED_COMMAND_TOPIC, m.OUTPUT_QOS
            )
            self.followed = FollowedCommand(
                lambda c, t_ns: followed_pub.publish(m.followed_command_to_msg(c, t_ns))
            )
        if self.settings.script is None and self.PUBLISHES_PLAN:
            self.create_subscription(Twist, m.CMD_VEL_TOPIC, self._on_cmd_vel, m.CMD_VEL_QOS)

    # ------------------------------------------------------------------ parameters
    def _settings(self, flat: dict[str, object]) -> ControllerNodeSettings:
        return settings_from_parameters(flat)

    def _sensor_qos(self):
        """The QoS of the sensor readers: every tick's messages (lockstep)."""
        return m.OUTPUT_QOS

    def _check_connection(self) -> None:
        """Log once that ``/joint_states`` has a publisher and ``/joint_commands`` a
        subscriber (bringup waits for this line)."""
        if (
            self.joint_states_sub.get_publisher_count() > 0
            and self.command_pub.get_subscription_count() > 0
            and self._pipeline_connected()
        ):
            topics = f"{m.JOINT_STATES_TOPIC}, {m.JOINT_COMMANDS_TOPIC}"
            self.get_logger().info(f"{CONNECTED_LINE} (matched {topics})")
            self._connection_timer.cancel()

    def _pipeline_connected(self) -> bool:
        return True  # the whole controller is in this node

    # ------------------------------------------------------------------ sensor callbacks
    def _read(self, stream, msg, read) -> None:
        """Store ``read(msg)`` under the message's stamp, or BAD (counted) if unreadable."""
        stamp_ns = m.time_from_msg(msg.header.stamp)
        try:
            value = read(msg)
        except (m.MessageError, InvalidInputError, ValueError) as error:
            self._bad(f"{stream}", str(error))
            value = BAD
        self.assembler.add(stream, stamp_ns, value)
        self._try_tick()

    def _wrench_receiver(self, foot: Foot):
        return lambda msg: self._read(foot, msg, _sole_wrench)

    def _on_imu(self, msg: Imu) -> None:
        self._read("imu", msg, lambda x: m.imu_from_msg(x)[1])

    def _on_joint_states(self, msg: JointState) -> None:
        self._read("joints", msg, self._joint_readings)

    def _joint_readings(self, msg: JointState) -> JointReadings:
        joints = m.joint_state_from_msg(msg)[1]
        names = joints.names
        if self._mapping is None or self._mapping.driver_joints != names:
            self._mapping = SensorMap(names, self.controller.joint_names)
            posture = self.robot.model.half_sitting_rad
            self._posture = np.array([posture.get(name, 0.0) for name in names])
            if self._held is not None:  # the command in force, in the new order
                held = dict(zip(*self._held, strict=True))
                command = [held.get(name, posture.get(name, 0.0)) for name in names]
                self._held = (names, np.array(command))
        return joints

    def _on_cmd_vel(self, msg: Twist) -> None:
        self.counters["cmd_vel"] += 1
        refused = self.commands.receive(m.velocity_command_from_twist(msg), self.last_tick_ns or 0)
        if refused is not None:
            kind, reason = refused
            self.counters["cmd_vel_refused"] += 1
            self._note(f"{m.CMD_VEL_TOPIC} refused ({kind}): {reason}; keeping the last one")

    # ------------------------------------------------------------------ ticks
    def _try_tick(self) -> None:
        ready = self.assembler.pop_ready()
        if ready is None:
            return
        start = time.perf_counter()
        if self._sent_at is not None:
            self.wall_ms["wait"].append(1e3 * (start - self._sent_at))
        stamp_ns, sample, skipped = ready
        self._tick_wall_s = time.monotonic()
        if self._sensors_stale:
            self._sensors_stale = False
            self.get_logger().info(f"sensor ticks again from t = {stamp_ns / 1e9:.3f} s")
        self.counters["sensor_gaps"] += skipped
        self.counters["ticks"] += 1
        self.last_tick_ns = stamp_ns
        self.saw(stamp_ns)
        if sample is None:
            self.counters["bad_ticks"] += 1
            self._send_held(stamp_ns)
        else:
            self._control(sample)
        self._sent_at = time.perf_counter()
        self.wall_ms["tick"].append(1e3 * (self._sent_at - start))

    def _awaiting_sensors(self) -> bool:
        """A command was sent and the next tick's sensors are due (not: the node itself is
        still working on a tick)."""
        return self.started

    def _watch_sensors(self) -> None:
        """Sensor messages that stop (the robot, the bridge or DDS gone): after
        ``sensor_timeout_s`` without a complete tick, hold the last command — re-sent every
        ``sensor_timeout_s``, stamped with the last tick, so that a driver that needs a stream
        keeps the posture — and say so (WARN on /diagnostics, one log line per outage)."""
        timeout = self.settings.sensor_timeout_s
        now = time.monotonic()
        if not self._awaiting_sensors() or now - self._tick_wall_s < timeout:
            return
        if not self._sensors_stale:
            self._sensors_stale = True
            self.counters["sensor_timeouts"] += 1
            last = (self.last_tick_ns or 0) / 1e9
            self.last_problem = (
                f"no sensor tick for {timeout:g} s since t = {last:.3f} s: holding the last command"
            )
            self._problem_now = True
            self.get_logger().warning(self.last_problem)
            self.publish_diagnostics()
        if now - self._last_resend_s >= timeout and self.last_tick_ns is not None:
            self._last_resend_s = now
            self.counters["held_resends"] += 1
            self._send_held(self.last_tick_ns)

    def _velocity_command(self, t_ns: int) -> VelocityCommand:
        """The command the planner follows at tick ``t_ns`` (told on ``/footsteps/command``)."""
        if self.settings.script is not None:
            command = self.settings.script.at(t_ns)
        elif self.commands.is_stale(t_ns):
            command = VelocityCommand()
        else:
            c = self.commands.accepted
            command = VelocityCommand(c.vx_mps, c.vy_mps, c.wz_radps, self.settings.step_in_place)
        self.followed.follow(command, t_ns)
        return command

    def _control(self, sample: SensorReadings) -> None:
        in_force = self._held[1] if self._held is not None else self._posture
        try:
            sensors = self._mapping.sensors(sample)
            if not self.started:
                self._start(sensors, sample)
            out = self._step(sensors, sample, in_force)
        except InvalidInputError as error:
            self.counters["bad_ticks"] += 1
            self._bad("sensors", str(error))
            self._send_held(sample.stamp_ns)
            return
        if out is not None:  # None: the command comes later (wbc_node waits for the pipeline)
            self._finish(sample, in_force, out)

    def _step(self, sensors, sample: SensorReadings, in_force) -> ControllerOutput | None:
        """The controller's output for this tick (the whole controller, in this process);
        ``in_force``: the command in force [rad], in the order of the joint readings."""
        return self.controller.step(sensors, self._velocity_command(sample.stamp_ns))

    def _finish(self, sample: SensorReadings, in_force, out: ControllerOutput) -> None:
        """Send the joint command of ``out`` for the tick of ``sample`` (held if non-finite);
        the joints the model lacks stay at ``in_force``."""
        self._report(out)
        command = self._mapping.command(in_force, out.joint_positions_rad)
        if not np.all(np.isfinite(command)):
            self._note(f"t = {out.t_s:.3f} s: non-finite joint command not sent; holding")
            self._send_held(sample.stamp_ns)
            return
        self._held = (sample.joints.names, command)
        self._send_held(sample.stamp_ns)
        if self.PUBLISHES_PLAN and out.layer is not None and out.layer.updated:
            self.plan_pub.publish(m.plan_to_msg(out.layer.plan, sample.stamp_ns))

    def _start(self, sensors, sample: SensorReadings) -> None:
        """Reset the controller standing at the first tick (module docstring: anchoring)."""
        soles = self.controller.estimator.standing_soles(sensors)
        self.controller.reset(sensors, soles)
        self.started = True
        self.first_tick_ns = sample.stamp_ns
        where = ", ".join(
            f"{foot.value} ({p.translation[0]:+.3f}, {p.translation[1]:+.3f}) m"
            for foot, p in soles.items()
        )
        self.get_logger().info(
            f"first tick t = {sample.stamp_ns / 1e9:.3f} s: standing on the soles at {where}"
        )

    def _report(self, out: ControllerOutput) -> None:
        solution = out.layer.solution if out.layer is not None else None
        self.counters["relaxed_updates"] += (
            solution is not None and solution.stability_slack is not None
        )
        if out.error is None:
            self._problem_now = False
            return
        self.counters["controller_errors"] += 1
        self._note(f"t = {out.t_s:.3f} s: {out.error}")

    def _send_held(self, stamp_ns: int) -> None:
        """The command in force (the half-sitting posture before any), stamped ``stamp_ns``."""
        if self._held is not None:
            names, command = self._held
        elif self._mapping is not None:
            names, command = self._mapping.driver_joints, self._posture
        else:
            return  # no joint names known yet: nothing to answer with
        self.command_pub.publish(m.joint_command_to_msg(names, command, stamp_ns))

    # ------------------------------------------------------------------ reports
    def _bad(self, kind: str, reason: str) -> None:
        first = kind not in self.bad_kinds
        self.bad_kinds[kind] = self.bad_kinds.get(kind, 0) + 1
        self.last_problem = f"bad {kind}: {reason}"
        self._problem_now = True
        if first:
            self.get_logger().warning(f"{self.last_problem}; holding the last command")

    def _note(self, text: str) -> None:
        self.problem(text)

    def diagnostic_values(self) -> dict[str, object]:
        """WARN while the latest tick was bad or the controller refused it; OK otherwise."""
        return {
            **{f"bad_{kind}": n for kind, n in self.bad_kinds.items()},
            "first_tick_s": "" if self.first_tick_ns is None else self.first_tick_ns / 1e9,
            "last_tick_s": "" if self.last_tick_ns is None else self.last_tick_ns / 1e9,
            "cmd_vel_stale": self.commands.is_stale(self.last_tick_ns or 0),
            "mode": self._mode(),
            **{
                f"{key}_ms_median": f"{np.median(ms):.3f}" if ms else ""
                for key, ms in self.wall_ms.items()
            },
        }

    def _mode(self) -> str:
        return self.controller.layer.mode.value if self.controller.layer else "waiting"

    def close(self) -> str:
        """One line summing up the run."""
        c = self.counters
        last = "-" if self.last_tick_ns is None else f"{self.last_tick_ns / 1e9:.3f}"
        return (
            f"{self.NAME} stopped at t = {last} s after {c['ticks']} ticks ({c['sensor_gaps']} "
            f"gaps, {c['bad_ticks']} bad, {c['controller_errors']} controller errors, "
            f"{c['cmd_vel']} /cmd_vel, {c['cmd_vel_refused']} refused)"
        )


def main(args: list[str] | None = None) -> int:
    """Entry point of ``walking_controller_node``: 0 after Ctrl-C or SIGTERM, 1 on bad
    parameters."""
    return WalkingControllerNode.main(args)


if __name__ == "__main__":
    run(WalkingControllerNode)
