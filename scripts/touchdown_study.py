"""The touchdown figures of docs/touchdown.md: the x500 on a line and on the racetrack at 10, 30 and
50 km/h (still air: these runs have no random input, so one run per cell is the whole story), where on
the racetrack each touchdown happened, the deck's grip (a vehicle resting on it while it accelerates
and turns), and the tilt the x500 needs to hold the deck's pace (closed form).

    python scripts/touchdown_study.py [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from quadsim import config, scenario, sim
from quadsim.presets import PRESETS

V50 = 50.0 / 3.6
ACCEL = 2.5


def x500(**over: object) -> config.Config:
    return config.build({**PRESETS["x500"], "sim.mode": "touchdown", "sim.t_max_s": 40.0, **over})


def where_on_track(cfg: config.Config, t: float) -> str:
    """'straight' or 'turn' for the racetrack at time t."""
    pp = cfg.platform
    v = pp.speed_mps
    straight = pp.track_h_m - 2 * pp.track_rho_m
    lap = 2 * straight + 2 * pp.pi * pp.track_rho_m
    s = (v * t) % lap
    arc = pp.pi * pp.track_rho_m
    return "straight" if (s < straight or straight + arc <= s < 2 * straight + arc) else "turn"


def accelerating(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, float)
    t1 = V50 / ACCEL
    v = np.minimum(ACCEL * t, V50)
    x = np.where(t < t1, 0.5 * ACCEL * t * t, 0.5 * ACCEL * t1 * t1 + V50 * (t - t1))
    return (np.column_stack([50.0 + x, np.full_like(t, 50.0), np.full_like(t, 2.0)]),
            np.column_stack([v, np.zeros_like(t), np.zeros_like(t)]))


def slip(res: sim.RunResult) -> float:
    tr = res.traj
    d = tr.pos[:, :2] - tr.pos_T[:, :2]
    c, s = np.cos(tr.yaw_T), np.sin(tr.yaw_T)
    xy = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    return float(np.linalg.norm(xy - xy[0], axis=1).max())


def required_tilt_deg(cfg: config.Config, v_air: float, a_lat: float) -> float:
    """Tilt that holds the pace: tan(theta) = |a + K v_air / m| / g (drag along the airspeed, a at right
    angles to it, as in a turn)."""
    q = cfg.quad
    drag = q.kx * v_air / q.mass_kg
    return math.degrees(math.atan(math.hypot(drag, a_lat) / q.g))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out: dict = {"cells": [], "grip": {}, "tilt": []}
    for path in ("line", "racetrack"):
        for kmh in (10.0, 30.0, 50.0):
            cfg = x500(**{"platform.path": path, "platform.speed_kmh": kmh})
            res = sim.run(cfg, log=False)
            m = res.metrics
            cell = {"path": path, "speed_kmh": kmh, "status": res.status,
                    **{k: m[k] for k in ("t_touchdown_s", "touchdown_vz_rel_mps", "touchdown_vxy_rel_mps",
                                         "touchdown_offset_m", "touchdown_tilt_deg", "on_deck_s", "t_final_s")}}
            if path == "racetrack" and m["t_touchdown_s"] is not None:
                cell["where"] = where_on_track(cfg, m["t_touchdown_s"])
            out["cells"].append(cell)
    base = x500(**{"sim.t_max_s": 8.0, "touchdown.settle_s": 100.0})
    r = sim.ride(base, offset_m=(0.3, -0.2), platform_fn=accelerating)
    out["grip"]["line_0_to_50kmh_at_0.25g"] = {"status": r.status, "slip_m": slip(r)}
    cfg30 = x500(**{"platform.speed_kmh": 30.0, "sim.t_max_s": 12.0, "touchdown.settle_s": 100.0})
    r = sim.ride(cfg30, offset_m=(-0.2, 0.1))
    t1, t2 = scenario.racetrack_times(cfg30.platform)
    out["grip"]["racetrack_30kmh_12s"] = {"status": r.status, "slip_m": slip(r), "turn_s": [t1, t2]}
    cfg50 = x500(**{"platform.speed_kmh": 50.0, "sim.t_max_s": 12.0, "touchdown.settle_s": 100.0})
    r = sim.ride(cfg50, offset_m=(-0.2, 0.1))
    out["grip"]["racetrack_50kmh_12s"] = {"status": r.status, "slip_m": slip(r),
                                          "on_deck_s": r.metrics["on_deck_s"]}
    c = x500()
    for kmh in (10.0, 30.0, 50.0):
        v = kmh / 3.6
        for wind in (0.0, 4.0, 8.0):
            out["tilt"].append({"speed_kmh": kmh, "crosswind_mps": wind,
                                "straight_deg": required_tilt_deg(c, math.hypot(v, wind), 0.0),
                                "headwind_deg": required_tilt_deg(c, v + wind, 0.0),
                                "turn_deg": required_tilt_deg(c, v, v * v / c.platform.track_rho_m)})
    if args.json:
        json.dump(out, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    f = lambda v, fmt=".3f": "-" if v is None else format(v, fmt)  # noqa: E731
    print("| path | km/h | status | t_touchdown s | v_z rel m/s | v_xy rel m/s | offset m | tilt deg | where |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---|")
    for c_ in out["cells"]:
        print(f"| {c_['path']} | {c_['speed_kmh']:g} | {c_['status']} | {f(c_['t_touchdown_s'], '.2f')} | "
              f"{f(c_['touchdown_vz_rel_mps'])} | {f(c_['touchdown_vxy_rel_mps'])} | {f(c_['touchdown_offset_m'])} | "
              f"{f(c_['touchdown_tilt_deg'], '.1f')} | {c_.get('where', '')} |")
    print()
    for k, g in out["grip"].items():
        print(f"grip {k}: {g}")
    print()
    print("| deck km/h | wind m/s | tilt, crosswind deg | tilt, headwind deg | tilt in a 15 m turn (still air) deg |")
    print("|---:|---:|---:|---:|---:|")
    for t in out["tilt"]:
        print(f"| {t['speed_kmh']:g} | {t['crosswind_mps']:g} | {t['straight_deg']:.1f} | {t['headwind_deg']:.1f} | "
              f"{t['turn_deg']:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
