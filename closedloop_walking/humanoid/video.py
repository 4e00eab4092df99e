"""Videos of humanoid runs: ``simulate --video FILE.mp4`` and ``simulate --viewer``.

A run's video is rendered at the video's frame rate, not at every tick: the frames of
:class:`~sim_bridge.video_writer.FrameClock` (frame k shows the first tick at or after
k / fps), drawn by :class:`~sim_bridge.scene_renderer.SceneRenderer` (a camera following the
pelvis) with the walking markers of :func:`frame_annotations`: the planned footsteps still to
land, the measured ZMP (the soles' F/T wrenches at their true poses, the summary's
``zmp_xy_m``), the estimated DCM (x_u = x_c + ẋ_c / ω, (2), as the estimator computes it),
an arrow while a push acts, and the time, command and scheme. The same renderer replays a bag
(:mod:`closedloop_walking.humanoid.bag_video`).

:class:`SimulationVideo` and :class:`SimulationViewer` are the observers ``run_simulation``
calls after the reset and after every tick; ``close()`` returns their entry of
``summary.json`` (the video's: its path, frames, size, rate and the wall time spent
rendering and encoding).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import FootstepPlan
from sim_bridge.scene_renderer import (
    PLANE_GROUP,
    CameraSettings,
    FrameAnnotations,
    SceneRenderer,
)
from sim_bridge.video_writer import FrameClock, VideoWriter


@dataclass(frozen=True)
class VideoSpec:
    """An MP4 at ``path`` of ``width`` x ``height`` pixels, ``fps`` frames per second."""

    path: Path
    width: int = 640
    height: int = 480
    fps: int = 30
    camera: CameraSettings = field(default_factory=CameraSettings)


def frame_annotations(
    t_s: float,
    plan: FootstepPlan | None,
    zmp_xy_m: np.ndarray | None,
    dcm_xy_m: np.ndarray | None,
    push: tuple[np.ndarray, np.ndarray] | None,
    command: VelocityCommand | None,
    scheme: str,
) -> FrameAnnotations:
    """The markers and text of the frame at ``t_s`` [s]: the steps of ``plan`` that land at
    or after ``t_s`` (end of single support t_s ≥ t, Fig. 5), the measured ZMP and the DCM
    (world [m]), ``push`` (point [m], force [N]) while one acts, the velocity command
    (None: not known) and the scheme."""
    steps = () if plan is None else tuple(
        (step.pose, step.foot) for step in plan.steps if step.t_s_s >= t_s
    )  # fmt: skip
    text = [("t", f"{t_s:.2f} s")]
    if command is not None:
        text.append(("command", f"vx {command.vx_mps:+.2f} vy {command.vy_mps:+.2f} m/s, "
                                f"wz {command.wz_radps:+.2f} rad/s"))  # fmt: skip
    text.append(("scheme", scheme))
    if push is not None:
        text.append(("push", f"{np.linalg.norm(push[1]):.0f} N"))
    return FrameAnnotations(steps, zmp_xy_m, dcm_xy_m, push, tuple(text))


class RunVideo:
    """The renderer, the encoder and the frame clock of one video over [0, ``end_s``) [s];
    ``model``/``base_body_id``: the MuJoCo model and the body the camera follows;
    ``sole_size_m``: (length, width) [m] of the footstep rectangles."""

    def __init__(self, spec: VideoSpec, model, base_body_id: int, sole_size_m, end_s: float):
        self.spec = spec
        self.clock = FrameClock(spec.fps, end_s)
        start = time.perf_counter()
        self.renderer = SceneRenderer(model, base_body_id, sole_size_m, spec.width,
                                      spec.height, spec.camera)  # fmt: skip
        self.writer = VideoWriter(spec.path, spec.width, spec.height, spec.fps)  # no GL: no file
        self.wall_s = time.perf_counter() - start
        self.frame_ms: list[float] = []
        """Wall time of each rendered picture, drawing and handing it to ffmpeg [ms]."""

    def due(self, t_ns: int) -> int:
        """Frames the sample at ``t_ns`` [ns] shows (see FrameClock.due)."""
        return self.clock.due(t_ns)

    def add(self, data, annotations: FrameAnnotations, repeat: int) -> None:
        """Render ``data`` (an ``MjData`` with positions computed) ``repeat`` times."""
        start = time.perf_counter()
        self.writer.add(self.renderer.render(data, annotations), repeat)
        elapsed_s = time.perf_counter() - start
        self.frame_ms.append(1e3 * elapsed_s)
        self.wall_s += elapsed_s

    def close(self) -> dict:
        """Finish the file; the video's entry of a summary."""
        start = time.perf_counter()
        self.renderer.close()
        path = self.writer.close()
        self.wall_s += time.perf_counter() - start
        return {"path": str(path), "frames": self.writer.frames, "fps": self.spec.fps,
                "width": self.spec.width, "height": self.spec.height,
                "gl_backend": self.renderer.backend, "render_wall_s": self.wall_s,
                "frame_ms": _stats(self.frame_ms)}  # fmt: skip


