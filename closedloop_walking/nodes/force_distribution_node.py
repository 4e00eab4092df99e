"""The double-support force distribution (Sec. V-A) as a ROS 2 node.

A thin shell over :class:`~closedloop_walking.core.walking.ForceDistributionStage`: per IS-MPC
update, the QP (59) splits the MPC's planned ZMP between the two soles over the next Δt —
per foot a vertical force reference and a CoP in the sole frame, the reference wrench of
the whole-body force control (Sec. VII) —, carrying the contact model state (57) from one
update to the next. One stage of the lockstep pipeline
(:mod:`~closedloop_walking.nodes.pipeline`):

    in   /mpc/prediction                 trajectory_msgs/JointTrajectory  t_k (trigger)
    in   /pendulum/state                 sensor_msgs/JointState           t_k
    in   /footsteps/optimized            trajectory_msgs/JointTrajectory  t_k
    out  /force_distribution/references  trajectory_msgs/JointTrajectory  t_k

``/force_distribution/references`` (:data:`~closedloop_walking.nodes.messages.
FOOT_REFERENCE_CHANNELS`): one point per sample, ``t`` the absolute time [s] from which it
holds, then per foot the vertical force [N] and CoP (x, y) in the sole frame [m]; no points
in single support (the whole-body node then puts the weight at the ZMP command). After a
failed MPC update (a prediction without points) or unusable input the references of the
last update are sent again, as in process. Parameters: the robot's file and ``scheme``
(its IS-MPC's ZMP model is the one the planned ZMP follows); a bad value ends
the process with one line naming the key and exit code 1; Ctrl-C or SIGTERM: exit code 0.
"""

from __future__ import annotations

from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.control_scheme import make_scheme
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.qp import InfeasibleQpError
from closedloop_walking.core.schemes import PendulumMeasurement
from closedloop_walking.core.walking import ForceDistributionStage
from closedloop_walking.core.walking_controller import FootReferences
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.node_base import run
from closedloop_walking.nodes.pipeline import SCHEME_PARAMETER, StageNode

NODE_NAME = "force_distribution_node"


class ForceDistributionNode(StageNode):
    NAME = NODE_NAME
    TITLE = "double-support force distribution (Sec. V-A)"
    PARAMETERS = {"scheme": SCHEME_PARAMETER}
    """The scheme sets the ZMP model the planned ZMP samples follow (its IS-MPC's)."""

    def __init__(self, source_name: str = "", **kwargs) -> None:
        qos = m.PIPELINE_QOS
        inputs = [
            (m.PREDICTION_TOPIC, JointTrajectory, qos, m.prediction_from_msg, False),
            (m.PENDULUM_STATE_TOPIC, JointState, qos, m.mpc_state_from_msg, False),
            (m.OPTIMIZED_FOOTSTEPS_TOPIC, JointTrajectory, qos, m.plan_from_msg, False),
        ]
        super().__init__(source_name, inputs, **kwargs)
        r = self.robot
        scheme = make_scheme(self.values["scheme"], r, r.force_control.wbc_period_s)
        self.stage = ForceDistributionStage(r, scheme.zmp_model)
        self.references: FootReferences | None = None
        self.references_pub = self.create_publisher(JointTrajectory, m.FOOT_REFERENCES_TOPIC, qos)
        self.counters["double_support"] = 0
        self.get_logger().info(
            f"force distribution for {r.name} ready: {m.PREDICTION_TOPIC} -> "
            f"{m.FOOT_REFERENCES_TOPIC}"
        )

    def answer(self, stamp_ns: int, inputs: dict) -> list:
        prediction = inputs[m.PREDICTION_TOPIC]
        state = inputs[m.PENDULUM_STATE_TOPIC]
        plan = inputs[m.OPTIMIZED_FOOTSTEPS_TOPIC]
        usable = (
            prediction is not None and not prediction.failed and state is not None
            and plan is not None and prediction.inputs_xy_m is not None
        )  # fmt: skip
        if usable:
            measured = PendulumMeasurement(
                state.t_s, state.com_xy_m, state.com_velocity_xy_mps, state.zmp_xy_m
            )
            try:
                feet = self.stage.update(
                    plan, prediction.inputs_xy_m, prediction.references_xy_m[0], measured,
                    state.zmp_command_xy_m,
                )  # fmt: skip
            except (InvalidInputError, InfeasibleQpError) as error:
                self.counters["failures"] += 1
                self.problem(f"t = {stamp_ns / 1e9:.3f} s: {error}; the last references hold")
            else:
                self.ok()
                self.references = None if feet is None else FootReferences.of(feet)
                self.counters["double_support"] += feet is not None
        return [(self.references_pub, m.foot_references_to_msg(self.references, stamp_ns))]


def main(args: list[str] | None = None) -> int:
    """Entry point of ``force_distribution_node``: 0 after Ctrl-C or SIGTERM, 1 on bad
    parameters."""
    return ForceDistributionNode.main(args)


if __name__ == "__main__":
    run(ForceDistributionNode)
