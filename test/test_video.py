"""Videos of runs: the frame clock, the GL backend choice, the camera's projection, a short
walk rendered headless and decoded back, the viewer without a display, and the video of a
recorded bringup against the in-process video.

Pixel checks rest on the colours of the scene (:mod:`sim_bridge.scene_renderer`): the robot is
light blue-grey (blue channel well above red), the floor grey-yellow (blue at most red) and
the background black. The camera follows the pelvis, so the pelvis projects to the centre of
every frame; the closed-form pinhole of the camera settings (distance, azimuth, elevation,
the model's vertical field of view) must agree with the renderer's projection.
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
from closedloop_walking.humanoid.video import (
    SimulationViewer,
    VideoSpec,
    ViewerUnavailableError,
    frame_annotations,
)
from sim_bridge import gl_backend
from sim_bridge.scene_renderer import CameraSettings, FrameAnnotations, SceneRenderer
from sim_bridge.simulator import Simulator
from sim_bridge.video_writer import FrameClock, VideoWriter, read_video

REPO_ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot_config("jvrc1")
SOLE_SIZE_M = (ROBOT.feet.sole_length_m, ROBOT.feet.sole_width_m)
FPS, DURATION_S = 30, 2.0
OVERLAY_ROWS = 140
"""Rows of the top of a frame that hold the text overlay (excluded from comparisons)."""
BLUE_MARGIN = 15
"""A robot pixel's blue channel exceeds its red one by at least this many levels."""


def is_robot(rgb) -> bool:
    return int(rgb[2]) - int(rgb[0]) >= BLUE_MARGIN


def is_background(rgb) -> bool:
    return int(max(rgb)) <= 12


# --- frame clock, writer, backend, viewer (no rendering) -------------------------------------


@pytest.mark.parametrize("period_ms", [1, 5, 7, 33, 100])
def test_the_frame_clock_gives_duration_times_fps_frames_at_any_sample_period(period_ms):
    clock = FrameClock(FPS, DURATION_S)
    period_ns = period_ms * 1_000_000
    samples = range(0, round(DURATION_S * 1e9) + period_ns, period_ns)
    shown = [clock.due(t_ns) for t_ns in samples]
    assert sum(shown) == round(DURATION_S * FPS) == 60
    # frame k is shown by the first sample at or after k / fps
    first = np.cumsum([0, *shown])[:-1]
    for t_ns, count, k in zip(samples, shown, first, strict=True):
        if count:
            assert (k + count - 1) * 1e9 / FPS <= t_ns + 1e-3
            assert t_ns - period_ns < k * 1e9 / FPS


def test_the_frame_clock_and_writer_refuse_bad_settings_naming_them(tmp_path):
    with pytest.raises(ValueError, match="fps"):
        FrameClock(0, 1.0)
    with pytest.raises(ValueError, match=r"\.mp4"):
        VideoWriter(tmp_path / "walk.avi", 640, 480, FPS)
    with pytest.raises(ValueError, match="multiples of 16"):
        VideoWriter(tmp_path / "walk.mp4", 650, 480, FPS)


def test_the_backend_named_by_mujoco_gl_is_the_only_one_tried(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "OSMesa")
    assert gl_backend.backends_to_try() == ("osmesa",)
    monkeypatch.delenv("MUJOCO_GL")
    assert gl_backend.backends_to_try() == ("egl", "osmesa", "glfw")


