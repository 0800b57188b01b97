"""``quadsim config show``: print the fully resolved config as TOML; ``quadsim config keys``: every key's
type, default, unit, meaning and allowed values (quadsim.keys; ``--json`` for a list of objects)."""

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
    keys = csub.add_parser("keys", help="every key's type, default, unit, meaning and allowed values")
    keys.add_argument("--json", action="store_true",
                      help="a JSON list of objects: key, type, default, unit, meaning, allowed, kind, where")
    keys.set_defaults(func=_keys)


def _show(args: argparse.Namespace) -> int:
    from quadsim import config

    cfg = config.resolve(args.config, args.preset, args.sets)
    sys.stdout.write(config.to_toml(cfg))
    return 0


def _keys(args: argparse.Namespace) -> int:
    import json

    from quadsim import keys

    if args.json:
        sys.stdout.write(json.dumps(keys.to_json(), indent=1) + "\n")
    else:
        sys.stdout.write(keys.text_table())
    return 0
