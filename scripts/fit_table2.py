#!/usr/bin/env python3
"""Measure every reading's effect on Table 2 over seeds and search for the readings closest to the paper.

Writes docs/readings.json (every evaluated Table 2 over seeds: score with its bootstrap interval and each
configuration's distribution) and docs/readings.md. Every candidate is flown over seeds 0..63
(``--seeds``) on the analytic backend (quadsim.readings.FIT_BACKEND); a candidate with the
disturbances off is flown on seed 0 alone, since the seed drives nothing else (the same bits on every
seed). The search is a greedy coordinate descent over quadsim.readings.AMBIGUITIES that tries pairs
of switches where no single switch leaves a flat region, started from the coherent and from the
paper-literal preset; its winner from coherent is the paper-best-fit preset.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from quadsim.presets import PRESETS
from quadsim.readings import (
    FIT_BACKEND,
    FIT_SEEDS,
    Evaluator,
    _moves,
    coordinate_search,
    markdown_table,
    paired_lhg_vs_bpg,
)

BASES = {
    "coherent": {},
    "coherent, disturbances off": {"disturbance.enabled": False},
    "coherent, limits off": {"control.limits": "off"},
    "coherent, limits off, disturbances off": {"control.limits": "off", "disturbance.enabled": False},
    "paper-literal": dict(PRESETS["paper-literal"]),
}


class SeedAware(Evaluator):
    """Seeds 0..n-1, or seed 0 alone for a candidate with the disturbances off (nothing else is random)."""

    def __call__(self, list_of_overrides: list[dict[str, Any]], seeds: Any = None) -> list[dict[str, Any]]:
        out: list[dict[str, Any] | None] = [None] * len(list_of_overrides)
        on = [i for i, o in enumerate(list_of_overrides) if o.get("disturbance.enabled", True)]
        off = [i for i, o in enumerate(list_of_overrides) if not o.get("disturbance.enabled", True)]
        for idx, s in ((on, seeds), (off, [0])):
            if idx:
                for i, e in zip(idx, super().__call__([list_of_overrides[i] for i in idx], s), strict=True):
                    out[i] = e
        return out  # type: ignore[return-value]


def _slim(e: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in e.items() if k != "t_final_s"}


def _paired_md(name: str, e: dict[str, Any]) -> list[str]:
    lines = [f"LHG against BPG in `{name}`, paired by seed ({e['seeds']} seeds): LHG wins a seed when it is "
             "captured and BPG is not, or both are and LHG is faster.", "",
             "| v_T km/h | LHG wins (Wilson 95 %) | both captured | t_F(BPG) - t_F(LHG) s, mean ± 95 % |",
             "|---:|:---|---:|---:|"]
    for p in paired_lhg_vs_bpg(e):
        lo, hi = p["lhg_win_ci"]
        d = "-" if p["dt_bpg_minus_lhg_mean"] is None else (
            f"{p['dt_bpg_minus_lhg_mean']:+.2f} ± {p['dt_bpg_minus_lhg_ci'] or 0:.2f}")
        lines.append(f"| {p['speed_kmh']} | {p['lhg_wins']}/{p['n']} = {100 * p['lhg_win_rate']:.0f} % "
                     f"({100 * lo:.0f}-{100 * hi:.0f} %) | {p['both_captured']} | {d} |")
    return lines + [""]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=FIT_SEEDS)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("-o", "--output", default="docs/readings.json")
    ap.add_argument("--markdown", default="docs/readings.md")
    args = ap.parse_args()
    t0 = time.perf_counter()
    ev = SeedAware(args.seeds, FIT_BACKEND)

    def log(s: str) -> None:
        print(f"[{time.perf_counter() - t0:5.0f} s] {s}", file=sys.stderr, flush=True)

    out: dict[str, Any] = {"seeds": args.seeds, "backend": FIT_BACKEND}
    out["presets"] = {name: ev([dict(PRESETS[name])])[0] for name in PRESETS}
    log("presets")
    for name, base in BASES.items():
        jobs = [dict(base)] + [{**base, k: r} for k, r in _moves(base)]
        out[f"oat_{name}"] = ev(jobs)
        log(f"one-at-a-time from {name}: {len(jobs)} tables")
    for name in ("coherent", "paper-literal"):
        best, hist = coordinate_search(dict(PRESETS[name]), ev, args.passes, log=log)
        full = [e for e in hist if e["seeds"] == args.seeds or not e["overrides"].get("disturbance.enabled", 1)]
        out[f"search_{name}"] = {"best": best, "best_eval": ev([best])[0], "tables": len(hist),
                                 "history_top": sorted(full, key=lambda e: e["score"])[:20]}
        log(f"search from {name}: best {best}")
    fit = out["search_coherent"]["best_eval"]
    out["paired"] = {"coherent": paired_lhg_vs_bpg(out["presets"]["coherent"]),
                     "paper-best-fit (preset)": paired_lhg_vs_bpg(out["presets"]["paper-best-fit"]),
                     "search winner": paired_lhg_vs_bpg(fit)}
    slim = {k: ({kk: (_slim(vv) if isinstance(vv, dict) else vv) for kk, vv in v.items()} if k == "presets"
                else [_slim(e) for e in v] if isinstance(v, list) else v) for k, v in out.items()}
    for name in ("coherent", "paper-literal"):
        s = slim[f"search_{name}"]
        s["best_eval"] = _slim(s["best_eval"])
        s["history_top"] = [_slim(e) for e in s["history_top"]]
    with open(args.output, "w") as f:
        json.dump(slim, f, indent=1, default=list)
    md = ["# Table 2 under every reading, over seeds (generated by scripts/fit_table2.py)", "",
          f"Every candidate is flown over seeds 0..{args.seeds - 1} on the `{FIT_BACKEND}` backend; with the "
          "disturbances off on seed 0 alone (the seed drives nothing else, so every seed gives the same bits; "
          "the interval is then a point). Each cell is t_F mean ± the Student-t 95 % half-width over the "
          "captured runs (s) / the median max speed of the captured runs (m/s) · the capture rate; or, when "
          "nothing is captured, the commonest status (median max speed) · 0 %. "
          "Score: for each seed, the mean relative error of t_F and max speed against the paper over the six "
          "configurations (each capped at 1, a run not captured counting 1), averaged over seeds; the "
          "interval is a percentile bootstrap over seeds (2000 resamples).", ""]
    md += ["## The presets", "", markdown_table(list(out["presets"].values()), {},
                                                [f"`{n}`" for n in out["presets"]]), ""]
    for name, base in BASES.items():
        md += [f"## One switch at a time from `{name}`", "", markdown_table(out[f"oat_{name}"], base), ""]
    for name in ("coherent", "paper-literal"):
        srch = out[f"search_{name}"]
        b = srch["best_eval"]
        md += [f"## Greedy search from `{name}`", "",
               f"Best: `{json.dumps(srch['best'], default=list)}`, score {b['score']:.3f} "
               f"[{b['score_ci'][0]:.3f}, {b['score_ci'][1]:.3f}] after {srch['tables']} tables.", "",
               markdown_table(srch["history_top"][:10], dict(PRESETS[name])), ""]
    md += ["## Is LHG faster than BPG at every speed?", ""]
    md += _paired_md("coherent", out["presets"]["coherent"])
    md += _paired_md("the search winner", fit)
    with open(args.markdown, "w") as f:
        f.write("\n".join(md))
    log(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
