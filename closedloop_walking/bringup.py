"""``closedloop-walking bringup``: the node graph as separate processes, one robot walking.

Starts, each as its own process with the robot's YAML (``--ros-args --params-file``):
``recorder_node`` (with ``--record DIR``, on sim time: its log times), the controller nodes
(``walking_controller_node``, or the five nodes of the split graph) and,
once the controller is up and has matched this process's ``/cmd_vel``, ``sim_bridge_node``
in lockstep (the controller sets the pace: a slow machine gives a slower run, not another
one). The controller nodes and the bridge run with ``use_sim_time`` false: they read no
clock (a ``/clock`` subscription costs every node a message per tick) but run on the stamps
of their inputs, sim time, in which their ``/diagnostics`` are stamped too. This process is
an rclpy node too: it watches ``/clock``, ``/ground_truth/odom`` (both read from their bytes)
and ``/diagnostics``. The children's output is streamed line by line, prefixed with their
names. The ROS domain is ``ROS_DOMAIN_ID`` if
set, else one derived from this process's id (so two bringups do not see each other).

**Real time** (``realtime``, ``bringup --realtime``): the bridge runs free at
``real_time_factor`` (1: the wall clock), publishing the sensors every δ and applying the
newest command, as a robot driver does; every controller node runs on its own schedule
from its newest inputs (``schedule:=free_running``: ``wbc_node`` every δ from the newest
sensors, the pipeline every Δt from the newest state), and the IS-MPC's answers are applied
with their real latency, compensated by ``latency_compensation``: ``predict`` (the
default: the state sent predicted ``latency_s`` ahead by the model (20), the answer applied
then), ``delay`` (the paper's way: the stages' ZMP model delay δ_d (19) lengthened by
``latency_s``) or ``none``. Measured (docs/realtime.md; JVRC-1, 0.2 m/s, 10 N s lateral push
at 8 s, bridge at 0.1× on the loaded 2-core machine, one run each): ``predict`` 10 ms walked
20 s, ``none`` fell at 10.8 s (after the push), ``delay`` 20 ms fell at 0.27 s. The first
update is still waited for (the bridge starts its clock once tick 0 is answered). With
``measurements`` the bridge writes the on-time ticks and sensor-to-command latencies, and
``wbc_node`` the answers' latencies, there (``bridge_latency.json``, ``wbc_latency.json``).

**Pushes** (``pushes``): sent to the bridge on ``/push`` once the graph is up, each stamped
with its start (sim time), so it is applied at the same instant in every run.

**The start.** The bridge runs with ``wait_for_release``: it publishes nothing until
released. Once every endpoint is seen (:meth:`_Run.wait_for_graph`: the whole-body node's
"connected" line, the recorder subscribed to each topic, this process receiving the bridge)
and a margin has passed, this process sends the release (a ``/joint_commands`` message
with no joints, :func:`~closedloop_walking.nodes.messages.release_to_msg`: it commands
nothing, so a late copy steps nothing); the bridge then publishes tick 0 as soon as each
sensor topic has its readers matched (``min_readers``: the whole-body node and the
recorder). Every reader gets tick 0 and the controller starts at t = 0, as in process.

**Its own graph.** A run has a run id (random, in the summary). The bridge gets it
(``run_id``), answers only a release that carries it, and says it on ``/diagnostics``; this
process releases only once it has heard its own bridge's run id there. From the first child
on, every :data:`GRAPH_CHECK_PERIOD_S` it checks the publishers of the run's topics (the
bridge's sensors and clock, each stage's outputs, ``/joint_commands``): each must be the
node of this run that owns the topic, no more of them than were started (a respawned
node's killed process lingers in the graph until its lease ends). A stray graph in the same
domain and namespace — a second ``/clock``, a second ``sim_bridge_node`` — or a bridge of
another run id ends the run at once: refused (:mod:`~closedloop_walking.graph_trust`).

**The command** (what :class:`~closedloop_walking.humanoid.simulate.SimulationSpec` runs in
process): ``(vx, vy, wz)`` from the start, zero from ``stop_s`` (default 3 s before the end),
given to the node that follows commands (the footstep planner node; the walking controller
node of the single graph) as its scripted command (``scripted_command``,
:data:`~closedloop_walking.nodes.command_filter.SCRIPT_PARAMETERS`): the planner reads it at
its update t_k exactly as in process, whatever the machine's load (a ``/cmd_vel`` message
from this process once reached the planner 75 ms of sim time late on a loaded machine). That
node tells the command it follows on ``/footsteps/command``. With ``--external-cmd-vel`` the
nodes follow ``/cmd_vel`` instead, from any publisher.

**Respawn** (``--respawn NODE``): a node that dies during the walk is started again with
the same command line, and sim time waits for it: this process sets ``/sim/hold`` (the
bridge's lockstep timeout does not advance) until sim time moves again. A restarted stage
gets the update it missed from ``wbc_node``; a restarted ``wbc_node`` resumes on the plan in
force (``mpc_node`` latches it) and the bridge sends it the tick it waits on. The recorder
stopping (any way) ends nothing: the walk goes on, unrecorded from there.

**Namespaces** (``--namespace /robot1``): every node runs with ``-r __ns:=/robot1`` and, for
a node on sim time (the recorder), its clock on ``/robot1/clock``
(:func:`namespace_arguments`); this process's node lives there too, the recorder records
that namespace only. Two runs in one domain, in two namespaces,
walk two robots independently.

**The end**: at ``duration_s`` of sim time (``/clock``), when the robot falls, on Ctrl-C or
SIGTERM, when a child exits by itself (unless respawned; the recorder aside), or when the
graph is refused. Every child still running gets SIGINT (the recorder finalizes its bag),
is waited for ``STOP_TIMEOUT_S``, then SIGKILLed; ``fastdds shm clean`` removes the
shared-memory files of killed processes. The exit code and, on failure, one last line
``[bringup] FAILED (exit code N): why`` (and ``failure`` in the summary) come from
:func:`~closedloop_walking.graph_trust.verdict`: 0 a clean walk; 1 a child failed to start,
died for good, or sim time stalled; 3 the robot fell; 4 the bridge advanced on its lockstep
timeout (the walk is not the deterministic one); 5 refused; 130 after Ctrl-C. If this
process is killed itself (SIGKILL), the kernel sends each child SIGINT (Linux), so no node
is left running.

**The summary** (``summary.json``, keys as in-process ``simulate`` where they exist): from
the ground-truth odometry this process received — distance, final base position at the
last tick ≤ ``duration_s``, the maximum tilt and the fall rule of
:mod:`~closedloop_walking.humanoid.simulate` —; the commanded final position, where the
commands the planner followed lead (``/footsteps/command``: the script, or the ``/cmd_vel``
it accepted, zero once stale; listed under ``command.followed``), as ``summary BAG``
computes it; the nodes' last diagnostics, the
real-time factor (sim time over wall time from the first tick), the children's exit codes
and, when recording, the bag's per-topic message counts.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from closedloop_walking.core.config import RobotConfig
from closedloop_walking.core.robot_io import BaseState
from closedloop_walking.graph_trust import foreign_run, owners, stranger, verdict
from closedloop_walking.humanoid.bag_report import commanded_path, timed_segments
from closedloop_walking.humanoid.simulate import (
    FALL_HEIGHT_RATIO,
    FALL_TILT_DEG,
    SimPush,
    SimulationSpec,
)
from sim_bridge.terrain import Terrain

STOP_TIMEOUT_S = 10.0
"""Wall time a child gets to exit after SIGINT before SIGKILL [s]."""
START_TIMEOUT_S = 120.0
"""Wall time a child gets to say it is ready [s]."""
BRIDGE_COMMAND_TIMEOUT_S = 10.0
"""The bridge's lockstep timeout [s]: far above a controller tick (~5-20 ms), the first
pipeline update on a loaded machine (over 2 s seen), a stage's restart (3-5 s) and Fast DDS's
3 s heartbeat period (a lost reliable sample is resent within it), so that it never fires in
a healthy run; the summary reports the bridge's timeouts."""
RELEASE_PERIOD_S = 0.1
"""Wall period at which the release of tick 0 is sent until the first /clock [s]."""
STALL_TIMEOUT_S = 30.0
"""Wall time without sim time advancing after which the run is ended as stalled [s]."""
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"
"""rmw's node name of an endpoint discovered before its participant's node information."""
GRAPH_CHECK_PERIOD_S = 0.25
"""Wall period of the checks that the graph's publishers are this run's [s]."""
GRAPH_MARGIN_S = 0.5
"""Wall time between every endpoint being seen and the release of the first tick [s]."""
END_MARGIN_S = 0.2
"""Wall time the graph runs on after the tick at ``duration_s`` [s], so that the recorder
has that tick's messages before the bridge stops (the bag goes a few ticks beyond)."""
CONNECTED_LINE = "connected to the simulation"
"""walking_controller_node's line once its /joint_states matched the bridge."""
BRIDGE_TOPICS = ("clock", "joint_states", "left_foot/wrench", "right_foot/wrench", "imu",
                 "ground_truth/odom")  # fmt: skip
