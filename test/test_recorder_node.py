"""recorder_node as a process, recording another process over DDS; read back with rosbags.

The publisher is this file run as a script (``python test_recorder_node.py publish OUT``): a
transient-local footstep plan published once before the recorder can have subscribed, then
``/clock``, a 30-joint JointState at 250 Hz and a Twist at 25 Hz, for 3 s of sim time. It
notes, per topic, the first message it published after the recorder's subscription had
matched: that is where the discovery window ends, and every message from there on must be in
the bag. Discovery here usually takes ~0.1 s but sometimes ~3 s (Fast DDS's participant
announcement period, when the machine is busy), so the publisher goes on until 1 s after
the last match. Isolation as in test_mpc_node: this run's own ROS domain, UDP-only Fast DDS
(no shared-memory files), every process ended by its pid.
"""

import itertools
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from dds_isolation import dds_settings
from geometry_msgs.msg import Twist, Vector3
from mcap.reader import make_reader
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from closedloop_walking import bag
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes import recorder_node as rec

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
CONSOLE_SCRIPT = Path(sys.executable).with_name("recorder_node")
TIMEOUT_S = 30.0
SIM_START_NS = 1_000 * 10**9  # far from the wall clock's 1.7e18 ns
STATE_PERIOD_NS = 4_000_000  # 250 Hz
STATES = 750  # 3 s, and as long as it takes for the recorder to match, plus AFTER
AFTER = 250  # 1 s
MAX_STATES = 5000  # 20 s
TWIST_EVERY = 10  # 25 Hz
JOINTS = [f"joint_{i:02d}" for i in range(30)]
LOG_TIME_SLACK_NS = 200_000_000
"""Sim-time log stamp of a state vs its own stamp: /clock and the state travel on two
subscriptions, so the recorder may see state k with the clock of a few ticks before."""

# --- the publisher process --------------------------------------------------------------------


def state(k: int) -> JointState:
    msg = JointState(name=JOINTS)
    msg.header.stamp = m.time_to_msg(SIM_START_NS + k * STATE_PERIOD_NS)
    msg.header.frame_id = "base_link"
    msg.position = [k + 1e-3 * i for i in range(len(JOINTS))]
    msg.velocity = [-k - 1e-3 * i for i in range(len(JOINTS))]
    return msg


def twist(j: int) -> Twist:
    return Twist(linear=Vector3(x=0.01 * j, y=-0.5, z=0.0), angular=Vector3(z=0.1))


def plan() -> JointTrajectory:
    point = JointTrajectoryPoint(positions=[0.0, 0.2, 0.09, 0.0, 0.2, 0.9])
    return JointTrajectory(joint_names=["foot", "x", "y", "yaw", "t_ds", "t_s"], points=[point])


