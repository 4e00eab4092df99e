"""sim_bridge_node as a process with JVRC-1's YAML, talked to over DDS from this process.

Each test starts the node (the console script, ``--params-file config/robots/jvrc1.yaml``)
and an rclpy node of the test process that records every topic and sends commands and
pushes. What is checked: the topics at their configured sim-time rates, the streams equal bit
for bit to an in-process :class:`Simulator` given the same commands and push, lockstep (no
tick without a command, one tick per command, the timeout path), a burst of malformed
commands and pushes (refused, counted, the last valid command held, the node alive), a push
that moves the base, bad parameters and signals. Isolation as in test_recorder_node (this
run's ROS domain, UDP-only Fast DDS); every process is ended by its pid.
"""

import importlib.metadata
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dds_isolation import dds_settings
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from node_graph import GraphClient, process_launcher
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool

from closedloop_walking.core.config import ConfigError, load_robot_config, robot_config_path
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.nodes import messages as m
from sim_bridge.disturbances import Push
from sim_bridge.sim_bridge_node import (
    NODE_PARAMETERS,
    check_push_bounds,
    push_from_msg,
    push_to_msg,
    settings_from_parameters,
)
from sim_bridge.simulator import Simulator

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = robot_config_path("jvrc1")
ROBOT = load_robot_config("jvrc1")
CONSOLE_SCRIPT = Path(sys.executable).with_name("sim_bridge_node")
TIMEOUT_S = 20.0
TICK_NS = 5_000_000  # JVRC-1's whole-body period δ (force_control.wbc_period_s)
SIM = Simulator(ROBOT)  # joint names, half-sitting and limits, as the node sees them
NAMES = SIM.joint_names
TOPICS = {
    m.CLOCK_TOPIC: Clock,
    m.JOINT_STATES_TOPIC: JointState,
    m.FOOT_WRENCH_TOPICS[0]: WrenchStamped,
    m.FOOT_WRENCH_TOPICS[1]: WrenchStamped,
    m.IMU_TOPIC: Imu,
    m.ODOM_TOPIC: Odometry,
}


def over_the_wire(msg):
    """The message as a subscriber gets it: CDR bytes, then a new message object."""
    return deserialize_message(serialize_message(msg), type(msg))


def stamp_of(msg) -> int:
    return m.clock_from_msg(msg) if isinstance(msg, Clock) else m.time_from_msg(msg.header.stamp)


def node_command(*parameters: str) -> list[str]:
    if CONSOLE_SCRIPT.exists():
        executable = [str(CONSOLE_SCRIPT)]
    else:
        executable = [sys.executable, "-m", "sim_bridge.sim_bridge_node"]
    options = [a for p in parameters for a in ("-p", p)]
    return [*executable, "--ros-args", "--params-file", str(ROBOT_FILE), *options]


# --- fixtures -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    settings = dds_settings(190, tmp_path_factory.mktemp("ros_log"))
    with pytest.MonkeyPatch.context() as patch:
        for key, value in settings.items():
            patch.setenv(key, value)
        yield dict(os.environ)


@pytest.fixture
def launch(dds_env, tmp_path):
    """Factory starting ``sim_bridge_node`` with ``-p`` parameters; killed by pid at the end."""
    launcher = process_launcher(dds_env, tmp_path, REPO_ROOT, TIMEOUT_S)
    start = next(launcher)
    yield lambda *parameters: start(node_command(*parameters))
    next(launcher, None)


