"""``closedloop-walking video BAG --out FILE.mp4``: the video of a recorded run.

The bag (``bringup --record``, or any graph around ``sim_bridge_node`` with a recorder) is
read as :mod:`~closedloop_walking.humanoid.bag_report` reads it (rosbags, Jazzy typestore),
and each tick with every required topic (:func:`~.bag_report.plant_stamps`) is put into the
simulator's own MuJoCo model: the free joint at the ``/ground_truth/odom`` base pose, every
joint at its ``/joint_states`` angle, then ``mj_forward``. The frames are those of the
in-process video (:mod:`closedloop_walking.humanoid.video`: the same frame clock, renderer,
camera and markers), over [first tick, last tick) of sim time, up to a fall.

What the bag gives the markers: the planned footsteps of ``/footsteps/optimized`` in force at
the tick whose answer made the row (as in ``plot BAG``), the measured ZMP of the foot
wrenches at the soles' poses (``zmp_xy_m`` of ``plot BAG``), the command the planner followed
(``/footsteps/command``, else ``/cmd_vel``). Not in the bag, so not drawn: the estimator's
DCM, the scheme (the overlay says so) and the pushes' durations (no push arrow).
"""

from __future__ import annotations

import bisect
from pathlib import Path

import mujoco
import numpy as np

from closedloop_walking.core.robot_io import BaseState, JointReadings
from closedloop_walking.humanoid.bag_report import (
    BagReportError,
    build_rows,
    plant_stamps,
    read_bag,
    recording_of,
    require_topics,
    robot_of,
)
from closedloop_walking.humanoid.video import RunVideo, VideoSpec, frame_annotations
from closedloop_walking.nodes import messages as m
from sim_bridge.simulator import Simulator
from sim_bridge.terrain import Terrain

SCHEME_NOT_IN_BAG = "not in the bag"


class _Latest:
    """The latest of ``(stamp [ns], value)`` entries at or before a time (None before)."""

    def __init__(self, entries) -> None:
        entries = sorted(entries, key=lambda entry: entry[0])
        self.stamps, self.values = [s for s, _ in entries], [v for _, v in entries]

    def at(self, t_ns: int):
        i = bisect.bisect_right(self.stamps, t_ns) - 1
        return self.values[i] if i >= 0 else None


class ModelPose:
    """Puts a base pose and joint angles into a simulator's ``mjData``: the free joint of the
    model's root body placed so that the base body (welded to it, e.g. JVRC-1's PELVIS_S
    under base_link) is at the base pose, joints by name; BagReportError if the base is not
    welded to the root or the bag's joints are not the model's."""

    def __init__(self, sim: Simulator) -> None:
        model = sim.model
        free = int(np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)[0])
        root, base = int(model.jnt_bodyid[free]), sim.built.base_body_id
        if not _welded(model, base, root):
            raise BagReportError(f"the base body {model.body(base).name!r} moves relative to "
                                 f"the model's free body {model.body(root).name!r}: "
                                 "/ground_truth/odom cannot place the model")  # fmt: skip
        self._base_to_root = _relative_pose(sim.data, base, root)
        self.sim, self.free = sim, int(model.jnt_qposadr[free])
        self.address = dict(zip(sim.joint_names, sim.built.qpos_addresses.tolist(), strict=True))
        self._index: dict[tuple[str, ...], np.ndarray] = {}

    def apply(self, base: BaseState, joints: JointReadings) -> None:
        """The state of one tick into ``mjData``, kinematics and sensors recomputed."""
        if joints.names not in self._index:
            missing = sorted(set(self.address) - set(joints.names))
            if missing:
                raise BagReportError(f"{m.JOINT_STATES_TOPIC} lacks {len(missing)} joints of "
                                     f"the model ({', '.join(missing[:3])}, ...)")  # fmt: skip
            self._index[joints.names] = np.array(
                [self.address.get(name, -1) for name in joints.names]
            )
        index = self._index[joints.names]
        qpos = self.sim.data.qpos
        position, quat = np.zeros(3), np.zeros(4)
        mujoco.mju_mulPose(position, quat, np.asarray(base.position_m, float),
                           np.asarray(base.quat_wxyz, float), *self._base_to_root)  # fmt: skip
        qpos[self.free : self.free + 3] = position
        qpos[self.free + 3 : self.free + 7] = quat
        qpos[index[index >= 0]] = np.asarray(joints.positions_rad)[index >= 0]
        self.sim.data.qvel[:] = 0.0
        mujoco.mj_forward(self.sim.model, self.sim.data)


