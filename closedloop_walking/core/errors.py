"""Typed errors of the core: bad input is refused before any QP, a failed QP carries its
problem so that it can be saved and replayed in a regression test."""

from __future__ import annotations

import numpy as np


class InvalidInputError(ValueError):
    """A state, command or plan that the controller must not use (NaN, inf, wrong shape)."""


def require_finite(name: str, value: object, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float array (of ``shape`` if given), or :class:`InvalidInputError`
    naming ``name``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} is not numeric: {value!r}") from exc
    if shape is not None and array.shape != shape:
        raise InvalidInputError(f"{name} has shape {array.shape}, expected {shape}")
    if not np.isfinite(array).all():
        raise InvalidInputError(f"{name} is not finite: {np.array2string(array, precision=4)}")
    return array
