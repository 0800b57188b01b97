"""Engine against the analytic models: fly one rotor-speed schedule in MuJoCo and in quadsim.ode.

The schedule (:func:`doublet_schedule`, docs/crosscheck.md) is open loop: hover, then a roll, a pitch
and a yaw angle doublet, each a 1-2-1 torque sequence (+A for T, -A for 2T, +A for T, T = 0.3 s) that
takes the angle to its amplitude and back to rest, staggered by 0.3 s so that they overlap, at
constant total thrust m g. The wrench is turned into rotor speeds by the mixer (Eqs. 13-16), so the
engine and the models see the same (K, 4) array of rotor speeds, held over each control step.

The engine run starts from hover at z = 2 m; on every control step it writes ctrl = b sign(Omega)
Omega^2 and sets each rotor hinge's velocity to s_j Omega_j - r (absolute spin s_j Omega_j, see
models/README.md), then calls ``mj_step``. The exact model (Newton-Euler, quaternions) must agree
with it to the engine integrator's accuracy (:data:`BOUND_POS_M`, :data:`BOUND_ATT_RAD`); the paper's
Eqs. 7-12 differ by their small-angle reading (Euler rates used as body rates), which grows with tilt.
"""

from __future__ import annotations

import math
from dataclasses import replace as dc_replace
from typing import Any

import mujoco
import numpy as np

from quadsim import _callable, engine
from quadsim import config as qconfig
from quadsim.config import Config, ConfigError
from quadsim.mixer import ctrl_from_speeds, rotor_speeds
from quadsim.model import build_model, hover_state
from quadsim.ode import ModelStates, simulate
from quadsim.params import QuadParams, SimParams

DURATION_S = 2.0  # s, length of the schedule
HOVER_S = 0.1  # s, hover before the first doublet
DOUBLET_T_S = 0.3  # s, T of each 1-2-1 torque sequence (4 T long)
STAGGER_S = 0.3  # s, delay of pitch after roll and of yaw after pitch
AMPLITUDE_DEG = 30.0  # deg, default roll and pitch amplitude; the max tilt is then 37.3 deg
YAW_FRACTION = 1.0 / 20.0  # yaw amplitude / roll amplitude (yaw: d/b = 0.02 m of lever, roll: L)
Z0_M = 2.0  # m, start height (the hover keyframe)

# Largest engine - exact-model difference accepted, per MuJoCo integrator, at dt = 1 ms over the
# documented schedule. Measured (docs/crosscheck.md): rk4 5.5e-12 m / 1.7e-13 rad (2e-11 m even when
# the doublet is scaled until the vehicle flips); euler and implicitfast 4.3e-3 m / 1.7e-3 rad (their
# first-order error; halving dt halves it). The rk4 bound leaves a factor of about 200 for other
# parameters and schedules and is still 1e5 times below the 1e-4 m the issue asks for; the first-order
# bounds leave a factor of 2.3 (position) and 2.9 (attitude). A 5 % mass error makes 0.9 m.
BOUND_POS_M = {"rk4": 1e-9, "euler": 1e-2, "implicitfast": 1e-2}
BOUND_ATT_RAD = {"rk4": 1e-10, "euler": 5e-3, "implicitfast": 5e-3}
INTEGRATOR_ORDER = {"rk4": 4, "euler": 1, "implicitfast": 1}  # global order: bound scales as dt^order


def _shape_121(t: np.ndarray, t0: float, T: float) -> np.ndarray:
    """+1 on [t0, t0+T), -1 on [t0+T, t0+3T), +1 on [t0+3T, t0+4T), else 0."""
    u = (t - t0) / T
    out = np.zeros_like(t)
    out[(u >= 0) & (u < 1)] = 1.0
    out[(u >= 1) & (u < 3)] = -1.0
    out[(u >= 3) & (u < 4)] = 1.0
    return out


