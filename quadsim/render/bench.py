"""A synthetic engagement (for benchmarks and tests) and the render benchmark of ``scripts/bench.py``."""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from quadsim.log import Trajectory
from quadsim.render.camera import camera_track
from quadsim.render.compose import render_video
from quadsim.render.gl import Renderer
from quadsim.render.overlays import (
    LOS_RGBA,
    QUAD_TRAIL_RGBA,
    Annotations,
    Geoms,
    Trail,
    hud_text,
    lines,
    road,
    simplify,
)
from quadsim.render.timing import frame_times, sample_states
from quadsim.render.video import VideoWriter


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
        trail = Trail(traj.pos, QUAD_TRAIL_RGBA, 2.0)
        rd = road(traj.pos_T[simplify(traj.pos_T, 0.03, 120)])
        r.draw(cams.lookat[0], cams.distance[0], cams.azimuth[0], cams.elevation[0])  # warm-up
        t0 = time.perf_counter()
        for k in range(len(times)):
            r.set_state(states.pos[k], states.quat[k], states.rotor_angle[k], states.pos_T[k], 0.0)
            g = Geoms.concat([rd, trail.upto(int(states.row[k]), states.pos[k]),
                              lines(states.pos[k], states.pos_T[k], LOS_RGBA, 1.0)])
            img = r.draw(cams.lookat[k], cams.distance[k], cams.azimuth[k], cams.elevation[k], g,
                         hud_text(states, k, Annotations(law="LHG")))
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

