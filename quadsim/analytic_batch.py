"""Batched analytic backend: the exact Newton-Euler quadrotor vectorised over N, no MuJoCo.

The same :func:`quadsim.kernel.control_step` that flies the engine flies this model: the state lives
in arrays of the engine's layout (``qpos`` (N, 11) = [pos_w, quat wxyz, 4 rotor angles], ``qvel``
(N, 10) = [vel_w, omega_b, 4 rotor hinge rates], ``ctrl`` (N, 4), ``mocap_pos`` (N, 1, 3),
``mocap_quat`` (N, 1, 4), ``xfrc_applied`` (N, 2, 6) with the vehicle at body 1: the indices of the
MuJoCo scene, tests/test_batch.py checks them), and one compiled kernel per control period advances
the physics of a block of rows and then calls ``control_step`` on the block, on numba's threads.

Dynamics (the MuJoCo model's, written out; models/README.md)::

    m dv_w/dt     = R [0, 0, sum F_j] - K o v_w + f_w - m g e_z
    J domega_b/dt = tau + R^T t_w - omega_b x (J omega_b + h e_z) - c o omega_b
    dq/dt         = 1/2 q (x) [0, omega_b]

with F_j = ``ctrl_j`` (per-rotor thrust b Omega_j^2, signed; clamped to [0, b Omega_max^2] for
"physical" actuators, as MuJoCo's ctrlrange), tau = (L (F2 - F4), L (F1 - F3), (d/b)(-F1 + F2 - F3 +
F4)) from rotor positions 1 (-L, 0, 0), 2 (0, L, 0), 3 (L, 0, 0), 4 (0, -L, 0) and the actuator gears'
yaw +-d/b with signs (-, +, -, +) (Eqs. 13-16); (f_w, t_w) = ``xfrc_applied`` of the vehicle (world
force and torque, constant over the period); K = (K_x, K_y, K_z) and c = ``quad.rot_damping`` (the
free joint's dof damping); J = diag(J_x, J_y, J_z); and h = J_v sum_j s_j Omega_j the rotors' angular
momentum along body z, with Omega_j the kernel's signed rotor speeds (``S_OM1..4``) and s the spin
signs. The rotors spin freely on their hinges (no axial torque), so each rotor's absolute spin
s_j Omega_j holds over the period and the hinge rate is s_j Omega_j - r (the kernel writes it).

Integration replicates MuJoCo 4's RK4 at ``sim.dt_s``: the classical four-stage scheme on (pos,
quaternion components, velocities), the stage quaternions q0 + c h dq/dt left unnormalised (the
accelerations use their normalised rotation, as MuJoCo's kinematics do) and the quaternion normalised
after the step. (Checked against ``mj_step``: one step from a tumbling, disturbed state agrees to
2e-16; the group-exponential update of ``mj_integratePos`` differs from it by 4e-10.) The model is
then the engine's to round-off; what is left are floating point differences (MuJoCo's
composite-rigid-body solve vs these closed forms), which the closed loop amplifies where a run's
ending is decided on a threshold (docs/sweeps.md measures it). MuJoCo's warnings (a NaN or |x| > 1e10 in qpos, qvel or
qacc) are counted the same way and turn a timeout into ``diverged``, as on the engine.

Only ``sim.integrator = "rk4"`` (the default) and ``sim.mode = "intercept"`` (no contact: a touchdown
needs MuJoCo's) are modelled; a run with another integrator or mode, or with an
inertia the MJCF could not represent (:func:`quadsim.model.hub_inertia`), is an error record, so the
two backends accept the same configs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit, prange

from quadsim import kernel, loop, plant
from quadsim.config import Config
from quadsim.driver import Driver, OnResult, error_record, numba_threads, path_table, slots_for  # noqa: F401
from quadsim.layout import I as IX
from quadsim.layout import P as V
from quadsim.layout import S
from quadsim.refcount import borrowed, uncounted
from quadsim.schema import ST

PERIODS_PER_CALL = 64  # control periods of every row per kernel call (while runs are pending, a block
# stops after a period in which one of its runs ended, so that its slot is refilled)

# Engine layout of the arrays (the MuJoCo scene's indices; tests/test_batch.py compares them).
NQ, NV, NU, NBODY, NMOCAP = 11, 10, 4, 2, 1
BODY = 1
QPOS0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
MAXVAL = 1e10  # MuJoCo's mjMAXVAL: a state or acceleration beyond it is a warning
MINVAL = plant.MINVAL  # MuJoCo's mjMINVAL: a quaternion shorter than this normalises to the identity


QA, VA = 0, 0  # the free joint's first qpos and qvel entries
QVR = (6, 7, 8, 9)  # the rotor hinges' qvel entries
QPR = (7, 8, 9, 10)  # and their qpos entries


def model_indices() -> np.ndarray:
    """The kernel's I vector for these arrays."""
    a = np.zeros(kernel.NI, dtype=np.int64)
    a[IX.QPOS] = QA
    a[IX.QVEL] = VA
    a[IX.QVR1 : IX.QVR1 + 4] = QVR
    a[IX.QPR1 : IX.QPR1 + 4] = QPR
    a[IX.MOCAP] = -1  # the platform's pose is the kernel's (point T), nothing here reads a mocap body
    a[IX.BODY] = BODY
    a[IX.QPDK] = a[IX.QVDK] = -1  # no deck joints: the analytic backend has no contact (no touchdown mode)
    return a


