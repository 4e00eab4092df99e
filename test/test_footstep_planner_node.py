"""footstep_planner_node as a process with JVRC-1's YAML, driven over DDS from this process.

The command filter is checked first on its own, against closed forms (ramps at the
acceleration limit, the stale-command stop, refusals, the deadband). Then the node: this
process publishes ``/clock`` and ``/cmd_vel`` and reads ``/footsteps`` and ``/diagnostics``.
In lockstep (one clock tick, wait for its plan) every plan must equal, bit for bit, the
in-process :class:`FootstepPlanner` fed by a :class:`CommandFilter` with the same command
sequence; along the way NaN and 1e6 commands are refused and counted, 0.5 m/s is clamped to
the robot's 0.3 m/s and counted, a ``/footsteps/optimized`` plan becomes the executed plan,
and stopping the ``/cmd_vel`` stream ends the plan standing. A flood of 10 000 commands must
not change the number of plans per sim second; bad parameters exit 1 with one line.

Each command change is sent 0.1 s of wall time before the next clock tick, so that the node
has it (and stamps its reception with the previous tick) when the tick comes: then the
command sequence the node sees is the one this process replays. Isolation as in
test_sim_bridge_node (this run's ROS domain, UDP-only Fast DDS); every process is ended by
its pid.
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
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from node_graph import GraphClient, process_launcher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory

from closedloop_walking.core.config import load_robot_config, robot_config_path
from closedloop_walking.core.footstep_planner import (
    FootstepPlanner,
    VelocityCommand,
    pose_in_frame,
)
from closedloop_walking.core.footsteps import Foot, FootstepPlan
from closedloop_walking.nodes import footstep_planner_node as fpn
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.command_filter import CommandFilter, CommandLimits

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = robot_config_path("jvrc1")
ROBOT = load_robot_config("jvrc1")
STEPS = ROBOT.steps
CONSOLE_SCRIPT = Path(sys.executable).with_name("footstep_planner_node")
DT_NS = m.nanoseconds_from_seconds(ROBOT.mpc.dt_s)
SIM_START_NS = 1_000 * 10**9  # far from the wall clock's 1.7e18 ns: proves sim time
TIMEOUT_S = 20.0
DELIVERY_MARGIN_S = 0.1
"""Wall time between sending a command and the next clock tick (delivery takes ~1 ms)."""
DEFAULTS = {name: p.default for name, p in fpn.NODE_PARAMETERS.items()}
SETTINGS = fpn.settings_from_parameters(DEFAULTS, ROBOT)


def node_command(*parameters: str, params_file: Path = ROBOT_FILE) -> list[str]:
    if CONSOLE_SCRIPT.exists():
        executable = [str(CONSOLE_SCRIPT)]
    else:
        executable = [sys.executable, "-m", "closedloop_walking.nodes.footstep_planner_node"]
    options = [a for p in parameters for a in ("-p", p)]
    return [*executable, "--ros-args", "--params-file", str(params_file), *options]


def twist(vx: float = 0.0, vy: float = 0.0, wz: float = 0.0) -> Twist:
    return m.velocity_command_to_twist(VelocityCommand(vx, vy, wz))


# --- the command filter alone -----------------------------------------------------------------


def make_filter(**changes) -> CommandFilter:
    limits = CommandLimits(**{**SETTINGS.limits.__dict__, **changes})
    return CommandFilter(limits, STEPS, FootstepPlanner(STEPS, 10.0).limit)


def test_default_settings_reach_each_velocity_limit_in_one_second():
    limits = SETTINGS.limits
    assert limits.accel_mps2 == (STEPS.max_vx_mps, STEPS.max_vy_mps)  # JVRC-1: 0.3, 0.08
    assert limits.accel_radps2 == STEPS.max_wz_radps
    assert (limits.timeout_s, limits.absurd_ratio) == (0.5, 10.0)
    left, right = SETTINGS.initial_stance.left, SETTINGS.initial_stance.right
    assert (left.x_m, left.y_m, right.y_m) == (0.0, STEPS.lateral_offset_m / 2, -0.095)


def test_the_initial_stance_is_beside_its_midpoint_at_its_heading():
    values = {**DEFAULTS, "initial_x_m": 1.0, "initial_y_m": -2.0, "initial_yaw_rad": math.pi / 2}
    stance = fpn.settings_from_parameters({**values, "initial_separation_m": 0.192}, ROBOT)
    left, right = stance.initial_stance.left, stance.initial_stance.right
    assert (left.x_m, left.y_m) == pytest.approx((1.0 - 0.096, -2.0), abs=1e-15)  # y is left
    assert (right.x_m, right.y_m) == pytest.approx((1.0 + 0.096, -2.0), abs=1e-15)
    assert left.yaw_rad == right.yaw_rad == pytest.approx(math.pi / 2, abs=1e-15)


def test_a_command_step_becomes_a_ramp_at_the_acceleration_limit():
    f = make_filter(deadband_mps=0.0, deadband_radps=0.0)
    f.receive(VelocityCommand(0.2, -0.05, 0.3), 0)
    a_x, a_y = STEPS.max_vx_mps, STEPS.max_vy_mps
    for k in range(1, 30):
        out = f.update(k * DT_NS, 0.05).command
        assert out.vx_mps == pytest.approx(min(0.2, a_x * 0.05 * k), abs=1e-15)
        assert out.vy_mps == pytest.approx(-min(0.05, a_y * 0.05 * k), abs=1e-15)
        assert out.wz_radps == pytest.approx(min(0.3, STEPS.max_wz_radps * 0.05 * k), abs=1e-15)
        if k >= 19:  # 0.3 rad/s at 0.4 rad/s^2: 0.75 s; then exactly the target
            assert (out.vx_mps, out.vy_mps, out.wz_radps) == (0.2, -0.05, 0.3)
        f.receive(VelocityCommand(0.2, -0.05, 0.3), k * DT_NS)


def test_a_stale_command_ramps_to_exactly_zero_and_refusals_do_not_refresh_it():
    f = make_filter()
    for k in range(1, 21):
        f.receive(VelocityCommand(0.3), (k - 1) * DT_NS)
        f.update(k * DT_NS, 0.05)
    assert f.ramped.vx_mps == 0.3  # the last command at t = 19 Δt = 0.95 s
    assert f.receive(VelocityCommand(math.nan), DT_NS * 20)[0] == "non_finite"
    assert not f.update(19 * DT_NS + 500_000_000, 0.05).stale  # exactly timeout_s after
    assert f.ramped.vx_mps == 0.3
    speeds = []
    for k in range(30, 70):
        out = f.update(k * DT_NS, 0.05)
        speeds.append(out.command.vx_mps)
    # stale from t = 1.5 s (k = 30, the NaN did not count): 0.3 m/s down at 0.3 m/s^2 in
    # 20 ticks, exactly 0 after (the ramp's last bits inside the deadband)
    assert speeds[0] == pytest.approx(0.285, abs=1e-12) and out.stale
    assert all(b <= a for a, b in zip(speeds, speeds[1:], strict=False))
    assert speeds[18] == pytest.approx(0.015) and speeds[19:] == [0.0] * 21
    assert f.ramped.vx_mps == 0.0
    assert out.command.is_zero


def test_non_finite_and_absurd_commands_are_refused_and_the_last_valid_one_kept():
    f = make_filter()
    assert f.receive(VelocityCommand(0.1), 0) is None
    kind, reason = f.receive(VelocityCommand(0.1, math.inf), DT_NS)
    assert kind == "non_finite" and "linear.y=inf" in reason
    kind, reason = f.receive(VelocityCommand(1e6), DT_NS)
    assert kind == "absurd" and "linear.x=1e+06" in reason
    kind, _ = f.receive(VelocityCommand(0.0, 0.0, -4.01), DT_NS)  # 10 x 0.4 rad/s
    assert kind == "absurd"
    assert f.receive(VelocityCommand(2.9), DT_NS) is None  # below 10 x 0.3: clamped later
    out = f.update(2 * DT_NS, 0.05)
    assert out.target.vx_mps == STEPS.max_vx_mps and "clamped to 0.3" in out.clamps[0]
    assert f.accepted == VelocityCommand(2.9) and f.accepted_ns == DT_NS


def test_the_deadband_sends_small_components_as_zero_and_step_in_place_only_when_live():
    f = make_filter(deadband_mps=0.01, step_in_place=True)
    f.receive(VelocityCommand(0.009, 0.02), 0)
    out = f.update(DT_NS, 1.0)  # a whole second: the ramp reaches the target at once
    assert (out.command.vx_mps, out.command.vy_mps) == (0.0, 0.02)
    f.receive(VelocityCommand(0.0), DT_NS)
    out = f.update(2 * DT_NS, 1.0)
    assert out.command.step_in_place and not out.command.is_zero
    out = f.update(2 * DT_NS + 10**9, 1.0)  # stale: stop, do not step in place
    assert out.stale and out.command.is_zero


# --- the node over DDS --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dds_env(tmp_path_factory):
    settings = dds_settings(100, tmp_path_factory.mktemp("ros_log"))
    with pytest.MonkeyPatch.context() as patch:
        for key, value in settings.items():
            patch.setenv(key, value)
        yield dict(os.environ)


@pytest.fixture
def launch(dds_env, tmp_path):
    """Factory starting the node with ``-p`` parameters; killed by pid at the end."""
    launcher = process_launcher(dds_env, tmp_path, REPO_ROOT, TIMEOUT_S)
    start = next(launcher)
    yield lambda *parameters: start(node_command(*parameters))
    next(launcher, None)


PLANS_READER_QOS = QoSProfile(
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Every plan, even when this process is busy flooding (the node's writer keeps 1)."""


