"""Saturation-aware allocation (quadsim.allocation): closed-form saturated cases and the priority order.

Units: most cases are written in w = Omega^2 with w_lo = 0 and w_hi = W, so a request is
(s, p24, p13, y) = (T / b, tau_x / (L b), tau_y / (L b), tau_z / d) in multiples of W (module docstring).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from quadsim.allocation import allocate
from quadsim.mixer import allocation_matrix
from quadsim.params import QuadParams

# The PX4 x500's rotor constants (docs/x500.md) in quadsim's plus layout.
B, D, L = 8.54858e-6, 0.016 * 8.54858e-6, 0.246
OMAX = 1000.0
W = OMAX**2
A = allocation_matrix(QuadParams(b=B, d=D, arm_m=L))  # [T, tx, ty, tz] = A @ w


def wrench(s: float, p24: float, p13: float, y: float) -> tuple[float, np.ndarray]:
    """Thrust (N) and body torque (N m) of a request given in units of w."""
    return B * s, np.array([L * B * p24, L * B * p13, D * y])


def alloc(s, p24, p13, y, mode="priority", omin=0.0, omax=OMAX):
    t, q = wrench(s, p24, p13, y)
    w, unmet, sat = allocate(t, q, B, D, L, omin, omax, mode)
    return w, unmet, bool(sat)


def components(w: np.ndarray) -> np.ndarray:
    """(s, p24, p13, y) of squared speeds."""
    return np.array([w.sum(), w[1] - w[3], w[0] - w[2], -w[0] + w[1] - w[2] + w[3]])


# Results below are combinations of a handful of floating-point operations on numbers of size W:
# rtol 1e-12 (a few thousand ulps) for exact cases, atol 1e-12 W for quantities that are zero.
def close(a, b) -> None:
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * W)


def test_yaw_alone_saturating_leaves_thrust_roll_pitch_exact() -> None:
    # s = 1.2 W (30 % of max thrust), roll p24 = 0.2 W, yaw +3 W (needs w1 = w3 < 0).
    # By hand: y_max = min(s - 0 - 0, 4 W - 0.4 W - s) = 1.2 W, so w1 = w3 = 0, w2 = 0.7 W, w4 = 0.5 W.
    w, unmet, sat = alloc(1.2 * W, 0.2 * W, 0.0, 3.0 * W)
    assert sat
    close(w, [0.0, 0.7 * W, 0.0, 0.5 * W])
    close(components(w), [1.2 * W, 0.2 * W, 0.0, 1.2 * W])
    np.testing.assert_array_equal(unmet[:3], 0.0)  # thrust, roll, pitch untouched
    assert unmet[3] == pytest.approx((3.0 - 1.2) / 3.0, rel=1e-12)
    # The other direction: y_min = max(s - 4 W, 0.4 W - s) = -0.8 W; w1 = w3 = 0.5 W, w2 = 0.2 W, w4 = 0.
    w, unmet, _ = alloc(1.2 * W, 0.2 * W, 0.0, -3.0 * W)
    close(w, [0.5 * W, 0.2 * W, 0.5 * W, 0.0])
    assert unmet[3] == pytest.approx((3.0 - 0.8) / 3.0, rel=1e-12)


def test_yaw_at_mid_thrust_gets_half_the_rotors() -> None:
    # Hover-like mid thrust s = 2 W and a yaw of 4 W (w2 = w4 = 1.5 W asked): y = 2 W, w = (0, W, 0, W).
    w, unmet, _ = alloc(2.0 * W, 0.0, 0.0, 4.0 * W)
    close(w, [0.0, W, 0.0, W])
    assert unmet.tolist()[:3] == [0.0, 0.0, 0.0] and unmet[3] == pytest.approx(0.5, rel=1e-12)


def test_roll_beyond_authority_is_scaled_and_thrust_kept() -> None:
    # Roll 1.5 W exceeds the span R = W: scaled by 2/3 to W; mid thrust 2 W is kept exactly.
    w, unmet, _ = alloc(2.0 * W, 1.5 * W, 0.0, 0.0)
    close(w, [0.5 * W, W, 0.5 * W, 0.0])
    # Thrust is re-derived as 4 w_lo + 2 D = 2 W, which equals T / b up to the rounding of T = b s.
    assert unmet[0] == pytest.approx(0.0, abs=1e-12) and unmet[2] == 0.0 and unmet[3] == 0.0
    assert unmet[1] == pytest.approx(1.0 / 3.0, rel=1e-12)
    # With pitch too, both scale by the same factor (direction kept): (1.5, 0.75) W -> (1, 0.5) W.
    w, unmet, _ = alloc(2.0 * W, 1.5 * W, 0.75 * W, 0.0)
    close(components(w), [2.0 * W, W, 0.5 * W, 0.0])
    assert unmet[1] == pytest.approx(unmet[2], rel=1e-12)
    # Roll outranks thrust: asked at 80 % thrust, the full roll authority needs mid thrust.
    w, unmet, _ = alloc(3.2 * W, 1.5 * W, 0.0, 0.0)
    close(components(w), [2.0 * W, W, 0.0, 0.0])
    assert unmet[0] == pytest.approx(1.2 / 3.2, rel=1e-12)


def test_thrust_shifts_to_make_room_for_roll() -> None:
    # Full thrust 4 W with a feasible roll 0.8 W: s_max = 4 W - 2 (0.8 W) = 2.4 W; roll exact.
    w, unmet, _ = alloc(4.0 * W, 0.8 * W, 0.0, 0.0)
    close(w, [0.6 * W, W, 0.6 * W, 0.2 * W])
    assert unmet[1] == 0.0 and unmet[0] == pytest.approx(1.6 / 4.0, rel=1e-12)
    # Negative thrust request: the least feasible thrust, 2 |p| above 4 w_lo.
    w, unmet, _ = alloc(-1.0 * W, 0.3 * W, 0.0, 0.0, omin=100.0)
    lo = 100.0**2
    close(components(w), [4 * lo + 0.6 * W, 0.3 * W, 0.0, 0.0])


def test_requested_yaw_may_help_thrust_but_never_turns_round() -> None:
    # Low thrust s = 0.375 W with roll 0.25 W, pitch 0.1 W, yaw 0.25 W: infeasible as asked (w3 < 0).
    # With zero yaw the least thrust would be 4 w_lo + 2 D = 0.5 W; the requested yaw lifts pair (2, 4),
    # so s stays exact with y in [0.125, 0.175] W -> y = 0.175 W (by hand, module docstring step 2-3),
    # w = (0.1, 0.2625, 0, 0.0125) W.
    w, unmet, _ = alloc(0.375 * W, 0.25 * W, 0.1 * W, 0.25 * W)
    close(w, [0.1 * W, 0.2625 * W, 0.0, 0.0125 * W])
    assert unmet[0] == pytest.approx(0.0, abs=1e-12) and unmet[1] == 0.0 and unmet[2] == 0.0
    assert unmet[3] == pytest.approx(0.3, rel=1e-12)
    # A zero yaw request stays zero even when a yaw would buy thrust: s rises to 0.5 W instead.
    w, unmet, _ = alloc(0.375 * W, 0.25 * W, 0.1 * W, 0.0)
    close(components(w), [0.5 * W, 0.25 * W, 0.1 * W, 0.0])


def test_clip_loses_roll_where_priority_keeps_it() -> None:
    # s = 3.8 W and roll 0.8 W: the inverse asks w2 = 1.35 W. Clipping gives w2 = W, w4 = 0.55 W,
    # roll 0.45 W (44 % lost); priority keeps the roll and gives up thrust instead.
    w, unmet, sat = alloc(3.8 * W, 0.8 * W, 0.0, 0.0, mode="clip")
    assert sat
    close(w, [0.95 * W, W, 0.95 * W, 0.55 * W])
    assert unmet[1] == pytest.approx(0.35 / 0.8, rel=1e-12)
    w, unmet, sat = alloc(3.8 * W, 0.8 * W, 0.0, 0.0, mode="priority")
    assert sat and unmet[1] == 0.0
    close(components(w)[1], 0.8 * W)


@pytest.mark.parametrize("mode", ["clip", "priority"])
def test_unsaturated_requests_are_met_exactly(mode, rng: np.random.Generator) -> None:
    lo, hi = 150.0**2, W
    w_true = rng.uniform(lo, hi, size=(500, 4))
    wr = w_true @ A.T
    w, unmet, sat = allocate(wr[:, 0], wr[:, 1:], B, D, L, 150.0, OMAX, mode)
    # The inverse mixes four numbers <= W: relative error a few ulps of W on each w_j.
    np.testing.assert_allclose(w, w_true, rtol=1e-12, atol=1e-12 * W)
    assert not sat.any()
    np.testing.assert_array_equal(unmet, 0.0)


# ---- property test against an independent LP ------------------------------------------------------

C = np.array([[1, 1, 1, 1], [0, 1, 0, -1], [1, 0, -1, 0], [-1, 1, -1, 1]], dtype=float)  # (s, p24, p13, y)


def _lp(cost, rows, vals, lo, hi, sign=1.0, y_range=None):
    """min (sign * cost) @ w over lo <= w <= hi with C[rows] @ w = vals (and yaw in y_range); None if infeasible."""
    a_ub = b_ub = None
    if y_range is not None:
        a_ub, b_ub = np.array([C[3], -C[3]]), np.array([y_range[1], -y_range[0]])
    res = linprog(sign * np.asarray(cost, dtype=float), A_eq=C[rows] if rows else None,
                  b_eq=vals if rows else None, A_ub=a_ub, b_ub=b_ub, bounds=[(lo, hi)] * 4, method="highs")
    return None if res.status != 0 else sign * res.fun


def _feasible(rows, vals, lo, hi) -> bool:
    # Feasible with a margin: shrink the box by 1e-9 of the span so boundary cases do not hinge on
    # the LP's own tolerance.
    m = 1e-9 * (hi - lo)
    return _lp(np.zeros(4), rows, vals, lo + m, hi - m) is not None


req = st.tuples(st.floats(-1.0, 5.0), st.floats(-2.5, 2.5), st.floats(-2.5, 2.5), st.floats(-5.0, 5.0),
                st.floats(0.0, 0.6))


@settings(max_examples=120, deadline=None)
@given(req)
def test_priority_order_is_never_violated(r) -> None:
    lo, hi = (r[4] * OMAX) ** 2, W
    want = np.array(r[:4]) * W
    w, unmet, _ = alloc(*want, omin=r[4] * OMAX)
    assert np.all(w >= lo) and np.all(w <= hi)  # always feasible, exactly
    got = components(w)
    tol = 1e-9 * W
    # 1. roll/pitch: met whenever they fit alone; otherwise the largest common scale of the request.
    if _feasible([1, 2], want[1:3], lo, hi):
        np.testing.assert_allclose(got[1:3], want[1:3], atol=tol)
    else:
        k_max = (hi - lo) / np.abs(want[1:3]).max()
        np.testing.assert_allclose(got[1:3], k_max * want[1:3], atol=tol)
    # 2. thrust: the closest to the request that the achieved roll/pitch allow with a yaw between 0 and
    # the requested one (LP min and max of s): no yaw torque nobody asked for is made to gain thrust.
    yr = (min(0.0, want[3]), max(0.0, want[3]))
    s_min = _lp(C[0], [1, 2], got[1:3], lo, hi, y_range=yr)
    s_max = _lp(C[0], [1, 2], got[1:3], lo, hi, sign=-1.0, y_range=yr)
    assert s_min is not None and s_max is not None
    np.testing.assert_allclose(got[0], np.clip(want[0], s_min, s_max), atol=tol)
    # 3. yaw: the request if it fits with the achieved s, p24, p13; else the LP's extreme on its side.
    y_min = _lp(C[3], [0, 1, 2], got[:3], lo, hi)
    y_max = _lp(C[3], [0, 1, 2], got[:3], lo, hi, sign=-1.0)
    np.testing.assert_allclose(got[3], np.clip(want[3], y_min, y_max), atol=tol)
    assert min(0.0, want[3]) - tol <= got[3] <= max(0.0, want[3]) + tol  # same sign, never more
    # Shares are what they say: zero for a met component, |req - got| / |req| otherwise.
    for c in range(4):
        if abs(want[c]) > 1e-6 * W:
            assert unmet[c] == pytest.approx(abs(want[c] - got[c]) / abs(want[c]), abs=1e-8)


@settings(max_examples=60, deadline=None)
@given(req)
def test_clip_outputs_are_feasible_and_never_better_than_priority_on_roll_pitch(r) -> None:
    omin = r[4] * OMAX
    want = np.array(r[:4]) * W
    wc, uc, _ = alloc(*want, mode="clip", omin=omin)
    wp, up, _ = alloc(*want, mode="priority", omin=omin)
    assert np.all(wc >= omin**2) and np.all(wc <= W)
    # Priority puts roll/pitch first, so its larger roll/pitch shortfall cannot exceed clip's.
    assert max(up[1], up[2]) <= max(uc[1], uc[2]) + 1e-9


def test_bad_mode_and_limits_are_clear_errors() -> None:
    with pytest.raises(ValueError, match=r"control\.allocation = 'lsq': must be one of clip \| priority"):
        allocate(1.0, [0, 0, 0], B, D, L, 0.0, OMAX, "lsq")
    with pytest.raises(ValueError, match=r"need 0 <= omega_min < omega_max"):
        allocate(1.0, [0, 0, 0], B, D, L, 500.0, 400.0)
