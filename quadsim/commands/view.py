"""``quadsim view``: fly one engagement live in MuJoCo's interactive viewer (needs a display)."""

from __future__ import annotations

import argparse
import json
import math
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from quadsim.commands._common import add_config_args

    p = sub.add_parser(
        "view", help="fly an engagement live in MuJoCo's viewer (needs a display)",
        description="Open MuJoCo's interactive viewer and fly the engagement in real time (the run of quadsim "
                    "run, paced). Keys: space pauses, + and - double and halve the speed. Close the window or "
                    "press Ctrl-C to stop; a summary line (or JSON) is printed. Without a display use quadsim "
                    "render.")
    add_config_args(p)
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second (default 1)")
    p.add_argument("--paused", action="store_true", help="open paused (space starts the run)")
    p.add_argument("--max-wall-s", type=float, metavar="S", help="close the viewer after S wall seconds")
    p.add_argument("--json", action="store_true", help="print one JSON object: the run's record, t_s, closed_by")
    p.set_defaults(func=_view)


def _view(args: argparse.Namespace) -> int:
    from quadsim.errors import UserError

    for name, v in (("speed", args.speed), ("max-wall-s", args.max_wall_s)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise UserError(f"--{name} {v:g}: must be a finite number > 0")
    from quadsim import viewer

    try:
        viewer.select_glfw()  # before anything below imports mujoco
    except viewer.ViewerUnavailable as e:
        raise UserError(str(e)) from None
    from quadsim import config

    cfg = config.resolve(args.config, args.preset, args.sets)
    try:
        out = viewer.view(cfg, speed=args.speed, paused=args.paused, max_wall_s=args.max_wall_s,
                          on_open=lambda: sys.stderr.write("quadsim view: viewer open (space pauses, + and - change "
                                                           "the speed; close the window or Ctrl-C to stop)\n"))
    except viewer.ViewerUnavailable as e:
        raise UserError(str(e)) from None
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        miss = out["miss_m"] if out["miss_m"] is not None else out["min_miss_m"]
        sys.stdout.write(f"{out['status']} at t = {out['t_s']:.3f} s, miss {'-' if miss is None else f'{miss:.3f}'} m "
                         f"(viewer closed by {out['closed_by']} after {out['view_wall_s']:.1f} s)\n")
    return 130 if out["closed_by"] == "interrupt" else 0