class Harness(GraphClient):
    """The test's side: publishes /clock, /cmd_vel and optimized plans, records plans and
    diagnostics."""

    def __init__(self):
        super().__init__("footstep_planner_test", TIMEOUT_S)
        node = self.node
        self.clock_pub = node.create_publisher(Clock, m.CLOCK_TOPIC, m.OUTPUT_QOS)
        self.cmd_pub = node.create_publisher(Twist, m.CMD_VEL_TOPIC, 10)  # the default QoS
        self.optimized_pub = node.create_publisher(
            JointTrajectory, m.OPTIMIZED_FOOTSTEPS_TOPIC, m.PLAN_QOS
        )
        self.plans: dict[int, FootstepPlan] = {}
        self.diagnostics: list[dict[str, str]] = []
        self.subscriptions = [
            node.create_subscription(
                JointTrajectory, m.FOOTSTEPS_TOPIC, self._on_plan, PLANS_READER_QOS
            ),
            node.create_subscription(
                DiagnosticArray, m.DIAGNOSTICS_TOPIC, self._on_diagnostics, m.OUTPUT_QOS
            ),
        ]

    def _on_plan(self, msg):
        self.plans[m.time_from_msg(msg.header.stamp)] = m.plan_from_msg(msg)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith(fpn.NODE_NAME):
                values = {kv.key: kv.value for kv in status.values}
                self.diagnostics.append({**values, "level": status.level})

    def wait_for_graph(self) -> None:
        publishers = (self.clock_pub, self.cmd_pub, self.optimized_pub)
        self.wait_for_matches(publishers, self.subscriptions, "the planner node's endpoints")

    def tick(self, t_ns: int) -> FootstepPlan:
        """Publish /clock = ``t_ns`` (again every 0.1 s: it may be lost), return its plan."""
        deadline = time.monotonic() + self.timeout_s
        while t_ns not in self.plans:
            assert time.monotonic() < deadline, f"no plan stamped {t_ns} ns"
            self.clock_pub.publish(m.clock_to_msg(t_ns))
            end = time.monotonic() + 0.1
            while t_ns not in self.plans and time.monotonic() < end:
                self.executor.spin_once(timeout_sec=0.005)
        return self.plans[t_ns]

    def send(self, msg: Twist, margin: bool) -> None:
        self.cmd_pub.publish(msg)
        if margin:
            self.spin_for(DELIVERY_MARGIN_S)

    def report(self, condition, what: str) -> dict[str, str]:
        """The first diagnostics (from now on) that satisfy ``condition``."""
        start = len(self.diagnostics)
        self.spin_until(
            lambda: any(condition(d) for d in self.diagnostics[start:]), what, timeout_s=3.0
        )
        return next(d for d in self.diagnostics[start:] if condition(d))


