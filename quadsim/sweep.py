"""Sweeps: a TOML spec expanded into runs, run in batches (locally, in a process pool or on Dask) into
the results store, then summarised, plotted and exported.

A spec::

    seeds = 20                      # each grid point with sim.seed = 0 .. 19
    [base]                          # dotted keys as --set, TOML-typed; nested tables work too
    "platform.path" = "racetrack"
    [grid]                          # dotted key -> list of values; the runs are the cross product
    "guidance.law" = ["bpg", "lhg"]
    "platform.speed_kmh" = [10, 20, 30]

``seeds`` may be left out (one seed, 0), or replaced by a list of ``sim.seed`` values in ``[grid]``.
Every run's config is built up front (:func:`quadsim.config.build`); any mistake raises
:class:`~quadsim.config.ConfigError` with one line naming the key, before anything runs.

Each run is identified by :func:`quadsim.store.run_id` of its fully resolved config. Running a spec
skips the runs the store already holds and writes the others as they finish, one transaction per
chunk of runs, from this process only: the in-process backend streams results through
:func:`quadsim.batch.run_many` (slots refilled as runs end); a process pool (``workers``) or a Dask
cluster (``scheduler``) runs chunks of runs as tasks and sends the records back. Results depend only
on each run's config, so an interrupted sweep resumed gives the same rows as an uninterrupted one.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from quadsim import config
from quadsim.batch import BACKENDS, run_many
from quadsim.config import ConfigError
from quadsim.store import Store, run_id, versions

SPEC_KEYS = ("base", "grid", "seeds")
EXPORT_METRICS = ("t_final_s", "min_miss_m", "max_speed_mps", "energy_j", "miss_m", "max_rate_radps",
                  "omega_min_radps", "omega_max_radps", "control_steps", "sim_steps")
DEFAULT_CHUNK = 256  # runs per transaction (in-process) and at most per task (pool, Dask)


@dataclass(frozen=True, slots=True)
class Spec:
    """A parsed sweep spec: base overrides, grid axes (in the spec's order) and the seed count."""

    source: str
    base: dict[str, Any]
    grid: dict[str, list[Any]]
    seeds: int | None  # None: no seed loop (one seed, or sim.seed given in the grid)


@dataclass(frozen=True, slots=True)
class Run:
    """One run of a sweep: its place in the spec's expansion, id, resolved config and grid point."""

    index: int
    run_id: str
    flat: dict[str, Any] = field(repr=False)  # config.to_flat of the fully resolved config
    grid: dict[str, Any]  # the grid point, as resolved values
    seed: int


# ---- specs --------------------------------------------------------------------------------------
def load_spec(path: str | Path) -> Spec:
    """Read a spec file; ConfigError (one line) for a missing, malformed or invalid spec."""
    return parse_spec(config.read_toml(path, "spec"), str(Path(path)))


def parse_spec(data: dict[str, Any], source: str = "<spec>") -> Spec:
    """Check a spec's structure and keys (values are checked by :func:`expand`)."""
    for key in data:
        if key not in SPEC_KEYS:
            raise ConfigError(f"{key}: unknown spec key; a spec has [base], [grid] and seeds")
    base_t = data.get("base", {})
    grid_t = data.get("grid", {})
    if not isinstance(base_t, dict):
        raise ConfigError("base: must be a table of dotted keys ([base])")
    if not isinstance(grid_t, dict):
        raise ConfigError("grid: must be a table of dotted keys to lists ([grid])")
    base = config.flatten(base_t)
    grid = config.flatten(grid_t)
    for key in base:
        _check_key("[base]", key)
    for key, values in grid.items():
        _check_key("[grid]", key)
        if not isinstance(values, list):
            raise ConfigError(f"[grid] {key} = {_show(values)}: must be a list of values")
        if not values:
            raise ConfigError(f"[grid] {key}: empty list; give at least one value")
        if key in base:
            raise ConfigError(f"[grid] {key}: also set in [base]; give it in one place")
    seeds = data.get("seeds")
    if "seeds" in data:
        if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
            raise ConfigError(f"seeds = {_show(seeds)}: must be a positive integer (runs per grid point)")
        for where, table in (("[base]", base), ("[grid]", grid)):
            if "sim.seed" in table:
                raise ConfigError(f"{where} sim.seed: set by seeds = {seeds}; give one or the other")
    return Spec(source=source, base=base, grid=grid, seeds=seeds)


def _check_key(where: str, key: str) -> None:
    try:
        config.check_key(key)
    except ConfigError as e:
        raise ConfigError(f"{where} {e}") from None


def _show(v: Any) -> str:
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    return json.dumps(v, default=str)


def expand(spec: Spec) -> list[Run]:
    """Every run of the spec, built and validated, in order (grid points in the cross product's
    order, seeds innermost); duplicates (the same resolved config twice) are kept once."""
    try:
        base_cfg = config.build(spec.base)
    except ConfigError as e:
        raise ConfigError(f"[base] {e}") from None
    del base_cfg
    for key, values in spec.grid.items():  # each value alone first, so an error names its key
        for v in values:
            try:
                config.build({**spec.base, key: v})
            except ConfigError as e:
                raise ConfigError(f"[grid] {e}") from None
    keys = list(spec.grid)
    seeds = range(spec.seeds) if spec.seeds is not None else [None]
    runs: list[Run] = []
    seen: set[str] = set()
    for combo in itertools.product(*(spec.grid[k] for k in keys)):
        point = dict(zip(keys, combo, strict=True))
        try:
            cfg = config.build({**spec.base, **point})
        except ConfigError as e:
            raise ConfigError(f"grid point {_show(point)}: {e}") from None
        for seed in seeds:
            c = cfg if seed is None else replace(cfg, sim=replace(cfg.sim, seed=seed))
            flat = config.to_flat(c)
            rid = run_id(flat)
            if rid in seen:
                continue
            seen.add(rid)
            runs.append(Run(index=len(runs), run_id=rid, flat=flat, grid={k: flat[k] for k in keys},
                            seed=c.sim.seed))
    return runs


# ---- running ------------------------------------------------------------------------------------
def run_chunk(flats: Sequence[dict[str, Any]], backend: str, batch: int, nthread: int = 1
              ) -> list[dict[str, Any]]:
    """A task: run these configs through :func:`quadsim.batch.run_many`; the records, in order.

    Runs in pool and Dask workers, which never touch the store."""
    return run_many(list(flats), backend, batch=max(1, min(int(batch), len(flats))), nthread=nthread)


@dataclass(slots=True)
class SweepReport:
    total: int  # runs the spec makes
    stored_before: int  # of them already in the store
    ran: int  # run now
    errors: int  # of those, error records
    wall_s: float
    other_versions: dict[str, int] = field(default_factory=dict)  # stored runs made by other code


def _chunks(runs: Sequence[Run], size: int) -> list[list[Run]]:
    return [list(runs[i : i + size]) for i in range(0, len(runs), size)]


def _progress(total: int, enabled: bool | None) -> Any:
    from tqdm import tqdm

    on = sys.stderr.isatty() if enabled is None else enabled
    return tqdm(total=total, unit="run", disable=not on, file=sys.stderr, dynamic_ncols=True, smoothing=0.05)


def pending_runs(runs: Sequence[Run], store_path: str | Path) -> tuple[list[Run], int]:
    """(runs not yet stored, how many of the spec's runs are stored); reads without creating."""
    if not Path(store_path).exists():
        return list(runs), 0
    with Store(store_path, readonly=True) as st:
        done = st.done_ids()
    todo = [r for r in runs if r.run_id not in done]
    return todo, len(runs) - len(todo)


def run_sweep(runs: Sequence[Run], store_path: str | Path, *, backend: str = "engine", grid_keys: Sequence[str] = (),
              workers: int | None = None, batch: int = 1024, scheduler: str | None = None,
              chunk: int | None = None, progress: bool | None = None,
              on_chunk: Callable[[int], None] | None = None) -> SweepReport:
    """Run the runs the store does not hold yet, writing each finished chunk in one transaction.

    Parameters
    ----------
    runs : from :func:`expand`.
    store_path : the SQLite results file (created if missing).
    backend : ``"engine"`` | ``"analytic"``.
    grid_keys : the spec's grid keys (remembered as export columns).
    workers : process-pool workers without ``scheduler`` (1 or None: in this process); Dask workers of
        ``scheduler="local"``.
    batch : slots per batch.
    scheduler : None, ``"local"`` (a new ``dask.distributed.LocalCluster``) or a scheduler address.
    chunk : runs per transaction and per task (default :data:`DEFAULT_CHUNK`, fewer per task so that
        every worker gets several).
    progress : tqdm bar on stderr; None: only when stderr is a terminal.
    on_chunk : called with the number of runs written after each transaction (tests use it).
    """
    if backend not in BACKENDS:
        raise ConfigError(f"--backend {backend}: must be one of {' | '.join(BACKENDS)}")
    t0 = time.perf_counter()
    with Store(store_path) as st:
        st.claim_backend(backend)
        st.add_grid_keys(list(grid_keys))
        done = st.done_ids()
        todo = [r for r in runs if r.run_id not in done]
        report = SweepReport(total=len(runs), stored_before=len(runs) - len(todo), ran=0, errors=0, wall_s=0.0)
        if report.stored_before:
            mine = versions()[0]
            report.other_versions = {v: n for v, n in st.versions_of(r.run_id for r in runs).items() if v != mine}
        bar = _progress(len(todo), progress)

        def write(rows: list[tuple[Run, dict[str, Any]]], tick: bool = True) -> None:
            st.write(rows, backend)
            report.ran += len(rows)
            report.errors += sum(rec["status"] == "error" for _, rec in rows)
            if tick:
                bar.update(len(rows))
            if on_chunk is not None:
                on_chunk(len(rows))

        try:
            if todo:
                if scheduler:
                    _run_dask(todo, write, backend, batch, scheduler, workers, chunk)
                elif workers is not None and workers > 1:
                    _run_pool(todo, write, backend, batch, workers, chunk)
                else:
                    _run_local(todo, write, backend, batch, chunk or DEFAULT_CHUNK, bar)
        finally:
            bar.close()
    report.wall_s = time.perf_counter() - t0
    return report


def _run_local(todo: list[Run], write: Callable, backend: str, batch: int, chunk: int, bar: Any) -> None:
    buf: list[tuple[Run, dict[str, Any]]] = []

    def on_result(i: int, rec: dict[str, Any]) -> None:
        buf.append((todo[i], rec))
        bar.update(1)
        if len(buf) >= chunk:
            write(buf[:], tick=False)
            buf.clear()

    run_many([r.flat for r in todo], backend, batch=batch, on_result=on_result)
    if buf:
        write(buf[:], tick=False)


def _task_size(n: int, workers: int, chunk: int | None) -> int:
    if chunk:
        return int(chunk)
    return max(1, min(DEFAULT_CHUNK, math.ceil(n / (4 * workers))))


def _run_pool(todo: list[Run], write: Callable, backend: str, batch: int, workers: int, chunk: int | None) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    tasks = _chunks(todo, _task_size(len(todo), workers, chunk))
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(method)) as ex:
        futs = {ex.submit(run_chunk, [r.flat for r in t], backend, batch, 1): t for t in tasks}
        try:
            for fut in as_completed(futs):
                write(list(zip(futs[fut], fut.result(), strict=True)))
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def _run_dask(todo: list[Run], write: Callable, backend: str, batch: int, scheduler: str,
              workers: int | None, chunk: int | None) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:  # pragma: no cover - dask is the "cluster" extra
        raise ConfigError("--scheduler: needs dask[distributed] (pip install 'quadsim[cluster]')") from None
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        import dask

        try:  # a typo in the address should not hang the command: 10 s unless configured
            client = Client(scheduler, timeout=dask.config.get("quadsim.connect_timeout", "10s"))
        except (OSError, ValueError, TimeoutError) as e:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect ({e})") from None
    try:
        nworkers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
        tasks = _chunks(todo, _task_size(len(todo), nworkers, chunk))
        futs = {}
        for t in tasks:
            futs[client.submit(run_chunk, [r.flat for r in t], backend, batch, 1, pure=False)] = t
        for fut in as_completed(list(futs)):
            write(list(zip(futs[fut], fut.result(), strict=True)))
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---- summaries, plots, export -------------------------------------------------------------------
def _point_key(grid: dict[str, Any], keys: Sequence[str]) -> str:
    return json.dumps([grid.get(k) for k in keys])