def doublet_wrench(p: QuadParams, amplitude_deg: float = AMPLITUDE_DEG, dt: float = 1e-3,
                   duration_s: float = DURATION_S) -> tuple[np.ndarray, np.ndarray]:
    """The schedule's thrust (K,) N and body torque (K, 3) N m, sampled at the start of each step.

    Without damping or coupling each 1-2-1 sequence of torque J a / T^2 takes its angle from 0 to a
    at 2 T and back to 0 at rest at 4 T. Roll starts at 0.1 s, pitch at 0.4 s, yaw (a / 20) at 0.7 s.
    """
    k = int(round(duration_s / dt))
    if k < 1 or abs(k * dt - duration_s) > 1e-9:
        raise ValueError(f"duration_s = {duration_s!r}: must be a positive multiple of dt = {dt!r}")
    t = np.arange(k) * dt
    a = math.radians(amplitude_deg)
    T = DOUBLET_T_S
    torque = np.stack([
        p.jx * a / T**2 * _shape_121(t, HOVER_S, T),
        p.jy * a / T**2 * _shape_121(t, HOVER_S + STAGGER_S, T),
        p.jz * YAW_FRACTION * a / T**2 * _shape_121(t, HOVER_S + 2 * STAGGER_S, T),
    ], axis=-1)
    thrust = np.full(k, p.mass_kg * p.g)
    return thrust, torque


def doublet_schedule(p: QuadParams, amplitude_deg: float = AMPLITUDE_DEG, dt: float = 1e-3,
                     duration_s: float = DURATION_S) -> np.ndarray:
    """Rotor speeds (K, 4), rad/s, of :func:`doublet_wrench` through the mixer (actuator mode of p)."""
    thrust, torque = doublet_wrench(p, amplitude_deg, dt, duration_s)
    return rotor_speeds(thrust, torque, p)


def tilt_rad(quat: np.ndarray) -> np.ndarray:
    """Angle between body z and world z, rad, of quaternions (..., 4) wxyz."""
    q = np.asarray(quat, dtype=float)
    cz = 1.0 - 2.0 * (q[..., 1] ** 2 + q[..., 2] ** 2)
    return np.arccos(np.clip(cz, -1.0, 1.0))


def fly_engine(omega_rotor: np.ndarray, p: QuadParams, sp: SimParams, z0: float = Z0_M
               ) -> tuple[ModelStates, int]:
    """Fly a rotor-speed schedule in MuJoCo from hover at z0.

    Parameters
    ----------
    omega_rotor : (K, 4) signed rotor speeds, rad/s, one row per control step (sp.control_dt_s).
    p, sp : the vehicle and the engine settings (build_model).
    z0 : m, start height.

    Returns
    -------
    (ModelStates with K + 1 rows, the number of MuJoCo warnings raised).
    """
    m, idx = build_model(p, sp)
    d = mujoco.MjData(m)
    qpos, qvel = hover_state(m, idx, p, z0)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    mujoco.mj_forward(m, d)
    omega = np.asarray(omega_rotor, dtype=float)
    qp, qv = engine.fly_schedule(m, d, idx, ctrl_from_speeds(omega, p), omega, p.spin_sign, sp.n_substeps)
    q0, v0 = idx.qpos_root, idx.qvel_root
    t = np.arange(omega.shape[0] + 1) * sp.control_dt_s
    states = ModelStates(t, qp[:, q0 : q0 + 3].copy(), qp[:, q0 + 3 : q0 + 7].copy(), qv[:, v0 : v0 + 3].copy(),
                         qv[:, v0 + 3 : v0 + 6].copy())
    return states, engine.warnings_raised(d)


