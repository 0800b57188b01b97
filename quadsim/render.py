"""Offscreen video of an engagement: MuJoCo's renderer through EGL, overlays drawn in the scene.

One video frame is drawn per frame time, from the logged states, never once per physics step:

    Trajectory ─► frame_times ─► sample_states ─► camera_track ─► Renderer.draw ─► writer thread ─► ffmpeg
    (T rows)      (F,) s         (F, ...) rows     CameraTrack     (H, W, 3) RGB    bounded queue    MP4|GIF

- The quadrotor's pose (position, quaternion, the rotor hinge angles rot1..4) and the platform's mocap
  pose come from the log. ``mj_kinematics`` places the bodies, and ``mj_camlight`` the lights.
- Overlays are MuJoCo user geoms that are appended to the ``MjvScene`` after ``mjv_updateScene``: the
  platform's path drawn as a road on the ground, the trails of both vehicles, the line of sight, LHG's
  predicted intercept point, beacons that keep far-away vehicles visible, and the capture marker. The
  HUD is ``mjr_overlay`` text that is drawn into the same framebuffer before it is read back.
- Cameras are free cameras computed from the states: ``chase`` and ``platform`` follow both vehicles
  every frame, while ``side`` and ``top`` are fixed for the whole video and frame the whole engagement.
- Rendering and encoding overlap. Frames go through a bounded queue to a writer thread, which feeds
  ffmpeg (imageio-ffmpeg), and ffmpeg encodes in its own process.
- Multisampling is off by default. With llvmpipe, 4 samples roughly double the cost of a frame
  (measured on this 2-core machine at 640x480: 16 ms without, 35 ms with).

``MUJOCO_GL`` is set to ``egl`` before ``mujoco`` is imported, unless the user set it (``quadsim._gl``).
The GL context is made through ``mujoco.egl`` directly, so this also works when something imported
``mujoco`` earlier. When no context can be made, :class:`RenderUnavailable` says in one line which
packages to install.

Units are SI (s, m, rad). Only MuJoCo's camera angles are in degrees.
"""

from __future__ import annotations

# isort: off
from quadsim import _gl  # first: sets MUJOCO_GL before mujoco is imported
# isort: on

import copy
import math
import os
import queue
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from quadsim.log import Trajectory

CAMERAS = ("chase", "side", "top", "platform")
FORMATS = (".mp4", ".gif")
EGL_PACKAGES = _gl.EGL_PACKAGES
install_hint = _gl.install_hint
DEFAULTS = {".mp4": (640, 480, 30.0), ".gif": (480, 360, 15.0)}  # width, height, fps per format

# Colours (RGBA). The quadrotor's identity colour is its hub's (models/quadrotor.xml), which no overlay
# uses, so the vehicle can be found in a frame by colour; its beacon shares it.
QUAD_RGBA = (0.85, 0.15, 0.1, 1.0)
PLATFORM_RGBA = (0.1, 0.6, 0.25, 1.0)  # the deck (models/platform.xml)
QUAD_TRAIL_RGBA = (1.0, 0.62, 0.0, 1.0)
PLATFORM_TRAIL_RGBA = (0.15, 0.4, 1.0, 1.0)
ROAD_RGBA = (0.36, 0.36, 0.4, 1.0)
LOS_RGBA = (1.0, 1.0, 1.0, 1.0)
INTERCEPT_RGBA = (0.0, 0.85, 1.0, 1.0)
CAPTURE_RGBA = (1.0, 0.84, 0.0, 0.4)

ROAD_WIDTH_M = 2.4  # m, wider than the platform's 1.6 m chassis
ROAD_Z_M = 0.01  # m, just above the floor plane
TRAIL_POINTS = 160  # points per trail (decimated by arc length)
BEACON_PX = 5.0  # px, a beacon's radius on screen; drawn when the vehicle would look smaller than that
QUAD_RADIUS_M = 0.36  # m, the vehicle's visible size: arm + rotor disc (models/quadrotor.xml)
PLATFORM_RADIUS_M = 1.7  # m, half the platform's length (models/platform.xml)
CAPTURE_PULSE_S = 1.0  # s of video during which the capture marker grows and fades


class RenderUnavailable(RuntimeError):
    """No OpenGL context could be made. ``str()`` is one line that names the packages to install."""

    def __init__(self, reason: str, hint: bool = True):
        self.reason = reason
        super().__init__(f"{reason}; on Debian/Ubuntu install Mesa's EGL: {install_hint()} "
                         f"(then check with: python -m quadsim.egl_check)" if hint else reason)


# --------------------------------------------------------------------------------------------------
# Frame times and states
# --------------------------------------------------------------------------------------------------


def frame_times(t0: float, t1: float, fps: float, speed: float = 1.0, hold_s: float = 1.0) -> np.ndarray:
    """Simulated time of each video frame.

    Parameters
    ----------
    t0, t1 : first and last logged time, s.
    fps : video frames per second of video time.
    speed : simulated seconds per second of video (0.25 = four times slower).
    hold_s : video seconds appended at the end, showing the state at ``t1`` (the capture moment).

    Returns
    -------
    (F,) array, s: ``t0 + k speed / fps`` for every such time up to ``t1``, then ``round(hold_s fps)``
    frames at ``t1``.
    """
    for name, v in (("fps", fps), ("speed", speed)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: must be a finite number > 0")
    if not (math.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"hold_s = {hold_s!r}: must be a finite number >= 0")
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 >= t0):
        raise ValueError(f"trajectory time span [{t0!r}, {t1!r}]: must be finite and increasing")
    step = speed / fps
    n = int(math.floor((t1 - t0) / step + 1e-9)) + 1
    times = t0 + step * np.arange(n)
    return np.concatenate([times, np.full(int(round(hold_s * fps)), float(t1))])


@dataclass(frozen=True, slots=True)
class FrameStates:
    """The engagement at each frame time: F rows of a Trajectory, interpolated (world frame, SI)."""

    t: np.ndarray  # (F,) s
    row: np.ndarray  # (F,) int, the last logged row at or before t
    pos: np.ndarray  # (F, 3) m, point C
    quat: np.ndarray  # (F, 4) [w, x, y, z]
    rotor_angle: np.ndarray  # (F, 4) rad, the nearest logged row (angles may be wrapped)
    vel: np.ndarray  # (F, 3) m/s
    pos_T: np.ndarray  # (F, 3) m, point T
    yaw_T: np.ndarray  # (F,) rad
    vel_T: np.ndarray  # (F, 3) m/s
    miss: np.ndarray  # (F,) m
    intercept: np.ndarray  # (F, 3) m, the last logged row at or before t; NaN unless LHG

    def __len__(self) -> int:
        return int(self.t.shape[0])


