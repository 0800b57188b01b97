"""Bounded work: a run's memory and length are estimated from its config and refused past stated limits.

Checked before a run starts (``quadsim run``, ``plot``, ``table2``, every run of a sweep), so that a
``t_max_s`` typed with an extra exponent is one line and exit 2 instead of a MemoryError, a machine
that swaps, or a sweep that never ends. The limits:

- :data:`MAX_RUN_BYTES` = 2 GiB for the arrays a single run allocates up front: its log, one row of
  :data:`LOG_COLUMNS` float64 per control step from 0 to ``t_max_s`` (when it logs). The disturbances
  are drawn inside the kernel (quadsim.disturbance), so a run without a log allocates nothing that grows
  with its length. At the default 1 ms control step that is 336 bytes per simulated millisecond:
  ``sim.t_max_s`` up to about 6390 s with the log.
- :data:`MAX_CONTROL_STEPS` = 10^8 control steps per run (``t_max_s / control_dt_s``): about 28 h
  of simulated time at 1 ms, and some 20 min of wall time for one engine run at 12 us per step.
- :data:`MAX_SWEEP_RUNS` = 1 000 000 runs per sweep: each run's resolved config is built and kept
  before the sweep starts, 6.0 KiB and 0.12 ms each (measured on 20 000 runs), so a million is
  about 6 GiB and 2 min before the first run; split a larger spec into several.
"""

from __future__ import annotations

import math
from typing import Any

from quadsim.errors import ConfigError
from quadsim.layout import NCOL

LOG_COLUMNS = NCOL  # float64 per log row: quadsim.layout.NCOL = len(quadsim.log.CSV_COLUMNS)
MAX_RUN_BYTES = 2 * 1024**3
MAX_CONTROL_STEPS = 10**8
MAX_SWEEP_RUNS = 1_000_000

__all__ = ["MAX_CONTROL_STEPS", "MAX_RUN_BYTES", "MAX_SWEEP_RUNS", "check_run_bounds", "check_sweep_size",
           "run_bytes"]


def _gib(n: float) -> str:
    return f"{n / 1024**3:.3g} GiB"


def run_bytes(cfg: Any, logging: bool = True) -> int:
    """Bytes a run allocates up front that grow with its length: the log (``logging``)."""
    sim = cfg.sim
    rows = int(math.ceil(sim.t_max_s / sim.control_dt_s - 1e-9)) + 1  # quadsim.kernel.log_rows_needed
    return rows * LOG_COLUMNS * 8 if logging else 0


def check_run_bounds(cfg: Any, logging: bool = True) -> None:
    """ConfigError (exit 2) naming ``sim.t_max_s`` and the limit when a run would exceed one.

    Parameters
    ----------
    cfg : quadsim.config.Config.
    logging : the run keeps its trajectory (``sim.run(cfg, log=True)``).
    """
    sim = cfg.sim
    steps = sim.t_max_s / sim.control_dt_s
    if steps > MAX_CONTROL_STEPS:
        raise ConfigError(f"sim.t_max_s = {sim.t_max_s!r}: {steps:.3g} control steps of sim.control_dt_s = "
                          f"{sim.control_dt_s!r} s, more than the {MAX_CONTROL_STEPS:.0e} a run may take; "
                          f"at most {MAX_CONTROL_STEPS * sim.control_dt_s:.6g} s")
    need = run_bytes(cfg, logging)
    if need > MAX_RUN_BYTES:
        per_s = need / sim.t_max_s
        raise ConfigError(f"sim.t_max_s = {sim.t_max_s!r}: the run would need {_gib(need)} for its log, more than "
                          f"the {_gib(MAX_RUN_BYTES)} limit; at most {MAX_RUN_BYTES / per_s:.6g} s here (or leave "
                          f"out the trajectory)")


def check_sweep_size(n: int) -> None:
    """ConfigError when a spec makes more than :data:`MAX_SWEEP_RUNS` runs."""
    if n > MAX_SWEEP_RUNS:
        raise ConfigError(f"the spec makes {n} runs, more than the {MAX_SWEEP_RUNS} one sweep may hold; "
                          f"split the grid into several specs")
