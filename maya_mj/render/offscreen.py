"""Offscreen OpenGL for MuJoCo's renderer (``MUJOCO_GL=egl``: Mesa on a CPU machine, the
NVIDIA driver on a GPU one).

MuJoCo picks its GL platform from ``MUJOCO_GL`` once, when ``mujoco`` is first imported. A
library must not set process-wide variables when it is imported, so the choice is made by
the process: the entry points that render call :func:`use_offscreen_gl` before they import
anything that imports MuJoCo, and a program of one's own sets ``MUJOCO_GL=egl`` in its
environment (as dm_control asks). :func:`check_offscreen_gl`, run before a renderer is
made, turns a missing choice on a machine without a display into an error that says what
to do, instead of GLFW's failure to open a window.
"""

from __future__ import annotations

import os
import sys

OFFSCREEN = ("egl", "osmesa")


def use_offscreen_gl() -> None:
    """Choose EGL for this process unless ``MUJOCO_GL`` already says otherwise. It takes
    effect only if MuJoCo has not been imported yet."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


def mujoco_gl_platform() -> str:
    """The GL platform MuJoCo chose at import (``egl``, ``osmesa``, ``glfw``...)."""
    from mujoco.rendering.classic import gl_context

    context = getattr(gl_context, "GLContext", None)
    module = getattr(context, "__module__", "") or ""
    return module.rpartition(".")[2] or os.environ.get("MUJOCO_GL", "glfw")


def check_offscreen_gl() -> None:
    """Refuse to render with a windowed GL platform where there is no display."""
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    platform = mujoco_gl_platform() if "mujoco" in sys.modules else "unknown"
    if platform not in OFFSCREEN:
        raise RuntimeError(
            f"offscreen rendering: MuJoCo chose GL platform {platform!r} and there is no "
            "display; set MUJOCO_GL=egl (or osmesa) in the environment before mujoco is "
            "imported"
        )