def sample_states(traj: Trajectory, times: np.ndarray) -> FrameStates:
    """Interpolate a trajectory at the frame times.

    Positions, velocities, the miss distance and the platform's (unwrapped) yaw are interpolated
    linearly. The quaternion is normalised-lerped, and rotor angles are taken from the nearest row.

    Parameters
    ----------
    traj : the logged run, (T, ...) rows with increasing ``t``.
    times : (F,) s, within ``[t[0], t[-1]]`` (clamped otherwise).
    """
    t = np.asarray(traj.t, dtype=float)
    n = t.shape[0]
    if n == 0:
        raise ValueError("trajectory has no rows")
    if n > 1 and not np.all(np.diff(t) > 0):
        k = int(np.argmin(np.diff(t) > 0))
        raise ValueError(f"trajectory time must increase: t[{k + 1}] = {t[k + 1]!r} after t[{k}] = {t[k]!r}")
    times = np.clip(np.asarray(times, dtype=float), t[0], t[-1])
    i0 = np.clip(np.searchsorted(t, times, side="right") - 1, 0, n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    span = t[i1] - t[i0]
    w = np.divide(times - t[i0], span, out=np.zeros_like(times), where=span > 0)
    w1 = w[:, None]

    def lerp(a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        wa = w if a.ndim == 1 else w1
        return a[i0] + wa * (a[i1] - a[i0])

    q0, q1 = np.asarray(traj.quat[i0], float), np.asarray(traj.quat[i1], float)
    q1 = np.where(np.sum(q0 * q1, axis=1, keepdims=True) < 0, -q1, q1)
    q = q0 + w1 * (q1 - q0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    nearest = np.where(w >= 0.5, i1, i0)
    return FrameStates(
        t=times, row=i0, pos=lerp(traj.pos), quat=q, rotor_angle=np.asarray(traj.rotor_angle, float)[nearest],
        vel=lerp(traj.vel), pos_T=lerp(traj.pos_T), yaw_T=lerp(np.unwrap(np.asarray(traj.yaw_T, float))),
        vel_T=lerp(traj.vel_T), miss=lerp(traj.miss), intercept=np.asarray(traj.intercept, float)[i0],
    )


# --------------------------------------------------------------------------------------------------
# Cameras
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CameraTrack:
    """A MuJoCo free camera per frame: eye = lookat - distance * forward(azimuth, elevation)."""

    lookat: np.ndarray  # (F, 3) m, world
    distance: np.ndarray  # (F,) m
    azimuth: np.ndarray  # (F,) deg, from +x towards +y
    elevation: np.ndarray  # (F,) deg, negative looks down

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, up), each (F, 3): MuJoCo's free-camera axes (image right, image up)."""
        az, el = np.radians(self.azimuth), np.radians(self.elevation)
        ca, sa, ce, se = np.cos(az), np.sin(az), np.cos(el), np.sin(el)
        fwd = np.stack([ce * ca, ce * sa, se], axis=-1)
        up = np.stack([-se * ca, -se * sa, ce], axis=-1)
        return fwd, np.cross(fwd, up), up

    def eye(self) -> np.ndarray:
        """(F, 3) m, the camera's position."""
        return self.lookat - self.distance[:, None] * self.basis()[0]


def project(points: np.ndarray, cams: CameraTrack, width: int, height: int, fovy_deg: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel coordinates of world points seen by a camera track (pinhole model, MuJoCo's frustum).

    Parameters
    ----------
    points : (F, 3) or (F, K, 3) m, world; row f is seen by camera f.
    width, height : image size, px. fovy_deg : vertical field of view, deg.

    Returns
    -------
    (u, v, depth): u in px from the left edge, v in px from the top edge, depth in m along the view
    axis (negative behind the camera), each (F,) or (F, K).
    """
    fwd, right, up = cams.basis()
    p = np.asarray(points, dtype=float)
    rel = p - (cams.eye() if p.ndim == 2 else cams.eye()[:, None, :])
    if p.ndim == 3:
        fwd, right, up = fwd[:, None, :], right[:, None, :], up[:, None, :]
    depth = np.sum(rel * fwd, axis=-1)
    f = (height / 2.0) / math.tan(math.radians(fovy_deg) / 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = width / 2.0 + f * np.sum(rel * right, axis=-1) / depth
        v = height / 2.0 - f * np.sum(rel * up, axis=-1) / depth
    return u, v, depth


def _smooth(x: np.ndarray, alpha: float) -> np.ndarray:
    """Zero-lag exponential smoothing along axis 0 (one pass forward, one backward)."""
    y = np.array(x, dtype=float, copy=True)
    for rng in (range(1, len(y)), range(len(y) - 2, -1, -1)):
        step = -1 if rng.step < 0 else 1
        for k in rng:
            y[k] = y[k - step] + alpha * (y[k] - y[k - step])
    return y


def _hold_where(valid: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Replace rows where ``valid`` is False by the nearest earlier valid row (or the first valid one)."""
    if not valid.any():
        return np.zeros_like(x)
    idx = np.where(valid, np.arange(len(x)), 0)
    np.maximum.accumulate(idx, out=idx)
    first = int(np.argmax(valid))
    idx[: first] = first
    return x[idx]


def _to_free(eye: np.ndarray, look: np.ndarray) -> CameraTrack:
    d = look - eye
    dist = np.maximum(np.linalg.norm(d, axis=1), 1e-6)
    az = np.degrees(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))
    el = np.degrees(np.arcsin(np.clip(d[:, 2] / dist, -1.0, 1.0)))
    return CameraTrack(lookat=look, distance=dist, azimuth=az, elevation=el)


def camera_track(kind: str, states: FrameStates, *, width: int, height: int, fovy_deg: float,
                 frame_dt_s: float, extra_points: np.ndarray | None = None) -> CameraTrack:
    """The camera for every frame.

    Parameters
    ----------
    kind : ``chase`` looks across the line of sight from behind the quadrotor, with lookat midway
        between the vehicles and a distance that fits both. ``platform`` looks over the platform
        towards the quadrotor. ``side`` (from -y) and ``top`` (straight down, +x right, +y up) are
        fixed and frame every logged position and ``extra_points`` (for example, the road).
    states : the frames. width, height : px. fovy_deg : vertical field of view, deg.
    frame_dt_s : simulated seconds between frames (sets the smoothing of the moving cameras).
    extra_points : (K, 3) m, more points for the fixed cameras to frame.
    """
    if kind not in CAMERAS:
        raise ValueError(f"camera = {kind!r}: must be one of {' | '.join(CAMERAS)}")
    F = len(states)
    tan_v = math.tan(math.radians(fovy_deg) / 2.0)
    tan_fit = 0.72 * min(tan_v, tan_v * width / height)  # keep both vehicles inside 72 % of the frame
    alpha = 1.0 - math.exp(-frame_dt_s / 0.35)  # 0.35 s of simulated time
    C, T = states.pos, states.pos_T
    if kind in ("side", "top"):
        pts = [C, T] + ([np.asarray(extra_points, float)] if extra_points is not None and len(extra_points)
                        else [])
        allp = np.concatenate(pts, axis=0)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        centre = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo) + 1.0
        tan_h = tan_v * width / height
        if kind == "top":
            dist = max(half[0] / tan_h, half[1] / tan_v) / 0.92 + half[2]
            el = -90.0
        else:
            dist = max(half[0] / tan_h, half[2] / tan_v) / 0.85 + half[1]
            el = -12.0
        dist = max(dist, 3.0)
        return CameraTrack(lookat=np.tile(centre, (F, 1)), distance=np.full(F, dist),
                           azimuth=np.full(F, 90.0), elevation=np.full(F, el))
    los = T - C
    s = np.linalg.norm(los, axis=1)
    horiz = np.linalg.norm(los[:, :2], axis=1)
    if kind == "chase":
        # Hold the view direction while the vehicles are too close for the LOS to define one.
        az_los = np.unwrap(_hold_where(horiz > 2.0, np.arctan2(los[:, 1], los[:, 0])))
        az = np.degrees(_smooth(az_los, alpha)) + 35.0
        el = np.full(F, -22.0)
        cams = CameraTrack(lookat=C + 0.5 * los, distance=np.ones(F), azimuth=az, elevation=el)
        fwd = cams.basis()[0]
        unit = np.divide(los, s[:, None], out=np.zeros_like(los), where=s[:, None] > 1e-9)
        cosb = np.clip(np.abs(np.sum(unit * fwd, axis=1)), 0.0, 1.0)
        sinb = np.sqrt(1.0 - cosb**2)
        need = 0.5 * s * (sinb / tan_fit + cosb)
        dist = np.maximum(np.exp(_smooth(np.log(np.maximum(need, 1e-3)), alpha)), need)
        dist = np.maximum(dist, 9.0)
        look = _smooth(C + 0.5 * los, alpha)
        return CameraTrack(lookat=look, distance=dist, azimuth=az, elevation=el)
    # platform: behind the platform on the line from the quadrotor, looking back at it.
    away = np.divide(los[:, :2], horiz[:, None], out=np.zeros((F, 2)), where=horiz[:, None] > 1e-9)
    away = _hold_where(horiz > 1.0, away)
    away[np.linalg.norm(away, axis=1) < 0.5] = (1.0, 0.0)
    eye = T + np.column_stack([10.0 * away, np.full(F, 2.5)])
    look = T + 0.4 * (C - T)
    return _to_free(_smooth(eye, alpha), _smooth(look, alpha))


# --------------------------------------------------------------------------------------------------
# Overlay geometry (user geoms), built as arrays and appended to the scene each frame
# --------------------------------------------------------------------------------------------------

_LINE = int(mujoco.mjtGeom.mjGEOM_LINE)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)


@dataclass(slots=True)
class Geoms:
    """A batch of user geoms: K rows of what ``mjv_initGeom`` takes."""

    type: np.ndarray  # (K,) int, mjtGeom
    size: np.ndarray  # (K, 3)
    pos: np.ndarray  # (K, 3) m
    mat: np.ndarray  # (K, 9) row-major rotation, columns are the geom's axes in the world
    rgba: np.ndarray  # (K, 4) float32
    emission: np.ndarray  # (K,)

    def __len__(self) -> int:
        return int(self.type.shape[0])

    @staticmethod
    def empty() -> Geoms:
        return Geoms(np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 9)),
                     np.zeros((0, 4), np.float32), np.zeros(0))

    @staticmethod
    def concat(parts: Sequence[Geoms]) -> Geoms:
        parts = [p for p in parts if len(p)]
        if not parts:
            return Geoms.empty()
        return Geoms(*(np.concatenate([getattr(p, f) for p in parts]) for f in _GEOM_FIELDS))


