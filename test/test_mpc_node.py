"""mpc_node as a separate process, over DDS, against an in-process IsMpc.

Each test starts the real node (the console script, with the robot's params file) and talks
to it from an rclpy node of the test process. Isolation: a ROS domain of this test run, so no
other graph on the machine is seen, and UDP-only Fast DDS transport, so that no
shared-memory files are made (a killed process would leave them in /dev/shm). Do not add
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: rmw_fastrtps then sets up its own transports,
shared memory included, and ignores ``FASTDDS_BUILTIN_TRANSPORTS``. Every process is ended by
its pid in the fixture that started it.
"""

import importlib.metadata
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
from node_graph import process_launcher
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.config import load_robot_config, robot_config_path
from closedloop_walking.core.ismpc import IsMpc, MpcState
from closedloop_walking.core.zmp_dynamics import ZmpModel
from closedloop_walking.nodes import messages as m
from closedloop_walking.pendulum.gait import stance_at, velocity_plan

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = robot_config_path("jvrc1")
ROBOT = load_robot_config("jvrc1")
CONSOLE_SCRIPT = Path(sys.executable).with_name("mpc_node")
DT_NS = 50_000_000  # Δt of Table II
TIMEOUT_S = 10.0
SOLVER_AGREEMENT = 1e-9
"""How closely two processes agree on one IS-MPC update. Their inputs are bit-identical (see
test_messages), but proxsuite's AVX-512 build returns solutions of the very same QP that
differ by up to ~1e-10 depending on where its buffers happen to be allocated (seen here:
0 in some runs, 5e-11 in others); 1e-9 is the solver's stopping tolerance ``eps_abs``."""


def walking_plan():
    l_m = ROBOT.steps.lateral_offset_m
    steps = ROBOT.steps
    return velocity_plan(
        stance_at(0.0, 0.0, 0.0, l_m),
        0.3,
        0.2,
        0.0,
        0.0,
        4,
        steps.nominal_single_support_s,
        steps.nominal_double_support_s,
        l_m,
    )


def in_process_mpc() -> IsMpc:
    r = ROBOT
    model = ZmpModel(r.zmp_model.lambda_per_s, r.zmp_model.delay_s)
    return IsMpc(r.mpc, r.omega_per_s, model, r.feet, r.steps)


def node_command(params_file: Path, use_sim_time: bool = False) -> list[str]:
    """The installed console script; ``python -m`` while setup.py does not declare it."""
    if CONSOLE_SCRIPT.exists():
        executable = [str(CONSOLE_SCRIPT)]
    else:
        executable = [sys.executable, "-m", "closedloop_walking.nodes.mpc_node"]
    return executable + [
        "--ros-args",
        "--params-file",
        str(params_file),
        "-p",
        f"use_sim_time:={str(use_sim_time).lower()}",
    ]


def shared_memory_mappings(pid: int) -> list[str]:
    """Fast DDS shared-memory segments mapped by process ``pid`` (Linux)."""
    maps = Path(f"/proc/{pid}/maps").read_text(encoding="utf-8").splitlines()
    return [line for line in maps if "/dev/shm/fastrtps" in line]


# --- fixtures -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    """Environment of this test run's graph, applied to the test process and its children."""
    settings = {
        "ROS_DOMAIN_ID": str(1 + os.getpid() % 100),
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
        "RCUTILS_COLORIZED_OUTPUT": "0",
        "ROS_LOG_DIR": str(tmp_path_factory.mktemp("ros_log")),
    }
    with pytest.MonkeyPatch.context() as patch:
        for key, value in settings.items():
            patch.setenv(key, value)
        yield dict(os.environ)


@pytest.fixture
def launch(dds_env, tmp_path):
    """Factory starting ``mpc_node`` processes; each one is killed by pid at the end."""
    starter = process_launcher(dds_env, tmp_path, REPO_ROOT, TIMEOUT_S)
    start = next(starter)
    yield lambda params_file=ROBOT_FILE, use_sim_time=False: start(
        node_command(params_file, use_sim_time)
    )
    next(starter, None)


