"""``make demo`` (``python -m quadsim.demo``): show the work in ``media/``, with the time of each part.

It writes:

- ``media/table2.md``: the six configurations of Table 2 beside the paper's values;
- ``media/figures/table2_*.png``: BPG against LHG at the three speeds (as ``quadsim table2 --plot``);
- ``media/figures/conf5_bpg_30kmh_*.png`` and ``conf6_lhg_30kmh_*.png``: the paper's Figs. 4-13
  (and the 3D view, speed, miss distance, attitude and rotor speeds) for configurations 5 and 6;
- ``media/conf6_lhg_30kmh.mp4`` (640x480, 30 fps, chase camera) and ``media/conf6_lhg_30kmh.gif``
  (480x360, 15 fps), the video of configuration 6 (LHG, 30 km/h);
- ``media/touchdown_x500_racetrack_30kmh.mp4`` and ``.gif``: the x500 landing on the deck on the
  racetrack at 30 km/h (``sim.mode = "touchdown"``, docs/touchdown.md);
- ``media/demo.gif``, ``media/touchdown.gif`` and ``media/fig_conf6_horizontal.png``: copies of the GIFs
  and of conf. 6's horizontal engagement under the names the README embeds (the only media that are
  committed);
- and it prints ``quadsim crosscheck``'s report when that module is installed.

Every file is named after the configuration that produced it. Configurations 5 and 6 are taken from
the Table 2 runs, so they are not simulated twice. When no EGL context can be made, the figures and the
table are still written; the videos are skipped with a one-line reason, and the exit status is 1.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

# isort: off
from quadsim import _gl  # noqa: F401 - MUJOCO_GL=egl before mujoco is imported
# isort: on


def _step(what: str, fn: Callable[[], Any], timings: list[tuple[str, float]]) -> Any:
    sys.stdout.write(f"... {what}\n")
    sys.stdout.flush()
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    timings.append((what, dt))
    sys.stdout.write(f"    done in {dt:.1f} s\n")
    sys.stdout.flush()
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copyfile(src, dst)
    return dst


TOUCHDOWN_LABEL = "touchdown_x500_racetrack_30kmh"


def _touchdown_video(render: Any, out: Path, timings: list[tuple[str, float]]) -> list[Path]:
    """The x500 landing on the deck on the paper's racetrack at 30 km/h (sim.mode = "touchdown"):
    ``media/touchdown_x500_racetrack_30kmh.mp4`` and ``.gif``, and ``media/touchdown.gif`` for the README."""
    from quadsim import config, sim
    from quadsim.presets import PRESETS

    cfg = config.build({**PRESETS["x500"], "sim.mode": "touchdown", "platform.path": "racetrack",
                        "platform.speed_kmh": 30.0})
    res = _step("touchdown of the x500 on the racetrack at 30 km/h", lambda: sim.run(cfg), timings)
    m = res.metrics
    sys.stdout.write(f"    {res.status} at t = {m['t_touchdown_s']:.2f} s: descent {m['touchdown_vz_rel_mps']:.2f} "
                     f"m/s, horizontal {m['touchdown_vxy_rel_mps']:.2f} m/s, offset {m['touchdown_offset_m']:.3f} m, "
                     f"tilt {m['touchdown_tilt_deg']:.1f} deg\n" if m["t_touchdown_s"] is not None else
                     f"    {res.status}\n")
    written = []
    for suffix, speed in ((".mp4", 1.0), (".gif", 3.0)):
        path = out / f"{TOUCHDOWN_LABEL}{suffix}"
        stats = _step(f"video of the touchdown -> {path}",
                      lambda path=path, speed=speed: render.render_run(
                          cfg, path, traj=res.traj, status=res.status, speed=speed,
                          title="quadsim  x500 touchdown  racetrack 30 km/h"), timings)
        sys.stdout.write(f"    {stats['frames']} frames {stats['width']}x{stats['height']} at "
                         f"{stats['fps']:g} fps: {stats['fps_wall']:.0f} frames/s\n")
        written.append(path)
    written.append(_copy(out / f"{TOUCHDOWN_LABEL}.gif", out / "touchdown.gif"))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m quadsim.demo", description=__doc__.split("\n")[0])
    parser.add_argument("--outdir", default="media", help="where to write (default media/)")
    parser.add_argument("--preset", default=None, help="config preset (default coherent)")
    args = parser.parse_args(argv)

    from quadsim import plots
    from quadsim.table2 import format_table, run_table2, table2_configs

    out = Path(args.outdir)
    figs = out / "figures"
    out.mkdir(parents=True, exist_ok=True)
    timings: list[tuple[str, float]] = []
    t_all = time.perf_counter()
    preset = args.preset or "coherent"
    configs = table2_configs(args.preset)

    rows, trajs = _step("Table 2: six engagements (BPG and LHG at 10, 20, 30 km/h)",
                        lambda: run_table2(args.preset, keep_trajectories=True), timings)
    (out / "table2.md").write_text(format_table(rows, preset))
    sys.stdout.write(format_table(rows, preset))
    written: list[Path] = [out / "table2.md"]
    written += _step("Table 2 figures: BPG against LHG",
                     lambda: plots.plot_table2(list(zip(rows, trajs, strict=True)), figs), timings)

    for n in (5, 6):
        label, cfg = configs[n - 1]
        row, traj = rows[n - 1], trajs[n - 1]
        title = f"conf. {n}: {row['law']}, {row['speed_kmh']:g} km/h, {row['status']}"
        written += _step(f"figures of configuration {n} ({label})",
                         lambda traj=traj, label=label, title=title, cfg=cfg: plots.plot_run(
                             traj, figs, label=title, prefix=f"{label}_", capture_m=cfg.sim.capture_m),
                         timings)

    label6, cfg6 = configs[5]
    written.append(_copy(figs / f"{label6}_horizontal.png", out / "fig_conf6_horizontal.png"))

    rc = 0
    status6 = str(rows[5]["status"])
    try:
        from quadsim import render
    except Exception as e:  # noqa: BLE001 - mujoco's import fails on a bad MUJOCO_GL
        render, reason = None, f"cannot load the renderer ({type(e).__name__}: {e})"
    else:
        ok, reason = render.egl_status()
        if not ok:
            render = None
            reason = f"{reason}; {_gl.install_hint()}"
    if render is None:
        sys.stdout.write(f"videos skipped: {reason}\n")
        rc = 1
    else:
        for suffix in (".mp4", ".gif"):
            path = out / f"{label6}{suffix}"
            stats = _step(f"video of configuration 6 -> {path}",
                          lambda path=path: render.render_run(cfg6, path, traj=trajs[5], status=status6,
                                                              title="quadsim  conf. 6  LHG 30 km/h"),
                          timings)
            sys.stdout.write(f"    {stats['frames']} frames {stats['width']}x{stats['height']} at "
                             f"{stats['fps']:g} fps: {stats['fps_wall']:.0f} frames/s\n")
            written.append(path)
        written.append(_copy(out / f"{label6}.gif", out / "demo.gif"))
        written += _touchdown_video(render, out, timings)

    if importlib.util.find_spec("quadsim.crosscheck") is not None:
        from quadsim.cli import main as cli_main

        code = _step("quadsim crosscheck (engine against the analytic models)",
                     lambda: cli_main(["crosscheck"]), timings)
        if code not in (0, None):
            sys.stdout.write(f"    quadsim crosscheck exited {code}\n")

    total = time.perf_counter() - t_all
    sys.stdout.write("\nwrote:\n" + "".join(f"  {p}\n" for p in written))
    sys.stdout.write("time per part:\n" + "".join(f"  {dt:6.1f} s  {what}\n" for what, dt in timings))
    sys.stdout.write(f"  {total:6.1f} s  in all\n")
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
