"""``closedloop-walking plot BAG`` and ``summary BAG``: the report of a recorded bringup.

One bringup of JVRC-1 (3.5 s of sim time at 0.2 m/s, command until 2.5 s), recorded to MCAP.
Checked against ground truth that does not go through the report's code: bringup's own
``summary.json`` (the same odometry, received live: distance and final position to 1e-9);
the definition of the ZMP (no horizontal moment of the ground reaction about it) on the
bag's raw wrenches, read with rosbags, at the soles' poses by MuJoCo's kinematics; and the
in-process loop started one tick late, which the DDS walk is (``test_bringup.py``): its
plan's ZMP rectangle centres, its ZMP, its base and its whole-body QP's touchdowns. Then
the CLI: the PNGs written, one-line errors with exit code 1. Isolation as in the other node
tests: this module's ROS domain, UDP-only Fast DDS.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from dds_isolation import dds_settings
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from closedloop_walking import bag as rosbag
from closedloop_walking.bringup import BringupSpec
from closedloop_walking.cli import main
from closedloop_walking.core.config import load_robot_config, robot_config_path
from closedloop_walking.core.sensor_map import SensorMap
from closedloop_walking.core.walking_controller import WalkingController
from closedloop_walking.humanoid.bag_report import (
    SERIES_NOT_IN_BAG,
    _relaxed_updates,
    bag_result,
    read_bag,
    recording_of,
)
from closedloop_walking.humanoid.simulate import (
    _feet,
    _planar,
    _sole_pose,
    _true_zmp,
    zmp_rectangle_centre,
)
from closedloop_walking.nodes import messages as m
from sim_bridge.simulator import Simulator

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot_config("jvrc1")
CLI = Path(sys.executable).with_name("closedloop-walking")
DURATION_S, STOP_S, VX_MPS = 3.5, 2.5, 0.2
TICK_NS = 5_000_000  # JVRC-1's δ
TIMEOUT_S = 150.0
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """One recorded bringup: (bag directory, bringup's summary)."""
    out = tmp_path_factory.mktemp("bringup")
    env = {**os.environ, **dds_settings(70, tmp_path_factory.mktemp("ros_log"))}
    base = [str(CLI)] if CLI.exists() else [sys.executable, "-m", "closedloop_walking.cli"]
    done = subprocess.run(
        [*base, "bringup", "--robot", "jvrc1", "--duration", str(DURATION_S), "--stop",
         str(STOP_S), "--vx", str(VX_MPS), "--record", str(out / "bag"), "--out", str(out)],
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=TIMEOUT_S,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    return out / "bag", json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def report(walk):
    """The bag's (summary, series, soles), through the CLI's reader, up to the run's end."""
    bag, _ = walk
    messages, counts = read_bag(bag)
    return bag_result(recording_of(messages), ROBOT, counts, bag, DURATION_S)


def test_the_summary_of_the_bag_is_bringups_summary(walk, tmp_path, capsys):
    bag, live = walk
    assert main(["summary", str(bag), "--until", str(DURATION_S), "--out", str(tmp_path)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith("jvrc1: ok, 3.5 s, ") and "3 steps" in line, line
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["robot"] == "jvrc1" and summary["fell"] is live["fell"] is False
    assert summary["duration_s"] == live["duration_s"] == DURATION_S
    for key in ("final_base_xy", "max_base_tilt_deg"):
        assert np.allclose(summary[key], live[key], rtol=0.0, atol=1e-9), key
    odometry = _odometry(bag)  # the start: the bag's first odometry
    first_ns, first = min(odometry.items())
    assert summary["first_tick_s"] == first_ns / 1e9
    final = np.array(summary["final_base_xy"])
    assert summary["distance_m"] == pytest.approx(np.linalg.norm(final - first[:2]), abs=1e-12)
    assert np.allclose(odometry[round(DURATION_S * 1e9)], live["final_base_xyz"], atol=1e-12)
    same_start = live["first_tick_s"] == summary["first_tick_s"]
    if same_start:  # bringup started from the same odometry (on a busy machine it may have
        # received tick 0, published before the recorder subscribed: the bag starts at δ)
        assert summary["distance_m"] == pytest.approx(live["distance_m"], abs=1e-9)
    assert summary["distance_m"] > 0.5
    # the command the planner followed: bringup's script, 0.2 m/s straight ahead from the
    # start (yaw ψ ~ 0), zero from its update at --stop exactly (not a /cmd_vel that arrives
    # when the machine's load lets it); bringup's commanded path is the same
    segments = summary["command_segments"]
    assert summary["command_source"] == m.FOLLOWED_COMMAND_TOPIC
    assert [s["vx_mps"] for s in segments] == [VX_MPS, 0.0] and segments[0]["from_s"] == 0.0
    assert segments[1]["from_s"] == STOP_S
    assert np.allclose(summary["commanded_final_xy"], live["commanded_final_xy"], atol=1e-9)
    quat = next(msg for _, msg in _messages(bag, [m.ODOM_TOPIC])).pose.pose.orientation
    yaw = 2.0 * np.arctan2(quat.z, quat.w)  # the base starts upright
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    commanded = first[:2] + VX_MPS * STOP_S * heading
    assert np.allclose(summary["commanded_final_xy"], commanded, atol=1e-6)
    assert summary["bag"]["message_counts"] == live["bag"]["message_counts"]
    assert set(summary["series_not_in_bag"]) == set(SERIES_NOT_IN_BAG)  # mpc_node's reference
    assert "timings_ms" in summary["not_in_bag"] and summary["mujoco_warnings"] == {}
    assert summary["diagnostics"]["wbc_node: state estimation and whole-body control"]["ticks"]
    # mpc_node's count on /diagnostics: (36) held at every update of this walk, as in process
    assert summary["relaxed_updates"] == 0 and "relaxed_updates" not in summary["not_in_bag"]


def test_the_relaxed_updates_of_a_bag_are_the_sum_of_the_nodes_last_counts():
    """Whichever node runs the IS-MPC (mpc_node, or walking_controller_node alone) reports
    its count; a bag without any has none (the summary then says why, in not_in_bag)."""
    diagnostics = {
        "mpc_node: closed-loop IS-MPC": {"updates": "80", "relaxed_updates": "3"},
        "wbc_node: state estimation and whole-body control": {"ticks": "700"},
        "walking_controller_node: walking controller": {"relaxed_updates": "2"},
    }
    assert _relaxed_updates(diagnostics) == 5
    assert _relaxed_updates({"sim_bridge_node: MuJoCo simulation": {"timeouts": "0"}}) is None


def _messages(bag: Path, topics: list[str]) -> list[tuple[str, object]]:
    """``(topic, message)`` of ``topics`` in log-time order, as rosbags reads them."""
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if m.relative_topic(c.topic) in topics]
        assert connections, f"none of {topics} in {bag}"
        return [(m.relative_topic(c.topic), reader.deserialize(raw, c.msgtype))
                for c, _, raw in reader.messages(connections)]  # fmt: skip


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def _odometry(bag: Path) -> dict[int, np.ndarray]:
    """Base position [m] by stamp [ns] of the bag's odometry."""
    positions = {}
    for _, msg in _messages(bag, [m.ODOM_TOPIC]):
        p = msg.pose.pose.position
        positions[_stamp_ns(msg)] = np.array([p.x, p.y, p.z])
    return positions


def _raw(bag: Path, stamps: set[int]) -> dict[int, dict]:
    """The odometry, joint states and wrenches at ``stamps``, by topic."""
    found: dict[int, dict] = {t: {} for t in stamps}
    topics = [m.ODOM_TOPIC, m.JOINT_STATES_TOPIC, *m.FOOT_WRENCH_TOPICS]
    for topic, msg in _messages(bag, topics):
        if _stamp_ns(msg) in found:
            found[_stamp_ns(msg)][topic] = msg
    return found


def _soles_by_mujoco(sim: Simulator, odom, joints) -> list[tuple[np.ndarray, np.ndarray]]:
    """World (position, rotation) of both sole sites with the base at the odometry's pose
    and the joints at the joint states' angles (MuJoCo kinematics)."""
    model, data, built = sim.model, sim.data, sim.built
    free = int(np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)[0])
    root, base = int(model.jnt_bodyid[free]), built.base_body_id
    assert model.body_parentid[base] == root and model.body_jntnum[base] == 0
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    base_pos, base_quat = np.array([p.x, p.y, p.z]), np.array([q.w, q.x, q.y, q.z])
    inverse_pos, inverse_quat = np.zeros(3), np.zeros(4)
    mujoco.mju_negPose(inverse_pos, inverse_quat, model.body_pos[base], model.body_quat[base])
    adr = model.jnt_qposadr[free]
    mujoco.mju_mulPose(data.qpos[adr : adr + 3], data.qpos[adr + 3 : adr + 7], base_pos,
                       base_quat, inverse_pos, inverse_quat)  # fmt: skip
    index = {name: i for i, name in enumerate(joints.name)}
    data.qpos[built.qpos_addresses] = [joints.position[index[n]] for n in sim.joint_names]
    mujoco.mj_kinematics(model, data)
    assert np.allclose(data.xpos[base], base_pos, atol=1e-12)
    return [(data.site_xpos[s].copy(), data.site_xmat[s].reshape(3, 3).copy())
            for s in built.sole_site_ids]  # fmt: skip


def test_the_measured_zmp_has_no_horizontal_moment_of_the_raw_wrenches(walk, report):
    bag, _ = walk
    series = report.series
    forces = series["normal_forces_n"]
    double = np.flatnonzero((forces > 1.0).all(axis=1))
    single = [np.flatnonzero((forces[:, f] > 1.0) & (forces[:, 1 - f] <= 1.0)) for f in (0, 1)]
    rows = [double[5], double[len(double) // 2], single[0][10], single[1][len(single[1]) // 2]]
    stamps = {round(series["t_s"][i] * 1e9): i for i in rows}
    raw = _raw(bag, set(stamps))
    sim = Simulator(ROBOT)
    for stamp, i in stamps.items():
        msgs = raw[stamp]
        soles = _soles_by_mujoco(sim, msgs[m.ODOM_TOPIC], msgs[m.JOINT_STATES_TOPIC])
        force, moment, heights = np.zeros(3), np.zeros(3), []
        for (position, rotation), topic in zip(soles, m.FOOT_WRENCH_TOPICS, strict=True):
            w = msgs[topic].wrench
            f_sole, tau_sole = (
                np.array([w.force.x, w.force.y, w.force.z]),
                np.array([w.torque.x, w.torque.y, w.torque.z]),
            )
            if f_sole[2] <= 1.0:
                continue
            force += rotation @ f_sole
            moment += np.cross(position, rotation @ f_sole) + rotation @ tau_sole
            heights.append(position[2])
        zmp = np.array([*series["zmp_xy_m"][i], np.mean(heights)])
        about_zmp = moment - np.cross(zmp, force)
        assert np.all(np.abs(about_zmp[:2]) < 1e-6 * force[2]), (i, about_zmp)  # within 1 µm
    sim.close()


def test_the_rows_are_the_in_process_loop_started_where_the_controller_started(walk, report):
    """The DDS walk is the in-process loop that starts at the controller's first tick
    (t = 0: the bridge publishes tick 0 once every reader matched): the report's rows hold
    what that loop's controller and simulator say, and its landings are the whole-body QP's
    touchdowns."""
    plans = [msg for _, msg in _messages(walk[0], [m.OPTIMIZED_FOOTSTEPS_TOPIC])]
    start_ns = _stamp_ns(plans[0]) % round(ROBOT.mpc.dt_s * 1e9)  # an update every Δt from it
    spec = BringupSpec(ROBOT, robot_config_path("jvrc1"), DURATION_S, VX_MPS, stop_s=STOP_S)
    sim, controller = Simulator(ROBOT), WalkingController(ROBOT)
    mapping = SensorMap(sim.joint_names, controller.joint_names)
    obs = sim.observe()
    while obs.time_ns < start_ns:
        obs = sim.step(sim.half_sitting)  # bringup's release of tick 0
    controller.reset(mapping.sensors(sim.readings(obs)))  # anchored as the node anchors
    rows, touchdowns = {}, []
    while obs.time_ns < round(DURATION_S * 1e9):
        sensors = mapping.sensors(sim.readings(obs))
        out = controller.step(sensors, spec.simulation_spec().command_at(sensors.t_s))
        obs = sim.step(mapping.command(obs.command_rad, out.joint_positions_rad))
        contacts = [foot for foot, state in _feet(obs).items() if state.in_contact]
        zmp, _ = _true_zmp(obs, contacts, ROBOT.feet)
        centre = zmp_rectangle_centre(out.layer.plan, out.t_s)
        rows[obs.time_ns] = [*centre, *(np.full(2, np.nan) if zmp is None else zmp),
                             *obs.base.position_m]  # fmt: skip
        if out.wbc.touchdown is not None:
            touchdowns.append(_planar(_sole_pose(_feet(obs)[out.wbc.touchdown])))
    sim.close()
    series = report.series
    t_ns = np.round(series["t_s"] * 1e9).astype(int)
    answered = [i for i, t in enumerate(t_ns) if t in rows]  # rows the controller made
    assert len(answered) >= len(t_ns) - 1 and answered[-1] == len(t_ns) - 1
    bag_rows = np.hstack([series[key] for key in ("zmp_centre_xy_m", "zmp_xy_m", "base_xyz_m")])
    expected = np.array([rows[t_ns[i]] for i in answered])
    assert np.allclose(bag_rows[answered], expected, rtol=0.0, atol=1e-6, equal_nan=True)
    if start_ns > 0:
        assert np.isnan(series["zmp_centre_xy_m"][0]).all()  # tick 0 was answered by bringup
    assert report.summary["steps_completed"] == len(touchdowns) == 3
    landed = [pose for pose, _ in report.soles[2:]]
    assert len(landed) == len(touchdowns)
    for pose, truth in zip(landed, touchdowns, strict=True):
        assert np.allclose([pose.x_m, pose.y_m, pose.yaw_rad],
                           [truth.x_m, truth.y_m, truth.yaw_rad], atol=1e-6)  # fmt: skip


def test_a_zmp_reference_holds_from_the_tick_it_answers_and_extra_topics_are_ignored(walk):
    """``/mpc/zmp_reference`` becomes zmp_command_xy_m: the row of t_k shows the reference in
    force at t_k − δ, the tick whose command made it (mpc_node's references replaced by
    made-up ones, each saying when it was sent)."""
    bag, _ = walk
    messages, counts = read_bag(bag)
    messages = [entry for entry in messages if entry[0] != m.ZMP_REFERENCE_TOPIC]
    dt_ns = round(ROBOT.mpc.dt_s * 1e9)
    references = [(t, np.array([t * 1e-9, -1.0])) for t in range(0, 3 * 10**9, dt_ns)]
    messages += [(m.ZMP_REFERENCE_TOPIC, t, m.zmp_reference_to_msg(xy, t)) for t, xy in references]
    messages += [("/pendulum/state", 0, object()), ("/footsteps/feasible", 0, object())]
    result = bag_result(recording_of(messages), ROBOT, counts, bag, DURATION_S)
    t_ns = np.round(result.series["t_s"] * 1e9).astype(int)
    command = result.series["zmp_command_xy_m"]
    assert np.isnan(command[0]).all()  # nothing in force at t = 0
    for i in range(1, len(t_ns)):
        answered = t_ns[i] - TICK_NS
        expected = max(t for t, _ in references if t <= answered) if answered < 3e9 else None
        assert expected is None or command[i, 0] == expected * 1e-9, (t_ns[i], command[i])
    assert "zmp_command_xy_m" not in result.summary["series_not_in_bag"]


def test_plot_writes_the_two_figures_and_the_series(walk, tmp_path, capsys):
    bag, _ = walk
    assert main(["plot", str(bag), "--out", str(tmp_path)]) == 0
    assert "wrote" in capsys.readouterr().out
    for name in ("dcm_zmp.png", "footsteps.png"):
        data = (tmp_path / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 20_000, name
    with np.load(tmp_path / "series.npz") as series:
        assert {"t_s", "base_xyz_m", "zmp_xy_m", "zmp_centre_xy_m"} <= set(series.files)
        assert not set(SERIES_NOT_IN_BAG) & set(series.files)
        assert series["t_s"][-1] >= DURATION_S  # no --until: the whole bag


def _bag_without_the_plant(path: Path) -> Path:
    twist = TYPESTORE.types["geometry_msgs/msg/Twist"]
    vector = TYPESTORE.types["geometry_msgs/msg/Vector3"]
    msg = twist(linear=vector(x=0.2, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0))
    with rosbag.BagWriter(path) as writer:
        writer.add_topic(m.resolved_topic(m.CMD_VEL_TOPIC), "geometry_msgs/msg/Twist")
        writer.write(
            m.resolved_topic(m.CMD_VEL_TOPIC),
            bytes(TYPESTORE.serialize_cdr(msg, twist.__msgtype__)),
            0,
        )
    return path


@pytest.mark.parametrize(
    ("make", "args", "reason"),
    [
        (lambda p: p / "missing", (), "no such file or directory"),
        (lambda p: p, (), "not a rosbag2 bag"),
        (lambda p: (p / "file").write_text("x") and p / "file", (), "not a rosbag2 bag"),
        (lambda p: _bag_without_the_plant(p / "bag"), (), "no messages on /ground_truth/odom"),
        (None, ("--robot", "talos"), "joints of the robot's model (arm_left_1_joint, "),
    ],
)
def test_a_bad_bag_is_one_line_and_exit_code_1(walk, tmp_path, capsys, make, args, reason):
    path = walk[0] if make is None else make(tmp_path)
    for command in ("summary", "plot"):
        assert main([command, str(path), *args, "--out", str(tmp_path / "out")]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and reason in err, err
        assert err.startswith(f"closedloop-walking {command}: {path}")
    assert not (tmp_path / "out").exists()
