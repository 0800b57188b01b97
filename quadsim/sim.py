"""One engagement from a Config to its end (captured, timeout or diverged).

``run(cfg)`` builds (or reuses) the model, puts point C at rest at the origin, keys the run's
disturbances from the counter-based generator keyed by ``sim.seed`` (:mod:`quadsim.disturbance`),
and hands the loop owner
(:mod:`quadsim.loop`) a :class:`quadsim.engine.SingleEngine`: on each control period
:func:`quadsim.kernel.control_step` reads the state, sets the platform's mocap pose, runs guidance,
control and allocation and writes ctrl; MuJoCo then steps ``n_substeps`` times. Batched runs
(:mod:`quadsim.batch`) use the same kernel and the same loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadsim import engine, kernel, loop, scenario, schema
from quadsim.config import Config
from quadsim.layout import NCOL, PATH, S
from quadsim.layout import P as P_
from quadsim.limits import check_run_bounds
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
    """The JSON metrics of one run from its final S row (:func:`quadsim.schema.record_from_state`)."""
    return schema.record_from_state(s, sim_steps, wall_s)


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

    Example
    -------
    >>> import quadsim
    >>> res = quadsim.run(quadsim.build_config({"platform.path": "line", "disturbance.enabled": False}))
    >>> res.status, round(res.metrics["t_final_s"], 2) > 0
    ('captured', True)
    """
    check_run_bounds(cfg, logging=log)
    t0 = time.perf_counter()
    m, idx = engine.model_of(cfg)
    backend = engine.SingleEngine(m, idx, cfg.sim.n_substeps)
    P = kernel.pack(cfg)[None]
    kmax = kernel.log_rows_needed(cfg)
    ptab = None
    platform_fn = platform_fn or scenario.path_function(cfg.platform)
    if platform_fn is not None:
        ptab = scenario.tabulate(platform_fn, np.arange(kmax) * cfg.sim.control_dt_s)[None]
        P[0, P_.PL + scenario.PL.PATH] = PATH.table
    runs = loop.Runs(P=P, S=kernel.initial_state(1), logbuf=np.full((1, kmax, NCOL), np.nan) if log else None,
                     ptab=ptab)
    loop.run_to_end(backend, runs)
    s = loop.finish(backend, runs, 0)
    metrics = metrics_from_state(s, loop.sim_steps(s, cfg.sim.n_substeps), time.perf_counter() - t0)
    traj = None
    if log:
        n = int(s[S.NCTRL]) + 1
        traj = from_table(runs.logbuf[0, : min(n, kmax)])
    return RunResult(metrics["status"], metrics, traj)
