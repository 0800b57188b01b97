"""``quadsim crosscheck``: the engine against the exact and the paper's analytic models.

Exit status: 0 when the engine and the exact Newton-Euler model agree within the stated bound of the
MuJoCo integrator, 1 when they do not (as with ``--perturb``), 2 for a bad key or value.
"""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from quadsim.commands._common import add_config_args

    p = sub.add_parser(
        "crosscheck", help="fly one rotor-speed schedule in MuJoCo and in the analytic models",
        description="Fly the documented doublet (docs/crosscheck.md) in the engine, in the exact "
                    "Newton-Euler model and in the paper's Eqs. 7-12, and report the largest position and "
                    "attitude differences. Exit 0 when engine and exact model agree within the bound.")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    p.add_argument("--perturb", action="append", default=[], metavar="quad.KEY=VALUE",
                   help="perturb the analytic models only (repeatable), e.g. quad.mass_kg=2.1")
    p.add_argument("--integrator", choices=("rk4", "euler", "implicitfast"),
                   help="MuJoCo integrator (overrides sim.integrator)")
    add_config_args(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from quadsim import config
    from quadsim.crosscheck import format_report, parse_perturb, run_crosscheck

    cfg = config.resolve(args.config, args.preset, args.sets)
    if args.integrator:
        cfg = config.replace(cfg, **{"sim.integrator": args.integrator})
    perturb = parse_perturb(args.perturb)
    if perturb:
        config.replace(cfg, **perturb)  # ConfigError (exit 2) before any simulation
    report = run_crosscheck(cfg, perturb)
    if args.json:
        sys.stdout.write(json.dumps(report) + "\n")
    else:
        sys.stdout.write(format_report(report))
    return 0 if report["pass"] else 1