class Harness(GraphClient):
    """The test's side: records every topic of the node, sends commands and pushes.

    With ``echo``, every ``/joint_states`` is answered by the half-sitting command stamped
    with its stamp (a trivial controller)."""

    def __init__(self, echo: bool = False):
        super().__init__("sim_bridge_test", TIMEOUT_S)
        self.echo = echo
        self.received: dict[str, list] = {topic: [] for topic in TOPICS}
        self.diagnostics: list[dict[str, str]] = []
        qos = m.OUTPUT_QOS
        self.command_pub = self.node.create_publisher(JointState, m.JOINT_COMMANDS_TOPIC, qos)
        self.push_pub = self.node.create_publisher(WrenchStamped, m.PUSH_TOPIC, qos)
        self.subscriptions = [
            self.node.create_subscription(kind, topic, self._receiver(topic), qos)
            for topic, kind in TOPICS.items()
        ]
        self.subscriptions.append(
            self.node.create_subscription(
                DiagnosticArray, m.DIAGNOSTICS_TOPIC, self._on_diagnostics, qos
            )
        )

    def _receiver(self, topic: str):
        def receive(msg):
            self.received[topic].append(msg)
            if self.echo and topic == m.JOINT_STATES_TOPIC:
                self.send(SIM.half_sitting, stamp_of(msg))

        return receive

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith("sim_bridge_node"):
                self.diagnostics.append({kv.key: kv.value for kv in status.values})

    def send(self, positions, stamp_ns: int, names=NAMES) -> None:
        self.command_pub.publish(m.joint_command_to_msg(names, positions, stamp_ns))

    def stamps(self, topic: str) -> list[int]:
        return [stamp_of(msg) for msg in self.received[topic]]

    def last_stamp(self) -> int:
        return stamp_of(self.received[m.JOINT_STATES_TOPIC][-1])

    def counter(self, key: str) -> int:
        return int(self.diagnostics[-1][key]) if self.diagnostics else 0

    def wait_for_graph(self) -> None:
        publishers = (self.command_pub, self.push_pub)
        self.wait_for_matches(publishers, self.subscriptions, "the sim_bridge_node endpoints")

    def wait_for_tick(self) -> int:
        """The stamp of the first ``/joint_states`` (after a timeout if t = 0 was missed)."""
        self.spin_until(lambda: self.received[m.JOINT_STATES_TOPIC], "a first /joint_states")
        return self.last_stamp()


@pytest.fixture
def harness(dds_env):
    made = []

    def make(echo: bool = False) -> Harness:
        made.append(Harness(echo))
        return made[-1]

    yield make
    for h in made:
        h.close()


# --- tests ----------------------------------------------------------------------------------


def test_console_script_is_declared():
    scripts = importlib.metadata.entry_points(group="console_scripts")
    declared = {script.name: script.value for script in scripts}
    assert declared.get("sim_bridge_node") == "sim_bridge.sim_bridge_node:main"


PUSH = Push("PELVIS_S", 1.0, 0.1, (0.0, 100.0, 0.0))  # 10 N s to the left at t = 1 s
PERIODS_NS = {  # as launched below; 0 = every tick
    m.CLOCK_TOPIC: TICK_NS,
    m.JOINT_STATES_TOPIC: TICK_NS,
    m.FOOT_WRENCH_TOPICS[0]: TICK_NS,
    m.FOOT_WRENCH_TOPICS[1]: TICK_NS,
    m.IMU_TOPIC: 2 * TICK_NS,
    m.ODOM_TOPIC: 4 * TICK_NS,
}


def expected_messages(until_ns: int) -> dict[str, dict[int, object]]:
    """Every message the node should send, from an in-process simulator: half-sitting held,
    the same push; keyed by topic and stamp."""
    sim = Simulator(ROBOT)
    sim.schedule_push(PUSH)
    expected: dict[str, dict[int, object]] = {topic: {} for topic in TOPICS}
    observation = sim.observe()
    while observation.time_ns <= until_ns:
        t = observation.time_ns
        expected[m.CLOCK_TOPIC][t] = m.clock_to_msg(t)
        joints = sim.readings(observation).joints
        expected[m.JOINT_STATES_TOPIC][t] = m.joint_state_to_msg(t, joints)
        for topic, foot, frame in zip(
            m.FOOT_WRENCH_TOPICS, observation.feet, m.SOLE_FRAMES, strict=True
        ):
            expected[topic][t] = m.wrench_to_msg(foot.force_n, foot.torque_nm, t, frame)
        expected[m.IMU_TOPIC][t] = m.imu_to_msg(observation.imu, t, ROBOT.model.imu_body)
        expected[m.ODOM_TOPIC][t] = m.odometry_to_msg(observation.base, t)
        observation = sim.step(SIM.half_sitting)
    return expected


