"""Inputs and outputs of the whole-body controller (:mod:`closedloop_walking.core.wbc`), and
their validation.

Frames and units: world frame unless named; positions [m], velocities [m/s], forces [N],
moments [N m]; wrenches are :class:`~closedloop_walking.core.force_control.SoleWrench`
(ground on sole, at the sole origin, in the sole frame).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.footsteps import Foot, SolePose
from closedloop_walking.core.force_control import SoleWrench

_add_reduce = np.add.reduce  # np.sum without its Python wrapper (the same reduction)
_FLOAT = np.dtype(float)
_FEET = frozenset(Foot)


@dataclass(frozen=True)
class SwingStep:
    """The plan's current step: ``foot`` lifts at ``lift_off_s`` (t_ds) and lands at
    ``target`` (world x, y [m], yaw [rad]) at height ``target_height_m`` at ``touchdown_s``
    (t_s), tilted by ``target_tilt_rad`` (the ground's roll and pitch as a tilt (t_x, t_y)
    [rad], :mod:`~closedloop_walking.core.swing`; zero: a level sole)."""

    foot: Foot
    target: SolePose
    lift_off_s: float
    touchdown_s: float
    target_height_m: float = 0.0
    target_tilt_rad: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class WbcInput:
    """One tick's references and measurements, at time ``t_s`` [s].

    CoM references are world-frame (3,) vectors [m], [m/s], [m/s²] (the MPC's, at the
    pendulum height). Wrenches are per foot (:class:`SoleWrench`: ground on sole, sole
    frame): ``measured_wrenches`` for both feet, ``reference_wrenches`` (the force
    distribution's) for the feet in support; a support foot without a reference has no
    admittance. ``swing`` is the plan's current or next step, or None (standing).
    """

    t_s: float
    com_reference_m: np.ndarray
    com_velocity_reference_mps: np.ndarray
    com_acceleration_reference_mps2: np.ndarray
    measured_wrenches: Mapping[Foot, SoleWrench]
    reference_wrenches: Mapping[Foot, SoleWrench]
    swing: SwingStep | None = None


@dataclass(frozen=True)
class TaskErrors:
    """Diagnostics of one tick, at the control robot's state before the update.

    ``com_m``: CoM reference − CoM [m]; ``chest_rad``: rotation vector from the chest to its
    target (world) [rad]; ``posture_rad``: largest |half-sitting − joint| [rad];
    ``swing_m``: swing reference − swing sole position [m] (None without swing);
    ``moment_error_nm``: measured − reference sole moments (τ_x, τ_y) [N m] per admittance
    foot; ``admittance_velocity``: (ω_x,r, ω_y,r, v_z,r) [rad/s, m/s] of (13)-(15) per
    support foot; ``ffdc_velocity_difference_mps``: v_δf of (16) (0 outside double support).
    """

    com_m: np.ndarray
    chest_rad: np.ndarray
    posture_rad: float
    swing_m: np.ndarray | None
    moment_error_nm: dict[Foot, np.ndarray]
    admittance_velocity: dict[Foot, np.ndarray]
    ffdc_velocity_difference_mps: float


@dataclass(frozen=True)
class WbcOutput:
    """Joint position commands [rad] for ``t_s + δ`` in ``joint_names`` order, the feet in
    support after this tick, the foot that touched down this tick (if any), the errors."""

    t_s: float
    joint_names: tuple[str, ...]
    joint_positions_rad: np.ndarray
    support: frozenset[Foot]
    touchdown: Foot | None
    errors: TaskErrors | None = field(default=None, repr=False)

    def commands(self) -> dict[str, float]:
        """Joint position commands by joint name [rad]."""
        return dict(zip(self.joint_names, self.joint_positions_rad.tolist(), strict=True))


def validated(inputs: WbcInput) -> WbcInput:
    """``inputs`` with float arrays, or InvalidInputError naming the first bad field."""
    try:  # fast path: every value finite and well shaped, checked at once
        arrays = _given_arrays(inputs)
        if arrays is None:  # some need converting
            checked, arrays = _as_arrays(inputs)
        else:
            checked = inputs
        _check_feet(checked)
        if math.isfinite(float(_add_reduce(np.concatenate(arrays))) + _scalars(inputs)):
            return checked
    except (TypeError, ValueError, AttributeError):
        pass
    _name_bad_field(inputs)
    raise InvalidInputError(f"whole-body input not usable: {inputs!r}")


def _given_arrays(inputs: WbcInput) -> list[np.ndarray] | None:
    """The input's arrays if each is already a float array of shape (3,), else None."""
    arrays = [
        inputs.com_reference_m,
        inputs.com_velocity_reference_mps,
        inputs.com_acceleration_reference_mps2,
    ]
    for group in (inputs.measured_wrenches, inputs.reference_wrenches):
        for w in group.values():
            arrays += (w.force_n, w.torque_nm)
    for a in arrays:
        if type(a) is not np.ndarray or a.dtype is not _FLOAT or a.shape != (3,):
            return None
    return arrays


def _as_arrays(inputs: WbcInput) -> tuple[WbcInput, list[np.ndarray]]:
    """The input with float arrays and its arrays; ValueError if a shape is wrong."""
    com = [
        np.asarray(x, dtype=float)
        for x in (
            inputs.com_reference_m,
            inputs.com_velocity_reference_mps,
            inputs.com_acceleration_reference_mps2,
        )
    ]
    wrenches = [
        {foot: SoleWrench(np.asarray(w.force_n, float), np.asarray(w.torque_nm, float))
         for foot, w in group.items()}
        for group in (inputs.measured_wrenches, inputs.reference_wrenches)
    ]  # fmt: skip
    arrays = com + [
        a for group in wrenches for w in group.values() for a in (w.force_n, w.torque_nm)
    ]
    if any(a.shape != (3,) for a in arrays):
        raise ValueError("shape")
    return WbcInput(inputs.t_s, *com, *wrenches, inputs.swing), arrays


def _check_feet(inputs: WbcInput) -> None:
    """ValueError unless both feet have a measured wrench and every reference is a foot's."""
    if inputs.measured_wrenches.keys() != _FEET:
        raise ValueError("feet")
    if not _FEET.issuperset(inputs.reference_wrenches):  # Foot members are equal by identity
        raise ValueError("unknown foot")


def _scalars(inputs: WbcInput) -> float:
    """The sum of the input's scalars (finite iff each is); ValueError on a bad swing."""
    scalars = float(inputs.t_s)
    swing = inputs.swing
    if swing is not None:
        if not isinstance(swing.foot, Foot) or not swing.touchdown_s > swing.lift_off_s:
            raise ValueError("swing")
        scalars += swing.target.x_m + swing.target.y_m + swing.target.yaw_rad
        scalars += swing.target_height_m + swing.lift_off_s + swing.touchdown_s
        tilt_x, tilt_y = swing.target_tilt_rad
        scalars += float(tilt_x) + float(tilt_y)
    return scalars


def _name_bad_field(inputs: WbcInput) -> None:
    """Raise InvalidInputError naming the first field of ``inputs`` that is not usable."""
    require_finite("WBC time", inputs.t_s, ())
    require_finite("CoM reference", inputs.com_reference_m, (3,))
    require_finite("CoM velocity reference", inputs.com_velocity_reference_mps, (3,))
    require_finite("CoM acceleration reference", inputs.com_acceleration_reference_mps2, (3,))
    _wrenches("measured", inputs.measured_wrenches)
    if set(inputs.measured_wrenches) != set(Foot):
        feet = sorted(str(foot) for foot in inputs.measured_wrenches)
        raise InvalidInputError(f"measured wrenches needed for both feet, got {feet}")
    _wrenches("reference", inputs.reference_wrenches)
    swing = inputs.swing
    if swing is not None:
        if not isinstance(swing.foot, Foot):
            raise InvalidInputError(f"swing foot must be a Foot, got {swing.foot!r}")
        target = (swing.target.x_m, swing.target.y_m, swing.target.yaw_rad)
        require_finite("swing target", target + (swing.target_height_m,))
        require_finite("swing target tilt", swing.target_tilt_rad, (2,))
        require_finite("swing times", (swing.lift_off_s, swing.touchdown_s))
        if not swing.touchdown_s > swing.lift_off_s:
            raise InvalidInputError("swing touchdown must come after its lift-off")


def _wrenches(kind: str, wrenches: Mapping) -> None:
    for foot, wrench in wrenches.items():
        if not isinstance(foot, Foot):
            raise InvalidInputError(f"{kind} wrench for an unknown foot {foot!r}")
        wrench.validated(f"{foot.value} {kind}")
