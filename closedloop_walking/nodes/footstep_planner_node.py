"""The velocity-command footstep planner (Sec. III-B) as a ROS 2 node: /cmd_vel → /footsteps.

A thin shell over :class:`~closedloop_walking.core.footstep_planner.FootstepPlanner` and the
command shaping of :mod:`closedloop_walking.nodes.command_filter`. Every Δt (``mpc.dt_s``) of
the node's clock (sim time: ``use_sim_time`` defaults to true) it updates the reference plan
P̂_f, T̂_s at the grid time t_k = k Δt from the plan being executed and the filtered command,
and publishes it on ``/footsteps`` stamped t_k, as the pendulum layer
(:class:`~closedloop_walking.core.walking.WalkingLayer`) does in process.

**A stage of the pipeline** (``pipeline: true``, as ``bringup`` runs it, on the node's
``schedule``, :mod:`~closedloop_walking.nodes.pipeline`): on each ``/pendulum/state`` t_k,
once ``/footsteps/stance`` said where the robot stands, the reference stage of the
in-process layer (:class:`~closedloop_walking.core.walking.ReferenceStage`: standing
recovery, then the planner, on the plan executed, ``/footsteps/optimized`` of an earlier
update) gives ``/footsteps`` and ``/footsteps/gait`` (its recovery and stopping intent)
stamped t_k, with the newest accepted command as it is (no ramp: the planner clamps it).

**Standalone** (``pipeline: false``): the executed plan is the newest
``/footsteps/optimized`` (mpc_node's plan with its optimized step positions) stamped within
``optimized_plan_timeout_s`` before t_k, else the node's own last output (no MPC, or an MPC
that stopped answering). The walk starts standing on the
stance ``initial_x_m``, ``initial_y_m`` (midpoint of the soles in world [m]),
``initial_yaw_rad``, soles ``initial_separation_m`` apart (0: ``steps.lateral_offset_m``;
give the robot's real stance, e.g. 0.192 m for JVRC-1 in half-sitting, so that the first
double support slides onto the sole where it is).

Commands. ``/cmd_vel`` (geometry_msgs/Twist: linear.x, linear.y [m/s], angular.z [rad/s] in
the robot's heading frame) from any publisher (best-effort subscription). The callback only
checks and stores the message (O(1)); the plan runs on the timer alone, so a flood of
commands cannot change the plan rate. NaN/inf or absurd commands (beyond
``absurd_command_ratio`` times the robot's limit) are refused with one throttled warning and
counted; the last accepted command stays. Without an accepted command for
``command_timeout_s`` of sim time the command ramps to zero and the robot stops standing.
Accelerations are limited to ``max_linear_accel_mps2``, ``max_angular_accel_radps2``
(0: the robot's velocity limit per second, per axis); the planner clamps to the robot's
range and every clamp is counted and logged (throttled). With ``scripted_command`` the node
follows ``script_vx_mps``, ``script_vy_mps``, ``script_wz_radps`` until ``script_stop_s``
instead (no ``/cmd_vel`` subscription): bringup's scenarios, the same run whatever the
machine's load. The command followed goes out on ``/footsteps/command`` when it changes.

``/diagnostics`` (steady-clock period ``diagnostics_period_s``, and after an update in which a
command was refused): counters (``updates``, ``plans_published``, ``commands``, ``rejected``
and one per kind, ``clamped_updates``, ``stale_stops``, ``missed_ticks``,
``optimized_plans_used``, ``planner_errors``), the last command received and the command
used, ``stale``, ``executed_plan`` (optimized / own). WARN while the newest command was
refused, the newest update clamped, or the command is stale after having been received.

Parameters: the robot's file (``--ros-args --params-file config/robots/jvrc1.yaml``) and the
node's own (:data:`NODE_PARAMETERS`), all read-only; a bad value ends the process with one
line naming the key and exit code 1. Ctrl-C or SIGTERM: exit code 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from geometry_msgs.msg import Twist, TwistStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.config import RobotConfig
from closedloop_walking.core.control_scheme import make_scheme
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footstep_planner import (
    DEFAULT_START_DELAY_S,
    FootstepPlanner,
    PlannerOutput,
    VelocityCommand,
    pose_from_frame,
)
from closedloop_walking.core.footsteps import Foot, FootstepPlan, SolePose, Stance
from closedloop_walking.core.schemes import PendulumMeasurement
from closedloop_walking.core.walking import Mode, ReferenceStage
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.command_filter import (
    REJECTION_KINDS,
    SCRIPT_PARAMETERS,
    CommandFilter,
    CommandLimits,
    FilteredCommand,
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
from closedloop_walking.nodes.pipeline import (
    SCHEDULE_PARAMETER,
    SCHEME_PARAMETER,
    Input,
    StampJoin,
    publish,
    receiver,
    run_pending,
)
from closedloop_walking.nodes.scheduling import make_schedule

NODE_NAME = "footstep_planner_node"
WARNING_THROTTLE_S = 1.0
CLAMP_LOG_THROTTLE_S = 5.0
RAMP_TIME_S = 1.0
"""Default acceleration limits: each axis's velocity limit reached in this time [s]."""