def test_lockstep_echo_publishes_every_topic_at_its_rate_like_the_in_process_simulator(
    launch, harness
):
    process = launch("command_timeout_s:=0.5", "imu_period_s:=0.01", "odom_period_s:=0.02")
    h = harness(echo=True)
    h.wait_for_graph()
    h.push_pub.publish(push_to_msg(PUSH))  # stamped 1 s: applied then, whenever it arrives
    h.wait_for_tick()
    start_ns, wall_start = h.last_stamp(), time.monotonic()
    end_ns = 1_600_000_000
    h.spin_until(lambda: h.last_stamp() >= end_ns, "1.6 s of sim time")
    ticks_per_s = (h.last_stamp() - start_ns) / TICK_NS / (time.monotonic() - wall_start)
    print(f"lockstep with a command echo over DDS: {ticks_per_s:.0f} ticks per wall second")
    h.spin_for(0.1)

    # Rates: the stamps of one sim second [0.5 s, 1.5 s) are exactly the grid of each period.
    for topic, period_ns in PERIODS_NS.items():
        window = [s for s in h.stamps(topic) if 500_000_000 <= s < 1_500_000_000]
        assert window == list(range(500_000_000, 1_500_000_000, period_ns)), topic
        assert len(window) == 1e9 / period_ns  # 200, 100 or 50 per sim second

    # Content: bit for bit the in-process simulation (same commands, same push).
    expected = expected_messages(end_ns)
    for topic in TOPICS:
        received = [msg for msg in h.received[topic] if stamp_of(msg) <= end_ns]
        assert len(received) >= 1.5e9 / PERIODS_NS[topic]  # from 0.1 s or less to 1.6 s
        for msg in received:
            assert msg == expected[topic][stamp_of(msg)], f"{topic} at {stamp_of(msg)} ns"

    # The push moved the base to the left (odom twist in base_link; the base faces +x).
    odom = {stamp_of(msg): msg.twist.twist.linear.y for msg in h.received[m.ODOM_TOPIC]}
    before = [v for t, v in odom.items() if 500_000_000 <= t <= 1_000_000_000]
    during = [v for t, v in odom.items() if 1_000_000_000 < t <= 1_150_000_000]
    assert max(map(abs, before)) < 0.005 and max(during) > 0.05

    # Physics in the messages: both soles carry the weight, upright IMU with +g up.
    wrench = h.received[m.FOOT_WRENCH_TOPICS[0]][-1], h.received[m.FOOT_WRENCH_TOPICS[1]][-1]
    assert [w.header.frame_id for w in wrench] == ["left_sole", "right_sole"]
    total_fz = sum(w.wrench.force.z for w in wrench)
    assert total_fz == pytest.approx(SIM.mass_kg * 9.81, rel=0.2)
    imu = [msg for msg in h.received[m.IMU_TOPIC] if 500_000_000 <= stamp_of(msg) < 1e9]
    assert min(msg.orientation.w for msg in imu) > 0.99  # (x, y, z, w): upright is w = 1
    upward = sum(msg.linear_acceleration.z for msg in imu) / len(imu)
    assert upward == pytest.approx(9.81, rel=0.02)

    h.spin_until(lambda: h.diagnostics and h.counter("pushes") == 1, "the push in diagnostics")
    assert h.counter("rejected_commands") == 0 and h.diagnostics[-1]["mujoco_warnings"] == ""
    assert process.process.poll() is None