# The shared kernel, compiled from its own code without reference counting (quadsim.refcount): the
# blocks below hand it borrowed views of the arrays that the caller of the launch holds.
_control_step_table = uncounted(kernel.control_step_table, "control_step_table_uncounted")


# ---- the model ----------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _bad(x: float) -> bool:
    return not (abs(x) <= MAXVAL)  # NaN compares false


@njit(cache=True, inline="always")
def _normalised(qw, qx, qy, qz):
    """q / |q|, or the identity where |q| < 1e-15 (MuJoCo's mju_normalize4; a diverging run's
    quaternion can overflow to zero norm, and a division by zero would raise in compiled code)."""
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if not n >= MINVAL:
        return 1.0, 0.0, 0.0, 0.0
    return qw / n, qx / n, qy / n, qz / n


@njit(cache=True, inline="always", error_model="numpy")
def _stage(P, i, im, ijx, ijy, ijz, q0, v0, w0, g, e, a, d, wrench, fw, tw, hz):  # noqa: ANN001, ANN201, N803
    """One RK4 stage at X0 + g K_prev (K_prev = (e, a, d): dq/dt, dv/dt, domega/dt of the stage before):
    the stage's (v, omega) and its derivatives (dq/dt, dv/dt, domega/dt). The stage quaternion is left
    unnormalised (the accelerations use its normalised rotation, as MuJoCo's kinematics do)."""
    qw, qx, qy, qz = q0[0] + g * e[0], q0[1] + g * e[1], q0[2] + g * e[2], q0[3] + g * e[3]
    vx, vy, vz = v0[0] + g * a[0], v0[1] + g * a[1], v0[2] + g * a[2]
    wx, wy, wz = w0[0] + g * d[0], w0[1] + g * d[1], w0[2] + g * d[2]
    ew, ex, ey, ez = plant.quat_dot_s(qw, qx, qy, qz, wx, wy, wz)
    ax, ay, az, dx, dy, dz = plant.accel_s(P, i, im, ijx, ijy, ijz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz,
                                           wrench[0], wrench[1], wrench[2], wrench[3], fw[0], fw[1], fw[2],
                                           tw[0], tw[1], tw[2], hz)
    return (vx, vy, vz), (wx, wy, wz), (ew, ex, ey, ez), (ax, ay, az), (dx, dy, dz)


# A row's step constants (AnalyticEngine.h): the step and what the step divides by, computed once per run
# with the very operations the step would apply (1 / m, 1 / J, h / 6), so the step gives the same bits.
K_H, K_SIXTH, K_IM, K_IJX, K_IJY, K_IJZ = range(6)
NK = 6


@njit(cache=True, inline="always")
def step_constants(h, p):  # noqa: ANN001, ANN201
    """(h, h / 6, 1 / m, 1 / J_x, 1 / J_y, 1 / J_z) of a step h s of the vehicle of parameter row p (NP,)."""
    return h, h / 6.0, 1.0 / p[V.M], 1.0 / p[V.JX], 1.0 / p[V.JY], 1.0 / p[V.JZ]


