"""The OpenGL backend MuJoCo renders offscreen with (videos, ``simulate --video``).

MuJoCo reads the environment variable ``MUJOCO_GL`` once, when ``mujoco`` is first imported.
:func:`prefer_egl` (called by ``sim_bridge/__init__.py``, before any module of the package
imports ``mujoco``) sets it to ``egl`` when it is unset: EGL renders without a display
(Debian's mesa). :func:`offscreen_context` then makes a context of the backend that
``MUJOCO_GL`` names (the user's choice is respected), or tries :data:`OFFSCREEN_BACKENDS` in
turn when it names none, and raises :class:`GlBackendError`, one line naming every backend
tried and why it failed, when none works. A ``MUJOCO_GL`` that breaks ``import mujoco`` itself
(``osmesa`` without an OSMesa library: PyOpenGL fails while mujoco loads) is reported the same
way by :func:`import_mujoco`.
"""

from __future__ import annotations

import importlib
import os
import sys

GL_ENVIRONMENT_VARIABLE = "MUJOCO_GL"
OFFSCREEN_BACKENDS = ("egl", "osmesa", "glfw")
"""Backends tried in this order when ``MUJOCO_GL`` names none of them."""


class GlBackendError(RuntimeError):
    """No OpenGL backend could make an offscreen context."""


def prefer_egl() -> None:
    """Set ``MUJOCO_GL=egl`` unless it is set or ``mujoco`` is already imported (then its
    choice is made and changing the variable would only mislead)."""
    if "mujoco" not in sys.modules:
        os.environ.setdefault(GL_ENVIRONMENT_VARIABLE, "egl")


def import_mujoco() -> None:
    """Import ``mujoco``; GlBackendError in one line if it fails with a ``MUJOCO_GL`` set."""
    try:
        import mujoco  # noqa: F401
    except Exception as error:
        chosen = os.environ.get(GL_ENVIRONMENT_VARIABLE)
        if not chosen:
            raise
        raise GlBackendError(
            f"mujoco cannot be imported with {GL_ENVIRONMENT_VARIABLE}={chosen} "
            f"({_one_line(error)}); tried {chosen} only: unset it to render with EGL"
        ) from None


def backends_to_try() -> tuple[str, ...]:
    """The backend ``MUJOCO_GL`` names if it is one of :data:`OFFSCREEN_BACKENDS`, else all
    of them in order."""
    chosen = os.environ.get(GL_ENVIRONMENT_VARIABLE, "").strip().lower()
    return (chosen,) if chosen in OFFSCREEN_BACKENDS else OFFSCREEN_BACKENDS


def offscreen_context(width: int, height: int):
    """``(context, backend)``: a current OpenGL context of ``width`` x ``height`` pixels
    (``free()`` it when done) and the backend's name; :class:`GlBackendError` if none of
    :func:`backends_to_try` works."""
    failures = []
    for backend in backends_to_try():
        try:
            module = importlib.import_module(f"mujoco.{backend}")
            context = module.GLContext(width, height)
            context.make_current()
        except Exception as error:  # each backend fails its own way (ImportError, GLError...)
            failures.append(f"{backend} ({_one_line(error)})")
            continue
        return context, backend
    raise GlBackendError(
        "no OpenGL backend can render offscreen: tried " + "; ".join(failures)
        + f" (set {GL_ENVIRONMENT_VARIABLE} to choose one)"
    )  # fmt: skip


def _one_line(error: Exception) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) <= 160 else text[:157] + "..."