@pytest.mark.parametrize(
    "pyopengl_platform, says",
    [(None, "cannot be imported with MUJOCO_GL=osmesa"), ("egl", "tried osmesa (")],
)
def test_no_working_backend_is_one_line_naming_what_was_tried(pyopengl_platform, says, tmp_path):
    """osmesa does not work on this machine (NOTES.md): asked for it, simulate --video says
    so in one line and exits 2, whether mujoco's import fails (a bare environment) or only
    the context (PyOpenGL already bound to EGL)."""
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env |= {"MUJOCO_GL": "osmesa"} | ({"PYOPENGL_PLATFORM": pyopengl_platform}
                                      if pyopengl_platform else {})  # fmt: skip
    done = subprocess.run(
        [sys.executable, "-m", "closedloop_walking.cli", "simulate", "--duration", "0.1",
         "--video", "walk.mp4", "--out", "."],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr[-2000:]
    assert len(lines) == 1 and says in lines[0], done.stderr[-2000:]


def test_the_viewer_without_a_display_says_so_in_one_line(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ViewerUnavailableError) as error:
        SimulationViewer(sim=None)  # refused before the simulator is touched
    assert "DISPLAY" in str(error.value) and "\n" not in str(error.value)


def test_annotations_show_only_the_steps_still_to_land_and_the_push():
    from closedloop_walking.core.footstep_planner import VelocityCommand
    from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan, SolePose, Stance

    stance = Stance(SolePose(0.0, 0.1), SolePose(0.0, -0.1))
    steps = tuple(Footstep(Foot.RIGHT if i % 2 == 0 else Foot.LEFT,
                           SolePose(0.1 * (i + 1), -0.1 if i % 2 == 0 else 0.1),
                           0.2 + 0.8 * i, 0.8 + 0.8 * i) for i in range(3))  # fmt: skip
    plan = FootstepPlan(stance, 0.0, steps, starts_from_stance=False)
    push = (np.zeros(3), np.array([0.0, 50.0, 0.0]))
    shown = frame_annotations(1.0, plan, None, None, push, VelocityCommand(0.2), "closed-loop")
    assert [pose.x_m for pose, _ in shown.footsteps] == pytest.approx([0.2, 0.3])
    assert ("push", "50 N") in shown.text and ("scheme", "closed-loop") in shown.text


# --- the camera ------------------------------------------------------------------------------


def pinhole(points_m, lookat_m, camera: CameraSettings, fovy_deg, width, height):
    """Pixels (column, row) of world points seen by MuJoCo's free camera, in closed form."""
    az, el = math.radians(camera.azimuth_deg), math.radians(camera.elevation_deg)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    position = np.asarray(lookat_m) - camera.distance_m * forward
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.atleast_2d(points_m) - position
    f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2)  # focal length [px]
    depth = d @ forward
    return np.column_stack([width / 2 + f * (d @ right) / depth, height / 2 - f * (d @ up) / depth])


@pytest.fixture(scope="module")
def still():
    """One rendered picture of JVRC-1 standing (half-sitting), with markers."""
    sim = Simulator(ROBOT)
    renderer = SceneRenderer(sim.model, sim.built.base_body_id, SOLE_SIZE_M)
    annotations = FrameAnnotations(zmp_xy_m=np.array([0.0, 0.0]), text=(("t", "0.00 s"),))
    rgb = renderer.render(sim.data, annotations)
    yield sim, renderer, rgb
    renderer.close()


def test_the_renderer_projects_as_the_closed_form_pinhole(still):
    sim, renderer, _ = still
    pelvis = sim.data.xpos[sim.built.base_body_id].copy()
    points = np.array([pelvis, pelvis + [0.3, -0.2, 0.1], [1.0, 1.0, 0.0], [-1.0, 0.5, 1.5]])
    expected = pinhole(points, pelvis, renderer.camera_settings, sim.model.vis.global_.fovy,
                       renderer.width, renderer.height)  # fmt: skip
    # the scene camera is single precision (mjvGLCamera): 1e-3 pixel
    np.testing.assert_allclose(renderer.project(points), expected, atol=1e-3)
    np.testing.assert_allclose(expected[0], [320.0, 240.0], atol=1e-9)


def test_the_robot_is_where_the_camera_puts_it_and_the_sky_elsewhere(still):
    sim, renderer, rgb = still
    pelvis = sim.data.xpos[sim.built.base_body_id]
    soles = sim.data.site_xpos[list(sim.built.sole_site_ids)] + [0.0, 0.0, 0.02]  # foot, not sole
    for column, row in renderer.project(np.vstack([pelvis, soles])).round().astype(int):
        assert is_robot(rgb[row, column]), (column, row, rgb[row, column])
    assert is_background(rgb[5, renderer.width - 5])  # top right: above the horizon
    floor = renderer.project(np.array([pelvis + [0.0, 1.0, -pelvis[2]]]))[0].round().astype(int)
    assert not is_robot(rgb[floor[1], floor[0]]) and not is_background(rgb[floor[1], floor[0]])


# --- a short walk, rendered headless ---------------------------------------------------------


