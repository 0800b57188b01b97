"""The slot loop of the batched backends: N slots on one backend, refilled as runs end.

A :class:`Driver` keeps ``nslots`` runs on a backend of :mod:`quadsim.loop` (the engine's
:class:`quadsim.engine.BatchEngine` or the analytic :class:`quadsim.analytic_batch.AnalyticEngine`).
Each period it tops up the disturbance rings and calls :func:`quadsim.loop.advance`; when runs end,
their records are made (:func:`quadsim.loop.finish`, :func:`quadsim.schema.record_from_state`) and their
slots refilled with the next pending runs: a slot's backend state is reset to the start state and its P
row (:func:`quadsim.kernel.pack`), S row (:func:`quadsim.kernel.initial_state`) and disturbance ring are
replaced. Slots with no run left are IDLE (the kernel and the physics skip them), so a long run never
holds the others back. A run whose setup raises (e.g. an inertia the MJCF cannot represent) gets
:func:`quadsim.schema.error_record` and the other runs go on.

Disturbances
    Each run draws its stream from its own Generator (:func:`quadsim.disturbance.generator`) in order,
    into a per-slot ring of ``nch`` samples that is topped up whenever a slot's coverage runs low.
    The kernel reads sample ``s = k // hold`` at ``dist[i, s % nch]``, the indexing single runs use with
    ``nch`` = the whole stream, and the stream is chunk-invariant, so both see the same numbers.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numba
import numpy as np

from quadsim import disturbance, kernel, loop, scenario
from quadsim.config import Config
from quadsim.layout import NCOL, PATH, P, S
from quadsim.log import from_table
from quadsim.schema import Status, error_record, record_from_state

CHUNK = 128  # control steps a disturbance top-up covers, at least (see ring_chunk)
RING_BYTES = 1 << 28  # 256 MiB for all slots' disturbance rings

OnResult = Callable[[int, dict[str, Any]], None]


def ring_chunk(nslots: int, chunk: int | None = None) -> int:
    """Control steps per disturbance top-up: ``chunk`` if given, else as many as 256 MiB of rings
    allow, between 32 and 512 (fewer, longer top-ups cost less Python per sample)."""
    if chunk is not None:
        return int(chunk)
    return int(max(32, min(512, RING_BYTES // (max(1, nslots) * 6 * 8))))


def exc_text(e: BaseException) -> str:
    """One line for an exception: its type and message."""
    return "".join(traceback.format_exception_only(type(e), e)).strip()


# ---- disturbance rings ---------------------------------------------------------------------------
class DisturbanceRing:
    """Per-slot rings of the runs' disturbance streams, ``buf`` (nslots, nch, 6).

    Sample s of a slot's run (force N world, torque N m body; :func:`quadsim.disturbance.draw`) lives
    at ``buf[slot, s % nch]``; ``covered[slot]`` is the number of control steps whose samples are in
    the ring. :meth:`top_up` draws the next samples in order from the run's own Generator, so the ring
    holds exactly the numbers a single run's whole table holds at the same sample indices.
    """

    def __init__(self, nslots: int, chunk: int = CHUNK) -> None:
        if chunk < 4:
            raise ValueError(f"chunk = {chunk!r}: must be >= 4 control steps")
        self.chunk = int(chunk)
        self.nch = self.chunk + 2  # a window of chunk control steps spans at most chunk + 1 samples
        self.buf = np.zeros((nslots, self.nch, 6))
        self.covered = np.full(nslots, np.iinfo(np.int64).max // 4, dtype=np.int64)
        self._rng: list[np.random.Generator | None] = [None] * nslots
        self._dp: list[Any] = [None] * nslots
        self._hold = np.ones(nslots, dtype=np.int64)
        self._drawn = np.zeros(nslots, dtype=np.int64)

    def load(self, slot: int, cfg: Config) -> None:
        """Start the stream of cfg's run in slot (seed ``sim.seed``) and cover its first chunk."""
        dp = cfg.disturbance
        self._dp[slot] = dp
        self._hold[slot] = disturbance.hold_steps(dp, cfg.sim.control_dt_s)
        self._drawn[slot] = 0
        if dp.enabled:
            self._rng[slot] = disturbance.generator(cfg.sim.seed)
            self.covered[slot] = 0
            self.top_up(slot, 0)
        else:  # zeros, as disturbance.draw gives; nothing is ever drawn
            self.buf[slot] = 0.0  # (a drawn stream overwrites every sample it covers before it is read)
            self._rng[slot] = None
            self.covered[slot] = np.iinfo(np.int64).max // 4

    def top_up(self, slot: int, k: int) -> None:
        """Make the samples of control steps k .. k + chunk - 1 of slot's run available."""
        rng = self._rng[slot]
        if rng is None:
            return
        hold = int(self._hold[slot])
        k_end = k + self.chunk
        hi = (k_end - 1) // hold + 1  # samples 0 .. hi - 1 are then drawn
        lo = int(self._drawn[slot])
        n = hi - lo
        if n > 0:
            if hi - k // hold > self.nch:  # pragma: no cover - guarded by nch = chunk + 2
                raise RuntimeError(f"disturbance ring of {self.nch} samples cannot hold steps {k}..{k_end}")
            x = disturbance.draw(rng, self._dp[slot], n)
            pos = lo % self.nch
            first = min(n, self.nch - pos)
            self.buf[slot, pos : pos + first] = x[:first]
            if first < n:
                self.buf[slot, : n - first] = x[first:]
            self._drawn[slot] = hi
        self.covered[slot] = k_end

    def release(self, slot: int) -> None:
        self._rng[slot] = None
        self.covered[slot] = np.iinfo(np.int64).max // 4