@pytest.fixture
def harness(dds_env):
    made = []

    def make() -> Harness:
        made.append(Harness())
        return made[-1]

    yield make
    for h in made:
        h.close()


def test_console_scripts_are_declared():
    scripts = importlib.metadata.entry_points(group="console_scripts")
    declared = {script.name: script.value for script in scripts}
    module = "closedloop_walking.nodes"
    assert declared.get("footstep_planner_node") == f"{module}.footstep_planner_node:main"
    assert declared.get("teleop_keyboard") == f"{module}.teleop_keyboard:main"


class Replica:
    """The in-process planner and filter, fed what the node is fed."""

    def __init__(self):
        self.planner = FootstepPlanner(STEPS, ROBOT.mpc.preview_horizon_s)
        self.filter = CommandFilter(SETTINGS.limits, STEPS, self.planner.limit)
        self.plan = FootstepPlan.standing(SETTINGS.initial_stance)
        self.optimized: tuple[int, FootstepPlan] | None = None

    def update(self, t_ns: int) -> FootstepPlan:
        command = self.filter.update(t_ns, ROBOT.mpc.dt_s).command
        executed = self.plan
        if self.optimized is not None and 0 <= t_ns - self.optimized[0] <= 250_000_000:
            executed = self.optimized[1]
        self.plan = self.planner.update(t_ns / 1e9, executed, command).plan
        return self.plan