def test_lockstep_holds_until_a_command_and_times_out_with_a_report(launch, harness):
    timeout_s = 1.5
    process = launch(f"command_timeout_s:={timeout_s}", "diagnostics_period_s:=0.2")
    h = harness()
    h.wait_for_graph()
    t_ns = h.wait_for_tick()
    clocks = len(h.received[m.CLOCK_TOPIC])
    h.spin_for(0.6)  # well within the timeout: nothing moves
    assert h.last_stamp() == t_ns and len(h.received[m.CLOCK_TOPIC]) == clocks

    for k in range(5):  # one tick per command answering the current tick
        h.send(SIM.half_sitting, t_ns)
        h.spin_until(lambda s=t_ns: h.last_stamp() > s, "the next tick")
        assert h.last_stamp() == t_ns + TICK_NS, f"command {k}"
        t_ns = h.last_stamp()
    h.send(SIM.half_sitting, 0)  # unstamped: releases one tick too
    h.spin_until(lambda: h.last_stamp() > t_ns, "the tick after an unstamped command")
    t_ns = h.last_stamp()
    h.send(SIM.half_sitting, t_ns - TICK_NS)  # late: taken, but releases nothing
    bad = SIM.half_sitting
    bad[NAMES.index("R_KNEE")] = math.nan  # refused: releases nothing
    h.send(bad, t_ns)
    h.spin_until(lambda: h.counter("non_finite") == 1, "the refused command counted")
    h.spin_for(0.3)
    assert h.last_stamp() == t_ns
    assert h.counter("late_commands") == 1 and h.counter("commands") == 7
    assert h.counter("ticks") == h.counter("timeouts") + 6

    timeouts = h.counter("timeouts")
    h.spin_until(lambda: h.last_stamp() > t_ns, "the timeout tick", timeout_s=2 * timeout_s)
    assert h.last_stamp() == t_ns + TICK_NS  # held the command and advanced one tick
    h.spin_until(lambda: h.counter("timeouts") == timeouts + 1, "the timeout in diagnostics")
    assert h.diagnostics[-1]["last_problem"].startswith(f"no command for t = {t_ns / 1e9:.3f} s")
    assert f"no command for t = {t_ns / 1e9:.3f} s within 1.5 s" in process.stderr()
    assert process.process.poll() is None


def test_the_release_publishes_tick_0_and_its_late_copies_step_nothing(launch, harness):
    """``wait_for_release``: nothing until the release (no joints, stamp 0), then tick 0; a
    copy of the release arriving after tick 0 commands nothing and steps nothing (the old
    release was the half-sitting command stamped -1 ns, a stamp rclpy refuses)."""
    launch("wait_for_release:=true", "min_readers:=1", "command_timeout_s:=5.0",
           "diagnostics_period_s:=0.2")  # fmt: skip
    h = harness()
    h.wait_for_graph()
    h.spin_for(0.5)
    assert h.received[m.JOINT_STATES_TOPIC] == []  # waiting for the release
    release = m.release_to_msg()
    assert m.time_from_msg(release.header.stamp) == 0 and m.is_release(release)
    h.command_pub.publish(release)
    assert h.wait_for_tick() == 0
    h.command_pub.publish(release)  # late copies: no tick, no command
    h.command_pub.publish(m.release_to_msg())
    h.spin_until(lambda: h.counter("releases") == 3, "the releases counted")
    h.spin_for(0.3)
    assert h.stamps(m.JOINT_STATES_TOPIC) == [0]
    assert h.counter("commands") == 0 and h.counter("rejected_commands") == 0
    h.send(SIM.half_sitting, 0)  # the answer to tick 0
    h.spin_until(lambda: h.last_stamp() == TICK_NS, "tick 1")


def test_only_the_runs_release_releases_and_a_hold_stops_the_timeout(launch, harness):
    """Issue 14 item 5, on the bridge: with a ``run_id`` a release of another run (another
    bringup in the graph) is ignored and counted; the run's own releases tick 0. While
    ``/sim/hold`` is true the lockstep timeout does not advance (a known restart); released,
    it does again."""
    timeout_s = 1.0
    launch("wait_for_release:=true", "min_readers:=1", f"command_timeout_s:={timeout_s}",
           "diagnostics_period_s:=0.2", "run_id:=run_a")  # fmt: skip
    h = harness()
    hold = h.node.create_publisher(Bool, m.HOLD_TOPIC, m.OUTPUT_QOS)
    h.wait_for_graph()
    h.wait_for_matches([hold], [], "sim/hold")
    h.command_pub.publish(m.release_to_msg("run_b"))
    h.command_pub.publish(m.release_to_msg())  # no run id
    h.spin_until(lambda: h.counter("foreign_releases") == 2, "the foreign releases counted")
    h.spin_for(0.3)
    assert h.received[m.JOINT_STATES_TOPIC] == [] and h.counter("releases") == 0
    assert h.diagnostics[-1]["run_id"] == "run_a"
    assert "ignored: this bridge is run run_a" in h.diagnostics[-1]["last_problem"]
    h.command_pub.publish(m.release_to_msg("run_a"))
    assert h.wait_for_tick() == 0
    hold.publish(Bool(data=True))
    h.spin_until(lambda: h.diagnostics[-1]["held"] == "True", "held")
    h.spin_for(3 * timeout_s)  # three timeouts long: sim time waits
    assert h.stamps(m.JOINT_STATES_TOPIC) == [0] and h.counter("timeouts") == 0
    hold.publish(Bool(data=False))
    h.spin_until(lambda: h.last_stamp() == TICK_NS, "the timeout tick", timeout_s=4 * timeout_s)
    h.spin_until(lambda: h.counter("timeouts") >= 1, "the timeout counted")


