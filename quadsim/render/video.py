"""Encoding: frames through a bounded queue to a writer thread that feeds ffmpeg (imageio-ffmpeg).

Rendering and encoding overlap: the caller renders the next frame while the writer thread hands the
last one to ffmpeg, which encodes in its own process.
"""

from __future__ import annotations

import os
import queue
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from quadsim.render.errors import one_line

FORMATS = (".mp4", ".gif")


DEFAULTS = {".mp4": (640, 480, 30.0), ".gif": (480, 360, 15.0)}  # width, height, fps per format


def video_format(path: str | Path) -> str:
    """``.mp4`` or ``.gif`` from a path's suffix; ValueError otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{str(path)!r}: the output must end in .mp4 or .gif")
    return suffix


class VideoWriter:
    """Frames to ffmpeg (through imageio-ffmpeg) on a writer thread, through a bounded queue.

    MP4 is H.264, yuv420p, ``+faststart`` (plays in browsers; needs even width and height). GIF uses
    one palette for the whole clip (ffmpeg's palettegen + paletteuse), so it stays small and does not
    flicker. The file appears at ``path`` only when :meth:`close` succeeds.

    Frames are (H, W, 3) uint8 arrays, bottom row first (as :meth:`Renderer.draw` returns them). The
    writer flips them and must own them: pass a fresh array each time.
    """

    def __init__(self, path: str | Path, width: int, height: int, fps: float, *, queue_size: int = 8,
                 crf: int = 23, preset: str = "veryfast"):
        import imageio_ffmpeg

        self.path = Path(path)
        self.kind = video_format(self.path)
        if self.kind == ".mp4" and (width % 2 or height % 2):
            raise ValueError(f"{width}x{height}: H.264 in yuv420p needs an even width and height")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=self.kind, dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
        if self.kind == ".mp4":
            kw: dict[str, Any] = dict(codec="libx264", pix_fmt_out="yuv420p", macro_block_size=2,
                                      output_params=["-preset", preset, "-crf", str(crf),
                                                     "-movflags", "+faststart"])
        else:
            graph = ("split[a][b];[a]palettegen=max_colors=128:stats_mode=full[p];"
                     "[b][p]paletteuse=dither=none:diff_mode=rectangle")
            kw = dict(codec="gif", pix_fmt_out="pal8", macro_block_size=1,
                      output_params=["-filter_complex", graph, "-loop", "0"])
        self._gen = imageio_ffmpeg.write_frames(str(self._tmp), (int(width), int(height)), fps=float(fps),
                                                quality=None, ffmpeg_log_level="error", **kw)
        self._gen.send(None)
        self.shape = (int(height), int(width), 3)
        self.frames = 0
        self.busy_s = 0.0  # time the writer thread spent handing frames to ffmpeg
        self._q: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=queue_size)
        self._error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="quadsim-video-writer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            frame = self._q.get()
            if frame is None:
                return
            if self._error is not None:
                continue
            try:
                t0 = time.perf_counter()
                self._gen.send(np.ascontiguousarray(frame[::-1]))
                self.busy_s += time.perf_counter() - t0
                self.frames += 1
            except BaseException as e:  # noqa: BLE001 - reported by put()/close() in the caller's thread
                self._error = e

    def put(self, frame: np.ndarray) -> None:
        """Queue one frame (blocks while the queue is full)."""
        if frame.shape != self.shape or frame.dtype != np.uint8:
            raise ValueError(f"frame {frame.shape} {frame.dtype}: expected {self.shape} uint8")
        if self._error is not None:
            raise RuntimeError(f"video encoder failed: {one_line(self._error)}")
        self._q.put(frame)

    def close(self, *, discard: bool = False) -> Path | None:
        """Finish the file; returns its path (None when discarded or on error, which is raised)."""
        if self._closed:
            return None if discard else self.path
        self._closed = True
        self._q.put(None)
        self._thread.join()
        try:
            self._gen.close()
        except BaseException as e:  # noqa: BLE001
            self._error = self._error or e
        if discard or self._error is not None:
            self._tmp.unlink(missing_ok=True)
            if self._error is not None and not discard:
                raise RuntimeError(f"video encoder failed: {one_line(self._error)}")
            return None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)  # mkstemp made it private; give it the user's usual mode
        os.replace(self._tmp, self.path)
        return self.path

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close(discard=exc_type is not None)
