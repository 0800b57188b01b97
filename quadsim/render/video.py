"""Encoding: frames through a bounded queue to a writer thread that feeds an ffmpeg subprocess.

Rendering and encoding overlap: the caller renders the next frame while the writer thread hands the
last one to ffmpeg, which encodes in its own process. The output is atomic (``quadsim.atomic``): ffmpeg
writes a temporary file beside the target, which is fsynced and renamed over the target only after
ffmpeg exited 0; on
any failure (ffmpeg's exit status, a full disk, an exception or Ctrl-C in the caller) the temporary is
removed and the old file at the target, if any, is untouched.
"""

from __future__ import annotations

import collections
import errno
import os
import queue
import re
import subprocess
import tempfile
import threading
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

from quadsim import atomic
from quadsim.render.errors import OutputError, one_line

FORMATS = (".mp4", ".gif")
DEFAULTS = {".mp4": (640, 480, 30.0), ".gif": (480, 360, 15.0)}  # width, height, fps per format
# Frame rates a player shows as given. GIF stores delays in centiseconds and browsers draw delays
# under 2 cs at 10 fps, so a GIF above 50 fps plays slower than one at 50.
FPS_RANGE = {".mp4": (1.0, 240.0), ".gif": (1.0, 50.0)}
SIZE_RANGE = (16, 8192)  # px, each side: a GL framebuffer llvmpipe makes, H.264 up to level 6.2's width

# strerror text -> errno, to turn the OS error that ffmpeg prints back into a number
_ERRNO_OF = {os.strerror(e): e for e in errno.errorcode}


