"""A whole video of a logged engagement: frame times, states, cameras, overlays, GL and the encoder.

    Trajectory ─► frame_times ─► sample_states ─► camera_track ─► Renderer.draw ─► writer thread ─► ffmpeg
    (T rows)      (F,) s         (F, ...) rows     CameraTrack     (H, W, 3) RGB    bounded queue    MP4|GIF

The quadrotor's pose (position, quaternion, the rotor hinge angles rot1..4) and the platform's mocap
pose come from the log; ``mj_kinematics`` places the bodies and ``mj_camlight`` the lights. This module
draws a log that it is given: it never runs a simulation (``quadsim render`` runs one first).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from quadsim.log import Trajectory
from quadsim.render.annotate import annotations_for
from quadsim.render.camera import camera_track
from quadsim.render.gl import Renderer
from quadsim.render.overlays import (
    BEACON_PX,
    CAPTURE_PULSE_S,
    CAPTURE_RGBA,
    INTERCEPT_RGBA,
    LOS_RGBA,
    PLATFORM_RADIUS_M,
    PLATFORM_RGBA,
    PLATFORM_TRAIL_RGBA,
    QUAD_RADIUS_M,
    QUAD_RGBA,
    QUAD_TRAIL_RGBA,
    Annotations,
    Geoms,
    Trail,
    decimate,
    hud_text,
    lines,
    road,
    simplify,
    spheres,
    towards,
)
from quadsim.render.timing import frame_times, sample_states
from quadsim.render.video import DEFAULTS, VideoWriter, check_output, video_format

TOUCHDOWN_BANNER_S = 1.5  # s of simulated time the touchdown's banner and contact marks stay up
CONTACT_RGBA = (1.0, 0.85, 0.1, 0.9)  # the feet on the deck, just after the first contact


def _first_contact(traj: Trajectory) -> int | None:
    """The log row of a touchdown's first contact (phase code 3), or None."""
    ph = np.asarray(traj.phase, float)
    on = np.nonzero(ph == 3.0)[0]
    return int(on[0]) if on.size else None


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
    ValueError past :data:`~quadsim.render.timing.MAX_FRAMES` frames; :class:`OutputError` when ``out``
    cannot be written (checked before rendering, and after encoding), leaving any old file untouched.
    """
    kind = video_format(out)
    dw, dh, dfps = DEFAULTS[kind]
    width, height, fps = int(width or dw), int(height or dh), float(fps or dfps)
    if kind == ".mp4" and (width % 2 or height % 2):
        raise ValueError(f"{width}x{height}: H.264 in yuv420p needs an even width and height")
    ann = annotations or Annotations()
    if len(traj) == 0:
        raise ValueError("trajectory has no rows")
    # The cheap refusals first, before the scene is compiled or a GL context made: too many frames,
    # an output that cannot be written.
    times = frame_times(float(traj.t[0]), float(traj.t[-1]), fps, speed, hold_s)
    check_output(out)
    if model is None or index is None:
        from quadsim.model import build_model

        model, index = build_model()
    t_wall = time.perf_counter()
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
        qtrail = Trail(traj.pos, QUAD_TRAIL_RGBA, 2.0 * px_scale)
        ptrail = Trail(traj.pos_T + np.array([0.0, 0.0, 0.05]), PLATFORM_TRAIL_RGBA, 2.0 * px_scale)
        m_per_px = 2.0 * math.tan(math.radians(r.fovy) / 2.0) / height  # per metre of distance
        final = (f"{(ann.status or ('captured' if captured else 'ended')).upper()}  "
                 f"{traj.t[-1]:.2f} s  miss {traj.miss[-1]:.3f} m")
        k_td = _first_contact(traj) if ann.touchdown else None
        feet = [g for g in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"foot{j}") for j in range(1, 5))
                if g >= 0]
        if ann.touchdown:
            final = f"{(ann.status or 'ended').upper().replace('_', ' ')}  {traj.t[-1]:.2f} s"
        td_banner = ""
        if k_td is not None:
            rel = np.asarray(traj.vel[k_td], float) - np.asarray(traj.vel_T[k_td], float)
            td_banner = f"TOUCHDOWN  {-rel[2]:.2f} m/s  drift {math.hypot(rel[0], rel[1]):.2f}"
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
                        parts.append(lines(towards(C, T, QUAD_RADIUS_M), T, LOS_RGBA, 1.0 * px_scale))
                    I = states.intercept[k]
                    if np.all(np.isfinite(I)):
                        rI = max(0.25, BEACON_PX * 0.8 * m_per_px * float(np.linalg.norm(I - eyes[k])))
                        parts.append(spheres(I, rI, INTERCEPT_RGBA, 0.6))
                        if np.linalg.norm(I - C) > QUAD_RADIUS_M:
                            parts.append(lines(towards(C, I, QUAD_RADIUS_M), I, INTERCEPT_RGBA, px_scale))
                    # Beacons sit on the bodies as MuJoCo placed them (not on the log's numbers), and
                    # appear once a vehicle would be less than 2 beacon radii across on screen.
                    for body, size, rgba in ((index.body_quad, QUAD_RADIUS_M, QUAD_RGBA),
                                             (index.body_platform, PLATFORM_RADIUS_M, PLATFORM_RGBA)):
                        p = r.data.xpos[body]
                        rb = BEACON_PX * m_per_px * float(np.linalg.norm(p - eyes[k]))
                        if 2.0 * rb > size:
                            parts.append(spheres(p, rb, rgba, 0.7))
                    banner = ""
                    if k_td is not None and traj.t[k_td] <= states.t[k] < traj.t[k_td] + TOUCHDOWN_BANNER_S:
                        banner = td_banner
                        for g in feet:  # the feet on the deck
                            fp = r.data.geom_xpos[g]
                            if fp[2] - T[2] < float(model.geom_size[g, 0]) + 0.01:
                                parts.append(spheres(fp, 1.6 * float(model.geom_size[g, 0]), CONTACT_RGBA, 0.6))
                    if k >= n_regular or k == len(times) - 1:
                        banner = final
                        if captured:
                            phase = min(1.0, (k - n_regular + 1) / max(1.0, CAPTURE_PULSE_S * fps))
                            rgba = (*CAPTURE_RGBA[:3], CAPTURE_RGBA[3] * (1.0 - 0.7 * phase))
                            parts.append(spheres(T, 0.4 + 1.4 * phase, rgba, 0.5))
                    frame = r.draw(cams.lookat[k], cams.distance[k], cams.azimuth[k], cams.elevation[k],
                                   Geoms.concat(parts), hud_text(states, k, ann), banner, ann.title)
                    writer.put(frame)
                    if on_frame is not None:
                        on_frame(k, frame[::-1])
                    bar.update()
        finally:
            bar.close()
    wall = time.perf_counter() - t_wall
    return {"path": str(out), "frames": len(times), "width": width, "height": height, "fps": fps,
            "video_s": len(times) / fps, "wall_s": wall, "fps_wall": len(times) / wall if wall > 0 else 0.0}


def render_log(cfg: Any, out: str | Path, *, traj: Trajectory, status: str = "", replay: bool = True,
               camera: str = "chase", width: int | None = None, height: int | None = None,
               fps: float | None = None, speed: float = 1.0, hold_s: float = 1.0, msaa: int = 0,
               title: str | None = None, progress: bool | None = None) -> dict[str, Any]:
    """Render a given log with the scene and annotations of ``cfg`` (:func:`render_video`).

    ``replay`` True (the default) treats the log as coming from elsewhere (a CSV): the HUD shows the
    logged platform speed and the law the log implies; False: the log is ``cfg``'s own run.

    Returns :func:`render_video`'s dict, plus ``notes`` (list of one-line remarks for stderr).
    """
    from quadsim.model import build_model

    model, index = build_model(cfg.quad, cfg.sim, cfg.touchdown)
    ann, note = annotations_for(cfg, traj, replay=replay, status=status, camera=camera, title=title)
    stats = render_video(traj, out, model=model, index=index, camera=camera, width=width, height=height,
                         fps=fps, speed=speed, hold_s=hold_s, msaa=msaa, annotations=ann, progress=progress)
    stats["notes"] = [note] if note else []
    return stats


def render_file(run: Any, out: str | Path, cfg: Any = None, **kw: Any) -> dict[str, Any]:
    """Render a run to an MP4 or GIF (the Python form of ``quadsim render``): ``quadsim.render(...)``.

    Parameters
    ----------
    run : a :class:`quadsim.sim.RunResult` (from ``quadsim.run(cfg)``), or a :class:`Trajectory`.
    out : ``*.mp4`` or ``*.gif``.
    cfg : the run's config (for the scene, the HUD and the platform's road); None: the defaults.
    **kw : camera, width, height, fps, speed, hold_s, msaa, title, progress (:func:`render_log`).

    Returns the render's statistics (frames, seconds, sizes).

    Example
    -------
    >>> import quadsim
    >>> cfg = quadsim.build_config({"sim.t_max_s": 2.0})
    >>> quadsim.render(quadsim.run(cfg), "run.mp4", cfg)  # doctest: +SKIP
    """
    from quadsim.config import Config

    traj = getattr(run, "traj", run)
    if traj is None:
        raise ValueError("render: the run has no trajectory (run it with log=True)")
    status = getattr(run, "status", "")
    return render_log(cfg if cfg is not None else Config(), out, traj=traj, status=status,
                      replay=cfg is None, **kw)


render_run = render_log  # the name quadsim.demo calls; it draws the log it is given (``traj`` is required)