READY_MARKERS = {
    "recorder_node": "recording",
    "walking_controller_node": "ready",
    "footstep_planner_node": "ready",
    "feasibility_node": "ready",
    "mpc_node": "ready",
    "force_distribution_node": "ready",
    "wbc_node": "ready",
    "sim_bridge_node": "ready",
}
"""A line of the child's log that says it is up."""
GRAPHS = ("split", "single")
"""``split``: every component its own node (the pipeline of
:mod:`~closedloop_walking.nodes.pipeline`); ``single``: the whole controller in
``walking_controller_node``."""
PIPELINE_NODES = (
    "footstep_planner_node", "feasibility_node", "mpc_node", "force_distribution_node",
    "wbc_node",
)  # fmt: skip
PIPELINE_TOPICS = ("pendulum/state", "footsteps", "footsteps/feasible", "footsteps/optimized",
                   "mpc/prediction", "force_distribution/references")  # fmt: skip
STAGE_TOPICS = {
    "pendulum/state": "wbc_node", "footsteps": "footstep_planner_node",
    "footsteps/command": "footstep_planner_node", "footsteps/gait": "footstep_planner_node",
    "footsteps/feasible": "feasibility_node", "footsteps/optimized": "mpc_node",
    "mpc/prediction": "mpc_node", "mpc/zmp_reference": "mpc_node",
    "force_distribution/references": "force_distribution_node",
}  # fmt: skip
"""The split graph's topics, each with the one node that publishes it."""
LATENCY_COMPENSATIONS = ("predict", "delay", "none")
"""How the real-time graph accounts for the IS-MPC's answer latency (module docstring)."""
BRIDGE_LATENCY_FILE, WBC_LATENCY_FILE = "bridge_latency.json", "wbc_latency.json"
"""Files of the real-time measurements, in ``BringupSpec.measurements``."""
MODULES = {
    "footstep_planner_node": "closedloop_walking.nodes.footstep_planner_node",
    "feasibility_node": "closedloop_walking.nodes.feasibility_node",
    "mpc_node": "closedloop_walking.nodes.mpc_node",
    "force_distribution_node": "closedloop_walking.nodes.force_distribution_node",
    "wbc_node": "closedloop_walking.nodes.wbc_node",
    "walking_controller_node": "closedloop_walking.nodes.walking_controller_node",
}


