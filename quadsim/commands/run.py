"""``quadsim run``: fly one engagement and report it."""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from quadsim.cli import add_config_args

    p = sub.add_parser("run", help="fly one engagement", description="Fly one engagement: the quadrotor "
                       "starts at rest at the origin and is guided towards the moving platform.")
    add_config_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object of the metrics")
    p.add_argument("--trajectory", metavar="PATH.csv", help="write the trajectory, one row per control step")
    p.add_argument("--from-store", nargs=2, metavar=("RUNS.sqlite", "RUN_ID"),
                   help="re-run one stored sweep run with its stored config")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from quadsim import config, sim
    from quadsim.log import save_csv

    if args.from_store:
        from quadsim.cli import UserError

        try:
            from quadsim.store import load_run_config
        except ImportError:  # pragma: no cover - the sweep store ships with the package
            raise UserError("--from-store needs quadsim.store") from None
        base = load_run_config(*args.from_store)
        cfg = config.resolve(args.config, args.preset, args.sets, base=base)
    else:
        cfg = config.resolve(args.config, args.preset, args.sets)
    res = sim.run(cfg, log=bool(args.trajectory))
    if args.trajectory:
        save_csv(res.traj, args.trajectory)
    out = dict(res.metrics)
    out["law"] = cfg.guidance.law
    out["speed_kmh"] = cfg.platform.speed_kmh
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        m = res.metrics
        lines = [f"status         {m['status']}",
                 f"law            {cfg.guidance.law.upper()} at {cfg.platform.speed_kmh:g} km/h "
                 f"({cfg.platform.path})"]
        for key, label, unit in (("t_final_s", "t_final", "s"), ("miss_m", "miss", "m"),
                                 ("min_miss_m", "min miss", "m"), ("max_speed_mps", "max speed", "m/s"),
                                 ("max_rate_radps", "max rate", "rad/s"), ("energy_j", "rotor energy", "J")):
            v = m[key]
            lines.append(f"{label:14s} {'-' if v is None else f'{v:.4g}'} {unit}")
        lines.append(f"sim steps      {m['sim_steps']} in {m['wall_s']:.3f} s wall")
        sys.stdout.write("\n".join(lines) + "\n")
    return 0
