"""What the render package raises: one-line messages that say what failed and what to do."""

from __future__ import annotations

from quadsim._gl import install_hint


class RenderUnavailable(RuntimeError):
    """No OpenGL context could be made. ``str()`` is one line that names the packages to install."""

    def __init__(self, reason: str, hint: bool = True):
        self.reason = reason
        super().__init__(f"{reason}; on Debian/Ubuntu install Mesa's EGL: {install_hint()} "
                         f"(then check with: python -m quadsim.egl_check)" if hint else reason)

def one_line(e: BaseException) -> str:
    """``Type: message`` on one line, at most 200 characters of message."""
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text[:200]}" if text else type(e).__name__


class OutputError(OSError):
    """A video file could not be written. ``str()`` is one line: the path, what failed and the OS error.

    Raised before anything is rendered when the output's directory cannot take a new file, and after
    encoding when ffmpeg or the disk failed. Either way the file that was at ``filename`` (if any) is
    unchanged and no temporary file is left beside it.
    """

    def __init__(self, path: object, what: str, err: int | None, reason: str):
        super().__init__(err, reason, str(path))
        self.what = what

    def __str__(self) -> str:
        return f"{self.filename}: {self.what}: {self.strerror}"