@njit(cache=True, inline="always")
def _row_constants(H, i):  # noqa: ANN001, ANN201, N803
    return H[i, K_H], H[i, K_SIXTH], H[i, K_IM], H[i, K_IJX], H[i, K_IJY], H[i, K_IJZ]


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_begin(i, P, om1, om2, om3, om4, qpos, qvel, ctrl, fx, fy, fz, twx, twy, twz, k):  # noqa: ANN001, ANN201, N803
    """Row i's step up to its first stage: (the row's constants, X0, the stage's derivatives K1, warning);
    k is the row's step constants (:func:`step_constants`)."""
    qa, va = QA, VA
    b, L = P[i, V.B], P[i, V.L]
    phys, hi = plant.is_physical(P, i), b * P[i, V.OMAX2]  # MuJoCo clamps ctrl to the ctrlrange
    thrust, tx, ty, tz = plant.wrench_s(plant.actuator_thrust_s(ctrl[i, 0], phys, hi),
                                        plant.actuator_thrust_s(ctrl[i, 1], phys, hi),
                                        plant.actuator_thrust_s(ctrl[i, 2], phys, hi),
                                        plant.actuator_thrust_s(ctrl[i, 3], phys, hi), b, P[i, V.DRAG], L)
    hz = plant.rotor_momentum_s(P, i, om1, om2, om3, om4)
    im, ijx, ijy, ijz = k[K_IM], k[K_IJX], k[K_IJY], k[K_IJZ]

    x0 = (qpos[i, qa], qpos[i, qa + 1], qpos[i, qa + 2])
    qw0, qx0, qy0, qz0 = qpos[i, qa + 3], qpos[i, qa + 4], qpos[i, qa + 5], qpos[i, qa + 6]
    vx0, vy0, vz0 = qvel[i, va], qvel[i, va + 1], qvel[i, va + 2]
    wx0, wy0, wz0 = qvel[i, va + 3], qvel[i, va + 4], qvel[i, va + 5]
    warn = 0
    for j in range(7):
        if _bad(qpos[i, qa + j]):
            warn = 1
    for j in range(6):
        if _bad(qvel[i, va + j]):
            warn = 1

    # stage 1 at the state
    e1 = plant.quat_dot_s(qw0, qx0, qy0, qz0, wx0, wy0, wz0)
    a1x, a1y, a1z, d1x, d1y, d1z = plant.accel_s(P, i, im, ijx, ijy, ijz,
                                          qw0, qx0, qy0, qz0, vx0, vy0, vz0,
                                          wx0, wy0, wz0, thrust, tx, ty, tz, fx, fy, fz, twx, twy, twz, hz)
    if _bad(a1x) or _bad(a1y) or _bad(a1z) or _bad(d1x) or _bad(d1y) or _bad(d1z):
        warn = 1
    const = ((im, ijx, ijy, ijz), (thrust, tx, ty, tz), (fx, fy, fz), (twx, twy, twz), hz)
    x0 = (x0, (qw0, qx0, qy0, qz0), (vx0, vy0, vz0), (wx0, wy0, wz0))
    return const, x0, (e1, (a1x, a1y, a1z), (d1x, d1y, d1z)), warn


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_stage(P, i, const, x0, g, k):  # noqa: ANN001, ANN201, N803
    """:func:`_stage` of row i at X0 + g K (k = (dq/dt, dv/dt, domega/dt) of the stage before)."""
    (im, ijx, ijy, ijz), wrench, fw, tw, hz = const
    _, q0, v0, w0 = x0
    e, a, d = k
    v, w, e_, a_, d_ = _stage(P, i, im, ijx, ijy, ijz, q0, v0, w0, g, e, a, d, wrench, fw, tw, hz)
    return v, w, (e_, a_, d_)


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_end(i, qpos, qvel, k, x0, k1, s2, s3, s4):  # noqa: ANN001, ANN201
    """Row i's RK4 combination of its stages, written in place (qpos normalised, the rotor hinges)."""
    h = k[K_H]
    qa, va = QA, VA
    (x0, y0, z0), (qw0, qx0, qy0, qz0), (vx0, vy0, vz0), (wx0, wy0, wz0) = x0
    (e1w, e1x, e1y, e1z), (a1x, a1y, a1z), (d1x, d1y, d1z) = k1
    (vx2, vy2, vz2), (wx2, wy2, wz2), ((e2w, e2x, e2y, e2z), (a2x, a2y, a2z), (d2x, d2y, d2z)) = s2
    (vx3, vy3, vz3), (wx3, wy3, wz3), ((e3w, e3x, e3y, e3z), (a3x, a3y, a3z), (d3x, d3y, d3z)) = s3
    (vx4, vy4, vz4), (wx4, wy4, wz4), ((e4w, e4x, e4y, e4z), (a4x, a4y, a4z), (d4x, d4y, d4z)) = s4
    s = k[K_SIXTH]
    qpos[i, qa] = x0 + s * (vx0 + 2.0 * vx2 + 2.0 * vx3 + vx4)
    qpos[i, qa + 1] = y0 + s * (vy0 + 2.0 * vy2 + 2.0 * vy3 + vy4)
    qpos[i, qa + 2] = z0 + s * (vz0 + 2.0 * vz2 + 2.0 * vz3 + vz4)
    nw = qw0 + s * (e1w + 2.0 * e2w + 2.0 * e3w + e4w)
    nx = qx0 + s * (e1x + 2.0 * e2x + 2.0 * e3x + e4x)
    ny = qy0 + s * (e1y + 2.0 * e2y + 2.0 * e3y + e4y)
    nz = qz0 + s * (e1z + 2.0 * e2z + 2.0 * e3z + e4z)
    # normalised after the step, as MuJoCo does
    qpos[i, qa + 3], qpos[i, qa + 4], qpos[i, qa + 5], qpos[i, qa + 6] = _normalised(nw, nx, ny, nz)
    qvel[i, va] = vx0 + s * (a1x + 2.0 * a2x + 2.0 * a3x + a4x)
    qvel[i, va + 1] = vy0 + s * (a1y + 2.0 * a2y + 2.0 * a3y + a4y)
    qvel[i, va + 2] = vz0 + s * (a1z + 2.0 * a2z + 2.0 * a3z + a4z)
    qvel[i, va + 3] = wx0 + s * (d1x + 2.0 * d2x + 2.0 * d3x + d4x)
    qvel[i, va + 4] = wy0 + s * (d1y + 2.0 * d2y + 2.0 * d3y + d4y)
    qvel[i, va + 5] = wz0 + s * (d1z + 2.0 * d2z + 2.0 * d3z + d4z)
    # rotor hinges: no axial torque, so the hinge acceleration is -domega_z and each stage's hinge rate
    # is its start value minus that stage's change of r
    dr = s * ((wz2 - wz0) * 2.0 + (wz3 - wz0) * 2.0 + (wz4 - wz0))
    ddr = s * (d1z + 2.0 * d2z + 2.0 * d3z + d4z)
    for j in range(4):
        vr, pr = QVR[j], QPR[j]
        v0 = qvel[i, vr]
        qpos[i, pr] += h * v0 - dr
        qvel[i, vr] = v0 - ddr


