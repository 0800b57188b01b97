"""Offscreen video of a logged engagement: MuJoCo's renderer through EGL, overlays drawn in the scene.

One video frame is drawn per frame time, from the logged states, never once per physics step. The
package draws a log it is given and never runs a simulation (``quadsim render`` runs one, then calls
:func:`render_log`). One concept per module:

- :mod:`~quadsim.render.timing` : frame times and the log interpolated at them (``FrameStates``).
- :mod:`~quadsim.render.camera` : free cameras from the states (chase, side, top, platform), projection.
- :mod:`~quadsim.render.overlays` : user geoms (road, trails, line of sight, intercept, beacons) and HUD.
- :mod:`~quadsim.render.gl` : the OpenGL context of ``MUJOCO_GL`` and the scene :class:`Renderer`.
- :mod:`~quadsim.render.video` : the writer thread feeding ffmpeg; MP4 and GIF; atomic output files.
- :mod:`~quadsim.render.compose` : :func:`render_video` (a Trajectory to a file) and :func:`render_log`.
- :mod:`~quadsim.render.annotate` : what a config says about a log (the road, the law on the HUD).
- :mod:`~quadsim.render.bench` : a synthetic engagement and the render benchmark.
- :mod:`~quadsim.render.errors` : the exceptions, each one line.

Units are SI (s, m, rad). Only MuJoCo's camera angles are in degrees.
"""

from __future__ import annotations

# isort: off
from quadsim import _gl  # noqa: F401 - first: sets MUJOCO_GL before mujoco is imported
# isort: on

from quadsim._gl import EGL_PACKAGES, install_hint
from quadsim.render.annotate import annotations_for, law_label, platform_track
from quadsim.render.bench import bench_render, synthetic_trajectory
from quadsim.render.camera import CAMERAS, CameraTrack, camera_track, project
from quadsim.render.compose import render_log, render_run, render_video
from quadsim.render.errors import OutputError, RenderUnavailable
from quadsim.render.gl import Renderer, egl_status
from quadsim.render.overlays import (
    QUAD_TRAIL_RGBA,
    TRAIL_POINTS,
    Annotations,
    Geoms,
    add_geoms,
    decimate,
    lines,
    road,
    simplify,
    spheres,
)
from quadsim.render.timing import MAX_FRAMES, SPEED_RANGE, FrameStates, frame_counts, frame_times, sample_states
from quadsim.render.video import DEFAULTS, FORMATS, FPS_RANGE, SIZE_RANGE, VideoWriter, check_output, video_format

__all__ = ["Annotations", "CAMERAS", "CameraTrack", "DEFAULTS", "EGL_PACKAGES", "FORMATS", "FPS_RANGE", "FrameStates",
           "MAX_FRAMES", "OutputError", "SIZE_RANGE", "SPEED_RANGE", "check_output", "frame_counts",
           "Geoms", "QUAD_TRAIL_RGBA", "TRAIL_POINTS", "add_geoms",
           "RenderUnavailable", "Renderer", "VideoWriter", "annotations_for", "bench_render",
           "camera_track", "decimate", "egl_status", "frame_times", "install_hint", "law_label", "lines",
           "platform_track", "project", "render_log", "render_run", "render_video", "road",
           "sample_states", "simplify", "spheres", "synthetic_trajectory", "video_format"]

from quadsim import _callable  # noqa: E402 - the package is callable: quadsim.render(run, "out.mp4")
from quadsim.render.compose import render_file  # noqa: E402

_callable.install(__name__, render_file)