def command_schedule() -> dict[int, Twist]:
    """Tick → the /cmd_vel sent just before it (none from tick 170 on)."""
    sent = {k: twist(0.2) for k in range(5, 170)}
    sent[60] = twist(math.nan, 0.0, 0.0)
    sent[61] = twist(1e6)
    sent.update({k: twist(0.5) for k in range(90, 110)})  # beyond the 0.3 m/s limit
    return sent


def test_walks_at_the_command_like_the_in_process_planner_and_stops_when_it_goes_stale(
    launch, harness
):
    process = launch()
    h = harness()
    h.wait_for_graph()
    process.wait_for_log("ready", TIMEOUT_S)
    replica = Replica()
    schedule = command_schedule()
    previous = None
    optimized_tick = 80
    for k in range(260):
        t_ns = SIM_START_NS + k * DT_NS
        msg = schedule.get(k)
        if msg is not None:
            changed = previous is None or msg != previous or k + 1 not in schedule
            h.send(msg, margin=changed)
            replica.filter.receive(m.velocity_command_from_twist(msg), t_ns - DT_NS)
            previous = msg
            if k == 60:  # two refusals, far enough apart in wall time for two log lines
                h.spin_for(1.1)
        if k == optimized_tick + 1:  # mpc_node's plan, its swinging step moved 1 cm left
            plan = replica.plan
            swing = plan.next_step_index(t_ns / 1e9 - 0.05)
            assert (
                plan.steps[swing - 1].t_ds_s
                < t_ns / 1e9 - 0.05
                < plan.steps[swing - 1].t_s_s - 0.06
            )
            moved = plan.with_step_positions(swing, plan.steps[swing].xy + [0.0, 0.01])
            stamp_ns = t_ns - DT_NS
            h.optimized_pub.publish(m.plan_to_msg(moved, stamp_ns))
            replica.optimized = (stamp_ns, moved)
            h.spin_for(DELIVERY_MARGIN_S)
        got = h.tick(t_ns)
        want = replica.update(t_ns)
        assert got == want, f"tick {k}: the node's plan differs from the in-process one"
        if k == optimized_tick + 1:
            assert got.steps[swing] == moved.steps[swing]  # the executed plan's step kept
        if k == 5:
            assert got.starts_from_stance and got.start_s == t_ns / 1e9 + 0.3  # the start
        if k in (55, 85, 160):  # constant 0.2 m/s (ramped up by 0.7 s): steps 0.18 m apart
            advance = [
                b.pose.x_m - a.pose.x_m for a, b in zip(got.steps[3:], got.steps[4:], strict=False)
            ]
            assert advance == pytest.approx([0.2 * STEPS.nominal_step_s] * len(advance))
        if k == 108:  # clamped to 0.3 m/s: 0.27 m per step
            advance = got.steps[-1].pose.x_m - got.steps[-2].pose.x_m
            assert advance == pytest.approx(STEPS.max_vx_mps * STEPS.nominal_step_s)
        if k <= 178:  # the last command arrived at tick 168: stale after 0.5 s, at 179
            assert not got.ends_standing or k < 5
        if got.is_standing_plan and k > 5:
            break
    # standing within the timeout + the ramp down (0.67 s) + three nominal steps of 0.9 s
    print(f"standing from tick {k}, {(k - 168) * 0.05:.2f} s after the last command")
    assert got.is_standing_plan and k <= 168 + 10 + 14 + round(3 * 0.9 / 0.05)
    x, y, yaw = pose_in_frame(got.stance.left, got.stance.right)
    assert (x, y, yaw) == pytest.approx((0.0, STEPS.lateral_offset_m, 0.0), abs=1e-9)
    assert got.stance.left.x_m > 1.5  # it walked: 8.5 s of commands, 0.2 to 0.3 m/s
    report = h.report(lambda d: d["standing"] == "True", "the standing report")
    assert (report["non_finite"], report["absurd"], report["rejected"]) == ("1", "1", "2")
    assert report["stale_stops"] == "1" and report["stale"] == "True"
    assert int(report["clamped_updates"]) >= 20  # the ramp to 0.3 and the 20 ticks at 0.5
    assert report["optimized_plans_used"] == "5"  # stamps 0.05 to 0.25 s old
    assert (report["missed_ticks"], report["planner_errors"]) == ("0", "0")
    assert report["level"] == DiagnosticStatus.WARN  # stale after commands
    log = process.stderr()
    assert log.count(f"refusing {m.CMD_VEL_TOPIC}") == 2
    assert "linear.x=nan" in log and "1e+06" in log
    assert "clamped to the robot's limits" in log and "ramping to zero" in log