@njit(cache=True, inline="always", error_model="numpy")
def _rk4(i, P, om1, om2, om3, om4, qpos, qvel, ctrl, fx, fy, fz, twx, twy, twz, k):
    """One classical RK4 step of row i, in place (module docstring): Omega_j = om*, the vehicle's applied
    world force and torque (fx, fy, fz, twx, twy, twz), k the row's step constants (:func:`step_constants`:
    the step h and what the step divides by, once per run). Returns 1 for a MuJoCo-style
    warning (a bad state or acceleration), else 0. Rows are indexed, not sliced: no views per step; the
    columns are this backend's (:func:`model_indices`), constants the compiler folds."""
    const, x0, k1, warn = _rk4_begin(i, P, om1, om2, om3, om4, qpos, qvel, ctrl, fx, fy, fz, twx, twy, twz, k)
    # stages 2, 3, 4 at X0 + (h/2) K1, X0 + (h/2) K2, X0 + h K3
    h = k[K_H]
    s2 = _rk4_stage(P, i, const, x0, 0.5 * h, k1)
    s3 = _rk4_stage(P, i, const, x0, 0.5 * h, s2[2])
    s4 = _rk4_stage(P, i, const, x0, h, s3[2])
    _rk4_end(i, qpos, qvel, k, x0, k1, s2, s3, s4)
    return warn


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_two(i, j, P, S_, qpos, qvel, ctrl, xfrc, bq, ki, kj):  # noqa: ANN001, ANN201, N803
    """:func:`_rk4` of rows i and j (of the same step h), their stages interleaved so that the two rows'
    chains of dependent operations overlap. Returns the two warning flags."""
    ci, xi, k1i, wi = _rk4_begin(i, P, S_[i, S.OM1], S_[i, S.OM2], S_[i, S.OM3], S_[i, S.OM4], qpos, qvel, ctrl,
                                 xfrc[i, bq, 0], xfrc[i, bq, 1], xfrc[i, bq, 2], xfrc[i, bq, 3], xfrc[i, bq, 4],
                                 xfrc[i, bq, 5], ki)
    cj, xj, k1j, wj = _rk4_begin(j, P, S_[j, S.OM1], S_[j, S.OM2], S_[j, S.OM3], S_[j, S.OM4], qpos, qvel, ctrl,
                                 xfrc[j, bq, 0], xfrc[j, bq, 1], xfrc[j, bq, 2], xfrc[j, bq, 3], xfrc[j, bq, 4],
                                 xfrc[j, bq, 5], kj)
    h = ki[K_H]
    g = 0.5 * h
    s2i = _rk4_stage(P, i, ci, xi, g, k1i)
    s2j = _rk4_stage(P, j, cj, xj, g, k1j)
    s3i = _rk4_stage(P, i, ci, xi, g, s2i[2])
    s3j = _rk4_stage(P, j, cj, xj, g, s2j[2])
    s4i = _rk4_stage(P, i, ci, xi, h, s3i[2])
    s4j = _rk4_stage(P, j, cj, xj, h, s3j[2])
    _rk4_end(i, qpos, qvel, ki, xi, k1i, s2i, s3i, s4i)
    _rk4_end(j, qpos, qvel, kj, xj, k1j, s2j, s3j, s4j)
    return wi, wj


