"""First-order motor lag with separate up and down time constants, discretised exactly.

Each rotor speed Omega (rad/s) follows its command Omega_cmd through

    dOmega/dt = (Omega_cmd - Omega) / tau,    tau = tau_up if Omega_cmd > Omega else tau_down,

the model of the Gazebo ``MulticopterMotorModel`` plugin that PX4's simulation models use
(``timeConstantUp`` / ``timeConstantDown``, docs/x500.md). With the command held over a step h the
solution is exact, not an Euler step:

    Omega(t + h) = Omega_cmd + (Omega(t) - Omega_cmd) exp(-h / tau),

and the direction (hence tau) cannot change within the step because Omega approaches Omega_cmd
monotonically. tau = 0 means no lag (Omega = Omega_cmd at the end of the step). The command and the
result are clamped to [Omega_min, Omega_max]; starting inside the limits the exact update never
leaves them (it is a convex combination of Omega and Omega_cmd), the clamp guards a state that
starts outside.

The kernel packs ``decay(h, tau_up)`` and ``decay(h, tau_down)`` once per run and calls
:func:`motor_step_s` per rotor and step; :func:`motor_lag_s` is the same update from time constants.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def decay_s(h: float, tau: float) -> float:
    """exp(-h / tau), the fraction of the speed error left after a step h (s); 0 when tau = 0 (no lag)."""
    if tau <= 0.0:
        return 0.0
    return math.exp(-h / tau)


def decay(h: float, tau: float) -> float:
    """:func:`decay_s` with validation: h > 0 and tau >= 0 (s), else ValueError naming the value."""
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"motor step h = {h!r}: must be a finite number > 0 (s)")
    if not (math.isfinite(tau) and tau >= 0):
        raise ValueError(f"motor time constant = {tau!r}: must be a finite number >= 0 (s; 0 = no lag)")
    return float(decay_s(h, tau))


@njit(cache=True, inline="always")
def motor_step_s(omega: float, omega_cmd: float, a_up: float, a_down: float, omega_min: float,
                 omega_max: float) -> float:
    """Rotor speed (rad/s) after one step of a held command; a_up, a_down = :func:`decay_s` (h, tau_up/down).

    Omega_cmd is clamped to [omega_min, omega_max] first (a motor cannot be told to exceed them), then
    Omega_next = Omega_cmd + (Omega - Omega_cmd) a, with a = a_up when speeding up, a_down otherwise,
    and the result clamped to the same interval.
    """
    cmd = min(max(omega_cmd, omega_min), omega_max)
    a = a_up if cmd > omega else a_down
    nxt = cmd + (omega - cmd) * a
    return min(max(nxt, omega_min), omega_max)


@njit(cache=True, inline="always")
def motor_lag_s(omega: float, omega_cmd: float, h: float, tau_up: float, tau_down: float, omega_min: float,
                omega_max: float) -> float:
    """:func:`motor_step_s` from time constants (s) and the step h (s): two exp per call."""
    return motor_step_s(omega, omega_cmd, decay_s(h, tau_up), decay_s(h, tau_down), omega_min, omega_max)


@njit(cache=True)
def _response(omega0, cmd, h, tau_up, tau_down, omega_min, omega_max, out):
    a_up, a_down = decay_s(h, tau_up), decay_s(h, tau_down)
    om = omega0
    out[0] = om
    for k in range(1, out.shape[0]):
        om = motor_step_s(om, cmd[k - 1], a_up, a_down, omega_min, omega_max)
        out[k] = om


def response(omega0: float, omega_cmd: np.ndarray, h: float, tau_up: float, tau_down: float,
             omega_min: float = 0.0, omega_max: float = math.inf) -> np.ndarray:
    """Speeds (n + 1,) rad/s at the step ends for commands (n,) held one step h each, from omega0."""
    cmd = np.asarray(omega_cmd, dtype=float)
    out = np.empty(cmd.shape[0] + 1)
    decay(h, tau_up)  # validation only
    decay(h, tau_down)
    _response(float(omega0), cmd, float(h), float(tau_up), float(tau_down), float(omega_min), float(omega_max), out)
    return out