def summarize(runs: Sequence[Run], store_path: str | Path, keys: Sequence[str]) -> list[dict[str, Any]]:
    """Per grid point of the spec: runs stored, captured, errors, capture rate, and t_F statistics
    (mean, std, 5/50/95th percentiles) over the captured runs."""
    with Store(store_path, readonly=True) as st:
        rows = st.rows(r.run_id for r in runs)
    by_point: dict[str, list[dict[str, Any]]] = {}
    order: dict[str, dict[str, Any]] = {}
    for r in runs:
        order.setdefault(_point_key(r.grid, keys), r.grid)
    for row in rows:
        by_point.setdefault(_point_key(row["grid"], keys), []).append(row)
    out = []
    for pk, grid in order.items():
        rs = by_point.get(pk, [])
        tf = np.array([r["t_final_s"] for r in rs if r["status"] == "captured"], dtype=float)
        n = len(rs)
        stats: dict[str, Any] = {"grid": grid, "runs": n,
                                 "captured": int(sum(r["status"] == "captured" for r in rs)),
                                 "timeout": int(sum(r["status"] == "timeout" for r in rs)),
                                 "diverged": int(sum(r["status"] == "diverged" for r in rs)),
                                 "errors": int(sum(r["status"] == "error" for r in rs))}
        stats["capture_rate"] = stats["captured"] / n if n else None
        if tf.size:
            p5, p50, p95 = np.percentile(tf, [5, 50, 95])
            stats.update(t_final_mean_s=float(tf.mean()), t_final_std_s=float(tf.std(ddof=1)) if tf.size > 1 else 0.0,
                         t_final_min_s=float(tf.min()), t_final_p5_s=float(p5), t_final_p50_s=float(p50),
                         t_final_p95_s=float(p95), t_final_max_s=float(tf.max()))
        else:
            stats.update(dict.fromkeys(("t_final_mean_s", "t_final_std_s", "t_final_min_s", "t_final_p5_s",
                                        "t_final_p50_s", "t_final_p95_s", "t_final_max_s")))
        out.append(stats)
    return out


