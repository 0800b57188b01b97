"""The plant (quadsim.plant) against independent codings of its closed forms."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from quadsim import frames, kernel, mixer, plant
from quadsim.config import Config
from quadsim.layout import NV, I
from quadsim.layout import P as V
from quadsim.params import QuadParams

Q = QuadParams()


def _newton_euler_numpy(q: QuadParams, quat, vel, omega_b, c, f_w, t_w, h) -> tuple[np.ndarray, np.ndarray]:
    """The module docstring's equations with rotation matrices and cross products (NumPy)."""
    R = frames.quat_wxyz_to_rotmat(np.asarray(quat) / np.linalg.norm(quat))
    b, d, L = q.b, q.d, q.arm_m
    thrust = np.sum(c)
    tau = np.array([L * (c[1] - c[3]), L * (c[0] - c[2]), d / b * (-c[0] + c[1] - c[2] + c[3])])
    J = np.diag([q.jx, q.jy, q.jz])
    acc = (R @ np.array([0.0, 0.0, thrust]) - np.array(q.lin_damping) * vel + f_w) / q.mass_kg
    acc[2] -= q.g
    lmom = J @ omega_b + np.array([0.0, 0.0, h])
    wdot = np.linalg.solve(J, tau + R.T @ t_w - np.cross(omega_b, lmom) - np.array(q.rot_damping) * omega_b)
    return acc, wdot


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1),
       st.lists(st.floats(-20.0, 20.0), min_size=3, max_size=3),
       st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3),
       st.lists(st.floats(-10.0, 60.0), min_size=4, max_size=4),
       st.floats(-0.5, 0.5))
def test_accelerations_match_an_independent_coding(quat, vel, omega_b, c, h) -> None:
    quat = np.array(quat) * 1.3  # unnormalised, as an integrator's stage quaternion is
    vel, omega_b, c = np.array(vel), np.array(omega_b), np.array(c)
    f_w, t_w = np.array([10.0, -20.0, 5.0]), np.array([3.0, -2.0, 1.0])
    p = plant.vehicle_row(Q)[None]
    thrust, tx, ty, tz = plant.wrench_s(*c, Q.b, Q.d, Q.arm_m)
    out = plant.accel_s(p, 0, 1 / Q.mass_kg, 1 / Q.jx, 1 / Q.jy, 1 / Q.jz, *quat, *vel, *omega_b, thrust, tx, ty,
                        tz, *f_w, *t_w, h)
    acc, wdot = _newton_euler_numpy(Q, quat, vel, omega_b, c, f_w, t_w, h)
    # two codings of the same closed forms: equal to round-off (magnitudes up to ~1e3)
    np.testing.assert_allclose(out[:3], acc, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(out[3:], wdot, rtol=1e-12, atol=1e-10)


def test_wrench_is_eqs_13_to_16() -> None:
    w = np.array([1.0, 2.0, 3.0, 5.0]) * 1e4  # Omega_j^2
    c = Q.b * w
    got = plant.wrench_s(*c, Q.b, Q.d, Q.arm_m)
    b, d, L = Q.b, Q.d, Q.arm_m
    expected = [b * w.sum(), L * b * (w[1] - w[3]), L * b * (w[0] - w[2]), d * (-w[0] + w[1] - w[2] + w[3])]
    np.testing.assert_allclose(got, expected, rtol=1e-14)


def test_quaternion_derivative_is_half_q_times_omega() -> None:
    q = np.array([0.9, 0.1, -0.2, 0.3])
    w = np.array([0.3, -0.4, 0.7])
    # 1/2 q (x) [0, w] by the Hamilton product written as a matrix
    qw, qx, qy, qz = q
    m = np.array([[-qx, -qy, -qz], [qw, -qz, qy], [qz, qw, -qx], [-qy, qx, qw]])
    np.testing.assert_allclose(plant.quat_dot_s(*q, *w), 0.5 * m @ w, rtol=1e-15)


def test_rotor_thrust_and_momentum() -> None:
    assert plant.rotor_thrust_s(Q.b, -300.0) == -Q.b * 9e4
    p = plant.vehicle_row(Q)[None]
    om = (100.0, 200.0, 300.0, 400.0)
    np.testing.assert_allclose(plant.rotor_momentum_s(p, 0, *om), Q.jv * np.dot(Q.spin_sign, om), rtol=1e-15)


def test_apply_rotors_writes_ctrl_and_hinges() -> None:
    p = plant.vehicle_row(Q)[None]
    idx = np.zeros(len(I), dtype=np.int64)
    idx[I.QVR1 : I.QVR1 + 4] = (6, 7, 8, 9)
    ctrl, qvel = np.zeros((1, 4)), np.zeros((1, 10))
    w = (9e4, -4e4, 0.0, 1e6)
    om = plant.apply_rotors_s(p, 0, *w, ctrl, qvel, 0, idx, 0.25)
    np.testing.assert_array_equal(om, [300.0, -200.0, 0.0, 1000.0])
    np.testing.assert_array_equal(ctrl[0], Q.b * np.array(w))
    # absolute spin s_j Omega_j: hinge rate + body yaw rate
    np.testing.assert_allclose(qvel[0, 6:] + 0.25, np.array(Q.spin_sign) * om, rtol=1e-15)


def test_physical_actuator_clamps_like_the_ctrlrange() -> None:
    assert plant.actuator_thrust_s(-1.0, True, 50.0) == 0.0
    assert plant.actuator_thrust_s(60.0, True, 50.0) == 50.0
    assert plant.actuator_thrust_s(-1.0, False, 50.0) == -1.0


def test_one_parameter_layout() -> None:
    # the kernels' P row starts with the plant's vector; the ODE models read the same vector
    np.testing.assert_array_equal(kernel.pack(Config())[:NV], plant.vehicle_row(Q))
    assert plant.vehicle_row(Q)[V.JZ] == Q.jz and plant.vehicle_row(Q)[V.SP2] == Q.spin_sign[1]
    # the mixer's matrix is the plant's map of each rotor alone
    np.testing.assert_allclose(mixer.allocation_matrix(Q) @ np.array([1.0, 2.0, 3.0, 5.0]),
                               plant.wrench_s(*(Q.b * np.array([1.0, 2.0, 3.0, 5.0])), Q.b, Q.d, Q.arm_m),
                               rtol=1e-14)