@dataclass(frozen=True)
class BringupSpec:
    """What to run; ``params_file``: the robot's YAML (given to every node)."""

    robot: RobotConfig
    params_file: Path
    duration_s: float = 10.0
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    wz_radps: float = 0.0
    stop_s: float | None = None
    terrain: Terrain = field(default_factory=Terrain)
    seed: int = 0
    scheme: str = "closed-loop"
    adapt: bool = True
    recovery: bool = True
    force_distribution: bool = True
    step_in_place: bool = False
    robot_file: str | None = None
    record: Path | None = None
    graph: str = "split"
    external_command: bool = False
    """Publish no /cmd_vel: another process (``teleop_keyboard``, any Twist publisher) drives
    the walk; ``vx_mps`` etc. are then only the summary's commanded path."""
    respawn: tuple[str, ...] = ()
    """Nodes restarted (with the same command line) when they die during the walk, instead of
    ending the run; each restart is reported and counted in the summary."""
    namespace: str = "/"
    """The ROS namespace of every node of the run (``-r __ns:=``): two runs in one domain, in
    two namespaces, are two independent robots."""
    external_bridge: bool = False
    """Start no bridge: a ``sim_bridge_node`` started elsewhere (another host) with this
    run's ``run_id`` (and bringup's bridge parameters, logged at the start) is the plant."""
    run_id: str | None = None
    """The run id (default: a random one); with ``external_bridge``, the external bridge's."""

    def __post_init__(self) -> None:
        from closedloop_walking.nodes.messages import namespace_name

        object.__setattr__(self, "namespace", namespace_name(self.namespace))

    realtime: bool = False
    """Nothing waits: the bridge runs free, the nodes on their newest inputs."""
    real_time_factor: float = 1.0
    """Real time: sim seconds per wall second of the bridge."""
    latency_compensation: str = "predict"
    """Real time: one of :data:`LATENCY_COMPENSATIONS`."""
    latency_s: float = 0.02
    """Real time: the IS-MPC's expected answer latency the compensation assumes [s]."""
    measurements: Path | None = None
    """Real time: directory of the bridge's and wbc_node's latency files."""
    realtime_nice: int = -10
    """Real time: the nice value of the bridge and the controller nodes (a robot's control
    processes run at a raised priority; lowering it needs root or CAP_SYS_NICE, and without
    it they run at the default 0, which the summary says)."""
    pushes: tuple[SimPush, ...] = ()
    """Pushes sent to the bridge (their durations must be equal: the bridge's parameter)."""

    @property
    def controller_nodes(self) -> tuple[str, ...]:
        """The controller's nodes, in start order; the last one talks to the bridge."""
        return PIPELINE_NODES if self.graph == "split" else ("walking_controller_node",)

    @property
    def whole_body_node(self) -> str:
        return self.controller_nodes[-1]

    def simulation_spec(self) -> SimulationSpec:
        """The in-process spec of the same scenario (for its commanded path, comparisons)."""
        return SimulationSpec(
            robot=self.robot, scheme=self.scheme, vx_mps=self.vx_mps, vy_mps=self.vy_mps,
            wz_radps=self.wz_radps, duration_s=self.duration_s, stop_s=self.stop_s,
            terrain=self.terrain, seed=self.seed, robot_file=self.robot_file,
            step_in_place=self.step_in_place,
        )  # fmt: skip


def script_parameters(spec: BringupSpec) -> dict[str, str]:
    """The scripted command of the spec, as parameters of the node that follows commands
    (none with ``external_command``)."""
    if spec.external_command:
        return {}
    return {
        "scripted_command": "true", "script_vx_mps": repr(float(spec.vx_mps)),
        "script_vy_mps": repr(float(spec.vy_mps)), "script_wz_radps": repr(float(spec.wz_radps)),
        "script_stop_s": repr(float(spec.simulation_spec().command_end_s)),
    }  # fmt: skip


# --- child processes --------------------------------------------------------------------------


def node_executable(name: str, module: str) -> list[str]:
    """The console script next to this interpreter (an install), else ``python -m``."""
    script = Path(sys.executable).with_name(name)
    return [str(script)] if script.exists() else [sys.executable, "-m", module]


def _bool(value: bool) -> str:
    return "true" if value else "false"


def namespace_arguments(namespace: str) -> list[str]:
    """``--ros-args`` remappings that put a node in ``namespace``, its sim time (if it uses
    it: the recorder) on that namespace's clock (none in the root namespace)."""
    from closedloop_walking.nodes.messages import clock_remapping, namespace_name

    namespace = namespace_name(namespace)
    if namespace == "/":
        return []
    return ["-r", f"__ns:={namespace}", *clock_remapping(namespace)]


def node_commands(spec: BringupSpec, run_id: str = "") -> dict[str, list[str]]:
    """The command line of each child, in start order; ``run_id``: the bridge's."""
    common = ["--ros-args", "--params-file", str(spec.params_file), "-p", "use_sim_time:=false",
              *namespace_arguments(spec.namespace)]  # fmt: skip
    controller = {
        "scheme": spec.scheme, "adapt": _bool(spec.adapt), "recovery": _bool(spec.recovery),
        "force_distribution": _bool(spec.force_distribution),
        "step_in_place": _bool(spec.step_in_place), "robot_file": spec.robot_file or "''",
        **script_parameters(spec),
    }  # fmt: skip
    bridge = {f"terrain.{f.name}": repr(getattr(spec.terrain, f.name))
              for f in dataclasses.fields(Terrain)}  # fmt: skip
    bridge |= {"terrain.kind": spec.terrain.kind, "seed": str(spec.seed),
               "lockstep": _bool(not spec.realtime),
               "command_timeout_s": repr(BRIDGE_COMMAND_TIMEOUT_S), "wait_for_release": "true",
               "min_readers": str(1 + (spec.record is not None)),
               "run_id": run_id or "''"}  # fmt: skip
    bridge["robot_file"] = spec.robot_file or "''"
    bridge |= _push_parameters(spec) | _realtime_parameters(spec)["sim_bridge_node"]

    def params(values: dict[str, str]) -> list[str]:
        return [a for key, value in values.items() for a in ("-p", f"{key}:={value}")]

    commands = {}
    if spec.record is not None:
        recorder = node_executable("recorder_node", "closedloop_walking.nodes.recorder_node")
        commands["recorder_node"] = [
            *recorder, "--ros-args", "-p", "use_sim_time:=true", "-p", f"output:={spec.record}",
            *namespace_arguments(spec.namespace),
        ]  # fmt: skip
    if spec.graph == "single":
        commands["walking_controller_node"] = [
            *node_executable("walking_controller_node", MODULES["walking_controller_node"]),
            *common, *params(controller),
        ]  # fmt: skip
    else:
        if not spec.force_distribution:
            raise ValueError("the split graph always runs the force distribution")
        own = {
            "footstep_planner_node": {"pipeline": "true", "recovery": _bool(spec.recovery),
                                      "step_in_place": _bool(spec.step_in_place),
                                      "scheme": spec.scheme, **script_parameters(spec)},
            "feasibility_node": {"adapt": _bool(spec.adapt), "scheme": spec.scheme},
            "mpc_node": {"pipeline": "true", "scheme": spec.scheme},
            "force_distribution_node": {"scheme": spec.scheme},
            "wbc_node": {"robot_file": spec.robot_file or "''", "scheme": spec.scheme},
        }  # fmt: skip
        realtime = _realtime_parameters(spec)
        for name in PIPELINE_NODES:
            values = own[name] | realtime[name]
            commands[name] = [*node_executable(name, MODULES[name]), *common, *params(values)]
    commands["sim_bridge_node"] = [
        *node_executable("sim_bridge_node", "sim_bridge.sim_bridge_node"),
        *common,
        *params(bridge),
    ]
    return commands


