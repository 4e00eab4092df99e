"""The state estimator and the whole-body force control (Sec. VII) as a ROS 2 node, with the
pendulum layer in other nodes: the whole-body end of the pipeline.

The node of ``walking_controller_node`` (sensor ticks by stamp, first-tick anchoring, bad
input held, ``/joint_commands`` answering every tick; see that module) with the pendulum
layer taken out: :meth:`WalkingController.estimate` and :meth:`WalkingController.act` run
here, the stages between them in ``footstep_planner_node``, ``feasibility_node``,
``mpc_node`` and ``force_distribution_node`` (:mod:`~closedloop_walking.nodes.pipeline`).

**One tick t_k.** The estimate of the sensors; if an IS-MPC update is due
(:class:`~closedloop_walking.core.update_clock.UpdateClock`: the first tick, then every Δt),
the node publishes the measured pendulum state ``/pendulum/state`` (CoM, CoM velocity, ZMP
and the ZMP command in force) stamped t_k; the pipeline answers with ``/mpc/prediction``
(the new command, or no points: hold), ``/footsteps/optimized`` (the plan being executed:
swing steps and contacts) and ``/force_distribution/references`` (per-foot wrench
references in double support), and the reference stage's ``/footsteps/gait`` (for the gait
mode, :func:`~closedloop_walking.core.gait_mode.gait_mode`). Between updates the node holds
what it was given last (:class:`InForce`), as the in-process layer does. At the first tick
it publishes the stance it anchored on (``/footsteps/stance``, a standing plan,
transient-local) for the planner.

**A restart of this node** (killed mid-walk, respawned): ``mpc_node`` latches the plan
being executed (``/footsteps/optimized``, transient-local), so a node that starts mid-walk
receives it before its first tick (taken once the pipeline has been connected for
:data:`START_MARGIN_S`) and resumes on it: the estimator anchored on the plan's soles in
contact, a swinging foot on its step (:meth:`WalkingController.resume`), the ZMP command the
measured ZMP, and an IS-MPC update at once. Without a latched plan it starts standing. The
bridge sends the tick it waits on again once the new node subscribes
(:mod:`sim_bridge.sim_bridge_node`).

**Schedules** (parameter ``schedule``), two strategies:

* :class:`LockstepUpdates` (``lockstep``): the tick of an update waits for the answers of its
  stamp before the whole-body QP runs and the tick is answered. The bridge waits for the
  answer, so the walk is the in-process one whatever the latency. A stage that stops
  answering (killed, restarting): sim time stands still with the bridge. Once a new reader
  of ``/pendulum/state`` appears (the restarted stage) and the graph is whole again, and
  otherwise every ``pendulum_resend_s`` of wall time (a lost message; the very first state
  after :data:`FIRST_RESEND_S`, ``resent_first_state``), the state is sent again; the stages
  that answered it already send their answers again, so that a restarted stage picks up the
  update it missed. A stage that is only slow gets no copy (it would repeat every stage's
  answer in the bag). Waiting is logged (WARN on ``/diagnostics`` with the time waited).
* :class:`FreeRunningUpdates` (``free_running``, real time: the robot does not wait): every
  tick runs the QP at once on the answers in force; an update's answers are applied at the
  first tick at or after their stamp once all three are in, with the whole-body CoM
  reference restarted where the scheme says from the state measured at that tick (the answer
  is late by its latency; the paper's way to account for it is the delay δ_d of the stages'
  ZMP model (19), which ``bringup --realtime`` can lengthen by the expected latency). With
  ``state_prediction_s`` > 0 the state sent is instead the measured one predicted that far
  ahead by the model (20) under the commands already sent, stamped with that time, and its
  answers are applied when that time comes. Answers of an update still missing when the next
  state goes out are late (``late_answers``; the command in force holds); an update whose
  answers never came before a newer one's is missing (``missing_answers``). The first update
  waits for its answers as in lockstep (the start, while the bridge waits for tick 0's
  command: the stages' solvers warm up). ``/diagnostics`` reports the answers' latency (wall
  time from the state sent to its last answer, and the sim time until it was applied).

**Schemes** (parameter ``scheme``, as ``mpc_node``'s and ``feasibility_node``'s): the ZMP
command of every δ is the scheme's (:mod:`~closedloop_walking.core.control_scheme`): the
closed loop holds the update's reference; the baselines' DCM stabilizer runs here, every δ,
on the last solved ``/mpc/prediction`` (its reference and modelled DCM). After a solved
update the CoM reference restarts from the state the scheme gives its IS-MPC, which this
node rebuilds with its own scheme object from the measured state and the last solved
prediction.
"""

