"""Batched engine backend: N engagements at once on ``mujoco.batch.Batch``, slots refilled as runs end.

One :class:`mujoco.batch.Batch` steps the N simulations of one model on its thread pool; between
control periods the same compiled :func:`quadsim.kernel.control_step` that flies single runs reads and
writes the Batch's live ``(nsim, ...)`` state arrays (``qpos``, ``qvel``, ``ctrl``, ``mocap_pos``,
``mocap_quat``, ``xfrc_applied``) in place. Nothing else differs from :func:`quadsim.sim.run`, so a run
gives bit-identical metrics in a batch and alone (tests/test_batch.py checks every metric bitwise).

Slots and refill
    A batch has ``nslots = min(batch, runs)`` simulations. When the kernel ends a run (captured,
    timeout, diverged) its slot is refilled at once with the next pending run: the slot's Batch state
    is reset to the model's defaults and the start state written, and its P row (:func:`kernel.pack`),
    S row (:func:`kernel.initial_state`) and disturbance ring are replaced. Slots with no run left
    are excluded from ``Batch.step`` (``ids``), so a long run never holds the others back.

Models
    Runs need the same MjModel to share a Batch. The model depends on ``quad.*`` and, of ``sim.*``,
    only on ``sim.dt_s`` and ``sim.integrator`` (:func:`quadsim.model.build_model`), and a Batch steps
    every slot by the same number of substeps per control period, so runs are grouped by
    :func:`model_key` = (quad, sim.dt_s, sim.integrator, sim.n_substeps) and each group gets its own
    Batch. Grouping by the whole ``(cfg.quad, cfg.sim)`` would give every seed its own Batch, since
    ``sim.seed`` is a field of ``SimParams``. (Batch.expand for per-simulation model fields is not
    used: a group's model is one compiled MjModel, identical to the one :func:`sim.run` uses.)

Disturbances
    Each run draws its stream from its own Generator (:func:`quadsim.disturbance.generator`) in order,
    into a per-slot ring of ``nch`` samples that is topped up whenever a slot's coverage runs low.
    The kernel reads sample ``s = k // hold`` at ``dist[i, s % nch]``, the indexing single runs use with
    ``nch`` = the whole stream, and the stream is chunk-invariant, so both see the same numbers.

Errors
    A run whose setup raises (e.g. an inertia the MJCF cannot represent) or whose simulation MuJoCo
    reports as failed (``mujoco.batch.SimulationError``) gets :func:`error_record`: status ``"error"``
    and the error text; the other runs go on.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import mujoco
import numba
import numpy as np
from numba import njit

from quadsim import config, disturbance, engine, kernel
from quadsim.config import Config
from quadsim.sim import metrics_from_state

# The analytic backend's parallel kernel shares the cores with whatever else runs (MuJoCo's batch
# threads, other processes). OpenMP's spinning barriers then collapse: the kernel ran 10x slower than
# on one thread while the second core was busy, where numba's workqueue layer (threads that sleep
# when idle) kept its speed. Chosen only if nothing picked a layer before.
if numba.config.THREADING_LAYER == "default":
    numba.config.THREADING_LAYER = "workqueue"

BACKENDS = ("engine", "analytic")
IDLE = -1.0  # S_STATUS of a slot without a run (the kernel skips every row that is not RUNNING)
FAILED = 99.0  # S_STATUS of a run MuJoCo reported as failed
CHUNK = 128  # control steps a disturbance top-up covers, at least (see ring_chunk)
RING_BYTES = 1 << 28  # 256 MiB for all slots' disturbance rings


def ring_chunk(nslots: int, chunk: int | None = None) -> int:
    """Control steps per disturbance top-up: ``chunk`` if given, else as many as 256 MiB of rings
    allow, between 32 and 512 (fewer, longer top-ups cost less Python per sample)."""
    if chunk is not None:
        return int(chunk)
    return int(max(32, min(512, RING_BYTES // (max(1, nslots) * 6 * 8))))

METRIC_KEYS = ("status", "t_final_s", "miss_m", "min_miss_m", "max_speed_mps", "max_rate_radps",
               "omega_min_radps", "omega_max_radps", "energy_j", "control_steps", "sim_steps", "wall_s")

OnResult = Callable[[int, dict[str, Any]], None]


def error_record(message: str, wall_s: float = 0.0) -> dict[str, Any]:
    """The metrics dict of a run that raised: status ``"error"``, every metric None, the error text."""
    rec: dict[str, Any] = dict.fromkeys(METRIC_KEYS)
    rec.update(status="error", control_steps=0, sim_steps=0, wall_s=float(wall_s), error=message)
    return rec


def _exc_text(e: BaseException) -> str:
    return "".join(traceback.format_exception_only(type(e), e)).strip()


def model_key(cfg: Config) -> tuple:
    """What makes runs share a Batch: the fields the MjModel is built from, and the substep count."""
    return (cfg.quad, cfg.sim.dt_s, cfg.sim.integrator, cfg.sim.n_substeps)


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


# ---- kernels over rows ---------------------------------------------------------------------------
@njit(cache=True)
def control_rows(rows, P, S, qpos, qvel, ctrl, mpos, mquat, xfrc, dist, I, logbuf):
    """kernel.control_step on the listed rows only (one-row views, so writes land in place)."""
    n = 0
    for r in rows:
        n += kernel.control_step(P[r : r + 1], S[r : r + 1], qpos[r : r + 1], qvel[r : r + 1],
                                 ctrl[r : r + 1], mpos[r : r + 1], mquat[r : r + 1], xfrc[r : r + 1],
                                 dist[r : r + 1], I, False, logbuf)
    return n


# ---- physics back ends ---------------------------------------------------------------------------
class EnginePhysics:
    """One model group's ``mujoco.batch.Batch`` and its live state arrays, in engine layout.

    Parameters
    ----------
    model, idx : the group's MjModel and ModelIndex (:func:`quadsim.engine.model_for`).
    nslots : simulations in the Batch.
    nsub : physics steps per control period (the group's ``sim.n_substeps``).
    nthread : the Batch's threads (0: all CPUs); 1 also keeps the kernel on one thread.
    """

    def __init__(self, model: mujoco.MjModel, idx: Any, nslots: int, nsub: int, nthread: int = 0) -> None:
        from mujoco.batch import Batch

        self.batch = Batch(model, nslots, nthread)
        b = self.batch
        self.qpos, self.qvel, self.ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self.mocap_pos, self.mocap_quat = b.bind("mocap_pos"), b.bind("mocap_quat")
        self.xfrc = b.bind("xfrc_applied")
        self.I = kernel.model_indices(idx)
        self.qpos0, self.qvel0 = engine.initial_qpos_qvel(model, idx)
        self.nsub = int(nsub)
        self.nthread = b.nthread
        self.errors: dict[int, str] = {}

    def reset(self, slots: np.ndarray) -> None:
        """Fresh state (the model's defaults, as a new MjData) and the start state in these slots."""
        ids = np.asarray(slots, dtype=np.int32)
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[ids] = self.qpos0
        self.qvel[ids] = self.qvel0
        self.batch.warning[ids] = 0

    def warned(self, slot: int) -> bool:
        """Whether MuJoCo counted a warning in slot since its reset (sim.run: ``warnings_raised``)."""
        return bool(self.batch.warning[slot, :, 0].sum() > 0)

    def step(self, S: np.ndarray) -> None:
        """Advance the RUNNING slots by one control period (nsub mj_step calls each).

        A simulation MuJoCo fails keeps its state; its S_STATUS becomes FAILED and its message is kept
        in ``errors`` (the Batch's other simulations ran to completion).
        """
        from mujoco.batch import SimulationError

        running = S[:, kernel.S_STATUS] == kernel.RUNNING
        ids = None if running.all() else np.flatnonzero(running).astype(np.int32)
        try:
            self.batch.step(ids, nstep=self.nsub)
        except SimulationError as e:
            for i in e.ids:
                self.errors[int(i)] = self.batch.error(int(i)) or str(e)
                S[int(i), kernel.S_STATUS] = FAILED


class Driver:
    """The slot loop shared by the engine and analytic backends.

    Per control period: the physics advances every RUNNING slot, runs that reached their last control
    step (``kernel.log_rows_needed``) end as timeout exactly where :func:`quadsim.sim.run`'s loop ends
    them, the kernel makes the next decision of every RUNNING slot, and every slot whose run ended
    gets its result recorded and the next pending run loaded (whose first decision is made at once).
    """

    def __init__(self, phys: Any, nslots: int, chunk: int | None = None, nthread: int = 0) -> None:
        self.phys = phys
        self.n = nslots
        self.P = np.zeros((nslots, kernel.NP))
        self.S = kernel.initial_state(nslots)
        self.S[:, kernel.S_STATUS] = IDLE
        self.ring = DisturbanceRing(nslots, ring_chunk(nslots, chunk))
        self.kmax = np.zeros(nslots, dtype=np.int64)
        self.nsub = np.ones(nslots, dtype=np.int64)
        self.job: list[tuple[int, float] | None] = [None] * nslots  # (run index, start time)
        self.logbuf = np.zeros((1, 1, kernel.NCOL))
        self.nblk = 1 if nthread == 1 or nslots < 64 else 4 * max(1, _numba_threads())
        self.live = 0
        self.exhausted = False  # no run is left to load

    # -- arrays the kernel reads and writes
    def _arrays(self) -> tuple:
        ph = self.phys
        return (self.P, self.S, ph.qpos, ph.qvel, ph.ctrl, ph.mocap_pos, ph.mocap_quat, ph.xfrc,
                self.ring.buf, ph.I, self.logbuf)

    def control_all(self) -> int:
        """kernel.control_step over every slot (the engine's; the analytic driver fuses it)."""
        return kernel.control_step(*self._arrays()[:-1], False, self.logbuf)

    # -- loading
    def _prepare(self, slot: int, cfg: Config) -> None:
        self.P[slot] = _packed(cfg)
        self.ring.load(slot, cfg)
        self.kmax[slot] = kernel.log_rows_needed(cfg)
        self.nsub[slot] = cfg.sim.n_substeps

    def fill(self, slots: Iterable[int], jobs: Iterator[tuple[int, Config]], on_result: OnResult,
             prepare: Callable[[int, Config], None] | None = None) -> None:
        """Load the next pending runs into slots (and make their first decision)."""
        todo = list(slots)
        while todo:
            loaded = []
            for slot in todo:
                for index, cfg in jobs:
                    t0 = time.perf_counter()
                    try:
                        (prepare or self._prepare)(slot, cfg)
                    except Exception as e:  # noqa: BLE001 - one run's failure is its record
                        on_result(index, error_record(_exc_text(e), time.perf_counter() - t0))
                        continue
                    self.job[slot] = (index, t0)
                    loaded.append(slot)
                    break
                else:
                    self.exhausted = True
                    self.job[slot] = None
                    self.S[slot, kernel.S_STATUS] = IDLE
                    self.ring.release(slot)
            if not loaded:
                return
            rows = np.asarray(loaded, dtype=np.int64)
            self.phys.reset(rows)
            self.S[rows] = kernel.initial_state(len(rows))
            self.live += len(rows)
            control_rows(rows, *self._arrays())
            todo = self.collect(on_result, rows)

    def collect(self, on_result: OnResult, candidates: np.ndarray | None = None) -> list[int]:
        """Record the runs that ended; returns their (now free) slots."""
        st = self.S[:, kernel.S_STATUS] if candidates is None else self.S[candidates, kernel.S_STATUS]
        ended = np.flatnonzero(st > 0.0)
        if candidates is not None:
            ended = candidates[ended]
        freed = []
        for slot in ended.tolist():
            index, t0 = self.job[slot]
            wall = time.perf_counter() - t0
            if self.S[slot, kernel.S_STATUS] == FAILED:
                rec = error_record(self.phys.errors.pop(slot, "simulation failed"), wall)
            else:
                s = self.S[slot].copy()
                if self.phys.warned(slot) and s[kernel.S_STATUS] == kernel.TIMEOUT:
                    s[kernel.S_STATUS] = kernel.DIVERGED  # as sim.run: a warning makes a timeout diverged
                steps = int(s[kernel.S_NCTRL]) * int(self.nsub[slot])
                rec = metrics_from_state(s, steps, wall)
            on_result(index, rec)
            self.job[slot] = None
            self.S[slot, kernel.S_STATUS] = IDLE
            self.live -= 1
            freed.append(slot)
        return freed

    def _end_at_kmax(self) -> None:
        """sim.run's loop stops after kmax decisions; a run still RUNNING there is a timeout."""
        S = self.S
        over = (S[:, kernel.S_STATUS] == kernel.RUNNING) & (S[:, kernel.S_K] >= self.kmax)
        if over.any():
            S[over, kernel.S_STATUS] = kernel.TIMEOUT

    def _top_up(self, margin: int = 2, k: np.ndarray | None = None) -> None:
        """Draw the next chunk of disturbance samples for the running slots whose ring covers at most
        ``margin`` more control steps past their step counts k (default: the current ones)."""
        S = self.S
        if k is None:
            k = S[:, kernel.S_K].astype(np.int64)
        due = np.flatnonzero((S[:, kernel.S_STATUS] == kernel.RUNNING) & (self.ring.covered - k <= margin))
        for slot in due.tolist():
            self.ring.top_up(slot, int(k[slot]))

    def advance(self) -> int:
        """One control period of every RUNNING slot; returns the number still RUNNING."""
        self.phys.step(self.S)
        self._end_at_kmax()
        return self.control_all()

    def period(self) -> int:
        """Top up the rings, then :meth:`advance`."""
        self._top_up()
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


def _numba_threads() -> int:
    return int(numba.get_num_threads())


# ---- public API ----------------------------------------------------------------------------------
def _as_config(c: Config | dict[str, Any]) -> Config:
    return c if isinstance(c, Config) else config.build(c)


def run_engine(cfgs: Sequence[Config], batch: int = 1024, *, nthread: int = 0, chunk: int | None = None,
               on_result: OnResult | None = None) -> list[dict[str, Any]]:
    """Run configs on the engine, one Batch of up to ``batch`` slots per :func:`model_key` group.

    Returns the metrics dicts in input order (:func:`quadsim.sim.metrics_from_state`, or
    :func:`error_record`); ``on_result(index, record)`` is called as each run ends.
    """
    out: list[dict[str, Any] | None] = [None] * len(cfgs)

    def done(i: int, rec: dict[str, Any]) -> None:
        out[i] = rec
        if on_result is not None:
            on_result(i, rec)

    groups: dict[tuple, list[int]] = {}
    for i, cfg in enumerate(cfgs):
        groups.setdefault(model_key(cfg), []).append(i)
    for key, members in groups.items():
        cfg0 = cfgs[members[0]]
        t0 = time.perf_counter()
        try:
            m, idx = engine.model_for(cfg0.quad, cfg0.sim)
            nslots = max(1, min(int(batch), len(members)))
            phys = EnginePhysics(m, idx, nslots, key[3], nthread)
        except Exception as e:  # noqa: BLE001 - the whole group shares the failing model
            msg = _exc_text(e)
            for i in members:
                done(i, error_record(msg, time.perf_counter() - t0))
            continue
        # the kernel on one thread: between Batch steps numba's threads only contend with MuJoCo's
        # (measured at N = 1024: 0.45 us per row on one thread, 1.1 us on two)
        drv = Driver(phys, nslots, chunk, nthread=1)
        drv.run(iter([(i, cfgs[i]) for i in members]), done)
    return out  # type: ignore[return-value]


def run_many(cfgs: Sequence[Config | dict[str, Any]], backend: str = "engine", batch: int = 1024, *,
             nthread: int = 0, chunk: int | None = None, on_result: OnResult | None = None
             ) -> list[dict[str, Any]]:
    """Fly many engagements, batched; one metrics dict per config, in order.

    Parameters
    ----------
    cfgs : Configs, or dicts of dotted overrides (built with :func:`quadsim.config.build`; a dict
        that does not build gives an error record).
    backend : ``"engine"`` (MuJoCo, bit-identical to :func:`quadsim.sim.run`) or ``"analytic"``
        (the exact Newton-Euler model, :mod:`quadsim.analytic_batch`).
    batch : slots stepped together (a Batch's nsim; the analytic backend's N).
    nthread : threads (0: all CPUs).
    chunk : control steps covered by each disturbance top-up (default :func:`ring_chunk`).
    on_result : called as ``on_result(index, record)`` when each run ends.

    Returns
    -------
    list of dicts with the keys of :func:`quadsim.sim.metrics_from_state` (``wall_s`` is the run's
    wall time inside the batch); a run that raised has status ``"error"`` and ``error`` its text.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r}: must be one of {' | '.join(BACKENDS)}")
    if not (isinstance(batch, int) and batch >= 1):
        raise ValueError(f"batch = {batch!r}: must be an integer >= 1")
    built: list[Config | None] = []
    pre: dict[int, dict[str, Any]] = {}
    for i, c in enumerate(cfgs):
        try:
            built.append(_as_config(c))
        except Exception as e:  # noqa: BLE001 - a config that does not build is that run's error
            built.append(None)
            pre[i] = error_record(_exc_text(e))
    ok = [i for i, c in enumerate(built) if c is not None]
    out: list[dict[str, Any] | None] = [None] * len(built)
    for i, rec in pre.items():
        out[i] = rec
        if on_result is not None:
            on_result(i, rec)

    def done(j: int, rec: dict[str, Any]) -> None:
        out[ok[j]] = rec
        if on_result is not None:
            on_result(ok[j], rec)

    sub = [built[i] for i in ok]
    if backend == "engine":
        run_engine(sub, batch, nthread=nthread, chunk=chunk, on_result=done)
    else:
        from quadsim.analytic_batch import run_analytic

        run_analytic(sub, batch, nthread=nthread, chunk=chunk, on_result=done)
    return out  # type: ignore[return-value]


__all__ = ["BACKENDS", "CHUNK", "DisturbanceRing", "Driver", "EnginePhysics", "error_record", "model_key",
           "ring_chunk", "run_engine", "run_many"]
