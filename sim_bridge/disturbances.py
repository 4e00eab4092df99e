"""External pushes: a force and torque on a named body from time t for a duration d.

A :class:`Push` acts on the body's centre of mass, force [N] and torque [N·m] expressed in
the world frame (MuJoCo's ``xfrc_applied``), during every physics step that starts in
``[start_s, start_s + duration_s)``. Its impulse is ``force_n * duration_s`` [N·s]
(:meth:`Push.from_impulse` is the impulse form). The simulator requires ``start_s`` and
``duration_s`` to be whole numbers of physics steps, so the impulse delivered is exactly the
one asked for.

Command-line form (:meth:`Push.parse`): ``BODY:T:FX,FY,FZ:DUR`` (force) or
``BODY:T:FX,FY,FZ,TX,TY,TZ:DUR``; with ``impulse=True`` the numbers are an impulse [N·s] and
an angular impulse [N·m·s] delivered over DUR.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.errors import InvalidInputError, require_finite


@dataclass(frozen=True)
class Push:
    """A constant wrench on ``body`` (world frame, at its CoM) over a time window."""

    body: str
    start_s: float
    duration_s: float
    force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not self.body:
            raise InvalidInputError("push: body name is empty")
        require_finite("push start_s", self.start_s)
        require_finite("push duration_s", self.duration_s)
        if self.start_s < 0.0 or self.duration_s <= 0.0:
            raise InvalidInputError(
                f"push on {self.body}: start_s must be >= 0 and duration_s > 0 "
                f"(got {self.start_s}, {self.duration_s})"
            )
        for name in ("force_n", "torque_nm"):
            vector = require_finite(f"push {name}", getattr(self, name), (3,))
            object.__setattr__(self, name, tuple(float(v) for v in vector))

    @classmethod
    def from_impulse(
        cls,
        body: str,
        start_s: float,
        duration_s: float,
        impulse_n_s=(0.0, 0.0, 0.0),
        angular_impulse_n_m_s=(0.0, 0.0, 0.0),
    ) -> Push:
        """The push that delivers ``impulse_n_s`` [N·s] (and ``angular_impulse_n_m_s``) over
        ``duration_s`` as a constant force."""
        if not duration_s > 0.0:
            raise InvalidInputError(f"push on {body}: duration_s must be > 0, got {duration_s}")
        force = require_finite("push impulse_n_s", impulse_n_s, (3,)) / duration_s
        torque = (
            require_finite("push angular_impulse_n_m_s", angular_impulse_n_m_s, (3,)) / duration_s
        )
        return cls(body, start_s, duration_s, tuple(force), tuple(torque))

    @property
    def impulse_n_s(self) -> np.ndarray:
        """Linear impulse delivered [N·s] (world frame)."""
        return np.asarray(self.force_n) * self.duration_s

    @classmethod
    def parse(cls, text: str, impulse: bool = False) -> Push:
        """``BODY:T:FX,FY,FZ[,TX,TY,TZ]:DUR`` (see the module docstring)."""
        try:
            body, start, values, duration = text.rsplit(":", 3)
            numbers = [float(v) for v in values.split(",")]
            if len(numbers) not in (3, 6):
                raise ValueError("give 3 force or 6 force and torque components")
            start_s, duration_s = float(start), float(duration)
        except ValueError as error:
            raise InvalidInputError(
                f"push {text!r}: expected BODY:T:FX,FY,FZ[,TX,TY,TZ]:DUR ({error})"
            ) from None
        linear, angular = numbers[:3], (numbers[3:] or [0.0, 0.0, 0.0])
        if impulse:
            return cls.from_impulse(body, start_s, duration_s, linear, angular)
        return cls(body, start_s, duration_s, tuple(linear), tuple(angular))


@dataclass(frozen=True)
class ScheduledPush:
    """A :class:`Push` resolved against a model: body id and a window in physics steps."""

    push: Push
    body_id: int
    first_step: int
    steps: int

    def active(self, step: int) -> bool:
        """True if the physics step number ``step`` lies in the push window."""
        return self.first_step <= step < self.first_step + self.steps

    @property
    def wrench(self) -> np.ndarray:
        """``xfrc_applied`` row: force [N] then torque [N·m], world frame."""
        return np.concatenate([self.push.force_n, self.push.torque_nm])


def whole_steps(name: str, value_s: float, physics_dt_ns: int) -> int:
    """``value_s`` as a whole number of physics steps, or InvalidInputError."""
    steps = round(value_s * 1e9 / physics_dt_ns)
    if abs(steps * physics_dt_ns - value_s * 1e9) > 1e-3 * physics_dt_ns:
        raise InvalidInputError(
            f"{name} = {value_s:g} s is not a whole number of physics steps "
            f"({physics_dt_ns * 1e-9:g} s)"
        )
    return steps