def _realtime_parameters(spec: BringupSpec) -> dict[str, dict[str, str]]:
    """The parameters of each node for real time (module docstring), none in lockstep."""
    names = (*PIPELINE_NODES, "sim_bridge_node")
    if not spec.realtime:
        return {name: {} for name in names}
    if spec.graph != "split":
        raise ValueError("real time runs the split graph")
    if spec.latency_compensation not in LATENCY_COMPENSATIONS:
        raise ValueError(f"latency compensation {spec.latency_compensation!r}: expected one of "
                         f"{', '.join(LATENCY_COMPENSATIONS)}")  # fmt: skip
    if not (0.0 <= spec.latency_s < spec.robot.mpc.dt_s and spec.real_time_factor > 0.0):
        raise ValueError("real time needs 0 <= latency < Δt and a real-time factor > 0")
    values = {name: {"schedule": "free_running"} for name in PIPELINE_NODES}
    if spec.latency_compensation == "delay":  # the stages' ZMP model: δ_d + latency
        delay = repr(spec.robot.zmp_model.delay_s + spec.latency_s)
        for name in PIPELINE_NODES[:-1]:
            values[name]["zmp_model.delay_s"] = delay
    if spec.latency_compensation == "predict":
        values["wbc_node"]["state_prediction_s"] = repr(spec.latency_s)
    values["sim_bridge_node"] = {"real_time_factor": repr(spec.real_time_factor)}
    if spec.measurements is not None:
        values["sim_bridge_node"]["latency_file"] = str(spec.measurements / BRIDGE_LATENCY_FILE)
        values["wbc_node"]["latency_file"] = str(spec.measurements / WBC_LATENCY_FILE)
    return values


def _push_parameters(spec: BringupSpec) -> dict[str, str]:
    """The bridge's push duration, the one of every push of the spec."""
    durations = {push.duration_s for push in spec.pushes}
    if len(durations) > 1:
        raise ValueError(f"pushes of different durations {sorted(durations)}: give one")
    return {"push_duration_s": repr(durations.pop())} if durations else {}


PR_SET_PDEATHSIG = 1
"""Linux ``prctl`` option: the signal a process gets when its parent thread dies."""


def _parent_death_signal() -> Callable[[], None] | None:
    """A ``preexec_fn`` that makes the child get SIGINT when this process dies, SIGKILL
    included (``prctl(PR_SET_PDEATHSIG)``; Linux only, else None): a SIGKILLed bringup
    otherwise left its nodes running, the bridge waiting in lockstep for ever. libc and its
    ``prctl`` are looked up here, before the fork; between fork and exec the child only
    calls it. The signal comes when the *thread* that started the child ends: children are
    started from the thread that runs the bringup, which lives as long as it."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, signal.SIGINT)
        if os.getppid() != parent:  # bringup died before the prctl: stop at once
            os.kill(os.getpid(), signal.SIGINT)

    return preexec


class Child:
    """A node process whose output is streamed with a ``[name]`` prefix; it gets SIGINT
    if this process dies (:func:`_parent_death_signal`)."""

    def __init__(self, name: str, command: list[str], env: dict[str, str], out=None):
        self.name = name
        self.stopping = False
        self.ready = threading.Event()
        self.lines: list[str] = []
        self._out = out or sys.stderr
        self.process = subprocess.Popen(
            command, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, start_new_session=True, text=True, errors="replace",
            preexec_fn=_parent_death_signal(),
        )  # fmt: skip
        self._thread = threading.Thread(target=self._stream, daemon=True)
        self._thread.start()

    def _stream(self) -> None:
        marker = READY_MARKERS.get(self.name, "")
        for line in self.process.stdout:
            print(f"[{self.name}] {line.rstrip()}", file=self._out, flush=True)
            self.lines.append(line)
            if marker and marker in line:
                self.ready.set()

    def exited_early(self) -> bool:
        return not self.stopping and self.process.poll() is not None

    def interrupt(self) -> None:
        self.stopping = True
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGINT)

    def finish(self, deadline: float) -> int:
        """Wait until ``deadline`` (monotonic), then SIGKILL; the exit code."""
        try:
            self.process.wait(timeout=max(deadline - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired:
            print(f"[bringup] {self.name} did not stop: SIGKILL", file=self._out, flush=True)
            os.kill(self.process.pid, signal.SIGKILL)
            self.process.wait()
        self._thread.join(timeout=2.0)
        return self.process.returncode


def cpu_time_s(pid: int) -> float | None:
    """User + system CPU time of a running process [s] (Linux ``/proc``; else None)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def clean_shared_memory() -> None:
    """``fastdds shm clean`` (shipped with the Fast DDS wheel), if it is there."""
    tool = Path(sys.executable).with_name("fastdds")
    if tool.exists():
        subprocess.run([str(tool), "shm", "clean"], capture_output=True, timeout=30, check=False)


