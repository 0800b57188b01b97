"""The paper's ambiguous points as config switches, and the measurement of what each one does.

``AMBIGUITIES`` lists, for each point where the paper cannot be followed literally, the config key
that selects the reading, the readings offered, and where in the paper it comes from. The
functions below run Table 2 under a set of readings and score it against the paper; they back
``scripts/fit_table2.py`` (the documented search behind the ``paper-best-fit`` preset) and the
tables of docs/paper-notes.md.
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from quadsim.params import PAPER_TABLE2


@dataclass(frozen=True)
class Ambiguity:
    key: str
    readings: tuple[Any, ...]
    where: str
    what: str


AMBIGUITIES: tuple[Ambiguity, ...] = (
    Ambiguity("platform.start_m", ((50.0, 50.0, 2.0), (50.0, 10.0, 2.0)), "Sec. 8 vs Eq. 23",
              "initial platform position: Sec. 8's (50, 50, 2) or Eq. 23's (D, H/2 - rho, z_0)"),
    Ambiguity("platform.pi", (math.pi, 3.14), "after Eq. 3", "pi = 3.14 in Eqs. 2, 24"),
    Ambiguity("guidance.los", ("coherent", "literal", "swapped"), "Eqs. 3-4, 25-26",
              "which LOS angle each BPG command uses, atan quadrant and the sign of Eq. 4"),
    Ambiguity("guidance.aero_angles", ("none", "actual", "commanded"), "Eqs. 27-31",
              "alpha, beta from no attitude, the measured one or the commanded one"),
    Ambiguity("guidance.speed_mode", ("schedule", "constant", "measured"), "Eqs. 37-38, Sec. 8",
              "v_C after the ramp: a speed schedule, a constant, or the measured speed (algebraic loop)"),
    Ambiguity("guidance.lhg_speed", ("design", "current"), "Eqs. 37-38",
              "the speed the collision triangle is built with: the design speed, or Eq. 38's current v_C"),
    Ambiguity("guidance.lhg_no_root", ("pursuit", "clamp"), "Eq. 37",
              "no real root while v_C < v_T: fly the LOS, or clamp the discriminant"),
    Ambiguity("control.feedforward", ("velocity", "none", "difference"), "Eqs. 40, 46",
              "the command derivatives: velocity only, none, or both by differences"),
    Ambiguity("control.gravity_ff", (True, False), "Sec. 8", "gravity 'ignored in design'"),
    Ambiguity("control.thrust", ("projection", "norm"), "Eqs. 13, 20-22", "u_F as u_z/(c c) or |u_p|"),
    Ambiguity("control.attitude_model", ("exact", "paper"), "Eqs. 7-9, 45-46",
              "Euler rates as body rates (paper) or the exact kinematics"),
    Ambiguity("control.limits", ("command", "state", "off"), "Sec. 8",
              "the 15 m/s and 5 rad/s limits on the commands, on the state, or nowhere"),
    Ambiguity("control.antiwindup", (True, False), "Eq. 40 (ours)", "integrator hold while saturated"),
    Ambiguity("quad.gyro", ("coherent", "paper", "off"), "Eqs. 7-9",
              "rotor spin directions: consistent with Eq. 9's reaction torque, or Eqs. 7-8's sign"),
    Ambiguity("quad.yaw_damping", ("defs", "eq9"), "Eq. 9 vs the definitions after Eq. 22",
              "yaw damping c_psi = L K_psi / J_z (definitions) or K_psi / J_z (Eq. 9)"),
    Ambiguity("guidance.startup", ("velocity_ramp", "none"), "Sec. 8",
              "the 'ramp-type' start: v_C raised from 0 to v_pe over t_e, or no ramp"),
    Ambiguity("quad.actuators", ("ideal", "physical"), "Eqs. 13-16", "Omega^2 < 0 kept or clipped"),
    Ambiguity("disturbance.enabled", (True, False), "Sec. 8", "the random disturbances"),
    Ambiguity("disturbance.hold_s", (0.001, 0.1), "Sec. 8",
              "how long each random sample is held: every step, or Simulink's 0.1 s default"),
    Ambiguity("disturbance.distribution", ("uniform", "normal", "bang"), "Sec. 8",
              "distribution of the disturbances ('maximum amplitudes' only are given)"),
)


def _table(overrides: dict[str, Any]) -> list[dict[str, Any]]:
    from quadsim.table2 import run_table2

    sets = [f"{k}={json.dumps(list(v) if isinstance(v, tuple) else v)}" for k, v in overrides.items()]
    rows, _ = run_table2("coherent", sets)
    return rows


def score(rows: list[dict[str, Any]]) -> float:
    """Mean relative error of t_F and max speed against Table 2; a run not captured counts as 100 %."""
    total = 0.0
    for r in rows:
        pt, pv = PAPER_TABLE2[(r["speed_kmh"], r["law"])]
        if r["status"] != "captured" or r["t_final_s"] is None:
            total += 1.0 + 1.0
            continue
        total += min(1.0, abs(r["t_final_s"] - pt) / pt) + min(1.0, abs((r["max_speed_mps"] or 0) - pv) / pv)
    return total / (2 * len(rows))


def evaluate(overrides: dict[str, Any]) -> dict[str, Any]:
    rows = _table(overrides)
    return {"overrides": overrides, "score": score(rows), "rows": rows}


def evaluate_many(list_of_overrides: list[dict[str, Any]], workers: int = 2) -> list[dict[str, Any]]:
    if workers <= 1:
        return [evaluate(o) for o in list_of_overrides]
    with ProcessPoolExecutor(max_workers=workers) as ex:
        return list(ex.map(evaluate, list_of_overrides))


def one_at_a_time(base: dict[str, Any], workers: int = 2) -> list[dict[str, Any]]:
    """Table 2 under ``base`` and under each single switch changed from it."""
    jobs = [dict(base)]
    for a in AMBIGUITIES:
        for r in a.readings:
            cur = base.get(a.key, a.readings[0])
            if r != cur:
                jobs.append({**base, a.key: r})
    return evaluate_many(jobs, workers)


def coordinate_search(start: dict[str, Any], passes: int = 3, workers: int = 2,
                      log: Any = None) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Greedy coordinate descent over the switches, minimising :func:`score`."""
    best = dict(start)
    best_eval = evaluate(best)
    history = [best_eval]
    for _ in range(passes):
        improved = False
        for a in AMBIGUITIES:
            cands = [{**best, a.key: r} for r in a.readings if r != best.get(a.key, a.readings[0])]
            evals = evaluate_many(cands, workers)
            history.extend(evals)
            for e in evals:
                if e["score"] < best_eval["score"] - 1e-9:
                    best, best_eval, improved = dict(e["overrides"]), e, True
            if log:
                log(f"{a.key}: best score {best_eval['score']:.4f}")
        if not improved:
            break
    return best, history