@pytest.fixture(scope="module")
def walk_video(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "walk.mp4"
    spec = SimulationSpec(robot=ROBOT, vx_mps=0.2, duration_s=DURATION_S, stop_s=DURATION_S)
    result = run_simulation(spec, video=VideoSpec(path))
    frames, fps = read_video(path)
    return result, frames, fps


@pytest.mark.slow
def test_a_short_walk_video_decodes_with_duration_times_fps_changing_frames(walk_video):
    result, frames, fps = walk_video
    assert not result.summary["fell"]
    assert fps == FPS
    assert frames.shape == (round(DURATION_S * FPS), 480, 640, 3)
    assert result.summary["video"]["frames"] == len(frames)
    body = frames[:, OVERLAY_ROWS:].astype(int)
    changes = np.abs(np.diff(body, axis=0)).mean(axis=(1, 2, 3))
    assert np.count_nonzero(changes > 0.05) >= len(frames) // 2, changes  # the robot moves
    assert np.abs(body[-1] - body[0]).mean() > 1.0


@pytest.mark.slow
def test_every_frame_has_the_robot_at_the_centre_and_the_sky_above(walk_video):
    _, frames, _ = walk_video
    for k, rgb in enumerate(frames):
        assert is_robot(rgb[240, 320]), (k, rgb[240, 320])  # the pelvis: the camera's target
        assert is_background(rgb[5, 635]), (k, rgb[5, 635])


# --- the video of a recorded bringup ---------------------------------------------------------


@pytest.mark.slow
def test_the_video_of_a_recorded_bringup_starts_as_the_in_process_video(walk_video, tmp_path):
    """Bringup (split graph over DDS, 2 s, recorded) then ``video BAG``. The first tick of
    the bag is the reset state of the in-process run to 1e-9 (m, rad; it is published as
    is), so the first frames agree to video coding noise: mean absolute difference ≤ 2
    levels below the overlay (whose text differs: the scheme is not in the bag)."""
    from dds_isolation import dds_settings

    from closedloop_walking.humanoid.bag_report import plant_stamps, read_bag, recording_of

    env = {**os.environ, **dds_settings(55, tmp_path / "ros_log")}
    bag, video = tmp_path / "bag", tmp_path / "bag.mp4"
    cli = [sys.executable, "-m", "closedloop_walking.cli"]
    done = subprocess.run(
        [*cli, "bringup", "--duration", str(DURATION_S), "--vx", "0.2", "--record", str(bag)],
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    done = subprocess.run([*cli, "video", str(bag), "--out", str(video), "--until",
                           str(DURATION_S)], cwd=REPO_ROOT, env=env, capture_output=True,
                          text=True, timeout=300)  # the bag goes on past --duration  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]

    rec = recording_of(read_bag(bag)[0])
    first = plant_stamps(rec)[0]
    sim = Simulator(ROBOT)
    start, joint_names = sim.reset(), sim.joint_names
    assert first == 0
    np.testing.assert_allclose(rec.bases[first].position_m, start.base.position_m, atol=1e-9)
    np.testing.assert_allclose(rec.bases[first].quat_wxyz, start.base.quat_wxyz, atol=1e-9)
    recorded = dict(zip(rec.joints[first].names, rec.joints[first].positions_rad, strict=True))
    reset = dict(zip(joint_names, start.joint_positions_rad, strict=True))
    assert max(abs(recorded[name] - angle) for name, angle in reset.items()) <= 1e-9

    from_bag, fps = read_video(video)
    in_process = walk_video[1]
    assert fps == FPS and len(from_bag) == round(DURATION_S * FPS)
    difference = np.abs(from_bag[0, OVERLAY_ROWS:].astype(int) - in_process[0, OVERLAY_ROWS:])
    assert difference.mean() <= 2.0, difference.mean()
    assert is_robot(from_bag[0, 240, 320])


@pytest.mark.slow
def test_a_failure_video_shows_the_run_up_to_its_fall(tmp_path):
    """A standing robot pushed far beyond what it survives (400 N for 0.2 s at 0.3 s,
    80 N s sideways) falls; its video holds every frame up to the fall, frame k at
    k / fps: floor(t_fall fps) + 1 frames."""
    from closedloop_walking.humanoid.simulate import SimPush
    from closedloop_walking.humanoid.video import failure_videos

    push = SimPush(0.3, (0.0, 400.0, 0.0), 0.2)
    spec = SimulationSpec(robot=ROBOT, duration_s=3.0, pushes=(push,))
    (entry,) = failure_videos([("pushed", spec)], tmp_path)
    assert entry["fell"] and entry["video"] == str(tmp_path / "pushed.mp4")
    frames, fps = read_video(entry["video"])
    assert len(frames) == math.floor(entry["duration_s"] * fps + 1e-9) + 1
