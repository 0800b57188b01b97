#!/usr/bin/env python3
"""Measure every reading's effect on Table 2 and search for the readings closest to the paper.

Writes docs/readings.json (every evaluated Table 2) and prints markdown tables for
docs/paper-notes.md. The search is a greedy coordinate descent over quadsim.readings.AMBIGUITIES,
started from the coherent and from the paper-literal preset; its winner is the paper-best-fit preset.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from quadsim.presets import PRESETS
from quadsim.readings import coordinate_search, one_at_a_time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("-o", "--output", default="docs/readings.json")
    args = ap.parse_args()
    t0 = time.perf_counter()
    out = {}
    for name in ("coherent", "paper-literal"):
        out[f"oat_{name}"] = one_at_a_time(dict(PRESETS[name]), args.workers)
        print(f"one-at-a-time from {name}: {len(out[f'oat_{name}'])} tables, {time.perf_counter() - t0:.0f} s",
              file=sys.stderr)
    for name in ("coherent", "paper-literal"):
        best, hist = coordinate_search(dict(PRESETS[name]), args.passes, args.workers,
                                       log=lambda s: print(s, file=sys.stderr))
        out[f"search_{name}"] = {"best": best, "history": hist}
        print(f"search from {name}: best {best}", file=sys.stderr)
    with open(args.output, "w") as f:
        json.dump(out, f, indent=1, default=list)
    print(f"wrote {args.output} in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
