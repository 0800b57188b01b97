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

The forward map (wrench of given rotor speeds) is the plant's (:func:`quadsim.plant.wrench_s`); this
module holds its inverse and the actuator limits, as the kernel calls them (``*_s``), and NumPy
entry points that run those same compiled functions over ``(..., 4)`` arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadsim import plant
from quadsim.layout import ACTUATORS, code
from quadsim.params import QuadParams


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


@njit(cache=True)
def _speeds_many(wrench, b, d, L, physical, omax2, out):  # noqa: ANN001, N803
    for k in range(wrench.shape[0]):
        w = invert_s(wrench[k, 0], wrench[k, 1], wrench[k, 2], wrench[k, 3], b, d, L)
        for j in range(4):
            out[k, j] = signed_sqrt_s(limit_sq_s(w[j], physical, omax2))


@njit(cache=True)
def _wrench_many(omega, b, d, L, out):  # noqa: ANN001, N803
    for k in range(omega.shape[0]):
        c1, c2, c3, c4 = (plant.rotor_thrust_s(b, omega[k, 0]), plant.rotor_thrust_s(b, omega[k, 1]),
                          plant.rotor_thrust_s(b, omega[k, 2]), plant.rotor_thrust_s(b, omega[k, 3]))
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = plant.wrench_s(c1, c2, c3, c4, b, d, L)


def _rows4(a: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    a = np.asarray(a, dtype=float)
    return np.ascontiguousarray(a.reshape(-1, 4)), a.shape


def rotor_speeds(thrust: np.ndarray, torque_b: np.ndarray, p: QuadParams) -> np.ndarray:
    """Rotor speeds Omega (..., 4), rad/s, for thrust (...,) N and body torque (..., 3) N m: the kernel's
    allocation (:func:`invert_s`, :func:`limit_sq_s`, :func:`signed_sqrt_s`) over arrays.

    ``ideal``: sign(w) sqrt(|w|), so that b sign(Omega) Omega^2 reproduces the wrench exactly.
    ``physical``: sqrt(clip(w, 0, Omega_max^2)).
    """
    thrust = np.asarray(thrust, dtype=float)
    torque_b = np.asarray(torque_b, dtype=float)
    wrench = np.concatenate([thrust[..., None], torque_b], axis=-1)
    rows, shape = _rows4(wrench)
    out = np.empty_like(rows)
    physical = code(ACTUATORS, p.actuators, "quad.actuators") == ACTUATORS.physical
    _speeds_many(rows, p.b, p.d, p.arm_m, physical, p.omega_max_radps**2, out)
    return out.reshape(shape)


def wrench_from_speeds(omega: np.ndarray, p: QuadParams) -> np.ndarray:
    """[T, tau_x, tau_y, tau_z] (..., 4) of signed rotor speeds (..., 4): the plant's map (Eqs. 13-16)."""
    rows, shape = _rows4(omega)
    out = np.empty_like(rows)
    _wrench_many(rows, p.b, p.d, p.arm_m, out)
    return out.reshape(shape)


def allocation_matrix(p: QuadParams) -> np.ndarray:
    """(4, 4) matrix A with [T, tau_x, tau_y, tau_z] = A @ Omega^2 (N, N m; Eqs. 13-16): the plant's
    wrench of each rotor alone at Omega_j^2 = 1."""
    return wrench_from_speeds(np.eye(4), p).T


def ctrl_from_speeds(omega: np.ndarray, p: QuadParams) -> np.ndarray:
    """Actuator ctrl (thrust per rotor, N) for signed rotor speeds (..., 4): b sign(Omega) Omega^2,
    evaluated as :func:`quadsim.plant.rotor_thrust_s` does (the same bits)."""
    omega = np.asarray(omega, dtype=float)
    return p.b * omega * np.abs(omega)
