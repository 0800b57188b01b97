"""``quadsim table2``: the six configurations of Table 2 beside the paper's values."""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from quadsim.cli import add_config_args

    p = sub.add_parser("table2", help="reproduce the paper's Table 2")
    add_config_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object {preset, rows}")
    p.add_argument("--plot", metavar="DIR", help="also draw BPG against LHG for the three speeds into DIR")
    _add_seed_args(p)
    p.set_defaults(func=_table2)


def _table2(args: argparse.Namespace) -> int:
    from quadsim.table2 import format_table, run_table2

    if args.seeds is not None or args.backend is not None:
        return _table2_seeds(args)
    preset = args.preset or "coherent"
    rows, trajs = run_table2(preset, args.sets, args.config, keep_trajectories=bool(args.plot))
    if args.plot:
        from quadsim.plots import plot_table2

        plot_table2(list(zip(rows, trajs, strict=True)), args.plot)
    if args.json:
        sys.stdout.write(json.dumps({"preset": preset, "rows": rows}) + "\n")
    else:
        sys.stdout.write(format_table(rows, preset))
    return 0


# --- quadsim table2 --seeds N [--backend engine|analytic] (Table 2 over seeds; kept apart from the above) ---

def _add_seed_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", type=int, metavar="N", help="run each configuration over seeds 0..N-1 (batched) "
                   "and print the distributions: capture rate, t_F mean/std/p05/p50/p95, max speed p50, the "
                   "paper's t_F percentile; with --plot DIR draw them")
    p.add_argument("--backend", choices=("engine", "analytic"), help="with --seeds: engine (default) | analytic")


def _table2_seeds(args: argparse.Namespace) -> int:
    # ConfigError, not cli.UserError: under ``python -m quadsim.cli`` the latter is __main__'s class
    from quadsim.config import ConfigError as UserError
    from quadsim.table2 import format_seeds_table, run_table2_seeds

    if args.seeds is None:
        raise UserError(f"--backend {args.backend}: needs --seeds N (a single run uses the engine)")
    if args.seeds < 1:
        raise UserError(f"--seeds {args.seeds}: must be an integer >= 1")
    preset = args.preset or "coherent"
    backend = args.backend or "engine"
    rows, records = run_table2_seeds(preset, args.seeds, backend, args.sets, args.config)
    if args.plot:
        from quadsim.plots import plot_table2_seeds

        try:
            plot_table2_seeds(rows, records, args.plot)
        except OSError as e:
            raise UserError(f"--plot {args.plot!r}: cannot write there ({e.strerror or e})") from None
    if args.json:
        sys.stdout.write(json.dumps({"preset": preset, "seeds": args.seeds, "backend": backend,
                                     "rows": rows}) + "\n")
    else:
        sys.stdout.write(format_seeds_table(rows, preset, args.seeds, backend))
    return 0