def test_a_second_clock_publisher_is_reported(launch, harness):
    """Another publisher of the bridge's clock (a stray simulator in the same domain and
    namespace): an ERROR line, WARN diagnostics naming it, while it is there."""
    process = launch("diagnostics_period_s:=0.2")
    h = harness()
    h.wait_for_graph()
    stray = h.node.create_publisher(Clock, m.CLOCK_TOPIC, m.OUTPUT_QOS)
    h.spin_until(lambda: h.diagnostics and h.diagnostics[-1]["other_clock_publishers"],
                 "the other clock in diagnostics")  # fmt: skip
    assert h.diagnostics[-1]["other_clock_publishers"] == "/sim_bridge_test"
    process.wait_for_log("other publisher(s) of /clock (nodes /sim_bridge_test)", TIMEOUT_S)
    h.node.destroy_publisher(stray)
    h.spin_until(lambda: not h.diagnostics[-1]["other_clock_publishers"], "the stray gone")


def malformed_commands():
    """(kind, names, positions): each would move L_ELBOW_P to -0.1 rad if it were taken."""
    command = SIM.half_sitting
    command[NAMES.index("L_ELBOW_P")] = -0.1
    names = list(NAMES)
    knee = NAMES.index("R_KNEE")
    nan, out = command.copy(), command.copy()
    nan[knee], out[knee] = math.nan, -0.5  # R_KNEE's range is [0, 2.618] rad
    return [
        ("non_finite", names, nan),
        ("bad_names", [*names[:-1], "NO_SUCH_JOINT"], command),
        ("bad_names", [*names[:-1], names[0]], command),  # a name twice
        ("wrong_count", names, command[:-1]),  # fewer positions than names
        ("wrong_count", names[1:], command[1:]),  # a joint missing
        ("out_of_range", names, out),
    ]


def test_free_running_survives_malformed_commands_and_pushes_holding_the_last_valid_command(
    launch, harness
):
    process = launch("lockstep:=false", "real_time_factor:=1.0")
    h = harness()
    h.wait_for_graph()
    elbow = NAMES.index("L_ELBOW_P")

    def elbow_rad() -> float:
        return h.received[m.JOINT_STATES_TOPIC][-1].position[elbow]

    valid = SIM.half_sitting
    valid[elbow] = -1.0
    h.wait_for_tick()
    h.send(valid, 0)
    h.spin_until(lambda: abs(elbow_rad() + 1.0) < 0.01, "the elbow at the valid command")
    burst = malformed_commands()
    for _, names, positions in burst:
        h.send(positions, 0, names)
    h.push_pub.publish(push_to_msg(Push("NO_SUCH_BODY", 0.0, 0.1, (10.0, 0.0, 0.0))))
    bad_pushes = [push_to_msg(Push("PELVIS_S", 0.0, 0.1, (10.0, 0.0, 0.0))) for _ in range(3)]
    bad_pushes[0].wrench.force.x = math.nan
    bad_pushes[1].wrench.torque.z = math.inf
    bad_pushes[2].wrench.force.x = 1e12  # once accepted: MuJoCo's accelerations blew up
    for push in bad_pushes:
        h.push_pub.publish(push)
    t_ns = h.last_stamp()
    h.spin_until(
        lambda: h.counter("rejected_commands") == len(burst) and h.counter("rejected_pushes") == 4,
        "every refusal in the diagnostics",
    )
    h.spin_until(lambda: h.last_stamp() >= t_ns + 300_000_000, "0.3 s more of sim time")
    after = [
        msg.position[elbow] for msg in h.received[m.JOINT_STATES_TOPIC] if stamp_of(msg) > t_ns
    ]
    assert max(abs(q + 1.0) for q in after) < 0.01  # the valid command was held throughout
    for kind in ("non_finite", "bad_names", "wrong_count", "out_of_range"):
        assert h.counter(kind) == sum(k == kind for k, _, _ in burst), kind
    assert h.counter("commands") == 1 and h.counter("timeouts") == 0
    log = process.stderr()
    lines = [line for line in log.splitlines() if f"{m.JOINT_COMMANDS_TOPIC} rejected" in line]
    assert 1 <= len(lines) < len(burst)  # throttled
    assert "no body 'NO_SUCH_BODY'" in log and "Traceback" not in log
    assert h.counter("pushes") == 0 and not h.diagnostics[-1]["mujoco_warnings"]
    assert process.process.poll() is None


