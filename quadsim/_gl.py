"""Choose MuJoCo's OpenGL backend before ``mujoco`` is imported: EGL, unless the user chose one.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, so this module must be imported
first wherever rendering matters (``quadsim.render`` and the ``render`` command import it at their
top). Servers have no display, so the default is EGL (Mesa's llvmpipe on CPU-only machines); a user
who set ``MUJOCO_GL`` (``osmesa``, ``glfw``) keeps their choice. ``PYOPENGL_PLATFORM`` follows EGL
for the same reason: PyOpenGL also picks its platform once, at import.
"""

from __future__ import annotations

import os

# Debian/Ubuntu packages of Mesa's EGL with the llvmpipe software renderer (``quadsim.egl_check``).
EGL_PACKAGES = ("libegl1", "libegl-mesa0", "libgl1", "libgl1-mesa-dri", "libgles2")

if not os.environ.get("MUJOCO_GL", "").strip():
    os.environ["MUJOCO_GL"] = "egl"
if os.environ["MUJOCO_GL"].strip().lower() == "egl":
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def backend() -> str:
    """The OpenGL backend quadsim renders with: ``egl`` unless ``MUJOCO_GL`` says otherwise."""
    return os.environ.get("MUJOCO_GL", "egl").strip().lower() or "egl"


def install_hint() -> str:
    """The command that installs Mesa's EGL on Debian/Ubuntu (llvmpipe renders on the CPU)."""
    return "sudo apt-get install " + " ".join(EGL_PACKAGES)
