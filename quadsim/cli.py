"""Entry point: ``quadsim <command> ...``. Each command lives in ``quadsim/commands/<name>.py``.

Exit status: 0 when the command did its work (a run that simulated exits 0 whatever its status),
1 for an internal failure, 2 for a user's mistake (one line on stderr naming the field, the value and
what is allowed; never a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from quadsim.config import ConfigError

COMMANDS = ("run", "table2", "crosscheck", "render", "plot", "sweep", "export", "config", "view")


class UserError(Exception):
    """A user's mistake outside the config (a missing file, a bad option); exit 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # type: ignore[override]  # noqa: ANN201
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)




def load_trajectory(path: str):  # noqa: ANN201 - quadsim.log.Trajectory
    """A trajectory CSV named on the command line; UserError (exit 2) when missing or not one."""
    from quadsim.log import load_csv

    try:
        traj = load_csv(path)
    except FileNotFoundError:
        raise UserError(f"--from {path!r}: no such file") from None
    except ValueError as e:
        raise UserError(f"--from {path!r}: {e}") from None
    if len(traj) == 0:
        raise UserError(f"--from {path!r}: the trajectory has no rows")
    return traj


def add_config_args(p: argparse.ArgumentParser) -> None:
    """The --config/--preset/--set options shared by every command that builds a Config."""
    p.add_argument("--config", metavar="FILE.toml", help="TOML file of config values")
    p.add_argument("--preset", metavar="NAME", help="coherent (default) | paper-literal | paper-best-fit")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override one key; the value is read as TOML (30, true, [5000, 0, 2], \"text\")")


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="quadsim", description="Guidance and control of a quadrotor towards a moving "
                     "land platform, on MuJoCo.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"quadsim.commands.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"quadsim.commands.{name}":
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except (ConfigError, UserError) as e:
        sys.stderr.write(f"quadsim {args.command}: error: {e}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"quadsim {args.command}: interrupted\n")
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:  # noqa: BLE001 - an internal failure: one line, traceback on request
        if os.environ.get("QUADSIM_DEBUG"):
            raise
        sys.stderr.write(f"quadsim {args.command}: internal error: {type(e).__name__}: {e} "
                         f"(set QUADSIM_DEBUG=1 for the traceback)\n")
        return 1
    return int(rc or 0)


if __name__ == "__main__":
    raise SystemExit(main())
