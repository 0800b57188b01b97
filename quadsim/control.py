"""The two-stage controller of Section 7, as scalar numba kernels plus NumPy wrappers.

Primary (outer) loop, Eqs. 39-44: a computed-torque PI law on the world-frame velocity,

    u_p = x_pd_dot + C_p x_p + K_pp e_p + K_pi int(e_p) dt  [+ g e_z when gravity is compensated],

with K_pp = 2 zeta_p omega_p and K_pi = omega_p^2, so that the error obeys Eq. 42. The thrust
vector u_p gives the thrust u_F and the desired roll and pitch (yaw held at psi_d = 0, Sec. 7).

Secondary (inner) loop, Eqs. 45-50: a computed-torque PD law on the Euler angles,

    u_s = x_sd_ddot - b_s + K_sp e_s + K_sd e_s_dot,   K_sp = omega_s^2, K_sd = 2 zeta_s omega_s.

``paper`` attitude model: b_s of Eq. 45 (Euler rates taken as body rates, the paper's gyro sign) and
torque J u_s. ``exact``: the desired Euler accelerations are mapped through the exact 3-2-1 kinematics
and the rigid-body equations (with the plant's own gyro sign) to the body torque. Controller state
(the integral of e_p and the previous commands used for the feed-forward differences) is explicit:
it goes in and comes out.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadsim.params import LoopGains


@njit(cache=True, inline="always")
def velocity_pi_s(vx: float, vy: float, vz: float, cx: float, cy: float, cz: float,
                  ix: float, iy: float, iz: float, ffx: float, ffy: float, ffz: float,
                  kpp: float, kpi: float, dampx: float, dampy: float, dampz: float, g_ff: float
                  ) -> tuple[float, float, float]:
    """Eq. 40: u_p (m/s^2, world) from velocity v, command c, integral i of e_p, feed-forward ff.

    damp* are the C_p diagonal (K/m, 1/s); g_ff is g when gravity is compensated, else 0.
    """
    ux = ffx + dampx * vx + kpp * (cx - vx) + kpi * ix
    uy = ffy + dampy * vy + kpp * (cy - vy) + kpi * iy
    uz = ffz + dampz * vz + kpp * (cz - vz) + kpi * iz + g_ff
    return ux, uy, uz


@njit(cache=True, inline="always")
def attitude_from_thrust_s(ux: float, uy: float, uz: float, psi_d: float, tilt_max: float
                           ) -> tuple[float, float, float]:
    """Desired (phi_d, theta_d) and |u_p| from the thrust vector (Eqs. 17-22 inverted, psi = psi_d)."""
    n = math.sqrt(ux * ux + uy * uy + uz * uz)
    if n < 1e-12:
        return 0.0, 0.0, 0.0
    c, s = (1.0, 0.0) if psi_d == 0.0 else (math.cos(psi_d), math.sin(psi_d))
    a1 = c * ux + s * uy  # s(theta) c(phi) u_F
    a2 = s * ux - c * uy  # s(phi) u_F
    phi = math.asin(max(-1.0, min(1.0, a2 / n)))
    theta = math.atan2(a1, uz)
    phi = max(-tilt_max, min(tilt_max, phi))
    theta = max(-tilt_max, min(tilt_max, theta))
    return phi, theta, n


@njit(cache=True, inline="always")
def wrap_s(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit(cache=True, inline="always")
def torque_paper_s(ax: float, ay: float, az: float, dphi: float, dth: float, dpsi: float,
                   omega_e: float, jx: float, jy: float, jz: float, jv: float,
                   cphi: float, cth: float, cpsi: float) -> tuple[float, float, float]:
    """Eqs. 45-46: body torque J (u_s) for desired Euler accelerations a = x_sd_ddot + PD terms.

    u_s = a - b_s with b_s of Eq. 45 (Euler rates as body rates, the paper's gyro sign); c* are the
    damping torque coefficients (N m s), so c_phi of the paper is cphi / J_x.
    """
    b1 = -cphi / jx * dphi + ((jy - jz) / jx * dpsi + jv / jx * omega_e) * dth
    b2 = -cth / jy * dth + ((jz - jx) / jy * dpsi - jv / jy * omega_e) * dphi
    b3 = -cpsi / jz * dpsi + (jx - jy) / jz * dth * dphi
    return jx * (ax - b1), jy * (ay - b2), jz * (az - b3)


@njit(cache=True, inline="always")
def torque_exact_s(ax: float, ay: float, az: float, phi: float, theta: float,
                   dphi: float, dth: float, dpsi: float, p: float, q: float, r: float, h: float,
                   jx: float, jy: float, jz: float, cphi: float, cth: float, cpsi: float
                   ) -> tuple[float, float, float]:
    """Body torque (N m) that gives the Euler accelerations a (rad/s^2) on the exact rigid body.

    omega_dot = E(eta) eta_ddot + E_dot eta_dot (3-2-1 kinematics), then
    tau = J omega_dot + omega x (J omega + h e_z) + c omega, with h the rotors' angular momentum (N m s).
    """
    return torque_exact_sc_s(ax, ay, az, math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta),
                             dphi, dth, dpsi, p, q, r, h, jx, jy, jz, cphi, cth, cpsi)


@njit(cache=True, inline="always")
def torque_exact_sc_s(ax: float, ay: float, az: float, sph: float, cph: float, sth: float, cth_: float,
                      dphi: float, dth: float, dpsi: float, p: float, q: float, r: float, h: float,
                      jx: float, jy: float, jz: float, cphi: float, cth: float, cpsi: float
                      ) -> tuple[float, float, float]:
    """:func:`torque_exact_s` from the sines and cosines of phi and theta."""
    pd = ax - az * sth - dpsi * dth * cth_
    qd = (ay * cph - dth * dphi * sph + az * cth_ * sph - dpsi * dth * sth * sph
          + dpsi * dphi * cth_ * cph)
    rd = (-ay * sph - dth * dphi * cph + az * cth_ * cph - dpsi * dth * sth * cph
          - dpsi * dphi * cth_ * sph)
    hx, hy, hz = jx * p, jy * q, jz * r + h
    tx = jx * pd + (q * hz - r * hy) + cphi * p
    ty = jy * qd + (r * hx - p * hz) + cth * q
    tz = jz * rd + (p * hy - q * hx) + cpsi * r
    return tx, ty, tz


# ---- NumPy wrappers (tests) --------------------------------------------------------------------


@njit(cache=True)
def _velocity_pi_many(v, c, integ, ff, damp, kpp, kpi, g_ff, out):
    for i in range(v.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = velocity_pi_s(
            v[i, 0], v[i, 1], v[i, 2], c[i, 0], c[i, 1], c[i, 2], integ[i, 0], integ[i, 1], integ[i, 2],
            ff[i, 0], ff[i, 1], ff[i, 2], kpp, kpi, damp[0], damp[1], damp[2], g_ff)


def velocity_pi(gains: LoopGains, integral: np.ndarray, v: np.ndarray, v_cmd: np.ndarray, dt: float,
                damping: np.ndarray | None = None, feedforward: np.ndarray | None = None,
                g_ff: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """One step of the PI velocity law, Eq. 40, over (N, 3) arrays (the compiled loop's kernel).

    Returns (u_p (N, 3) m/s^2, the new integral (N, 3) m). The integral is advanced after u_p is
    formed (forward Euler), as the compiled loop does.
    """
    v = np.ascontiguousarray(np.atleast_2d(np.asarray(v, dtype=float)))
    c = np.ascontiguousarray(np.broadcast_to(np.asarray(v_cmd, dtype=float), v.shape))
    i = np.ascontiguousarray(np.broadcast_to(np.asarray(integral, dtype=float), v.shape))
    damp = np.zeros(3) if damping is None else np.asarray(damping, dtype=float)
    ff = np.zeros_like(v) if feedforward is None else np.ascontiguousarray(np.broadcast_to(feedforward, v.shape))
    u = np.empty_like(v)
    _velocity_pi_many(v, c, i, ff, damp, gains.kp, gains.ki_or_kd, g_ff, u)
    return u, i + (c - v) * dt