NODE_PARAMETERS: dict[str, Param] = {
    "command_timeout_s": Param(0.5, "sim time without a valid /cmd_vel before stopping [s]",
                               **POSITIVE_S),
    "max_linear_accel_mps2": Param(
        0.0, "largest change of v_x, v_y per second [m/s^2]; 0: limit/s", low=0.0
    ),
    "max_angular_accel_radps2": Param(
        0.0, "largest change of w_z per second [rad/s^2]; 0: limit/s", low=0.0
    ),
    "absurd_command_ratio": Param(
        10.0, "commands beyond this multiple of the limits are refused", low=1.0
    ),
    "deadband_mps": Param(0.002, "ramped v_x, v_y below this are sent as 0 [m/s]", low=0.0),
    "deadband_radps": Param(0.005, "ramped w_z below this is sent as 0 [rad/s]", low=0.0),
    "step_in_place": Param(False, "a zero command keeps stepping in place (a stale one stops)"),
    "start_delay_s": Param(DEFAULT_START_DELAY_S, "standing time before the first step [s]",
                           low=0.0),
    "initial_x_m": Param(0.0, "initial stance: x of the soles' midpoint in world [m]"),
    "initial_y_m": Param(0.0, "initial stance: y of the soles' midpoint in world [m]"),
    "initial_yaw_rad": Param(0.0, "initial stance: heading in world [rad]"),
    "initial_separation_m": Param(
        0.0, "initial stance: sole centres apart [m]; 0: steps.lateral_offset_m", low=0.0
    ),
    "optimized_plan_timeout_s": Param(0.25, "older /footsteps/optimized plans are not used [s]",
                                      **POSITIVE_S),
    "pipeline": Param(False, "a stage of the pipeline: plan on each /pendulum/state"),
    "schedule": SCHEDULE_PARAMETER,
    "recovery": Param(True, "pipeline: standing step recovery (Sec. IV-E)"),
    "scheme": SCHEME_PARAMETER,
    **{name: Param(default, text) for name, (default, text) in SCRIPT_PARAMETERS.items()},
    **BASE_PARAMETERS,
}  # fmt: skip
"""The node's own parameters; the rest is the robot file."""
COUNTERS = (
    "updates",
    "plans_published",
    "commands",
    "rejected",
    *REJECTION_KINDS,
    "clamped_updates",
    "stale_stops",
    "missed_ticks",
    "optimized_plans_used",
    "planner_errors",
    "recoveries",
)


