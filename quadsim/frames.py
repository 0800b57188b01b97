"""Frame conventions: the only place where they are defined (see models/README.md).

- World frame = MuJoCo's world: x, y horizontal, z up, gravity -z.
- Body frame: x forward, y left, z up; plus configuration (rotor 1 on -x, 2 on +y, 3 on +x, 4 on -y).
- Quaternions are MuJoCo's [w, x, y, z] everywhere (nothing in quadsim uses SciPy's [x, y, z, w]).
- Euler angles are 3-2-1 (yaw psi, pitch theta, roll phi): R = Rz(psi) Ry(theta) Rx(phi), body -> world.
  With z up, positive theta tilts thrust towards +x and positive phi towards -y (Eqs. 10-11).
- Free joint: qvel[0:3] is the world-frame linear velocity, qvel[3:6] the body-frame angular velocity.

The ``*_s`` functions are scalar numba kernels used inside the compiled loops; the others are NumPy
wrappers over ``(..., 4)`` / ``(..., 3)`` arrays for tests, plots and analysis.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _row3_s(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(R32, R33, sin theta = -R31 clamped to [-1, 1]) of a unit quaternion's rotation matrix."""
    sth = -2.0 * (x * z - w * y)
    if sth > 1.0:
        sth = 1.0
    elif sth < -1.0:
        sth = -1.0
    return 2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y), sth


@njit(cache=True, inline="always")
def euler321_angles_s(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(phi, theta, psi) of a unit quaternion (3-2-1), rad."""
    r32, r33, sth = _row3_s(w, x, y, z)
    return math.atan2(r32, r33), math.asin(sth), math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@njit(cache=True, inline="always")
def euler321_sc_s(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """(sin phi, cos phi, sin theta, cos theta) of a unit quaternion (3-2-1) from the rotation matrix
    (R31 = -s(theta), R32 = c(theta) s(phi), R33 = c(theta) c(phi)), without trigonometric calls (the
    compiled loop needs them every step); at theta = +-90 deg, where phi is not defined, those of
    :func:`euler321_angles_s`'s phi."""
    r32, r33, sth = _row3_s(w, x, y, z)
    cth = math.sqrt(r32 * r32 + r33 * r33)
    if cth > 1e-12:
        return r32 / cth, r33 / cth, sth, cth
    phi = math.atan2(r32, r33)
    return math.sin(phi), math.cos(phi), sth, cth


@njit(cache=True, inline="always")
def euler321_sc_from_quat_s(w: float, x: float, y: float, z: float
                            ) -> tuple[float, float, float, float, float, float, float]:
    """(phi, theta, psi, sin phi, cos phi, sin theta, cos theta) of a unit quaternion (3-2-1)."""
    phi, theta, psi = euler321_angles_s(w, x, y, z)
    sph, cph, sth, cth = euler321_sc_s(w, x, y, z)
    return phi, theta, psi, sph, cph, sth, cth


@njit(cache=True, inline="always")
def euler_rates_sc_s(sphi: float, cphi: float, cth: float, sth: float, p: float, q: float, r: float
                     ) -> tuple[float, float, float]:
    """:func:`euler_rates_s` from the sines and cosines of phi and theta."""
    if abs(cth) < 1e-9:
        cth = 1e-9 if cth >= 0 else -1e-9
    a = q * sphi + r * cphi
    return (p + a * sth / cth, q * cphi - r * sphi, a / cth)


@njit(cache=True, inline="always")
def quat_from_euler321_s(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """Unit quaternion [w, x, y, z] of 3-2-1 Euler angles (rad)."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = (1.0, 0.0) if psi == 0.0 else (math.cos(0.5 * psi), math.sin(0.5 * psi))  # the exact values
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


@njit(cache=True, inline="always")
def body_rates_from_euler_sc_s(sph: float, cph: float, sth: float, cth: float, dphi: float, dth: float,
                               dpsi: float) -> tuple[float, float, float]:
    """Body rates (p, q, r) of Euler rates (3-2-1): omega = E(eta) eta_dot, defined at every attitude."""
    return dphi - dpsi * sth, dth * cph + dpsi * cth * sph, -dth * sph + dpsi * cth * cph


@njit(cache=True, inline="always")
def body_accel_from_euler_sc_s(ax: float, ay: float, az: float, sph: float, cph: float, sth: float, cth: float,
                               dphi: float, dth: float, dpsi: float) -> tuple[float, float, float]:
    """Body angular acceleration of Euler accelerations a and rates: omega_dot = E eta_ddot + E_dot eta_dot."""
    pd = ax - az * sth - dpsi * dth * cth
    qd = (ay * cph - dth * dphi * sph + az * cth * sph - dpsi * dth * sth * sph
          + dpsi * dphi * cth * cph)
    rd = (-ay * sph - dth * dphi * cph + az * cth * cph - dpsi * dth * sth * cph
          - dpsi * dphi * cth * sph)
    return pd, qd, rd


@njit(cache=True, inline="always")
def euler_rates_s(phi: float, theta: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    """Euler angle rates (phi_dot, theta_dot, psi_dot) from body rates (p, q, r), rad/s (3-2-1)."""
    return euler_rates_sc_s(math.sin(phi), math.cos(phi), math.cos(theta), math.sin(theta), p, q, r)


@njit(cache=True, inline="always")
def rotate_s(w: float, x: float, y: float, z: float, vx: float, vy: float, vz: float
             ) -> tuple[float, float, float]:
    """R(q) v: a body-frame vector expressed in the world frame."""
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    cx = y * vz - z * vy
    cy = z * vx - x * vz
    cz = x * vy - y * vx
    return (vx + 2.0 * (w * cx + y * cz - z * cy),
            vy + 2.0 * (w * cy + z * cx - x * cz),
            vz + 2.0 * (w * cz + x * cy - y * cx))


def quat_wxyz_to_rotmat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3), body -> world, of quaternions (..., 4) [w, x, y, z]."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def euler321_from_quat(q: np.ndarray) -> np.ndarray:
    """(..., 3) array of (phi, theta, psi), rad, from quaternions (..., 4) [w, x, y, z]."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = np.moveaxis(q, -1, 0)
    phi = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([phi, theta, psi], axis=-1)


def quat_from_euler321(e: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions [w, x, y, z] from (..., 3) Euler angles (phi, theta, psi), rad."""
    e = np.asarray(e, dtype=float)
    cr, sr = np.cos(e[..., 0] / 2), np.sin(e[..., 0] / 2)
    cp, sp = np.cos(e[..., 1] / 2), np.sin(e[..., 1] / 2)
    cy, sy = np.cos(e[..., 2] / 2), np.sin(e[..., 2] / 2)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=-1)


def world_to_body(q: np.ndarray, v_w: np.ndarray) -> np.ndarray:
    """Express world-frame vectors (..., 3) in the body frame of quaternions (..., 4)."""
    r = quat_wxyz_to_rotmat(q)
    return np.einsum("...ji,...j->...i", r, np.asarray(v_w, dtype=float))


def quat_angle_between(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) taking orientation q1 to q2, (...,) for (..., 4) inputs."""
    # 2 atan2(|v|, |w|) of the relative quaternion resolves small angles, which 2 arccos|w| cannot
    # (arccos near 1 loses everything below ~3e-8 rad).
    q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
    w = np.sum(q1 * q2, axis=-1)
    v = q1[..., :1] * q2[..., 1:] - q2[..., :1] * q1[..., 1:] - np.cross(q1[..., 1:], q2[..., 1:])
    return 2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))
