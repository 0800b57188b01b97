"""Random disturbing force and torque (Sec. 8: maximum amplitudes 100 N and 50 N m), drawn in the kernel.

Sample ``s`` of a run (held for ``disturbance.hold_s``: control steps ``s hold .. (s + 1) hold - 1``) is
a pure function of (``sim.seed``, s): the force along world x, y, z comes from block s of the
counter-based stream :data:`quadsim.rng.STREAM_FORCE`, the torque about body x, y, z from block s of
:data:`quadsim.rng.STREAM_TORQUE` (Philox4x64-10 keyed by the seed, :mod:`quadsim.rng`). The kernel
draws each sample when it needs it, so a single run, a batched run and the analytic backend see the
same disturbance without any per-run generator or stored stream, and the draws cost no Python.

Distributions (``disturbance.distribution``), from the block's four uniforms u (or normals z):

- ``uniform``: -max + 2 max u, in [-max, max);
- ``normal``: max clip(z / 3, -1, 1) (sigma = max / 3), z from Box-Muller on the same block;
- ``bang``: -max where u < 1/2, else +max.

Only the first three numbers of each block are used (x, y, z).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quadsim import rng
from quadsim.layout import DIST, code
from quadsim.params import DisturbanceParams


@njit(cache=True, inline="always")
def _three(x0, x1, x2, x3, dist_code: float, amp: float) -> tuple[float, float, float]:  # noqa: ANN001
    """x, y, z of a sample from the four words of its block."""
    if dist_code == DIST.normal:
        z0, z1, z2, _ = rng.normal4_words_s(x0, x1, x2, x3)
        return (amp * max(-1.0, min(1.0, z0 / 3.0)), amp * max(-1.0, min(1.0, z1 / 3.0)),
                amp * max(-1.0, min(1.0, z2 / 3.0)))
    u0, u1, u2, _ = rng.uniform4_words_s(x0, x1, x2, x3)
    if dist_code == DIST.bang:
        return (-amp if u0 < 0.5 else amp), (-amp if u1 < 0.5 else amp), (-amp if u2 < 0.5 else amp)
    return -amp + 2.0 * amp * u0, -amp + 2.0 * amp * u1, -amp + 2.0 * amp * u2


@njit(cache=True, inline="always")
def sample_s(seed, sample, dist_code: float, force_max: float, torque_max: float  # noqa: ANN001
             ) -> tuple[float, float, float, float, float, float]:
    """Sample ``sample`` of the run keyed by ``seed`` (uint64): (f_x, f_y, f_z) N world, (t_x, t_y, t_z)
    N m body. (Block ``sample`` of the force and the torque streams, computed together.)"""
    a0, a1, a2, a3, b0, b1, b2, b3 = rng.block_pair_s(seed, rng.STREAM_FORCE, rng.STREAM_TORQUE, sample)
    fx, fy, fz = _three(a0, a1, a2, a3, dist_code, force_max)
    tx, ty, tz = _three(b0, b1, b2, b3, dist_code, torque_max)
    return fx, fy, fz, tx, ty, tz


@njit(cache=True, inline="always")
def seed_from_halves_s(hi: float, lo: float):  # noqa: ANN201 - numpy.uint64
    """The 64-bit seed of a run from the two 32-bit halves the float P row holds exactly."""
    return (np.uint64(hi) << np.uint64(32)) | np.uint64(lo)


def seed_halves(seed: int) -> tuple[float, float]:
    """(hi, lo) 32-bit halves of a seed in [0, 2^63 - 1], as floats (exact)."""
    s = rng.check_seed(seed)
    return float(s >> 32), float(s & 0xFFFFFFFF)


@njit(cache=True)
def _fill(seed, first, dist_code, fmax, tmax, out):  # noqa: ANN001
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = sample_s(seed, first + i, dist_code,
                                                                                    fmax, tmax)


def samples(dp: DisturbanceParams, seed: int, n: int, first: int = 0) -> np.ndarray:
    """Samples ``first .. first + n - 1`` of a run (n, 6): force (N, world) then torque (N m, body), as the
    kernel draws them (zeros when disabled)."""
    if not dp.enabled or n <= 0:
        return np.zeros((max(n, 0), 6))
    out = np.empty((n, 6))
    _fill(np.uint64(rng.check_seed(seed)), np.uint64(first), code(DIST, dp.distribution, "disturbance.distribution"),
          dp.force_max_n, dp.torque_max_nm, out)
    return out


def hold_steps(dp: DisturbanceParams, control_dt: float) -> int:
    """Control steps per disturbance sample (at least 1)."""
    return max(1, int(math.floor(dp.hold_s / control_dt + 1e-9)))


def samples_for(t_max: float, control_dt: float, dp: DisturbanceParams) -> int:
    """Samples a run of t_max seconds uses."""
    steps = int(math.ceil(t_max / control_dt - 1e-9)) + 1
    return steps // hold_steps(dp, control_dt) + 2


__all__ = ["hold_steps", "sample_s", "samples", "samples_for", "seed_from_halves_s", "seed_halves"]