from __future__ import annotations

import json
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.config import ConfigError
from closedloop_walking.core.control_scheme import (
    PendulumMeasurement,
    UpdateReference,
    make_scheme,
)
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.estimation import Estimate, Sensors
from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.gait_mode import GaitIntent, Mode, gait_mode
from closedloop_walking.core.ismpc import MpcState
from closedloop_walking.core.robot_io import SensorReadings
from closedloop_walking.core.update_clock import UpdateClock
from closedloop_walking.core.walking_controller import (
    ControllerOutput,
    FootReferences,
    PendulumCommand,
)
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.node_base import POSITIVE_S, Param, run
from closedloop_walking.nodes.pipeline import SCHEDULE_PARAMETER, Input, StampJoin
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
    "schedule": SCHEDULE_PARAMETER,
    "pendulum_resend_s": Param(
        10.0, "lockstep: wall time before a state not answered is sent again [s]", **POSITIVE_S
    ),
    "state_prediction_s": Param(
        0.0, "free running: the state sent is predicted this far ahead (the answers' expected "
        "latency) and stamped then [s]; 0: as measured", low=0.0, high=1.0,
    ),
    "latency_file": Param("", "at exit, the answers' latencies as JSON here ('' = none)"),
}  # fmt: skip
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


SENSOR_QOS_FREE_RUNNING = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Free running: the sensor readers keep only the newest message of each topic, so that a
node that fell behind answers the newest tick next, not a queue of old ones (with 4 kept,
loaded, it answered ticks 40-200 ms old)."""
LATENCY_SAMPLES = 2000
"""Answers over which the latency statistics of /diagnostics are taken."""


@dataclass
class InForce:
    """What the node holds from the pipeline's last answers between updates: the plan being
    executed, the force distribution's references, the ZMP command x_z^* [m], what the
    stabilizer tracks (the last solved update) and that update's modelled (c, ċ, z) at the
    next update (rows (3, 2); the state the baselines give their IS-MPC)."""

    plan: FootstepPlan | None = None
    feet: FootReferences | None = None
    command_xy_m: np.ndarray | None = None
    update: UpdateReference | None = None
    model_state: np.ndarray | None = None


@dataclass(frozen=True)
class Tick:
    """One sensor tick, estimated: what the whole-body QP runs on."""

    sample: SensorReadings
    in_force: np.ndarray
    sensors: Sensors
    estimate: Estimate
    measured: PendulumMeasurement
    timings: dict


class LockstepUpdates:
    """The tick of an update waits for its answers (module docstring, schedules)."""

    name = "lockstep"

    def __init__(self, node: WbcNode) -> None:
        self.node = node
        self.waiting: tuple[Tick, JointState, float] | None = None  # tick, state, since
        self._readers_seen = 0  # of /pendulum/state, at the last check
        self._new_reader_s: float | None = None  # when a reader appeared while waiting
        self._sent_s = 0.0  # when the state waited for was (last) sent
        node.create_timer(RESEND_POLL_S, self._resend, clock=node.steady_clock)

    def step(self, tick: Tick, due: bool) -> ControllerOutput | None:
        """The tick's output, or None if it waits for the pipeline."""
        if not due:
            return self.node.act(tick)
        message = self.node.send_state(tick, tick.sample.stamp_ns, tick.measured)
        self.waiting = (tick, message, time.monotonic())
        self._sent_s = time.monotonic()
        self.answers_in()
        return None

    def answers_in(self) -> None:
        """Finish the waiting tick once the pipeline's answers of its stamp are in."""
        if self.waiting is None:
            return
        tick, _, since = self.waiting
        found = self.node.outputs.ready(tick.sample.stamp_ns)
        if found is None:
            return
        self.waiting, self._new_reader_s = None, None
        self.node.record_latency(1e3 * (time.monotonic() - since), 0)
        self.node.finish_update(tick, found)

    def awaiting_sensors(self) -> bool:
        return self.waiting is None  # waiting for the pipeline is not a stall

    def _resend(self) -> None:
        """Send the state waited for again when :func:`resend_due` says so (a lost message,
        a state lost to discovery, a restarted stage)."""
        node = self.node
        now = time.monotonic()
        readers = node.stage_readers()
        if readers > self._readers_seen and self.waiting is not None and node.counters["updates"]:
            self._new_reader_s = now  # discovery before the first answer is not a restart
        self._readers_seen = readers
        if self.waiting is None:
            return
        tick, message, since = self.waiting
        restarted = self._new_reader_s is not None
        first = node.counters["updates"] == 0
        if not resend_due(now, self._sent_s, self._new_reader_s, first,
                          node.pipeline_connected(), node.resend_s):  # fmt: skip
            return
        node.counters["resent_first_state" if first else "resent_states"] += 1
        why = "a restarted stage is back" if restarted else f"no answer for {now - since:.1f} s"
        if first:
            why += " to the first state (lost to discovery?)"
        node.problem(
            f"t = {tick.sample.stamp_ns / 1e9:.3f} s: {why}; sending the state again "
            "(sim time waits)"
        )
        self._sent_s = now
        node.state_pub.publish(message)