class Driver:
    """The slot loop shared by the engine's Batch and the analytic backend.

    Per period (:meth:`period`): the disturbance rings are topped up, the backend advances every
    RUNNING slot (:func:`quadsim.loop.advance`), and when runs ended (:meth:`collect`) their records are
    made and their slots refilled (:meth:`fill`).
    """

    nmax = 1  # periods per advance call

    def __init__(self, phys: Any, nslots: int, chunk: int | None = None, *, trajectories: bool = False,
                 ptab: np.ndarray | None = None) -> None:
        self.phys = phys
        self.n = nslots
        self.ring = DisturbanceRing(nslots, ring_chunk(nslots, chunk))
        st = kernel.initial_state(nslots)
        st[:, S.STATUS] = Status.IDLE
        self.runs = loop.Runs(P=np.zeros((nslots, kernel.NP)), S=st, dist=self.ring.buf, ptab=ptab)
        self.table_path = ptab is not None
        self.trajectories = trajectories
        self._rows = 0  # log rows per slot, grown to the longest run loaded
        self.nsub = np.ones(nslots, dtype=np.int64)
        self.job: list[tuple[int, float] | None] = [None] * nslots  # (run index, start time)
        self.live = 0
        self.exhausted = False  # no run is left to load

    @property
    def P(self) -> np.ndarray:  # noqa: N802
        return self.runs.P

    @property
    def S(self) -> np.ndarray:  # noqa: N802
        return self.runs.S

    # -- loading
    def _prepare(self, slot: int, cfg: Config) -> None:
        self.runs.P[slot] = _packed(cfg)
        if self.table_path:
            self.runs.P[slot, P.PL + scenario.PL.PATH] = PATH.table
        self.ring.load(slot, cfg)
        self.nsub[slot] = cfg.sim.n_substeps
        if self.trajectories:
            rows = kernel.log_rows_needed(cfg)
            if rows > self._rows:  # grow every slot's log (running slots keep what they wrote)
                old = self.runs.logbuf
                self.runs.logbuf = np.full((self.n, rows, NCOL), np.nan)
                if old is not None:
                    self.runs.logbuf[:, : old.shape[1]] = old
                self._rows = rows
            self.runs.logbuf[slot] = np.nan

    def fill(self, slots: Iterable[int], jobs: Iterator[tuple[int, Config]], on_result: OnResult) -> None:
        """Load the next pending runs into slots (their first decision comes with the next period)."""
        loaded = []
        for slot in slots:
            for index, cfg in jobs:
                t0 = time.perf_counter()
                try:
                    self._prepare(slot, cfg)
                except Exception as e:  # noqa: BLE001 - one run's failure is its record
                    on_result(index, error_record(exc_text(e), time.perf_counter() - t0))
                    continue
                self.job[slot] = (index, t0)
                loaded.append(slot)
                break
            else:
                self.exhausted = True
                self.job[slot] = None
                self.runs.S[slot, S.STATUS] = Status.IDLE
                self.ring.release(slot)
        if loaded:
            rows = np.asarray(loaded, dtype=np.int64)
            self.phys.reset(rows)
            self.runs.S[rows] = kernel.initial_state(len(rows))
            self.live += len(rows)

    def collect(self, on_result: OnResult) -> list[int]:
        """Record the runs that ended; returns their (now free) slots."""
        ended = np.flatnonzero(self.runs.S[:, S.STATUS] > Status.RUNNING)
        freed = []
        for slot in ended.tolist():
            index, t0 = self.job[slot]
            wall = time.perf_counter() - t0
            if self.runs.S[slot, S.STATUS] == Status.ERROR:
                rec = error_record(self.phys.errors.pop(slot, "simulation failed"), wall)
            else:
                s = loop.finish(self.phys, self.runs, slot)
                rec = record_from_state(s, loop.sim_steps(s, self.nsub[slot]), wall)
                if self.trajectories:
                    n = min(int(s[S.NCTRL]) + 1, self._rows)
                    rec["traj"] = from_table(self.runs.logbuf[slot, :n].copy())
            on_result(index, rec)
            self.job[slot] = None
            self.runs.S[slot, S.STATUS] = Status.IDLE
            self.live -= 1
            freed.append(slot)
        return freed

    def _top_up(self, margin: int = 2, k: np.ndarray | None = None) -> None:
        """Draw the next chunk of disturbance samples for the running slots whose ring covers at most
        ``margin`` more control steps past their step counts k (default: the current ones)."""
        St = self.runs.S
        if k is None:
            k = St[:, S.K].astype(np.int64)
        due = np.flatnonzero((St[:, S.STATUS] == Status.RUNNING) & (self.ring.covered - k <= margin))
        for slot in due.tolist():
            self.ring.top_up(slot, int(k[slot]))

    def advance(self) -> int:
        """:attr:`nmax` periods of every RUNNING slot (fewer when a run ends while runs are pending)."""
        return loop.advance(self.phys, self.runs, self.nmax, not self.exhausted)

    def period(self) -> int:
        """Top up the rings so that every running slot covers the coming periods, then :meth:`advance`."""
        self._top_up(margin=self.nmax + 2)
        return self.advance()

    def run(self, jobs: Iterator[tuple[int, Config]], on_result: OnResult) -> None:
        self.fill(range(self.n), jobs, on_result)
        while self.live:
            n_run = self.period()
            if n_run < self.live:
                freed = self.collect(on_result)
                if freed:
                    self.fill(freed, jobs, on_result)


