"""The two-stage controller against closed forms (Eqs. 39-50)."""

from __future__ import annotations

import math

import numpy as np

from quadsim import control, frames
from quadsim.params import LoopGains


def test_gains_from_bandwidth() -> None:
    pi = LoopGains.pi_from_bandwidth(31.4, 0.707)
    pd = LoopGains.pd_from_bandwidth(94.2, 0.707)
    np.testing.assert_allclose([pi.kp, pi.ki_or_kd], [2 * 0.707 * 31.4, 31.4**2], rtol=1e-15)
    np.testing.assert_allclose([pd.kp, pd.ki_or_kd], [94.2**2, 2 * 0.707 * 94.2], rtol=1e-15)


def test_velocity_loop_follows_eq42() -> None:
    # Plant of Eq. 39 (x_dot = -c x + u) under Eq. 40 with a constant command: the error must obey
    # e'' + 2 zeta w e' + w^2 e = 0 with e(0) = 1 and e'(0) = -K_pp (the proportional kick).
    w, z, c = 31.4, 0.707, 0.01 / 2.0
    g = LoopGains.pi_from_bandwidth(w, z)
    dt, n = 1e-5, 30_000
    x, integ = np.zeros(3), (0.0, 0.0, 0.0)
    cmd = np.array([1.0, -2.0, 0.5])
    err = np.empty((n, 3))
    for k in range(n):
        e = cmd - x
        err[k] = e
        # the kernel's own functions: Eq. 40, then its integral advanced after u_p was formed
        u = np.array(control.velocity_pi_s(*x, *cmd, *integ, 0.0, 0.0, 0.0, g.kp, g.ki_or_kd, c, c, c, 0.0))
        integ = control.integrate_s(*integ, *e, dt, False)
        x = x + dt * (-c * x + u)
    t = np.arange(n) * dt
    wd = w * math.sqrt(1 - z * z)
    shape = np.exp(-z * w * t) * (np.cos(wd * t) - z * w / wd * np.sin(wd * t))
    # within 2 % of the step (STYLE.md); forward Euler at 1e-5 s costs ~w dt ~ 3e-4 of it.
    np.testing.assert_allclose(err, shape[:, None] * cmd, atol=0.02 * np.abs(cmd).max())
    np.testing.assert_allclose(err, shape[:, None] * cmd, atol=1e-3 * np.abs(cmd).max())


def test_attitude_from_thrust_round_trip(rng: np.random.Generator) -> None:
    # u = u_F * R(phi, theta, 0) e_z (Eqs. 20-22 with psi = 0) -> the same angles back.
    for _ in range(200):
        phi, theta = rng.uniform(-1.2, 1.2, 2)
        uf = rng.uniform(1, 30)
        u = uf * frames.quat_wxyz_to_rotmat(frames.quat_from_euler321([phi, theta, 0.0]))[:, 2]
        out = control.attitude_from_thrust_s(*u, 0.0, 1.5)
        np.testing.assert_allclose(out, (phi, theta, uf), rtol=1e-10, atol=1e-12)


def _euler_traj(t: float) -> np.ndarray:
    return np.array([0.4 * math.sin(1.3 * t), 0.3 * math.cos(0.7 * t), 0.5 * math.sin(0.9 * t + 0.2)])


