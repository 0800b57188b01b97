"""Motor lag (quadsim.motor): exact first-order step response with separate up and down constants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadsim import motor

TAU_UP, TAU_DOWN = 0.0125, 0.025  # s, the PX4 x500 model's (docs/x500.md)


@pytest.mark.parametrize("h", [1e-3, 2.5e-3, 1e-2])
def test_step_up_then_down_matches_the_closed_form(h) -> None:
    """Step 100 -> 900 rad/s, then back to 200: Omega(t) = cmd + (Omega_0 - cmd) exp(-t / tau) at step ends."""
    n_up, n_down = 60, 80
    cmd = np.r_[np.full(n_up, 900.0), np.full(n_down, 200.0)]
    om = motor.response(100.0, cmd, h, TAU_UP, TAU_DOWN, 0.0, 1000.0)
    t_up = h * np.arange(n_up + 1)
    expected_up = 900.0 + (100.0 - 900.0) * np.exp(-t_up / TAU_UP)
    om_switch = expected_up[-1]
    t_down = h * np.arange(1, n_down + 1)
    expected_down = 200.0 + (om_switch - 200.0) * np.exp(-t_down / TAU_DOWN)
    # The recursion multiplies k factors exp(-h / tau): k roundings of ~1e-16 each on the error term,
    # <= 1e-14 relative to the speeds here; rtol 1e-12 is the brief's bound with margin.
    np.testing.assert_allclose(om[: n_up + 1], expected_up, rtol=1e-12)
    np.testing.assert_allclose(om[n_up + 1 :], expected_down, rtol=1e-12)
    # The time constants are the ones named: after one tau up the error is e^-1 of the step.
    k = round(TAU_UP / h)
    if abs(k * h - TAU_UP) < 1e-15:
        assert (900.0 - om[k]) / 800.0 == pytest.approx(math.exp(-1.0), rel=1e-12)


def test_no_lag_when_tau_is_zero() -> None:
    om = motor.response(100.0, [500.0, 300.0, 700.0], 1e-3, 0.0, 0.0, 0.0, 1000.0)
    np.testing.assert_array_equal(om, [100.0, 500.0, 300.0, 700.0])
    # Only the up direction lagged: the down step is immediate.
    om = motor.response(500.0, [200.0, 800.0], 1e-3, TAU_UP, 0.0, 0.0, 1000.0)
    assert om[1] == 200.0
    assert om[2] == pytest.approx(800.0 - 600.0 * math.exp(-1e-3 / TAU_UP), rel=1e-14)


def test_command_beyond_the_limits_is_clamped() -> None:
    om = motor.response(900.0, np.full(400, 5000.0), 1e-3, TAU_UP, TAU_DOWN, 50.0, 1000.0)
    assert om.max() <= 1000.0
    # It approaches the clamped command (1000) with tau_up, not 5000: after 400 ms the error is e^-32 of 100.
    assert om[-1] == pytest.approx(1000.0 - 100.0 * math.exp(-0.4 / TAU_UP), rel=1e-13)
    om = motor.response(100.0, np.full(400, -300.0), 1e-3, TAU_UP, TAU_DOWN, 50.0, 1000.0)
    assert om.min() >= 50.0
    assert om[-1] == pytest.approx(50.0 + 50.0 * math.exp(-0.4 / TAU_DOWN), rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(-2000, 3000), st.lists(st.floats(-2000, 3000), min_size=1, max_size=50),
       st.floats(1e-4, 0.05), st.floats(0, 0.1), st.floats(0, 0.1), st.floats(0, 500), st.floats(1, 1500))
def test_never_leaves_the_limits(om0, cmds, h, tau_up, tau_down, omin, span) -> None:
    omax = omin + span
    om = motor.response(om0, cmds, h, tau_up, tau_down, omin, omax)
    assert np.all(om[1:] >= omin) and np.all(om[1:] <= omax)


def test_bad_time_constant_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match=r"motor time constant = -0\.1: must be a finite number >= 0"):
        motor.decay(1e-3, -0.1)
    with pytest.raises(ValueError, match=r"motor step h = 0\.0: must be a finite number > 0"):
        motor.decay(0.0, 0.01)
