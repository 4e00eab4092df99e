"""Offscreen pictures of a simulated humanoid: a camera following the pelvis, walking markers.

::

    renderer = SceneRenderer(sim.model, base_body_id, sole_size_m=(0.25, 0.10))
    rgb = renderer.render(sim.data, FrameAnnotations(zmp_xy_m=..., text=(("t", "1.20 s"),)))
    renderer.close()

**Camera.** MuJoCo's free camera looks at the base body's origin (``xpos`` of
``base_body_id``, the pelvis) from :attr:`CameraSettings.distance_m` (3 m by default) at
azimuth 120° (ahead of the robot and to its right: the robot walks +x left to right across
the picture) and elevation −15°, with the model's vertical field of view
(``vis.global_.fovy``, 45° unless the model says otherwise). :meth:`SceneRenderer.project`
maps world points to pixels with that camera's pose and frustum.

**Robot.** The packaged models keep no visual meshes (:mod:`sim_bridge.robot_builder`: MuJoCo
cannot read their DAE files), so the robot is drawn as MuJoCo's equivalent-inertia boxes of its
bodies (``mjVIS_INERTIA``, opaque grey) plus the model's own geoms (the sole plates, MJCF
visuals).

**Cost.** Rendering is software OpenGL here (mesa's llvmpipe behind EGL), where each drawn
geom costs, not the pixels: the renderer sets the model's visual quality to no multisampling
(``offsamples = 0``) and one quad per plane (``numquads = 1``), and draws no skeleton
(capsules between bodies cost ~0.25 ms each and hide inside the boxes). MuJoCo draws a plane
as a fine grid of quads (12 ms of the 18 ms of a JVRC-1 frame here): the model's planes are
moved to geom group :data:`PLANE_GROUP`, which the scene does not show, and each is drawn as
one thin box of its colour under its surface. These settings only change pictures, never the
physics (a geom's group only filters what is drawn).

**Markers** (scene geoms added after ``mjv_updateScene``, :class:`FrameAnnotations`):
the planned footsteps as flat sole rectangles on the ground (left blue, right red), the
measured ZMP (green sphere) and the DCM (yellow sphere) on the ground, an arrow ending at the
pushed body while a push acts (length :data:`PUSH_ARROW_M_PER_N` per newton, clipped), a
1 m grid of ground lines around the robot (motion is visible though the camera follows),
and a text overlay in the top-left corner. Ground markers are drawn at z = 0 (flat ground;
on other terrains they may sit above or below the surface). Rendering needs an OpenGL
backend: :mod:`sim_bridge.gl_backend`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from closedloop_walking.core.footsteps import Foot, SolePose
from sim_bridge.gl_backend import offscreen_context

ROBOT_RGBA = (0.6, 0.7, 0.9, 1.0)
"""Light blue-grey: bluer than the floor (0.5, 0.5, 0.45) and the black background."""
FOOT_RGBA = {Foot.LEFT: (0.2, 0.45, 1.0, 0.55), Foot.RIGHT: (1.0, 0.3, 0.2, 0.55)}
ZMP_RGBA = (0.1, 0.85, 0.2, 1.0)
DCM_RGBA = (1.0, 0.85, 0.0, 1.0)
PUSH_RGBA = (1.0, 0.1, 0.6, 1.0)
GRID_RGBA = (0.3, 0.3, 0.3, 1.0)
MARKER_RADIUS_M = 0.03
FOOTSTEP_THICKNESS_M = 0.004
PUSH_ARROW_M_PER_N = 0.01
PUSH_ARROW_LIMITS_M = (0.3, 1.0)
GRID_SPACING_M = 1.0
GRID_HALF_EXTENT_M = 4.0
PLANE_GROUP = 5
"""Geom group of the model's planes while a renderer exists (hidden; drawn as boxes)."""
PLANE_THICKNESS_M = 0.01
INFINITE_PLANE_HALF_SIZE_M = 50.0


@dataclass(frozen=True)
class CameraSettings:
    """The following camera (module docstring): distance [m] to the pelvis, azimuth and
    elevation [deg] of MuJoCo's free camera."""

    distance_m: float = 3.0
    azimuth_deg: float = 120.0
    elevation_deg: float = -15.0


