"""A Monte Carlo from Python: BPG against LHG at 30 km/h over many disturbance seeds, with intervals.

    python examples/monte_carlo.py [--quick] [--out DIR]
"""

import math

import numpy as np
from _common import args

import quadsim


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson interval of a capture rate k / n."""
    p, den = k / n, 1 + z * z / n
    c, h = (p + z * z / (2 * n)) / den, z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return c - h, c + h


def main() -> None:
    a = args(__doc__)
    seeds = 8 if a.quick else 256
    for law in ("bpg", "lhg"):
        cfgs = [quadsim.build_config({"guidance.law": law, "sim.seed": s, "sim.t_max_s": 30.0}) for s in range(seeds)]
        recs = quadsim.run_many(cfgs, backend="analytic")  # the exact model, ~10x the engine's speed
        tf = np.array([r["t_final_s"] for r in recs if r["status"] == quadsim.Status.CAPTURED.label])
        lo, hi = wilson(len(tf), seeds)
        print(f"{law.upper()}: captured {len(tf)}/{seeds} [{lo:.0%}, {hi:.0%}], t_F median {np.median(tf):.2f} s, "
              f"p95 {np.percentile(tf, 95):.2f} s")


if __name__ == "__main__":
    main()
