"""The step-timing and position feasibility stage (Sec. IV) as a ROS 2 node.

A thin shell over the first stage of
:class:`~closedloop_walking.core.schemes.PendulumController` (:meth:`feasible_plan`): the
planner's reference P̂_f, T̂_s rebased on the plan being executed, and its coming steps'
positions and timings re-planned by the feasibility solver when the measured DCM has left
the feasibility region (Sec. IV-C). One stage of the lockstep pipeline
(:mod:`~closedloop_walking.nodes.pipeline`):

    in   /pendulum/state        sensor_msgs/JointState       t_k (trigger)
    in   /footsteps             trajectory_msgs/JointTrajectory  t_k (the reference)
    in   /footsteps/optimized   trajectory_msgs/JointTrajectory  t_(k-1) (plan executed)
    in   /mpc/prediction        trajectory_msgs/JointTrajectory  t_(k-1) (the model's state)
    out  /footsteps/feasible    trajectory_msgs/JointTrajectory  t_k

The solver judges the DCM of the state the scheme gives its IS-MPC (parameter ``scheme``,
:mod:`~closedloop_walking.core.control_scheme`): the measured one, or for the open-loop
stabilizer its model's, the last solved ``/mpc/prediction`` at t_k (its ``next_state``).

A state or plan it cannot use: the reference goes on unchanged (the MPC then refuses a bad
state and holds its command), counted and logged; a malformed reference, the plan executed
(before the first one: standing on the soles the state measures on the ground).
Parameters: the robot's file (``--ros-args --params-file config/robots/jvrc1.yaml``),
``adapt`` (false: the reference is only rebased) and ``scheme``, read-only; a bad value ends
the process with one line naming the key and exit code 1; Ctrl-C or SIGTERM: exit code 0.
"""

from __future__ import annotations

from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot, FootstepPlan, Stance
from closedloop_walking.core.ismpc import MpcState
from closedloop_walking.core.qp import InfeasibleQpError
from closedloop_walking.core.schemes import PendulumController
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.node_base import Param, run
from closedloop_walking.nodes.pipeline import SCHEME_PARAMETER, StageNode

NODE_NAME = "feasibility_node"


class FeasibilityNode(StageNode):
    NAME = NODE_NAME
    TITLE = "step feasibility (Sec. IV)"
    PARAMETERS = {
        "adapt": Param(True, "re-plan step positions and timings (Sec. IV)"),
        "scheme": SCHEME_PARAMETER,
    }

    def __init__(self, source_name: str = "", **kwargs) -> None:
        qos = m.PIPELINE_QOS
        inputs = [
            (m.PENDULUM_STATE_TOPIC, JointState, qos, m.mpc_state_from_msg, False),
            (m.FOOTSTEPS_TOPIC, JointTrajectory, qos, m.plan_from_msg, False),
            (m.OPTIMIZED_FOOTSTEPS_TOPIC, JointTrajectory, qos, m.plan_from_msg, True),
            (m.PREDICTION_TOPIC, JointTrajectory, qos, m.prediction_from_msg, True),
        ]
        super().__init__(source_name, inputs, **kwargs)
        scheme = self.values["scheme"]
        self.controller = PendulumController(scheme, self.robot, adapt=self.values["adapt"])
        self.feasible_pub = self.create_publisher(JointTrajectory, m.FEASIBLE_FOOTSTEPS_TOPIC, qos)
        self.counters["adapted"] = 0
        self.get_logger().info(
            f"feasibility stage for {self.robot.name} ready ({scheme}, "
            f"adapt={self.values['adapt']}): "
            f"{m.PENDULUM_STATE_TOPIC} + {m.FOOTSTEPS_TOPIC} -> {m.FEASIBLE_FOOTSTEPS_TOPIC}"
        )

    def answer(self, stamp_ns: int, inputs: dict) -> list:
        state = inputs[m.PENDULUM_STATE_TOPIC]
        reference = inputs[m.FOOTSTEPS_TOPIC]
        executed = inputs[m.OPTIMIZED_FOOTSTEPS_TOPIC]
        if executed is not None:
            self.controller.executed = executed
        previous = inputs[m.PREDICTION_TOPIC]
        if previous is not None:
            modelled = m.modelled_next_state(previous, self.controller.mpc)
            if modelled is not None:  # a failed update: the last solved one's
                self.controller.model_state = modelled
        if reference is None:  # malformed: send on the plan executed, or stand where it is
            reference = self.controller.executed or standing_on(state)
            if reference is None:
                self.counters["failures"] += 1
                return []
        plan = reference
        self.controller.last_feasibility = None
        if state is not None:
            try:
                given = self.controller.mpc_state_of(state)
                plan = self.controller.feasible_plan(given, reference)
            except (InvalidInputError, InfeasibleQpError) as error:
                self.counters["failures"] += 1
                self.problem(f"t = {stamp_ns / 1e9:.3f} s: {error}; the reference goes on")
            else:
                self.ok()
        result = self.controller.last_feasibility
        if result is not None and result.changed:
            self.counters["adapted"] += 1
        return [(self.feasible_pub, m.plan_to_msg(plan, stamp_ns))]


def standing_on(state: MpcState | None) -> FootstepPlan | None:
    """Standing on the two soles the state measures on the ground (``MpcState.contacts``):
    what a malformed first reference falls back on, with no plan executed yet. None without
    both soles."""
    poses = {contact.foot: contact.pose for contact in (state.contacts if state else ())}
    if set(poses) != set(Foot):
        return None
    return FootstepPlan.standing(Stance(left=poses[Foot.LEFT], right=poses[Foot.RIGHT]))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``feasibility_node``: 0 after Ctrl-C or SIGTERM, 1 on bad parameters."""
    return FeasibilityNode.main(args)


if __name__ == "__main__":
    run(FeasibilityNode)
