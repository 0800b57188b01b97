"""The disturbance of Sec. 8 drawn inside the kernels from the counter-based generator (issue 10, part 5).

Drop-in for the per-run ``numpy.random.Generator`` of :mod:`quadsim.disturbance`: hold sample ``n``
of the run with ``seed`` is a pure function of (seed, n), so single, batched and analytic runs of a
seed see the same disturbance without carrying a ring of pre-drawn samples.

Layout (docs/rng.md): the force of sample n (world x, y, z) comes from block n of
``rng.STREAM_FORCE``, the torque (body x, y, z) from block n of ``rng.STREAM_TORQUE``; the fourth
word of each block is unused. Distributions, as in quadsim.disturbance (``disturbance.distribution``):

* ``uniform`` (code 0): x = (2 u - 1) max, uniform in [-max, max);
* ``normal`` (code 1): x = clip(z / 3, -1, 1) max, z a Box-Muller normal of the same block;
* ``bang`` (code 2): x = -max if u < 1/2 else +max.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from quadsim import rng
from quadsim.params import DISTRIBUTIONS, DisturbanceParams

DIST_CODES = {name: i for i, name in enumerate(DISTRIBUTIONS)}  # uniform 0, normal 1, bang 2


@njit(cache=True, inline="always")
def _three_s(seed: int, stream: int, n: int, code: int, amp: float) -> tuple[float, float, float]:
    if code == 1:
        z0, z1, z2, _ = rng.normal4_s(seed, stream, n)
        return (max(-1.0, min(1.0, z0 / 3.0)) * amp, max(-1.0, min(1.0, z1 / 3.0)) * amp,
                max(-1.0, min(1.0, z2 / 3.0)) * amp)
    u0, u1, u2, _ = rng.uniform4_s(seed, stream, n)
    if code == 2:
        return (-amp if u0 < 0.5 else amp), (-amp if u1 < 0.5 else amp), (-amp if u2 < 0.5 else amp)
    return (2.0 * u0 - 1.0) * amp, (2.0 * u1 - 1.0) * amp, (2.0 * u2 - 1.0) * amp


@njit(cache=True, inline="always")
def disturbance_s(seed: int, n: int, code: int, force_max: float,
                  torque_max: float) -> tuple[float, float, float, float, float, float]:
    """Hold sample n: force (N, world x, y, z) and torque (N m, body x, y, z); code from DIST_CODES."""
    fx, fy, fz = _three_s(seed, rng.STREAM_FORCE, n, code, force_max)
    tx, ty, tz = _three_s(seed, rng.STREAM_TORQUE, n, code, torque_max)
    return fx, fy, fz, tx, ty, tz


@njit(cache=True)
def _fill(seed, first, code, fmax, tmax, out):
    for i in range(out.shape[0]):
        r = disturbance_s(seed, first + i, code, fmax, tmax)
        for j in range(6):
            out[i, j] = r[j]


def draw(seed: int, dp: DisturbanceParams, n: int, first: int = 0) -> np.ndarray:
    """Samples first .. first + n - 1, (n, 6): force (N, world) then torque (N m, body); zeros when disabled.

    The same layout as :func:`quadsim.disturbance.draw`, from (seed, sample) instead of a Generator.
    """
    out = np.zeros((max(int(n), 0), 6))
    if not dp.enabled or n <= 0:
        return out
    _fill(rng.check_seed(seed), int(first), DIST_CODES[dp.distribution], float(dp.force_max_n),
          float(dp.torque_max_nm), out)
    return out