def attitude_error_rad(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) taking orientation q1 to q2, (...,) for (..., 4) wxyz quaternions.

    2 atan2(|v|, |w|) of the relative quaternion conj(q1) q2: accurate to float precision near zero,
    where 2 arccos(|q1 . q2|) (frames.quat_angle_between) cannot resolve angles below about 3e-8 rad.
    """
    q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
    w1, v1 = q1[..., :1], q1[..., 1:]
    w2, v2 = q2[..., :1], q2[..., 1:]
    w = w1[..., 0] * w2[..., 0] + np.sum(v1 * v2, axis=-1)
    v = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    return 2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))


def differences(a: ModelStates, b: ModelStates) -> tuple[float, float]:
    """(largest position difference m, largest attitude difference rad) over the common rows."""
    n = min(len(a.t), len(b.t))
    dpos = float(np.max(np.linalg.norm(a.pos_w[:n] - b.pos_w[:n], axis=-1)))
    datt = float(np.max(attitude_error_rad(a.quat[:n], b.quat[:n])))
    return dpos, datt


def bounds(sp: SimParams) -> tuple[float, float]:
    """(position m, attitude rad) bound of engine vs exact model for sp's integrator and dt.

    The bounds are stated at dt = 1 ms; for a larger step they grow as dt^order of the integrator.
    """
    scale = max(1.0, (sp.dt_s / 1e-3) ** INTEGRATOR_ORDER[sp.integrator])
    return BOUND_POS_M[sp.integrator] * scale, BOUND_ATT_RAD[sp.integrator] * scale


def parse_perturb(items: list[str] | None) -> dict[str, Any]:
    """``quad.KEY=VALUE`` items -> {key: value}; ConfigError for another section or an unknown key."""
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"--perturb {item!r}: must be quad.KEY=VALUE, e.g. quad.mass_kg=2.1")
        key, text = (s.strip() for s in item.split("=", 1))
        if not key.startswith("quad."):
            raise ConfigError(f"--perturb {key}: only quad.* keys perturb the analytic models")
        qconfig.check_key(key)
        out[key] = qconfig.parse_value(text)
    return out


def run_crosscheck(cfg: Config | None = None, perturb: dict[str, Any] | None = None,
                   amplitude_deg: float = AMPLITUDE_DEG, with_solve_ivp: bool = True) -> dict[str, Any]:
    """Fly the doublet in the engine and in both analytic models; the report as a plain dict.

    Parameters
    ----------
    cfg : the resolved config (``quad`` and ``sim`` are used); ``None`` for the defaults.
    perturb : dotted ``quad.*`` overrides applied to the analytic side only (ConfigError if invalid).
    amplitude_deg : deg, roll/pitch amplitude of the doublet.
    with_solve_ivp : also integrate the exact model with solve_ivp and report DP5 vs solve_ivp.

    Returns
    -------
    dict with ``pass`` (engine vs exact model within :func:`bounds`) and the figures of docs/crosscheck.md.

    Example
    -------
    >>> import quadsim
    >>> r = quadsim.crosscheck()
    >>> r["pass"], r["engine_vs_newton_euler_pos_m"] < 1e-9
    (True, True)
    """
    cfg = cfg or Config()
    perturb = dict(perturb or {})
    p, sp = cfg.quad, cfg.sim
    p_model = qconfig.replace(cfg, **perturb).quad if perturb else p
    dt = sp.control_dt_s
    k = round(DURATION_S / dt)
    if abs(k * dt - DURATION_S) > 1e-9:
        raise ConfigError(f"sim.control_dt_s = {dt!r}: the {DURATION_S} s crosscheck needs a step that "
                          f"divides it")
    omega = doublet_schedule(p, amplitude_deg, dt, DURATION_S)

    engine, warnings = fly_engine(omega, p, sp)
    exact = simulate("newton_euler", omega, p_model, dt, substeps=sp.n_substeps)
    paper = simulate("paper_eqs", omega, p_model, dt, substeps=sp.n_substeps)
    if p.gyro == "paper":
        engine_pg = engine
    else:
        engine_pg, w2 = fly_engine(omega, dc_replace(p, gyro="paper"), sp)
        warnings += w2

    ne_pos, ne_att = differences(engine, exact)
    pe_pos, pe_att = differences(engine, paper)
    sa_pos, sa_att = differences(engine_pg, paper)
    bound_pos, bound_att = bounds(sp)
    ok = bool(ne_pos <= bound_pos and ne_att <= bound_att and warnings == 0
              and np.all(np.isfinite(engine.pos_w)))
    report: dict[str, Any] = {
        "pass": ok,
        "duration_s": DURATION_S,
        "dt_s": sp.dt_s,
        "control_dt_s": dt,
        "integrator": sp.integrator,
        "schedule": (f"hover {HOVER_S} s, then roll, pitch and yaw 1-2-1 torque doublets "
                     f"(T = {DOUBLET_T_S} s, staggered {STAGGER_S} s) of amplitude {amplitude_deg} deg "
                     f"(yaw x {YAW_FRACTION}), "
                     f"thrust m g, from hover at z = {Z0_M} m"),
        "amplitude_deg": amplitude_deg,
        "max_tilt_deg": float(np.degrees(np.max(tilt_rad(engine.quat)))),
        "gyro": p.gyro,
        "yaw_damping": p.yaw_damping,
        "actuators": p.actuators,
        "min_rotor_speed_radps": float(np.min(omega)),
        "engine_vs_newton_euler_pos_m": ne_pos,
        "engine_vs_newton_euler_att_rad": ne_att,
        "bound_pos_m": bound_pos,
        "bound_att_rad": bound_att,
        "engine_vs_paper_eqs_pos_m": pe_pos,
        "engine_vs_paper_eqs_att_rad": pe_att,
        "engine_paper_gyro_vs_paper_eqs_pos_m": sa_pos,
        "engine_paper_gyro_vs_paper_eqs_att_rad": sa_att,
        "final_pos_m": [float(v) for v in engine.pos_w[-1]],
        "mujoco_warnings": warnings,
        "perturbed": perturb,
    }
    if with_solve_ivp:
        ref = simulate("newton_euler", omega, p_model, dt, integrator="solve_ivp")
        dp_pos, dp_att = differences(exact, ref)
        report["dp5_vs_solve_ivp_pos_m"] = dp_pos
        report["dp5_vs_solve_ivp_att_rad"] = dp_att
    return report


def format_report(r: dict[str, Any]) -> str:
    """The readable form of :func:`run_crosscheck`'s report."""
    lines = [
        f"quadsim crosscheck: {r['schedule']}",
        f"  {r['duration_s']} s at {r['dt_s'] * 1e3:g} ms, MuJoCo {r['integrator']}, gyro {r['gyro']}, "
        f"max tilt {r['max_tilt_deg']:.1f} deg",
        f"  engine vs Newton-Euler:   pos {r['engine_vs_newton_euler_pos_m']:.3e} m   "
        f"att {r['engine_vs_newton_euler_att_rad']:.3e} rad   "
        f"(bound {r['bound_pos_m']:.1e} m, {r['bound_att_rad']:.1e} rad)",
        f"  engine vs paper Eqs. 7-12: pos {r['engine_vs_paper_eqs_pos_m']:.3e} m   "
        f"att {r['engine_vs_paper_eqs_att_rad']:.3e} rad",
        f"  same, engine gyro 'paper': pos {r['engine_paper_gyro_vs_paper_eqs_pos_m']:.3e} m   "
        f"att {r['engine_paper_gyro_vs_paper_eqs_att_rad']:.3e} rad   (small-angle reading alone)",
    ]
    if "dp5_vs_solve_ivp_pos_m" in r:
        lines.append(f"  DP5 vs solve_ivp (exact):  pos {r['dp5_vs_solve_ivp_pos_m']:.3e} m   "
                     f"att {r['dp5_vs_solve_ivp_att_rad']:.3e} rad")
    if r["perturbed"]:
        lines.append("  analytic side perturbed: " + ", ".join(f"{k}={v}" for k, v in r["perturbed"].items()))
    if r["mujoco_warnings"]:
        lines.append(f"  MuJoCo warnings: {r['mujoco_warnings']}")
    lines.append("  PASS: engine and exact model agree within the bound" if r["pass"]
                 else "  FAIL: engine and exact model differ by more than the bound")
    return "\n".join(lines) + "\n"


