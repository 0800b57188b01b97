"""Free cameras computed from the logged states, and the pinhole projection that tests check them with.

``chase`` and ``platform`` follow both vehicles every frame; ``side`` and ``top`` are fixed for the whole
video and frame the whole engagement. Distances in m, MuJoCo's camera angles in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadsim.render.timing import FrameStates

CAMERAS = ("chase", "side", "top", "platform")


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