_PACK_CACHE: dict[tuple, np.ndarray] = {}


def _packed(cfg: Config) -> np.ndarray:
    """kernel.pack(cfg), cached on the config without its seed (P rows do not depend on sim.seed)."""
    sp = cfg.sim
    key = (cfg.quad, cfg.platform, cfg.guidance, cfg.control, cfg.disturbance, sp.dt_s, sp.integrator,
           sp.control_dt_s, sp.t_max_s, sp.capture_m, sp.divergence_m)
    row = _PACK_CACHE.get(key)
    if row is None:
        if len(_PACK_CACHE) > 4096:
            _PACK_CACHE.clear()
        row = _PACK_CACHE[key] = kernel.pack(cfg)
    return row



LOG_BYTES = 1 << 30  # 1 GiB of trajectory logs for a batch's slots, at most


def slots_for(cfgs: Any, batch: int, trajectories: bool) -> int:
    """Slots of a batch: ``batch``, at most one per run, and with trajectories at most as many full logs
    (one row per control step, :data:`quadsim.layout.NCOL` floats) as fit in :data:`LOG_BYTES`."""
    n = max(1, min(int(batch), len(cfgs)))
    if trajectories and cfgs:
        rows = max(kernel.log_rows_needed(c) for c in cfgs)
        n = max(1, min(n, LOG_BYTES // (rows * NCOL * 8)))
    return n


def path_table(cfgs: Any, platform_fn: Any) -> np.ndarray | None:
    """The tabulated user path ``platform_fn(t) -> (pos (T, 3), vel (T, 3))`` at every control step of the
    longest run, (1, K, 7), shared by all runs (which must then share ``sim.control_dt_s``); None without."""
    if platform_fn is None or not cfgs:
        return None
    dts = {c.sim.control_dt_s for c in cfgs}
    if len(dts) > 1:
        raise ValueError(f"platform_fn with several sim.control_dt_s {sorted(dts)}: one table needs one step")
    k = max(kernel.log_rows_needed(c) for c in cfgs)
    return scenario.tabulate(platform_fn, np.arange(k) * dts.pop())[None]


def numba_threads() -> int:
    return int(numba.get_num_threads())


__all__ = ["CHUNK", "LOG_BYTES", "DisturbanceRing", "Driver", "OnResult", "exc_text", "path_table", "ring_chunk",
           "slots_for"]
