"""The per-control-step kernel: platform, guidance, control and mixer over ``(N, ...)`` arrays.

:func:`control_step` is the one implementation of the closed loop. It reads the state of N runs from
engine-layout arrays (``qpos``, ``qvel``), writes what the engine needs for the next step (``ctrl``,
rotor hinge speeds in ``qvel``, the platform's mocap pose, the disturbance in ``xfrc_applied``), and
keeps each run's controller state and metrics in a row of ``S``. The same compiled function serves a
single MjData (N = 1, arrays viewed as (1, ...)), a ``mujoco.batch.Batch`` (its live ``(nsim, ...)``
arrays) and the analytic backend (its own arrays in the same layout).

Parameters are packed once per run into a row of ``P`` (:func:`pack`), so runs in one batch may have
different laws, speeds, gains or readings. Runs whose status is not RUNNING are skipped.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadsim import control as ctl
from quadsim import frames, guidance, mixer, scenario
from quadsim.config import Config
from quadsim.params import LoopGains

# ---- status codes (the Log's exit status) ------------------------------------------------------
RUNNING, CAPTURED, TIMEOUT, DIVERGED = 0, 1, 2, 3
STATUS_NAMES = {RUNNING: "running", CAPTURED: "captured", TIMEOUT: "timeout", DIVERGED: "diverged"}

# ---- layout of P (one row per run) -------------------------------------------------------------
P_M = 0
P_L = 1
P_B = 2
P_DRAG = 3
P_JX = 4
P_JY = 5
P_JZ = 6
P_JV = 7
P_KX = 8
P_KY = 9
P_KZ = 10
P_CPHI = 11
P_CTH = 12
P_CPSI = 13
P_G = 14
P_PHYS = 15
P_OMAX2 = 16
P_SP1 = 17
P_SP2 = 18
P_SP3 = 19
P_SP4 = 20
P_KPP = 21
P_KPI = 22
P_KSP = 23
P_KSD = 24
P_AW = 25
P_GFF = 26
P_THRUST = 27
P_FF = 28
P_ATT = 29
P_LIMITS = 30
P_VLIM = 31
P_RLIM = 32
P_TILT = 33
P_LAW = 34
P_PNG = 35
P_LOS = 36
P_AERO = 37
P_SPMODE = 38
P_SPEED = 39
P_ACCEL = 40
P_NOROOT = 41
P_STARTUP = 42
P_VPE = 43
P_TE = 44
P_DT = 45
P_TMAX = 46
P_CAPTURE = 47
P_DIVERGE = 48
P_HOLD = 49
P_LHGSPD = 50
P_PL = 51
NP = P_PL + scenario.PL_SIZE

# ---- layout of S (one row per run) -------------------------------------------------------------
S_K = 0
S_STATUS = 1
S_NCTRL = 2
S_INTX = 3
S_INTY = 4
S_INTZ = 5
S_VCPX = 6
S_VCPY = 7
S_VCPZ = 8
S_APHI = 9
S_ATH = 10
S_APSI = 11
S_DPHI = 12
S_DTH = 13
S_DPSI = 14
S_PNX = 15
S_PNY = 16
S_PNZ = 17
S_VC = 18
S_OM1 = 19
S_OM2 = 20
S_OM3 = 21
S_OM4 = 22
S_TFINAL = 23
S_MISS = 24
S_MINMISS = 25
S_MAXSPEED = 26
S_MAXRATE = 27
S_OMIN = 28
S_OMAX = 29
S_ENERGY = 30
NS = 31

# ---- layout of I (model indices, shared by all runs) -------------------------------------------
I_QPOS, I_QVEL, I_QVR1, I_QPR1, I_MOCAP, I_BODY = 0, 1, 2, 6, 10, 11
NI = 12

THRUST_CODES = {"norm": 0, "projection": 1}
FF_CODES = {"none": 0, "velocity": 1, "difference": 2}
ATT_CODES = {"exact": 0, "paper": 1}
LIMIT_CODES = {"command": 0, "state": 1, "off": 2}
SPEED_CODES = {"schedule": 0, "constant": 1, "measured": 2}
STARTUP_CODES = {"velocity_ramp": 0, "none": 1}

NCOL = 39  # quadsim.log.CSV_COLUMNS


def pack(cfg: Config) -> np.ndarray:
    """One run's parameter row (NP,) for the kernels."""
    from quadsim.disturbance import hold_steps

    q, c, gd, sp = cfg.quad, cfg.control, cfg.guidance, cfg.sim
    p = np.zeros(NP)
    vals = {
        "M": q.mass_kg, "L": q.arm_m, "B": q.b, "DRAG": q.d, "JX": q.jx, "JY": q.jy, "JZ": q.jz,
        "JV": q.jv, "KX": q.kx, "KY": q.ky, "KZ": q.kz, "G": q.g,
        "PHYS": 1.0 if q.actuators == "physical" else 0.0, "OMAX2": q.omega_max_radps**2,
        "KPP": LoopGains.pi_from_bandwidth(c.omega_p, c.zeta_p).kp,
        "KPI": LoopGains.pi_from_bandwidth(c.omega_p, c.zeta_p).ki_or_kd,
        "KSP": LoopGains.pd_from_bandwidth(c.omega_s, c.zeta_s).kp,
        "KSD": LoopGains.pd_from_bandwidth(c.omega_s, c.zeta_s).ki_or_kd,
        "AW": 1.0 if c.antiwindup else 0.0, "GFF": 1.0 if c.gravity_ff else 0.0, "THRUST": THRUST_CODES[c.thrust],
        "FF": FF_CODES[c.feedforward], "ATT": ATT_CODES[c.attitude_model],
        "LIMITS": LIMIT_CODES[c.limits], "VLIM": c.vel_limit_mps, "RLIM": c.rate_limit_radps,
        "TILT": math.radians(c.tilt_max_deg),
        "LAW": guidance.LAW_CODES[gd.law], "PNG": gd.pn_gain, "LOS": guidance.LOS_CODES[gd.los],
        "AERO": guidance.AERO_CODES[gd.aero_angles], "SPMODE": SPEED_CODES[gd.speed_mode],
        "SPEED": gd.speed_mps, "ACCEL": gd.accel_mps2, "NOROOT": guidance.NO_ROOT_CODES[gd.lhg_no_root],
        "STARTUP": STARTUP_CODES[gd.startup], "VPE": gd.v_pe_mps, "TE": gd.t_e_s,
        "DT": sp.control_dt_s, "TMAX": sp.t_max_s, "CAPTURE": sp.capture_m, "DIVERGE": sp.divergence_m,
        "HOLD": float(hold_steps(cfg.disturbance, sp.control_dt_s)),
        "LHGSPD": 1.0 if gd.lhg_speed == "design" else 0.0,
    }
    for k, v in vals.items():
        p[globals()[f"P_{k}"]] = v
    p[P_CPHI], p[P_CTH], p[P_CPSI] = q.rot_damping
    p[P_SP1 : P_SP1 + 4] = q.spin_sign
    p[P_PL:] = scenario.platform_vector(cfg.platform)
    return p


