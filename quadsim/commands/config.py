"""``quadsim config show``: print the fully resolved config as TOML."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from quadsim.commands._common import add_config_args

    p = sub.add_parser("config", help="show the resolved config")
    csub = p.add_subparsers(dest="action", metavar="ACTION")
    csub.required = True
    show = csub.add_parser("show", help="print the fully resolved config as TOML")
    add_config_args(show)
    show.set_defaults(func=_show)


def _show(args: argparse.Namespace) -> int:
    from quadsim import config

    cfg = config.resolve(args.config, args.preset, args.sets)
    sys.stdout.write(config.to_toml(cfg))
    return 0