@dataclass(frozen=True)
class FrameAnnotations:
    """What a frame shows besides the robot (world frame, [m] [N] [rad]).

    ``footsteps``: planned sole poses and their feet; ``zmp_xy_m``/``dcm_xy_m``: measured ZMP
    and DCM (None: not drawn); ``push``: (point of application [m], force [N]) while a push
    acts; ``text``: (label, value) rows of the overlay."""

    footsteps: tuple[tuple[SolePose, Foot], ...] = ()
    zmp_xy_m: np.ndarray | None = None
    dcm_xy_m: np.ndarray | None = None
    push: tuple[np.ndarray, np.ndarray] | None = None
    text: tuple[tuple[str, str], ...] = ()


class SceneRenderer:
    """Pictures of ``model`` (an ``MjModel``) of ``width`` x ``height`` pixels; see the module
    docstring. ``sole_size_m``: (length, width) [m] of the footstep rectangles."""

    def __init__(
        self,
        model: mujoco.MjModel,
        base_body_id: int,
        sole_size_m: tuple[float, float],
        width: int = 640,
        height: int = 480,
        camera: CameraSettings | None = None,
    ) -> None:
        self.model, self.base_body_id = model, base_body_id
        self.width, self.height = width, height
        self.sole_half_size_m = (0.5 * sole_size_m[0], 0.5 * sole_size_m[1])
        self.camera_settings = camera or CameraSettings()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        model.vis.rgba.inertia = ROBOT_RGBA
        model.vis.quality.offsamples = 0
        model.vis.quality.numquads = 1
        self._planes = np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)
        model.geom_group[self._planes] = PLANE_GROUP
        self._gl, self.backend = offscreen_context(width, height)
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + model.nbody * 3 + 200)
        self._option = mujoco.MjvOption()
        self._option.flags[mujoco.mjtVisFlag.mjVIS_INERTIA] = True
        self._option.geomgroup[PLANE_GROUP] = False
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.distance = self.camera_settings.distance_m
        self._camera.azimuth = self.camera_settings.azimuth_deg
        self._camera.elevation = self.camera_settings.elevation_deg
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData, annotations: FrameAnnotations) -> np.ndarray:
        """The picture of ``data`` (positions computed: after ``mj_step``/``mj_forward``) with
        ``annotations``: an (height, width, 3) uint8 RGB array, row 0 at the top (a copy)."""
        self._gl.make_current()
        self._camera.lookat[:] = data.xpos[self.base_body_id]
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)  # fmt: skip
        self._add_planes(data)
        self._add_grid(data.xpos[self.base_body_id])
        self._add_annotations(annotations)
        mujoco.mjr_render(self._viewport, self.scene, self._context)
        if annotations.text:
            labels = "\n".join(label for label, _ in annotations.text)
            values = "\n".join(value for _, value in annotations.text)
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                               self._viewport, labels, values, self._context)  # fmt: skip
        mujoco.mjr_readPixels(self._pixels, None, self._viewport, self._context)
        return np.flipud(self._pixels).copy()

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """Pixel coordinates (column, row from the top-left corner) of world points
        ``points_m`` (N, 3) [m] in the last rendered picture: the scene camera's pose
        (position, forward and up axes) and frustum (near plane, bottom/top; the width
        follows the picture's aspect ratio as in ``mjr_render``)."""
        cam = mujoco.mjv_averageCamera(self.scene.camera[0], self.scene.camera[1])
        forward, up = np.array(cam.forward), np.array(cam.up)
        right = np.cross(forward, up)
        d = np.atleast_2d(points_m) - np.array(cam.pos)
        depth = d @ forward
        x_near = (d @ right) * cam.frustum_near / depth
        y_near = (d @ up) * cam.frustum_near / depth
        half_height = 0.5 * (cam.frustum_top - cam.frustum_bottom)
        half_width = cam.frustum_width or half_height * self.width / self.height
        mid_y = 0.5 * (cam.frustum_top + cam.frustum_bottom)
        column = (0.5 + 0.5 * (x_near - cam.frustum_center) / half_width) * self.width
        row = (0.5 - 0.5 * (y_near - mid_y) / half_height) * self.height
        return np.column_stack([column, row])

    def close(self) -> None:
        """Free the GL resources (the renderer cannot render afterwards)."""
        if self._gl is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._gl = None

    # ------------------------------------------------------------------ scene geoms
    def _geom(self, kind: mujoco.mjtGeom, size, pos, mat, rgba) -> None:
        scene = self.scene
        if scene.ngeom >= scene.maxgeom:
            return  # a full scene draws what it has
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], kind, np.asarray(size, float),
                            np.asarray(pos, float), np.asarray(mat, float).ravel(),
                            np.asarray(rgba, np.float32))  # fmt: skip
        scene.ngeom += 1

    def _connector(self, kind: mujoco.mjtGeom, width_m: float, start, end, rgba) -> None:
        scene = self.scene
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                            np.asarray(rgba, np.float32))  # fmt: skip
        mujoco.mjv_connector(geom, kind, width_m, np.asarray(start, float),
                             np.asarray(end, float))  # fmt: skip
        scene.ngeom += 1

    def _add_planes(self, data: mujoco.MjData) -> None:
        """Each plane of the model as a box whose top face is the plane (module docstring)."""
        for plane in self._planes:
            half_x, half_y = (float(v) or INFINITE_PLANE_HALF_SIZE_M
                              for v in self.model.geom_size[plane, :2])  # fmt: skip
            mat = data.geom_xmat[plane].reshape(3, 3)
            centre = data.geom_xpos[plane] - 0.5 * PLANE_THICKNESS_M * mat[:, 2]
            size = (half_x, half_y, 0.5 * PLANE_THICKNESS_M)
            self._geom(mujoco.mjtGeom.mjGEOM_BOX, size, centre, mat, self.model.geom_rgba[plane])

    def _add_grid(self, centre_m: np.ndarray) -> None:
        """Ground lines every GRID_SPACING_M [m] over ±GRID_HALF_EXTENT_M around the robot."""
        n = int(GRID_HALF_EXTENT_M / GRID_SPACING_M)
        ox, oy = (np.round(centre_m[:2] / GRID_SPACING_M) * GRID_SPACING_M).tolist()
        span = GRID_HALF_EXTENT_M
        for i in range(-n, n + 1):
            offset = i * GRID_SPACING_M
            for start, end in (
                ((ox + offset, oy - span, 0.001), (ox + offset, oy + span, 0.001)),
                ((ox - span, oy + offset, 0.001), (ox + span, oy + offset, 0.001)),
            ):
                self._connector(mujoco.mjtGeom.mjGEOM_LINE, 1.5, start, end, GRID_RGBA)  # fmt: skip

    def _add_annotations(self, annotations: FrameAnnotations) -> None:
        half_length, half_width = self.sole_half_size_m
        size = (half_length, half_width, 0.5 * FOOTSTEP_THICKNESS_M)
        for pose, foot in annotations.footsteps:
            c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
            mat = ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))
            position = (pose.x_m, pose.y_m, 0.5 * FOOTSTEP_THICKNESS_M)
            self._geom(mujoco.mjtGeom.mjGEOM_BOX, size, position, mat, FOOT_RGBA[foot])
        for xy, rgba in ((annotations.zmp_xy_m, ZMP_RGBA), (annotations.dcm_xy_m, DCM_RGBA)):
            if xy is not None and np.all(np.isfinite(xy)):
                position = (float(xy[0]), float(xy[1]), MARKER_RADIUS_M)
                self._geom(mujoco.mjtGeom.mjGEOM_SPHERE, (MARKER_RADIUS_M, 0, 0), position,
                           np.eye(3), rgba)  # fmt: skip
        if annotations.push is not None:
            point, force = (np.asarray(v, dtype=float) for v in annotations.push)
            magnitude = float(np.linalg.norm(force))
            if magnitude > 0.0:
                length = float(np.clip(PUSH_ARROW_M_PER_N * magnitude, *PUSH_ARROW_LIMITS_M))
                start = point - force / magnitude * length
                self._connector(mujoco.mjtGeom.mjGEOM_ARROW, 0.03, start, point, PUSH_RGBA)