_GEOM_FIELDS = ("type", "size", "pos", "mat", "rgba", "emission")


def _frames_along(d: np.ndarray) -> np.ndarray:
    """(K, 9) rotations whose z axis is along d (K, 3) and whose x axis is horizontal when possible."""
    n = np.linalg.norm(d, axis=1, keepdims=True)
    z = np.divide(d, n, out=np.tile([0.0, 0.0, 1.0], (len(d), 1)), where=n > 1e-12)
    helper = np.where(np.abs(z[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2).reshape(-1, 9)


def lines(a: np.ndarray, b: np.ndarray, rgba: Sequence[float], width_px: float) -> Geoms:
    """Line segments from a (K, 3) to b (K, 3), ``width_px`` pixels wide (mjGEOM_LINE)."""
    a, b = np.asarray(a, float).reshape(-1, 3), np.asarray(b, float).reshape(-1, 3)
    k = len(a)
    d = b - a
    size = np.column_stack([np.full(k, width_px), np.full(k, width_px), np.linalg.norm(d, axis=1)])
    return Geoms(np.full(k, _LINE), size, a, _frames_along(d), np.tile(np.asarray(rgba, np.float32), (k, 1)),
                 np.zeros(k))


def spheres(p: np.ndarray, r: np.ndarray | float, rgba: Sequence[float], emission: float = 0.0) -> Geoms:
    """Spheres at p (K, 3) m of radius r (K,) m."""
    p = np.asarray(p, float).reshape(-1, 3)
    k = len(p)
    r = np.broadcast_to(np.asarray(r, float), (k,))
    return Geoms(np.full(k, _SPHERE), np.repeat(r[:, None], 3, axis=1), p, np.tile(np.eye(3).ravel(), (k, 1)),
                 np.tile(np.asarray(rgba, np.float32), (k, 1)), np.full(k, emission))


def road(path: np.ndarray, width_m: float = ROAD_WIDTH_M, z_m: float = ROAD_Z_M,
         rgba: Sequence[float] = ROAD_RGBA) -> Geoms:
    """The platform's path as flat boxes on the ground, one per segment of ``path`` (K, 3) m."""
    p = np.asarray(path, float)
    if len(p) < 2:
        return Geoms.empty()
    a, b = p[:-1].copy(), p[1:].copy()
    a[:, 2] = b[:, 2] = z_m
    d = b - a
    length = np.linalg.norm(d, axis=1)
    keep = length > 1e-6
    a, b, d, length = a[keep], b[keep], d[keep], length[keep]
    k = len(a)
    heading = np.arctan2(d[:, 1], d[:, 0])
    c, s = np.cos(heading), np.sin(heading)
    mat = np.zeros((k, 9))
    mat[:, 0], mat[:, 1], mat[:, 3], mat[:, 4], mat[:, 8] = c, -s, s, c, 1.0
    # Half-width of the road added to each half-length closes the gaps at the bends.
    size = np.column_stack([0.5 * length + 0.25 * width_m, np.full(k, 0.5 * width_m), np.full(k, 0.004)])
    colour = np.tile(np.asarray(rgba, np.float32), (k, 1))
    return Geoms(np.full(k, _BOX), size, 0.5 * (a + b), mat, colour, np.zeros(k))


def decimate(path: np.ndarray, n_max: int = TRAIL_POINTS) -> np.ndarray:
    """Row indices of at most about n_max points spread evenly along the arc length of path (T, 3)."""
    p = np.asarray(path, float)
    if len(p) <= 2:
        return np.arange(len(p))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if arc[-1] <= 0:
        return np.array([0, len(p) - 1])
    marks = np.linspace(0.0, arc[-1], n_max)
    idx = np.unique(np.concatenate([[0], np.searchsorted(arc, marks), [len(p) - 1]]))
    return idx[idx < len(p)]


def simplify(path: np.ndarray, tol_m: float = 0.03, n_max: int = TRAIL_POINTS) -> np.ndarray:
    """Row indices of a polyline that stays within ``tol_m`` of path (T, 3) (Ramer-Douglas-Peucker).

    Straight stretches collapse to one segment, so a frame draws few geoms: llvmpipe pays per geom.
    The tolerance doubles until at most ``n_max`` points remain.
    """
    p = np.asarray(path, float)
    n = len(p)
    if n <= 2:
        return np.arange(n)
    if n > 20 * n_max:  # RDP is O(n log n) but with a Python stack: thin very long logs first
        p_idx = decimate(p, 20 * n_max)
    else:
        p_idx = np.arange(n)
    q = p[p_idx]
    tol = tol_m
    while True:
        keep = np.zeros(len(q), bool)
        keep[0] = keep[-1] = True
        stack = [(0, len(q) - 1)]
        while stack:
            a, b = stack.pop()
            if b <= a + 1:
                continue
            seg = q[b] - q[a]
            rel = q[a + 1: b] - q[a]
            L2 = float(seg @ seg)
            if L2 > 0:
                along = np.clip(rel @ seg / L2, 0.0, 1.0)
                d = np.linalg.norm(rel - along[:, None] * seg, axis=1)
            else:
                d = np.linalg.norm(rel, axis=1)
            j = int(np.argmax(d))
            if d[j] > tol:
                keep[a + 1 + j] = True
                stack += [(a, a + 1 + j), (a + 1 + j, b)]
        if keep.sum() <= n_max:
            return p_idx[keep]
        tol *= 2.0


def add_geoms(scn: mujoco.MjvScene, geoms: Geoms) -> int:
    """Append user geoms to a scene (as many as it has room for); returns how many were added."""
    k = min(len(geoms), scn.maxgeom - scn.ngeom)
    n0, sg, init = scn.ngeom, scn.geoms, mujoco.mjv_initGeom
    ty, sz, ps, mt, cl, em = geoms.type, geoms.size, geoms.pos, geoms.mat, geoms.rgba, geoms.emission
    for j in range(k):
        g = sg[n0 + j]
        init(g, int(ty[j]), sz[j], ps[j], mt[j], cl[j])
        if em[j]:
            g.emission = float(em[j])
    scn.ngeom = n0 + k
    return k


class _Trail:
    """A vehicle's past path: static segments between decimated rows, plus the last partial one."""

    def __init__(self, path: np.ndarray, rgba: Sequence[float], width_px: float):
        self.rows = simplify(path)
        self.points = np.asarray(path, float)[self.rows]
        self.segs = lines(self.points[:-1], self.points[1:], rgba, width_px)
        self.rgba, self.width = rgba, width_px

    def upto(self, row: int, current: np.ndarray) -> Geoms:
        n = int(np.searchsorted(self.rows, row, side="right"))  # points at rows <= row
        if n == 0:
            return Geoms.empty()
        done = Geoms(*(getattr(self.segs, f)[: n - 1] for f in _GEOM_FIELDS))
        tail = lines(self.points[n - 1], current, self.rgba, self.width)
        return Geoms.concat([done, tail])


# --------------------------------------------------------------------------------------------------
# The renderer (owns the GL context)
# --------------------------------------------------------------------------------------------------


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text[:200]}" if text else type(e).__name__


def _gl_context(width: int, height: int) -> Any:
    """Make and bind an offscreen OpenGL context of the backend ``MUJOCO_GL`` names (EGL by default)."""
    be = _gl.backend()
    try:
        if be == "egl":
            from mujoco.egl import GLContext
        elif be == "osmesa":
            from mujoco.osmesa import GLContext
        elif be in ("glfw", "glx", "enable", "enabled", "on", "true", "1"):
            from mujoco.glfw import GLContext
        else:
            raise RenderUnavailable(f"MUJOCO_GL={be!r}: quadsim renders with egl (default), osmesa or glfw",
                                    hint=False)
        ctx = GLContext(width, height)
        ctx.make_current()
    except RenderUnavailable:
        raise
    except Exception as e:  # noqa: BLE001 - any failure here means "no context": say what to install
        raise RenderUnavailable(f"cannot create an OpenGL context with MUJOCO_GL={be} ({_one_line(e)})") from None
    return ctx


class Renderer:
    """Offscreen renderer of the quadsim scene: set the state, add overlays, read RGB back.

    Parameters
    ----------
    model : the compiled scene (``quadsim.model.build_model``); a copy gets the render-time visual
        settings (framebuffer size, no multisampling unless ``msaa``, no shadows, near/far planes).
    index : its ``ModelIndex``.
    width, height : image size, px.
    msaa : multisamples per pixel (0 = none, the fast default on llvmpipe).
    """

    def __init__(self, model: mujoco.MjModel, index: Any, width: int, height: int, *, msaa: int = 0,
                 max_user_geoms: int = 2000):
        if width < 16 or height < 16:
            raise ValueError(f"image size {width}x{height}: must be at least 16x16")
        self.width, self.height = int(width), int(height)
        m = copy.deepcopy(model)
        m.vis.global_.offwidth = max(self.width, 16)
        m.vis.global_.offheight = max(self.height, 16)
        m.vis.quality.offsamples = int(msaa)
        m.vis.quality.shadowsize = 0
        extent = float(m.stat.extent) or 1.0
        # The scene's extent is ~70 m (the floor), so the default near plane would be 0.7 m: too far
        # for the chase camera's close-ups, and a 140 km far plane wastes depth precision.
        m.vis.map.znear = 0.05 / extent
        m.vis.map.zfar = 3000.0 / extent
        # MuJoCo lights planes per vertex on a grid of size[2]-metre squares; the scene's floor has 0.1 m
        # (4000 x 4000 squares), which costs llvmpipe 15-30 ms a frame. With directional lights only the
        # image does not change (mean |difference| 0.1/255 measured), so draw it on 50 m squares.
        planes = m.geom_type == int(mujoco.mjtGeom.mjGEOM_PLANE)
        m.geom_size[planes, 2] = np.maximum(m.geom_size[planes, 2], 50.0)
        self.model, self.index = m, index
        self.data = mujoco.MjData(m)
        self.fovy = float(m.vis.global_.fovy)
        self._ctx = None
        self._con = None
        self._ctx = _gl_context(self.width, self.height)
        try:
            scale = (mujoco.mjtFontScale.mjFONTSCALE_100 if self.height <= 540 else
                     mujoco.mjtFontScale.mjFONTSCALE_150 if self.height <= 900 else
                     mujoco.mjtFontScale.mjFONTSCALE_200)
            self._con = mujoco.MjrContext(m, int(scale))
            mujoco.mjr_setBuffer(int(mujoco.mjtFramebuffer.mjFB_OFFSCREEN), self._con)
        except Exception as e:  # noqa: BLE001
            self.close()
            raise RenderUnavailable(f"an OpenGL context was made, but MuJoCo cannot render with it "
                                    f"({_one_line(e)})") from None
        self.scene = mujoco.MjvScene(m, maxgeom=m.ngeom + max_user_geoms)
        self.scene.flags[int(mujoco.mjtRndFlag.mjRND_SHADOW)] = 0
        self.scene.flags[int(mujoco.mjtRndFlag.mjRND_REFLECTION)] = 0
        self.option = mujoco.MjvOption()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._qr = int(index.qpos_root)
        self._rot = np.asarray(index.qpos_rotor, dtype=int)
        self._mocap = int(index.mocap_platform)

    def gl_renderer(self) -> str:
        """The OpenGL renderer's name, e.g. ``llvmpipe (LLVM 15.0.6, 256 bits)``; '' if unknown."""
        try:
            from OpenGL import GL

            self._ctx.make_current()
            return GL.glGetString(GL.GL_RENDERER).decode()
        except Exception:  # noqa: BLE001 - informational only
            return ""

    def set_state(self, pos: np.ndarray, quat: np.ndarray, rotor_angle: np.ndarray, pos_T: np.ndarray,
                  yaw_T: float) -> None:
        """Pose both bodies: quadrotor (position m, quaternion wxyz, rotor angles rad) and platform."""
        d = self.data
        d.qpos[self._qr: self._qr + 3] = pos
        d.qpos[self._qr + 3: self._qr + 7] = quat
        d.qpos[self._rot] = rotor_angle
        d.mocap_pos[self._mocap] = pos_T
        d.mocap_quat[self._mocap] = (math.cos(0.5 * yaw_T), 0.0, 0.0, math.sin(0.5 * yaw_T))
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)

    def draw(self, lookat: np.ndarray, distance: float, azimuth: float, elevation: float,
             geoms: Geoms | None = None, hud: tuple[str, str] | None = None, banner: str = "",
             corner: str = "", out: np.ndarray | None = None) -> np.ndarray:
        """Render the current state from a free camera, with user geoms and HUD text.

        Returns
        -------
        (H, W, 3) uint8, **bottom row first** (OpenGL's order; flip with ``[::-1]``).
        """
        cam = self.camera
        cam.lookat[:] = lookat
        cam.distance, cam.azimuth, cam.elevation = float(distance), float(azimuth), float(elevation)
        scn = self.scene
        mujoco.mjv_updateScene(self.model, self.data, self.option, None, cam,
                               int(mujoco.mjtCatBit.mjCAT_ALL), scn)
        if geoms is not None:
            add_geoms(scn, geoms)
        self._ctx.make_current()
        mujoco.mjr_render(self.rect, scn, self._con)
        if hud is not None:
            mujoco.mjr_overlay(int(mujoco.mjtFont.mjFONT_NORMAL), int(mujoco.mjtGridPos.mjGRID_TOPLEFT),
                               self.rect, hud[0], hud[1], self._con)
        if banner:
            font = mujoco.mjtFont.mjFONT_BIG if self.width >= 800 else mujoco.mjtFont.mjFONT_NORMAL
            mujoco.mjr_overlay(int(font), int(mujoco.mjtGridPos.mjGRID_TOP), self.rect, banner, "", self._con)
        if corner:
            mujoco.mjr_overlay(int(mujoco.mjtFont.mjFONT_NORMAL), int(mujoco.mjtGridPos.mjGRID_BOTTOMRIGHT),
                               self.rect, corner, "", self._con)
        buf = out if out is not None else np.empty((self.height, self.width, 3), np.uint8)
        mujoco.mjr_readPixels(buf, None, self.rect, self._con)
        return buf

    def close(self) -> None:
        """Free the MuJoCo render context and the GL context (idempotent)."""
        if self._con is not None and self._ctx is not None:
            try:
                self._ctx.make_current()
                self._con.free()
            except Exception:  # noqa: BLE001 - freeing at exit must not raise
                pass
        self._con = None
        if self._ctx is not None:
            try:
                self._ctx.free()
            except Exception:  # noqa: BLE001
                pass
        self._ctx = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()