def initial_state(n: int) -> np.ndarray:
    """S rows of runs that have not started."""
    s = np.zeros((n, NS))
    s[:, S_MINMISS] = np.inf
    s[:, S_OMIN] = np.inf
    s[:, S_OMAX] = -np.inf
    s[:, S_TFINAL] = np.nan
    s[:, S_MISS] = np.nan
    return s


def model_indices(idx) -> np.ndarray:  # noqa: ANN001 - quadsim.model.ModelIndex
    """The I vector of a ModelIndex."""
    a = np.zeros(NI, dtype=np.int64)
    a[I_QPOS], a[I_QVEL] = idx.qpos_root, idx.qvel_root
    a[I_QVR1 : I_QVR1 + 4] = idx.qvel_rotor
    a[I_QPR1 : I_QPR1 + 4] = idx.qpos_rotor
    a[I_MOCAP], a[I_BODY] = idx.mocap_platform, idx.body_quad
    return a


@njit(cache=True)
def _speed_cmd(P: np.ndarray, t: float, speed: float) -> float:
    """v_C of Eqs. 37-38 at time t: the Sec. 8 ramp, then the configured reading."""
    vpe, te = P[P_VPE], P[P_TE]
    tt = t + P[P_DT]  # the command acts over [t, t + dt]
    t0 = 0.0
    if P[P_STARTUP] == 0.0:
        if tt < te:
            return vpe * tt / te
        t0 = te
    mode = P[P_SPMODE]
    if mode == 0.0:
        return min(P[P_SPEED], vpe + P[P_ACCEL] * (tt - t0))
    if mode == 1.0:
        return P[P_SPEED]
    return max(speed, vpe)


