"""Print the markdown table of docs/crosscheck.md: engine vs the paper's Eqs. 7-12 against max tilt.

Usage: .venv/bin/python scripts/crosscheck_table.py [TILT_DEG ...]   (default 5 10 20 30 45 60)
"""

from __future__ import annotations

import argparse
import sys

from quadsim.crosscheck import tilt_table, tilt_table_markdown


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tilts", nargs="*", type=float, default=[5.0, 10.0, 20.0, 30.0, 45.0, 60.0],
                    help="target max tilts, deg")
    args = ap.parse_args(argv)
    sys.stdout.write(tilt_table_markdown(tilt_table(tuple(args.tilts))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
