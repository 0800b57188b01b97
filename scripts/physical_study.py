#!/usr/bin/env python3
"""The physical-vehicle measurements of docs/physical.md: capture rates against disturbance level
(physical preset) and in wind (x500 preset), Table 2's six configurations, many seeds each.

    python scripts/physical_study.py [--seeds 100] [--backend analytic|engine] [--json OUT.json]

Capture rates come with Wilson 95 % intervals; t_F statistics are over the captured runs.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from quadsim import batch, config
from quadsim.sweep_report import wilson_interval as wilson
from quadsim.table2 import table2_configs


def cell(preset: str, over: dict, seeds: int, backend: str) -> list[dict]:
    """Table 2's six configurations under preset + over, each over seeds 0..seeds-1."""
    cfgs, labels = [], []
    for label, c in table2_configs(preset):
        for s in range(seeds):
            cfgs.append(config.replace(c, **{**over, "sim.seed": s}))
            labels.append(label)
    recs = batch.run_many(cfgs, backend)
    rows = []
    for label in dict.fromkeys(labels):
        rs = [r for r, lab in zip(recs, labels, strict=True) if lab == label]
        k = sum(r["status"] == "captured" for r in rs)
        tf = np.array([r["t_final_s"] for r in rs if r["status"] == "captured"])
        lo, hi = wilson(k, len(rs))
        rows.append({"label": label, "runs": len(rs), "captured": k, "capture_rate": k / len(rs),
                     "capture_lo": lo, "capture_hi": hi,
                     "t_final_s_p50": float(np.median(tf)) if tf.size else None,
                     "sat_fraction_mean": float(np.mean([r["sat_fraction"] for r in rs]))})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--backend", default="analytic", choices=("analytic", "engine"))
    ap.add_argument("--json")
    args = ap.parse_args()
    out: dict = {"seeds": args.seeds, "backend": args.backend, "disturbance": [], "wind": []}
    t0 = time.perf_counter()
    for scale in (0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0):
        over = {"disturbance.enabled": scale > 0, "disturbance.force_max_n": 100.0 * scale,
                "disturbance.torque_max_nm": 50.0 * scale}
        rows = cell("physical", over, args.seeds, args.backend)
        out["disturbance"].append({"scale": scale, "force_max_n": 100.0 * scale, "torque_max_nm": 50.0 * scale,
                                   "rows": rows})
        print(f"physical, disturbance x{scale}: " + " ".join(f"{r['capture_rate']:.2f}" for r in rows),
              file=sys.stderr)
    for mean in (0.0, 4.0, 8.0):
        for turb in ("light", "moderate"):
            rows = cell("x500", {"wind.mean_mps": (mean, 0.0, 0.0), "wind.turbulence": turb}, args.seeds,
                        args.backend)
            out["wind"].append({"mean_mps": mean, "turbulence": turb, "rows": rows})
            print(f"x500, wind {mean} m/s {turb}: " + " ".join(f"{r['capture_rate']:.2f}" for r in rows),
                  file=sys.stderr)
    out["wall_s"] = time.perf_counter() - t0
    text = json.dumps(out, indent=1)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    else:
        sys.stdout.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
