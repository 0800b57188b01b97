"""Analytic models (quadsim.ode): closed forms, the integrators, and the paper's Eqs. 7-12."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from quadsim.crosscheck import differences, doublet_schedule
from quadsim.frames import quat_wxyz_to_rotmat
from quadsim.model import build_model
from quadsim.ode import (
    PAPER_SPIN_SIGN,
    initial_state,
    newton_euler_rhs,
    newton_euler_rhs_row,
    pack_params,
    paper_eqs_rhs,
    simulate,
)
from quadsim.params import QuadParams, SimParams

P = QuadParams()
NO_DRAG = replace(P, kx=0.0, ky=0.0, kz=0.0, kphi=0.0, ktheta=0.0, kpsi=0.0)


@pytest.fixture(scope="session")
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


@pytest.fixture(scope="module")
def doublet() -> np.ndarray:
    return doublet_schedule(P)


def test_free_fall_engine_euler_discrete_closed_form() -> None:
    dt = 1e-3
    m, idx = build_model(NO_DRAG, SimParams(integrator="euler", dt_s=dt, control_dt_s=dt))
    d = mujoco.MjData(m)
    z0 = 2.0
    d.qpos[idx.qpos_root : idx.qpos_root + 7] = [0.0, 0.0, z0, 1.0, 0.0, 0.0, 0.0]
    d.ctrl[:] = 0.0
    n = 1000
    z = np.empty(n)
    for k in range(n):
        mujoco.mj_step(m, d)
        z[k] = d.qpos[idx.qpos_root + 2]
    t = dt * np.arange(1, n + 1)
    g = NO_DRAG.g
    # Semi-implicit Euler: v_k = -g k dt, z_k = z0 - g dt^2 k (k + 1) / 2 = z0 - g t^2/2 - g t dt/2.
    # Only float accumulation over 1000 steps remains (~1e-13 m); the continuous formula alone is off
    # by g t dt / 2 = 4.9e-3 m at 1 s, far outside 1e-9.
    np.testing.assert_allclose(z, z0 - g * t**2 / 2 - g * t * dt / 2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(d.qpos[idx.qpos_root : idx.qpos_root + 2], 0.0, atol=0)


@pytest.mark.parametrize("model", ["newton_euler", "paper_eqs"])
@pytest.mark.parametrize("integrator", ["dp5", "solve_ivp"])
def test_free_fall_analytic_is_exact(model, integrator) -> None:
    dt = 1e-3
    omega = np.zeros((500, 4))
    s = simulate(model, omega, NO_DRAG, dt, integrator=integrator)
    # constant acceleration: any Runge-Kutta method of order >= 2 is exact up to float rounding
    np.testing.assert_allclose(s.pos_w[:, 2], 2.0 - NO_DRAG.g * s.t**2 / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.vel_w[:, 2], -NO_DRAG.g * s.t, rtol=0, atol=1e-12)


def test_hover_is_an_equilibrium() -> None:
    w = np.full((1000, 4), np.sqrt(P.mass_kg * P.g / (4 * P.b)))
    for model in ("newton_euler", "paper_eqs"):
        s = simulate(model, w, P, 1e-3)
        # b Omega_h^2 * 4 = m g up to float rounding in the square root (~1e-16 relative)
        np.testing.assert_allclose(s.pos_w, np.tile([0.0, 0.0, 2.0], (1001, 1)), rtol=0, atol=1e-12)


def test_dp5_matches_solve_ivp_on_the_doublet(doublet) -> None:
    for model in ("newton_euler", "paper_eqs"):
        a = simulate(model, doublet, P, 1e-3)
        b = simulate(model, doublet, P, 1e-3, integrator="solve_ivp")
        pos, att = differences(a, b)
        # DP5's local error at 1 ms on dynamics with 0.3 s time scales is ~(1e-3/0.3)^6 ~ 1e-15;
        # measured 1e-14 m and 3e-15 rad. 1e-10 keeps room for platform rounding, and is 7 orders
        # below the engine's rk4-vs-exact bound, so the fixed-step reference is not the limit.
        np.testing.assert_allclose([pos, att], 0.0, atol=1e-10)


def test_dp5_is_fifth_order() -> None:
    """Torque-free tumbling with spinning rotors: the error falls by 2^5 when the step halves."""
    p = replace(NO_DRAG, jx=0.2, jy=0.3, jz=0.4)
    x0 = initial_state("newton_euler", omega_b=(2.0, -1.0, 3.0))
    dt, k = 0.04, 25
    omega = np.full((k, 4), 300.0)
    spin = (1.0, 1.0, 1.0, 1.0)  # h = 4 J_v 300 = 1.2 N m s: a strong gyroscopic term
    ref = simulate("newton_euler", omega, p, dt, x0=x0, integrator="solve_ivp", spin_sign=spin,
                   rtol=1e-13, atol=1e-14)
    errs = []
    for sub in (4, 8):  # h = 10 ms and 5 ms: errors 4e-10 and 1e-11, well above the reference's
        s = simulate("newton_euler", omega, p, dt, x0=x0, substeps=sub, spin_sign=spin)
        errs.append(np.max(np.abs(s.quat - ref.quat)))
    # observed order log2(e_h / e_h/2): measured 5.13 (34 -> 32 as h -> 0); a wrong tableau entry
    # drops it to 4 or less, so +-0.25 separates the two
    np.testing.assert_allclose(np.log2(errs[0] / errs[1]), 5.0, atol=0.25)


def test_exact_model_conserves_angular_momentum_and_energy() -> None:
    p = replace(NO_DRAG, jx=0.2, jy=0.3, jz=0.4)
    spin = (1.0, 1.0, 1.0, 1.0)
    x0 = initial_state("newton_euler", omega_b=(1.0, -0.5, 2.0))
    omega = np.full((2000, 4), 300.0)  # equal speeds: zero torque; h = 1.2 N m s along body z
    s = simulate("newton_euler", omega, p, 1e-3, x0=x0, spin_sign=spin)
    J = np.diag([p.jx, p.jy, p.jz])
    h = 4 * p.jv * 300.0
    H_b = s.omega_b @ J + np.array([0.0, 0.0, h])
    H_w = np.einsum("tij,tj->ti", quat_wxyz_to_rotmat(s.quat), H_b)
    energy = 0.5 * np.einsum("ti,ij,tj->t", s.omega_b, J, s.omega_b)
    # DP5 at 1 ms on rates of 2 rad/s: ~1e-15 per step; 2000 steps accumulate to ~1e-12
    np.testing.assert_allclose(H_w, np.tile(H_w[0], (len(H_w), 1)), rtol=0, atol=1e-10)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-10)


def test_paper_eqs_equal_exact_model_at_level_attitude(rng) -> None:
    """At phi = theta = psi = 0 the Euler rates are the body rates: Eqs. 7-12 are then exact."""
    n = 50
    omega_b = rng.normal(0.0, 2.0, (n, 3))
    vel = rng.normal(0.0, 3.0, (n, 3))
    om = rng.uniform(-600.0, 600.0, (n, 4))
    x_ne = np.concatenate([np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)), vel, omega_b], axis=1)
    x_pe = np.concatenate([np.zeros((n, 3)), vel, np.zeros((n, 3)), omega_b], axis=1)
    prm = pack_params(P, PAPER_SPIN_SIGN)  # the exact model with the printed gyro sign
    d_ne = newton_euler_rhs(0.0, x_ne, om, prm)
    d_pe = paper_eqs_rhs(0.0, x_pe, om, P)
    # the same products in a different order: float rounding only
    np.testing.assert_allclose(d_ne[:, 7:10], d_pe[:, 3:6], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d_ne[:, 10:13], d_pe[:, 9:12], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(2.0 * d_ne[:, 4:7], d_pe[:, 6:9], rtol=1e-12, atol=1e-12)  # q_dot = w/2


def test_gyro_term_signs() -> None:
    """Eq. 7's +J_v thetadot Omega_e / J_x is the "paper" sign; "coherent" is its opposite."""
    om = np.array([400.0, 300.0, 400.0, 300.0])  # Omega_e = 200 rad/s, no roll or pitch torque
    q_rate = 1.5
    x = initial_state("newton_euler", omega_b=(0.0, q_rate, 0.0))
    omega_e = om[0] - om[1] + om[2] - om[3]
    expected = P.jv * q_rate * omega_e / P.jx
    p_paper = replace(NO_DRAG, gyro="paper")
    p_coh = replace(NO_DRAG, gyro="coherent")
    # one product: float rounding
    np.testing.assert_allclose(newton_euler_rhs(0.0, x, om, p_paper)[10], expected, rtol=1e-12)
    np.testing.assert_allclose(newton_euler_rhs(0.0, x, om, p_coh)[10], -expected, rtol=1e-12)
    p_off = replace(NO_DRAG, gyro="off")
    np.testing.assert_allclose(newton_euler_rhs(0.0, x, om, p_off)[10], 0.0, atol=1e-15)
    xp = initial_state("paper_eqs", omega_b=(0.0, q_rate, 0.0))
    np.testing.assert_allclose(paper_eqs_rhs(0.0, xp, om, NO_DRAG)[9], expected, rtol=1e-12)