def test_push_round_trip_is_exact_and_refuses_nan_or_no_body():
    push = Push("PELVIS_S", 1.25, 0.1, (40.0, -3.5, 0.0), (0.0, 1e-3, 2.0))
    msg = over_the_wire(push_to_msg(push))
    assert (msg.header.frame_id, m.time_from_msg(msg.header.stamp)) == ("PELVIS_S", 1_250_000_000)
    assert push_from_msg(msg, 0.1) == push
    msg.wrench.force.y = math.nan
    with pytest.raises(InvalidInputError, match="not finite"):
        push_from_msg(msg, 0.1)
    msg.wrench.force.y, msg.header.frame_id = 0.0, ""
    with pytest.raises(InvalidInputError, match="body name is empty"):
        push_from_msg(msg, 0.1)


def test_pushes_beyond_the_bounds_are_refused_naming_the_bound():
    defaults = {name: default for name, (default, _) in NODE_PARAMETERS.items()}
    settings = settings_from_parameters(defaults)
    assert (settings.push_max_force_n, settings.push_max_torque_nm) == (5000.0, 1000.0)
    check_push_bounds(Push("PELVIS_S", 0.0, 0.1, (3000.0, 4000.0, 0.0)), settings)  # |F| = 5000
    check_push_bounds(Push("PELVIS_S", 0.0, 0.1, torque_nm=(0.0, 0.0, -1000.0)), settings)
    with pytest.raises(InvalidInputError, match="force.* above push_max_force_n = 5000 N"):
        check_push_bounds(Push("PELVIS_S", 0.0, 0.1, (3000.0, 4000.0, 1.0)), settings)
    with pytest.raises(InvalidInputError, match="torque.* above push_max_torque_nm = 1000 N m"):
        check_push_bounds(Push("PELVIS_S", 0.0, 0.1, torque_nm=(0.0, 1000.5, 0.0)), settings)
    tight = settings_from_parameters(defaults | {"push_max_force_n": 50.0})
    with pytest.raises(InvalidInputError, match="push_max_force_n = 50 N"):
        check_push_bounds(Push("PELVIS_S", 0.0, 0.1, (0.0, 60.0, 0.0)), tight)
    with pytest.raises(ConfigError, match="push_max_torque_nm"):
        settings_from_parameters(defaults | {"push_max_torque_nm": 0.0})


@pytest.mark.parametrize(
    ("parameter", "key"),
    [
        ("terrain.kind:=lava", "terrain"),
        ("seed:=1.5", "seed: expected a int"),
        ("odom_period_s:=0.007", "odom_period_s"),
    ],
)
def test_bad_parameter_exits_with_one_line(parameter, key, dds_env):
    process = subprocess.run(
        node_command(parameter),
        cwd=REPO_ROOT,
        env=dds_env,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert process.returncode == 1
    lines = [line for line in (process.stdout + process.stderr).splitlines() if line.strip()]
    assert len(lines) == 1 and key in lines[0] and "jvrc1.yaml" in lines[0], lines


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_ends_the_node_cleanly(sig, launch):
    process = launch()
    process.wait_for_log("ready", TIMEOUT_S)
    os.kill(process.process.pid, sig)
    assert process.process.wait(timeout=TIMEOUT_S) == 0, process.stderr()
    assert "Traceback" not in process.stderr() and "stopped at t = " in process.stderr()