@njit(cache=True)
def rk4_step_row(p, om, qpos, qvel, ctrl, xf, I, h):
    """:func:`_rk4` on one row given as 1-D arrays: p (NP,), om (4,) rad/s, qpos (11,), qvel (10,),
    ctrl (4,) N, xf (6,) world force N and torque N m; in place, returns the warning flag. The columns
    are this backend's: I must be :func:`model_indices` (the kernel's index vector, taken for its callers)."""
    return _rk4(0, p.reshape((1, p.size)), om[0], om[1], om[2], om[3], qpos.reshape((1, qpos.size)),
                qvel.reshape((1, qvel.size)), ctrl.reshape((1, ctrl.size)), xf[0], xf[1], xf[2], xf[3], xf[4], xf[5],
                step_constants(h, p))


@njit(cache=True, inline="always", error_model="numpy")
def _advance_block(lo, hi, P, S_, qpos, qvel, ctrl, mpos, mquat, xfrc, I, logbuf, ptab, H, NSUB, WARN):  # noqa: N803
    """One period of rows lo..hi-1: the kernel's decision, then the physics of the rows still RUNNING.
    logbuf is (N, T, NCOL) when logging, else (1, 1, NCOL); ptab (N or 1, K, 7)."""
    do_log = logbuf.shape[0] == P.shape[0] and logbuf.shape[1] > 1
    lb = logbuf[lo:hi] if do_log else logbuf
    tab = ptab[lo:hi] if ptab.shape[0] > 1 else ptab
    n = _control_step_table(P[lo:hi], S_[lo:hi], qpos[lo:hi], qvel[lo:hi], ctrl[lo:hi], mpos[lo:hi],
                                  mquat[lo:hi], xfrc[lo:hi], I, do_log, lb, tab)
    bq = I[IX.BODY]
    held = -1  # a RUNNING row waiting for a partner: rows of the same step go in pairs (_rk4_two)
    for i in range(lo, hi + 1):
        if i < hi:
            if S_[i, S.STATUS] != ST.RUNNING:
                continue
            if held < 0:
                held = i
                continue
            if NSUB[i] == NSUB[held] and H[i, K_H] == H[held, K_H]:
                ka, kb = _row_constants(H, held), _row_constants(H, i)
                for _ in range(NSUB[i]):
                    wa, wb = _rk4_two(held, i, P, S_, qpos, qvel, ctrl, xfrc, bq, ka, kb)
                    WARN[held] += wa
                    WARN[i] += wb
                held = -1
                continue
        if held >= 0:  # the row left without a partner (the last, or one of another step)
            for _ in range(NSUB[held]):
                WARN[held] += _rk4(held, P, S_[held, S.OM1], S_[held, S.OM2], S_[held, S.OM3], S_[held, S.OM4],
                                   qpos, qvel, ctrl, xfrc[held, bq, 0], xfrc[held, bq, 1], xfrc[held, bq, 2],
                                   xfrc[held, bq, 3], xfrc[held, bq, 4], xfrc[held, bq, 5],
                                   _row_constants(H, held))
            held = i if i < hi else -1
    return n