def test_a_flood_of_commands_does_not_change_the_plan_rate(launch, harness):
    process = launch()
    h = harness()
    h.wait_for_graph()
    process.wait_for_log("ready", TIMEOUT_S)
    clock_step_ns = 5_000_000  # δ of JVRC-1; 2 s of sim time per phase, at ~2x real time
    per_phase = 400
    flood = 10_000

    def run(start: int, commands_per_clock: int) -> list[int]:
        for i in range(start, start + per_phase):
            h.clock_pub.publish(m.clock_to_msg(SIM_START_NS + i * clock_step_ns))
            for j in range(commands_per_clock):
                h.cmd_pub.publish(twist(0.1 + 0.1 * (j % 2)))
            h.executor.spin_once(timeout_sec=0.0)
            time.sleep(0.0025)
        h.spin_for(0.3)
        end_ns = SIM_START_NS + (start + per_phase) * clock_step_ns
        begin_ns = SIM_START_NS + start * clock_step_ns
        return sorted(t for t in h.plans if begin_ns <= t < end_ns)

    quiet = run(0, 0)
    h.cmd_pub.publish(twist(0.1))
    flooded = run(per_phase, flood // per_phase)
    grid = DT_NS // clock_step_ns
    assert quiet == [SIM_START_NS + i * clock_step_ns for i in range(0, per_phase, grid)]
    assert flooded == [
        SIM_START_NS + i * clock_step_ns for i in range(per_phase, 2 * per_phase, grid)
    ]  # 20 plans per sim second in both, every tick of the grid
    report = h.report(lambda d: int(d["commands"]) > 0, "a report after the flood")
    print(f"flood: the node took {report['commands']} of {flood + 1} commands")
    assert report["missed_ticks"] == "0" and report["rejected"] == "0"
    assert 0 < int(report["commands"]) <= flood + 1
    os.kill(process.process.pid, signal.SIGINT)
    assert process.process.wait(timeout=TIMEOUT_S) == 0, process.stderr()
    assert "Traceback" not in process.stderr()


@pytest.mark.parametrize(
    ("parameter", "key"),
    [
        ("command_timeout_s:=-1.0", "command_timeout_s: must be > 0"),
        ("step_in_place:=3", "step_in_place: expected a bool"),
        ("optimized_plan_timeout_s:=0.0", "optimized_plan_timeout_s: must be > 0"),
        ("initial_x_m:=left", "initial_x_m: expected a float"),
        ("steps.max_vx_mps:=-0.3", "steps.max_vx_mps"),
        ("steps.max_vxx_mps:=0.3", "steps.max_vxx_mps: unknown key"),
    ],
)
def test_a_bad_parameter_exits_with_one_line(parameter, key, dds_env):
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


# --- the node's tick in this process ----------------------------------------------------------


@pytest.fixture
def node_here(dds_env):
    """The node in this process (its own context), its clock set by hand, its tick called."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(ROBOT_FILE)], context=context)
    node = fpn.FootstepPlannerNode(context=context, start_parameter_services=False)
    published: list = []
    node.plan_pub.publish = lambda msg: published.append(m.plan_from_msg(msg))

    def tick(t_ns: int):
        node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))
        node._on_tick()
        return published[-1]

    yield node, tick
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_missed_ticks_clock_jumps_and_time_going_back(node_here):
    node, tick = node_here
    assert node.get_parameter("use_sim_time").value is True  # the default
    for k in range(40):
        node.filter.receive(VelocityCommand(0.2), SIM_START_NS + k * DT_NS)
        plan = tick(SIM_START_NS + k * DT_NS + 3_000_000)  # off the grid: stamped on it
    assert not plan.ends_standing and node.counters["missed_ticks"] == 0
    node.filter.receive(VelocityCommand(0.2), SIM_START_NS + 42 * DT_NS)
    plan = tick(SIM_START_NS + 43 * DT_NS)  # ticks 40 to 42 missed
    assert node.counters["missed_ticks"] == 3 and not plan.ends_standing
    walked = plan
    plan = tick(SIM_START_NS + 43 * DT_NS + 20 * 10**9)  # past the plan's 10 s preview
    assert node.counters["planner_errors"] == 1 and plan.is_standing_plan
    last = {step.foot: step.pose for step in walked.steps}  # its last contact of each foot
    assert (plan.stance.left, plan.stance.right) == (last[Foot.LEFT], last[Foot.RIGHT])
    plan = tick(SIM_START_NS)  # the simulation started again
    assert plan == FootstepPlan.standing(SETTINGS.initial_stance)
    assert node.filter.accepted is None and node.counters["updates"] == 43
