"""The state estimator and the whole-body force control (Sec. VII) as a ROS 2 node, with the
pendulum layer in other nodes: the whole-body end of the lockstep pipeline.

The node of ``walking_controller_node`` (sensor ticks by stamp, first-tick anchoring, bad
input held, ``/joint_commands`` answering every tick; see that module) with the pendulum
layer taken out: :meth:`WalkingController.estimate` and :meth:`WalkingController.act` run
here, the stages between them in ``footstep_planner_node``, ``feasibility_node``,
``mpc_node`` and ``force_distribution_node`` (:mod:`~closedloop_walking.nodes.pipeline`).

**One tick t_k.** The estimate of the sensors; if t_k is an IS-MPC update (the first tick,
then every Δt, with the in-process rule of
:class:`~closedloop_walking.core.schemes.PendulumController`), the node publishes the
measured pendulum state ``/pendulum/state`` (CoM, CoM velocity, ZMP and the ZMP command in
force) stamped t_k and waits for the pipeline's outputs of t_k — ``/mpc/prediction`` (the
new command, or no points: hold), ``/footsteps/optimized`` (the plan being executed: swing
steps and contacts) and ``/force_distribution/references`` (per-foot wrench references in
double support) — before it runs the whole-body QP and answers the tick. Between updates
it holds them, as the in-process layer does. The bridge waits for the answer (lockstep), so
the walk is the in-process one whatever the latency. At the first tick it publishes the
stance it anchored on (``/footsteps/stance``, a standing plan, transient-local) for the
planner.

**A restart of this node** (killed mid-walk, respawned): ``mpc_node`` latches the plan
being executed (``/footsteps/optimized``, transient-local), so a node that starts mid-walk
receives it before its first tick (taken once the pipeline has been connected for
:data:`START_MARGIN_S`) and resumes on it: the estimator anchored on the plan's soles in
contact, a swinging foot on its step (:meth:`WalkingController.resume`), the ZMP command the
measured ZMP, and an IS-MPC update at once. Without a latched plan it starts standing. The
bridge sends the tick it waits on again once the new node subscribes
(:mod:`sim_bridge.sim_bridge_node`).

**A stage that stops answering** (killed, restarting): sim time stands still with the
bridge. Once a new reader of ``/pendulum/state`` appears (the restarted stage) and the graph
is whole again, and otherwise every ``pendulum_resend_s`` of wall time (a lost message; the
very first state after :data:`FIRST_RESEND_S`, ``resent_first_state``), the state is sent
again; the stages that answered it already send their answers again, so that
a restarted stage picks up the update it missed. A stage that is only slow (the first
update on a loaded machine once took over 2 s) gets no copy: a copy would repeat every
stage's answer in the bag. Waiting is logged (WARN on ``/diagnostics`` with the time waited).

**Schemes** (parameter ``scheme``, as ``mpc_node``'s and ``feasibility_node``'s): the ZMP
command of every δ is the scheme's (:mod:`~closedloop_walking.core.control_scheme`): the
closed loop holds the update's reference; the baselines' DCM stabilizer runs here, every δ,
on the last solved ``/mpc/prediction`` (its reference and modelled DCM). After a solved
update the CoM reference restarts from the state ``mpc_node`` gave its IS-MPC, which this
node rebuilds with the same scheme from the state it sent and the last solved prediction.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque

from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.config import ConfigError
from closedloop_walking.core.control_scheme import UpdateReference
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.ismpc import MpcState
from closedloop_walking.core.walking import Mode
from closedloop_walking.core.walking_controller import ControllerOutput, PendulumCommand
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.pipeline import Input, StampJoin
from closedloop_walking.nodes.process import node_main
from closedloop_walking.nodes.walking_controller_node import (
    NODE_PARAMETERS as CONTROLLER_PARAMETERS,
)
from closedloop_walking.nodes.walking_controller_node import (
    WALL_SAMPLES,
    ControllerNodeSettings,
    WalkingControllerNode,
)

NODE_NAME = "wbc_node"
# pendulum_resend_s: the re-send for a lost state (a restarted stage is served at once, see
# the module docstring): far above a healthy update (~25 ms; the first, with the stages'
# solvers warming up on a loaded machine, took 1-2 s and more, and a re-send then repeated
# the answers of tick 0 in the bag), well inside bringup's 30 s stall limit
NODE_PARAMETERS = {
    **CONTROLLER_PARAMETERS,
    "pendulum_resend_s": (10.0, "wall time before a state not answered is sent again [s]"),
}
FIRST_UPDATE_LINE = "the pendulum pipeline answered its first update"
"""Logged once (with the wall time it took: the stages' solvers warm up), then the walk runs."""
FIRST_RESEND_S = 3.0
"""Wall time before the first state, not answered, is sent again [s]: a state published as
soon as the graph looks whole can still be lost to discovery (the full suite saw the first
state unanswered for 10 s in one run of two, then answered 40 ms after its re-send); above a
healthy first update (30-50 ms here, 1-2 s on a loaded machine), below the bridge's 10 s
lockstep timeout."""
RESEND_POLL_S = 0.1
"""Period of the check for a restarted stage [s] (steady clock)."""
RESEND_MARGIN_S = 0.5
"""Wall time between a new reader of /pendulum/state and the first re-send (discovery of the
restarted stage's publishers by this node) [s]."""
RESTART_RESEND_S = 1.0
"""After a restart, the period of the re-sends until an answer comes [s]: the restarted
stage may still be matching its own inputs, and a copy of a stage's answer sent before it
matched is lost (volatile)."""
START_MARGIN_S = 0.5
"""Wall time the pipeline is connected before the first tick is taken [s]: the latched plan
in force, if any, arrives once its subscription matched (a restart resumes on it)."""
RESUMED_LINE = "resumed mid-walk"
"""Logged when the node starts on the plan in force instead of standing."""
PIPELINE_STAGES = ("footstep_planner_node", "feasibility_node", "mpc_node",
                   "force_distribution_node")  # fmt: skip
"""The nodes that subscribe /pendulum/state."""
PIPELINE_OUTPUTS = (m.PREDICTION_TOPIC, m.OPTIMIZED_FOOTSTEPS_TOPIC, m.FOOT_REFERENCES_TOPIC)


def resend_due(
    now_s: float,
    sent_s: float,
    new_reader_s: float | None,
    first: bool,
    connected: bool,
    resend_s: float,
) -> bool:
    """Whether the state waited for is due to be sent again [s of wall time, steady clock].

    ``first``: no update has been answered yet; then the state is sent again
    :data:`FIRST_RESEND_S` after it went out, once the graph is whole (``connected``): it may
    have been lost to discovery, or a stage died before its first answer. A reader of
    ``/pendulum/state`` that appears before the first answer is discovery, not a restart (the
    full suite saw one at t = 0, counted as a restart and sent again). After the first answer,
    a new reader (at ``new_reader_s``) is a restarted stage: the state goes out again
    :data:`RESEND_MARGIN_S` after it appeared, the graph whole, and every
    :data:`RESTART_RESEND_S` until an answer comes; otherwise after ``resend_s`` without an
    answer (a lost message)."""
    if first:
        return connected and now_s - sent_s >= FIRST_RESEND_S
    if new_reader_s is not None:
        return (
            connected
            and now_s - new_reader_s >= RESEND_MARGIN_S
            and now_s - sent_s >= RESTART_RESEND_S
        )
    return now_s - sent_s >= resend_s


class WbcNode(WalkingControllerNode):
    """``wbc_node``: estimator and whole-body QP; the pendulum layer over DDS."""

    NAME = NODE_NAME
    PARAMETERS = NODE_PARAMETERS
    PUBLISHES_PLAN = False
    TITLE = "state estimation and whole-body control"

    def __init__(self, source_name: str = "", **kwargs) -> None:
        super().__init__(source_name, **kwargs)
        qos = m.PIPELINE_QOS
        self.state_pub = self.create_publisher(JointState, m.PENDULUM_STATE_TOPIC, qos)
        self.stance_pub = self.create_publisher(JointTrajectory, m.STANCE_TOPIC, m.PLAN_QOS)
        self.outputs = StampJoin([Input(topic) for topic in PIPELINE_OUTPUTS])
        decoders = (
            m.prediction_from_msg,
            m.plan_from_msg,
            lambda msg: m.foot_references_from_msg(msg)[1],
        )
        # the plan being executed is latched (mpc_node, transient-local): a wbc_node that
        # starts mid-walk receives it and resumes on it
        qos_of = {m.OPTIMIZED_FOOTSTEPS_TOPIC: m.PLAN_QOS}
        self.output_subs = [
            self.create_subscription(
                JointTrajectory, topic, self._output(topic, decode), qos_of.get(topic, qos)
            )
            for topic, decode in zip(PIPELINE_OUTPUTS, decoders, strict=True)
        ]
        self.plan_in_force: tuple[int, FootstepPlan] | None = None  # before the first tick
        self._connected_s: float | None = None  # since when the pipeline is connected
        self.next_update_s = -math.inf
        self.command_xy_m = None
        self.plan: FootstepPlan | None = None
        self.feet = None
        # (sample, in_force, sensors, estimate, state message, since, timings, measured, given)
        self.waiting = None
        self.counters |= {"updates": 0, "held_updates": 0, "resent_states": 0,
                          "resent_first_state": 0, "resumed": 0}  # fmt: skip
        self.wall_ms["pipeline"] = deque(maxlen=WALL_SAMPLES)  # state sent -> answers in [ms]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._readers_seen = 0  # of /pendulum/state, at the last check
        self._new_reader_s: float | None = None  # when a reader appeared while waiting
        self._sent_s = 0.0  # when the state waited for was (last) sent
        self.create_timer(RESEND_POLL_S, self._resend, clock=steady)

    def _settings(self, flat: dict[str, object]) -> ControllerNodeSettings:
        settings = super()._settings(flat)
        if settings.script is not None:
            raise ConfigError("scripted_command", "footstep_planner_node follows the commands")
        resend = flat["pendulum_resend_s"]
        if not isinstance(resend, (int, float)) or isinstance(resend, bool) or resend <= 0:
            raise ConfigError("pendulum_resend_s", f"must be a number > 0, got {resend!r}")
        self.values_resend_s = float(resend)
        return settings

    # ------------------------------------------------------------------ the tick
    def _try_tick(self) -> None:
        """Ticks, once the node may start: the first waits until the pipeline has been
        connected for :data:`START_MARGIN_S` (so that a plan in force, latched, is in)."""
        if self.started or self._may_start():
            super()._try_tick()

    def _may_start(self) -> bool:
        if not self._pipeline_connected():
            self._connected_s = None
            return False
        now = time.monotonic()
        if self._connected_s is None:
            self._connected_s = now
        return now - self._connected_s >= START_MARGIN_S

    def _start(self, sensors, sample) -> None:
        """Standing at a first start; on the plan in force if one is latched (this node
        restarted mid-walk: :meth:`WalkingController.resume`)."""
        if self.plan_in_force is None:
            super()._start(sensors, sample)
            standing = self.controller.layer.plan  # standing on the anchored soles
            self.plan = standing
            self.stance_pub.publish(m.plan_to_msg(standing, sample.stamp_ns))
            return
        planned_ns, plan = self.plan_in_force
        self.controller.resume(sensors, plan)
        self.started, self.first_tick_ns, self.plan = True, sample.stamp_ns, plan
        self.counters["resumed"] = 1
        support = ", ".join(sorted(foot.value for foot in self.controller.wbc.support))
        self.get_logger().info(
            f"{RESUMED_LINE} at t = {sample.stamp_ns / 1e9:.3f} s on the plan of "
            f"t = {planned_ns / 1e9:.3f} s (support: {support})"
        )

    def _step(self, sensors, sample, in_force) -> ControllerOutput | None:
        timings: dict[str, float] = {}
        estimate = self.controller.estimate(sensors, timings)
        if isinstance(estimate, ControllerOutput):
            return estimate
        measured = self.controller.measurement(estimate)
        t = measured.t_s
        if self.command_xy_m is None:
            self.command_xy_m = measured.zmp_xy_m.copy()
        if t >= self.next_update_s - 1e-9:
            base = t if math.isinf(self.next_update_s) else self.next_update_s
            self.next_update_s = base + self.robot.mpc.dt_s
            state = MpcState(
                t, measured.com_xy_m, measured.com_velocity_xy_mps, measured.zmp_xy_m,
                self.command_xy_m, measured.contacts,
            )  # fmt: skip
            message = m.mpc_state_to_msg(state)
            given = self._scheme.mpc_state_of(state)  # what mpc_node gives its IS-MPC
            self.waiting = (sample, in_force, sensors, estimate, message, time.monotonic(), timings,
                            measured, given)  # fmt: skip
            self._sent_s = time.monotonic()
            self.state_pub.publish(message)
            self._try_outputs()
            return None
        self._stabilize(measured)
        pendulum = PendulumCommand(
            t, self.plan, self.command_xy_m, None, self.feet, self._plan_mode(t)
        )
        return self.controller.act(sensors, estimate, pendulum, timings)

    @property
    def _scheme(self):
        """The pendulum layer's controller of the scheme (its stabilizer, the update it
        tracks and its model's state), kept here as the stages' outputs arrive."""
        return self.controller.layer.controller

    def _stabilize(self, measured) -> None:
        """The scheme's ZMP command for this δ (the baselines' DCM stabilizer, every δ)."""
        pendulum = self._scheme
        if pendulum.update is not None:
            self.command_xy_m = pendulum.scheme.command(
                measured, pendulum.update, self.plan, self.command_xy_m
            )

    def _output(self, topic: str, decode):
        def receive(msg) -> None:
            stamp_ns = m.time_from_msg(msg.header.stamp)
            try:
                value = decode(msg)
            except m.MessageError as error:
                self._bad(topic, str(error))
                value = None
            if topic == m.OPTIMIZED_FOOTSTEPS_TOPIC and value is not None and not self.started:
                self.plan_in_force = (stamp_ns, value)
            self.outputs.add(topic, stamp_ns, value)
            self._try_outputs()

        return receive

    def _try_outputs(self) -> None:
        """Finish the waiting tick once the pipeline's outputs of its stamp are in."""
        if self.waiting is None:
            return
        sample, in_force, sensors, estimate, _, since, timings, measured, given = self.waiting
        found = self.outputs.ready(sample.stamp_ns)
        if found is None:
            return
        self.waiting, self._new_reader_s = None, None
        self.wall_ms["pipeline"].append(1e3 * (time.monotonic() - since))
        prediction = found[m.PREDICTION_TOPIC]
        plan = found[m.OPTIMIZED_FOOTSTEPS_TOPIC]
        solved = prediction is not None and not prediction.failed
        self.counters["updates"] += 1
        if self.counters["updates"] == 1:
            self.get_logger().info(
                f"{FIRST_UPDATE_LINE} in {self.wall_ms['pipeline'][-1]:.0f} ms (wall)"
            )
        if solved and prediction.references_xy_m is not None:
            self._accept(prediction)
        else:
            self.counters["held_updates"] += 1
            solved = False
        if plan is not None:
            self.plan = plan
        self.feet = found[m.FOOT_REFERENCES_TOPIC]
        self._stabilize(measured)
        t = estimate.t_s
        pendulum = PendulumCommand(
            t, self.plan, self.command_xy_m, given if solved else None, self.feet,
            self._plan_mode(t),
        )  # fmt: skip
        try:
            out = self.controller.act(sensors, estimate, pendulum, timings)
        except InvalidInputError as error:
            self._bad("pipeline", str(error))
            self._send_held(sample.stamp_ns)
            return
        self._finish(sample, in_force, out)
        self._sent_at = time.perf_counter()
        self._tick_wall_s = time.monotonic()  # the sensors' timeout runs from the answer

    def _accept(self, prediction: m.MpcPrediction) -> None:
        """A solved update: what the scheme's stabilizer tracks, its model's state at the
        next update, and the command (the closed loop's: the update's reference)."""
        pendulum = self._scheme
        reference = prediction.references_xy_m[0].copy()
        pendulum.update = UpdateReference(
            m.seconds_from_nanoseconds(prediction.stamp_ns), reference, prediction.dcm_xy_m[0]
        )
        pendulum.model_state = m.modelled_next_state(prediction, pendulum.mpc)
        self.command_xy_m = pendulum.scheme.command_after_update(reference, self.command_xy_m)

    def _resend(self) -> None:
        """Send the state waited for again when :func:`resend_due` says so (a lost message,
        a state lost to discovery, a restarted stage); before the first tick, take it
        if it came while the node could not start yet."""
        if not self.started:
            self._try_tick()
        now = time.monotonic()
        readers = self._stage_readers()
        if readers > self._readers_seen and self.waiting is not None and self.counters["updates"]:
            self._new_reader_s = now  # discovery before the first answer is not a restart
        self._readers_seen = readers
        if self.waiting is None:
            return
        sample, _, _, _, message, since, *_ = self.waiting
        restarted = self._new_reader_s is not None
        first = self.counters["updates"] == 0
        if not resend_due(now, self._sent_s, self._new_reader_s, first,
                          self._pipeline_connected(), self.values_resend_s):  # fmt: skip
            return
        self.counters["resent_first_state" if first else "resent_states"] += 1
        why = "a restarted stage is back" if restarted else f"no answer for {now - since:.1f} s"
        if first:
            why += " to the first state (lost to discovery?)"
        self._note(
            f"t = {sample.stamp_ns / 1e9:.3f} s: {why}; sending the state again (sim time waits)"
        )
        self._sent_s = now
        self.state_pub.publish(message)

    def _stage_readers(self) -> int:
        """Subscriptions to ``/pendulum/state`` of the pipeline's stages (a recorder or a
        ``ros2 topic echo`` discovered late is not a restarted stage)."""
        infos = self.get_subscriptions_info_by_topic(m.PENDULUM_STATE_TOPIC)
        return sum(info.node_name in PIPELINE_STAGES for info in infos)

    def _pipeline_connected(self) -> bool:
        """The state reaches the four stages and their outputs reach this node (else the
        first state could be lost to discovery and wait for a re-send)."""
        stages = len(PIPELINE_STAGES)
        return getattr(self, "output_subs", None) is not None and (
            self.state_pub.get_subscription_count() >= stages
            and all(sub.get_publisher_count() >= 1 for sub in self.output_subs)
        )

    def _awaiting_sensors(self) -> bool:
        return self.started and self.waiting is None  # waiting for the pipeline is not a stall

    def _plan_mode(self, t_s: float) -> Mode:
        plan = self.plan
        if plan is None or not plan.steps or t_s >= plan.end_s:
            return Mode.STANDING
        if plan.starts_from_stance and t_s < plan.start_s:
            return Mode.STANDING
        return Mode.WALKING

    def _mode(self) -> str:
        t = (self.last_tick_ns or 0) / 1e9
        return self._plan_mode(t).value if self.started else "waiting"


def main(args: list[str] | None = None) -> int:
    """Entry point of ``wbc_node``: 0 after Ctrl-C or SIGTERM, 1 on bad parameters."""
    fatal = (ConfigError, ParameterException, InvalidInputError)
    return node_main(
        NODE_NAME, lambda source: WbcNode(source_name=source), fatal, args,
        on_exit=WbcNode.close,
    )  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