@njit(cache=True, error_model="numpy", _nrt=False)
def _advance_block_many(lo, hi, nmax, stop_on_end, P, S_, qpos, qvel, ctrl, mpos, mquat, xfrc, I, logbuf, ptab, H,  # noqa: N803
                        NSUB, WARN):
    """Up to nmax periods of rows lo..hi-1; stops after a period in which one of them ended when
    ``stop_on_end``, or when none is left. Returns the rows still RUNNING. Compiled without reference
    counting, on borrowed views (quadsim.refcount): the caller of the launch holds the arrays."""
    P, S_, qpos, qvel, ctrl = borrowed(P), borrowed(S_), borrowed(qpos), borrowed(qvel), borrowed(ctrl)
    mpos, mquat, xfrc, I, logbuf = borrowed(mpos), borrowed(mquat), borrowed(xfrc), borrowed(I), borrowed(logbuf)
    ptab, H, NSUB, WARN = borrowed(ptab), borrowed(H), borrowed(NSUB), borrowed(WARN)
    n0 = 0
    for i in range(lo, hi):
        if S_[i, S.STATUS] == ST.RUNNING:
            n0 += 1
    left = n0
    for _ in range(nmax):
        if left == 0:
            break
        left = _advance_block(lo, hi, P, S_, qpos, qvel, ctrl, mpos, mquat, xfrc, I, logbuf, ptab, H, NSUB, WARN)
        if stop_on_end and left < n0:
            break
    return left


@njit(cache=True, parallel=True, nogil=True)
def advance_parallel(nmax, stop_on_end, nblk, P, S_, qpos, qvel, ctrl, mpos, mquat, xfrc, I, logbuf, ptab, H,  # noqa: N803
                     NSUB, WARN):
    """Up to nmax control periods of every RUNNING row (control_step, then physics) in nblk blocks on
    numba's threads, one launch for all of them: rows are independent, so each block runs its own
    periods (and stops after one in which a run of it ended, when ``stop_on_end``: its slot can then
    be refilled). Returns the rows still RUNNING."""
    n = P.shape[0]
    counts = np.zeros(nblk, dtype=np.int64)
    for b in prange(nblk):
        counts[b] = _advance_block_many(b * n // nblk, (b + 1) * n // nblk, nmax, stop_on_end, P, S_, qpos, qvel,
                                        ctrl, mpos, mquat, xfrc, I, logbuf, ptab, H, NSUB, WARN)
    return counts.sum()


@njit(cache=True, nogil=True)
def advance_serial(nmax, stop_on_end, P, S_, qpos, qvel, ctrl, mpos, mquat, xfrc, I, logbuf, ptab, H, NSUB,  # noqa: N803
                   WARN):
    """advance_parallel on one thread."""
    return _advance_block_many(0, P.shape[0], nmax, stop_on_end, P, S_, qpos, qvel, ctrl, mpos, mquat, xfrc,
                               I, logbuf, ptab, H, NSUB, WARN)


def _step_constants_py(h: float, p: np.ndarray) -> tuple[float, ...]:
    """:func:`step_constants` in Python (the same IEEE operations, so the same bits)."""
    return h, h / 6.0, 1.0 / float(p[V.M]), 1.0 / float(p[V.JX]), 1.0 / float(p[V.JY]), 1.0 / float(p[V.JZ])


