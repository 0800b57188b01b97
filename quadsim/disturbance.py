"""Random disturbing force and torque (Sec. 8: maximum amplitudes 100 N and 50 N m).

Samples are drawn from an explicit ``numpy.random.Generator`` seeded by ``sim.seed``, six per hold
interval (force along world x, y, z; torque about body x, y, z), and each is held for
``disturbance.hold_s``. The stream is drawn in order, so drawing it in chunks (the batched backend)
gives the same numbers as drawing it at once (single runs).

Distributions (``disturbance.distribution``): ``uniform`` in [-max, max]; ``normal`` with
sigma = max / 3, clipped at +-max; ``bang``: +-max with a random sign.
"""

from __future__ import annotations

import math

import numpy as np

from quadsim.params import DisturbanceParams


def generator(seed: int) -> np.random.Generator:
    """The run's Generator: PCG64 seeded with sim.seed."""
    return np.random.Generator(np.random.PCG64(seed))


def draw(rng: np.random.Generator, dp: DisturbanceParams, n: int) -> np.ndarray:
    """The next n samples (n, 6): force (N, world) then torque (N m, body). Zeros when disabled."""
    if not dp.enabled or n <= 0:
        return np.zeros((max(n, 0), 6))
    scale = np.array([dp.force_max_n] * 3 + [dp.torque_max_nm] * 3)
    if dp.distribution == "uniform":
        x = rng.uniform(-1.0, 1.0, size=(n, 6))
    elif dp.distribution == "normal":
        x = np.clip(rng.standard_normal(size=(n, 6)) / 3.0, -1.0, 1.0)
    else:
        x = np.where(rng.uniform(size=(n, 6)) < 0.5, -1.0, 1.0)
    return x * scale


def hold_steps(dp: DisturbanceParams, control_dt: float) -> int:
    """Control steps per disturbance sample (at least 1)."""
    return max(1, int(math.floor(dp.hold_s / control_dt + 1e-9)))


def samples_for(t_max: float, control_dt: float, dp: DisturbanceParams) -> int:
    """Samples a run of t_max seconds needs."""
    steps = int(math.ceil(t_max / control_dt - 1e-9)) + 1
    return steps // hold_steps(dp, control_dt) + 2