def egl_status() -> tuple[bool, str]:
    """Whether an offscreen frame can be rendered here: (True, renderer name) or (False, one-line reason)."""
    try:
        from quadsim.model import build_model

        model, index = build_model()
        with Renderer(model, index, 64, 48) as r:
            r.set_state(np.array([0.0, 0.0, 2.0]), np.array([1.0, 0, 0, 0]), np.zeros(4),
                        np.array([5.0, 0.0, 2.0]), 0.0)
            img = r.draw(np.array([2.5, 0.0, 2.0]), 8.0, 90.0, -20.0)
            name = r.gl_renderer()
        if img.max() == 0:
            return False, "the GL context renders only black frames"
        return True, name or "ok"
    except RenderUnavailable as e:
        return False, e.reason


# --------------------------------------------------------------------------------------------------
# Encoding: a writer thread feeding ffmpeg
# --------------------------------------------------------------------------------------------------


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
            raise RuntimeError(f"video encoder failed: {_one_line(self._error)}")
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
                raise RuntimeError(f"video encoder failed: {_one_line(self._error)}")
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


# --------------------------------------------------------------------------------------------------
# A whole video
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Annotations:
    """What the overlays say about a run."""

    law: str = ""  # shown in the HUD, e.g. "LHG"
    platform_speed_kmh: float | None = None
    status: str = ""  # the run's exit status ("captured", "timeout", ...); "" = unknown
    capture_m: float = 0.1  # m, miss distance that counts as capture when status is unknown
    track: np.ndarray | None = None  # (K, 3) m, the platform's whole path (the road); None: its log
    title: str = ""  # bottom-right corner text