# ---- backend ------------------------------------------------------------------------------------
class AnalyticEngine:
    """The analytic model's state arrays for nslots rows (engine layout, module docstring), a backend of
    :mod:`quadsim.loop`: its periods run in one compiled call, on nblk blocks of rows in parallel."""

    def __init__(self, nslots: int, nblk: int = 1) -> None:
        self.qpos = np.zeros((nslots, NQ))
        self.qvel = np.zeros((nslots, NV))
        self.ctrl = np.zeros((nslots, NU))
        self.mocap_pos = np.zeros((nslots, NMOCAP, 3))
        self.mocap_quat = np.zeros((nslots, NMOCAP, 4))
        self.xfrc = np.zeros((nslots, NBODY, 6))
        self.h = np.zeros((nslots, NK))  # each row's step constants (step_constants)
        self.nsub = np.ones(nslots, dtype=np.int64)
        self.warn = np.zeros(nslots, dtype=np.int64)
        self.I = model_indices()
        self.nblk = int(nblk)
        self.errors: dict[int, str] = {}
        self._nolog = np.zeros((1, 1, kernel.NCOL))

    def reset(self, slots: np.ndarray) -> None:
        self.qpos[slots] = QPOS0
        self.qvel[slots] = 0.0
        self.ctrl[slots] = 0.0
        self.mocap_pos[slots] = 0.0
        self.mocap_quat[slots] = (1.0, 0.0, 0.0, 0.0)
        self.xfrc[slots] = 0.0
        self.warn[slots] = 0

    def warned(self, slot: int) -> bool:
        return bool(self.warn[slot] > 0)

    def advance(self, runs: loop.Runs, nmax: int, stop_on_end: bool = False) -> int:
        args = (runs.P, runs.S, self.qpos, self.qvel, self.ctrl, self.mocap_pos, self.mocap_quat, self.xfrc,
                self.I, self._nolog if runs.logbuf is None else runs.logbuf, runs.ptab, self.h, self.nsub,
                self.warn)
        if self.nblk == 1:
            return int(advance_serial(nmax, stop_on_end, *args))
        return int(advance_parallel(nmax, stop_on_end, self.nblk, *args))


class AnalyticDriver(Driver):
    """The slot loop of :class:`quadsim.driver.Driver` on an :class:`AnalyticEngine`, many periods a call.

    While runs are pending, a block of rows stops after a period in which one of its runs ended (the slot
    is refilled before the next call); rows then differ in step count, which nothing requires to be equal.
    """

    def __init__(self, nslots: int, chunk: int | None = None, nthread: int = 0, **kw) -> None:  # noqa: ANN003
        if nthread > 1:
            import numba

            numba.set_num_threads(min(nthread, numba.config.NUMBA_NUM_THREADS))
        nblk = 1 if nthread == 1 or nslots < 64 else 4 * max(1, numba_threads())
        if nblk > 1:  # blocks of <= 512 rows: a block's periods then run from cache
            nblk = max(nblk, nslots // 512)
        super().__init__(AnalyticEngine(nslots, nblk), nslots, **kw)
        # periods per kernel call: about 0.1 s of work at N = 16384, so Ctrl-C is seen promptly
        self.nmax = int(chunk) if chunk is not None else PERIODS_PER_CALL

    def _prepare(self, slot: int, cfg: Config) -> None:
        # (a vehicle the engine's MJCF cannot represent never gets here: QuadParams refuses to be built,
        # quadsim.params.QuadParams._check_hub, so both backends give the same error record)
        if cfg.sim.integrator != "rk4":
            raise ValueError(f"sim.integrator = {cfg.sim.integrator!r}: the analytic backend models rk4 only")
        if cfg.sim.mode != "intercept":
            raise ValueError(f"sim.mode = {cfg.sim.mode!r}: the analytic backend has no contact; use the engine")
        super()._prepare(slot, cfg)
        self.phys.h[slot] = _step_constants_py(cfg.sim.dt_s, self.runs.P[slot])
        self.phys.nsub[slot] = self.nsub[slot]


def run_analytic(cfgs: Sequence[Config], batch: int = 16384, *, nthread: int = 0, chunk: int | None = None,
                 on_result: OnResult | None = None, trajectories: bool = False,
                 platform_fn: Any = None) -> list[dict[str, Any]]:
    """Run configs on the analytic model, all in one batch of up to ``batch`` rows (P rows carry every
    vehicle parameter, so runs with different ``quad.*`` or ``sim.*`` share it); records in input order."""
    out: list[dict[str, Any] | None] = [None] * len(cfgs)

    def done(i: int, rec: dict[str, Any]) -> None:
        out[i] = rec
        if on_result is not None:
            on_result(i, rec)

    if not cfgs:
        return []
    nslots = slots_for(cfgs, batch, trajectories)
    AnalyticDriver(nslots, chunk, nthread, trajectories=trajectories, ptab=path_table(cfgs, platform_fn)
                   ).run(iter(enumerate(cfgs)), done)
    return out  # type: ignore[return-value]
