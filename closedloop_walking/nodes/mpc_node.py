"""The IS-MPC of Sec. III as a ROS 2 node: one MPC update per pendulum state.

A thin shell over :class:`~closedloop_walking.core.ismpc.IsMpc`, run for the scheme of
Sec. VI-B named by the parameter ``scheme`` (default ``closed-loop``;
:mod:`~closedloop_walking.core.control_scheme`): the scheme sets the IS-MPC's ZMP model and
the state it is given for the measured state it receives (the baselines' model state is the
node's own previous solution's prediction: a restarted node starts from the measured one).
All parameters come from the robot's file (``--ros-args --params-file
config/robots/jvrc1.yaml``) and :data:`NODE_PARAMETERS`, declared and validated by
:class:`~closedloop_walking.nodes.node_base.ControllerNode`; a bad file ends the process
with one line naming the key and exit code 1.

Subscribes ``/footsteps`` (the reference plan P̂_f) and ``/pendulum/state`` (the measured
state and the ZMP command already sent). On each state it solves (24)-(38) once and
publishes, all stamped with the state's stamp, in this order: ``/footsteps/optimized``,
``/mpc/prediction``, then ``/mpc/zmp_reference`` (so a consumer that waits for the
reference has the rest already). The node keeps no state besides the latest plan, the last
valid reference and the solver's warm start, so a restarted node picks up from the next
state (the plan is transient-local). Message layouts: :mod:`closedloop_walking.nodes.messages`.

A state it cannot use (NaN, malformed) or an infeasible QP: one throttled warning, the last
valid reference re-published with the state's stamp (never NaN), and the failure counters
on ``/diagnostics`` (also published every second), which also counts the updates solved
with the stability condition (36) relaxed, ``relaxed_updates`` (pipeline only: see below).

**Pipeline** (parameter ``pipeline: true``, as ``bringup`` runs it, on the ``schedule``
lockstep or free running): a stage of the pipeline of
:mod:`~closedloop_walking.nodes.pipeline`, the second stage of
:class:`~closedloop_walking.core.schemes.PendulumController` (:meth:`solve`, with the
stability condition relaxed when the hard problem is infeasible, as on the robot in
process). The state of t_k is solved on the feasibility stage's ``/footsteps/feasible`` of
t_k; ``/footsteps/optimized`` of t_k is the plan being executed (the solution's, or the
reference ``/footsteps`` of t_k rebased after a failure); ``/mpc/prediction`` carries the
inputs and references too (:data:`~closedloop_walking.nodes.messages.INPUT_CHANNELS`), and
has no points after a failed update; ``/mpc/zmp_reference`` is the update's reference
x_z,r^0 (the closed loop's command; the baselines' stabilizer corrects it in ``wbc_node``),
the state's own command after a failure. All on PIPELINE_QOS but ``/footsteps/optimized``,
PLAN_QOS (transient-local: a restarted ``wbc_node`` resumes on it). A restarted node has no plan
executed: it starts from the next solution.
"""

from __future__ import annotations

from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.ismpc import MpcSolution
from closedloop_walking.core.qp import InfeasibleQpError
from closedloop_walking.core.schemes import PendulumController
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.node_base import ControllerNode, Param, run
from closedloop_walking.nodes.pipeline import (
    SCHEDULE_PARAMETER,
    SCHEME_PARAMETER,
    Input,
    StampJoin,
    receiver,
)
from closedloop_walking.nodes.scheduling import make_schedule

NODE_NAME = "mpc_node"
FAILURE_KINDS = ("invalid_state", "infeasible_qp", "malformed_message")
NODE_PARAMETERS = {
    "pipeline": Param(False, "a stage of the pipeline (module docstring)"),
    "schedule": SCHEDULE_PARAMETER,
    "scheme": SCHEME_PARAMETER,
}


