"""The loop owner: one engagement from a Config to its end (captured, timeout or diverged).

``run(cfg)`` builds (or reuses) the model, puts point C at rest at the origin, draws the run's
disturbances from ``numpy.random.Generator(PCG64(sim.seed))``, and hands the compiled loop of
:mod:`quadsim.engine` everything it needs: on each control step :func:`quadsim.kernel.control_step`
reads the state, sets the platform's mocap pose, runs guidance, control and the mixer and writes
ctrl; MuJoCo then steps ``n_substeps`` times. Batched runs (:mod:`quadsim.batch`) use the same kernel.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from quadsim import disturbance, engine, kernel
from quadsim.config import Config
from quadsim.log import Trajectory, from_table


@dataclass(frozen=True, slots=True)
class RunResult:
    """What one engagement produced: its status, metrics and (optionally) its trajectory."""

    status: str  # captured | timeout | diverged
    metrics: dict[str, Any]
    traj: Trajectory | None

    def __iter__(self):  # unpacks as (status, metrics, traj), as python-control's results do
        return iter((self.status, self.metrics, self.traj))


def metrics_from_state(s: np.ndarray, sim_steps: int, wall_s: float) -> dict[str, Any]:
    """The JSON metrics of one run from its final S row (quadsim.kernel layout)."""
    status = kernel.STATUS_NAMES[int(s[kernel.S_STATUS])]

    def num(v: float) -> float | None:
        return float(v) if np.isfinite(v) else None

    return {
        "status": status,
        "t_final_s": num(s[kernel.S_TFINAL]),
        "miss_m": num(s[kernel.S_MISS]),
        "min_miss_m": num(s[kernel.S_MINMISS]),
        "max_speed_mps": num(s[kernel.S_MAXSPEED]),
        "max_rate_radps": num(s[kernel.S_MAXRATE]),
        "omega_min_radps": num(s[kernel.S_OMIN]),
        "omega_max_radps": num(s[kernel.S_OMAX]),
        "energy_j": num(s[kernel.S_ENERGY]),
        "control_steps": int(s[kernel.S_NCTRL]),
        "sim_steps": int(sim_steps),
        "wall_s": float(wall_s),
    }


def disturbance_table(cfg: Config) -> np.ndarray:
    """The run's whole disturbance stream, (1, samples, 6)."""
    n = disturbance.samples_for(cfg.sim.t_max_s, cfg.sim.control_dt_s, cfg.disturbance)
    return disturbance.draw(disturbance.generator(cfg.sim.seed), cfg.disturbance, n)[None]


def run(cfg: Config, log: bool = True,
        platform_fn: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None) -> RunResult:
    """Fly one engagement.

    Parameters
    ----------
    cfg : the resolved configuration.
    log : keep the trajectory (one row per control step).
    platform_fn : optional user path ``f(t) -> (pos (T, 3), vel (T, 3))`` replacing ``platform.path``;
        it is tabulated at every control step before the run.

    Returns
    -------
    RunResult(status, metrics, traj).
    """
    t0 = time.perf_counter()
    m, idx = engine.model_for(cfg.quad, cfg.sim)
    d = mujoco.MjData(m)
    qpos, qvel = engine.initial_qpos_qvel(m, idx)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    P = kernel.pack(cfg)[None]
    kmax = kernel.log_rows_needed(cfg)
    ptab = None
    if platform_fn is not None:
        from quadsim import scenario

        ptab = scenario.tabulate(platform_fn, np.arange(kmax) * cfg.sim.control_dt_s)[None]
        P[0, kernel.P_PL + scenario.PL_PATH] = scenario.PATH_CODES["table"]
    S = kernel.initial_state(1)
    I = kernel.model_indices(idx)
    dist = disturbance_table(cfg)
    logbuf = np.full((1, kmax, kernel.NCOL), np.nan) if log else None
    mujoco.mj_forward(m, d)
    steps = engine.run_loop(m, d, P, S, dist, I, logbuf, cfg.sim.n_substeps, kmax, ptab)
    if engine.warnings_raised(d) and S[0, kernel.S_STATUS] in (kernel.RUNNING, kernel.TIMEOUT):
        S[0, kernel.S_STATUS] = kernel.DIVERGED
    if S[0, kernel.S_STATUS] == kernel.RUNNING:  # pragma: no cover - kmax always reaches t_max
        S[0, kernel.S_STATUS] = kernel.TIMEOUT
    wall = time.perf_counter() - t0
    metrics = metrics_from_state(S[0], steps, wall)
    traj = None
    if log:
        n = int(S[0, kernel.S_NCTRL]) + 1
        traj = from_table(logbuf[0, : min(n, kmax)])
    return RunResult(metrics["status"], metrics, traj)