def _stats(samples_ms: list[float]) -> dict:
    if not samples_ms:
        return {"median": None, "p95": None, "rendered": 0}
    return {"median": float(np.median(samples_ms)),
            "p95": float(np.percentile(samples_ms, 95)), "rendered": len(samples_ms)}  # fmt: skip


class SimulationVideo:
    """The video of a ``run_simulation`` (an observer: see the module docstring)."""

    name = "video"

    def __init__(self, spec: VideoSpec, sim, run) -> None:
        robot = run.robot
        sole_size_m = (robot.feet.sole_length_m, robot.feet.sole_width_m)
        self.video = RunVideo(spec, sim.model, sim.built.base_body_id, sole_size_m,
                              run.duration_s)  # fmt: skip
        self.sim, self.run, self.plan, self.wall_start = sim, run, None, time.perf_counter()

    def observe(self, obs, out, zmp_xy_m) -> None:
        """After the reset (``out`` None) and after every tick."""
        if out is not None and out.layer is not None:
            self.plan = out.layer.plan
        repeat = self.video.due(obs.time_ns)
        if not repeat:
            return
        t_s = obs.time_ns * 1e-9
        estimate = None if out is None else out.estimate
        dcm = None if estimate is None else estimate.dcm_xy_m
        annotations = frame_annotations(t_s, self.plan, zmp_xy_m, dcm, self._push(t_s),
                                        self.run.command_at(t_s), self.run.scheme)  # fmt: skip
        self.video.add(self.sim.data, annotations, repeat)

    def _push(self, t_s: float):
        for push in self.run.pushes:
            if push.start_s <= t_s < push.start_s + push.duration_s:
                body = self.sim.model.body(push.body).id if push.body else (
                    self.sim.built.base_body_id)  # fmt: skip
                return self.sim.data.xpos[body].copy(), np.array(push.force_n, dtype=float)
        return None

    def close(self) -> dict:
        entry = self.video.close()
        run_wall_s = time.perf_counter() - self.wall_start
        return entry | {"run_wall_s": run_wall_s,
                        "render_fraction": entry["render_wall_s"] / run_wall_s}  # fmt: skip


def failure_videos(named_specs, out_dir: Path) -> list[dict]:
    """Run each ``(name, SimulationSpec)`` again, one after the other, with a video at
    ``out_dir/name.mp4`` (a sweep's failures: runs repeat to ~1e-7, so a failure repeats;
    each entry says whether the rerun fell, and when, so that a difference shows)."""
    from closedloop_walking.humanoid.simulate import run_simulation

    entries = []
    for name, spec in named_specs:
        summary = run_simulation(spec, video=VideoSpec(Path(out_dir) / f"{name}.mp4")).summary
        entries.append({"name": name, "fell": summary["fell"],
                        "duration_s": summary["duration_s"],
                        "video": summary["video"]["path"]})  # fmt: skip
    return entries


class ViewerUnavailableError(RuntimeError):
    """MuJoCo's interactive viewer cannot open here (no display)."""


def display_problem() -> str | None:
    """Why no window can open here (None: a display is named)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "no display: neither DISPLAY nor WAYLAND_DISPLAY is set"
    return None


class SimulationViewer:
    """MuJoCo's passive viewer on the run, synchronised after every tick (the run goes at
    the controller's pace; closing the window does not stop it)."""

    name = "viewer"

    def __init__(self, sim) -> None:
        problem = display_problem()
        if problem is not None:
            raise ViewerUnavailableError(
                f"--viewer needs a desktop: {problem} (headless: record with --video FILE.mp4)"
            )
        import mujoco
        from mujoco import viewer

        try:
            self.handle = viewer.launch_passive(sim.model, sim.data)
        except Exception as error:  # GLFW and display errors of every kind
            raise ViewerUnavailableError(f"--viewer: MuJoCo's viewer did not open "
                                    f"({' '.join(str(error).split())})") from None  # fmt: skip
        with self.handle.lock():
            self.handle.opt.flags[mujoco.mjtVisFlag.mjVIS_INERTIA] = True  # the robot's bodies
            self.handle.opt.geomgroup[PLANE_GROUP] = True  # the floor, with a video too

    def observe(self, obs, out, zmp_xy_m) -> None:
        if self.handle.is_running():
            self.handle.sync()

    def close(self) -> dict:
        self.handle.close()
        return {"opened": True}
