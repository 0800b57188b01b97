"""Timing of the bare engine: ``mj_step`` steps per second of the scene, per MuJoCo integrator."""

from __future__ import annotations

import time

import mujoco

from quadsim.model import build_model
from quadsim.params import INTEGRATORS, QuadParams, SimParams


def mj_step_rates(seconds: float = 1.0, integrators: tuple[str, ...] = INTEGRATORS,
                  p: QuadParams | None = None) -> dict[str, float]:
    """Steps per second of bare ``mj_step`` on the scene (built by build_model), per integrator.

    Each integrator's model starts from the hover keyframe (rotors spinning, ctrl = m g / 4) and is
    stepped in batches of 1000 (``mj_step(m, d, 1000)``, one Python call per batch) for about
    ``seconds`` of wall time after a short warm-up. Nothing but MuJoCo runs in the timed loop.

    Parameters
    ----------
    seconds : s of wall time per integrator (> 0).
    integrators : names among ``euler``, ``implicitfast``, ``rk4``.
    p : the vehicle; ``None`` for Table 1's.

    Returns
    -------
    {integrator: steps per second}.
    """
    if not seconds > 0:
        raise ValueError(f"seconds = {seconds!r}: must be > 0")
    rates: dict[str, float] = {}
    batch = 1000
    for name in integrators:
        m, idx = build_model(p, SimParams(integrator=name))
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, idx.key_hover)
        mujoco.mj_step(m, d, batch)  # warm-up
        steps = 0
        t0 = time.perf_counter()
        while True:
            mujoco.mj_step(m, d, batch)
            steps += batch
            elapsed = time.perf_counter() - t0
            if elapsed >= seconds:
                break
        rates[name] = steps / elapsed
    return rates