def _cell(r: dict[str, Any]) -> str:
    if r["status"] != "captured":
        return f"{r['status']} ({r['max_speed_mps']:.3g})"
    return f"{r['t_final_s']:.2f} / {r['max_speed_mps']:.1f}"


def markdown_table(evals: list[dict[str, Any]], base: dict[str, Any], labels: list[str] | None = None) -> str:
    """One row per evaluated Table 2: the switch changed from ``base``, the score, t_F / v_max per conf."""
    head = ("| change from the base | score | " + " | ".join(
        f"{law} {v}" for v in (10, 20, 30) for law in ("BPG", "LHG")) + " |")
    lines = [head, "|:---|---:|" + "---:|" * 6]
    paper = " | ".join(f"{PAPER_TABLE2[(v, law)][0]:.2f} / {PAPER_TABLE2[(v, law)][1]:.1f}"
                       for v in (10, 20, 30) for law in ("BPG", "LHG"))
    lines.append(f"| **paper (Table 2)** | 0 | {paper} |")
    for n, e in enumerate(evals):
        diff = {k: v for k, v in e["overrides"].items() if base.get(k, "__unset__") != v}
        label = ", ".join(f"`{k} = {json.dumps(v)}`" for k, v in diff.items()) or "**base**"
        if labels:
            label = labels[n]
        by = {(r["speed_kmh"], r["law"]): r for r in e["rows"]}
        cells = " | ".join(_cell(by[(v, law)]) for v in (10, 20, 30) for law in ("BPG", "LHG"))
        lines.append(f"| {label} | {e['score']:.3f} | {cells} |")
    return "\n".join(lines) + "\n"