@dataclass(frozen=True)
class PlannerNodeSettings:
    """The node's own parameters, validated (see :data:`NODE_PARAMETERS`)."""

    limits: CommandLimits
    start_delay_s: float
    initial_stance: Stance
    optimized_plan_timeout_s: float
    diagnostics_period_s: float
    pipeline: bool = False
    schedule: str = "lockstep"
    recovery: bool = True
    script: ScriptedCommand | None = None
    """Follow this command instead of ``/cmd_vel`` (``scripted_command``)."""
    scheme: str = "closed-loop"
    """Pipeline: the scheme whose IS-MPC's ZMP model the recovery plans with."""


def settings_from_parameters(values: dict[str, object], robot: RobotConfig) -> PlannerNodeSettings:
    """:class:`PlannerNodeSettings` of the node's parameter values; ConfigError naming the key."""
    v = checked_values(NODE_PARAMETERS, values)
    s = robot.steps
    linear, angular = v["max_linear_accel_mps2"], v["max_angular_accel_radps2"]
    limits = CommandLimits(
        accel_mps2=(linear, linear)
        if linear
        else (s.max_vx_mps / RAMP_TIME_S, s.max_vy_mps / RAMP_TIME_S),
        accel_radps2=angular or s.max_wz_radps / RAMP_TIME_S,
        timeout_s=v["command_timeout_s"],
        absurd_ratio=v["absurd_command_ratio"],
        deadband_mps=v["deadband_mps"],
        deadband_radps=v["deadband_radps"],
        step_in_place=v["step_in_place"],
    )
    return PlannerNodeSettings(
        limits=limits,
        start_delay_s=v["start_delay_s"],
        initial_stance=initial_stance(
            SolePose(v["initial_x_m"], v["initial_y_m"], v["initial_yaw_rad"]),
            v["initial_separation_m"] or s.lateral_offset_m,
        ),
        optimized_plan_timeout_s=v["optimized_plan_timeout_s"],
        diagnostics_period_s=v["diagnostics_period_s"],
        pipeline=v["pipeline"],
        schedule=v["schedule"],
        recovery=v["recovery"],
        script=script_from_parameters(v, v["step_in_place"]),
        scheme=v["scheme"],
    )


def initial_stance(midpoint: SolePose, lateral_offset_m: float) -> Stance:
    """Both soles ``lateral_offset_m / 2`` left and right of ``midpoint``, with its yaw."""
    half = 0.5 * lateral_offset_m
    return Stance(
        left=pose_from_frame(midpoint, 0.0, half, 0.0),
        right=pose_from_frame(midpoint, 0.0, -half, 0.0),
    )


def _command_values(prefix: str, command: VelocityCommand | None) -> list[tuple[str, str]]:
    if command is None:
        return [(f"{prefix}", "none")]
    return [
        (f"{prefix}_vx_mps", repr(command.vx_mps)),
        (f"{prefix}_vy_mps", repr(command.vy_mps)),
        (f"{prefix}_wz_radps", repr(command.wz_radps)),
    ]


def _script_text(script: ScriptedCommand) -> str:
    c = script.command
    until = "" if script.stop_ns is None else f" until t = {script.stop_ns / 1e9:g} s, then zero"
    return f"(v_x {c.vx_mps:g} m/s, v_y {c.vy_mps:g} m/s, w_z {c.wz_radps:g} rad/s{until})"


