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
    p.set_defaults(func=_table2)


def _table2(args: argparse.Namespace) -> int:
    from quadsim.table2 import format_table, run_table2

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