def publish(out_path: str) -> None:
    rclpy.init()
    node = Node("bag_test_publisher", enable_rosout=False, start_parameter_services=False)
    depth = QoSProfile(depth=100)
    plan_pub = node.create_publisher(JointTrajectory, "/footsteps", m.PLAN_QOS)
    pubs = {
        "/clock": node.create_publisher(Clock, "/clock", depth),
        "/joint_states": node.create_publisher(JointState, "/joint_states", depth),
        "/cmd_vel": node.create_publisher(Twist, "/cmd_vel", depth),
    }
    plan_pub.publish(plan())  # before any subscriber: it reaches the bag only if latched
    counts = dict.fromkeys(pubs, 0)
    matched_at: dict[str, int] = {}
    wall_start_ns = time.time_ns()

    def send(topic: str, msg) -> None:
        if topic not in matched_at and pubs[topic].get_subscription_count() > 0:
            matched_at[topic] = counts[topic]
        pubs[topic].publish(msg)
        counts[topic] += 1

    next_s = time.monotonic()
    k = 0
    while k < STATES or len(matched_at) < len(pubs) or k < matched_at["/joint_states"] + AFTER:
        assert k < MAX_STATES, f"the recorder never matched: {matched_at}"
        send("/clock", Clock(clock=m.time_to_msg(SIM_START_NS + k * STATE_PERIOD_NS)))
        send("/joint_states", state(k))
        if k % TWIST_EVERY == 0:
            send("/cmd_vel", twist(k // TWIST_EVERY))
        k += 1
        next_s += STATE_PERIOD_NS / 1e9
        time.sleep(max(0.0, next_s - time.monotonic()))
    acked = all(p.wait_for_all_acked(Duration(seconds=5)) for p in [plan_pub, *pubs.values()])
    result = {
        "counts": counts,
        "matched_at": matched_at,
        "acked": acked,
        "wall_ns": [wall_start_ns, time.time_ns()],
    }
    Path(out_path).write_text(json.dumps(result), encoding="utf-8")
    node.destroy_node()
    rclpy.shutdown()


# --- helpers of the tests ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    return {**os.environ, **dds_settings(130, tmp_path_factory.mktemp("ros_log"))}


class Started:
    """Processes started by a test, killed by pid at its end; stderr to files."""

    def __init__(self, env: dict[str, str], directory: Path):
        self.env = env
        self.directory = directory
        self.processes: list[subprocess.Popen] = []

    def start(self, command: list[str], name: str) -> tuple[subprocess.Popen, Path]:
        log = self.directory / f"{name}.stderr"
        with log.open("wb") as stderr:
            process = subprocess.Popen(
                command,
                cwd=REPO_ROOT,
                env=self.env,
                stdin=subprocess.DEVNULL,
                stdout=stderr,
                stderr=stderr,
            )
        self.processes.append(process)
        return process, log

    def close(self) -> None:
        for process in self.processes:
            if process.poll() is None:
                os.kill(process.pid, signal.SIGKILL)
            process.wait(timeout=TIMEOUT_S)


@pytest.fixture
def started(dds_env, tmp_path):
    processes = Started(dds_env, tmp_path)
    yield processes
    processes.close()


def recorder_command(*parameters: str) -> list[str]:
    if CONSOLE_SCRIPT.exists():
        executable = [str(CONSOLE_SCRIPT)]
    else:
        executable = [sys.executable, "-m", "closedloop_walking.nodes.recorder_node"]
    return executable + ["--ros-args"] + [a for p in parameters for a in ("-p", p)]


def wait_for(log: Path, pattern: str, process: subprocess.Popen) -> re.Match:
    deadline = time.monotonic() + TIMEOUT_S
    while True:
        text = log.read_text(encoding="utf-8", errors="replace")
        if match := re.search(pattern, text):
            return match
        assert process.poll() is None, f"exited ({process.returncode}):\n{text}"
        assert time.monotonic() < deadline, f"no {pattern!r} in:\n{text}"
        time.sleep(0.05)


def indices(values: list[int], published: int, matched_at: int) -> None:
    """Received a contiguous tail of 0..published-1 that starts no later than the match."""
    assert values == list(range(values[0], published)), "a gap after discovery"
    assert values[0] <= matched_at


# --- tests ------------------------------------------------------------------------------------


def test_console_script_is_declared():
    import importlib.metadata

    scripts = importlib.metadata.entry_points(group="console_scripts")
    declared = {script.name: script.value for script in scripts}
    assert declared.get("recorder_node") == "closedloop_walking.nodes.recorder_node:main"


def test_records_another_process_over_dds(started, tmp_path):
    bag_dir = tmp_path / "walk"
    recorder, recorder_log = started.start(
        recorder_command(
            f"output:={bag_dir}",
            "use_sim_time:=true",
            "exclude:=[/parameter_events]",
            "progress_period_s:=0.5",
            "discovery_period_s:=0.05",
        ),
        "recorder",
    )
    wait_for(recorder_log, "recording all topics", recorder)
    out = tmp_path / "published.json"
    publisher, publisher_log = started.start(
        [sys.executable, __file__, "publish", str(out)], "publisher"
    )
    assert publisher.wait(timeout=TIMEOUT_S) == 0, publisher_log.read_text(encoding="utf-8")
    published = json.loads(out.read_text(encoding="utf-8"))
    assert published["acked"] and set(published["matched_at"]) == set(published["counts"])
    # Quiescent: the last progress line shows nothing new on /joint_states.
    wait_for(recorder_log, r"/joint_states \d+ \(0/s\)", recorder)
    os.kill(recorder.pid, signal.SIGINT)
    assert recorder.wait(timeout=TIMEOUT_S) == 0
    log = recorder_log.read_text(encoding="utf-8")
    assert "Traceback" not in log and f"bag {bag_dir} closed" in log

    counts = published["counts"]
    with AnyReader([bag_dir]) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert {"/clock", "/footsteps", "/joint_states", "/cmd_vel"} <= set(topics)
        assert "/parameter_events" not in topics  # excluded
        received: dict[str, list] = {topic: [] for topic in topics}
        for conn, log_time_ns, raw in reader.messages():
            received[conn.topic].append((log_time_ns, reader.deserialize(raw, conn.msgtype)))
        latched = topics["/footsteps"].ext.offered_qos_profiles
        bag_counts = {topic: c.msgcount for topic, c in topics.items()}

    states = received["/joint_states"]
    ks = [round(msg.position[0]) for _, msg in states]
    indices(ks, counts["/joint_states"], published["matched_at"]["/joint_states"])
    before_clock = sum(1 for _ in itertools.takewhile(lambda s: s[0] == 0, states))
    assert before_clock <= 5  # received before the recorder's first /clock: log time 0
    for (log_time_ns, msg), k in list(zip(states, ks, strict=True))[before_clock:]:
        expected = state(k)
        assert list(msg.name) == expected.name
        assert list(msg.position) == list(expected.position)
        assert list(msg.velocity) == list(expected.velocity) and len(msg.effort) == 0
        stamp_ns = m.time_from_msg(expected.header.stamp)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (
            expected.header.stamp.sec,
            expected.header.stamp.nanosec,
        )
        assert abs(log_time_ns - stamp_ns) <= LOG_TIME_SLACK_NS  # sim time, not the wall
    twists = [msg for _, msg in received["/cmd_vel"]]
    js = [round(msg.linear.x / 0.01) for msg in twists]
    indices(js, counts["/cmd_vel"], published["matched_at"]["/cmd_vel"])
    assert all(
        (t.linear.x, t.linear.y, t.angular.z) == (0.01 * j, -0.5, 0.1)
        for t, j in zip(twists, js, strict=True)
    )
    clocks = [m.time_from_msg(msg.clock) for _, msg in received["/clock"]]
    first = (clocks[0] - SIM_START_NS) // STATE_PERIOD_NS
    indices([(c - SIM_START_NS) // STATE_PERIOD_NS for c in clocks], counts["/clock"], first)
    [(_, footsteps)] = received["/footsteps"]  # published before the recorder subscribed
    assert list(footsteps.points[0].positions) == list(plan().points[0].positions)
    assert latched[0].durability == QosDurability.TRANSIENT_LOCAL

    info = bag.read_metadata(bag_dir)
    with (bag_dir / info["relative_file_paths"][0]).open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        publish_times = [msg.publish_time for _, _, msg in reader.iter_messages(["/cmd_vel"])]
    channels = {c.id: c.topic for c in summary.channels.values()}
    mcap_counts = {channels[i]: n for i, n in summary.statistics.channel_message_counts.items()}
    assert bag.topic_counts(info) == mcap_counts == bag_counts
    assert info["message_count"] == sum(mcap_counts.values())
    wall_start_ns, wall_end_ns = published["wall_ns"]
    assert all(wall_start_ns <= t <= wall_end_ns for t in publish_times)  # DDS source stamps
    assert re.search(r"\d+ messages: .*/joint_states \d+", log)  # the progress line


def test_sigterm_finalizes_the_bag(started, tmp_path):
    bag_dir = tmp_path / "empty"
    recorder, log = started.start(recorder_command(f"output:={bag_dir}"), "recorder")
    wait_for(log, "subscribed to /rosout", recorder)  # its own log topic, at least
    os.kill(recorder.pid, signal.SIGTERM)
    assert recorder.wait(timeout=TIMEOUT_S) == 0, log.read_text(encoding="utf-8")
    with AnyReader([bag_dir]) as reader:
        assert "/rosout" in {c.topic for c in reader.connections}
        assert reader.message_count == bag.read_metadata(bag_dir)["message_count"]


def test_existing_output_exits_with_one_line(dds_env, tmp_path):
    (tmp_path / "taken").mkdir()
    result = subprocess.run(
        recorder_command(f"output:={tmp_path / 'taken'}"),
        cwd=REPO_ROOT,
        env=dds_env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert result.returncode == 1
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert len(lines) == 1 and "exists already" in lines[0], lines


def test_topic_filters():
    settings = rec.RecorderSettings(
        "b", ("/mpc/*", "/cmd_vel"), ("/mpc/prediction",), False, 0.1, 5.0, 10, "none"
    )
    assert rec.selected("/mpc/zmp_reference", settings)
    assert rec.selected("/cmd_vel", settings)
    assert not rec.selected("/mpc/prediction", settings)  # excluded
    assert not rec.selected("/footsteps", settings)  # not included
    everything = rec.RecorderSettings("b", (), (), False, 0.1, 5.0, 10, "none")
    assert rec.selected("/footsteps", everything)
    assert not rec.selected("/robot/_private", everything)  # hidden


def test_request_qos_matches_every_offer():
    latched = bag.OfferedQos(durability="transient_local")
    lossy = bag.OfferedQos(reliability="best_effort")
    both = rec.request_qos([latched, latched], depth=7)
    assert both.durability.name == "TRANSIENT_LOCAL" and both.reliability.name == "RELIABLE"
    assert both.depth == 7
    mixed = rec.request_qos([latched, lossy], depth=7)
    assert mixed.durability.name == "VOLATILE" and mixed.reliability.name == "BEST_EFFORT"


def test_a_namespaced_recorder_records_its_namespace_only():
    settings = rec.RecorderSettings(
        "b", rec.resolved_patterns(("mpc/*",), "/robot1"), rec.resolved_patterns((), "/robot1"),
        False, 0.1, 5.0, 10, "none",
    )  # fmt: skip
    assert settings.topics == ("/robot1/mpc/*",)
    assert rec.selected("/robot1/mpc/prediction", settings, "/robot1")
    assert not rec.selected("/robot2/mpc/prediction", settings, "/robot1")
    everything = rec.RecorderSettings("b", (), (), False, 0.1, 5.0, 10, "none")
    assert rec.selected("/robot1/joint_states", everything, "/robot1")
    assert not rec.selected("/rosout", everything, "/robot1")  # another robot's logs too
    assert rec.selected("/rosout", everything)  # the root namespace: every topic


if __name__ == "__main__":
    if sys.argv[1:2] == ["publish"]:
        publish(sys.argv[2])