def video_format(path: str | Path) -> str:
    """``.mp4`` or ``.gif`` from a path's suffix; ValueError otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{str(path)!r}: the output must end in .mp4 or .gif")
    return suffix


def _os_error(path: Path, what: str, e: OSError) -> OutputError:
    return OutputError(path, what, e.errno, e.strerror or one_line(e))


def check_output(path: str | Path) -> Path:
    """Refuse, before any work, an output that cannot be written; create its missing directories.

    The target must not be a directory and its directory must take a new file: a temporary one is
    made there and removed (``os.access`` alone says yes to root on a read-only or virtual file
    system such as /proc).

    Returns
    -------
    The path. Raises :class:`OutputError` (naming the path and the OS error) otherwise.
    """
    p = Path(path)
    video_format(p)
    above = p.parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():  # mkdir would say "File exists", which hides what is wrong
        raise OutputError(p, "cannot write the video", errno.ENOTDIR, f"{str(above)!r} is not a directory")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        atomic.check_writable(p)
    except OSError as e:
        raise _os_error(p, "cannot write the video", e) from None
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=p.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise _os_error(p, f"cannot create a file in {str(p.parent)!r}", e) from None
    return p


class _Discard(Exception):
    """Thrown into the atomic output to drop the temporary file (no rename)."""


class VideoWriter:
    """Frames to an ffmpeg subprocess on a writer thread, through a bounded queue.

    MP4 is H.264, yuv420p, ``+faststart`` (plays in browsers; needs even width and height). GIF uses
    one palette for the whole clip (ffmpeg's palettegen + paletteuse), so it stays small and does not
    flicker. The command line is the one imageio-ffmpeg's ``write_frames`` builds for these settings
    (its ffmpeg binary too), run here directly so that ffmpeg's exit status is checked and a stopped
    render can kill it. The file appears at ``path`` only when :meth:`close` succeeds (see the module).

    Frames are (H, W, 3) uint8 arrays, bottom row first (as :meth:`Renderer.draw` returns them). The
    writer flips them and must own them: pass a fresh array each time.

    Raises :class:`OutputError` (from the constructor, :meth:`put` or :meth:`close`) when the file
    cannot be written; the old file is then untouched and no temporary file is left.
    """

    def __init__(self, path: str | Path, width: int, height: int, fps: float, *, queue_size: int = 8,
                 crf: int = 23, preset: str = "veryfast"):
        import imageio_ffmpeg

        self.path = Path(path)
        self.kind = video_format(self.path)
        if self.kind == ".mp4" and (width % 2 or height % 2):
            raise ValueError(f"{width}x{height}: H.264 in yuv420p needs an even width and height")
        check_output(self.path)
        self.shape = (int(height), int(width), 3)
        self.frames = 0
        self.busy_s = 0.0  # time the writer thread spent handing frames to ffmpeg
        self._q: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=queue_size)
        self._error: BaseException | None = None
        self._closed = True  # until the constructor has finished: nothing for close() or __del__ to do
        self._committed = False  # the file is at path
        self._proc: subprocess.Popen | None = None
        self._tail: collections.deque[str] = collections.deque(maxlen=8)  # ffmpeg's last stderr lines
        self._out = atomic.atomic_path(self.path)  # the temporary beside the target, renamed by close()
        try:
            self._tmp = self._out.__enter__()
        except OSError as e:
            raise _os_error(self.path, "cannot create the temporary file", e) from None
        try:
            if self.kind == ".mp4":
                codec = ["-vcodec", "libx264", "-pix_fmt", "yuv420p", "-v", "error",
                         "-preset", preset, "-crf", str(crf), "-movflags", "+faststart"]
            else:
                graph = ("split[a][b];[a]palettegen=max_colors=128:stats_mode=full[p];"
                         "[b][p]paletteuse=dither=none:diff_mode=rectangle")
                codec = ["-vcodec", "gif", "-pix_fmt", "pal8", "-v", "error", "-filter_complex", graph,
                         "-loop", "0"]
            rate = str(Fraction(float(fps)).limit_denominator())  # as imageio-ffmpeg passes it
            cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-f", "rawvideo", "-vcodec", "rawvideo",
                   "-s", f"{int(width)}x{int(height)}", "-pix_fmt", "rgb24", "-r", rate, "-i", "-", "-an",
                   *codec, str(self._tmp)]
            # Its own session: a Ctrl-C at the terminal reaches Python only, which then kills ffmpeg
            # (rather than ffmpeg finishing a file that is then thrown away).
            self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.PIPE, start_new_session=True)
            self._log = threading.Thread(target=self._read_log, name="quadsim-ffmpeg-log", daemon=True)
            self._log.start()
            self._thread = threading.Thread(target=self._run, name="quadsim-video-writer", daemon=True)
            self._thread.start()
        except BaseException:
            if self._proc is not None:
                self._proc.kill()
                self._proc.wait()
                self._proc.stdin.close()
                self._proc.stderr.close()
            self._drop()
            raise
        self._closed = False

    def _read_log(self) -> None:
        for raw in self._proc.stderr:
            line = raw.decode(errors="replace").strip()
            if line and not line.startswith("Last message repeated"):
                self._tail.append(line)

    def _run(self) -> None:
        stdin = self._proc.stdin
        while True:
            frame = self._q.get()
            if frame is None:
                return
            if self._error is not None:
                continue
            try:
                t0 = time.perf_counter()
                stdin.write(np.ascontiguousarray(frame[::-1]))
                self.busy_s += time.perf_counter() - t0
                self.frames += 1
            except BaseException as e:  # noqa: BLE001 - reported by put()/close() in the caller's thread
                self._error = e

    def _failure(self, what: str) -> OutputError:
        """The one-line error for a failed encode, from ffmpeg's stderr (its last OS error) or ours."""
        lines = list(self._tail)
        lines = [re.sub(r"^\[[^\]]*\]\s*", "", line) for line in lines]  # "[out#0/mp4 @ 0x...] "
        for line in reversed(lines):
            reason = line.rsplit(": ", 1)[-1].strip()
            if reason in _ERRNO_OF:  # ffmpeg names the OS error last: "Error writing trailer: <strerror>"
                return OutputError(self.path, what, _ERRNO_OF[reason], f"{reason} (ffmpeg: {line})")
        if isinstance(self._error, OSError) and not isinstance(self._error, BrokenPipeError):
            return _os_error(self.path, what, self._error)
        rc = self._proc.returncode if self._proc is not None else None
        detail = lines[-1] if lines else (one_line(self._error) if self._error else "no message")
        return OutputError(self.path, what, None, f"ffmpeg failed (exit status {rc}): {detail}")

    def put(self, frame: np.ndarray) -> None:
        """Queue one frame (blocks while the queue is full)."""
        if frame.shape != self.shape or frame.dtype != np.uint8:
            raise ValueError(f"frame {frame.shape} {frame.dtype}: expected {self.shape} uint8")
        if self._error is not None or self._proc.poll() is not None:
            self._abort()
            raise self._failure("the video encoder stopped")
        self._q.put(frame)

    def _abort(self) -> None:
        """Stop now: kill ffmpeg, stop the writer thread and remove the temporary file (idempotent)."""
        self._closed = True
        proc = self._proc
        if proc is not None and proc.poll() is None:
            proc.kill()  # the writer thread's write then fails at once (EPIPE)
        while True:  # wake the writer thread whatever it is doing: a free slot for the sentinel
            try:
                self._q.put_nowait(None)
                break
            except queue.Full:
                try:
                    self._q.get_nowait()
                except queue.Empty:
                    pass
        self._thread.join(timeout=2.0)
        if proc is not None:
            try:
                proc.stdin.close()
            except (OSError, ValueError):
                pass  # the pipe is broken: ffmpeg is gone
            proc.wait()
            self._log.join(timeout=2.0)
            if not self._log.is_alive():
                proc.stderr.close()
        self._drop()

    def _drop(self) -> None:
        """Remove the temporary file; the target stays as it was (idempotent)."""
        if self._out is not None:
            out, self._out = self._out, None
            out.__exit__(_Discard, _Discard(), None)  # atomic_path removes it and re-raises: swallowed

    def close(self, *, discard: bool = False) -> Path | None:
        """Finish the file; returns its path (None when discarded). Raises :class:`OutputError`."""
        if self._closed:
            return self.path if self._committed and not discard else None
        if discard:
            self._abort()
            return None
        self._closed = True
        try:
            self._q.put(None)
            self._thread.join()
            if self._error is not None and self._proc.poll() is None:
                self._proc.kill()  # the writer failed while ffmpeg runs: nothing worth finishing
            try:
                self._proc.stdin.close()  # end of input: ffmpeg writes the trailer and exits
            except (OSError, ValueError) as e:
                self._error = self._error or e
            rc = self._proc.wait()
            self._log.join()
            self._proc.stderr.close()
            if self._error is not None or rc != 0:
                raise self._failure("cannot write the video")
            out, self._out = self._out, None
            try:
                out.__exit__(None, None, None)  # fsync, rename onto the target, fsync the directory
            except OSError as e:
                raise _os_error(self.path, "cannot write the video", e) from None
            self._committed = True
        except BaseException:  # a failure, or Ctrl-C while ffmpeg finishes: leave nothing behind
            self._abort()
            raise
        return self.path

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close(discard=exc_type is not None)

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            self._abort()