def ros_environment() -> dict[str, str]:
    """This environment with a ROS domain of this run unless ``ROS_DOMAIN_ID`` is set."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    return env


# --- this process's node ----------------------------------------------------------------------


class Observer:
    """The rclpy node of the bringup process (own context, the run's namespace): sends the
    release and ``/sim/hold``, watches ``/clock``, ``/ground_truth/odom``, ``/diagnostics``
    (the bridge's run id) and the graph's publishers."""

    def __init__(self, spec: BringupSpec, domain_id: int, run_id: str = ""):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Twist, TwistStamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Bool

        from closedloop_walking.nodes import messages as m
        from closedloop_walking.nodes.executor import LeanEndpoints

        self.spec, self._m, self.run_id = spec, m, run_id
        self.namespace = m.namespace_name(spec.namespace)
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id)
        self.node = LeanEndpoints(
            "bringup", namespace=self.namespace, context=self.context,
            start_parameter_services=False,
        )  # fmt: skip
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        qos = m.OUTPUT_QOS
        if spec.external_command:  # never publishes: its matched subscriptions tell that the
            # nodes listen to /cmd_vel (best effort like any teleop: a reliable publisher beside
            # a teleop's could make a recorder ask for a reliable subscription the teleop's
            # does not match)
            self.cmd_pub = self.node.create_publisher(Twist, m.CMD_VEL_TOPIC, m.CMD_VEL_QOS)
        self.release_pub = self.node.create_publisher(JointState, m.JOINT_COMMANDS_TOPIC, qos)
        self.hold_pub = self.node.create_publisher(Bool, m.HOLD_TOPIC, qos)
        self._bool = Bool
        self.held_since_ns: int | None = None  # sim time at which the hold was set
        self.push_pub = self.node.create_publisher(WrenchStamped, m.PUSH_TOPIC, qos)
        self.bridge_subscriptions = [  # raw: read from the bytes, every tick (cheap)
            self.node.create_subscription(Clock, m.CLOCK_TOPIC, self._on_clock, qos, raw=True),
            self.node.create_subscription(Odometry, m.ODOM_TOPIC, self._on_odom, qos, raw=True),
        ]
        self.followed_sub = self.node.create_subscription(
            TwistStamped, m.FOLLOWED_COMMAND_TOPIC, self._on_followed, qos
        )
        self.followed: list[tuple[int, object]] = []  # (stamp [ns], VelocityCommand)
        self.node.create_subscription(DiagnosticArray, m.DIAGNOSTICS_TOPIC, self._on_diag, qos)
        self.duration_ns = m.nanoseconds_from_seconds(spec.duration_s)
        self.clock_ns: int | None = None
        self.clock_wall_s = time.monotonic()  # when sim time last advanced
        self.first_clock: tuple[int, float] | None = None  # (sim [ns], wall [s])
        self.end_wall_s: float | None = None
        self.start_base = None
        self.final: tuple[int, object] | None = None  # (stamp, BaseState) at <= duration
        self.max_tilt_deg = 0.0
        self.fell_at_s: float | None = None
        self.fall_reason = ""
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.bridge_run_ids: set[str] = set()  # of every bridge's /diagnostics heard

    def spin(self, seconds: float) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def send_pushes(self) -> None:
        """Each push of the spec on ``/push``, stamped with its start (module docstring)."""
        m, base = self._m, self.spec.robot.model.base_body
        for push in self.spec.pushes:
            msg = m.wrench_to_msg(
                np.array(push.force_n),
                np.zeros(3),
                m.nanoseconds_from_seconds(push.start_s),
                push.body or base,
            )
            self.push_pub.publish(msg)  # fmt: skip

    def release(self) -> None:
        """Send, every RELEASE_PERIOD_S until the first /clock, the release of the bridge's
        tick 0 (no joints: a copy that arrives after tick 0 went out steps nothing)."""
        msg = self._m.release_to_msg(self.run_id)

        def send() -> None:
            if self.clock_ns is None:
                self.release_pub.publish(msg)
            else:
                self.node.destroy_timer(timer)

        timer = self.node.create_timer(RELEASE_PERIOD_S, send)
        send()
        self.clock_wall_s = time.monotonic()

    def _on_clock(self, data: bytes) -> None:
        self.clock_ns = self._m.clock_ns_from_cdr(data)
        self.clock_wall_s = time.monotonic()
        if self.first_clock is None:
            self.first_clock = (self.clock_ns, time.monotonic())
        if self.end_wall_s is None and self.clock_ns >= self.duration_ns:
            self.end_wall_s = time.monotonic()

    def _on_odom(self, data: bytes) -> None:
        stamp_ns, position, quat = self._m.odometry_pose_from_cdr(data)
        base = BaseState(position, quat, np.zeros(3), np.zeros(3))  # the twist is not read
        if self.start_base is None:
            self.start_base = base
        if stamp_ns > self.duration_ns or self.fell_at_s is not None:
            return
        self.final = (stamp_ns, base)
        tilt = _tilt_deg(self._m.rotation_from_wxyz(base.quat_wxyz))
        self.max_tilt_deg = max(self.max_tilt_deg, tilt)
        low = base.position_m[2] < FALL_HEIGHT_RATIO * self.start_base.position_m[2]
        if low or tilt > FALL_TILT_DEG:
            self.fell_at_s = stamp_ns / 1e9
            self.fall_reason = (
                f"base at {base.position_m[2]:.3f} m, below {FALL_HEIGHT_RATIO:g} of its start"
                if low
                else f"base tilted {tilt:.1f} deg, above {FALL_TILT_DEG:g}"
            )

    def _on_followed(self, msg) -> None:
        self.followed.append(self._m.followed_command_from_msg(msg))

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            self.diagnostics[status.name] = values = {kv.key: kv.value for kv in status.values}
            if status.name.startswith("sim_bridge_node") and "run_id" in values:
                self.bridge_run_ids.add(values["run_id"])

    def hold(self, on: bool) -> None:
        """``/sim/hold``: lockstep waits without timeout (a known restart) while on."""
        self.held_since_ns = self.clock_ns if on else None
        self.hold_pub.publish(self._bool(data=on))

    def publishers(self, topics) -> dict[str, list[str]]:
        """Topic → the names of the nodes publishing it (a node of another namespace that
        publishes on this one's topic: with its namespace)."""
        ns = self.node.get_namespace()

        def name(info) -> str:
            if info.node_namespace == ns:
                return info.node_name
            return f"{info.node_namespace.rstrip('/')}/{info.node_name}"

        return {  # an endpoint discovered before its node's name is skipped until named
            topic: [name(i) for i in self.node.get_publishers_info_by_topic(topic)
                    if i.node_name != UNKNOWN_NODE_NAME]
            for topic in topics
        }  # fmt: skip

    def done(self) -> bool:
        """The tick at ``duration_s`` was observed (or the robot fell)."""
        reached = self.final is not None and self.final[0] >= self.duration_ns
        return reached or self.fell_at_s is not None

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _tilt_deg(rotation: np.ndarray) -> float:
    return math.degrees(math.acos(float(np.clip(rotation[2, 2], -1.0, 1.0))))


# --- the run ----------------------------------------------------------------------------------


class StartError(RuntimeError):
    """A child exited or stayed silent while starting, or sim time stalled."""


class RefusedError(RuntimeError):
    """The graph is not this run's own (:mod:`~closedloop_walking.graph_trust`)."""


class _Run:
    """One bringup: the children, the observer, what happened."""

    def __init__(self, spec: BringupSpec, out=None):
        self.spec = spec
        self.out = out or sys.stderr
        self.env = ros_environment()
        self.run_id = spec.run_id or uuid.uuid4().hex[:12]
        self.children: dict[str, Child] = {}
        self.started: dict[str, int] = {"bringup": 1}  # processes started per node name
        if spec.external_bridge:  # one, started elsewhere with this run id, maybe already up
            self.started["sim_bridge_node"] = 1
        self.died: list[dict] = []
        self.respawned: list[dict] = []
        self.recorder_exit: dict | None = None
        self.commands: dict[str, list[str]] = {}
        self.observer = Observer(spec, int(self.env["ROS_DOMAIN_ID"]), self.run_id)
        self.niceness: dict[str, int] = {}
        stages = {} if spec.graph == "single" else STAGE_TOPICS
        topics = ("clock", "joint_states", "left_foot/wrench", "right_foot/wrench", "imu",
                  "ground_truth/odom")  # fmt: skip
        allowed = owners(topics, stages, spec.whole_body_node)
        resolve = self.observer.node.resolve_topic_name
        self.allowed = {resolve(topic): names for topic, names in allowed.items()}
        self._checked_s = 0.0

    def say(self, text: str) -> None:
        print(f"[bringup] {text}", file=self.out, flush=True)

    def start(self, name: str, command: list[str]) -> None:
        self.children[name] = child = Child(name, command, self.env, self.out)
        self.started[name] = self.started.get(name, 0) + 1
        self.say(f"started {name} (pid {child.process.pid})")
        if self.spec.realtime and name != "recorder_node":
            self.raise_priority(name, child.process.pid)
        deadline = time.monotonic() + START_TIMEOUT_S
        while not child.ready.is_set():
            self.check_children()
            if self.died:
                raise StartError(f"{name} exited while starting")
            if time.monotonic() > deadline:
                raise StartError(f"{name} not ready after {START_TIMEOUT_S:g} s")
            self.observer.spin(0.02)

    def check_graph(self) -> None:
        """Every GRAPH_CHECK_PERIOD_S: the graph's publishers are this run's and the bridge
        heard is this run's (RefusedError naming what is not)."""
        now = time.monotonic()
        if now - self._checked_s < GRAPH_CHECK_PERIOD_S:
            return
        self._checked_s = now
        o = self.observer
        problem = stranger(o.publishers(self.allowed), self.allowed, self.started)
        problem = problem or foreign_run(o.bridge_run_ids, self.run_id)
        if problem is not None:
            domain = self.env["ROS_DOMAIN_ID"]
            raise RefusedError(
                f"{problem} (ROS domain {domain}, namespace {o.namespace}; give "
                "another ROS_DOMAIN_ID or --namespace)"
            )

    def raise_priority(self, name: str, pid: int) -> None:
        """Real time: the child's nice value (``BringupSpec.realtime_nice``), set while it
        is still starting, so that the threads it makes later inherit it; said and kept in
        :attr:`niceness`."""
        try:
            os.setpriority(os.PRIO_PROCESS, pid, self.spec.realtime_nice)
        except OSError as error:
            self.say(f"{name}: nice {self.spec.realtime_nice} refused ({error.strerror}); "
                     "running at the default priority")  # fmt: skip
        self.niceness[name] = os.getpriority(os.PRIO_PROCESS, pid)

    def wait_for_command_readers(self, count: int) -> None:
        """Until ``count`` subscriptions matched /cmd_vel, plus a margin (discovery)."""
        deadline = time.monotonic() + START_TIMEOUT_S
        while self.observer.cmd_pub.get_subscription_count() < count:
            self.check_children()
            if self.died or time.monotonic() > deadline:
                raise StartError("the walking controller did not subscribe to /cmd_vel")
            self.observer.spin(0.02)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            self.observer.spin(0.02)

    def check_children(self) -> None:
        """A child that exited: respawned (``--respawn``, sim time held meanwhile), the
        recorder let go (the walk goes on unrecorded), any other one dead for good."""
        self.check_graph()
        for child in list(self.children.values()):
            if not child.exited_early():
                continue
            t = self.observer.clock_ns
            code = child.process.returncode
            when = None if t is None else t / 1e9
            if child.name in self.spec.respawn and self.walking:
                self.respawned.append({"node": child.name, "exit_code": code, "sim_time_s": when})
                self.say(f"{child.name} died (exit code {code}): respawning it (sim time waits)")
                self.observer.hold(True)
                self.start(child.name, self.commands[child.name])
                self.observer.clock_wall_s = time.monotonic()  # the stall clock restarts
                continue
            if child.name == "recorder_node" and self.walking and self.recorder_exit is None:
                self.recorder_exit = {"exit_code": code, "sim_time_s": when}
                self.say(f"recorder_node exited (exit code {code}): walking on, unrecorded")
                continue
            if child.name != "recorder_node" and all(d["node"] != child.name for d in self.died):
                self.died.append({"node": child.name, "exit_code": code, "sim_time_s": when})
                self.say(f"{child.name} died (exit code {code})")

    walking = False

    def walk(self) -> None:
        self.commands = commands = node_commands(self.spec, self.run_id)
        self.say(f"run {self.run_id}: ROS domain {self.env['ROS_DOMAIN_ID']}, namespace "
                 f"{self.observer.namespace}")  # fmt: skip
        for name in ("recorder_node", *self.spec.controller_nodes):
            if name in commands:
                self.start(name, commands[name])
        if self.spec.external_command:  # /cmd_vel readers: the recorder and the node that
            # follows the commands (the planner; walking_controller_node in the single graph)
            readers = ("recorder_node" in self.children) + 1
            self.wait_for_command_readers(readers)
        if self.spec.external_bridge:
            args = commands["sim_bridge_node"]
            line = " ".join(["sim_bridge_node", *args[args.index("--ros-args") :]])
            self.say(f"waiting for an external sim_bridge_node of run {self.run_id}: {line}")
        else:
            self.start("sim_bridge_node", commands["sim_bridge_node"])
        self.wait_for_graph()
        self.observer.send_pushes()
        self.cpu_start_s = self.cpu_times()
        self.observer.release()
        self.walking = True
        self.say(f"walking: {self.spec.duration_s:g} s of sim time")
        o = self.observer
        while not o.done():
            self.check_children()
            if self.died:
                return
            if o.held_since_ns is not None and (o.clock_ns or 0) > o.held_since_ns:
                o.hold(False)
                self.say(f"sim time runs again from t = {o.clock_ns / 1e9:.3f} s")
            if time.monotonic() - o.clock_wall_s > STALL_TIMEOUT_S:
                t = o.clock_ns
                raise StartError(f"sim time stalled at {t and t / 1e9} s for {STALL_TIMEOUT_S} s")
            o.spin(0.01)
        end = time.monotonic() + END_MARGIN_S
        while time.monotonic() < end:
            o.spin(0.01)

    def wait_for_graph(self) -> None:
        """Until this process receives the bridge's topics and its ``/diagnostics`` with this
        run's id, the controller says it matched ``/joint_states``, the recorder subscribed
        to the bridge's and the controller's topics (it saw their publishers), and the graph
        shows the /joint_states subscriptions; plus a margin. The bridge waits for the
        release of this run."""
        o, recorder = self.observer, self.children.get("recorder_node")
        controller = self.children[self.spec.whole_body_node]
        readers = 1 + (recorder is not None)
        recorded_topics = (*BRIDGE_TOPICS, "footsteps/optimized")
        if self.spec.graph == "split":
            recorded_topics = (*BRIDGE_TOPICS, *PIPELINE_TOPICS)
        recorded_names = [o.node.resolve_topic_name(topic) for topic in recorded_topics]

        def matched() -> bool:
            recorded = recorder is None or all(
                any(f"subscribed to {topic} [" in line for line in recorder.lines)
                for topic in recorded_names
            )
            return (
                recorded
                and any(CONNECTED_LINE in line for line in controller.lines)
                and all(sub.get_publisher_count() >= 1 for sub in o.bridge_subscriptions)
                and o.followed_sub.get_publisher_count() >= 1
                and o.release_pub.get_subscription_count() >= 1
                and o.hold_pub.get_subscription_count() >= 1
                and (not self.spec.pushes or o.push_pub.get_subscription_count() >= 1)
                and o.node.count_subscribers(BRIDGE_TOPICS[1]) >= readers
                and self.run_id in o.bridge_run_ids
            )

        deadline = time.monotonic() + START_TIMEOUT_S
        while not matched():
            self.check_children()
            if self.died or time.monotonic() > deadline:
                raise StartError("the graph did not connect to sim_bridge_node")
            o.spin(0.02)
        end = time.monotonic() + GRAPH_MARGIN_S
        while time.monotonic() < end:
            o.spin(0.02)
        self._checked_s = 0.0
        self.check_graph()

    def cpu_times(self) -> dict[str, float | None]:
        """Each child's CPU time so far, and this process's [s]."""
        times = {name: cpu_time_s(child.process.pid) for name, child in self.children.items()}
        return times | {"bringup": time.process_time()}

    def stop(self) -> dict[str, int]:
        """SIGINT to each child, wait, SIGKILL a straggler; the exit codes. Upstream first
        (the bridge, then this process's publishers, the controller, the recorder last), so
        that a node stops while no message is coming in: rclpy can raise from a message take
        interrupted by the SIGINT shutdown and then exits 1."""
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C: no orphans either
        self.cpu_s = self.cpu_times()
        codes = {}
        controllers = tuple(reversed(self.spec.controller_nodes))
        for name in ("sim_bridge_node", None, *controllers, "recorder_node"):
            if name is None:
                self.observer.close()
            elif name in self.children:
                self.children[name].interrupt()
                codes[name] = self.children[name].finish(time.monotonic() + STOP_TIMEOUT_S)
        clean_shared_memory()
        signal.signal(signal.SIGINT, signal.default_int_handler)
        return codes


def run_bringup(spec: BringupSpec, out=None) -> tuple[int, dict]:
    """Run the graph (module docstring): ``(exit code, summary)``; a failed run ends with one
    line saying why (:func:`~closedloop_walking.graph_trust.verdict`)."""
    from rclpy.executors import ExternalShutdownException

    run = _Run(spec, out)
    interrupted, failure, refused = False, None, None
    wall_start = time.monotonic()
    # Ctrl-C and SIGTERM raise here, in the main thread, whatever rclpy's own handler (set up
    # by the observer's rclpy.init) would do with them: a SIGINT right after the start was
    # once swallowed and the run went on to its end
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    previous_int = signal.signal(signal.SIGINT, _raise_interrupt)
    try:
        run.walk()
    except (KeyboardInterrupt, ExternalShutdownException):  # rclpy's SIGINT handler
        interrupted = True
        run.say("interrupted: stopping the nodes")
    except StartError as error:
        failure = str(error)
        run.say(f"start failed: {error}")
    except RefusedError as error:
        refused = str(error)
        run.say(f"refusing this graph: {error}")
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)
        try:
            run.check_children()
        except RefusedError as error:  # a stranger seen only now: the run is not trusted
            refused = refused or str(error)
        codes = run.stop()
    wall_s = time.monotonic() - wall_start
    summary = build_summary(spec, run.observer, codes, run.died, wall_s, trusted=not refused)
    summary["interrupted"], summary["start_failure"] = interrupted, failure
    summary |= {"refused": refused, "respawned": run.respawned, "run_id": run.run_id,
                "recorder_exit": run.recorder_exit}  # fmt: skip
    summary["niceness"] = run.niceness
    summary["cpu_s"] = walk_cpu_s(getattr(run, "cpu_start_s", {}), getattr(run, "cpu_s", {}))
    code, summary["failure"] = verdict(summary)
    summary["exit_code"] = code
    if summary["failure"] is not None and not interrupted:
        run.say(f"FAILED (exit code {code}): {summary['failure']}")
    return code, summary


def walk_cpu_s(start: dict, end: dict) -> dict[str, float]:
    """CPU time of each process during the walk [s] (from the release to the stop)."""
    return {
        name: end[name] - start[name]
        for name in end
        if end[name] is not None and start.get(name) is not None
    }


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def build_summary(
    spec: BringupSpec, observer: Observer, codes, died, wall_s: float, trusted: bool = True
) -> dict:
    """``summary.json`` of a run (module docstring); the walk's figures only of a ``trusted``
    graph (a refused one's topics carried another graph's robot)."""
    from closedloop_walking.nodes.messages import CMD_VEL_TOPIC

    summary = {"robot": spec.robot.name, "scheme": spec.scheme, "graph": f"dds-{spec.graph}",
               "fell": observer.fell_at_s is not None, "fell_at_s": observer.fell_at_s,
               "fall_reason": observer.fall_reason or None,
               "namespace": observer.namespace}  # fmt: skip
    command = {"vx_mps": spec.vx_mps, "vy_mps": spec.vy_mps, "wz_radps": spec.wz_radps,
               "until_s": spec.simulation_spec().command_end_s,
               "source": CMD_VEL_TOPIC if spec.external_command else "scripted"}  # fmt: skip
    if trusted and observer.start_base is not None and observer.final is not None:
        start, (stamp_ns, final) = observer.start_base, observer.final
        start_xy, final_xy = np.array(start.position_m[:2]), np.array(final.position_m[:2])
        commanded, command["followed"] = commanded_path(
            timed_segments(observer.followed, stamp_ns), stamp_ns, spec.robot.steps, start
        )
        summary |= {
            "duration_s": stamp_ns / 1e9,
            "distance_m": float(np.linalg.norm(final_xy - start_xy)),
            "final_base_xy": final_xy.tolist(),
            "final_base_xyz": np.asarray(final.position_m).tolist(),
            "commanded_final_xy": commanded.tolist(),
            "final_error_m": float(np.linalg.norm(final_xy - commanded)),
            "max_base_tilt_deg": observer.max_tilt_deg,
        }
    first, end = observer.first_clock, observer.end_wall_s
    if trusted and first is not None and end is not None and end > first[1]:
        sim_s = (observer.duration_ns - first[0]) / 1e9
        summary["real_time_factor"] = sim_s / (end - first[1])
    summary["schedule"] = "free_running" if spec.realtime else "lockstep"
    if spec.realtime:
        summary["realtime"] = {"real_time_factor": spec.real_time_factor,
                               "latency_compensation": spec.latency_compensation,
                               "latency_s": spec.latency_s}  # fmt: skip
    summary["pushes"] = [dataclasses.asdict(push) | {"impulse_n_s": push.impulse_n_s}
                         for push in spec.pushes]  # fmt: skip
    summary |= {
        "first_tick_s": None if first is None else first[0] / 1e9,
        "wall_time_s": wall_s,
        "command": command,
        "terrain": spec.terrain.__dict__,
        "seed": spec.seed,
        "diagnostics": observer.diagnostics,
        "exit_codes": codes,
        "died": died,
    }
    if spec.record is not None:
        summary["bag"] = _bag_summary(spec.record)
    return summary


def _bag_summary(path: Path) -> dict:
    from closedloop_walking.bag import BagError, bag_namespace, read_metadata, topic_counts
    from closedloop_walking.nodes.messages import relative_topic

    try:
        info = read_metadata(path)
        namespace = bag_namespace(info)
        counts = {relative_topic(t, namespace): n for t, n in topic_counts(info).items()}
        return {"path": str(path), "namespace": namespace, "message_counts": counts}
    except BagError as error:
        return {"path": str(path), "error": str(error)}


def write_summary(summary: dict, directory: Path) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "summary.json"
    path.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    return path
