"""``closedloop-walking bringup``: JVRC-1 walking over DDS, separate processes, in lockstep.

End to end: the CLI starts the recorder, ``walking_controller_node`` and ``sim_bridge_node``
as processes; JVRC-1 walks 8 s of sim time at 0.2 m/s (command until 5 s). Checked: the walk
(ground-truth odometry: forward, not fallen), the MCAP bag read back with rosbags (an
independent reader: one message per tick on every bridge topic, one command per tick, the
planner's command at its start and stop), and
the final base position against the in-process ``run_simulation`` of the same scenario.
Faults: a child killed mid-run (bringup exits non-zero, names it, leaves no process);
Ctrl-C (every child stopped, the bag finalized). Plain parts without DDS: the tick assembly,
the scripted command, settings.
Isolation as in the other node tests: this run's ROS domain, UDP-only Fast DDS.
"""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from bag_reading import bag_messages
from dds_isolation import dds_settings
from node_graph import GraphClient
from rosgraph_msgs.msg import Clock

from closedloop_walking.bringup import (
    BRIDGE_COMMAND_TIMEOUT_S,
    GRAPHS,
    PIPELINE_NODES,
    BringupSpec,
    build_summary,
    node_commands,
)
from closedloop_walking.core.config import ConfigError, load_robot_config, robot_config_path
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.robot_io import BaseState
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.command_filter import (
    SCRIPT_PARAMETERS,
    ScriptedCommand,
    script_from_parameters,
)
from closedloop_walking.nodes.tick_assembly import BAD, TickAssembler
from closedloop_walking.nodes.walking_controller_node import (
    NODE_PARAMETERS,
    WalkingControllerNode,
    settings_from_parameters,
)
from closedloop_walking.nodes.wbc_node import FIRST_UPDATE_LINE
from sim_bridge.simulator import Simulator

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot_config("jvrc1")
CLI = Path(sys.executable).with_name("closedloop-walking")
TICK_NS = 5_000_000  # JVRC-1's δ
DURATION_S, STOP_S, VX_MPS = 8.0, 5.0, 0.2
TIMEOUT_S = 150.0
BRIDGE_TOPICS = (
    m.CLOCK_TOPIC, m.JOINT_STATES_TOPIC, *m.FOOT_WRENCH_TOPICS, m.IMU_TOPIC, m.ODOM_TOPIC,
)  # fmt: skip


def cli(*args: str) -> list[str]:
    base = [str(CLI)] if CLI.exists() else [sys.executable, "-m", "closedloop_walking.cli"]
    return [*base, "bringup", "--robot", "jvrc1", *args]


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    return {**os.environ, **dds_settings(40, tmp_path_factory.mktemp("ros_log"))}