class FreeRunningUpdates(LockstepUpdates):
    """Nothing waits but the first update (module docstring, schedules): every tick runs on
    the answers in force; an update's answers apply at the first tick at or after their
    stamp once complete; ``prediction_ticks``: the state sent is predicted that many
    whole-body periods ahead."""

    name = "free_running"

    def __init__(self, node: WbcNode, prediction_ticks: int) -> None:
        super().__init__(node)
        self.prediction_ticks = prediction_ticks
        self.sent: dict[int, tuple[float, int]] = {}  # stamp -> (wall sent, tick stamp)
        self.applied_ns: int | None = None

    def step(self, tick: Tick, due: bool) -> ControllerOutput | None:
        node = self.node
        if node.counters["updates"] == 0:
            return super().step(tick, due) if self.waiting is None else None
        out_of_date = self._apply_newest(tick)
        if due:
            if self.sent:
                node.counters["late_answers"] += 1  # the last state's answers are not in
            stamp_ns, measured = tick.sample.stamp_ns, tick.measured
            if self.prediction_ticks:
                stamp_ns += self.prediction_ticks * node.tick_ns
                measured = node.controller.predicted_measurement(
                    measured, self.prediction_ticks, node.held.command_xy_m
                )
            node.send_state(tick, stamp_ns, measured)
            self.sent[stamp_ns] = (time.monotonic(), tick.sample.stamp_ns)
        return out_of_date if out_of_date is not None else node.act(tick)

    def _apply_newest(self, tick: Tick) -> ControllerOutput | None:
        """The newest complete answers due at this tick, applied (the tick's output)."""
        node, now_ns = self.node, tick.sample.stamp_ns
        due = [s for s in self.sent if s <= now_ns and node.outputs.ready(s) is not None]
        if not due:
            return None
        stamp = max(due)
        found = node.outputs.ready(stamp)
        sent_wall, sent_tick = self.sent[stamp]
        node.counters["missing_answers"] += sum(1 for s in self.sent if s < stamp and s not in due)
        for s in [s for s in self.sent if s <= stamp]:
            del self.sent[s]
        self.applied_ns = stamp
        node.record_latency(1e3 * (node.arrived_s.get(stamp, time.monotonic()) - sent_wall),
                            now_ns - sent_tick)  # fmt: skip
        return node.apply_answers(tick, found)

    def answers_in(self) -> None:
        if self.node.counters["updates"] == 0:
            super().answers_in()  # the first update: its tick waits

    def awaiting_sensors(self) -> bool:
        return self.waiting is None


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
        self.arrived_s: dict[int, float] = {}  # stamp -> wall time its answers were all in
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
        self.intent = GaitIntent()  # the reference stage's, with the newest /footsteps/gait
        self.create_subscription(JointState, m.GAIT_TOPIC, self._on_gait, qos)
        r = self.robot
        self.tick_ns = m.nanoseconds_from_seconds(self.controller.period_s)
        self.update_clock = UpdateClock(r.mpc.dt_s)
        self.scheme = make_scheme(self.settings.scheme, r, self.controller.period_s)
        self.held = InForce()
        self.counters |= {"updates": 0, "held_updates": 0, "resent_states": 0,
                          "resent_first_state": 0, "late_answers": 0,
                          "missing_answers": 0, "resumed": 0}  # fmt: skip
        self.wall_ms["pipeline"] = deque(maxlen=WALL_SAMPLES)  # state sent -> answers in [ms]
        self.applied_after_ms: deque[float] = deque(maxlen=LATENCY_SAMPLES)  # sim time [ms]
        if self.values["schedule"] == LockstepUpdates.name:
            self.updates = LockstepUpdates(self)
        else:
            ticks = round(self.values["state_prediction_s"] / self.controller.period_s)
            self.updates = FreeRunningUpdates(self, ticks)
        # sensors that came while the node could not start yet are taken once it may
        self.create_timer(RESEND_POLL_S, self._start_when_ready, clock=self.steady_clock)

    def _settings(self, flat: dict[str, object]) -> ControllerNodeSettings:
        settings = super()._settings(flat)
        if settings.script is not None:
            raise ConfigError("scripted_command", "footstep_planner_node follows the commands")
        self.resend_s = float(flat["pendulum_resend_s"])
        return settings

    def _sensor_qos(self) -> QoSProfile:
        if self.values["schedule"] == LockstepUpdates.name:
            return super()._sensor_qos()
        return SENSOR_QOS_FREE_RUNNING

    # ------------------------------------------------------------------ the tick
    def _try_tick(self) -> None:
        """Ticks, once the node may start: the first waits until the pipeline has been
        connected for :data:`START_MARGIN_S` (so that a plan in force, latched, is in)."""
        if self.started or self._may_start():
            super()._try_tick()

    def _start_when_ready(self) -> None:
        if not self.started:
            self._try_tick()

    def _may_start(self) -> bool:
        if not self.pipeline_connected():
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
            self.held.plan = standing
            self.stance_pub.publish(m.plan_to_msg(standing, sample.stamp_ns))
            return
        planned_ns, plan = self.plan_in_force
        self.controller.resume(sensors, plan)
        self.started, self.first_tick_ns, self.held.plan = True, sample.stamp_ns, plan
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
        if self.held.command_xy_m is None:
            self.held.command_xy_m = measured.zmp_xy_m.copy()
        tick = Tick(sample, in_force, sensors, estimate, measured, timings)
        return self.updates.step(tick, self.update_clock.tick(measured.t_s))

    def send_state(self, tick: Tick, stamp_ns: int, measured: PendulumMeasurement) -> JointState:
        """Publish the pendulum state ``measured`` with the command in force, stamped
        ``stamp_ns``; the message."""
        state = MpcState(
            m.seconds_from_nanoseconds(stamp_ns), measured.com_xy_m,
            measured.com_velocity_xy_mps, measured.zmp_xy_m, self.held.command_xy_m,
            measured.contacts,
        )  # fmt: skip
        message = m.mpc_state_to_msg(state)
        self.state_pub.publish(message)
        return message

    def act(self, tick: Tick, given: MpcState | None = None) -> ControllerOutput:
        """The whole-body layer for the tick on what is in force (``given``: the state the
        IS-MPC was given, when an update was applied at this tick)."""
        held, t = self.held, tick.measured.t_s
        if held.update is not None:  # the scheme's ZMP command for this δ
            held.command_xy_m = self.scheme.command(
                tick.measured, held.update, held.plan, held.command_xy_m
            )
        mode = Mode.STANDING if held.plan is None else gait_mode(held.plan, t, self.intent)
        pendulum = PendulumCommand(t, held.plan, held.command_xy_m, given, held.feet, mode)
        return self.controller.act(tick.sensors, tick.estimate, pendulum, tick.timings)

    def apply_answers(self, tick: Tick, found: dict) -> ControllerOutput:
        """Take the pipeline's answers of an update at this tick; the tick's output."""
        held = self.held
        prediction = found[m.PREDICTION_TOPIC]
        solved = prediction is not None and not prediction.failed
        solved = solved and prediction.references_xy_m is not None
        self.counters["updates"] += 1
        if self.counters["updates"] == 1:
            self.get_logger().info(
                f"{FIRST_UPDATE_LINE} in {self.wall_ms['pipeline'][-1]:.0f} ms (wall)"
            )
        given = None
        if solved:  # the state the IS-MPC was given, from the measured one at this tick
            given = self.scheme.mpc_state(tick.measured, held.command_xy_m, held.model_state)
            self._accept(prediction)
        else:
            self.counters["held_updates"] += 1
        if found[m.OPTIMIZED_FOOTSTEPS_TOPIC] is not None:
            held.plan = found[m.OPTIMIZED_FOOTSTEPS_TOPIC]
        held.feet = found[m.FOOT_REFERENCES_TOPIC]
        return self.act(tick, given)

    def finish_update(self, tick: Tick, found: dict) -> None:
        """Lockstep: answer the tick that waited for its update's answers."""
        try:
            out = self.apply_answers(tick, found)
        except InvalidInputError as error:
            self._bad("pipeline", str(error))
            self._send_held(tick.sample.stamp_ns)
            return
        self._finish(tick.sample, tick.in_force, out)
        self._sent_at = time.perf_counter()
        self._tick_wall_s = time.monotonic()  # the sensors' timeout runs from the answer

    def _accept(self, prediction: m.MpcPrediction) -> None:
        """A solved update: what the scheme's stabilizer tracks, its model's state at the
        next update, and the command (the closed loop's: the update's reference)."""
        held = self.held
        reference = prediction.references_xy_m[0].copy()
        held.update = UpdateReference(
            m.seconds_from_nanoseconds(prediction.stamp_ns), reference, prediction.dcm_xy_m[0]
        )
        held.model_state = m.modelled_next_state(prediction, self.controller.layer.controller.mpc)
        held.command_xy_m = self.scheme.command_after_update(reference, held.command_xy_m)

    def record_latency(self, wall_ms: float, applied_after_ns: int) -> None:
        """An update's answers: wall time from its state sent to its last answer [ms], and
        the sim time from the tick it was measured at to the tick it applied at [ns]."""
        self.wall_ms["pipeline"].append(wall_ms)
        self.applied_after_ms.append(applied_after_ns / 1e6)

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
            if stamp_ns not in self.arrived_s and self.outputs.ready(stamp_ns) is not None:
                self.arrived_s[stamp_ns] = time.monotonic()
                while len(self.arrived_s) > ANSWERS_KEPT:
                    del self.arrived_s[min(self.arrived_s)]
            self.updates.answers_in()

        return receive

    def _on_gait(self, msg: JointState) -> None:
        try:
            self.intent = m.gait_intent_from_msg(msg)[1]
        except m.MessageError as error:
            self._bad("gait", str(error))

    def stage_readers(self) -> int:
        """Subscriptions to ``/pendulum/state`` of the pipeline's stages (a recorder or a
        ``ros2 topic echo`` discovered late is not a restarted stage)."""
        infos = self.get_subscriptions_info_by_topic(m.PENDULUM_STATE_TOPIC)
        return sum(info.node_name in PIPELINE_STAGES for info in infos)

    def pipeline_connected(self) -> bool:
        """The state reaches the four stages and their outputs reach this node (else the
        first state could be lost to discovery and wait for a re-send)."""
        stages = len(PIPELINE_STAGES)
        return getattr(self, "output_subs", None) is not None and (
            self.state_pub.get_subscription_count() >= stages
            and all(sub.get_publisher_count() >= 1 for sub in self.output_subs)
        )

    def _pipeline_connected(self) -> bool:
        return self.pipeline_connected()

    def _awaiting_sensors(self) -> bool:
        return self.started and self.updates.awaiting_sensors()

    def _mode(self) -> str:
        t = (self.last_tick_ns or 0) / 1e9
        if not self.started or self.held.plan is None:
            return "waiting"
        return gait_mode(self.held.plan, t, self.intent).value

    def diagnostic_values(self) -> dict[str, object]:
        values = super().diagnostic_values()
        pipeline = np.array(self.wall_ms["pipeline"])
        applied = np.array(self.applied_after_ms)
        values |= {
            "schedule": self.updates.name,
            "answer_latency_ms_p99": f"{np.percentile(pipeline, 99):.3f}" if len(pipeline) else "",
            "applied_after_ms_median": f"{np.median(applied):.3f}" if len(applied) else "",
            "applied_after_ms_p99": f"{np.percentile(applied, 99):.3f}" if len(applied) else "",
        }
        return values

    def close(self) -> str:
        """The stop line; the answers' latencies to ``latency_file`` (JSON) if given."""
        path = self.values["latency_file"]
        if path:
            record = {
                "answer_latency_ms": list(self.wall_ms["pipeline"]),
                "applied_after_ms": list(self.applied_after_ms),
                **{
                    key: self.counters[key]
                    for key in ("updates", "late_answers", "missing_answers", "held_updates")
                },
            }
            Path(path).write_text(json.dumps(record) + "\n", encoding="utf-8")  # fmt: skip
        return super().close()


ANSWERS_KEPT = 64
"""Stamps whose answers' arrival time is kept (free running: the latency)."""


def main(args: list[str] | None = None) -> int:
    """Entry point of ``wbc_node``: 0 after Ctrl-C or SIGTERM, 1 on bad parameters."""
    return WbcNode.main(args)


if __name__ == "__main__":
    run(WbcNode)
