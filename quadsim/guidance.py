"""Guidance laws: BPG (Eqs. 25-31), LHG (Eqs. 32-38) and proportional navigation (ours).

Each law turns the geometry between point C (the quadrotor) and point T (the platform) into a
commanded velocity in the world frame, v_cmd = v_C [c(eta) c(gamma), s(eta) c(gamma), -s(gamma)]
(Eq. 38): eta is the heading of the command from +x towards +y and gamma its flight-path angle,
positive downwards (with z up, Eq. 38's -sin(gamma) makes a positive gamma descend; Eq. 33 gives
gamma < 0 when C is below T).

The ``*_s`` functions are scalar numba kernels, called per run by the compiled loop
(:mod:`quadsim.kernel`); the NumPy wrappers at the end run the same kernels over ``(N, ...)`` arrays.

Readings of the paper's ambiguous points (docs/paper-notes.md), as integer codes:

- LOS angles of Eqs. 3-4 and 25-26 (``guidance.los``): 0 ``coherent`` (yaw command = azimuth of the
  LOS by atan2, pitch command = its elevation over the horizontal range, positive down); 1 ``literal``
  (psi_c = lambda_y = atan(dz/dx), theta_c = lambda_p = atan(dy/dx), as printed); 2 ``swapped``
  (psi_c = atan(dy/dx), theta_c = atan(dz/dx): the two names exchanged, atan and signs as printed).
- alpha, beta of Eqs. 27-31 (``guidance.aero_angles``): 0 ``none`` (alpha = beta = 0), 1 ``actual``
  (from the measured attitude and velocity), 2 ``commanded`` (attitude (0, theta_c, psi_c)).
- Eq. 37 without a positive real root (``guidance.lhg_no_root``): 0 ``pursuit`` (Delta t = 0, i.e.
  fly the LOS), 1 ``clamp`` (discriminant clamped at 0, the printed formula otherwise).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadsim.layout import AERO, LOS, NO_ROOT, code


@njit(cache=True, inline="always")
def _atan_ratio(num: float, den: float, quadrant: bool) -> float:
    if quadrant:
        return math.atan2(num, den)
    if den == 0.0:
        return math.copysign(0.5 * math.pi, num) if num != 0.0 else 0.0
    return math.atan(num / den)


@njit(cache=True, inline="always")
def direction_s(v_c: float, eta: float, gamma: float) -> tuple[float, float, float]:
    """Eq. 38: velocity of magnitude v_c along heading eta and flight-path angle gamma (down > 0)."""
    cg = math.cos(gamma)
    return v_c * math.cos(eta) * cg, v_c * math.sin(eta) * cg, -v_c * math.sin(gamma)


@njit(cache=True, inline="always")
def los_angles_s(rx: float, ry: float, rz: float, los: int) -> tuple[float, float]:
    """(psi_c, theta_c) of BPG, Eqs. 25-26, for r = T - C (m) under the LOS reading ``los``."""
    if los == LOS.literal:  # psi_c = lambda_y (Eq. 4), theta_c = lambda_p (Eq. 3)
        return _atan_ratio(rz, rx, False), _atan_ratio(ry, rx, False)
    if los == LOS.swapped:  # the names exchanged, atan and signs as printed
        return _atan_ratio(ry, rx, False), _atan_ratio(rz, rx, False)
    return math.atan2(ry, rx), math.atan2(-rz, math.hypot(rx, ry))


@njit(cache=True, inline="always")
def body_velocity_s(vx: float, vy: float, vz: float, phi: float, theta: float, psi: float
                    ) -> tuple[float, float, float]:
    """(u, v, w): world velocity in body axes, Eqs. 29-31 (3-2-1 angles, rad)."""
    cps, sps = math.cos(psi), math.sin(psi)
    cth, sth = math.cos(theta), math.sin(theta)
    cph, sph = math.cos(phi), math.sin(phi)
    a = vx * cps + vy * sps
    b = vx * sps - vy * cps
    return (a * cth - vz * sth, a * sth * sph - b * cph + vz * cth * sph, a * sth * cph + b * sph + vz * cth * cph)


@njit(cache=True, inline="always")
def bpg_s(rx: float, ry: float, rz: float, vx: float, vy: float, vz: float,
          phi: float, theta: float, psi: float, v_c: float, los: int, aero: int
          ) -> tuple[float, float, float]:
    """Body pursuit guidance, Eqs. 25-31 and 38: commanded velocity (world, m/s).

    r = T - C (m); (vx, vy, vz) the measured velocity (m/s); (phi, theta, psi) the measured attitude.
    """
    if los == LOS.coherent and aero == AERO.none:
        # coherent LOS, no alpha/beta: Eqs. 25-26 and 38 reduce to v_C along r / |r| (no trig)
        n = math.sqrt(rx * rx + ry * ry + rz * rz)
        if n == 0.0:
            return 0.0, 0.0, 0.0
        return v_c * rx / n, v_c * ry / n, v_c * rz / n
    psi_c, theta_c = los_angles_s(rx, ry, rz, los)
    eta, gamma = psi_c, theta_c
    if aero != AERO.none:
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        if speed > 1e-9:
            if aero == AERO.actual:
                u, v, w = body_velocity_s(vx, vy, vz, phi, theta, psi)
            else:
                u, v, w = body_velocity_s(vx, vy, vz, 0.0, theta_c, psi_c)
            s = v / speed
            beta = math.asin(min(1.0, max(-1.0, s)))  # Eq. 27's beta = asin(v / v_C)
            alpha = math.atan(w / u) if u != 0.0 else math.copysign(0.5 * math.pi, w)  # alpha = atan(w/u)
            ct = math.cos(theta_c)
            eta = psi_c + beta / (ct if abs(ct) > 1e-9 else 1e-9)  # Eq. 27
            gamma = theta_c - alpha  # Eq. 28
    return direction_s(v_c, eta, gamma)


@njit(cache=True, inline="always")
def lhg_time_to_go_s(dx: float, dy: float, dz: float, vtx: float, vty: float, vtz: float, v_c: float,
                     no_root: int) -> float:
    """Delta t of Eq. 37 (s) for Delta = C - T (m) and platform velocity v_T (m/s); 0 where none.

    Returns the printed root [sqrt(sigma^2 + (v_C^2 - v_T^2) Delta r^2) - sigma] / (v_C^2 - v_T^2).
    Without a real positive root (v_C < v_T, typically at the start) it returns 0 (``pursuit``) or
    the root of the clamped discriminant (``clamp``, possibly negative).
    """
    sigma = vtx * dx + vty * dy + vtz * dz
    dr2 = dx * dx + dy * dy + dz * dz
    a = v_c * v_c - (vtx * vtx + vty * vty + vtz * vtz)
    disc = sigma * sigma + a * dr2
    if abs(a) < 1e-12:  # v_C = v_T: the quadratic is linear, 2 sigma dt = dr2
        if sigma > 0.0:
            return dr2 / (2.0 * sigma)
        return 0.0
    if disc < 0.0:
        if no_root == NO_ROOT.pursuit:
            return 0.0
        disc = 0.0
    dt = (math.sqrt(disc) - sigma) / a
    if dt < 0.0 and no_root == NO_ROOT.pursuit:
        return 0.0
    return dt


@njit(cache=True, inline="always")
def lhg_s(dx: float, dy: float, dz: float, vtx: float, vty: float, vtz: float, v_c: float,
          quadrant: bool, no_root: int) -> tuple[float, float, float, float]:
    """Linear homing guidance, Eqs. 32-38: (vcx, vcy, vcz, Delta t).

    Delta = C - T (m); the predicted intercept point is T + v_T Delta t.
    """
    dt = lhg_time_to_go_s(dx, dy, dz, vtx, vty, vtz, v_c, no_root)
    ax = vtx * dt - dx
    ay = vty * dt - dy
    if quadrant:
        # with atan2, Eqs. 32-33 and 38 are v_C along the vector to the predicted intercept point
        az = vtz * dt - dz
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n == 0.0:
            return 0.0, 0.0, 0.0, dt
        return v_c * ax / n, v_c * ay / n, v_c * az / n, dt
    eta = _atan_ratio(ay, ax, quadrant)  # Eq. 32
    den = ax * math.cos(eta) + ay * math.sin(eta)
    gamma = _atan_ratio(dz - vtz * dt, den, quadrant)  # Eq. 33
    vcx, vcy, vcz = direction_s(v_c, eta, gamma)
    return vcx, vcy, vcz, dt


@njit(cache=True, inline="always")
def pn_s(rx: float, ry: float, rz: float, rvx: float, rvy: float, rvz: float,
         ux: float, uy: float, uz: float, gain: float, dt: float) -> tuple[float, float, float]:
    """Pure proportional navigation on the command's direction u (unit, world): one step of dt (s).

    The commanded direction turns at N times the LOS rate, du/dt = N (omega_LOS x u), with
    omega_LOS = (r x r_dot) / |r|^2, r = T - C (m), r_dot = v_T - v_C (m/s). Returns the new unit u.
    """
    r2 = rx * rx + ry * ry + rz * rz
    if r2 < 1e-12:
        return ux, uy, uz
    wx = (ry * rvz - rz * rvy) / r2
    wy = (rz * rvx - rx * rvz) / r2
    wz = (rx * rvy - ry * rvx) / r2
    nx = ux + gain * dt * (wy * uz - wz * uy)
    ny = uy + gain * dt * (wz * ux - wx * uz)
    nz = uz + gain * dt * (wx * uy - wy * ux)
    n = math.sqrt(nx * nx + ny * ny + nz * nz)
    return nx / n, ny / n, nz / n


# ---- NumPy wrappers over (N, ...) arrays (tests, analysis) -------------------------------------


@njit(cache=True)
def _bpg_many(r, v, att, v_c, los, aero, out):
    for i in range(r.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = bpg_s(r[i, 0], r[i, 1], r[i, 2], v[i, 0], v[i, 1], v[i, 2],
                                                att[i, 0], att[i, 1], att[i, 2], v_c[i], los, aero)


@njit(cache=True)
def _lhg_many(d, vt, v_c, quadrant, no_root, out):
    for i in range(d.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = lhg_s(d[i, 0], d[i, 1], d[i, 2], vt[i, 0], vt[i, 1],
                                                           vt[i, 2], v_c[i], quadrant, no_root)


def _rows(a: np.ndarray, n: int | None = None) -> np.ndarray:
    a = np.atleast_2d(np.asarray(a, dtype=float))
    return np.ascontiguousarray(a if n is None else np.broadcast_to(a, (n, a.shape[-1])))


def bpg(rel_w: np.ndarray, vel_w: np.ndarray, att: np.ndarray, v_c: np.ndarray | float,
        los: str = "coherent", aero_angles: str = "none") -> np.ndarray:
    """BPG command (N, 3), m/s world, for r = T - C (N, 3) m, velocity (N, 3), attitude (N, 3) rad."""
    r = _rows(rel_w)
    n = r.shape[0]
    out = np.empty((n, 3))
    vc = np.ascontiguousarray(np.broadcast_to(np.asarray(v_c, dtype=float), (n,)))
    _bpg_many(r, _rows(vel_w, n), _rows(att, n), vc, int(code(LOS, los, "los")),
              int(code(AERO, aero_angles, "aero_angles")), out)
    return out


def lhg(delta_w: np.ndarray, vel_T: np.ndarray, v_c: np.ndarray | float, quadrant: bool = True,
        no_root: str = "pursuit") -> tuple[np.ndarray, np.ndarray]:
    """LHG command (N, 3) m/s and time to go (N,) s, for Delta = C - T (N, 3) m, v_T (N, 3) m/s."""
    d = _rows(delta_w)
    n = d.shape[0]
    out = np.empty((n, 4))
    vc = np.ascontiguousarray(np.broadcast_to(np.asarray(v_c, dtype=float), (n,)))
    _lhg_many(d, _rows(vel_T, n), vc, quadrant, int(code(NO_ROOT, no_root, "no_root")), out)
    return out[:, :3], out[:, 3]