def _towards(a: np.ndarray, b: np.ndarray, d: float) -> np.ndarray:
    """The point d metres from a towards b."""
    u = b - a
    n = float(np.linalg.norm(u))
    return a + (d / n) * u if n > 0 else a


def _hud(states: FrameStates, k: int, ann: Annotations) -> tuple[str, str]:
    labels = ["time", "law", "speed", "platform", "miss"]
    values = [f"{states.t[k]:6.2f} s", ann.law or "-", f"{np.linalg.norm(states.vel[k]):5.1f} m/s",
              (f"{ann.platform_speed_kmh:g} km/h" if ann.platform_speed_kmh is not None else
               f"{np.linalg.norm(states.vel_T[k]) * 3.6:4.1f} km/h"),
              f"{states.miss[k]:7.2f} m"]
    return "\n".join(labels), "\n".join(values)


def _captured(traj: Trajectory, ann: Annotations) -> bool:
    if ann.status:
        return ann.status.lower() == "captured"
    return bool(len(traj) and traj.miss[-1] <= ann.capture_m * (1 + 1e-9))


def render_video(traj: Trajectory, out: str | Path, *, model: mujoco.MjModel | None = None,
                 index: Any = None, camera: str = "chase", width: int | None = None,
                 height: int | None = None, fps: float | None = None, speed: float = 1.0,
                 hold_s: float = 1.0, msaa: int = 0, annotations: Annotations | None = None,
                 progress: bool | None = None, on_frame: Callable[[int, np.ndarray], None] | None = None
                 ) -> dict[str, Any]:
    """Render a logged engagement to an MP4 or GIF, in simulated time.

    Parameters
    ----------
    traj : the run's log (one row per control step); only rows at the frame times are drawn.
    out : ``*.mp4`` (H.264, yuv420p) or ``*.gif``.
    model, index : the compiled scene and its index (default: ``build_model()``, the paper's vehicle).
    camera : chase | side | top | platform (:func:`camera_track`).
    width, height, fps : px, px, frames per second; defaults per format (:data:`DEFAULTS`).
    speed : simulated seconds per video second. hold_s : video seconds held on the final state.
    msaa : multisamples (0 = off, fastest on llvmpipe).
    annotations : what the HUD and the capture marker say; see :class:`Annotations`.
    progress : a tqdm bar on stderr; None = only when stderr is a terminal (and after 1 s).
    on_frame : called with (frame index, top-row-first RGB frame) after each frame (tests, previews).

    Returns
    -------
    dict with path, frames, width, height, fps, video_s, wall_s and fps_wall (frames per wall second).
    """
    kind = video_format(out)
    dw, dh, dfps = DEFAULTS[kind]
    width, height, fps = int(width or dw), int(height or dh), float(fps or dfps)
    if kind == ".mp4" and (width % 2 or height % 2):
        raise ValueError(f"{width}x{height}: H.264 in yuv420p needs an even width and height")
    ann = annotations or Annotations()
    if model is None or index is None:
        from quadsim.model import build_model

        model, index = build_model()
    if len(traj) == 0:
        raise ValueError("trajectory has no rows")
    t_wall = time.perf_counter()
    times = frame_times(float(traj.t[0]), float(traj.t[-1]), fps, speed, hold_s)
    states = sample_states(traj, times)
    n_regular = len(times) - int(round(hold_s * fps))
    captured = _captured(traj, ann)
    track = ann.track if ann.track is not None and len(ann.track) > 1 else np.asarray(traj.pos_T)
    with Renderer(model, index, width, height, msaa=msaa) as r:
        cams = camera_track(camera, states, width=width, height=height, fovy_deg=r.fovy,
                            frame_dt_s=speed / fps, extra_points=track[decimate(track, 400)])
        eyes = cams.eye()
        px_scale = height / 480.0
        road_geoms = road(track[simplify(track, 0.03, 120)])
        qtrail = _Trail(traj.pos, QUAD_TRAIL_RGBA, 2.0 * px_scale)
        ptrail = _Trail(traj.pos_T + np.array([0.0, 0.0, 0.05]), PLATFORM_TRAIL_RGBA, 2.0 * px_scale)
        m_per_px = 2.0 * math.tan(math.radians(r.fovy) / 2.0) / height  # per metre of distance
        final = (f"{(ann.status or ('captured' if captured else 'ended')).upper()}  "
                 f"{traj.t[-1]:.2f} s  miss {traj.miss[-1]:.3f} m")
        from tqdm import tqdm

        show = sys.stderr.isatty() if progress is None else progress
        bar = tqdm(total=len(times), unit="frame", file=sys.stderr, disable=not show, delay=1.0,
                   leave=False, desc=Path(out).name)
        try:
            with VideoWriter(out, width, height, fps) as writer:
                for k in range(len(times)):
                    C, T = states.pos[k], states.pos_T[k]
                    r.set_state(C, states.quat[k], states.rotor_angle[k], T, float(states.yaw_T[k]))
                    row = int(states.row[k])
                    parts = [road_geoms, qtrail.upto(row, C), ptrail.upto(row, T + (0, 0, 0.05))]
                    # Lines leave the quadrotor from its rotor tips, so they never paint over the vehicle.
                    if states.miss[k] > QUAD_RADIUS_M:
                        parts.append(lines(_towards(C, T, QUAD_RADIUS_M), T, LOS_RGBA, 1.0 * px_scale))
                    I = states.intercept[k]
                    if np.all(np.isfinite(I)):
                        rI = max(0.25, BEACON_PX * 0.8 * m_per_px * float(np.linalg.norm(I - eyes[k])))
                        parts.append(spheres(I, rI, INTERCEPT_RGBA, 0.6))
                        if np.linalg.norm(I - C) > QUAD_RADIUS_M:
                            parts.append(lines(_towards(C, I, QUAD_RADIUS_M), I, INTERCEPT_RGBA, px_scale))
                    # Beacons sit on the bodies as MuJoCo placed them (not on the log's numbers), and
                    # appear once a vehicle would be less than 2 beacon radii across on screen.
                    for body, size, rgba in ((index.body_quad, QUAD_RADIUS_M, QUAD_RGBA),
                                             (index.body_platform, PLATFORM_RADIUS_M, PLATFORM_RGBA)):
                        p = r.data.xpos[body]
                        rb = BEACON_PX * m_per_px * float(np.linalg.norm(p - eyes[k]))
                        if 2.0 * rb > size:
                            parts.append(spheres(p, rb, rgba, 0.7))
                    banner = ""
                    if k >= n_regular or k == len(times) - 1:
                        banner = final
                        if captured:
                            phase = min(1.0, (k - n_regular + 1) / max(1.0, CAPTURE_PULSE_S * fps))
                            rgba = (*CAPTURE_RGBA[:3], CAPTURE_RGBA[3] * (1.0 - 0.7 * phase))
                            parts.append(spheres(T, 0.4 + 1.4 * phase, rgba, 0.5))
                    frame = r.draw(cams.lookat[k], cams.distance[k], cams.azimuth[k], cams.elevation[k],
                                   Geoms.concat(parts), _hud(states, k, ann), banner, ann.title)
                    writer.put(frame)
                    if on_frame is not None:
                        on_frame(k, frame[::-1])
                    bar.update()
        finally:
            bar.close()
    wall = time.perf_counter() - t_wall
    return {"path": str(out), "frames": len(times), "width": width, "height": height, "fps": fps,
            "video_s": len(times) / fps, "wall_s": wall, "fps_wall": len(times) / wall if wall > 0 else 0.0}


