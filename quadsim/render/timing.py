"""Frame times and the logged states at each one: a video samples the log, never the physics.

Units are SI (s, m, rad); frames are in the world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadsim.log import Trajectory

# Frames one video may have: 55 min at 30 fps, about an hour of rendering at 640x480 on llvmpipe.
# A bound checked before any work, so that a typo (--speed 1e-5, --fps 999999) is an error, not a hang.
MAX_FRAMES = 100_000
# Simulated seconds per video second: below 1e-3 at 30 fps, frames are 33 us apart, far closer than the
# log's rows (one per control period, 1 ms by default). The top is the bound the CLI always had.
SPEED_RANGE = (1e-3, 1e6)


def frame_counts(t0: float, t1: float, fps: float, speed: float = 1.0, hold_s: float = 1.0) -> tuple[int, int]:
    """How many frames :func:`frame_times` gives, computed without making them.

    Parameters are :func:`frame_times`'. ValueError names the first parameter that is not finite and
    positive (``hold_s`` may be 0), or a time span that is not finite and increasing.

    Returns
    -------
    (moving, held): ``floor((t1 - t0) fps / speed) + 1`` frames that follow the log, then
    ``round(hold_s fps)`` frames held at ``t1``. Not capped: compare the sum with :data:`MAX_FRAMES`.
    """
    for name, v in (("fps", fps), ("speed", speed)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: must be a finite number > 0")
    if not (math.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"hold_s = {hold_s!r}: must be a finite number >= 0")
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 >= t0):
        raise ValueError(f"trajectory time span [{t0!r}, {t1!r}]: must be finite and increasing")
    moving = (t1 - t0) / (speed / fps) + 1e-9  # a float: may be far beyond any int array's size
    return int(math.floor(moving)) + 1, int(round(hold_s * fps))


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
    frames at ``t1``. ValueError, before allocating, when F would exceed :data:`MAX_FRAMES`.
    """
    n, held = frame_counts(t0, t1, fps, speed, hold_s)
    if n + held > MAX_FRAMES:
        raise ValueError(f"{n + held} frames ({t1 - t0:g} s of log at fps = {fps:g}, speed = {speed:g}, "
                         f"hold_s = {hold_s:g}): the limit is {MAX_FRAMES} frames")
    times = t0 + (speed / fps) * np.arange(n)
    return np.concatenate([times, np.full(held, float(t1))])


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
    phase: np.ndarray | None = None  # (F,) the touchdown phase code of that row (quadsim.layout.PHASE)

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
        phase=np.asarray(traj.phase, float)[i0],
    )
