"""``python -m quadsim.egl_check``: can this machine render offscreen? If not, what to install.

Prints one verdict line: either ``EGL: ok`` followed by the renderer's name (for example, Mesa's
llvmpipe on a CPU-only server), or ``EGL: not available`` followed by the reason and the Debian/Ubuntu
packages that provide it. Exit status is 0 when a frame was rendered and 1 otherwise. ``make install``
runs this after installing the package and ignores the status, so a machine without EGL still
installs but says what rendering needs.
"""

from __future__ import annotations

import sys
import time

# isort: off
from quadsim import _gl  # before mujoco: MUJOCO_GL=egl unless the user chose a backend
# isort: on

missing_pieces = _gl.missing_pieces  # kept here: the name this module has always offered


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
    if _gl.backend() == "egl":  # (for another backend the reason already says what to do)
        lines.append(f"to render videos (quadsim render, make demo), install Mesa's EGL: {_gl.install_hint()}")
    return False, "\n".join(lines)


def main() -> int:
    ok, message = check()
    sys.stdout.write(message + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
