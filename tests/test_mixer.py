"""Rotor allocation (quadsim.mixer): Eqs. 13-16, their inversion, and their signs in the engine."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from quadsim.crosscheck import fly_engine
from quadsim.mixer import allocation_matrix, ctrl_from_speeds, rotor_speeds, wrench_from_speeds
from quadsim.model import build_model
from quadsim.params import QuadParams, SimParams, hover_rotor_speed

P = QuadParams()

speeds = arrays(np.float64, (5, 4), elements=st.floats(50.0, 1000.0))
signs = arrays(np.float64, (5, 4), elements=st.sampled_from([-1.0, 1.0]))


@settings(max_examples=200, deadline=None)
@given(speeds)
def test_round_trip_positive(omega) -> None:
    wrench = (omega**2) @ allocation_matrix(P).T
    # The inversion mixes squared speeds spanning at most 1000^2 / 50^2 = 400: relative error
    # <= 400 x 1e-16 on Omega^2, half that on Omega: rtol 1e-12 leaves a wide margin.
    np.testing.assert_allclose(rotor_speeds(wrench[..., 0], wrench[..., 1:], P), omega, rtol=1e-12)


@settings(max_examples=200, deadline=None)
@given(speeds, signs)
def test_round_trip_signed_ideal(omega, sign) -> None:
    omega = omega * sign  # "ideal" mode: signed thrust, Omega reported as sign(w) sqrt|w|
    wrench = wrench_from_speeds(omega, P)
    np.testing.assert_allclose(rotor_speeds(wrench[..., 0], wrench[..., 1:], P), omega, rtol=1e-12)


def test_allocation_matches_eqs_13_to_16() -> None:
    w = np.array([1.0, 2.0, 3.0, 5.0])  # Omega_j^2
    b, d, L = P.b, P.d, P.arm_m
    expected = [b * w.sum(), L * b * (w[1] - w[3]), L * b * (w[0] - w[2]), d * (-w[0] + w[1] - w[2] + w[3])]
    np.testing.assert_allclose(allocation_matrix(P) @ w, expected, rtol=1e-15)


@pytest.fixture(scope="module")
def hover_engine():
    m, idx = build_model(P)
    return m, idx


@pytest.mark.parametrize("j", [0, 1, 2, 3], ids=["rotor1", "rotor2", "rotor3", "rotor4"])
def test_engine_signs_of_each_rotor_match_eqs_14_to_16(j, hover_engine) -> None:
    """Rotor j alone a little faster, from hover at rest: body accelerations of Eqs. 13-16."""
    m, idx = hover_engine
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, idx.key_hover)
    dw = 2000.0  # rad^2/s^2 more on rotor j
    d.ctrl[idx.actuator[j]] += P.b * dw
    mujoco.mj_forward(m, d)
    e = np.zeros(4)
    e[j] = dw
    u_phi = P.arm_m * P.b * (e[1] - e[3]) / P.jx  # eq. (14)
    u_theta = P.arm_m * P.b * (e[0] - e[2]) / P.jy  # eq. (15)
    u_psi = P.d * (-e[0] + e[1] - e[2] + e[3]) / P.jz  # eq. (16)
    u_f = P.b * e.sum() / P.mass_kg  # eq. (13), on top of hover
    v0 = idx.qvel_root
    # At rest there is no gyroscopic or damping term: qacc is a linear map of ctrl (float rounding;
    # atol for the exact zeros, which come out at ~1e-15 after the hover cancellation).
    np.testing.assert_allclose(d.qacc[v0 + 3 : v0 + 6], [u_phi, u_theta, u_psi], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(d.qacc[v0 : v0 + 3], [0.0, 0.0, u_f], rtol=1e-10, atol=1e-12)
    # the sign alone, as models/README.md tabulates it
    expected_sign = [(0, 1, -1), (1, 0, 1), (0, -1, -1), (-1, 0, 1)][j]
    np.testing.assert_array_equal(np.sign(np.round(d.qacc[v0 + 3 : v0 + 6], 9)), expected_sign)


def _yaw_spin_up(p: QuadParams, duration: float, dt: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Rotors 2 and 4 at 1.2 Omega_h^2, 1 and 3 at 0.8 Omega_h^2: total thrust m g, pure yaw torque."""
    wh = hover_rotor_speed(p) ** 2
    k = int(round(duration / dt))
    omega = np.tile(np.sqrt([0.8 * wh, 1.2 * wh, 0.8 * wh, 1.2 * wh]), (k, 1))
    states, warnings = fly_engine(omega, p, SimParams(dt_s=dt, control_dt_s=dt))
    u_psi = p.d * (-0.8 + 1.2 - 0.8 + 1.2) * wh / p.jz  # eq. (16): u_psi > 0
    c_psi = p.rot_damping[2] / p.jz  # "defs": L K_psi / J_z; "eq9": K_psi / J_z
    assert warnings == 0
    return states.t, states.quat, u_psi, c_psi


@pytest.mark.parametrize("reading", ["defs", "eq9"])
def test_pure_yaw_spin_up_matches_eq9_closed_form(reading) -> None:
    p = replace(P, yaw_damping=reading)
    t, quat, u, c = _yaw_spin_up(p, 2.0, 1e-3)
    psi = 2.0 * np.arctan2(quat[:, 3], quat[:, 0])  # rotation about z only
    # Eq. 9 with theta_dot = phi_dot = 0: psi_ddot = -c psi_dot + u, from rest
    psi_ref = u / c * (t - (1.0 - np.exp(-c * t)) / c)
    assert psi_ref[-1] > 0.5  # rotors 2 and 4 faster: positive yaw (models/README.md)
    # MuJoCo RK4 on a linear ODE with c dt = 1e-5: truncation error ~1e-16 per step; the tolerance
    # is float accumulation over 2000 steps of a 0.5 rad angle.
    np.testing.assert_allclose(psi, psi_ref, rtol=0, atol=1e-10)
    # no roll or pitch appears: omega stays along z, so omega x (J omega + h z) = 0
    np.testing.assert_allclose(quat[:, 1:3], 0.0, atol=1e-12)


def test_physical_mode_clips() -> None:
    p = replace(P, actuators="physical", omega_max_radps=400.0)
    # a torque that needs w_4 < 0 and w_2 > 400^2
    thrust, torque = P.mass_kg * P.g, np.array([3.0, 0.0, 0.0])
    ideal = rotor_speeds(thrust, torque, P)  # signed
    assert ideal[3] < 0 and ideal[1] > 400.0
    omega = rotor_speeds(thrust, torque, p)
    # clipping to [0, Omega_max]: exact numbers
    np.testing.assert_allclose(omega[[1, 3]], [400.0, 0.0], rtol=0, atol=0)
    np.testing.assert_allclose(omega[[0, 2]], ideal[[0, 2]], rtol=1e-15)
    # the engine's actuators clip ctrl to [0, b Omega_max^2] in physical mode
    m, idx = build_model(p)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, idx.key_hover)
    d.ctrl[list(idx.actuator)] = [-1.0, 100.0, 4.0, 0.0]
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.actuator_force[list(idx.actuator)], [0.0, p.b * 400.0**2, 4.0, 0.0],
                               rtol=1e-15)


def test_ctrl_is_signed_thrust() -> None:
    omega = np.array([300.0, -200.0, 0.0, 1000.0])
    np.testing.assert_allclose(ctrl_from_speeds(omega, P), P.b * np.array([9e4, -4e4, 0.0, 1e6]), rtol=1e-15)
    assert math.isclose(hover_rotor_speed(P), math.sqrt(2 * 9.81 / (4 * 5e-5)), rel_tol=1e-15)
