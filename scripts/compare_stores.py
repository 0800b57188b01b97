#!/usr/bin/env python3
"""Run-by-run comparison of two sweep stores of the same spec (e.g. engine against analytic).

    python scripts/compare_stores.py ENGINE.sqlite ANALYTIC.sqlite
"""

from __future__ import annotations

import argparse
import json

from quadsim.sweep_report import compare_stores


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", metavar="A.sqlite")
    ap.add_argument("b", metavar="B.sqlite")
    args = ap.parse_args()
    print(json.dumps(compare_stores(args.a, args.b), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