# --------------------------------------------------------------------------------------------------
# From a config: run (or replay) and render
# --------------------------------------------------------------------------------------------------


def _lap_s(pp: Any) -> float:
    v = float(pp.speed_mps)
    if v <= 0:
        return 0.0
    if pp.path == "circle":
        return 2 * math.pi * pp.track_rho_m / v
    if pp.path == "racetrack":
        return (2 * pp.track_h_m + 2 * math.pi * pp.track_rho_m) / v  # an upper bound on one lap
    return 0.0


def platform_track(pp: Any, traj: Trajectory) -> tuple[np.ndarray, str]:
    """The platform's whole path (K, 3) m for the road, and a note ('' when it is the config's path).

    The path comes from ``quadsim.scenario.platform_state`` over one lap (racetrack, circle) or the
    run (line). It falls back to the logged platform positions when the scenario module is missing or
    its path does not pass within 1 m of the logged one (a replayed CSV from another config).
    """
    logged = np.asarray(traj.pos_T, float)
    try:
        from quadsim.scenario import platform_state
    except ImportError:
        return logged, ""
    t_end = float(traj.t[-1]) if len(traj) else 0.0
    lap = _lap_s(pp)
    span = lap if lap > 0 else 1.2 * t_end + 5.0
    if float(pp.speed_mps) <= 0:
        return logged, ""
    t = np.linspace(0.0, span, 3000)
    try:
        path = np.asarray(platform_state(t, pp)[0], float)
    except Exception as e:  # noqa: BLE001 - drawing the road must not stop a render
        return logged, f"road drawn from the log: platform_state failed ({_one_line(e)})"
    if lap > 0:  # cut at the first return to the start, after having left it
        d0 = np.linalg.norm(path - path[0], axis=1)
        left = np.nonzero(d0 > 2.0 * pp.track_rho_m)[0]
        if len(left):
            back = np.nonzero((np.arange(len(path)) > left[0]) & (d0 < 0.01 * span * pp.speed_mps + 0.5))[0]
            if len(back):
                path = np.vstack([path[: back[0] + 1], path[:1]])
    sample = logged[decimate(logged, 200)]
    dense = path[decimate(path, 2000)] if len(path) > 2000 else path
    gap = float(np.min(np.linalg.norm(sample[:, None, :] - dense[None, :, :], axis=2), axis=1).max())
    if gap > 1.0:
        return logged, (f"road drawn from the log: the config's platform path is {gap:.1f} m from the logged "
                        f"one (pass the --preset/--set the CSV was made with)")
    return path, ""


