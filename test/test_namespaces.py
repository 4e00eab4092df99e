"""Two robots in one ROS domain, in two namespaces, walk independently (issue 14, item 6).

Two bringups at once in the same domain, ``--namespace /robot1`` at 0.2 m/s and
``--namespace /robot2`` at 0.1 m/s, each recorded. Every topic is relative, so each graph
lives under its namespace, its sim time on its own ``<ns>/clock``: neither bringup finds a
stranger on its topics (they would refuse), each walk is the walk of a single bringup of its
command alone in the root namespace (lockstep is deterministic: the final base positions
measured agree to within 2e-11 m in every run), and each bag holds its own
namespace only, one message per tick.
(The split graph is not the in-process loop to the bit: at 0.1 m/s a single bringup ends
13 mm from it, at 0.2 m/s 2 mm.)
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bag_reading import bag_messages
from dds_isolation import dds_settings

from closedloop_walking.bag import read_metadata, topic_counts
from closedloop_walking.core.config import load_robot_config
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
from closedloop_walking.nodes import messages as m

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot_config("jvrc1")
CLI = Path(sys.executable).with_name("closedloop-walking")
DURATION_S, STOP_S = 6.0, 4.0
ROBOTS = {"/robot1": 0.2, "/robot2": 0.1}
"""Namespace → forward command [m/s]."""
TIMEOUT_S = 900.0  # two graphs at once on two shared cores
TICK_NS = 5_000_000


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    return {**os.environ, **dds_settings(72, tmp_path_factory.mktemp("ros_log"))}


def _bringup(vx: float, out: Path, *args: str) -> list[str]:
    base = [str(CLI)] if CLI.exists() else [sys.executable, "-m", "closedloop_walking.cli"]
    return [*base, "bringup", "--robot", "jvrc1", "--duration", str(DURATION_S), "--stop",
            str(STOP_S), "--vx", str(vx), "--out", str(out), *args]  # fmt: skip


@pytest.fixture(scope="module")
def two_walks(dds_env, tmp_path_factory):
    """Both bringups, started together: namespace → (exit code, stderr, summary, bag)."""
    env = dds_env
    running = {}
    for namespace, vx in ROBOTS.items():
        out = tmp_path_factory.mktemp(namespace.strip("/"))
        command = _bringup(vx, out, "--namespace", namespace, "--record", str(out / "bag"))
        running[namespace] = (subprocess.Popen(
            command, cwd=REPO_ROOT, env=env, text=True, stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        ), out)  # fmt: skip
    done = {}
    try:
        for namespace, (process, out) in running.items():
            _, stderr = process.communicate(timeout=TIMEOUT_S)
            summary = json.loads((out / "summary.json").read_text())
            done[namespace] = (process.returncode, stderr, summary, out / "bag")
    finally:
        for process, _ in running.values():
            if process.poll() is None:
                process.kill()
                process.wait()
    return done


@pytest.fixture(scope="module")
def alone(two_walks, dds_env, tmp_path_factory):
    """After the two: each command walked by a single bringup in the root namespace, alone
    in the domain: namespace of the two → summary."""
    done = {}
    for namespace, vx in ROBOTS.items():
        out = tmp_path_factory.mktemp(f"alone_{namespace.strip('/')}")
        run = subprocess.run(_bringup(vx, out), cwd=REPO_ROOT, env=dds_env, text=True,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             timeout=TIMEOUT_S)  # fmt: skip
        assert run.returncode == 0, run.stderr[-4000:]
        done[namespace] = json.loads((out / "summary.json").read_text())
    return done


@pytest.mark.parametrize("namespace", ROBOTS)
def test_each_robot_walks_as_a_single_bringup_of_its_command(two_walks, alone, namespace):
    code, stderr, summary, _ = two_walks[namespace]
    assert code == 0, stderr[-4000:]
    assert summary["namespace"] == namespace and not summary["refused"]
    assert not summary["fell"] and summary["max_base_tilt_deg"] < 5.0
    assert summary["final_error_m"] < 0.3  # the walking criteria (test_humanoid)
    bridge = summary["diagnostics"]["sim_bridge_node: MuJoCo simulation"]
    assert bridge["timeouts"] == "0" and bridge["run_id"] == summary["run_id"]
    single = np.array(alone[namespace]["final_base_xy"])
    difference = np.linalg.norm(np.array(summary["final_base_xy"]) - single)
    spec = SimulationSpec(robot=ROBOT, vx_mps=ROBOTS[namespace], duration_s=DURATION_S,
                          stop_s=STOP_S)  # fmt: skip
    in_process = np.array(run_simulation(spec).summary["final_base_xy"])
    print(f"{namespace}: final base xy {summary['final_base_xy']}, alone {single.tolist()} "
          f"({1e3 * difference:.6f} mm), in process {in_process.tolist()} "
          f"({1e3 * np.linalg.norm(single - in_process):.2f} mm)")  # fmt: skip
    assert difference < 1e-6


def test_the_two_robots_went_their_own_ways(two_walks):
    x = {ns: two_walks[ns][2]["final_base_xy"][0] for ns in ROBOTS}
    assert x["/robot1"] > x["/robot2"] + 0.2  # 0.2 vs 0.1 m/s for 4 s


@pytest.mark.parametrize("namespace", ROBOTS)
def test_each_bag_holds_its_namespace_only_one_message_per_tick(two_walks, namespace):
    *_, bag = two_walks[namespace]
    info = read_metadata(bag)
    assert info["custom_data"] == {"namespace": namespace}
    topics = topic_counts(info)
    assert topics and all(topic.startswith(namespace + "/") for topic in topics), topics
    stamps, _ = bag_messages(bag)
    ticks = list(range(0, round(DURATION_S * 1e9) + 1, TICK_NS))
    for topic in (m.CLOCK_TOPIC, m.JOINT_STATES_TOPIC, m.ODOM_TOPIC):
        assert stamps[topic][: len(ticks)] == ticks, topic
        assert np.all(np.diff(stamps[topic]) == TICK_NS), topic
