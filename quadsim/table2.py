"""The six configurations of the paper's Table 2, run beside the paper's values."""

from __future__ import annotations

from typing import Any

from quadsim import config
from quadsim.config import Config
from quadsim.params import PAPER_TABLE2

SPEEDS_KMH = (10, 20, 30)
LAWS = ("BPG", "LHG")


def table2_configs(preset: str | None = None, sets: list[str] | None = None,
                   config_file: str | None = None) -> list[tuple[str, Config]]:
    """(label, Config) of configurations 1-6 in the paper's order (BPG, LHG at 10, 20, 30 km/h)."""
    out = []
    n = 0
    for v in SPEEDS_KMH:
        for law in LAWS:
            n += 1
            cfg = config.resolve(config_file, preset, sets)
            cfg = config.replace(cfg, **{"platform.speed_kmh": float(v), "guidance.law": law.lower()})
            out.append((f"conf{n}_{law.lower()}_{v}kmh", cfg))
    return out


def run_table2(preset: str | None = None, sets: list[str] | None = None, config_file: str | None = None,
               keep_trajectories: bool = False) -> tuple[list[dict[str, Any]], list[Any]]:
    """Run the six configurations; (rows, trajectories or Nones) in the paper's order."""
    from quadsim import sim

    rows, trajs = [], []
    for (label, cfg), (v, law) in zip(table2_configs(preset, sets, config_file),
                                      [(v, law) for v in SPEEDS_KMH for law in LAWS], strict=True):
        res = sim.run(cfg, log=keep_trajectories)
        m = res.metrics
        paper_t, paper_v = PAPER_TABLE2[(v, law)]
        rows.append({
            "conf": len(rows) + 1, "label": label, "law": law, "speed_kmh": v,
            "t_final_s": m["t_final_s"], "max_speed_mps": m["max_speed_mps"], "min_miss_m": m["min_miss_m"],
            "miss_m": m["miss_m"], "energy_j": m["energy_j"], "max_rate_radps": m["max_rate_radps"],
            "status": m["status"], "sat_fraction": m["sat_fraction"], "paper_t_final_s": paper_t,
            "paper_max_speed_mps": paper_v,
        })
        trajs.append(res.traj)
    return rows, trajs


def format_table(rows: list[dict[str, Any]], preset: str) -> str:
    """A readable (markdown) table with the differences from the paper."""
    def f(v: float | None, fmt: str = ".3f") -> str:
        return "-" if v is None else format(v, fmt)

    lines = [f"Table 2, preset {preset}", "",
             "| conf | law | v_T km/h | status | t_F s | paper t_F s | diff s | max speed m/s | "
             "paper m/s | diff m/s | min miss m |",
             "|---:|:---|---:|:---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        dt = None if r["t_final_s"] is None else r["t_final_s"] - r["paper_t_final_s"]
        dv = None if r["max_speed_mps"] is None else r["max_speed_mps"] - r["paper_max_speed_mps"]
        lines.append(f"| {r['conf']} | {r['law']} | {r['speed_kmh']} | {r['status']} | {f(r['t_final_s'])} | "
                     f"{r['paper_t_final_s']:.3f} | {f(dt, '+.3f')} | {f(r['max_speed_mps'])} | "
                     f"{r['paper_max_speed_mps']:.3f} | {f(dv, '+.3f')} | {f(r['min_miss_m'], '.4f')} |")
    return "\n".join(lines) + "\n"


def run_compare(presets: list[str], sets: list[str] | None = None, config_file: str | None = None
                ) -> dict[str, Any]:
    """The six configurations under each preset: ``{"presets": [...], "rows": [...]}``, each row of
    :func:`run_table2` with its ``preset``, in preset order then the paper's."""
    rows = []
    for name in presets:
        for r in run_table2(name, sets, config_file)[0]:
            rows.append({"preset": name, **r})
    return {"presets": list(presets), "rows": rows}


def format_compare(out: dict[str, Any]) -> str:
    """The comparison as one markdown table: t_F, max speed, status and sat_fraction per preset."""
    def f(v: float | None, fmt: str = ".2f") -> str:
        return "-" if v is None else format(v, fmt)

    presets = out["presets"]
    head = "| conf | law | v_T km/h | paper t_F / v_max | " + " | ".join(
        f"{p}: t_F s / v_max m/s / status / sat" for p in presets) + " |"
    lines = [f"Table 2 under {', '.join(presets)}", "", head, "|---:|:---|---:|---:|" + "---:|" * len(presets)]
    by = {(r["preset"], r["conf"]): r for r in out["rows"]}
    for conf in range(1, 7):
        r0 = by[(presets[0], conf)]
        cells = [f"{f(by[(p, conf)]['t_final_s'])} / {f(by[(p, conf)]['max_speed_mps'], '.1f')} / "
                 f"{by[(p, conf)]['status']} / {f(by[(p, conf)]['sat_fraction'])}" for p in presets]
        lines.append(f"| {conf} | {r0['law']} | {r0['speed_kmh']} | {r0['paper_t_final_s']:.2f} / "
                     f"{r0['paper_max_speed_mps']:.1f} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