def law_label(cfg: Any, traj: Trajectory, replay: bool) -> str:
    """The law for the HUD: the config's, unless a replayed log contradicts it."""
    law = str(cfg.guidance.law).upper()
    if replay:
        has_intercept = bool(np.isfinite(traj.intercept).all(axis=1).any())
        if has_intercept and law != "LHG":
            return "LHG"
        if not has_intercept and law == "LHG":
            return "?"
    return law


def render_run(cfg: Any, out: str | Path, *, traj: Trajectory | None = None, status: str = "",
               camera: str = "chase", width: int | None = None, height: int | None = None,
               fps: float | None = None, speed: float = 1.0, hold_s: float = 1.0, msaa: int = 0,
               title: str | None = None, progress: bool | None = None) -> dict[str, Any]:
    """Run the engagement of ``cfg`` (or replay ``traj``) and render it (:func:`render_video`).

    Returns :func:`render_video`'s dict, plus ``notes`` (list of one-line remarks for stderr).
    """
    from quadsim.model import build_model

    replay = traj is not None
    if traj is None:
        from quadsim import sim

        result = sim.run(cfg)
        traj, status = result.traj, str(getattr(result, "status", "") or "")
    model, index = build_model(cfg.quad, cfg.sim)
    track, note = platform_track(cfg.platform, traj)
    law = law_label(cfg, traj, replay)
    ann = Annotations(law=law, platform_speed_kmh=None if replay else float(cfg.platform.speed_kmh),
                      status=status, capture_m=float(cfg.sim.capture_m), track=track,
                      title=title if title is not None else f"quadsim  {law}  {camera} camera")
    stats = render_video(traj, out, model=model, index=index, camera=camera, width=width, height=height,
                         fps=fps, speed=speed, hold_s=hold_s, msaa=msaa, annotations=ann, progress=progress)
    stats["notes"] = [note] if note else []
    return stats


