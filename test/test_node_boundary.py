"""The controller nodes run on a robot: no simulator inside, no ground truth read.

Statically, no module under ``closedloop_walking/nodes/`` imports ``mujoco``, ``sim_bridge``
or ``closedloop_walking.humanoid``; at run time, each of them imported alone in a fresh
interpreter leaves those out of ``sys.modules`` (an import through another package would
show there). Over DDS, each controller node is started as a process, as bringup starts it
(the robot's YAML, ``use_sim_time``), and the graph is asked which topics each subscribes
(``get_subscriber_names_and_types_by_node``: what the node told DDS, whatever code made the
subscription): no ``/ground_truth/odom`` and no ``/push``, only a robot driver's topics, the
pipeline's and the clock.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dds_isolation import dds_settings
from import_check import forbidden_imports
from node_graph import GraphClient, process_launcher

from closedloop_walking.core.config import robot_config_path
from closedloop_walking.nodes import messages as m

REPO_ROOT = Path(__file__).resolve().parents[1]
NODES_DIR = REPO_ROOT / "closedloop_walking" / "nodes"
FORBIDDEN = ("mujoco", "sim_bridge", "closedloop_walking.humanoid")
NODE_MODULES = sorted(
    ".".join(path.relative_to(REPO_ROOT).with_suffix("").parts).removesuffix(".__init__")
    for path in NODES_DIR.glob("*.py")
)
CONTROLLER_NODES = ("walking_controller_node", "wbc_node", "footstep_planner_node",
                    "feasibility_node", "mpc_node", "force_distribution_node")  # fmt: skip
ROBOT_DRIVER_TOPICS = {
    m.resolved_topic(t) for t in (m.JOINT_STATES_TOPIC, *m.FOOT_WRENCH_TOPICS, m.IMU_TOPIC)
}
"""What a robot driver publishes for the controller (the simulator's bridge too), as the
graph names them (the nodes run in the root namespace)."""
ALLOWED_TOPICS = {
    *ROBOT_DRIVER_TOPICS,
    "/parameter_events",
    *(
        m.resolved_topic(topic)
        for topic in (
            m.CLOCK_TOPIC,  # use_sim_time
            m.CMD_VEL_TOPIC,
            m.PENDULUM_STATE_TOPIC,
            m.STANCE_TOPIC,
            m.FOOTSTEPS_TOPIC,
            m.FEASIBLE_FOOTSTEPS_TOPIC,
            m.OPTIMIZED_FOOTSTEPS_TOPIC,
            m.PREDICTION_TOPIC,
            m.FOOT_REFERENCES_TOPIC,
            m.GAIT_TOPIC,
        )
    ),
}
"""Every topic a controller node may subscribe: the driver's, the pipeline's, the clock."""
TIMEOUT_S = 120.0


def test_the_node_sources_import_nothing_of_the_simulator():
    assert "closedloop_walking.nodes.wbc_node" in NODE_MODULES
    found = []
    for path in sorted(NODES_DIR.glob("*.py")):
        source = path.read_text(encoding="utf-8")
        found += forbidden_imports(source, FORBIDDEN, str(path.relative_to(REPO_ROOT)))
    assert found == []


def test_the_checker_sees_an_import_of_the_simulator():
    for source in ("import mujoco", "from sim_bridge.simulator import Simulator",
                   "from closedloop_walking import humanoid",
                   "from closedloop_walking.humanoid.simulate import SensorMap",
                   "import importlib\nimportlib.import_module('sim_bridge.terrain')"):  # fmt: skip
        assert forbidden_imports(source, FORBIDDEN), source
    assert forbidden_imports("from closedloop_walking.core import sensor_map", FORBIDDEN) == []


def loaded_after_import(module: str) -> dict:
    """Import ``module`` alone in a fresh interpreter: ``{'loaded': the modules within
    FORBIDDEN in sys.modules, 'modules': how many modules are loaded}``."""
    probe = (
        "import importlib, json, sys\n"
        f"importlib.import_module({module!r})\n"
        f"forbidden = {FORBIDDEN!r}\n"
        "loaded = sorted(name for name in sys.modules\n"
        "                if any(name == f or name.startswith(f + '.') for f in forbidden))\n"
        "print(json.dumps({'loaded': loaded, 'modules': len(sys.modules)}))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe], cwd=REPO_ROOT, capture_output=True, text=True,
        timeout=TIMEOUT_S, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.mark.slow  # a fresh interpreter per module
@pytest.mark.parametrize("module", NODE_MODULES)
def test_a_node_module_alone_loads_nothing_of_the_simulator(module):
    report = loaded_after_import(module)
    assert report["loaded"] == []
    assert report["modules"] > 50  # the module did import (numpy, rclpy, the core, ...)


@pytest.mark.slow
def test_the_probe_sees_the_simulator_when_it_is_loaded():
    """The same probe on a module that does load MuJoCo (the check can fail)."""
    loaded = loaded_after_import("closedloop_walking.humanoid.simulate")["loaded"]
    assert {"mujoco", "sim_bridge.simulator", "closedloop_walking.humanoid.simulate"} <= set(loaded)


@pytest.fixture(scope="module")
def running_nodes(tmp_path_factory):
    """Every controller node as a process, as bringup starts it; {name: NodeProcess}."""
    env = {**os.environ, **dds_settings(200, tmp_path_factory.mktemp("ros_log"))}
    launcher = process_launcher(env, tmp_path_factory.mktemp("nodes"), REPO_ROOT, TIMEOUT_S)
    start = next(launcher)
    common = ["--ros-args", "--params-file", str(robot_config_path("jvrc1")),
              "-p", "use_sim_time:=true"]  # fmt: skip
    lockstep = {"footstep_planner_node": ["-p", "pipeline:=true"],
                "mpc_node": ["-p", "pipeline:=true"]}  # fmt: skip
    processes = {
        name: start(
            [
                sys.executable,
                "-m",
                f"closedloop_walking.nodes.{name}",
                *common,
                *lockstep.get(name, []),
            ]
        )  # fmt: skip
        for name in CONTROLLER_NODES
    }
    with pytest.MonkeyPatch.context() as patch:
        for key, value in env.items():
            patch.setenv(key, value)
        client = GraphClient("boundary_probe", TIMEOUT_S)
    try:
        for process in processes.values():
            process.wait_for_log("ready", TIMEOUT_S)
        yield processes, client
    finally:
        client.close()
        next(launcher, None)


@pytest.mark.slow  # ROS processes
def test_no_controller_node_subscribes_ground_truth_or_any_simulator_topic(running_nodes):
    processes, client = running_nodes
    subscribed: dict[str, set[str]] = {}
    deadline = time.monotonic() + TIMEOUT_S
    while set(subscribed) != set(CONTROLLER_NODES):  # each node, once discovered
        assert time.monotonic() < deadline, f"discovered only {sorted(subscribed)}"
        client.spin_for(0.2)
        discovered = set(client.node.get_node_names())
        for name in set(CONTROLLER_NODES) & discovered - set(subscribed):
            topics = client.node.get_subscriber_names_and_types_by_node(name, "/")
            if topics:
                subscribed[name] = {topic for topic, _ in topics}
    client.spin_for(1.0)  # every subscription made at start-up is announced by now
    for name in CONTROLLER_NODES:
        topics = client.node.get_subscriber_names_and_types_by_node(name, "/")
        subscribed[name] = {topic for topic, _ in topics}
    print(json.dumps({name: sorted(topics) for name, topics in subscribed.items()}, indent=1))
    for name, topics in subscribed.items():
        assert m.resolved_topic(m.ODOM_TOPIC) not in topics, name
        assert m.resolved_topic(m.PUSH_TOPIC) not in topics, name
        assert topics <= ALLOWED_TOPICS, (name, topics - ALLOWED_TOPICS)
        assert m.resolved_topic(m.CLOCK_TOPIC) in topics, (
            name
        )  # use_sim_time: the graph reports everything
    for name in ("walking_controller_node", "wbc_node"):  # the robot driver's topics, all
        assert ROBOT_DRIVER_TOPICS <= subscribed[name], name
    assert all(process.process.poll() is None for process in processes.values())
