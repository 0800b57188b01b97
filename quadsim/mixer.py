"""Rotor allocation: the paper's Eqs. 13-16 and their closed-form inversion.

The wrench of the four rotors, in the body frame, is linear in the squared speeds w_j = Omega_j^2:

    thrust T = b (w1 + w2 + w3 + w4)              (m u_F, Eq. 13)
    tau_x    = L b (w2 - w4)                       (J_x u_phi, Eq. 14)
    tau_y    = L b (w1 - w3)                       (J_y u_theta, Eq. 15)
    tau_z    = d (-w1 + w2 - w3 + w4)              (J_z u_psi, Eq. 16)

With z up these signs put rotor 1 on body -x, 2 on +y, 3 on +x and 4 on -y (models/README.md). The
inversion routinely asks for w_j < 0 when the attitude law demands large torques: in ``ideal`` mode
that signed value is kept (thrust b w_j may be negative, the speed is reported as sign(w) sqrt|w|),
in ``physical`` mode it is clipped to [0, Omega_max^2].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadsim.params import QuadParams


def allocation_matrix(p: QuadParams) -> np.ndarray:
    """(4, 4) matrix A with [T, tau_x, tau_y, tau_z] = A @ Omega^2 (N, N m; Eqs. 13-16)."""
    b, d, L = p.b, p.d, p.arm_m
    return np.array([
        [b, b, b, b],
        [0.0, L * b, 0.0, -L * b],
        [L * b, 0.0, -L * b, 0.0],
        [-d, d, -d, d],
    ])


@njit(cache=True, inline="always")
def invert_s(thrust: float, tx: float, ty: float, tz: float, b: float, d: float, L: float
             ) -> tuple[float, float, float, float]:
    """Closed-form inverse of Eqs. 13-16: squared rotor speeds (rad^2/s^2) for a body wrench."""
    s = thrust / b  # w1 + w2 + w3 + w4
    y = tz / d  # -w1 + w2 - w3 + w4
    p13 = ty / (L * b)  # w1 - w3
    p24 = tx / (L * b)  # w2 - w4
    a13 = 0.5 * (s - y)  # w1 + w3
    a24 = 0.5 * (s + y)  # w2 + w4
    return 0.5 * (a13 + p13), 0.5 * (a24 + p24), 0.5 * (a13 - p13), 0.5 * (a24 - p24)


@njit(cache=True, inline="always")
def limit_sq_s(w: float, physical: bool, omega_max_sq: float) -> float:
    """Squared speed the rotor can make: signed in ideal mode, in [0, Omega_max^2] in physical mode."""
    if physical:
        if w < 0.0:
            return 0.0
        if w > omega_max_sq:
            return omega_max_sq
    return w


@njit(cache=True, inline="always")
def signed_sqrt_s(w: float) -> float:
    """Omega reported for a squared speed w: sign(w) sqrt(|w|)."""
    return math.sqrt(w) if w >= 0.0 else -math.sqrt(-w)


def rotor_speeds_sq(thrust: np.ndarray, torque_b: np.ndarray, p: QuadParams) -> np.ndarray:
    """Squared rotor speeds (..., 4) for thrust (...,) N and body torque (..., 3) N m; unlimited."""
    thrust = np.asarray(thrust, dtype=float)
    torque_b = np.asarray(torque_b, dtype=float)
    b, d, L = p.b, p.d, p.arm_m
    s = thrust / b
    y = torque_b[..., 2] / d
    p13 = torque_b[..., 1] / (L * b)
    p24 = torque_b[..., 0] / (L * b)
    a13, a24 = 0.5 * (s - y), 0.5 * (s + y)
    return np.stack([0.5 * (a13 + p13), 0.5 * (a24 + p24), 0.5 * (a13 - p13), 0.5 * (a24 - p24)], axis=-1)


def rotor_speeds(thrust: np.ndarray, torque_b: np.ndarray, p: QuadParams) -> np.ndarray:
    """Rotor speeds Omega (..., 4), rad/s, for a body wrench, after the actuator mode's limits.

    ``ideal``: sign(w) sqrt(|w|), so that b sign(Omega) Omega^2 reproduces the wrench exactly.
    ``physical``: sqrt(clip(w, 0, Omega_max^2)).
    """
    w = limit_sq(rotor_speeds_sq(thrust, torque_b, p), p)
    return np.sign(w) * np.sqrt(np.abs(w))


def limit_sq(w: np.ndarray, p: QuadParams) -> np.ndarray:
    """Apply the actuator mode to squared speeds (..., 4)."""
    if p.actuators == "physical":
        return np.clip(w, 0.0, p.omega_max_radps**2)
    return np.asarray(w, dtype=float)


def wrench_from_speeds(omega: np.ndarray, p: QuadParams) -> np.ndarray:
    """[T, tau_x, tau_y, tau_z] (..., 4) of signed rotor speeds (..., 4) (Eqs. 13-16, w = sign Omega^2)."""
    omega = np.asarray(omega, dtype=float)
    w = np.sign(omega) * omega * omega
    return w @ allocation_matrix(p).T


def ctrl_from_speeds(omega: np.ndarray, p: QuadParams) -> np.ndarray:
    """Actuator ctrl (thrust per rotor, N) for signed rotor speeds (..., 4): b sign(Omega) Omega^2."""
    omega = np.asarray(omega, dtype=float)
    return p.b * np.sign(omega) * omega * omega