def test_paper_eqs_converge_to_exact_model_at_small_angles() -> None:
    """The difference is the small-angle reading alone, so it falls as the square of the tilt."""
    errs = []
    for amp in (0.5, 1.0):
        omega = doublet_schedule(P, amp)
        exact = simulate("newton_euler", omega, P, 1e-3, spin_sign=PAPER_SPIN_SIGN)
        paper = simulate("paper_eqs", omega, P, 1e-3)
        errs.append(differences(exact, paper))
    errs = np.array(errs)
    # measured 2.0e-5 m and 6.9e-5 rad at 0.6 deg of tilt
    np.testing.assert_allclose(errs[0], 0.0, atol=1e-4)
    # doubling the tilt quadruples both errors (second order; measured ratios 3.91 and 4.00)
    np.testing.assert_allclose(errs[1] / errs[0], [4.0, 4.0], rtol=0.05)


def test_vectorised_rhs_equals_rows(rng) -> None:
    n = 7
    x = np.concatenate([rng.normal(size=(n, 3)), rng.normal(size=(n, 4)), rng.normal(size=(n, 6))], axis=1)
    x[:, 3:7] /= np.linalg.norm(x[:, 3:7], axis=1, keepdims=True)
    om = rng.uniform(-500, 500, (n, 4))
    prm = pack_params(P)
    batch = newton_euler_rhs(0.0, x, om, P)
    rows = np.empty_like(x)
    for i in range(n):
        newton_euler_rhs_row(x[i], om[i], prm, rows[i])
    # the same kernel on the same numbers: bitwise equal
    np.testing.assert_allclose(batch, rows, rtol=0, atol=0)
    # broadcasting one rotor-speed row over N states, and per-row parameters
    prms = np.tile(prm, (n, 1))
    np.testing.assert_allclose(newton_euler_rhs(0.0, x, om[0], prms),
                               newton_euler_rhs(0.0, x, np.tile(om[0], (n, 1)), P), rtol=0, atol=0)


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="model = 'nope'"):
        simulate("nope", np.zeros((3, 4)), P, 1e-3)
    with pytest.raises(ValueError, match=r"omega_rotor shape \(3, 3\)"):
        simulate("newton_euler", np.zeros((3, 3)), P, 1e-3)
    with pytest.raises(ValueError, match="integrator = 'rk45'"):
        simulate("newton_euler", np.zeros((3, 4)), P, 1e-3, integrator="rk45")