class Harness:
    """The test's side of the graph: publishes plans and states, records the node's outputs."""

    def __init__(self):
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = Node(
            "mpc_node_test",
            context=self.context,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        node = self.node
        self.state_pub = node.create_publisher(JointState, m.PENDULUM_STATE_TOPIC, m.STATE_QOS)
        self.plan_pub = node.create_publisher(JointTrajectory, m.FOOTSTEPS_TOPIC, m.PLAN_QOS)
        self.references: dict[int, np.ndarray] = {}
        self.predictions: dict[int, m.MpcPrediction] = {}
        self.optimized: dict[int, object] = {}
        self.diagnostics: list[dict[str, str]] = []
        self.diagnostics_stamps_ns: list[int] = []
        self.subscriptions = [
            node.create_subscription(
                PointStamped, m.ZMP_REFERENCE_TOPIC, self._on_reference, m.OUTPUT_QOS
            ),
            node.create_subscription(
                JointTrajectory, m.PREDICTION_TOPIC, self._on_prediction, m.OUTPUT_QOS
            ),
            node.create_subscription(
                JointTrajectory, m.OPTIMIZED_FOOTSTEPS_TOPIC, self._on_optimized, m.PLAN_QOS
            ),
            node.create_subscription(
                DiagnosticArray, m.DIAGNOSTICS_TOPIC, self._on_diagnostics, m.OUTPUT_QOS
            ),
        ]

    def _on_reference(self, msg):
        stamp_ns, xy = m.zmp_reference_from_msg(msg)
        assert stamp_ns not in self.references, "two references for one state"
        self.references[stamp_ns] = xy

    def _on_prediction(self, msg):
        prediction = m.prediction_from_msg(msg)
        self.predictions[prediction.stamp_ns] = prediction

    def _on_optimized(self, msg):
        self.optimized[m.time_from_msg(msg.header.stamp)] = m.plan_from_msg(msg)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith("mpc_node"):
                values = {kv.key: kv.value for kv in status.values}
                self.diagnostics.append(
                    {**values, "level": status.level, "message": status.message}
                )
                self.diagnostics_stamps_ns.append(m.time_from_msg(msg.header.stamp))

    def spin_until(self, condition, what: str, timeout_s: float = TIMEOUT_S) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, duration_s: float) -> None:
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_for_graph(self) -> None:
        """Until every endpoint pair is matched, plus a margin for the other side's match
        (a volatile sample sent before a reader matched is lost)."""
        pubs = (self.state_pub, self.plan_pub)
        self.spin_until(
            lambda: (
                all(p.get_subscription_count() >= 1 for p in pubs)
                and all(s.get_publisher_count() >= 1 for s in self.subscriptions)
            ),
            "the mpc_node endpoints to match",
        )
        self.spin_for(0.2)

    def send_plan(self, plan) -> None:
        """Publish the plan and wait until the node's diagnostics say it has one."""
        self.plan_pub.publish(m.plan_to_msg(plan, stamp_ns=0))
        self.spin_until(
            lambda: bool(self.diagnostics) and self.diagnostics[-1]["has_plan"] == "True",
            "the node to report the plan",
        )

    def exchange(self, state: MpcState) -> np.ndarray:
        """Send one state, return the reference stamped with it (the node sends it last)."""
        stamp_ns = m.nanoseconds_from_seconds(state.t_s)
        self.state_pub.publish(m.mpc_state_to_msg(state))
        self.spin_until(lambda: stamp_ns in self.references, f"the reference at {stamp_ns} ns")
        return self.references[stamp_ns]

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def harness(dds_env):
    h = Harness()
    yield h
    h.close()


# --- tests ----------------------------------------------------------------------------------


def test_console_script_is_declared():
    """setup.py must declare it: ``ros2 run closedloop_walking mpc_node`` needs it."""
    scripts = importlib.metadata.entry_points(group="console_scripts")
    declared = {script.name: script.value for script in scripts}
    assert declared.get("mpc_node") == "closedloop_walking.nodes.mpc_node:main"


def model_closed_loop_states(mpc: IsMpc, plan, n: int):
    """States of a closed loop on the MPC's own model, with a push at the 12th update.

    Yields each state and then receives the node's reference, which becomes the command.
    """
    com = np.zeros(2)
    velocity = np.zeros(2)
    zmp = np.zeros(2)
    command = np.zeros(2)
    for k in range(n):
        state = MpcState(k * DT_NS / 1e9, com, velocity, zmp, command)
        solution = mpc.solve(state, plan)
        reference = yield state, solution
        command = reference
        com, velocity, zmp = solution.next_state
        if k == 11:
            velocity = velocity + np.array([0.08, -0.05])  # an impulse at the CoM


def test_outputs_equal_the_in_process_mpc(launch, harness):
    process = launch()
    harness.wait_for_graph()
    plan = walking_plan()
    harness.send_plan(plan)
    mpc = in_process_mpc()
    loop = model_closed_loop_states(mpc, plan, n=26)  # 1.3 s: standing, DS, SS, push
    state, expected = next(loop)
    worst = 0.0
    optimized_updates = 0
    while True:
        stamp_ns = m.nanoseconds_from_seconds(state.t_s)
        reference = harness.exchange(state)
        harness.spin_until(
            lambda s=stamp_ns: s in harness.predictions and s in harness.optimized,
            "the prediction and optimized plan",
        )
        prediction = harness.predictions[stamp_ns]
        want = m.prediction_from_solution(expected)
        assert prediction.sample_offsets_ns == want.sample_offsets_ns
        got_plan = harness.optimized[stamp_ns]
        assert got_plan.stance == expected.plan.stance
        assert [(s.foot, s.t_ds_s, s.t_s_s) for s in got_plan.steps] == [
            (s.foot, s.t_ds_s, s.t_s_s) for s in expected.plan.steps
        ]
        errors = [
            reference - expected.zmp_reference_xy_m,
            prediction.zmp_xy_m - expected.zmp_xy_m,
            prediction.com_xy_m - expected.com_xy_m,
            prediction.dcm_xy_m - expected.dcm_xy_m,
            got_plan.points_xy() - expected.plan.points_xy(),
            got_plan.points_yaw() - expected.plan.points_yaw(),
        ]
        worst = max([worst] + [float(np.max(np.abs(e))) for e in errors])
        assert worst <= SOLVER_AGREEMENT, f"t = {state.t_s:.3f} s: node and in-process differ"
        optimized_updates += bool(expected.optimized_steps)
        try:
            state, expected = loop.send(reference)
        except StopIteration:
            break
    assert optimized_updates >= 10  # the plan's steps were decision variables
    assert shared_memory_mappings(process.process.pid) == []  # nothing left if it is killed
    assert shared_memory_mappings(os.getpid()) == []
    assert harness.diagnostics[-1]["failures"] == "0"
    assert process.process.poll() is None


