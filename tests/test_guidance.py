"""Guidance laws against closed forms (Eqs. 25-38) and each other."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from quadsim import frames
from quadsim.guidance import body_velocity_s, bpg, lhg, lhg_time_to_go_s, pn_s

coord = st.floats(-200, 200, allow_nan=False)
speed = st.floats(0.0, 9.0, allow_nan=False)


def test_stationary_platform_bpg_equals_lhg(rng: np.random.Generator) -> None:
    # With v_T = 0 the collision triangle degenerates to the LOS: LHG must command what BPG does
    # (coherent LOS reading, alpha = beta = 0). Only rounding separates the two formulas.
    delta = rng.uniform(-100, 100, size=(500, 3))
    v_c = rng.uniform(0.5, 20, size=500)
    cmd_lhg, tgo = lhg(delta, np.zeros(3), v_c)
    cmd_bpg = bpg(-delta, np.zeros((500, 3)), np.zeros((500, 3)), v_c)
    np.testing.assert_allclose(cmd_lhg, cmd_bpg, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tgo, np.linalg.norm(delta, axis=1) / v_c, rtol=1e-12)
    # and both point along the LOS with magnitude v_C
    np.testing.assert_allclose(cmd_bpg, -delta / np.linalg.norm(delta, axis=1)[:, None] * v_c[:, None],
                               rtol=1e-12, atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(dx=coord, dy=coord, dz=st.floats(-20, 20), vtx=speed, vty=speed, vc=st.floats(1.0, 30.0))
def test_lhg_collision_triangle_closes(dx, dy, dz, vtx, vty, vc) -> None:
    # Where Eq. 37 has a positive root (v_C > v_T here), flying v_cmd for dt reaches T + v_T dt:
    # |v_T dt - Delta| = v_C dt, and the command points there. rtol 1e-10: the root is computed in
    # closed form, cancellation in sqrt(disc) - sigma costs a few digits at most.
    assume(math.hypot(dx, dy, dz) > 1e-3 and vc > math.hypot(vtx, vty) + 0.1)
    d = np.array([dx, dy, dz])
    vt = np.array([vtx, vty, 0.0])
    cmd, tgo = lhg(d, vt, vc)
    dt = tgo[0]
    assert dt > 0
    np.testing.assert_allclose(np.linalg.norm(vt * dt - d), vc * dt, rtol=1e-10)
    np.testing.assert_allclose(cmd[0] * dt, vt * dt - d, rtol=1e-9, atol=1e-9 * np.linalg.norm(d))


def test_eq37_without_root_falls_back_to_pursuit() -> None:
    # C at the origin, T 50 m ahead and running away faster than C can fly: no intercept.
    d = np.array([[-50.0, 0.0, 0.0]])
    vt = np.array([[10.0, 0.0, 0.0]])
    assert lhg_time_to_go_s(-50.0, 0.0, 0.0, 10.0, 0.0, 0.0, 5.0, 0) == 0.0
    cmd, tgo = lhg(d, vt, 5.0, no_root="pursuit")
    np.testing.assert_allclose(cmd, [[5.0, 0.0, 0.0]], atol=1e-12)
    # a crossing target with v_C < v_T: sigma^2 + (v_C^2 - v_T^2) dr^2 < 0 -> no real root
    d = np.array([[0.0, -50.0, 0.0]])
    vt = np.array([[0.0, 10.0, 0.0]])
    cmd, tgo = lhg(d, vt, 1.0, no_root="pursuit")
    assert tgo[0] == 0.0
    np.testing.assert_allclose(cmd, [[0.0, 1.0, 0.0]], atol=1e-12)


def test_flight_path_sign_convention() -> None:
    # Eq. 38 with z up: a platform above C must give a climbing command (gamma < 0 in Eq. 33).
    cmd, _ = lhg(np.array([[-10.0, 0.0, -2.0]]), np.zeros(3), 1.0)
    assert cmd[0, 2] > 0
    cmd = bpg(np.array([[10.0, 0.0, 2.0]]), np.zeros(3), np.zeros(3), 1.0)
    assert cmd[0, 2] > 0


def test_literal_los_reading_as_printed() -> None:
    # Eqs. 25-26 with Eqs. 3-4 as printed: psi_c = atan(dz/dx), theta_c = atan(dy/dx).
    r = np.array([[40.0, 30.0, 2.0]])
    psi_c, theta_c = math.atan(2.0 / 40.0), math.atan(30.0 / 40.0)
    expect = 3.0 * np.array([math.cos(psi_c) * math.cos(theta_c), math.sin(psi_c) * math.cos(theta_c),
                             -math.sin(theta_c)])
    np.testing.assert_allclose(bpg(r, np.zeros(3), np.zeros(3), 3.0, los="literal")[0], expect, rtol=1e-12)


def test_eqs_29_31_are_the_body_components(rng: np.random.Generator) -> None:
    # u, v, w of Eqs. 29-31 equal R(phi, theta, psi)^T v computed independently from the quaternion.
    for _ in range(200):
        e = rng.uniform([-1.2, -1.2, -3], [1.2, 1.2, 3])
        v = rng.uniform(-20, 20, 3)
        expect = frames.world_to_body(frames.quat_from_euler321(e), v)
        np.testing.assert_allclose(body_velocity_s(*v, *e), expect, rtol=1e-12, atol=1e-12)


def test_bpg_actual_aero_angles_reproduce_velocity_heading() -> None:
    # Reading "actual": eta = psi_c + beta / cos(theta_c). Level flight at heading chi with psi = 0
    # gives beta = chi, so the command heading is psi_c + chi: the measured heading is added, not
    # removed (docs/paper-notes.md). Checked against the closed form.
    chi = math.radians(30)
    v = 5.0 * np.array([math.cos(chi), math.sin(chi), 0.0])
    cmd = bpg(np.array([10.0, 0.0, 0.0]), v, np.zeros(3), 5.0, aero_angles="actual")[0]
    np.testing.assert_allclose(math.atan2(cmd[1], cmd[0]), chi, rtol=1e-12)


def test_pn_keeps_direction_when_los_does_not_rotate() -> None:
    # Collision course: the LOS rate r x r_dot is zero, so PN leaves the command direction alone.
    u = np.array([1.0, 0.0, 0.0])
    out = pn_s(50.0, 0.0, 0.0, -10.0, 0.0, 0.0, *u, 3.0, 1e-3)
    np.testing.assert_allclose(out, u, atol=1e-15)
    # A rotating LOS turns the direction at N times the LOS rate (small step: first order).
    r = np.array([50.0, 0.0, 0.0])
    rdot = np.array([0.0, 5.0, 0.0])  # LOS rate = 5/50 = 0.1 rad/s about +z
    out = np.array(pn_s(*r, *rdot, *u, 3.0, 1e-4))
    np.testing.assert_allclose(math.atan2(out[1], out[0]), 3.0 * 0.1 * 1e-4, rtol=1e-6)


@pytest.mark.parametrize("los", ["coherent", "literal", "swapped"])
def test_bpg_magnitude_is_v_c(los: str, rng: np.random.Generator) -> None:
    r = rng.uniform([1, -50, -5], [100, 50, 5], size=(100, 3))
    cmd = bpg(r, np.zeros((100, 3)), np.zeros((100, 3)), 7.0, los=los)
    np.testing.assert_allclose(np.linalg.norm(cmd, axis=1), 7.0, rtol=1e-12)
