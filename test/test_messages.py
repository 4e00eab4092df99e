"""Message ↔ core conversions: exact round trips (through CDR bytes too), nanosecond times
against rclpy's own conversion, and robot parameters against the shipped files read by rclpy.
"""

import math
import os
import random
from dataclasses import replace

import numpy as np
import pytest
import rclpy
import rclpy.time
import yaml
from builtin_interfaces.msg import Duration, Time
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from closedloop_walking.core.config import (
    ConfigError,
    available_robots,
    config_from_dict,
    load_robot_config,
    robot_config_path,
)
from closedloop_walking.core.footsteps import (
    Foot,
    Footstep,
    FootstepPlan,
    SoleContact,
    SolePose,
    Stance,
)
from closedloop_walking.core.gait_mode import GaitIntent
from closedloop_walking.core.ismpc import IsMpc, MpcState
from closedloop_walking.core.zmp_dynamics import ZmpModel
from closedloop_walking.nodes import messages as m
from closedloop_walking.pendulum.gait import stance_at, velocity_plan

ROBOT = load_robot_config("jvrc1")
LATERAL_M = ROBOT.steps.lateral_offset_m
SS_S, DS_S = ROBOT.steps.nominal_single_support_s, ROBOT.steps.nominal_double_support_s


def over_the_wire(msg):
    """The message as a subscriber gets it: CDR bytes, then a new message object."""
    return deserialize_message(serialize_message(msg), type(msg))


# --- time -----------------------------------------------------------------------------------

NS_VALUES = [
    0,
    1,
    999_999_999,
    1_000_000_000,
    1_000_000_001,
    -1,
    -1_000_000_000,
    -1_000_000_001,
    2**52 - 1,
    (2**31 - 1) * 1_000_000_000 + 999_999_999,  # the largest Time
    -(2**31) * 1_000_000_000,  # the smallest Time
]


