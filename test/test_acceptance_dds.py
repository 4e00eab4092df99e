"""Issue 6 acceptance, end to end over DDS with every component its own process.

``closedloop-walking bringup --robot jvrc1 --external-cmd-vel --record BAG``: the bridge, the
five controller nodes and the recorder as processes; this test process is the teleoperator,
publishing geometry_msgs/Twist on ``/cmd_vel`` — 0.2 m/s until 10 s of sim time, then zero
(every /clock tick, as a joystick node would). Read back from the MCAP bag with rosbags (an
independent reader): the robot walks ≥ 1.5 m and stops standing (both soles loaded, base at
rest, the planner's mode ``standing``); every topic of the graph is in the bag with one
message per tick or per IS-MPC update from tick 0 on (losses only before it, during
discovery: none, since the bridge waits for its readers before tick 0), and the counts equal
the publishing nodes' own counts (their exit lines).
"""

import json
import os
import re
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from bag_reading import bag_messages
from dds_isolation import dds_settings
from geometry_msgs.msg import Twist
from node_graph import GraphClient
from rosgraph_msgs.msg import Clock

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.humanoid.bag_report import load_bag_run
from closedloop_walking.nodes import messages as m

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot_config("jvrc1")
CLI = Path(sys.executable).with_name("closedloop-walking")
TICK_NS, UPDATE_NS = 5_000_000, 50_000_000  # JVRC-1's δ and Δt
DURATION_S, STOP_S, VX_MPS = 14.0, 10.0, 0.2
TIMEOUT_S = 240.0
BRIDGE_TOPICS = (m.CLOCK_TOPIC, m.JOINT_STATES_TOPIC, *m.FOOT_WRENCH_TOPICS, m.IMU_TOPIC,
                 m.ODOM_TOPIC)  # fmt: skip
PIPELINE_TOPICS = {  # topic: the node whose answers it carries
    m.PENDULUM_STATE_TOPIC: "wbc_node",
    m.FOOTSTEPS_TOPIC: "footstep_planner_node",
    m.FEASIBLE_FOOTSTEPS_TOPIC: "feasibility_node",
    m.OPTIMIZED_FOOTSTEPS_TOPIC: "mpc_node",
    m.PREDICTION_TOPIC: "mpc_node",
    m.ZMP_REFERENCE_TOPIC: "mpc_node",
    m.FOOT_REFERENCES_TOPIC: "force_distribution_node",
}


