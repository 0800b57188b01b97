"""Overlays: MuJoCo user geoms appended to the scene each frame, and the HUD text.

The platform's path is drawn as a road on the ground, with the trails of both vehicles, the line of
sight, LHG's predicted intercept point, beacons that keep far-away vehicles visible and the capture
marker. Everything is built as arrays (:class:`Geoms`) and handed to ``Renderer.draw``. SI units, world
frame; line widths in pixels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from quadsim.render.timing import FrameStates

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


def add_geoms(scn: mujoco.MjvScene, geoms: Geoms) -> int:
    """Append user geoms to a scene (as many as it has room for); returns how many were added.

    The offscreen renderer and the live viewer (quadsim.viewer) both draw their overlays with it."""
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


class Trail:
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



@dataclass(frozen=True, slots=True)
class Annotations:
    """What the overlays say about a run."""

    law: str = ""  # shown in the HUD, e.g. "LHG"
    platform_speed_kmh: float | None = None
    status: str = ""  # the run's exit status ("captured", "timeout", ...); "" = unknown
    capture_m: float = 0.1  # m, miss distance that counts as capture when status is unknown
    track: np.ndarray | None = None  # (K, 3) m, the platform's whole path (the road); None: its log
    title: str = ""  # bottom-right corner text
    touchdown: bool = False  # a touchdown run: the HUD shows its phase, the height over the deck and the
    # relative speed instead of the miss distance


def towards(a: np.ndarray, b: np.ndarray, d: float) -> np.ndarray:
    """The point d metres from a towards b."""
    u = b - a
    n = float(np.linalg.norm(u))
    return a + (d / n) * u if n > 0 else a


def hud_text(states: FrameStates, k: int, ann: Annotations) -> tuple[str, str]:
    """The HUD of frame k: (labels, values), one line each, for ``mjr_overlay``."""
    labels = ["time", "law", "speed", "platform", "miss"]
    values = [f"{states.t[k]:6.2f} s", ann.law or "-", f"{np.linalg.norm(states.vel[k]):5.1f} m/s",
              (f"{ann.platform_speed_kmh:g} km/h" if ann.platform_speed_kmh is not None else
               f"{np.linalg.norm(states.vel_T[k]) * 3.6:4.1f} km/h"),
              f"{states.miss[k]:7.2f} m"]
    if ann.touchdown:
        from quadsim.params import PHASES

        ph = states.phase[k] if states.phase is not None else 0.0
        name = PHASES[int(ph)] if np.isfinite(ph) and 0 <= int(ph) < len(PHASES) else "-"
        rel = states.vel[k] - states.vel_T[k]
        labels[4:] = ["phase", "over deck", "rel. speed"]
        values[4:] = [name, f"{states.pos[k][2] - states.pos_T[k][2]:5.2f} m",
                      f"{np.linalg.norm(rel[:2]):4.2f} / {rel[2]:+5.2f} m/s"]
    return "\n".join(labels), "\n".join(values)