def test_nan_state_holds_the_last_reference_and_counts(launch, harness):
    process = launch()
    harness.wait_for_graph()
    harness.send_plan(walking_plan())
    mpc = in_process_mpc()
    loop = model_closed_loop_states(mpc, walking_plan(), n=3)
    state, _ = next(loop)
    reference = harness.exchange(state)
    state, _ = loop.send(reference)
    last_valid = harness.exchange(state)
    before = int(harness.diagnostics[-1]["invalid_state"])
    bad = MpcState(0.3, np.array([math.nan, 0.0]), np.zeros(2), np.zeros(2), last_valid)
    held = harness.exchange(bad)
    assert np.array_equal(held, last_valid)
    bad_ns = m.nanoseconds_from_seconds(bad.t_s)
    harness.spin_until(
        lambda: int(harness.diagnostics[-1]["invalid_state"]) == before + 1,
        "the invalid-state counter to increment",
    )
    report = harness.diagnostics[-1]
    assert int(report["failures"]) == before + 1
    assert report["level"] == DiagnosticStatus.WARN and "not finite" in report["message"]
    harness.spin_for(0.2)
    assert bad_ns not in harness.predictions and bad_ns not in harness.optimized
    assert all(np.all(np.isfinite(xy)) for xy in harness.references.values())
    assert process.stderr().count("failed (invalid_state)") == 1
    assert process.process.poll() is None  # still running


def test_waits_for_a_plan_and_logs_it_once(launch, harness):
    process = launch()
    harness.wait_for_graph()
    for k in range(3):
        harness.state_pub.publish(
            m.mpc_state_to_msg(MpcState(k * 0.05, *(np.zeros(2) for _ in range(4))))
        )
        harness.spin_for(0.1)
    process.wait_for_log("no plan yet", TIMEOUT_S)
    assert harness.references == {}
    assert process.stderr().count("no plan yet") == 1
    harness.send_plan(walking_plan())
    state = MpcState(0.15, *(np.zeros(2) for _ in range(4)))
    assert np.all(np.isfinite(harness.exchange(state)))


def test_use_sim_time_puts_the_node_on_the_clock_topic(launch, harness):
    launch(use_sim_time=True)
    clock_pub = harness.node.create_publisher(Clock, "/clock", 10)
    harness.wait_for_graph()
    start_ns = sim_ns = 1_000 * 10**9  # far from the wall clock's 1.7e18 ns
    deadline = time.monotonic() + TIMEOUT_S
    while not harness.diagnostics_stamps_ns:  # its timer and stamps follow /clock
        assert time.monotonic() < deadline, "no diagnostics on sim time"
        sim_ns += 100_000_000
        clock_pub.publish(Clock(clock=m.time_to_msg(sim_ns)))
        harness.spin_for(0.01)
    assert start_ns < harness.diagnostics_stamps_ns[0] <= sim_ns


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("mass_kg:", "mass_kgg:"), "body.mass_kgg"),  # a mistyped key
        (("mass_kg: 62.4", "mass_kg: heavy"), "body.mass_kg"),  # a mistyped value
    ],
)
def test_bad_parameter_file_exits_with_one_line(edit, key, dds_env, tmp_path):
    text = ROBOT_FILE.read_text(encoding="utf-8")
    assert edit[0] in text
    bad = tmp_path / "jvrc1_bad.yaml"
    bad.write_text(text.replace(edit[0], edit[1]), encoding="utf-8")
    process = subprocess.Popen(
        node_command(bad),
        cwd=REPO_ROOT,
        env=dds_env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        stdout, stderr = process.communicate(timeout=TIMEOUT_S)
    finally:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode != 0
    lines = [line for line in (stdout + stderr).splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert key in lines[0] and bad.name in lines[0]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_ends_the_node_cleanly(sig, launch):
    process = launch()
    process.wait_for_log("ready", TIMEOUT_S)
    os.kill(process.process.pid, sig)
    assert process.process.wait(timeout=TIMEOUT_S) == 0, process.stderr()
    assert "Traceback" not in process.stderr()