def test_exact_torque_gives_the_euler_accelerations() -> None:
    # Independent check of the kinematics in torque_exact_s: for an Euler trajectory eta(t), the
    # body rates are omega = E(eta) eta_dot; with J = 1, h = 0, c = 0 the torque is
    # omega_dot + omega x omega = omega_dot, which we get by central differences of omega(t).
    def omega(t: float, h: float = 1e-6) -> np.ndarray:
        e = _euler_traj(t)
        ed = (_euler_traj(t + h) - _euler_traj(t - h)) / (2 * h)
        phi, th = e[0], e[1]
        return np.array([ed[0] - ed[2] * math.sin(th),
                         ed[1] * math.cos(phi) + ed[2] * math.cos(th) * math.sin(phi),
                         -ed[1] * math.sin(phi) + ed[2] * math.cos(th) * math.cos(phi)])

    for t in (0.0, 0.7, 1.9, 3.3):
        h = 1e-4
        e = _euler_traj(t)
        ed = (_euler_traj(t + h) - _euler_traj(t - h)) / (2 * h)
        edd = (_euler_traj(t + h) - 2 * e + _euler_traj(t - h)) / h**2
        w = omega(t)
        # check the rates first: euler_rates_s inverts E
        np.testing.assert_allclose(frames.euler_rates_s(e[0], e[1], *w), ed, rtol=1e-7, atol=1e-8)
        wdot = (omega(t + h) - omega(t - h)) / (2 * h)
        tau = control.torque_exact_s(*edd, e[0], e[1], *ed, *w, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
        # finite differences of finite differences: ~1e-6 absolute is what h = 1e-4 allows
        np.testing.assert_allclose(tau, wdot, atol=2e-6)


def test_paper_torque_cancels_b_s() -> None:
    # On the paper's plant (Eqs. 17-19, phi_ddot = b_s + u_s) the torque J (a - b_s) of Eq. 46 must
    # give exactly the requested accelerations a.
    jx, jy, jz, jv = 0.2, 0.2, 0.3, 1e-3
    cphi, cth, cpsi = 0.003, 0.003, 0.003
    a = np.array([3.0, -2.0, 0.5])
    rates = np.array([0.4, -1.1, 0.7])
    omega_e = 120.0
    tau = np.array(control.torque_paper_s(*a, *rates, omega_e, jx, jy, jz, jv, cphi, cth, cpsi))
    dphi, dth, dpsi = rates
    plant = np.array([
        -cphi / jx * dphi + (jy - jz) / jx * dpsi * dth + jv / jx * dth * omega_e + tau[0] / jx,  # Eq. 7
        -cth / jy * dth + (jz - jx) / jy * dpsi * dphi - jv / jy * dphi * omega_e + tau[1] / jy,  # Eq. 8
        -cpsi / jz * dpsi + (jx - jy) / jz * dth * dphi + tau[2] / jz,  # Eq. 9
    ])
    np.testing.assert_allclose(plant, a, rtol=1e-12)


def test_wrap() -> None:
    for a in (-7.0, -math.pi, 0.0, 3.0, math.pi, 10.0):
        w = control.wrap_s(a)
        assert -math.pi <= w <= math.pi
        np.testing.assert_allclose(math.cos(w), math.cos(a), atol=1e-12)
        np.testing.assert_allclose(math.sin(w), math.sin(a), atol=1e-12)


def test_rate_command_is_the_pd_of_eq46() -> None:
    # K_sd (rate_d - rate) with rate_d = (K_sp / K_sd) e + rate_ff equals K_sp e + K_sd (rate_ff - rate)
    g = LoopGains.pd_from_bandwidth(94.2, 0.707)
    e, ff, rate = 0.03, 0.4, -0.2
    rd = control.rate_command_s(g.kp, g.ki_or_kd, e, ff)
    np.testing.assert_allclose(g.ki_or_kd * (rd - rate), g.kp * e + g.ki_or_kd * (ff - rate), rtol=1e-14)


def test_limits_and_antiwindup() -> None:
    assert control.clip3_s(20.0, -20.0, 3.0, 15.0) == (15.0, -15.0, 3.0)
    phi, theta, hit = control.tilt_limit_s(0.2, -1.0, 0.5)
    assert (phi, theta, hit) == (0.2, -0.5, True)
    assert control.tilt_limit_s(0.2, 0.1, 0.5)[2] is False
    # anti-windup holds the horizontal integrals only; the vertical one always integrates
    assert control.integrate_s(1.0, 2.0, 3.0, 0.5, 0.5, 0.5, 0.1, True) == (1.0, 2.0, 3.05)
    np.testing.assert_allclose(control.integrate_s(1.0, 2.0, 3.0, 0.5, 0.5, 0.5, 0.1, False), (1.05, 2.05, 3.05))
    qvel = np.array([[20.0, -1.0, -30.0, 6.0, -7.0, 1.0]])
    control.state_limits_s(qvel, 0, 0, 15.0, 5.0)
    np.testing.assert_array_equal(qvel[0], [15.0, -1.0, -15.0, 5.0, -5.0, 1.0])


def test_collective_thrust_readings() -> None:
    from quadsim.layout import THRUST

    # norm: |u_p|; projection: u_pz / (c(phi) c(theta)), which keeps the vertical component exact
    assert control.collective_s(THRUST.norm, 12.0, 9.0, 0.9, 0.8) == 12.0
    np.testing.assert_allclose(control.collective_s(THRUST.projection, 12.0, 9.0, 0.9, 0.8), 9.0 / 0.72, rtol=1e-15)
    assert control.collective_s(THRUST.projection, 12.0, 9.0, 0.0, 0.8) == 9.0 / 1e-3