class FootstepPlannerNode(ControllerNode):
    """``footstep_planner_node``: the reference footsteps for the velocity command.

    ``source_name``: where the parameters come from, for the errors; ``kwargs``: for rclpy.
    """

    NAME = NODE_NAME
    TITLE = "velocity-command footstep planner"
    PARAMETERS = NODE_PARAMETERS

    def __init__(self, source_name: str = "", **kwargs) -> None:
        super().__init__(source_name, **kwargs)
        with self.starting():
            self.settings = settings_from_parameters(self.values, self.robot)
        r, s = self.robot, self.settings
        self.dt_ns = m.nanoseconds_from_seconds(r.mpc.dt_s)
        self.planner = FootstepPlanner(r.steps, r.mpc.preview_horizon_s, s.start_delay_s)
        self.filter = CommandFilter(s.limits, r.steps, self.planner.limit)
        self.plan = FootstepPlan.standing(s.initial_stance)
        self.optimized: tuple[int, FootstepPlan] | None = None
        self.last_tick_ns: int | None = None
        self.last_received: VelocityCommand | None = None
        self.last_used: FilteredCommand | None = None
        self.executed_source = "own"
        self.counters = dict.fromkeys(COUNTERS, 0)
        self._refused_now = False
        self._clamped_now = False
        self._was_stale = True
        self._reported_rejections = 0

        plan_qos = m.PIPELINE_QOS if s.pipeline else m.PLAN_QOS
        self.plan_pub = self.create_publisher(JointTrajectory, m.FOOTSTEPS_TOPIC, plan_qos)
        followed_pub = self.create_publisher(TwistStamped, m.FOLLOWED_COMMAND_TOPIC, m.OUTPUT_QOS)
        self.followed = FollowedCommand(
            lambda command, t_ns: followed_pub.publish(m.followed_command_to_msg(command, t_ns))
        )
        if s.script is None:
            self.create_subscription(Twist, m.CMD_VEL_TOPIC, self._on_cmd_vel, m.CMD_VEL_QOS)
        else:
            self.get_logger().info(f"following the scripted command {_script_text(s.script)}")
        if s.pipeline:
            self._create_pipeline()
            self.get_logger().info(
                f"footstep planner for {r.name} ready ({s.schedule}, recovery={s.recovery}): "
                f"a plan on {m.FOOTSTEPS_TOPIC} for each {m.PENDULUM_STATE_TOPIC}, from "
                f"{m.CMD_VEL_TOPIC} (timeout {s.limits.timeout_s:g} s)"
            )
            return
        self.create_subscription(
            JointTrajectory, m.OPTIMIZED_FOOTSTEPS_TOPIC, self._on_optimized, plan_qos
        )
        self.create_timer(r.mpc.dt_s, self._on_tick)  # the node's clock: sim time
        sim = "sim time" if self.get_parameter("use_sim_time").value else "system time"
        self.get_logger().info(
            f"footstep planner for {r.name} ready: a plan every {r.mpc.dt_s:g} s ({sim}) on "
            f"{m.FOOTSTEPS_TOPIC} from {m.CMD_VEL_TOPIC} (timeout {s.limits.timeout_s:g} s)"
        )

    # ------------------------------------------------------------------ pipeline
    def _create_pipeline(self) -> None:
        """A stage of the pipeline (module docstring): the reference stage of the in-process
        layer on each state, once the whole-body node has said where the robot stands."""
        self.stage: ReferenceStage | None = None
        self.mode = Mode.STANDING
        self.join = StampJoin(
            [Input(m.PENDULUM_STATE_TOPIC), Input(m.OPTIMIZED_FOOTSTEPS_TOPIC, previous=True)],
            make_schedule(self.settings.schedule),
        )
        qos = m.PIPELINE_QOS
        self.gait_pub = self.create_publisher(JointState, m.GAIT_TOPIC, qos)
        self.create_subscription(JointTrajectory, m.STANCE_TOPIC, self._on_stance, m.PLAN_QOS)
        self.create_subscription(
            JointState, m.PENDULUM_STATE_TOPIC, self._pipeline_input(m.PENDULUM_STATE_TOPIC,
                                                                     m.mpc_state_from_msg), qos,
        )  # fmt: skip
        self.create_subscription(
            JointTrajectory, m.OPTIMIZED_FOOTSTEPS_TOPIC,
            self._pipeline_input(m.OPTIMIZED_FOOTSTEPS_TOPIC, m.plan_from_msg), qos,
        )  # fmt: skip

    def _on_stance(self, msg: JointTrajectory) -> None:
        try:
            standing = m.plan_from_msg(msg)
        except m.MessageError as error:
            self._planner_error(f"on {m.STANCE_TOPIC}: {error}")
            return
        r, s = self.robot, self.settings
        model = make_scheme(s.scheme, r, r.force_control.wbc_period_s).zmp_model
        self.stage = ReferenceStage(
            r, standing, model.response_s, model, recovery=s.recovery, planner=True,
            start_delay_s=s.start_delay_s,
        )  # fmt: skip
        self.plan = standing
        self.get_logger().info(f"standing on the stance of {m.STANCE_TOPIC}; planning")
        self._run_pipeline()

    def _pipeline_input(self, topic: str, decode):
        return receiver(
            self.join, topic, decode, self._pipeline_answer, self._planner_error,
            trigger=topic == m.PENDULUM_STATE_TOPIC, ready=lambda: self.stage is not None,
        )  # fmt: skip

    def _run_pipeline(self) -> None:
        if self.stage is not None:
            run_pending(self.join, self._pipeline_answer, publish)

    def _pipeline_answer(self, stamp_ns: int, inputs: dict) -> list:
        """The reference of the update at ``stamp_ns``: recovery, then the planner, from
        the plan executed since an earlier update (module docstring)."""
        state, executed = inputs[m.PENDULUM_STATE_TOPIC], inputs[m.OPTIMIZED_FOOTSTEPS_TOPIC]
        if executed is not None:
            self.plan = executed
        self.last_tick_ns = stamp_ns
        self.saw(stamp_ns)
        command = self._pipeline_command(stamp_ns)
        self.followed.follow(command, stamp_ns)
        if state is not None:
            measured = PendulumMeasurement(
                state.t_s, state.com_xy_m, state.com_velocity_xy_mps, state.zmp_xy_m
            )
            try:
                triggered = self.stage.update(measured, self.plan, command)
            except InvalidInputError as error:
                self._planner_error(f"{error}; the reference holds")
            else:
                if triggered is not None:
                    self.counters["recoveries"] += 1
                    self.get_logger().info(
                        f"t = {state.t_s:.3f} s: standing recovery, "
                        f"{len(triggered.plan.steps)} steps"
                    )
                self.mode = self.stage.mode(self.plan, state.t_s, not command.is_zero)
        self.counters["updates"] += 1
        self.counters["plans_published"] += 1
        intent = self.stage.intent(not command.is_zero)
        return [
            (self.plan_pub, m.plan_to_msg(self.stage.reference, stamp_ns)),
            (self.gait_pub, m.gait_intent_to_msg(intent, stamp_ns)),
        ]

    def _pipeline_command(self, t_ns: int) -> VelocityCommand:
        """The newest accepted command (zero once stale), as the in-process loop gives it:
        no ramp; the planner clamps it to the robot's range. The scripted one if given."""
        if self.settings.script is not None:
            return self.settings.script.at(t_ns)
        stale = self.filter.is_stale(t_ns)
        if stale and not self._was_stale:
            self.counters["stale_stops"] += 1
            self.get_logger().warning(
                f"no valid {m.CMD_VEL_TOPIC} for {self.settings.limits.timeout_s:g} s at "
                f"t = {t_ns / 1e9:.3f} s: the robot stops standing"
            )
        self._was_stale = stale
        c = self.filter.accepted
        if stale or c is None:
            return VelocityCommand()
        return VelocityCommand(c.vx_mps, c.vy_mps, c.wz_radps, self.settings.limits.step_in_place)

    # ------------------------------------------------------------------ parameters
    def _read_parameters(self):
        """The base's, with ``use_sim_time`` true unless given (the standalone planner runs
        on the graph's clock)."""
        if "use_sim_time" not in self._parameter_overrides:
            self.set_parameters([Parameter("use_sim_time", value=True)])
        return super()._read_parameters()

    # ------------------------------------------------------------------ callbacks
    def _on_cmd_vel(self, msg: Twist) -> None:
        """Check and store the command (O(1)); the plan is the timer's."""
        self.counters["commands"] += 1
        command = m.velocity_command_from_twist(msg)
        self.last_received = command
        now_ns = (
            (self.last_tick_ns or 0) if self.settings.pipeline
            else self.get_clock().now().nanoseconds
        )  # fmt: skip
        refused = self.filter.receive(command, now_ns)
        self._refused_now = refused is not None
        if refused is None:
            return
        kind, reason = refused
        self.counters["rejected"] += 1
        self.counters[kind] += 1
        self.last_problem = f"{kind}: {reason}"
        self.get_logger().warning(
            f"refusing {m.CMD_VEL_TOPIC}: {reason}; keeping the last valid command",
            throttle_duration_sec=WARNING_THROTTLE_S,
        )

    def _on_optimized(self, msg: JointTrajectory) -> None:
        try:
            self.optimized = (m.time_from_msg(msg.header.stamp), m.plan_from_msg(msg))
        except m.MessageError as error:
            self.get_logger().warning(
                f"ignoring {m.OPTIMIZED_FOOTSTEPS_TOPIC}: {error}",
                throttle_duration_sec=WARNING_THROTTLE_S,
            )

    def _on_tick(self) -> None:
        """One planner update at the grid time t_k <= now, published stamped t_k."""
        t_ns = self.get_clock().now().nanoseconds // self.dt_ns * self.dt_ns
        last = self.last_tick_ns
        if last is not None and t_ns == last:
            return
        if last is not None and t_ns < last:
            self.get_logger().warning(
                f"time went back from {last / 1e9:.3f} s to {t_ns / 1e9:.3f} s: starting "
                "again, standing on the initial stance"
            )
            self.plan = FootstepPlan.standing(self.settings.initial_stance)
            self.filter = CommandFilter(self.settings.limits, self.robot.steps, self.planner.limit)
            self.optimized, last = None, None
        elif last is not None:
            self.counters["missed_ticks"] += (t_ns - last) // self.dt_ns - 1
        elapsed_s = self.robot.mpc.dt_s if last is None else (t_ns - last) / 1e9
        self.last_tick_ns = t_ns
        self.saw(t_ns)
        if self.settings.script is not None:  # through the ramp, as a message would go
            self.filter.receive(self.settings.script.at(t_ns), t_ns)
        filtered = self.filter.update(t_ns, elapsed_s)
        self.followed.follow(filtered.command, t_ns)
        output = self._update(t_ns, filtered.command)
        self.counters["updates"] += 1
        self._report(t_ns, filtered, output)
        self.plan = output.plan
        self.plan_pub.publish(m.plan_to_msg(output.plan, t_ns))
        self.counters["plans_published"] += 1
        if self.counters["rejected"] != self._reported_rejections:
            self._reported_rejections = self.counters["rejected"]
            self.publish_diagnostics()

    # ------------------------------------------------------------------ planning
    def _executed_plan(self, t_ns: int) -> FootstepPlan | None:
        """The newest optimized plan if it is recent (not after t_k), else None."""
        if self.optimized is None:
            return None
        stamp_ns, plan = self.optimized
        timeout_ns = m.nanoseconds_from_seconds(self.settings.optimized_plan_timeout_s)
        return plan if 0 <= t_ns - stamp_ns <= timeout_ns else None

    def _update(self, t_ns: int, command: VelocityCommand) -> PlannerOutput:
        """The planner from the executed plan; from its own last output if that fails."""
        t_s = m.seconds_from_nanoseconds(t_ns)
        optimized = self._executed_plan(t_ns)
        if optimized is not None:
            try:
                output = self.planner.update(t_s, optimized, command)
            except InvalidInputError as error:
                self._planner_error(f"on the optimized plan: {error}; using the node's own")
            else:
                self.executed_source = "optimized"
                self.counters["optimized_plans_used"] += 1
                return output
        self.executed_source = "own"
        try:
            return self.planner.update(t_s, self.plan, command)
        except InvalidInputError as error:  # a clock jump past the plan's end
            self._planner_error(f"{error}; standing on the last two contacts")
            self.plan = self._restart_plan()
            return self.planner.update(t_s, self.plan, VelocityCommand())

    def _restart_plan(self) -> FootstepPlan:
        """Standing on the plan's last contact of each foot."""
        soles = {Foot.LEFT: self.plan.stance.left, Foot.RIGHT: self.plan.stance.right}
        soles.update({step.foot: step.pose for step in self.plan.steps})
        return FootstepPlan.standing(Stance(left=soles[Foot.LEFT], right=soles[Foot.RIGHT]))

    def _planner_error(self, reason: str) -> None:
        self.counters["planner_errors"] += 1
        self.last_problem = f"planner: {reason}"
        self.get_logger().error(
            f"footstep planner update failed {reason}", throttle_duration_sec=WARNING_THROTTLE_S
        )

    def _report(self, t_ns: int, filtered: FilteredCommand, output: PlannerOutput) -> None:
        """Count and log (throttled) clamps and the start and end of a stale command."""
        self.last_used = filtered
        reasons = filtered.clamps + (output.reasons if output.clamped else ())
        self._clamped_now = bool(reasons)
        if reasons:
            self.counters["clamped_updates"] += 1
            self.last_problem = "clamped: " + "; ".join(reasons)
            self.get_logger().warning(
                f"{m.CMD_VEL_TOPIC} clamped to the robot's limits: {'; '.join(reasons)}",
                throttle_duration_sec=CLAMP_LOG_THROTTLE_S,
            )
        if filtered.stale and not self._was_stale:
            self.counters["stale_stops"] += 1
            self.last_problem = (
                f"no valid {m.CMD_VEL_TOPIC} for {self.settings.limits.timeout_s:g} s"
            )
            self.get_logger().warning(
                f"no valid {m.CMD_VEL_TOPIC} for {self.settings.limits.timeout_s:g} s at "
                f"t = {t_ns / 1e9:.3f} s: ramping to zero, the robot stops standing"
            )
        elif self._was_stale and not filtered.stale:
            self.get_logger().info(f"following {m.CMD_VEL_TOPIC} from t = {t_ns / 1e9:.3f} s")
        self._was_stale = filtered.stale

    # ------------------------------------------------------------------ diagnostics
    def close(self) -> str:
        """One line summing up the run."""
        c = self.counters
        when = "-" if self.last_tick_ns is None else f"{self.last_tick_ns / 1e9:.3f}"
        return (
            f"{NODE_NAME} stopped at t = {when} s after {c['plans_published']} plans "
            f"({c['commands']} /cmd_vel, {c['rejected']} refused, {c['recoveries']} recoveries)"
        )

    def publish_diagnostics(self) -> None:
        """WARN while the newest command was refused, the newest update clamped, or the
        command is stale after having been received."""
        stale_warning = self._was_stale and self.filter.accepted is not None
        self._problem_now = self._refused_now or self._clamped_now or stale_warning
        super().publish_diagnostics()

    def diagnostic_values(self) -> dict[str, object]:
        used = self.last_used
        return dict([
            ("stale", self._was_stale),
            ("executed_plan", self.executed_source),
            ("mode", self.mode.value if self.settings.pipeline else ""),
            ("standing", self.plan.is_standing_plan),
            *_command_values("received", self.last_received),
            *_command_values("used", used.command if used is not None else None),
        ])  # fmt: skip


def main(args: list[str] | None = None) -> int:
    """Entry point of ``footstep_planner_node``: 0 after Ctrl-C or SIGTERM, 1 on a bad
    parameter file or value."""
    return FootstepPlannerNode.main(args)


if __name__ == "__main__":
    run(FootstepPlannerNode)
