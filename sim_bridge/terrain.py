"""The four grounds of Sec. VII: flat, small obstacles (uneven), slope and compliant (soft).

Terrain is a parameter of the simulation (:class:`Terrain`), not a model file: its geoms are
added to the robot's :class:`mujoco.MjSpec` in the world body, ``contype=0, conaffinity=1``
so that they touch the soles only. The robot starts standing at the origin; obstacles and the
slope begin ``start_x_m`` ahead of it.

- ``flat``: the plane z = 0.
- ``uneven``: the plane plus seeded random boxes (flat tops, random yaw) up to
  ``max_height_m`` high (default 3 cm, the paper's "small obstacles") in the strip
  ``start_x_m <= x <= start_x_m + 4 m``, ``|y| <= 0.6 m``. Same seed, same boxes.
- ``bumpy``: the plane plus a seeded smooth height field (MuJoCo ``hfield``) from 0 to
  ``max_height_m`` over the same strip: white noise low-passed by a Gaussian of
  ``bump_length_m`` standard deviation, faded to 0 over the strip's first and last 0.3 m
  and its sides (the paper's outdoor ground, "uneven surfaces with varying local slopes",
  Sec. VII-D, where ``uneven`` has sharp-edged boxes). :func:`bumpy_heights` gives the grid.
- ``slope``: flat up to ``start_x_m``, then a plane inclined by ``slope_deg`` (> 0 uphill
  along +x, < 0 downhill).
- ``soft``: the plane z = 0 with a compliant contact: vertical stiffness
  ``stiffness_n_per_m`` [N/m] and damping ``damping_n_s_per_m`` [N·s/m] of the ground under
  the two soles of the standing robot together (each sole half of it; the paper's mattress).

Soft ground through MuJoCo's direct ``solref`` (negative values). For a contact with constant
impedance d (``solimp = (d, d, ...)``) MuJoCo's soft constraint gives, at rest, the normal force
``f = -solref[0] / ((1 - d) A) * penetration`` and, in motion, the damping force
``-solref[1] / ((1 - d) A) * velocity`` (``mj_makeImpedance``: K = -solref[0] / d²,
B = -solref[1] / d, R = (1 - d) / d * A, f = R⁻¹ (−B v − K d r)), where A is the contact's
inverse-inertia approximation (``body_invweight0`` of the sole body, elliptic cones). Each sole
box touches a plane at its four corners, so a contact of one corner must have stiffness
k / 8 and damping b / 8 when the robot stands on both feet:
``solref = (-(k/8) (1 - d) A, -(b/8) (1 - d) A)``, see :func:`soft_contact_solref`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from closedloop_walking.core.errors import InvalidInputError

TERRAIN_KINDS = ("flat", "uneven", "bumpy", "slope", "soft")
SEEDED_KINDS = ("uneven", "bumpy")
"""The kinds whose ground the seed shapes."""
SOFT_IMPEDANCE = 0.5
"""Constant impedance d of soft-ground contacts (``solimp = (d, d, 0.001, 0.5, 2)``)."""
CORNERS_PER_SOLE = 4
"""Contacts between a sole box and a plane (its four bottom corners)."""
UNEVEN_LENGTH_M = 4.0
UNEVEN_HALF_WIDTH_M = 0.6
UNEVEN_OBSTACLES = 40
BUMPY_CELL_M = 0.02
"""Grid spacing of the ``bumpy`` height field [m]."""
BUMPY_FADE_M = 0.3
_RAMP_HALF_LENGTH_M = 10.0
_RAMP_HALF_THICKNESS_M = 0.5
_RAMP_HALF_WIDTH_M = 2.0


@dataclass(frozen=True)
class Terrain:
    """Which ground, and its parameters; unused parameters are ignored."""

    kind: str = "flat"
    """One of :data:`TERRAIN_KINDS`."""
    max_height_m: float = 0.03
    """``uneven``: tallest obstacle [m]; ``bumpy``: highest point [m]."""
    bump_length_m: float = 0.15
    """``bumpy``: standard deviation of the Gaussian that smooths the noise [m]."""
    slope_deg: float = 5.0
    """``slope``: inclination [deg], > 0 uphill along +x."""
    start_x_m: float = 0.5
    """``uneven``, ``slope``: where the obstacles or the slope begin [m]."""
    stiffness_n_per_m: float = 1.0e5
    """``soft``: vertical stiffness under both soles of the standing robot [N/m]."""
    damping_n_s_per_m: float = 4.0e3
    """``soft``: vertical damping under both soles [N·s/m]."""

    def __post_init__(self) -> None:
        if self.kind not in TERRAIN_KINDS:
            raise InvalidInputError(f"terrain {self.kind!r}: expected one of {TERRAIN_KINDS}")
        if not 0.0 < self.max_height_m <= 0.2:
            raise InvalidInputError(
                f"terrain max_height_m must be in (0, 0.2], got {self.max_height_m}"
            )
        if not 0.02 <= self.bump_length_m <= 1.0:
            raise InvalidInputError(
                f"terrain bump_length_m must be in [0.02, 1], got {self.bump_length_m}"
            )
        if not abs(self.slope_deg) < 45.0:
            raise InvalidInputError(f"terrain slope_deg must be in (-45, 45), got {self.slope_deg}")
        if self.stiffness_n_per_m <= 0.0 or self.damping_n_s_per_m < 0.0:
            raise InvalidInputError(
                "terrain stiffness must be > 0 and damping >= 0, got "
                f"{self.stiffness_n_per_m}, {self.damping_n_s_per_m}"
            )

    @classmethod
    def parse(cls, text: str) -> Terrain:
        """``flat``, ``uneven[:H_m]``, ``bumpy[:H_m[,L_m]]``, ``slope[:DEG]``,
        ``soft[:K_N_per_m[,B_Ns_per_m]]``."""
        kind, _, args = text.partition(":")
        try:
            values = [float(v) for v in args.split(",")] if args else []
        except ValueError:
            raise InvalidInputError(f"terrain {text!r}: parameters must be numbers") from None
        names = {"flat": [], "uneven": ["max_height_m"], "slope": ["slope_deg"]}
        names["bumpy"] = ["max_height_m", "bump_length_m"]
        names["soft"] = ["stiffness_n_per_m", "damping_n_s_per_m"]
        if kind not in names or len(values) > len(names[kind]):
            raise InvalidInputError(
                f"terrain {text!r}: expected flat, uneven[:H], bumpy[:H[,L]], slope[:DEG] "
                "or soft[:K[,B]]"
            )
        return cls(kind=kind, **dict(zip(names[kind], values, strict=False)))


@dataclass(frozen=True)
class Obstacle:
    """One box of the uneven ground: centre of its top face, half sizes, yaw."""

    x_m: float
    y_m: float
    height_m: float
    half_length_m: float
    half_width_m: float
    yaw_rad: float


def uneven_obstacles(terrain: Terrain, seed: int) -> tuple[Obstacle, ...]:
    """The seeded obstacles of ``uneven`` ground (pure numpy: same seed, same boxes)."""
    rng = np.random.default_rng(seed)
    n = UNEVEN_OBSTACLES
    x = terrain.start_x_m + rng.uniform(0.0, UNEVEN_LENGTH_M, n)
    y = rng.uniform(-UNEVEN_HALF_WIDTH_M, UNEVEN_HALF_WIDTH_M, n)
    height = terrain.max_height_m * rng.uniform(0.2, 1.0, n)
    half_sizes = rng.uniform(0.03, 0.15, (n, 2))
    yaw = rng.uniform(-math.pi, math.pi, n)
    return tuple(
        Obstacle(
            float(x[i]), float(y[i]), float(height[i]), *map(float, half_sizes[i]), float(yaw[i])
        )
        for i in range(n)
    )


def bumpy_heights(terrain: Terrain, seed: int) -> np.ndarray:
    """The ``bumpy`` height field [m], rows along y and columns along x, on a
    :data:`BUMPY_CELL_M` grid over the strip (x from ``start_x_m``, y from −0.6 m); its
    minimum is 0 (the faded border) and its maximum ``max_height_m``. Pure numpy."""
    cols = int(round(UNEVEN_LENGTH_M / BUMPY_CELL_M)) + 1
    rows = int(round(2.0 * UNEVEN_HALF_WIDTH_M / BUMPY_CELL_M)) + 1
    noise = np.random.default_rng(seed).standard_normal((rows, cols))
    sigma = terrain.bump_length_m / BUMPY_CELL_M  # [cells]
    ky = np.fft.fftfreq(rows)[:, None]
    kx = np.fft.rfftfreq(cols)[None, :]
    gain = np.exp(-2.0 * (np.pi * sigma) ** 2 * (kx**2 + ky**2))  # a Gaussian's spectrum
    smooth = np.fft.irfft2(np.fft.rfft2(noise) * gain, s=(rows, cols))
    smooth -= smooth.min()

    def fade(n: int) -> np.ndarray:
        d = np.minimum(np.arange(n), np.arange(n)[::-1]) * BUMPY_CELL_M / BUMPY_FADE_M
        d = np.clip(d, 0.0, 1.0)
        return d * d * (3.0 - 2.0 * d)  # smoothstep: 0 on the border, 1 inside

    field = smooth * fade(rows)[:, None] * fade(cols)[None, :]
    return terrain.max_height_m * field / field.max()


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]


def _add_static(body: mujoco.MjsBody, name: str, **kwargs) -> None:
    body.add_geom(
        name=name, contype=0, conaffinity=1, condim=3, rgba=[0.5, 0.5, 0.45, 1.0], **kwargs
    )


def _add_plane(world: mujoco.MjsBody, z_m: float = 0.0) -> None:
    _add_static(
        world,
        "terrain_floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[20, 20, 0.05],
        pos=[0, 0, z_m],
    )


def _add_ramp(world: mujoco.MjsBody, terrain: Terrain) -> None:
    """A thick box whose top face starts at (start_x_m, 0, 0) and rises by slope_deg."""
    theta = math.radians(terrain.slope_deg)
    lh, th = _RAMP_HALF_LENGTH_M, _RAMP_HALF_THICKNESS_M
    centre = [
        terrain.start_x_m + lh * math.cos(theta) + th * math.sin(theta),
        0.0,
        lh * math.sin(theta) - th * math.cos(theta),
    ]
    quat = [math.cos(-0.5 * theta), 0.0, math.sin(-0.5 * theta), 0.0]
    size = [lh, _RAMP_HALF_WIDTH_M, th]
    _add_static(
        world, "terrain_ramp", type=mujoco.mjtGeom.mjGEOM_BOX, size=size, pos=centre, quat=quat
    )


def add_terrain(spec: mujoco.MjSpec, terrain: Terrain, seed: int) -> None:
    """Add the geoms of ``terrain`` to ``spec`` (world body)."""
    world = spec.worldbody
    if terrain.kind == "slope" and terrain.slope_deg < 0.0:
        # Downhill: a platform at z = 0 behind start_x_m, the ramp, a catch plane far below.
        size = [_RAMP_HALF_LENGTH_M, _RAMP_HALF_WIDTH_M, _RAMP_HALF_THICKNESS_M]
        pos = [terrain.start_x_m - size[0], 0.0, -size[2]]
        _add_static(world, "terrain_platform", type=mujoco.mjtGeom.mjGEOM_BOX, size=size, pos=pos)
        drop_m = 2.0 * _RAMP_HALF_LENGTH_M * math.sin(math.radians(-terrain.slope_deg))
        _add_plane(world, -drop_m - 1.0)
    else:
        _add_plane(world)
    if terrain.kind == "slope":
        _add_ramp(world, terrain)
    if terrain.kind == "bumpy":
        heights = bumpy_heights(terrain, seed)
        rows, cols = heights.shape
        spec.add_hfield(
            name="terrain_bumps",
            size=[0.5 * UNEVEN_LENGTH_M, UNEVEN_HALF_WIDTH_M, terrain.max_height_m, 0.05],
            nrow=rows, ncol=cols, userdata=(heights / terrain.max_height_m).ravel().tolist(),
        )  # fmt: skip
        _add_static(
            world, "terrain_bumpy", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain_bumps",
            pos=[terrain.start_x_m + 0.5 * UNEVEN_LENGTH_M, 0.0, 0.0],
        )  # fmt: skip
    if terrain.kind == "uneven":
        for i, box in enumerate(uneven_obstacles(terrain, seed)):
            _add_static(
                world,
                f"terrain_obstacle_{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[box.half_length_m, box.half_width_m, 0.5 * box.height_m],
                pos=[box.x_m, box.y_m, 0.5 * box.height_m],
                quat=_yaw_quat(box.yaw_rad),
            )


def soft_contact_solref(
    stiffness_n_per_m: float, damping_n_s_per_m: float, inverse_weight: float
) -> tuple[float, float]:
    """Direct ``solref`` of one sole-corner contact for a ground of the given stiffness and
    damping under both soles (the mapping of the module docstring, d = SOFT_IMPEDANCE).

    ``inverse_weight`` is MuJoCo's A of the contact, ``body_invweight0`` of the sole body
    (translation part) [1/kg].
    """
    scale = (1.0 - SOFT_IMPEDANCE) * inverse_weight / (2 * CORNERS_PER_SOLE)
    return (-stiffness_n_per_m * scale, -damping_n_s_per_m * scale)


def apply_soft_ground(
    model: mujoco.MjModel, terrain: Terrain, sole_geom_ids, sole_body_ids
) -> None:
    """Give the sole geoms (which decide their contacts, ``priority=1``) the soft contact of
    ``terrain`` in the compiled ``model``; nothing for other kinds."""
    if terrain.kind != "soft":
        return
    for geom, body in zip(sole_geom_ids, sole_body_ids, strict=True):
        inverse_weight = float(model.body_invweight0[body, 0])
        model.geom_solref[geom] = soft_contact_solref(
            terrain.stiffness_n_per_m, terrain.damping_n_s_per_m, inverse_weight
        )
        model.geom_solimp[geom] = [SOFT_IMPEDANCE, SOFT_IMPEDANCE, 0.001, 0.5, 2.0]
