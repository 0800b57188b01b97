"""``python -m quadsim.egl_check``: can this machine render offscreen? If not, what to install.

Prints one verdict line: either ``EGL: ok`` followed by the renderer's name (for example, Mesa's
llvmpipe on a CPU-only server), or ``EGL: not available`` followed by the reason and the Debian/Ubuntu
packages that provide it. Exit status is 0 when a frame was rendered and 1 otherwise. ``make install``
runs this after installing the package and ignores the status, so a machine without EGL still
installs but says what rendering needs.
"""

from __future__ import annotations

import ctypes.util
import os
import sys
import time

# isort: off
from quadsim import _gl  # before mujoco: MUJOCO_GL=egl unless the user chose a backend
# isort: on

_VENDOR_DIRS = ("/usr/share/glvnd/egl_vendor.d", "/etc/glvnd/egl_vendor.d")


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


def check() -> tuple[bool, str]:
    """(ok, message): render one small frame of the quadsim scene with the configured backend."""
    t0 = time.perf_counter()
    try:
        from quadsim.render import egl_status
    except Exception as e:  # noqa: BLE001 - mujoco's own import fails on a bad or broken MUJOCO_GL
        ok, detail = False, f"importing mujoco failed ({type(e).__name__}: {' '.join(str(e).split())[:200]})"
    else:
        ok, detail = egl_status()
    if ok:
        return True, (f"{_gl.backend().upper()}: ok, renderer {detail} "
                      f"(first frame in {time.perf_counter() - t0:.2f} s)")
    lines = [f"{_gl.backend().upper()}: not available: {detail}"]
    pieces = missing_pieces() if sys.platform.startswith("linux") else []
    if pieces:
        lines.append("missing here: " + ", ".join(pieces))
    hint = _gl.install_hint()
    if _gl.backend() != "egl":
        lines.append(f"MUJOCO_GL={_gl.backend()} is set; unset it to use EGL (quadsim's default)")
    lines.append(f"to render videos (quadsim render, make demo), install Mesa's EGL: {hint}")
    return False, "\n".join(lines)


def main() -> int:
    ok, message = check()
    sys.stdout.write(message + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