class Teleoperator:
    """This process's /cmd_vel: VX_MPS before STOP_S of sim time, zero after, per /clock."""

    def __init__(self):
        self.client = GraphClient("acceptance_teleop", TIMEOUT_S)
        node = self.client.node
        self.pub = node.create_publisher(Twist, m.CMD_VEL_TOPIC, m.CMD_VEL_QOS)
        node.create_subscription(Clock, m.CLOCK_TOPIC, self._on_clock, m.OUTPUT_QOS)
        self.sent_nonzero_until_s = 0.0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)

    def _on_clock(self, msg) -> None:
        t_s = m.clock_from_msg(msg) / 1e9
        # the planner reads the command at its updates; the zero goes out Δt/2 early
        moving = t_s + 0.5 * ROBOT.mpc.dt_s < STOP_S
        command = VelocityCommand(VX_MPS) if moving else VelocityCommand()
        if moving:
            self.sent_nonzero_until_s = t_s
        self.pub.publish(m.velocity_command_to_twist(command))

    def _spin(self) -> None:
        while not self.stop.is_set():
            self.client.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5.0)
        self.client.close()


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The recorded run: (summary, bag, the children's exit lines, teleoperator)."""
    settings = dds_settings(10, tmp_path_factory.mktemp("ros_log"))
    out = tmp_path_factory.mktemp("acceptance")
    with pytest.MonkeyPatch.context() as patch:
        for key, value in settings.items():
            patch.setenv(key, value)
        teleop = Teleoperator()
        teleop.thread.start()
        base = [str(CLI)] if CLI.exists() else [sys.executable, "-m", "closedloop_walking.cli"]
        try:
            done = subprocess.run(
                [*base, "bringup", "--robot", "jvrc1", "--external-cmd-vel",  # no --vx: the
                 "--duration", str(DURATION_S),  # walk follows this process's /cmd_vel only
                 "--record", str(out / "bag"), "--out", str(out)],
                cwd=REPO_ROOT, env=dict(os.environ), capture_output=True, text=True,
                timeout=TIMEOUT_S,
            )  # fmt: skip
        finally:
            teleop.close()
    assert done.returncode == 0, done.stderr[-4000:]
    return json.loads((out / "summary.json").read_text()), out / "bag", done.stderr, teleop


def read_bag(bag: Path) -> tuple[dict[str, list[int]], dict[str, list]]:
    return bag_messages(bag, {m.ODOM_TOPIC, *m.FOOT_WRENCH_TOPICS, m.JOINT_COMMANDS_TOPIC})


def test_the_teleoperated_robot_walks_1_5_m_and_stops_standing(run):
    summary, bag, _, teleop = run
    assert teleop.sent_nonzero_until_s > 9.0  # the command did drive the walk until ~10 s
    _, messages = read_bag(bag)
    odom = [m.odometry_from_msg(msg) for msg in messages[m.ODOM_TOPIC]]
    xy = np.array([base.position_m[:2] for _, base in odom])
    assert not summary["fell"] and summary["max_base_tilt_deg"] < 10.0
    distance = float(np.linalg.norm(xy[-1] - xy[0]))
    print(f"walked {distance:.3f} m, final base xy {xy[-1]}")
    assert distance >= 1.5
    # stopped standing: the base at rest over the last second, both soles carrying weight
    stamps = np.array([stamp for stamp, _ in odom])
    last = stamps >= stamps[-1] - 1_000_000_000
    assert np.ptp(xy[last], axis=0).max() < 0.01
    weight = 9.81 * ROBOT.body.mass_kg
    for topic in m.FOOT_WRENCH_TOPICS:
        forces = np.array([msg.wrench.force.z for msg in messages[topic][-200:]])
        assert forces.min() > 0.2 * weight, topic
    planner = summary["diagnostics"]["footstep_planner_node: velocity-command footstep planner"]
    assert planner["mode"] == "standing"


def test_the_summary_scores_the_command_the_planner_followed_as_summary_bag_does(run):
    """The commanded final position is where the /cmd_vel the planner followed leads, as
    ``summary BAG`` finds it (before: bringup's --vx, here its default 0, was scored: 2 m of
    final error for a walk that did what it was told)."""
    summary, bag, _, _ = run
    _, report = load_bag_run(bag, until_s=DURATION_S)
    np.testing.assert_allclose(
        summary["commanded_final_xy"], report.summary["commanded_final_xy"], atol=1e-4
    )
    followed = summary["command"]["followed"]
    assert summary["command"]["source"] == m.CMD_VEL_TOPIC
    assert max(s["vx_mps"] for s in followed) == VX_MPS and followed[-1]["vx_mps"] == 0.0
    assert STOP_S - 0.1 <= followed[-1]["from_s"] <= STOP_S + 0.1
    print(f"commanded {summary['commanded_final_xy']}, final error {summary['final_error_m']} m")
    assert summary["final_error_m"] < 0.3


def _exit_counts(stderr: str) -> dict[str, int]:
    """Each pipeline node's own count of answers (ticks for the whole-body node)."""
    counts = {}
    for name, count in re.findall(r"\[(\w+)\] .*\1 stopped at t = [\d.]+ s after (\d+)", stderr):
        counts[name] = int(count)
    return counts


def test_the_bag_holds_every_message_of_the_graph_from_the_first_tick_on(run):
    _, bag, stderr, _ = run
    stamps, messages = read_bag(bag)
    ticks = stamps[m.CLOCK_TOPIC]
    assert ticks[0] == 0  # the bridge publishes tick 0 once every reader matched
    for topic in BRIDGE_TOPICS:  # one per tick, none missing (the last tick may be cut)
        assert stamps[topic] == list(range(0, stamps[topic][-1] + 1, TICK_NS)), topic
        assert stamps[topic][-1] >= ticks[-1] - TICK_NS, topic
    commands = messages[m.JOINT_COMMANDS_TOPIC]
    stamped = zip(stamps[m.JOINT_COMMANDS_TOPIC], commands, strict=True)
    answers = [t for t, msg in stamped if msg.name]
    assert len(answers) < len(commands)  # bringup's release of tick 0: no joints, stamp 0
    assert answers == ticks[: len(answers)] and len(answers) >= len(ticks) - 1
    updates = stamps[m.PENDULUM_STATE_TOPIC]
    assert updates == list(range(0, updates[-1] + 1, UPDATE_NS))
    assert updates[-1] >= DURATION_S * 1e9 - UPDATE_NS
    counts = _exit_counts(stderr)
    for topic, node in PIPELINE_TOPICS.items():  # one per update, as many as were sent
        assert stamps[topic] == updates, topic
        if node != "wbc_node":
            assert counts[node] == len(updates), (topic, node, counts)
    assert counts["wbc_node"] == len(answers)  # the ticks it answered
    assert stamps[m.STANCE_TOPIC] == [0]
    metadata_counts = json.loads((bag.parent / "summary.json").read_text())["bag"]
    for topic, topic_stamps in stamps.items():
        assert metadata_counts["message_counts"][topic] == len(topic_stamps), topic