def amplitude_for_tilt(p: QuadParams, tilt_deg: float, dt: float = 1e-3) -> float:
    """Doublet amplitude (deg) whose max tilt in the exact model of p is tilt_deg (brentq, 1e-6 deg).

    The exact model stands in for the engine here: the two agree to 1e-11 m (rk4).
    """
    from scipy.optimize import brentq

    def excess(a: float) -> float:
        s = simulate("newton_euler", doublet_schedule(p, a, dt), p, dt)
        return float(np.degrees(np.max(tilt_rad(s.quat)))) - tilt_deg

    return float(brentq(excess, 0.1, 60.0, xtol=1e-6))


def tilt_table(tilts_deg: tuple[float, ...] = (5.0, 10.0, 20.0, 30.0, 45.0, 60.0),
               p: QuadParams | None = None, sp: SimParams | None = None) -> list[dict[str, float]]:
    """Engine vs the paper's Eqs. 7-12 as the doublet is scaled to each max tilt (docs/crosscheck.md).

    For each tilt, the amplitude is found with gyro "paper" (so that the engine and Eqs. 7-8 share
    the gyroscopic sign and the difference is the small-angle reading alone); the same schedule is
    then also flown with p's own gyro setting. Returns one dict per tilt.
    """
    p = p or QuadParams()
    sp = sp or SimParams()
    dt = sp.control_dt_s
    p_pg = dc_replace(p, gyro="paper")
    rows = []
    for tilt in tilts_deg:
        a = amplitude_for_tilt(p_pg, tilt, dt)
        omega = doublet_schedule(p_pg, a, dt)
        paper = simulate("paper_eqs", omega, p, dt, substeps=sp.n_substeps)
        eng_pg, _ = fly_engine(omega, p_pg, sp)
        exact_pg = simulate("newton_euler", omega, p_pg, dt, substeps=sp.n_substeps)
        eng, _ = fly_engine(omega, p, sp)
        sa_pos, sa_att = differences(eng_pg, paper)
        pe_pos, pe_att = differences(eng, paper)
        ne_pos, ne_att = differences(eng_pg, exact_pg)
        rows.append({
            "tilt_deg": float(np.degrees(np.max(tilt_rad(eng_pg.quat)))),
            "amplitude_deg": a,
            "min_rotor_speed_radps": float(np.min(omega)),
            "small_angle_pos_m": sa_pos,
            "small_angle_att_deg": float(np.degrees(sa_att)),
            "engine_vs_newton_euler_pos_m": ne_pos,
            "gyro": p.gyro,
            "gyro_tilt_deg": float(np.degrees(np.max(tilt_rad(eng.quat)))),
            "gyro_pos_m": pe_pos,
            "gyro_att_deg": float(np.degrees(pe_att)),
        })
    return rows


def tilt_table_markdown(rows: list[dict[str, float]]) -> str:
    """The rows of :func:`tilt_table` as a markdown table."""
    g = rows[0]["gyro"] if rows else "coherent"
    head = ("| max tilt (deg) | amplitude (deg) | min Ω (rad/s) | Eqs. 7-12 pos err (m) | "
            "Eqs. 7-12 att err (deg) | engine vs exact (m) | "
            f"gyro {g}: max tilt (deg) | gyro {g}: pos err (m) | gyro {g}: att err (deg) |")
    lines = [head, "|" + "---:|" * 9]
    for r in rows:
        lines.append(f"| {r['tilt_deg']:.1f} | {r['amplitude_deg']:.2f} | {r['min_rotor_speed_radps']:.1f} | "
                     f"{r['small_angle_pos_m']:.3g} | {r['small_angle_att_deg']:.3g} | "
                     f"{r['engine_vs_newton_euler_pos_m']:.1e} | {r['gyro_tilt_deg']:.1f} | "
                     f"{r['gyro_pos_m']:.3g} | {r['gyro_att_deg']:.3g} |")
    return "\n".join(lines) + "\n"


_callable.install(__name__, run_crosscheck)  # quadsim.crosscheck(cfg) runs the check