def _welded(model, body: int, ancestor: int) -> bool:
    """True if no joint lies between ``body`` and its ``ancestor`` (``body`` included)."""
    while body != ancestor:
        if body == 0 or model.body_jntnum[body] > 0:
            return False
        body = int(model.body_parentid[body])
    return True


def _relative_pose(data, body: int, other: int) -> tuple[np.ndarray, np.ndarray]:
    """(position [m], quaternion wxyz) of ``other`` in the frame of ``body`` (world poses of
    ``data``)."""
    inverse_position, inverse_quat = np.zeros(3), np.zeros(4)
    mujoco.mju_negPose(inverse_position, inverse_quat, data.xpos[body], data.xquat[body])
    position, quat = np.zeros(3), np.zeros(4)
    mujoco.mju_mulPose(position, quat, inverse_position, inverse_quat, data.xpos[other],
                       data.xquat[other])  # fmt: skip
    return position, quat


def write_bag_video(
    bag: Path | str,
    spec: VideoSpec,
    robot=None,
    robot_file=None,
    terrain: Terrain | None = None,
    seed: int = 0,
    until_s: float | None = None,
) -> dict:
    """Render the bag at ``bag`` into ``spec.path``; ``robot`` None: the one /diagnostics
    names; ``terrain``/``seed``: the floor drawn (not in the bag; default flat); ``until_s``
    [s]: the end of the video (default: the bag's last tick). Returns the video's entry
    (path, frames, fps, size, backend, render wall time, ticks, fell)."""
    messages, counts = read_bag(bag)
    require_topics(counts, bag)
    rec = recording_of(messages)
    robot = robot if robot is not None else robot_of(rec, bag)
    stamps = plant_stamps(rec, until_s)
    if len(stamps) < 2:
        raise BagReportError(f"{bag}: {len(stamps)} ticks with every required topic; a video "
                             "needs two at least")  # fmt: skip
    rows = build_rows(rec, robot, stamps, robot_file)
    stamps = stamps[: len(rows.series["t_s"])]  # up to a fall
    sim = Simulator(robot, terrain=terrain or Terrain(), seed=seed, robot_file=robot_file)
    pose = ModelPose(sim)
    sole_size_m = (robot.feet.sole_length_m, robot.feet.sole_width_m)
    end_s = m.seconds_from_nanoseconds(stamps[-1])
    video = RunVideo(spec, sim.model, sim.built.base_body_id, sole_size_m, end_s)
    plans, commands = _Latest(rec.plans), _Latest(rec.followed_commands or rec.commands)
    period_ns = m.nanoseconds_from_seconds(robot.force_control.wbc_period_s)
    for i, t_ns in enumerate(stamps):
        repeat = video.due(t_ns)
        if not repeat:
            continue
        pose.apply(rec.bases[t_ns], rec.joints[t_ns])
        zmp = rows.series["zmp_xy_m"][i]
        annotations = frame_annotations(
            m.seconds_from_nanoseconds(t_ns), plans.at(t_ns - period_ns), zmp, None, None,
            commands.at(t_ns), SCHEME_NOT_IN_BAG,
        )  # fmt: skip
        video.add(sim.data, annotations, repeat)
    entry = video.close()
    sim.close()
    return entry | {"ticks": len(stamps), "fell": rows.fell}