class MpcNode(ControllerNode):
    """``mpc_node``: the IS-MPC for the robot described by the node's parameters.

    ``source_name`` names the parameter file(s) in configuration errors; other keyword
    arguments go to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
    """

    NAME = NODE_NAME
    TITLE = "IS-MPC"
    PARAMETERS = NODE_PARAMETERS

    def __init__(self, source_name: str = "", **kwargs) -> None:
        super().__init__(source_name, **kwargs)
        r = self.robot
        self.scheme = self.values["scheme"]
        self.TITLE = f"{self.scheme} IS-MPC"
        self.pipeline = self.values["pipeline"]
        self.controller = PendulumController(self.scheme, r)
        self.mpc = self.controller.mpc
        self.plan = None
        self.last_reference_xy_m = None
        self.updates = 0
        self.relaxed_updates = 0  # solved with (36) relaxed (IsMpc._relaxed)
        self.failures = dict.fromkeys(FAILURE_KINDS, 0)
        self._waiting_logged = False

        qos = m.PIPELINE_QOS if self.pipeline else m.OUTPUT_QOS
        # the plan being executed, latched: a wbc_node restarted mid-walk resumes on it
        self.optimized_pub = self.create_publisher(
            JointTrajectory, m.OPTIMIZED_FOOTSTEPS_TOPIC, m.PLAN_QOS
        )
        self.prediction_pub = self.create_publisher(JointTrajectory, m.PREDICTION_TOPIC, qos)
        self.reference_pub = self.create_publisher(PointStamped, m.ZMP_REFERENCE_TOPIC, qos)
        if self.pipeline:
            self._create_pipeline()
        else:
            self.create_subscription(JointTrajectory, m.FOOTSTEPS_TOPIC, self._on_plan, m.PLAN_QOS)
            self.create_subscription(
                JointState, m.PENDULUM_STATE_TOPIC, self._on_state, m.STATE_QOS
            )
        plan_topic = m.FEASIBLE_FOOTSTEPS_TOPIC if self.pipeline else m.FOOTSTEPS_TOPIC
        how = self.values["schedule"] if self.pipeline else "standalone"
        self.get_logger().info(
            f"IS-MPC for {r.name} ready ({self.scheme}, Δt = {r.mpc.dt_s:g} s, "
            f"C = {r.mpc.control_samples}, tail {r.mpc.tail}, {how}): waiting for "
            f"{plan_topic} and {m.PENDULUM_STATE_TOPIC}"
        )

    def _create_pipeline(self) -> None:
        self.mpc.relax_when_infeasible = True  # as on the robot in process
        topics = (m.PENDULUM_STATE_TOPIC, m.FEASIBLE_FOOTSTEPS_TOPIC, m.FOOTSTEPS_TOPIC)
        self.join = StampJoin(
            [Input(topic) for topic in topics], make_schedule(self.values["schedule"])
        )
        decoders = (m.mpc_state_from_msg, m.plan_from_msg, m.plan_from_msg)
        kinds = (JointState, JointTrajectory, JointTrajectory)
        for index, (topic, kind, decode) in enumerate(zip(topics, kinds, decoders, strict=True)):
            callback = receiver(
                self.join, topic, decode, self._answer,
                lambda reason: self._count_failure("malformed_message", reason), index == 0,
            )  # fmt: skip
            self.create_subscription(kind, topic, callback, m.PIPELINE_QOS)

    def _answer(self, stamp_ns: int, inputs: dict) -> list:
        """One update of the pipeline (module docstring)."""
        self.saw(stamp_ns)
        state = inputs[m.PENDULUM_STATE_TOPIC]
        base = inputs[m.FEASIBLE_FOOTSTEPS_TOPIC]
        reference = inputs[m.FOOTSTEPS_TOPIC] or base
        solution, error = None, None  # a malformed input was counted when it came
        if state is not None and base is not None:
            solution, error = self.controller.solve(self.controller.mpc_state_of(state), base)
        if solution is not None:
            self._count_update(solution)
            self.last_reference_xy_m = solution.zmp_reference_xy_m.copy()
            prediction = m.prediction_from_solution(solution)
        else:
            if error is not None:
                kind = "invalid_state" if "non-finite" in error else "infeasible_qp"
                self._count_failure(kind, error)
            self.warn(
                f"IS-MPC update at t = {stamp_ns / 1e9:.3f} s failed: "
                f"{error or 'malformed input'}; holding the command in force"
            )
            prediction = m.failed_prediction(stamp_ns)
        if state is not None:
            command = (
                solution.zmp_reference_xy_m if solution is not None else state.zmp_command_xy_m
            )
        else:
            command = self.last_reference_xy_m
        messages = []
        if reference is not None:
            t_s = m.seconds_from_nanoseconds(stamp_ns)
            plan = self.controller.executed_plan(reference, t_s)
            messages.append((self.optimized_pub, m.plan_to_msg(plan, stamp_ns)))
        messages.append((self.prediction_pub, m.prediction_to_msg(prediction)))
        if command is not None:
            messages.append((self.reference_pub, m.zmp_reference_to_msg(command, stamp_ns)))
        return messages

    # ------------------------------------------------------------------ callbacks
    def _on_plan(self, msg: JointTrajectory) -> None:
        try:
            plan = m.plan_from_msg(msg)
        except m.MessageError as error:
            self._count_failure("malformed_message", str(error))
            self.warn(f"ignoring a footstep plan: {error}")
            self.publish_diagnostics()
            return
        log = self.get_logger().info if self.plan is None else self.get_logger().debug
        log(f"footstep plan: {len(plan.steps)} contacts, start at {plan.start_s:g} s")
        self.plan = plan

    def _on_state(self, msg: JointState) -> None:
        stamp_ns = m.time_from_msg(msg.header.stamp)
        self.saw(stamp_ns)
        if self.plan is None:
            if not self._waiting_logged:
                self.get_logger().info(f"no plan yet: waiting for {m.FOOTSTEPS_TOPIC}")
                self._waiting_logged = True
            return
        try:
            solution = self.mpc.solve(
                self.controller.mpc_state_of(m.mpc_state_from_msg(msg)), self.plan
            )
        except m.MessageError as error:
            self._hold(stamp_ns, "malformed_message", str(error))
        except InvalidInputError as error:
            self._hold(stamp_ns, "invalid_state", str(error))
        except InfeasibleQpError as error:
            self._hold(stamp_ns, "infeasible_qp", str(error))
        else:
            self.controller.accept(solution)
            self._publish_solution(solution, stamp_ns)

    # ------------------------------------------------------------------ outputs
    def _publish_solution(self, solution: MpcSolution, stamp_ns: int) -> None:
        self._count_update(solution)
        self.last_reference_xy_m = solution.zmp_reference_xy_m.copy()
        self.optimized_pub.publish(m.plan_to_msg(solution.plan, stamp_ns))
        self.prediction_pub.publish(m.prediction_to_msg(m.prediction_from_solution(solution)))
        self.reference_pub.publish(m.zmp_reference_to_msg(self.last_reference_xy_m, stamp_ns))

    def _hold(self, stamp_ns: int, kind: str, reason: str) -> None:
        """A failed update: re-publish the last valid reference (if any) and report."""
        self._count_failure(kind, reason)
        held = self.last_reference_xy_m
        action = "holding the last valid reference" if held is not None else "no reference yet"
        self.warn(
            f"IS-MPC update at t = {m.seconds_from_nanoseconds(stamp_ns):.3f} s failed "
            f"({kind}): {reason}; {action}"
        )
        if held is not None:
            self.reference_pub.publish(m.zmp_reference_to_msg(held, stamp_ns))
        self.publish_diagnostics()

    def close(self) -> str:
        """One line summing up the run (answers: every state solved or held)."""
        failed = sum(self.failures.values())
        return self.stopped_line(
            f"{self.updates + failed} answers ({self.updates} solved, {failed} failed)"
        )

    def _count_update(self, solution: MpcSolution) -> None:
        self.updates += 1
        self.relaxed_updates += solution.stability_slack is not None
        self.ok()

    def _count_failure(self, kind: str, reason: str) -> None:
        self.failures[kind] += 1
        self.last_problem = f"{kind}: {reason}"
        self._problem_now = True

    def diagnostic_values(self) -> dict[str, object]:
        """WARN while the latest update (or plan) failed, OK once one succeeds again."""
        return {
            "updates": self.updates,
            "relaxed_updates": self.relaxed_updates,
            "failures": sum(self.failures.values()),
            **self.failures,
            "superseded": self.join.superseded if self.pipeline else 0,
            "has_plan": self.plan is not None,
        }


def main(args: list[str] | None = None) -> int:
    """Entry point of ``mpc_node``: 0 after Ctrl-C or SIGTERM, 1 on a bad parameter file."""
    return MpcNode.main(args)


if __name__ == "__main__":
    run(MpcNode)