def format_summary(stats: Sequence[dict[str, Any]], keys: Sequence[str]) -> str:
    """A markdown table of :func:`summarize`."""
    def f(v: float | None, fmt: str = ".3f") -> str:
        return "-" if v is None else format(v, fmt)

    head = [*keys, "runs", "captured", "timeout", "diverged", "error", "capture rate", "t_F mean s", "t_F std s",
            "t_F p5 s", "t_F p50 s", "t_F p95 s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in head) + "|"]
    for s in stats:
        cells = [_cell(s["grid"].get(k)) for k in keys]
        cells += [str(s["runs"]), str(s["captured"]), str(s["timeout"]), str(s["diverged"]), str(s["errors"]),
                  f(s["capture_rate"], ".1%"), f(s["t_final_mean_s"]), f(s["t_final_std_s"]),
                  f(s["t_final_p5_s"]), f(s["t_final_p50_s"]), f(s["t_final_p95_s"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _cell(v: Any) -> str:
    """A grid value as a CSV/table cell: strings as they are, numbers as repr, lists and bools as JSON."""
    if v is None:
        return ""
    if isinstance(v, str):
        return v
    if isinstance(v, bool | list | tuple):
        return json.dumps(v)
    return repr(v)


def plot_summary(runs: Sequence[Run], store_path: str | Path, keys: Sequence[str], axis: str,
                 path: str | Path) -> None:
    """t_F of the captured runs against one grid axis: each run a dot, the mean +- std a line, one
    line per combination of the other grid keys. Written with matplotlib's Agg backend."""
    if axis not in keys:
        raise ConfigError(f"--axis {axis}: must be one of the spec's grid keys ({', '.join(keys) or 'none'})")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with Store(store_path, readonly=True) as st:
        rows = st.rows(r.run_id for r in runs)
    xs = list(dict.fromkeys(_cell(r.grid[axis]) for r in runs))
    numeric = all(isinstance(r.grid[axis], int | float) and not isinstance(r.grid[axis], bool) for r in runs)
    others = [k for k in keys if k != axis]
    series: dict[str, dict[str, list[float]]] = {}
    for row in rows:
        if row["status"] != "captured":
            continue
        label = ", ".join(f"{k}={_cell(row['grid'].get(k))}" for k in others) or "all"
        series.setdefault(label, {}).setdefault(_cell(row["grid"][axis]), []).append(row["t_final_s"])
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    pos = {x: (float(x) if numeric else i) for i, x in enumerate(xs)}
    for label, pts in series.items():
        xv = [x for x in xs if x in pts]
        for x in xv:
            ax.plot([pos[x]] * len(pts[x]), pts[x], ".", alpha=0.25, ms=3, color="0.5")
        mean = [float(np.mean(pts[x])) for x in xv]
        std = [float(np.std(pts[x])) for x in xv]
        ax.errorbar([pos[x] for x in xv], mean, yerr=std, marker="o", capsize=3, label=label)
    if not numeric:
        ax.set_xticks(range(len(xs)), xs)
    ax.set_xlabel(axis)
    ax.set_ylabel("t_F of captured runs, s")
    ax.set_title(f"engagement time against {axis}")
    ax.grid(alpha=0.3)
    if series:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def export_columns(keys: Sequence[str]) -> list[str]:
    return ["run_id", *keys, "seed", "status", *EXPORT_METRICS, "error"]


def export_csv(store_path: str | Path, out: Any) -> int:
    """Write one CSV row per stored run (spec order): run_id, one column per grid key, seed, status,
    the metrics (t_final_s, min_miss_m, max_speed_mps, energy_j first), error. Returns the rows."""
    import csv

    with Store(store_path, readonly=True) as st:
        keys = st.grid_keys()
        rows = st.rows()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(export_columns(keys))
    for r in rows:
        w.writerow([r["run_id"], *[_cell(r["grid"].get(k)) for k in keys], r["seed"], r["status"],
                    *["" if r[m] is None else repr(r[m]) for m in EXPORT_METRICS], r["error"] or ""])
    return len(rows)


def compare_stores(path_a: str | Path, path_b: str | Path) -> dict[str, Any]:
    """Run-by-run differences between two stores of the same runs (e.g. the engine and analytic
    backends on one spec), over the run ids both hold.

    Returns a dict: ``runs`` compared, ``same_status``, ``status_pairs`` {"a->b": count} where they
    differ, and over the runs captured in both: ``t_final_equal`` (bitwise), ``t_final_abs_diff_s``
    (max, p99), ``min_miss_abs_diff_m`` (max, median), ``max_speed_rel_diff`` and ``energy_rel_diff``
    (max, median), and per grid point the capture rates and t_F means of both.
    """
    with Store(path_a, readonly=True) as sa, Store(path_b, readonly=True) as sb:
        ra = {r["run_id"]: r for r in sa.rows()}
        rb = {r["run_id"]: r for r in sb.rows()}
        keys = sa.grid_keys()
    common = [k for k in ra if k in rb]
    pairs: dict[str, int] = {}
    both = []
    for k in common:
        a, b = ra[k], rb[k]
        if a["status"] != b["status"]:
            key = f"{a['status']}->{b['status']}"
            pairs[key] = pairs.get(key, 0) + 1
        elif a["status"] == "captured":
            both.append((a, b))

    def stat(vals: list[float], *qs: str) -> dict[str, float | None]:
        v = np.abs(np.array(vals, dtype=float))
        out: dict[str, float | None] = {}
        for q in qs:
            out[q] = None if not v.size else float(v.max() if q == "max" else np.median(v) if q == "median"
                                                    else np.percentile(v, 99))
        return out

    dtf = [b["t_final_s"] - a["t_final_s"] for a, b in both]
    points: dict[str, dict[str, Any]] = {}
    for k in common:
        a, b = ra[k], rb[k]
        pk = _point_key(a["grid"], keys)
        p = points.setdefault(pk, {"grid": a["grid"], "runs": 0, "captured_a": 0, "captured_b": 0, "tf_a": [],
                                   "tf_b": []})
        p["runs"] += 1
        for side, r in (("a", a), ("b", b)):
            if r["status"] == "captured":
                p[f"captured_{side}"] += 1
                p[f"tf_{side}"].append(r["t_final_s"])
    per_point = []
    for p in points.values():
        per_point.append({"grid": p["grid"], "runs": p["runs"],
                          "capture_rate_a": p["captured_a"] / p["runs"], "capture_rate_b": p["captured_b"] / p["runs"],
                          "t_final_mean_a_s": float(np.mean(p["tf_a"])) if p["tf_a"] else None,
                          "t_final_mean_b_s": float(np.mean(p["tf_b"])) if p["tf_b"] else None})
    return {
        "runs": len(common),
        "same_status": len(common) - sum(pairs.values()),
        "status_pairs": pairs,
        "captured_both": len(both),
        "t_final_equal": int(sum(d == 0.0 for d in dtf)),
        "t_final_within_1_step": int(sum(abs(d) <= 1.0001e-3 for d in dtf)),
        "t_final_abs_diff_s": stat(dtf, "max", "p99"),
        "min_miss_abs_diff_m": stat([b["min_miss_m"] - a["min_miss_m"] for a, b in both], "max", "median"),
        "max_speed_rel_diff": stat([b["max_speed_mps"] / a["max_speed_mps"] - 1 for a, b in both], "max", "median"),
        "energy_rel_diff": stat([b["energy_j"] / a["energy_j"] - 1 for a, b in both], "max", "median"),
        "per_point": per_point,
    }