_NO_TABLE = np.zeros((1, 1, 7))


@njit(cache=True)
def control_step(P, S, qpos, qvel, ctrl, mocap_pos, mocap_quat, xfrc, dist, I, do_log, logbuf):
    """Advance every RUNNING run by one control decision at its time t = K dt.

    Reads the engine state of each run, records metrics (and a log row when ``do_log``), ends runs
    that are captured, timed out or diverged, and otherwise writes ctrl, rotor hinge speeds, the
    platform's mocap pose and the disturbance for the next control period. Returns the number of
    runs still RUNNING. Arrays: P (N, NP), S (N, NS), qpos (N, nq), qvel (N, nv), ctrl (N, nu),
    mocap_pos (N, nmocap, 3), mocap_quat (N, nmocap, 4), xfrc (N, nbody, 6), dist (N, nch, 6) the
    disturbance ring read at ``(K // hold) % nch``, I (NI,) model indices, logbuf (N, T, NCOL).
    """
    return control_step_table(P, S, qpos, qvel, ctrl, mocap_pos, mocap_quat, xfrc, dist, I, do_log, logbuf,
                              _NO_TABLE)


@njit(cache=True)
def control_step_table(P, S, qpos, qvel, ctrl, mocap_pos, mocap_quat, xfrc, dist, I, do_log, logbuf, ptab):
    """:func:`control_step` with a tabulated platform path for runs whose path code is "table".

    ptab (N or 1, K, 7): (x, y, z, vx, vy, vz, yaw) of point T at control step k (quadsim.scenario.tabulate).
    """
    n_run = 0
    nch = dist.shape[1]
    om = np.empty(4)
    for i in range(P.shape[0]):
        if S[i, S_STATUS] != RUNNING:
            continue
        p = P[i]
        k = int(S[i, S_K])
        dt = p[P_DT]
        t = k * dt
        qa, va = I[I_QPOS], I[I_QVEL]
        if p[P_LIMITS] == 1.0:  # the Sec. 8 limits read as limits on the state
            for j in range(3):
                qvel[i, va + j] = max(-p[P_VLIM], min(p[P_VLIM], qvel[i, va + j]))
                qvel[i, va + 3 + j] = max(-p[P_RLIM], min(p[P_RLIM], qvel[i, va + 3 + j]))
        x, y, z = qpos[i, qa], qpos[i, qa + 1], qpos[i, qa + 2]
        qw, qx, qy, qz = qpos[i, qa + 3], qpos[i, qa + 4], qpos[i, qa + 5], qpos[i, qa + 6]
        qn = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        vx, vy, vz = qvel[i, va], qvel[i, va + 1], qvel[i, va + 2]
        wp, wq, wr = qvel[i, va + 3], qvel[i, va + 4], qvel[i, va + 5]
        if p[P_PL + scenario.PL_PATH] == 4.0:
            row_t = ptab[0 if ptab.shape[0] == 1 else i, min(k, ptab.shape[1] - 1)]
            xt, yt, zt, vtx, vty, vtz, yawt = row_t[0], row_t[1], row_t[2], row_t[3], row_t[4], row_t[5], row_t[6]
        else:
            xt, yt, zt, vtx, vty, vtz, yawt = scenario.platform_s(t, p[P_PL:])
        rx, ry, rz = xt - x, yt - y, zt - z
        miss = math.sqrt(rx * rx + ry * ry + rz * rz)
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        rate = math.sqrt(wp * wp + wq * wq + wr * wr)
        status = RUNNING
        finite = math.isfinite(x + y + z + vx + vy + vz + wp + wq + wr + qn) and qn > 0.0
        if not finite or math.sqrt(x * x + y * y + z * z) > p[P_DIVERGE]:
            status = DIVERGED
        else:
            qw, qx, qy, qz = qw / qn, qx / qn, qy / qn, qz / qn
            S[i, S_MINMISS] = min(S[i, S_MINMISS], miss)
            S[i, S_MAXSPEED] = max(S[i, S_MAXSPEED], speed)
            S[i, S_MAXRATE] = max(S[i, S_MAXRATE], rate)
            if miss < p[P_CAPTURE]:
                status = CAPTURED
            elif t >= p[P_TMAX] - 1e-9 * dt:
                status = TIMEOUT
        phi, theta, psi, sphi, cphi, sth, cth = frames.euler321_sc_from_quat_s(qw, qx, qy, qz)

        vcx = vcy = vcz = math.nan
        ix = iy = iz = math.nan
        for j in range(4):
            om[j] = S[i, S_OM1 + j]
        if status == RUNNING:
            # ---- guidance -------------------------------------------------------------------
            v_c = _speed_cmd(p, t, speed)
            S[i, S_VC] = v_c
            law = p[P_LAW]
            if law == 0.0:
                vcx, vcy, vcz = guidance.bpg_s(rx, ry, rz, vx, vy, vz, phi, theta, psi, v_c,
                                               int(p[P_LOS]), int(p[P_AERO]))
            elif law == 1.0:
                v_tri = max(v_c, p[P_SPEED]) if p[P_LHGSPD] == 1.0 else v_c
                vcx, vcy, vcz, tgo = guidance.lhg_s(-rx, -ry, -rz, vtx, vty, vtz, v_tri, p[P_LOS] == 0.0,
                                                    int(p[P_NOROOT]))
                if v_tri != v_c:  # the triangle's direction, flown at the current speed (Eq. 38)
                    vcx, vcy, vcz = vcx * v_c / v_tri, vcy * v_c / v_tri, vcz * v_c / v_tri
                ix, iy, iz = xt + vtx * tgo, yt + vty * tgo, zt + vtz * tgo
            else:
                if S[i, S_NCTRL] == 0.0:
                    ux, uy, uz = rx / miss, ry / miss, rz / miss
                else:
                    ux, uy, uz = guidance.pn_s(rx, ry, rz, vtx - vx, vty - vy, vtz - vz, S[i, S_PNX],
                                               S[i, S_PNY], S[i, S_PNZ], p[P_PNG], dt)
                S[i, S_PNX], S[i, S_PNY], S[i, S_PNZ] = ux, uy, uz
                vcx, vcy, vcz = v_c * ux, v_c * uy, v_c * uz
            if p[P_LIMITS] == 0.0:
                lim = p[P_VLIM]
                vcx, vcy, vcz = max(-lim, min(lim, vcx)), max(-lim, min(lim, vcy)), max(-lim, min(lim, vcz))

            # ---- primary loop, Eq. 40 -----------------------------------------------------------
            first = S[i, S_NCTRL] == 0.0
            ffx = ffy = ffz = 0.0
            if p[P_FF] >= 1.0 and not first:
                ffx = (vcx - S[i, S_VCPX]) / dt
                ffy = (vcy - S[i, S_VCPY]) / dt
                ffz = (vcz - S[i, S_VCPZ]) / dt
            m = p[P_M]
            upx, upy, upz = ctl.velocity_pi_s(vx, vy, vz, vcx, vcy, vcz, S[i, S_INTX], S[i, S_INTY],
                                              S[i, S_INTZ], ffx, ffy, ffz, p[P_KPP], p[P_KPI],
                                              p[P_KX] / m, p[P_KY] / m, p[P_KZ] / m, p[P_G] * p[P_GFF])
            phi_d, theta_d, unorm = ctl.attitude_from_thrust_s(upx, upy, upz, 0.0, 10.0)
            tilt = p[P_TILT]
            saturated = abs(phi_d) > tilt or abs(theta_d) > tilt
            phi_d, theta_d = max(-tilt, min(tilt, phi_d)), max(-tilt, min(tilt, theta_d))
            psi_d = 0.0
            if p[P_THRUST] == 0.0:
                u_f = unorm
            else:
                den = cphi * cth
                u_f = upz / den if abs(den) > 1e-3 else upz / math.copysign(1e-3, den)
            thrust = m * u_f

            # ---- secondary loop, Eqs. 45-46 ----------------------------------------------------
            dphi_d = dth_d = dpsi_d = 0.0
            aphi = ath = apsi = 0.0
            if p[P_FF] == 2.0 and not first:
                dphi_d = (phi_d - S[i, S_APHI]) / dt
                dth_d = (theta_d - S[i, S_ATH]) / dt
                dpsi_d = ctl.wrap_s(psi_d - S[i, S_APSI]) / dt
                if S[i, S_NCTRL] >= 2.0:
                    aphi = (dphi_d - S[i, S_DPHI]) / dt
                    ath = (dth_d - S[i, S_DTH]) / dt
                    apsi = (dpsi_d - S[i, S_DPSI]) / dt
            if p[P_ATT] == 1.0:
                ephi_r, eth_r, epsi_r = wp, wq, wr  # the paper: Euler rates taken as body rates
            else:
                ephi_r, eth_r, epsi_r = frames.euler_rates_sc_s(sphi, cphi, cth, sth, wp, wq, wr)
            # PD of Eq. 46 written as K_sd (rate_d - rate), rate_d = (K_sp / K_sd) e_s + x_sd_dot, so
            # that the 5 rad/s limit can act on the commanded rate ("command" reading).
            kp, kd = p[P_KSP], p[P_KSD]
            rphi = kp / kd * (phi_d - phi) + dphi_d
            rth = kp / kd * (theta_d - theta) + dth_d
            rpsi = kp / kd * ctl.wrap_s(psi_d - psi) + dpsi_d
            if p[P_LIMITS] == 0.0:
                lim = p[P_RLIM]
                saturated = saturated or abs(rphi) > lim or abs(rth) > lim
                rphi, rth, rpsi = max(-lim, min(lim, rphi)), max(-lim, min(lim, rth)), max(-lim, min(lim, rpsi))
            # Eq. 40's integral, advanced after u_p was formed; with anti-windup the horizontal
            # components hold while the attitude loop cannot follow (tilt or rate limit active).
            if not (saturated and p[P_AW] == 1.0):
                S[i, S_INTX] += (vcx - vx) * dt
                S[i, S_INTY] += (vcy - vy) * dt
            S[i, S_INTZ] += (vcz - vz) * dt
            ax = aphi + kd * (rphi - ephi_r)
            ay = ath + kd * (rth - eth_r)
            az = apsi + kd * (rpsi - epsi_r)
            jx, jy, jz, jv = p[P_JX], p[P_JY], p[P_JZ], p[P_JV]
            if p[P_ATT] == 1.0:
                omega_e = om[0] - om[1] + om[2] - om[3]
                tx, ty, tz = ctl.torque_paper_s(ax, ay, az, ephi_r, eth_r, epsi_r, omega_e, jx, jy, jz, jv,
                                                p[P_CPHI], p[P_CTH], p[P_CPSI])
            else:
                h = jv * (p[P_SP1] * om[0] + p[P_SP2] * om[1] + p[P_SP3] * om[2] + p[P_SP4] * om[3])
                tx, ty, tz = ctl.torque_exact_sc_s(ax, ay, az, sphi, cphi, sth, cth, ephi_r, eth_r, epsi_r,
                                                   wp, wq, wr, h, jx, jy, jz, p[P_CPHI], p[P_CTH], p[P_CPSI])

            # ---- mixer, Eqs. 13-16 inverted -----------------------------------------------------
            w = mixer.invert_s(thrust, tx, ty, tz, p[P_B], p[P_DRAG], p[P_L])
            phys = p[P_PHYS] == 1.0
            for j in range(4):
                wj = mixer.limit_sq_s(w[j], phys, p[P_OMAX2])
                ctrl[i, j] = p[P_B] * wj
                om[j] = mixer.signed_sqrt_s(wj)
                qvel[i, I[I_QVR1 + j]] = p[P_SP1 + j] * om[j] - wr
                S[i, S_OM1 + j] = om[j]
                S[i, S_OMIN] = min(S[i, S_OMIN], om[j])
                S[i, S_OMAX] = max(S[i, S_OMAX], om[j])
                S[i, S_ENERGY] += p[P_DRAG] * abs(om[j]) ** 3 * dt

            # ---- platform pose and disturbance for the coming period ----------------------------
            mo = I[I_MOCAP]
            mocap_pos[i, mo, 0], mocap_pos[i, mo, 1], mocap_pos[i, mo, 2] = xt, yt, zt
            mocap_quat[i, mo, 0], mocap_quat[i, mo, 1] = math.cos(0.5 * yawt), 0.0
            mocap_quat[i, mo, 2], mocap_quat[i, mo, 3] = 0.0, math.sin(0.5 * yawt)
            sidx = (k // int(p[P_HOLD])) % nch
            bq = I[I_BODY]
            fx, fy, fz = dist[i, sidx, 0], dist[i, sidx, 1], dist[i, sidx, 2]
            twx, twy, twz = frames.rotate_s(qw, qx, qy, qz, dist[i, sidx, 3], dist[i, sidx, 4], dist[i, sidx, 5])
            xfrc[i, bq, 0], xfrc[i, bq, 1], xfrc[i, bq, 2] = fx, fy, fz
            xfrc[i, bq, 3], xfrc[i, bq, 4], xfrc[i, bq, 5] = twx, twy, twz

            S[i, S_VCPX], S[i, S_VCPY], S[i, S_VCPZ] = vcx, vcy, vcz
            S[i, S_APHI], S[i, S_ATH], S[i, S_APSI] = phi_d, theta_d, psi_d
            S[i, S_DPHI], S[i, S_DTH], S[i, S_DPSI] = dphi_d, dth_d, dpsi_d
            S[i, S_NCTRL] += 1.0
            S[i, S_K] = k + 1
            n_run += 1
        else:
            S[i, S_STATUS] = status
            S[i, S_TFINAL] = t
            S[i, S_MISS] = miss
            for j in range(4):
                om[j] = math.nan

        if do_log and k < logbuf.shape[1]:
            row = logbuf[i, k]
            row[0] = t
            row[1], row[2], row[3] = x, y, z
            row[4], row[5], row[6] = vx, vy, vz
            row[7], row[8], row[9] = phi, theta, psi
            row[10], row[11], row[12] = xt, yt, zt
            for j in range(4):
                row[13 + j] = om[j]
            row[17], row[18], row[19], row[20] = qw, qx, qy, qz
            row[21], row[22], row[23] = wp, wq, wr
            row[24], row[25], row[26] = vtx, vty, vtz
            row[27] = yawt
            row[28], row[29], row[30] = vcx, vcy, vcz
            row[31], row[32], row[33] = ix, iy, iz
            row[34] = miss
            for j in range(4):
                row[35 + j] = qpos[i, I[I_QPR1 + j]]
    return n_run


def log_rows_needed(cfg: Config) -> int:
    """Rows of a full log: one per control step from t = 0 to t_max inclusive."""
    return int(math.ceil(cfg.sim.t_max_s / cfg.sim.control_dt_s - 1e-9)) + 1