# --------------------------------------------------------------------------------------------------
# A synthetic engagement (benchmarks and tests) and the benchmark
# --------------------------------------------------------------------------------------------------


def synthetic_trajectory(duration_s: float = 4.0, dt_s: float = 0.01, *,
                         start: Sequence[float] = (0.0, 0.0, 0.5),
                         start_T: Sequence[float] = (30.0, 20.0, 2.0),
                         vel_T: Sequence[float] = (0.0, -8.0, 0.0), meet: bool = True,
                         vel: Sequence[float] | None = None, rotor_speed: float = 313.0) -> Trajectory:
    """Two straight-line motions: the platform at ``vel_T``; the quadrotor meeting it at ``duration_s``
    (``meet``) or moving at ``vel``. Rows every ``dt_s``; LHG-like intercept = the meeting point.

    Not physics: a known, analytic path for checking the renderer and the plots.
    """
    t = np.arange(0.0, duration_s + 0.5 * dt_s, dt_s)
    c0, t0, vT = np.asarray(start, float), np.asarray(start_T, float), np.asarray(vel_T, float)
    meet_pt = t0 + vT * duration_s
    v = (meet_pt - c0) / duration_s if meet or vel is None else np.asarray(vel, float)
    pos = c0 + t[:, None] * v
    pos_T = t0 + t[:, None] * vT
    n = len(t)
    yaw_c = 0.3 * np.sin(t)
    pitch = np.full(n, 0.2)
    euler = np.column_stack([0.1 * np.sin(2 * t), pitch, yaw_c])
    from quadsim.frames import quat_from_euler321

    rel = pos_T - pos
    spin = np.array([1.0, -1.0, 1.0, -1.0]) * rotor_speed
    return Trajectory(
        t=t, pos=pos, vel=np.tile(v, (n, 1)), euler=euler, pos_T=pos_T,
        omega_rotor=np.tile(spin, (n, 1)) * (1 + 0.05 * np.sin(3 * t))[:, None],
        quat=quat_from_euler321(euler),
        omega_b=np.column_stack([0.2 * np.cos(2 * t), np.zeros(n), 0.3 * np.cos(t)]),
        vel_T=np.tile(vT, (n, 1)), yaw_T=np.full(n, math.atan2(vT[1], vT[0]) if np.any(vT[:2]) else 0.0),
        v_cmd=np.tile(v, (n, 1)), intercept=np.tile(meet_pt, (n, 1)) if meet else np.full((n, 3), np.nan),
        miss=np.linalg.norm(rel, axis=1), rotor_angle=np.mod(t[:, None] * spin, 2 * np.pi),
    )


def bench_render(width: int = 640, height: int = 480, nframes: int = 120, *, msaa: int = 0,
                 camera: str = "chase") -> dict[str, Any]:
    """Measure rendering, encoding and the whole pipeline on a synthetic engagement.

    Returns
    -------
    dict: width, height, frames, renderer (GL_RENDERER), render_fps (draw + readback, overlays
    included), encode_fps (H.264 encoding of already-rendered frames through the writer), and
    end_to_end_fps (:func:`render_video` to an MP4, the figure users see), with *_ms per frame.
    """
    from quadsim.model import build_model

    if nframes < 2:
        raise ValueError(f"nframes = {nframes!r}: must be at least 2")
    fps = 30.0
    traj = synthetic_trajectory(duration_s=(nframes - 1) / fps + 0.01, dt_s=0.005)
    model, index = build_model()
    times = frame_times(float(traj.t[0]), float(traj.t[-1]), fps, 1.0, 0.0)[:nframes]
    states = sample_states(traj, times)
    kept: list[np.ndarray] = []
    with Renderer(model, index, width, height, msaa=msaa) as r:
        name = r.gl_renderer()
        cams = camera_track(camera, states, width=width, height=height, fovy_deg=r.fovy, frame_dt_s=1 / fps)
        trail = _Trail(traj.pos, QUAD_TRAIL_RGBA, 2.0)
        rd = road(traj.pos_T[simplify(traj.pos_T, 0.03, 120)])
        r.draw(cams.lookat[0], cams.distance[0], cams.azimuth[0], cams.elevation[0])  # warm-up
        t0 = time.perf_counter()
        for k in range(len(times)):
            r.set_state(states.pos[k], states.quat[k], states.rotor_angle[k], states.pos_T[k], 0.0)
            g = Geoms.concat([rd, trail.upto(int(states.row[k]), states.pos[k]),
                              lines(states.pos[k], states.pos_T[k], LOS_RGBA, 1.0)])
            img = r.draw(cams.lookat[k], cams.distance[k], cams.azimuth[k], cams.elevation[k], g,
                         _hud(states, k, Annotations(law="LHG")))
            if len(kept) < 60:
                kept.append(img)
        render_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with VideoWriter(Path(tmp) / "encode.mp4", width, height, fps) as w:
            for k in range(len(times)):
                w.put(kept[k % len(kept)].copy())
        encode_s = time.perf_counter() - t0
        e2e = render_video(traj.sliced(int(np.searchsorted(traj.t, times[-1], side="right"))),
                           Path(tmp) / "e2e.mp4", model=model, index=index, camera=camera, width=width,
                           height=height, fps=fps, hold_s=0.0, msaa=msaa, progress=False,
                           annotations=Annotations(law="LHG"))
    n = len(times)
    return {"width": width, "height": height, "frames": n, "msaa": msaa, "renderer": name,
            "render_fps": n / render_s, "encode_fps": n / encode_s, "end_to_end_fps": e2e["fps_wall"],
            "render_ms": 1e3 * render_s / n, "encode_ms": 1e3 * encode_s / n,
            "end_to_end_ms": 1e3 * e2e["wall_s"] / e2e["frames"]}


__all__ = ["Annotations", "CAMERAS", "CameraTrack", "DEFAULTS", "FrameStates", "Geoms", "RenderUnavailable",
           "Renderer", "VideoWriter", "bench_render", "camera_track", "egl_status", "frame_times",
           "install_hint", "law_label", "platform_track", "project", "render_run", "render_video",
           "sample_states", "synthetic_trajectory", "video_format"]