@pytest.mark.parametrize("ns", NS_VALUES)
def test_time_and_duration_messages_hold_nanoseconds_exactly(ns):
    if ns >= 0:
        time_msg = over_the_wire(m.time_to_msg(ns))
        assert m.time_from_msg(time_msg) == ns
        assert 0 <= time_msg.nanosec < 1_000_000_000
        assert time_msg == rclpy.time.Time(nanoseconds=ns).to_msg()
        assert rclpy.time.Time.from_msg(time_msg).nanoseconds == ns
    else:  # rclpy's Time holds no negative times: no stamp is negative
        with pytest.raises(m.MessageError, match="cannot be negative"):
            m.time_to_msg(ns)
        with pytest.raises(ValueError):
            rclpy.time.Time.from_msg(Time(sec=ns // 10**9, nanosec=ns % 10**9))
    assert m.duration_from_msg(over_the_wire(m.duration_to_msg(ns))) == ns
    assert m.time_from_msg(Time(sec=ns // 10**9, nanosec=ns % 10**9)) == ns
    assert m.duration_from_msg(Duration(sec=ns // 10**9, nanosec=ns % 10**9)) == ns


@pytest.mark.parametrize("ns", [2**31 * 1_000_000_000, -(2**31) * 1_000_000_000 - 1])
def test_times_beyond_int32_seconds_are_refused(ns):
    with pytest.raises(m.MessageError, match="int32"):
        m.duration_to_msg(ns)
    with pytest.raises(m.MessageError, match="int32" if ns > 0 else "negative"):
        m.time_to_msg(ns)


def test_seconds_round_trip_exactly_on_the_nanosecond_grid():
    rng = random.Random(0)
    samples = [rng.randrange(-(2**52) + 1, 2**52) for _ in range(20_000)]
    samples += [rng.randrange(0, 10**10) for _ in range(20_000)]  # the first 10 s
    samples += [k * 1_000_000 for k in (1, 3, 7, 10**6, 10**9)]  # 1 ms physics ticks
    for ns in samples:
        t_s = m.seconds_from_nanoseconds(ns)
        assert t_s == ns / 1e9
        assert m.nanoseconds_from_seconds(t_s) == ns
        assert m.seconds_from_nanoseconds(m.nanoseconds_from_seconds(t_s)) == t_s


def test_seconds_off_the_grid_go_to_the_nearest_nanosecond():
    assert 0.1 + 0.2 != 0.3
    assert m.nanoseconds_from_seconds(0.1 + 0.2) == 300_000_000
    assert m.nanoseconds_from_seconds(1.4999999e-9) == 1
    assert m.nanoseconds_from_seconds(-2.6e-9) == -3
    assert m.nanoseconds_from_seconds(5e-324) == 0
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(m.MessageError):
            m.nanoseconds_from_seconds(bad)


# --- pendulum state -------------------------------------------------------------------------


def random_states(n: int) -> list[MpcState]:
    rng = np.random.default_rng(1)
    special = [0.0, -0.0, 5e-324, 1e-300, 1e300, math.pi, -1.0 / 3.0]
    states = []
    for k in range(n):
        values = rng.normal(scale=10.0 ** rng.integers(-8, 4), size=8)
        values[k % 8] = special[k % len(special)]
        t_ns = int(rng.integers(0, 2**52))
        contacts = tuple(
            SoleContact(foot, since, SolePose(*rng.normal(size=3)))
            for foot, since in zip(Foot, (-math.inf, float(rng.normal())), strict=True)
        )[: k % 3]  # none, the left sole, both
        states.append(
            MpcState(t_ns / 1e9, values[0:2], values[2:4], values[4:6], values[6:8], contacts)
        )
    return states


def assert_states_equal(a: MpcState, b: MpcState) -> None:
    assert a.t_s == b.t_s
    assert a.contacts == b.contacts
    for name in ("com_xy_m", "com_velocity_xy_mps", "zmp_xy_m", "zmp_command_xy_m"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.array_equal(x, y, equal_nan=True), name
        assert np.array_equal(np.signbit(x), np.signbit(y)), name


def test_state_round_trip_is_exact():
    for state in random_states(200):
        assert_states_equal(m.mpc_state_from_msg(over_the_wire(m.mpc_state_to_msg(state))), state)


def test_state_message_layout():
    state = MpcState(12.5, np.array([1, 2]), np.array([3, 4]), np.array([5, 6]), np.array([7, 8]))
    msg = m.mpc_state_to_msg(state)
    assert (msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec) == (
        "world",
        12,
        500_000_000,
    )
    assert list(msg.name) == ["com_x", "com_y", "zmp_x", "zmp_y", "zmp_command_x", "zmp_command_y"]
    assert list(msg.position) == [1, 2, 5, 6, 7, 8]
    assert list(msg.velocity) == [3, 4, 0, 0, 0, 0]
    assert list(msg.effort) == []
    landed = SoleContact(Foot.RIGHT, 12.3, SolePose(0.5, -0.1, 0.2))
    msg = m.mpc_state_to_msg(replace(state, contacts=(landed,)))
    assert list(msg.name)[6:] == [
        "right_contact_x", "right_contact_y", "right_contact_yaw", "right_contact_since"
    ]  # fmt: skip
    assert list(msg.position)[6:] == [0.5, -0.1, 0.2, 12.3]
    assert list(msg.velocity)[6:] == [0.0] * 4


def test_a_sole_with_a_missing_contact_channel_is_not_on_the_ground():
    """Only a sole with all four channels is decoded; an older publisher (no contact
    channels) gives no contacts."""
    landed = SoleContact(Foot.LEFT, -math.inf, SolePose(0.0, 0.1, 0.0))
    state = MpcState(1.0, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), (landed,))
    msg = m.mpc_state_to_msg(state)
    assert m.mpc_state_from_msg(msg).contacts == (landed,)
    del msg.name[-1], msg.position[-1], msg.velocity[-1]
    assert m.mpc_state_from_msg(msg).contacts == ()


def test_state_channels_are_found_by_name_and_nan_passes_through():
    state = MpcState(0.05, np.array([0.1, math.nan]), np.zeros(2), np.ones(2), np.full(2, 2.0))
    msg = m.mpc_state_to_msg(state)
    order = [5, 0, 3, 1, 4, 2]
    msg.name = [msg.name[i] for i in order] + ["dcm_x"]
    msg.position = [msg.position[i] for i in order] + [9.0]
    msg.velocity = [msg.velocity[i] for i in order] + [0.0]
    assert_states_equal(m.mpc_state_from_msg(msg), state)


@pytest.mark.parametrize("defect", ["missing", "lengths", "frame"])
def test_malformed_states_are_refused(defect):
    msg = m.mpc_state_to_msg(random_states(1)[0])
    if defect == "missing":
        msg.name = ["com_x", "com_y", "zmp_x", "zmp_y", "zmp_command_x", "zmp_command"]
    elif defect == "lengths":
        msg.velocity = [0.0, 0.0]
    else:
        msg.header.frame_id = "odom"
    with pytest.raises(m.MessageError):
        m.mpc_state_from_msg(msg)


# --- footstep plans -------------------------------------------------------------------------


def turning_plan() -> FootstepPlan:
    stance = stance_at(0.3, -0.2, 0.7, LATERAL_M)
    return velocity_plan(stance, 1.25, 0.1, 0.02, 0.3, 6, SS_S, DS_S, LATERAL_M)


def under_way_plan() -> FootstepPlan:
    """A plan already walking: steps[0] is the previous support, and it does not stop."""
    steps = (
        Footstep(Foot.RIGHT, SolePose(0.41, -0.095, -0.05), 10.2, 10.9),
        Footstep(Foot.LEFT, SolePose(0.6 + 1e-17, 0.095, 0.1), 11.1, 11.8),
        Footstep(Foot.RIGHT, SolePose(0.8, -0.0950000000001, 1.0 / 3.0), 12.0, 12.7),
    )
    stance = Stance(SolePose(0.2, 0.095, 0.0), SolePose(0.41, -0.095, -0.05))
    return FootstepPlan(stance, 9.9, steps, ends_standing=False, starts_from_stance=False)


def walking_on_plan() -> FootstepPlan:
    """From stance, walking without stopping (the planner extends it as it goes)."""
    stopping = PLANS_BASE["walking"]
    return FootstepPlan(stopping.stance, stopping.start_s, stopping.steps[:-1], ends_standing=False)


def under_way_stopping_plan() -> FootstepPlan:
    """Already walking, then stopping: the last step closes beside the previous one."""
    walking = under_way_plan()
    last = walking.steps[-1]
    closing = Footstep(Foot.LEFT, SolePose(0.8, 0.095, 1.0 / 3.0), 12.9, 12.9)
    return FootstepPlan(
        walking.stance,
        walking.start_s,
        walking.steps[:-1] + (last, closing),
        ends_standing=True,
        starts_from_stance=False,
    )


PLANS_BASE = {
    "standing": FootstepPlan.standing(stance_at(0.0, 0.0, 0.0, LATERAL_M)),
    "standing turned": FootstepPlan.standing(stance_at(-1.0, 2.0, -2.5, LATERAL_M)),
    "walking": velocity_plan(
        stance_at(0.0, 0.0, 0.0, LATERAL_M), 0.5, 0.2, 0.0, 0.0, 8, SS_S, DS_S, LATERAL_M
    ),
    "sideways": velocity_plan(
        stance_at(0.0, 0.0, 0.0, LATERAL_M), 0.5, 0.0, -0.05, 0.0, 3, SS_S, DS_S, LATERAL_M
    ),
    "turning": turning_plan(),
    "under way": under_way_plan(),
}
PLANS = {
    **PLANS_BASE,
    "walking on": walking_on_plan(),
    "under way, stopping": under_way_stopping_plan(),
}


@pytest.mark.parametrize("name", PLANS)
def test_plan_round_trip_is_exact(name):
    plan = PLANS[name]
    assert plan.is_standing_plan == name.startswith("standing")
    back = m.plan_from_msg(over_the_wire(m.plan_to_msg(plan, stamp_ns=123_456_789_012)))
    assert back == plan
    assert [s.foot for s in back.steps] == [s.foot for s in plan.steps]


def test_standing_plan_keeps_an_infinite_start():
    plan = PLANS["standing"]
    assert plan.start_s == math.inf
    msg = over_the_wire(m.plan_to_msg(plan))
    assert list(msg.points[0].positions) == [-1.0, 1.0, 1.0, 0.0, 0.0, math.inf]
    assert m.plan_from_msg(msg).start_s == math.inf


def test_plan_message_layout():
    plan = PLANS["walking"]
    msg = m.plan_to_msg(plan, stamp_ns=2_000_000_001)
    assert msg.header.frame_id == "world"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (2, 1)
    assert list(msg.joint_names) == ["foot", "x", "y", "yaw", "t_ds", "t_s"]
    assert len(msg.points) == 3 + len(plan.steps)
    left = plan.stance.left
    assert list(msg.points[1].positions) == [0.0, left.x_m, left.y_m, left.yaw_rad, 0.0, 0.0]
    step = plan.steps[2]
    assert list(msg.points[5].positions) == [
        m.FOOT_CODES[step.foot],
        step.pose.x_m,
        step.pose.y_m,
        step.pose.yaw_rad,
        step.t_ds_s,
        step.t_s_s,
    ]


def test_plan_columns_are_found_by_name():
    plan = PLANS["turning"]
    msg = m.plan_to_msg(plan)
    order = [5, 3, 0, 4, 1, 2]
    msg.joint_names = [msg.joint_names[i] for i in order]
    for point in msg.points:
        point.positions = [point.positions[i] for i in order]
    assert m.plan_from_msg(msg) == plan


def _break_plan(msg, defect):
    if defect == "names":
        msg.joint_names = ["foot", "x", "y", "theta", "t_ds", "t_s"]
    elif defect == "rows":
        msg.points = msg.points[:2]
    elif defect == "row length":
        msg.points[4].positions = [0.0, 1.0]
    elif defect == "foot code":
        msg.points[4].positions[0] = 2.0
    elif defect == "plan row":
        msg.points[0].positions[0] = 0.0
    elif defect == "stance order":
        msg.points[1], msg.points[2] = msg.points[2], msg.points[1]
    elif defect == "flag":
        msg.points[0].positions[1] = 0.5
    elif defect == "phase times":  # PlanError: t_s^3 before t_ds^3
        msg.points[6].positions[5] = msg.points[6].positions[4] - 0.1
    else:
        msg.header.frame_id = ""


@pytest.mark.parametrize(
    "defect",
    [
        "names",
        "rows",
        "row length",
        "foot code",
        "plan row",
        "stance order",
        "flag",
        "phase times",
        "frame",
    ],
)
def test_malformed_plans_are_refused(defect):
    msg = m.plan_to_msg(PLANS["walking"])
    _break_plan(msg, defect)
    with pytest.raises(m.MessageError):
        m.plan_from_msg(msg)


# --- MPC outputs ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def solution():
    """One IS-MPC update in the first single support of the walking plan."""
    mpc = IsMpc(
        ROBOT.mpc,
        ROBOT.omega_per_s,
        ZmpModel(ROBOT.zmp_model.lambda_per_s, ROBOT.zmp_model.delay_s),
        ROBOT.feet,
        ROBOT.steps,
    )
    support = PLANS["walking"].steps[0].xy
    state = MpcState(0.8, 0.3 * support, np.array([0.05, -0.1]), 0.9 * support, support)
    return mpc.solve(state, PLANS["walking"])


def test_zmp_reference_round_trip_is_exact(solution):
    reference = solution.zmp_reference_xy_m
    msg = over_the_wire(m.zmp_reference_to_msg(reference, 800_000_000))
    assert (msg.header.frame_id, msg.point.z) == ("world", 0.0)
    stamp_ns, back = m.zmp_reference_from_msg(msg)
    assert stamp_ns == 800_000_000
    assert np.array_equal(back, reference)


def test_prediction_round_trip_is_exact(solution):
    prediction = m.prediction_from_solution(solution)
    back = m.prediction_from_msg(over_the_wire(m.prediction_to_msg(prediction)))
    assert back.stamp_ns == prediction.stamp_ns == 800_000_000
    assert back.sample_offsets_ns == prediction.sample_offsets_ns
    for name in ("zmp_xy_m", "com_xy_m", "dcm_xy_m"):
        assert np.array_equal(getattr(back, name), getattr(prediction, name)), name


def test_prediction_carries_the_solution(solution):
    prediction = m.prediction_from_solution(solution)
    n = ROBOT.mpc.control_samples
    assert prediction.sample_offsets_ns == tuple(25_000_000 + 50_000_000 * k for k in range(n + 1))
    np.testing.assert_allclose(
        prediction.sample_times_s, solution.sample_times_s, rtol=0, atol=1e-15
    )
    assert np.array_equal(prediction.zmp_xy_m, solution.zmp_xy_m)
    assert np.array_equal(prediction.com_xy_m, solution.com_xy_m)
    assert np.array_equal(prediction.dcm_xy_m, solution.dcm_xy_m)
    msg = m.prediction_to_msg(prediction)
    assert list(msg.joint_names) == [
        "zmp_x", "zmp_y", "com_x", "com_y", "dcm_x", "dcm_y",
        "zmp_input_x", "zmp_input_y", "zmp_reference_x", "zmp_reference_y",
    ]  # fmt: skip
    k = 7
    assert list(msg.points[k].positions) == [
        *solution.zmp_xy_m[k],
        *solution.com_xy_m[k],
        *solution.dcm_xy_m[k],
        *solution.inputs_xy_m[k],
        *solution.references_xy_m[k],
    ]
    assert all(math.isnan(v) for v in msg.points[n].positions[6:])  # no input after C
    assert (msg.points[k].time_from_start.sec, msg.points[k].time_from_start.nanosec) == (
        0,
        375_000_000,
    )
    back = m.prediction_from_msg(msg)  # what force_distribution_node and wbc_node read
    assert np.array_equal(back.inputs_xy_m, solution.inputs_xy_m)
    assert np.array_equal(back.references_xy_m[0], solution.zmp_reference_xy_m)
    failed = m.prediction_from_msg(m.prediction_to_msg(m.failed_prediction(5)))
    assert failed.failed and failed.inputs_xy_m is None and not prediction.failed


def test_foot_references_round_trip_is_exact():
    from closedloop_walking.core.walking_controller import FootReferences

    rng = np.random.default_rng(3)
    refs = FootReferences(
        np.array([0.1, 0.15, 0.2]),
        {Foot.LEFT: rng.normal(size=3) * 300, Foot.RIGHT: rng.normal(size=3) * 300},
        {Foot.LEFT: rng.normal(size=(3, 2)) * 0.05, Foot.RIGHT: rng.normal(size=(3, 2)) * 0.05},
    )
    stamp, back = m.foot_references_from_msg(m.foot_references_to_msg(refs, 150_000_000))
    assert stamp == 150_000_000 and np.array_equal(back.times_s, refs.times_s)
    for foot in Foot:
        assert np.array_equal(back.force_n[foot], refs.force_n[foot])
        assert np.array_equal(back.cop_in_sole_xy_m[foot], refs.cop_in_sole_xy_m[foot])
    # held between samples: before the second sample the first one, after the last the last
    assert back.at(0.149)[Foot.LEFT].force_n[2] == refs.force_n[Foot.LEFT][0]
    assert back.at(9.0)[Foot.RIGHT].force_n[2] == refs.force_n[Foot.RIGHT][2]
    assert m.foot_references_from_msg(m.foot_references_to_msg(None, 5)) == (5, None)


def test_optimized_plan_round_trip_is_exact(solution):
    assert solution.optimized_steps  # the MPC moved some steps: positions off any grid
    plan = solution.plan
    assert plan != PLANS["walking"]
    assert m.plan_from_msg(over_the_wire(m.plan_to_msg(plan, 800_000_000))) == plan


# --- robot parameters -----------------------------------------------------------------------


def shipped_parameters(robot: str) -> dict:
    document = yaml.safe_load(robot_config_path(robot).read_text(encoding="utf-8"))
    return document["/**"]["ros__parameters"]


@pytest.mark.parametrize("robot", available_robots())
def test_flatten_and_nest_invert_each_other(robot):
    nested = shipped_parameters(robot)
    flat = m.flatten_parameters(nested)
    assert "body.mass_kg" in flat and all(not isinstance(v, dict) for v in flat.values())
    assert m.nest_parameters(flat) == nested


def test_nesting_refuses_a_name_that_is_a_value_and_a_section():
    with pytest.raises(ConfigError, match=r"^body: is both"):
        m.nest_parameters({"body": 1.0, "body.mass_kg": 2.0})
    with pytest.raises(ConfigError, match=r"^body: is both"):
        m.nest_parameters({"body.mass_kg": 2.0, "body": 1.0})


@pytest.fixture
def ros_args_node(monkeypatch):
    """Factory: an rclpy node, in its own context, given a command line (like a node's)."""
    monkeypatch.setenv("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")  # no shared-memory files
    monkeypatch.setenv("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    if "HOME" not in os.environ and "ROS_LOG_DIR" not in os.environ:
        monkeypatch.setenv("ROS_LOG_DIR", os.path.join(os.getcwd(), "log", "ros"))
    made = []

    def make(args):
        context = Context()
        rclpy.init(args=args, context=context)
        node = Node(
            "mpc_node",
            context=context,
            automatically_declare_parameters_from_overrides=True,
            start_parameter_services=False,
            enable_rosout=False,
        )
        made.append((context, node))
        return node

    yield make
    for context, node in made:
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.parametrize("robot", available_robots())
def test_parameters_read_by_rclpy_give_back_the_robot_file(robot, ros_args_node):
    path = str(robot_config_path(robot))
    node = ros_args_node(["--ros-args", "--params-file", path, "-p", "use_sim_time:=true"])
    flat = {name: p.value for name, p in node.get_parameters_by_prefix("").items()}
    assert flat["use_sim_time"] is True
    nested = m.robot_parameters(flat)
    assert nested == shipped_parameters(robot)
    assert config_from_dict(nested, path) == load_robot_config(robot)


def test_a_baselines_own_stabilizer_gains_reach_a_node_through_rclpy(ros_args_node, tmp_path):
    """``stabilizer.<scheme>`` subsections are valid in a ROS parameter file: rclpy reads
    them as ``stabilizer.open_loop_stabilizer.dcm_prop_gain``, and they nest back."""
    document = yaml.safe_load(robot_config_path("jvrc1").read_text(encoding="utf-8"))
    own = {"dcm_prop_gain": 6.0, "dcm_deriv_gain_s": 0.01}
    document["/**"]["ros__parameters"]["stabilizer"] = {"open_loop_stabilizer": own}
    path = tmp_path / "own.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    node = ros_args_node(["--ros-args", "--params-file", str(path)])
    flat = {name: p.value for name, p in node.get_parameters_by_prefix("").items()}
    assert flat["stabilizer.open_loop_stabilizer.dcm_prop_gain"] == 6.0
    robot = m.robot_config_from_parameters(flat, str(path))
    assert robot == load_robot_config(path)
    assert robot.stabilizer.for_scheme("open-loop-stabilizer").dcm_prop_gain == 6.0


def test_robot_config_from_parameters_leaves_out_the_node_parameters(ros_args_node):
    path = str(robot_config_path("jvrc1"))
    node = ros_args_node(["--ros-args", "--params-file", path, "-p", "seed:=3", "-p", "x.y:=1.0"])
    flat = {name: p.value for name, p in node.get_parameters_by_prefix("").items()}
    robot = m.robot_config_from_parameters(flat, path, {"seed", "x.y"})
    assert robot == load_robot_config("jvrc1")
    with pytest.raises(ConfigError, match=r"jvrc1.yaml: seed: unknown key"):
        m.robot_config_from_parameters(flat, path, {"x.y"})
    with pytest.raises(ConfigError, match=r"use_sim_time: expected a bool, got str"):
        m.robot_config_from_parameters({**flat, "use_sim_time": "yes"}, path, {"seed", "x.y"})


# --- simulation -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def simulated():
    """A JVRC-1 simulator 0.3 s after a sideways and twisting push: every field is non-zero."""
    import mujoco

    from sim_bridge.disturbances import Push
    from sim_bridge.simulator import Simulator

    sim = Simulator(ROBOT)
    sim.schedule_push(Push("PELVIS_S", 0.1, 0.05, (30.0, 60.0, 0.0), (0.0, 0.0, 15.0)))
    for _ in range(60):
        observation = sim.step()
    local = np.empty(6)  # MuJoCo's own twist of the base frame in its axes, for the odometry
    body = sim.built.base_body_id
    mujoco.mj_objectVelocity(sim.model, sim.data, mujoco.mjtObj.mjOBJ_XBODY, body, local, 1)
    return sim, observation, (local, sim.data.xmat[body].reshape(3, 3).copy())


def test_clock_round_trip_is_exact():
    for ns in NS_VALUES:
        if ns >= 0:
            assert m.clock_from_msg(over_the_wire(m.clock_to_msg(ns))) == ns


def test_joint_state_round_trip_is_exact(simulated):
    sim, obs, _ = simulated
    msg = over_the_wire(m.joint_state_to_msg(obs.time_ns, sim.readings(obs).joints))
    stamp_ns, sample = m.joint_state_from_msg(msg)
    assert stamp_ns == obs.time_ns == 300_000_000
    assert sample.names == sim.joint_names and len(sample.names) == 32
    assert np.array_equal(sample.positions_rad, obs.joint_positions_rad)
    assert np.array_equal(sample.velocities_radps, obs.joint_velocities_radps)
    assert np.array_equal(sample.efforts_nm, obs.joint_torques_nm)
    assert np.abs(obs.joint_velocities_radps).max() > 1e-3  # the push moved the joints
    msg.effort = msg.effort[:-1]
    with pytest.raises(m.MessageError, match="32 names but 32 positions, 32 velocities and 31"):
        m.joint_state_from_msg(msg)


def test_foot_wrench_round_trip_is_exact_and_carries_the_weight(simulated):
    sim, obs, _ = simulated
    total_fz = 0.0
    for foot, frame in zip(obs.feet, m.SOLE_FRAMES, strict=True):
        msg = over_the_wire(m.wrench_to_msg(foot.force_n, foot.torque_nm, obs.time_ns, frame))
        wrench = m.wrench_from_msg(msg)
        assert (wrench.stamp_ns, wrench.frame_id) == (obs.time_ns, frame)
        assert np.array_equal(wrench.force_n, foot.force_n)
        assert np.array_equal(wrench.torque_nm, foot.torque_nm)
        total_fz += msg.wrench.force.z
    assert m.SOLE_FRAMES == ("left_sole", "right_sole")
    assert total_fz == pytest.approx(sim.mass_kg * 9.81, rel=0.3)  # +Fz up, both feet loaded


def test_imu_round_trip_is_exact_and_orders_the_quaternion_xyzw(simulated):
    _, obs, _ = simulated
    msg = over_the_wire(m.imu_to_msg(obs.imu, obs.time_ns, "gyrometer"))
    w, x, y, z = obs.imu.orientation_wxyz
    q = msg.orientation
    assert (q.x, q.y, q.z, q.w) == (x, y, z, w) and abs(w) > 0.9  # nearly upright
    assert msg.header.frame_id == "gyrometer"
    stamp_ns, imu = m.imu_from_msg(msg)
    assert stamp_ns == obs.time_ns
    for name in ("orientation_wxyz", "angular_velocity_radps", "linear_acceleration_mps2"):
        assert np.array_equal(getattr(imu, name), getattr(obs.imu, name)), name


def test_odometry_twist_is_in_the_base_frame_and_round_trips(simulated):
    _, obs, (local, world_from_base) = simulated
    msg = over_the_wire(m.odometry_to_msg(obs.base, obs.time_ns))
    assert (msg.header.frame_id, msg.child_frame_id) == ("world", "base_link")
    twist = msg.twist.twist
    angular = [twist.angular.x, twist.angular.y, twist.angular.z]
    linear = [twist.linear.x, twist.linear.y, twist.linear.z]
    np.testing.assert_allclose(angular, local[:3], rtol=0, atol=1e-12)  # MuJoCo, local frame
    expected = world_from_base.T @ obs.base.linear_velocity_mps  # MuJoCo's rotation matrix
    np.testing.assert_allclose(linear, expected, rtol=0, atol=1e-12)
    assert np.linalg.norm(obs.base.angular_velocity_radps) > 0.01  # a real rotation to test
    stamp_ns, base = m.odometry_from_msg(msg)
    assert stamp_ns == obs.time_ns
    assert np.array_equal(base.position_m, obs.base.position_m)
    assert np.array_equal(base.quat_wxyz, obs.base.quat_wxyz)
    np.testing.assert_allclose(base.linear_velocity_mps, obs.base.linear_velocity_mps, atol=1e-15)
    np.testing.assert_allclose(
        base.angular_velocity_radps, obs.base.angular_velocity_radps, atol=1e-15
    )
    msg.child_frame_id = "pelvis"
    with pytest.raises(m.MessageError, match="child_frame_id"):
        m.odometry_from_msg(msg)


def test_rotation_of_a_quaternion_matches_mujoco():
    import mujoco

    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        expected = np.empty(9)
        mujoco.mju_quat2Mat(expected, q)
        np.testing.assert_allclose(m.rotation_from_wxyz(q), expected.reshape(3, 3), atol=1e-15)


def test_joint_command_round_trip_is_exact_and_checks_counts(simulated):
    sim, _, _ = simulated
    names = list(reversed(sim.joint_names))
    positions = np.random.default_rng(1).normal(size=len(names))
    positions[3] = math.nan  # passes: refusing it is the simulator's job
    command = m.joint_command_from_msg(over_the_wire(m.joint_command_to_msg(names, positions, 7)))
    assert command.stamp_ns == 7 and command.names == tuple(names)
    assert np.array_equal(command.positions_rad, positions, equal_nan=True)
    msg = m.joint_command_to_msg(names, positions[:-1])
    with pytest.raises(m.MessageError, match="32 names but 31 positions"):
        m.joint_command_from_msg(msg)


def test_odometry_twist_of_a_base_turned_left_by_90_degrees():
    from closedloop_walking.core.robot_io import BaseState

    half = math.sqrt(0.5)  # yaw +90 deg: base x = world y, base y = world -x
    base = BaseState(np.zeros(3), np.array([half, 0, 0, half]), np.array([1.0, 2, 3]), np.zeros(3))
    twist = m.odometry_to_msg(base, 0).twist.twist.linear
    np.testing.assert_allclose([twist.x, twist.y, twist.z], [2.0, -1.0, 3.0], atol=1e-15)


# --- velocity command -----------------------------------------------------------------------


def test_velocity_command_round_trip_is_exact_and_uses_the_rep103_fields():
    from geometry_msgs.msg import Twist

    from closedloop_walking.core.footstep_planner import VelocityCommand

    rng = random.Random(6)
    commands = [VelocityCommand(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-2, 2))]
    commands += [VelocityCommand(0.2), VelocityCommand(-0.0, 5e-324, -1e300), VelocityCommand()]
    for command in commands:
        msg = over_the_wire(m.velocity_command_to_twist(command))
        assert isinstance(msg, Twist)
        assert (msg.linear.x, msg.linear.y, msg.angular.z) == (
            command.vx_mps,
            command.vy_mps,
            command.wz_radps,
        )
        assert (msg.linear.z, msg.angular.x, msg.angular.y) == (0.0, 0.0, 0.0)
        back = m.velocity_command_from_twist(msg)
        assert back == command
        assert math.copysign(1.0, back.vx_mps) == math.copysign(1.0, command.vx_mps)
    twist = Twist()
    twist.linear.x, twist.linear.z, twist.angular.x, twist.angular.z = math.inf, 9.0, 9.0, math.nan
    back = m.velocity_command_from_twist(over_the_wire(twist))
    assert back.vx_mps == math.inf and math.isnan(back.wz_radps)  # passed on, not refused
    assert back.vy_mps == 0.0 and not back.step_in_place


def test_the_followed_command_round_trips_with_its_stamp_and_the_base_frame():
    from geometry_msgs.msg import TwistStamped

    from closedloop_walking.core.footstep_planner import VelocityCommand

    command = VelocityCommand(0.25, -0.05, 0.125)
    msg = over_the_wire(m.followed_command_to_msg(command, 2_475_000_001))
    assert isinstance(msg, TwistStamped) and msg.header.frame_id == m.BASE_FRAME
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (2, 475_000_001)
    assert m.followed_command_from_msg(msg) == (2_475_000_001, command)


def test_topic_names_are_relative_and_resolve_in_a_namespace():
    names = [getattr(m, name) for name in dir(m) if name.endswith("_TOPIC")]
    names += [*m.FOOT_WRENCH_TOPICS]
    assert names and not [name for name in names if name.startswith("/")]
    assert m.resolved_topic(m.JOINT_STATES_TOPIC) == "/joint_states"
    assert m.resolved_topic(m.JOINT_STATES_TOPIC, "/robot1") == "/robot1/joint_states"
    assert m.resolved_topic("/rosout", "/robot1") == "/rosout"  # absolute stays
    assert m.relative_topic("/robot1/left_foot/wrench", "/robot1/") == "left_foot/wrench"
    assert m.relative_topic("/robot2/imu", "/robot1") == "/robot2/imu"  # not under it
    assert m.relative_topic("/imu") == "imu"
    assert m.clock_remapping("/") == []
    assert m.clock_remapping("robot1") == ["-r", "/clock:=/robot1/clock"]
    for bad in ("/1robot", "/a//b", "/a-b"):
        with pytest.raises(ValueError, match="namespace"):
            m.namespace_name(bad)


@pytest.mark.parametrize(
    "intent", [GaitIntent(), GaitIntent(7.35, False), GaitIntent(stopping=True)]
)
def test_the_gait_intent_round_trips_with_its_stamp(intent):
    msg = over_the_wire(m.gait_intent_to_msg(intent, 3_050_000_000))
    assert msg.header.frame_id == m.WORLD_FRAME and list(msg.name) == list(m.GAIT_CHANNELS)
    assert m.gait_intent_from_msg(msg) == (3_050_000_000, intent)


def test_a_malformed_gait_intent_is_refused():
    msg = m.gait_intent_to_msg(GaitIntent(stopping=True), 0)
    msg.position = [1.0, 0.5]
    with pytest.raises(m.MessageError, match="stopping must be 0 or 1"):
        m.gait_intent_from_msg(msg)
    msg.name, msg.position = ["stopping"], [1.0]
    with pytest.raises(m.MessageError, match="channels"):
        m.gait_intent_from_msg(msg)


@pytest.mark.parametrize("frame", ["", "w", "world", "odom_frame"])
def test_the_serialized_odometry_and_clock_readers_match_the_deserialized_messages(frame):
    """An observer of every tick reads /clock and the odometry's pose from the bytes of a raw
    subscription: exactly what deserializing gives, whatever the frames' lengths (CDR
    alignment)."""
    from closedloop_walking.core.robot_io import BaseState

    base = BaseState(
        np.array([0.1, -2.5, 0.83]), np.array([0.9, 0.1, -0.3, 0.2]) / np.sqrt(0.95),
        np.array([0.2, 0.0, -0.1]), np.array([0.0, 0.3, 0.1]),
    )  # fmt: skip
    msg = m.odometry_to_msg(base, 12_345_678_901)
    expected_ns, expected = m.odometry_from_msg(over_the_wire(msg))
    msg.header.frame_id, msg.child_frame_id = frame, frame[::-1] + "xy"
    stamp_ns, position, quat = m.odometry_pose_from_cdr(serialize_message(msg))
    assert stamp_ns == expected_ns == 12_345_678_901
    assert np.array_equal(position, expected.position_m)
    assert np.array_equal(quat, expected.quat_wxyz)
    assert m.clock_ns_from_cdr(serialize_message(m.clock_to_msg(7_000_000_123))) == 7_000_000_123
    with pytest.raises(m.MessageError):
        m.clock_ns_from_cdr(b"\x00\x00\x00\x00")
