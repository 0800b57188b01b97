"""Choose MuJoCo's OpenGL backend before ``mujoco`` is imported: EGL, unless the user chose one.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, so this module must be imported
first wherever rendering matters (``quadsim.render`` and the ``render`` command import it at their
top). Servers have no display, so the default is EGL (Mesa's llvmpipe on CPU-only machines); a user
who set ``MUJOCO_GL`` (``osmesa``, ``glfw``) keeps their choice. ``PYOPENGL_PLATFORM`` follows EGL
for the same reason: PyOpenGL also picks its platform once, at import.
"""

from __future__ import annotations

import ctypes.util
import os

# Debian/Ubuntu packages of Mesa's EGL with the llvmpipe software renderer (``quadsim.egl_check``).
EGL_PACKAGES = ("libegl1", "libegl-mesa0", "libgl1", "libgl1-mesa-dri", "libgles2")
# MUJOCO_GL values quadsim renders with, and the mujoco module whose GLContext each one uses (Linux).
# The aliases are MuJoCo's own (mujoco/rendering/classic/gl_context.py): they all mean GLFW.
BACKENDS = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa",
            **{v: "mujoco.glfw" for v in ("glfw", "glx", "enable", "enabled", "on", "true", "1")}}
SUPPORTED = "egl (the default, offscreen), osmesa (offscreen) or glfw (needs a display)"
_VENDOR_DIRS = ("/usr/share/glvnd/egl_vendor.d", "/etc/glvnd/egl_vendor.d")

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


def missing_pieces() -> list[str]:
    """Which parts of Mesa's EGL stack are absent on this (Linux) machine, as package names."""
    missing = []
    if ctypes.util.find_library("EGL") is None:
        missing.append("libegl1")
    vendors = [f for d in _VENDOR_DIRS if os.path.isdir(d) for f in os.listdir(d)]
    if not any("mesa" in f for f in vendors):
        missing.append("libegl-mesa0")
    if ctypes.util.find_library("GL") is None:
        missing.append("libgl1")
    if not any(os.path.exists(f"/usr/lib/{arch}/dri/swrast_dri.so")
               for arch in ("x86_64-linux-gnu", "aarch64-linux-gnu")) and not os.path.exists(
            "/usr/lib/dri/swrast_dri.so"):
        missing.append("libgl1-mesa-dri")
    return missing


def use_egl_advice() -> str:
    """What to do instead of a backend the user chose that failed: EGL, installed here or not."""
    pieces = missing_pieces()
    if not pieces:
        return "unset MUJOCO_GL to render offscreen with EGL, which is installed here"
    return f"unset MUJOCO_GL and install Mesa's EGL to render offscreen: {install_hint()}"