@pytest.fixture(scope="module")
def walk(dds_env, tmp_path_factory):
    """One recorded bringup of the scenario: (completed process, summary, bag directory)."""
    out = tmp_path_factory.mktemp("bringup")
    bag = out / "bag"
    done = subprocess.run(
        cli("--duration", str(DURATION_S), "--stop", str(STOP_S), "--vx", str(VX_MPS),
            "--record", str(bag), "--out", str(out)),
        cwd=REPO_ROOT, env=dds_env, capture_output=True, text=True, timeout=TIMEOUT_S,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    return done, json.loads((out / "summary.json").read_text()), bag


def bag_stamps(bag: Path) -> dict[str, list[int]]:
    """Header stamps (clock: the clock) per topic, read with rosbags."""
    return bag_messages(bag)[0]


# --- end to end -------------------------------------------------------------------------------


def test_jvrc1_walks_forward_over_dds_in_lockstep(walk):
    _, summary, _ = walk
    assert not summary["fell"]
    assert summary["duration_s"] == DURATION_S
    x, y = summary["final_base_xy"]  # the walk starts at x = y = 0
    assert summary["distance_m"] >= 0.5 and x >= 0.5 and abs(y) < 0.1
    assert summary["max_base_tilt_deg"] < 5.0
    # the controller answered from the first published tick on; lockstep never timed out
    assert summary["first_tick_s"] == 0.0  # released: everyone got tick 0
    bridge = summary["diagnostics"]["sim_bridge_node: MuJoCo simulation"]
    wbc = summary["diagnostics"]["wbc_node: state estimation and whole-body control"]
    assert bridge["timeouts"] == "0" and bridge["rejected_commands"] == "0"
    assert wbc["sensor_gaps"] == "0" and wbc["controller_errors"] == "0"
    # (the last diagnostics before the end) no IS-MPC update held or waited for a re-send
    assert int(wbc["updates"]) > 0 and wbc["held_updates"] == "0"
    assert wbc["resent_states"] == "0"
    # the first state may be lost to discovery: then it is sent again after 3 s (before the
    # bridge's 10 s lockstep timeout), and the walk and the bag are as they would have been
    assert wbc["resent_first_state"] in ("0", "1")
    for stage in ("feasibility_node", "force_distribution_node"):
        (values,) = [v for k, v in summary["diagnostics"].items() if k.startswith(stage)]
        assert values["failures"] == "0" and values["malformed"] == "0"
    assert summary["exit_codes"] == dict.fromkeys(
        ("sim_bridge_node", *PIPELINE_NODES, "recorder_node"), 0
    )


def test_the_bag_has_one_message_per_tick_on_every_topic(walk):
    _, summary, bag = walk
    stamps, messages = bag_messages(bag, {m.JOINT_COMMANDS_TOPIC})
    ticks = list(range(0, round(DURATION_S * 1e9) + 1, TICK_NS))  # from tick 0 (released)
    for topic in BRIDGE_TOPICS:  # the run goes on for END_MARGIN_S after the end
        assert stamps[topic][: len(ticks)] == ticks, topic
        assert np.all(np.diff(stamps[topic]) == TICK_NS), topic
    # no stamp before t = 0 on any topic (rclpy's Time.from_msg refuses one), and every
    # node's /diagnostics in sim time (the stamps of its inputs)
    assert min(min(topic_stamps) for topic_stamps in stamps.values()) >= 0
    assert max(stamps[m.DIAGNOSTICS_TOPIC]) <= stamps[m.CLOCK_TOPIC][-1]
    # the controller's answer to each tick, after bringup's release of tick 0 (no joints,
    # repeated until the first /clock; sent while the recorder may still be matching)
    releases = [not msg.name for msg in messages[m.JOINT_COMMANDS_TOPIC]]
    stamped = zip(stamps[m.JOINT_COMMANDS_TOPIC], releases, strict=True)
    answers = [t for t, release in stamped if not release]
    assert answers[: len(ticks)] == ticks
    assert releases == sorted(releases, reverse=True)  # the releases, then only answers
    counts = summary["bag"]["message_counts"]
    assert counts[m.JOINT_STATES_TOPIC] == len(stamps[m.JOINT_STATES_TOPIC]) >= len(ticks)
    # no /cmd_vel: the planner follows bringup's script, and says so when the command changes
    assert m.CMD_VEL_TOPIC not in counts
    assert stamps[m.FOLLOWED_COMMAND_TOPIC] == [0, round(STOP_S * 1e9)]
    plans = stamps[m.OPTIMIZED_FOOTSTEPS_TOPIC]  # one per IS-MPC update, every Δt from δ
    assert plans[:160] == list(range(0, round(DURATION_S * 1e9), 50_000_000))


def test_the_dds_walk_ends_where_the_in_process_walk_ends(walk):
    _, summary, _ = walk
    spec = SimulationSpec(robot=ROBOT, vx_mps=VX_MPS, duration_s=DURATION_S, stop_s=STOP_S)
    in_process = run_simulation(spec).summary
    difference = np.array(summary["final_base_xy"]) - np.array(in_process["final_base_xy"])
    print(
        f"final base xy: DDS {summary['final_base_xy']}, in process "
        f"{in_process['final_base_xy']}, difference {1e3 * np.linalg.norm(difference):.3f} mm; "
        f"real-time factor: DDS {summary['real_time_factor']:.2f}, in process "
        f"{in_process['real_time_factor']:.2f}"
    )
    assert not in_process["fell"]
    assert np.linalg.norm(difference) < 0.005  # measured 1.8 mm (the split graph's MPC)


def test_the_single_node_graph_is_the_in_process_loop_bit_for_bit(dds_env, tmp_path):
    """``--graph single``: the whole controller in one node, so the only difference from
    the in-process loop is the transport, which carries every float64 bit for bit: the two
    end where proxsuite's ~1e-12 differences between workspaces leave them. (The split
    graph is not bit-exact: the IS-MPC runs in another process, where proxsuite's optimized
    step positions differ by ~1e-15 m, and at 3.905 s a contact's end falls on an update,
    where that flips a decision of the pendulum layer: 2 mm of ZMP reference.)"""
    done = subprocess.run(
        cli("--graph", "single", "--duration", str(DURATION_S), "--stop", str(STOP_S),
            "--vx", str(VX_MPS), "--out", str(tmp_path)),
        cwd=REPO_ROOT, env=dds_env, capture_output=True, text=True, timeout=TIMEOUT_S,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["graph"] == "dds-single"
    assert summary["exit_codes"] == {"walking_controller_node": 0, "sim_bridge_node": 0}
    spec = SimulationSpec(robot=ROBOT, vx_mps=VX_MPS, duration_s=DURATION_S, stop_s=STOP_S)
    difference = np.array(summary["final_base_xy"]) - run_simulation(spec).summary["final_base_xy"]
    assert np.linalg.norm(difference) < 1e-6


@pytest.mark.parametrize("scheme", ["dcm-closed-loop-stabilizer", "open-loop-stabilizer"])
def test_the_split_graph_runs_a_baseline_as_the_in_process_loop(scheme, dds_env, tmp_path):
    """A baseline scheme over DDS: each stage runs its part of the same scheme object
    (core/control_scheme.py), the DCM stabilizer every δ in wbc_node. 0.15 m/s for 6 s (the
    open-loop stabilizer does not stand: it falls 3.1 s after a standing start; so no
    stop): it walks and ends within 5 mm of the in-process walk. Measured: DCM stabilizer
    0.000 mm, open-loop 2.0 mm (the closed loop: 1.0-1.8 mm; the split graph's MPC, see the
    single-graph test)."""
    done = subprocess.run(
        cli("--scheme", scheme, "--duration", "6", "--stop", "6", "--vx", "0.15",
            "--out", str(tmp_path)),
        cwd=REPO_ROOT, env=dds_env, capture_output=True, text=True, timeout=TIMEOUT_S,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scheme"] == scheme and not summary["fell"]
    spec = SimulationSpec(robot=ROBOT, scheme=scheme, vx_mps=0.15, duration_s=6.0, stop_s=6.0)
    in_process = run_simulation(spec).summary
    difference = np.array(summary["final_base_xy"]) - np.array(in_process["final_base_xy"])
    print(f"{scheme}: DDS vs in process {1e3 * np.linalg.norm(difference):.3f} mm")
    assert not in_process["fell"] and in_process["distance_m"] > 0.6
    assert np.linalg.norm(difference) < 0.005


def _end(process: subprocess.Popen) -> None:
    """A bringup still running (a test that failed or timed out) gets Ctrl-C, so that it
    stops its children and its bag in order; SIGKILL only if it hangs."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()


def _wait_for_line(process: subprocess.Popen, text: str, lines: list[str]) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    for line in process.stderr:
        lines.append(line)
        if text in line:
            return
        assert time.monotonic() < deadline, f"no {text!r}"
    raise AssertionError(f"bringup ended before {text!r}:\n{''.join(lines[-50:])}")


def _pids(lines: list[str]) -> dict[str, int]:
    found = {}
    for line in lines:
        if line.startswith("[bringup] started "):
            name, pid = line.split()[2], int(line.split("pid ")[1].rstrip(")\n"))
            found[name] = pid
    return found


def _alive(pid: int) -> bool:
    """Running (a zombie that no one has reaped yet is not)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.fixture
def running(dds_env, tmp_path):
    """A bringup started with ``args``; (process, lines so far, child pids) once walking."""
    started = []

    def start(*args: str):
        process = subprocess.Popen(
            cli("--duration", "60", *args), cwd=tmp_path, env=dds_env, text=True,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )  # fmt: skip
        started.append(process)
        lines: list[str] = []
        _wait_for_line(process, "first tick", lines)
        return process, lines, _pids(lines)

    yield start
    for process in started:
        _end(process)


def test_a_killed_bringup_takes_its_nodes_with_it(running, tmp_path):
    """SIGKILL to bringup itself, walking: the kernel sends each node SIGINT
    (PR_SET_PDEATHSIG), so every node stops (before, they all ran on: the bridge waited in
    lockstep). The recorder's bag is not asserted: the signal comes once per exiting thread
    of bringup, and in one full-suite run of two a repeat still cut its finalization short."""
    bag = tmp_path / "bag"
    process, lines, pids = running("--record", str(bag))
    assert set(pids) == {*PIPELINE_NODES, "sim_bridge_node", "recorder_node"}
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    deadline = time.monotonic() + 30.0
    while any(_alive(pid) for pid in pids.values()) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = [name for name, pid in pids.items() if _alive(pid)]
    for name in left:  # do not leave them running for the tests after this one
        os.kill(pids[name], signal.SIGKILL)
    assert not left


def test_a_child_killed_mid_run_makes_bringup_exit_nonzero_and_name_it(running):
    process, lines, pids = running()
    assert set(pids) == {*PIPELINE_NODES, "sim_bridge_node"}
    os.kill(pids["feasibility_node"], signal.SIGKILL)
    _, stderr = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 1
    assert "feasibility_node died (exit code -9)" in stderr
    assert not any(_alive(pid) for pid in pids.values())


KILL_AT_NS = 1_000_000_000
"""Sim time from which the respawn test kills mpc_node (mid-walk)."""


def _drain(process: subprocess.Popen, lines: list[str]) -> threading.Thread:
    """A thread that reads the rest of ``process``'s stderr into ``lines`` (so that a
    child's output never fills the pipe while the test waits for something else)."""
    thread = threading.Thread(target=lambda: lines.extend(process.stderr), daemon=True)
    thread.start()
    return thread


def _wait_for_sim_time(dds_env: dict[str, str], t_ns: int) -> None:
    """Until the graph's /clock reaches ``t_ns`` (a reader of /clock in this process)."""
    with pytest.MonkeyPatch.context() as patch:
        for key, value in dds_env.items():
            patch.setenv(key, value)
        client = GraphClient("bringup_test_clock", TIMEOUT_S)
    latest = [0]
    client.node.create_subscription(
        Clock, m.CLOCK_TOPIC, lambda msg: latest.__setitem__(0, m.clock_from_msg(msg)),
        m.OUTPUT_QOS,
    )  # fmt: skip
    try:
        client.spin_until(lambda: latest[0] >= t_ns, f"sim time {t_ns / 1e9:g} s")
    finally:
        client.close()


def _during_walk(dds_env, tmp_path, args: list[str], act) -> tuple[int, str]:
    """A bringup with ``args`` (``--out tmp_path``); once its stages are warm,
    ``act(child pids)``; then until it ends: (exit code, its output)."""
    process = subprocess.Popen(
        cli(*args, "--out", str(tmp_path)), cwd=tmp_path, env=dds_env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        lines: list[str] = []
        _wait_for_line(process, FIRST_UPDATE_LINE, lines)  # the stages are warm
        rest = _drain(process, lines)
        act(_pids(lines))
        process.wait(timeout=TIMEOUT_S)
        rest.join(timeout=10.0)
    finally:
        _end(process)
    return process.returncode, "".join(lines)


def _at_sim_time(dds_env, t_ns: int, action):
    """An ``act`` of :func:`_during_walk`: ``action(pids)`` once sim time reaches ``t_ns``
    (walking by then, whatever the machine's load)."""

    def act(pids: dict[str, int]) -> None:
        _wait_for_sim_time(dds_env, t_ns)
        action(pids)

    return act


def _respawned_walk(node: str, dds_env, tmp_path) -> tuple[int, str, dict]:
    """The scenario walk with ``node`` SIGKILLed at KILL_AT_NS of sim time and respawned:
    (exit code, bringup's output, summary)."""
    args = ["--duration", str(DURATION_S), "--stop", str(STOP_S), "--vx", str(VX_MPS),
            "--respawn", node]  # fmt: skip
    kill = _at_sim_time(dds_env, KILL_AT_NS, lambda pids: os.kill(pids[node], signal.SIGKILL))
    code, stderr = _during_walk(dds_env, tmp_path, args, kill)
    assert code == 0, stderr[-3000:]
    assert f"{node} died (exit code -9): respawning it (sim time waits)" in stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    (respawn,) = summary["respawned"]
    assert respawn["node"] == node and respawn["sim_time_s"] >= KILL_AT_NS / 1e9
    return code, stderr, summary


def _assert_walk_goes_on(summary: dict, within_m: float) -> None:
    """The walking criteria (test_humanoid.assert_walk), no lockstep timeout, and the final
    base position within ``within_m`` of the uninterrupted in-process walk."""
    assert not summary["fell"] and summary["max_base_tilt_deg"] < 10.0, summary
    assert summary["final_error_m"] < 0.3, summary
    wbc = summary["diagnostics"]["wbc_node: state estimation and whole-body control"]
    bridge = summary["diagnostics"]["sim_bridge_node: MuJoCo simulation"]
    assert wbc["controller_errors"] == "0" and bridge["timeouts"] == "0"
    spec = SimulationSpec(robot=ROBOT, vx_mps=VX_MPS, duration_s=DURATION_S, stop_s=STOP_S)
    uninterrupted = np.array(run_simulation(spec).summary["final_base_xy"])
    difference = np.linalg.norm(np.array(summary["final_base_xy"]) - uninterrupted)
    print(f"final base xy {summary['final_base_xy']}: {1e3 * difference:.1f} mm from the "
          "uninterrupted walk")  # fmt: skip
    assert difference < within_m


@pytest.mark.xfail(
    strict=False,
    reason="intermittent: 1 of 6 clean-clone runs of 2026-12-22 exceeded the 150 s guard "
    "after the respawn (a hang or a slow run: not diagnosed); passes otherwise",
)
def test_the_mpc_node_killed_mid_walk_and_respawned_the_walk_goes_on(dds_env, tmp_path):
    """Item 7: the IS-MPC node SIGKILLed while walking, restarted by bringup (--respawn).
    In lockstep sim time waits for the pipeline (the whole-body node re-sends the state it
    waits for, the stages that answered it answer again; the bridge is held), so the robot
    neither falls nor gets a NaN command; the restarted MPC has no warm start, so the walk
    is not the same to the bit but ends within 2 cm of the uninterrupted one."""
    _, stderr, summary = _respawned_walk("mpc_node", dds_env, tmp_path)
    # the state waited for went out again once the new MPC subscribed, not after a timeout
    assert "a restarted stage is back; sending the state again" in stderr, stderr[-3000:]
    _assert_walk_goes_on(summary, 0.02)


def test_the_wbc_node_killed_mid_walk_and_respawned_resumes_on_the_plan(dds_env, tmp_path):
    """Issue 14 item 5: the whole-body node SIGKILLed while walking (it used to restart
    "standing" on a bridge that had advanced on its timeout meanwhile: the robot fell).
    Bringup holds the bridge (no timeout for a known restart); the bridge sends the tick it
    waits on again once the new node subscribes; the new node resumes on the plan in force
    (latched by mpc_node): the walk goes on, to within 2 cm of the uninterrupted one
    (measured 6 and 8.9 mm)."""
    _, stderr, summary = _respawned_walk("wbc_node", dds_env, tmp_path)
    assert "held for a restart (no timeout)" in stderr and "hold released" in stderr
    assert f"a new reader of {m.JOINT_STATES_TOPIC} while waiting" in stderr, stderr[-3000:]
    assert "[wbc_node]: resumed mid-walk at t = " in stderr, stderr[-3000:]
    _assert_walk_goes_on(summary, 0.02)


def test_stopping_the_recorder_does_not_abort_the_walk(dds_env, tmp_path):
    """Issue 14 item 5: the recorder stopped (SIGINT) mid-walk used to end the run as a dead
    child. Now the walk goes on to its end, exit 0, unrecorded from there: the bag is
    finalized (readable, its ticks consecutive) and ends before the walk does."""
    bag = tmp_path / "bag"
    stop = _at_sim_time(
        dds_env, KILL_AT_NS, lambda pids: os.kill(pids["recorder_node"], signal.SIGINT)
    )
    args = ["--duration", "4", "--vx", str(VX_MPS), "--record", str(bag)]
    code, stderr = _during_walk(dds_env, tmp_path, args, stop)
    assert code == 0, stderr[-3000:]
    assert "recorder_node exited (exit code 0): walking on, unrecorded" in stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["duration_s"] == 4.0 and not summary["died"]
    assert summary["recorder_exit"]["sim_time_s"] >= KILL_AT_NS / 1e9
    stamps = bag_stamps(bag)[m.JOINT_STATES_TOPIC]
    assert stamps[0] == 0 and np.all(np.diff(stamps) == TICK_NS)
    assert KILL_AT_NS <= stamps[-1] < 4_000_000_000


def test_a_stray_bridge_in_the_domain_is_refused(dds_env, tmp_path):
    """Issue 14 item 5: a free-running sim_bridge_node of nobody's run in the same domain
    (it once gave bringup its /clock, and the run said fell: false). Bringup sees a
    sim_bridge_node publishing the clock that it did not start, refuses, exit code 5, one
    line saying why; it starts no bridge of its own and leaves the stray alone."""
    script = Path(sys.executable).with_name("sim_bridge_node")
    stray_command = (
        [str(script)] if script.exists() else [sys.executable, "-m", "sim_bridge.sim_bridge_node"]
    )
    stray = subprocess.Popen(
        [*stray_command, "--ros-args", "--params-file", str(robot_config_path("jvrc1")),
         "-p", "lockstep:=false"],
        env=dds_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        _wait_for_line(stray, "ready", [])
        done = subprocess.run(
            cli("--duration", "3", "--out", str(tmp_path)), cwd=tmp_path, env=dds_env,
            capture_output=True, text=True, timeout=TIMEOUT_S,
        )  # fmt: skip
        assert stray.poll() is None  # bringup leaves what it did not start alone
    finally:
        stray.kill()
        stray.wait()
    assert done.returncode == 5, done.stderr[-3000:]
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("[bringup] FAILED (exit code 5): refused: /clock has 1 publisher(s) "
                           "named sim_bridge_node where this run started 0"), last  # fmt: skip
    assert "[bringup] started sim_bridge_node" not in done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["refused"] and summary["exit_code"] == 5 and "duration_s" not in summary


def test_a_fall_exits_nonzero_with_the_reason(dds_env, tmp_path):
    """Issue 14 item 5: a fall used to exit 0 and print nothing. The open-loop stabilizer
    does not stand (it falls 3.1 s after a standing start, in process as over DDS): bringup
    ends the run at the fall, exit code 3, its last line the time and the rule."""
    done = subprocess.run(
        cli("--scheme", "open-loop-stabilizer", "--vx", "0", "--duration", "6", "--out",
            str(tmp_path)),
        cwd=tmp_path, env=dds_env, capture_output=True, text=True, timeout=TIMEOUT_S,
    )  # fmt: skip
    assert done.returncode == 3, done.stderr[-3000:]
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("[bringup] FAILED (exit code 3): the robot fell at t = 3."), last
    assert "above 30" in last or "below 0.6 of its start" in last
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["fell"] and summary["exit_code"] == 3 and summary["failure"] in last


def test_a_bridge_that_ran_on_timeouts_fails_the_run(dds_env, tmp_path):
    """Issue 14 item 5: the whole-body node frozen (SIGSTOP) for longer than the bridge's
    lockstep timeout (10 s): the bridge advances on the held command, which is no longer
    the deterministic walk; bringup exits 4 and says so, even though the robot stands."""

    def freeze(pids: dict[str, int]) -> None:
        os.kill(pids["wbc_node"], signal.SIGSTOP)
        time.sleep(BRIDGE_COMMAND_TIMEOUT_S + 1.5)
        os.kill(pids["wbc_node"], signal.SIGCONT)

    code, stderr = _during_walk(dds_env, tmp_path, ["--duration", "4", "--vx", "0"], freeze)
    assert code == 4, stderr[-3000:]
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("[bringup] FAILED (exit code 4): the bridge advanced "), last


def test_sensor_messages_that_stop_make_the_wbc_hold_its_command_and_say_so(dds_env, tmp_path):
    """Item 7: the bridge frozen (SIGSTOP) for 3 s mid-walk: no sensor message comes. The
    whole-body node says so once and re-sends the command in force, stamped with the last
    tick (the bridge counts those as late: they release nothing); when the sensors come back
    the walk goes on as if nothing happened (lockstep: sim time stood still)."""
    process = subprocess.Popen(
        cli("--duration", str(DURATION_S), "--stop", str(STOP_S), "--vx", str(VX_MPS),
            "--record", str(tmp_path / "bag")),
        cwd=tmp_path, env=dds_env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        lines: list[str] = []
        _wait_for_line(process, FIRST_UPDATE_LINE, lines)  # not while waiting for the stages
        time.sleep(2.0)
        bridge = _pids(lines)["sim_bridge_node"]
        os.kill(bridge, signal.SIGSTOP)
        time.sleep(3.0)
        os.kill(bridge, signal.SIGCONT)
        _, stderr = process.communicate(timeout=TIMEOUT_S)
    finally:
        _end(process)
    assert process.returncode == 0, stderr[-3000:]
    warnings = [line for line in stderr.splitlines() if "no sensor tick for 1 s" in line]
    assert len(warnings) == 1 and warnings[0].startswith("[wbc_node]"), warnings
    assert "holding the last command" in warnings[0]
    stamps, messages = bag_messages(tmp_path / "bag", {m.JOINT_COMMANDS_TOPIC})
    stamped = zip(stamps[m.JOINT_COMMANDS_TOPIC], messages[m.JOINT_COMMANDS_TOPIC], strict=True)
    commands = [stamp for stamp, msg in stamped if msg.name]  # not the releases
    repeated = {stamp for stamp in commands if commands.count(stamp) > 1}
    assert len(repeated) == 1  # the held command, re-sent during the outage
    assert commands.count(repeated.pop()) >= 3  # the answer + one re-send per second (3 s)
    summary = json.loads((tmp_path / "bag" / "summary.json").read_text())
    assert not summary["fell"]
    spec = SimulationSpec(robot=ROBOT, vx_mps=VX_MPS, duration_s=DURATION_S, stop_s=STOP_S)
    in_process = np.array(run_simulation(spec).summary["final_base_xy"])
    assert np.linalg.norm(np.array(summary["final_base_xy"]) - in_process) < 0.02


def test_ctrl_c_stops_every_child_and_finalizes_the_bag(running, tmp_path):
    process, lines, pids = running("--record", "bag")
    os.kill(process.pid, signal.SIGINT)
    stdout, stderr = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 130, stderr[-3000:]
    assert not any(_alive(pid) for pid in pids.values())
    summary = json.loads((tmp_path / "bag" / "summary.json").read_text())
    assert summary["interrupted"] and not summary["died"]
    assert set(summary["exit_codes"].values()) == {0}
    stamps = bag_stamps(tmp_path / "bag")
    assert len(stamps[m.JOINT_STATES_TOPIC]) >= 1
    assert np.all(np.diff(stamps[m.JOINT_STATES_TOPIC]) == TICK_NS)


# --- plain parts ------------------------------------------------------------------------------


def test_the_newest_complete_tick_is_taken_and_older_ones_counted_as_gaps():
    assembler = TickAssembler()
    for t in (5, 10, 15):
        assembler.add("joints", t, f"joints {t}")
        for stream in (Foot.LEFT, Foot.RIGHT):
            assembler.add(stream, t, f"{stream} {t}")
    assert assembler.pop_ready() is None  # no IMU yet
    assembler.add("imu", 10, "imu 10")
    assembler.add("imu", 15, BAD)
    stamp, sample, skipped = assembler.pop_ready()
    assert (stamp, sample, skipped) == (15, None, 2)  # the bad tick 15 overtakes 5 and 10
    assert assembler.pop_ready() is None
    assert all(not kept for kept in assembler.streams.values())
    assembler.add("joints", 20, "j")
    assembler.add("imu", 20, "i")
    assembler.add(Foot.LEFT, 20, "l")
    assert assembler.pop_ready() is None  # the right wrench is missing
    assembler.add(Foot.RIGHT, 20, "r")
    stamp, sample, skipped = assembler.pop_ready()
    assert (stamp, sample.stamp_ns, sample.joints, sample.imu, skipped) == (20, 20, "j", "i", 0)
    assert sample.wrenches == {Foot.LEFT: "l", Foot.RIGHT: "r"}
    # tick 20 sent again (a bridge serving a restarted controller): dropped, counted
    for stream in ("joints", "imu", Foot.LEFT, Foot.RIGHT):
        assembler.add(stream, 20, "again")
    assert assembler.pop_ready() is None and assembler.repeated == 4


def _script_of(command_line: list[str]) -> ScriptedCommand | None:
    """The scripted command a node gets from its ``-p key:=value`` arguments."""
    given = dict(a.split(":=", 1) for a in command_line if ":=" in a)
    values = {name: default for name, (default, _) in SCRIPT_PARAMETERS.items()}
    for name, default in values.items():
        if name in given:
            text = given[name]
            values[name] = text == "true" if isinstance(default, bool) else float(text)
    return script_from_parameters(values, step_in_place=False)


def test_the_command_goes_to_the_node_that_follows_commands_as_its_script():
    spec = BringupSpec(ROBOT, robot_config_path("jvrc1"), DURATION_S, VX_MPS, stop_s=STOP_S)
    in_process = spec.simulation_spec()
    for graph, follower in (("split", "footstep_planner_node"),
                            ("single", "walking_controller_node")):  # fmt: skip
        commands = node_commands(dataclasses.replace(spec, graph=graph))
        script = _script_of(commands[follower])
        others = [name for name in commands if name != follower]
        assert all(_script_of(commands[name]) is None for name in others), graph
        # the command of each planner update, as the in-process loop reads its scenario
        for k in range(round(DURATION_S / ROBOT.mpc.dt_s) + 1):
            t_ns = k * round(ROBOT.mpc.dt_s * 1e9)
            assert script.at(t_ns) == in_process.command_at(t_ns / 1e9), (graph, k)
        external = node_commands(dataclasses.replace(spec, graph=graph, external_command=True))
        assert _script_of(external[follower]) is None  # /cmd_vel then
    commands = node_commands(spec)
    assert list(commands) == [*PIPELINE_NODES, "sim_bridge_node"]
    for name in commands:
        assert str(robot_config_path("jvrc1")) in commands[name]
    for graph in GRAPHS:  # no node but the recorder reads /clock, as the README says: they
        # run on their inputs' stamps (sim time, in which /diagnostics are stamped too)
        for name, command in node_commands(dataclasses.replace(spec, graph=graph)).items():
            assert "use_sim_time:=false" in command, name
            assert "use_sim_time:=true" not in command, name
    for name in ("footstep_planner_node", "mpc_node"):  # both run as pipeline stages
        assert "pipeline:=true" in commands[name]
    single = node_commands(dataclasses.replace(spec, graph="single"))
    assert list(single) == ["walking_controller_node", "sim_bridge_node"]
    baseline = node_commands(dataclasses.replace(spec, scheme="open-loop-stabilizer"))
    for name in PIPELINE_NODES:  # every stage runs its part of the scheme
        assert "scheme:=open-loop-stabilizer" in baseline[name], name


def test_the_summary_scores_the_commands_the_planner_followed():
    """``/footsteps/command`` as bringup received it decides the commanded final position,
    not bringup's --vx (here 0, its default, as with --external-cmd-vel and a teleop)."""
    spec = BringupSpec(ROBOT, robot_config_path("jvrc1"), 4.0, external_command=True)
    upright = np.array([1.0, 0.0, 0.0, 0.0])
    start = BaseState(np.array([0.0, 0.0, 0.8]), upright, np.zeros(3), np.zeros(3))
    final = BaseState(np.array([0.39, 0.01, 0.8]), upright, np.zeros(3), np.zeros(3))
    walk, stand = VelocityCommand(0.2), VelocityCommand()
    followed = [(0, stand), (50_000_000, walk), (100_000_000, walk), (2_050_000_000, stand)]
    observer = SimpleNamespace(
        fell_at_s=None, start_base=start, final=(4_000_000_000, final), followed=followed,
        max_tilt_deg=1.0, first_clock=(0, 0.0), end_wall_s=8.0, duration_ns=4_000_000_000,
        diagnostics={}, fall_reason="", namespace="/",
    )  # fmt: skip
    summary = build_summary(spec, observer, {}, [], 8.0)
    np.testing.assert_allclose(summary["commanded_final_xy"], [0.4, 0.0], atol=1e-12)  # 2 s
    assert summary["final_error_m"] == pytest.approx(np.hypot(0.01, 0.01), abs=1e-12)
    assert [s["vx_mps"] for s in summary["command"]["followed"]] == [0.0, 0.2, 0.0]
    assert summary["command"]["source"] == m.CMD_VEL_TOPIC
    observer.followed = []  # none received (the run ended before the first update)
    np.testing.assert_allclose(build_summary(spec, observer, {}, [], 8.0)["commanded_final_xy"],
                               [0.0, 0.0])  # fmt: skip
    refused = build_summary(spec, observer, {}, [], 8.0, trusted=False)  # a stray's robot
    assert not {"duration_s", "distance_m", "final_error_m", "real_time_factor"} & set(refused)


def test_node_settings_are_validated_naming_the_key():
    values = {name: p.default for name, p in NODE_PARAMETERS.items()}
    settings = settings_from_parameters(values | {"adapt": False, "cmd_vel_timeout_s": 1})
    assert not settings.options.adapt and settings.cmd_vel_timeout_s == 1.0
    for key, bad in (("scheme", "open"), ("adapt", 1), ("cmd_vel_timeout_s", 0.0)):
        with pytest.raises(ConfigError, match=key):
            settings_from_parameters(values | {key: bad})
    scripted = values | {"scripted_command": True, "script_vx_mps": 0.1, "script_stop_s": 2.0}
    script = settings_from_parameters(scripted).script
    assert script.at(1_999_999_999).vx_mps == 0.1 and script.at(2_000_000_000).is_zero
    assert settings_from_parameters(values | {"script_vx_mps": 0.1}).script is None  # off
    for key in ("script_vx_mps", "script_stop_s"):
        with pytest.raises(ConfigError, match=key):
            settings_from_parameters(scripted | {key: float("nan")})


# --- the node's callbacks in this process -----------------------------------------------------


@pytest.fixture
def node_here(dds_env):
    """walking_controller_node in this process (own context), its commands captured, and a
    simulator playing the bridge: ``tick(obs, **replace)`` feeds one tick's messages to the
    node's callbacks (``replace``: topic → message, None to drop it)."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    args = ["--ros-args", "--params-file", str(robot_config_path("jvrc1"))]
    rclpy.init(args=args, context=context)
    node = WalkingControllerNode(context=context, start_parameter_services=False)
    sent: list = []
    node.command_pub.publish = lambda msg: sent.append(m.joint_command_from_msg(msg))
    node.plan_pub.publish = lambda msg: None
    sim = Simulator(ROBOT)
    imu_frame = ROBOT.model.imu_body

    def tick(obs, **replace):
        t = obs.time_ns
        messages = {
            "left": m.wrench_to_msg(obs.left_foot.force_n, obs.left_foot.torque_nm, t, "l"),
            "right": m.wrench_to_msg(obs.right_foot.force_n, obs.right_foot.torque_nm, t, "r"),
            "imu": m.imu_to_msg(obs.imu, t, imu_frame),
            "joints": m.joint_state_to_msg(t, sim.readings(obs).joints),
        } | replace
        callbacks = {
            "left": node._wrench_receiver(Foot.LEFT), "right": node._wrench_receiver(Foot.RIGHT),
            "imu": node._on_imu, "joints": node._on_joint_states,
        }  # fmt: skip
        for key, msg in messages.items():
            if msg is not None:
                callbacks[key](msg)

    yield node, sent, sim, tick
    sim.close()
    node.destroy_node()
    rclpy.shutdown(context=context)


def _step(sim, sent):
    return sim.step(sim.command_from_names(sent[-1].names, sent[-1].positions_rad))


def test_bad_sensor_messages_hold_the_last_command_and_are_counted(node_here):
    node, sent, sim, tick = node_here
    obs = sim.step(sim.half_sitting)
    for _ in range(10):
        tick(obs)
        assert sent[-1].stamp_ns == obs.time_ns
        obs = _step(sim, sent)
    assert node.counters["ticks"] == 10 and node.started
    good = sent[-1]

    malformed = m.joint_state_to_msg(obs.time_ns, sim.readings(obs).joints)
    malformed.position = malformed.position[:-1]  # one position short
    tick(obs, joints=malformed)
    assert node.counters["bad_ticks"] == 1 and node.bad_kinds == {"joints": 1}
    assert sent[-1].stamp_ns == obs.time_ns
    assert np.array_equal(sent[-1].positions_rad, good.positions_rad)  # held
    obs = _step(sim, sent)

    nan_imu = m.imu_to_msg(obs.imu, obs.time_ns, ROBOT.model.imu_body)
    nan_imu.angular_velocity.x = float("nan")
    tick(obs, imu=nan_imu)
    assert node.counters["controller_errors"] == 1 and "IMU" in node.last_problem
    assert np.array_equal(sent[-1].positions_rad, good.positions_rad)
    obs = _step(sim, sent)

    tick(obs, left=None)  # a wrench lost: this tick is never complete ...
    assert sent[-1].stamp_ns < obs.time_ns
    obs = sim.step(None)  # ... the bridge times out and steps with the last command
    tick(obs)
    assert node.counters["sensor_gaps"] == 1 and sent[-1].stamp_ns == obs.time_ns
    assert np.all(np.isfinite(sent[-1].positions_rad))
    assert not np.array_equal(sent[-1].positions_rad, good.positions_rad)  # controlling again


def test_the_velocity_command_is_the_newest_valid_one_until_it_goes_stale(node_here):
    from geometry_msgs.msg import Twist

    node, sent, sim, tick = node_here
    obs = sim.step(sim.half_sitting)
    tick(obs)
    node._on_cmd_vel(m.velocity_command_to_twist(VelocityCommand(0.2)))
    nan = Twist()
    nan.linear.x = float("nan")
    node._on_cmd_vel(nan)
    assert node.counters["cmd_vel_refused"] == 1
    t_ns = obs.time_ns
    assert node._velocity_command(t_ns + 500_000_000).vx_mps == 0.2
    assert node._velocity_command(t_ns + 500_000_001).is_zero  # cmd_vel_timeout_s = 0.5 s
