#!/usr/bin/env python3
"""Paired A/B of analytic-kernel variants in one process: speed ratio and bit-identity.

    python scripts/kernel_ab.py VARIANTS.py [--rounds 20] [--n 16384] [--periods 40]

This machine's load moves ``scripts/bench.py``'s analytic figure by about 8 % between runs, so one run
before and one after a change cannot show a 2-3 % gain. This script builds each variant's whole
analytic step (:func:`quadsim.analytic_batch.advance_parallel` and the block functions it calls)
around that variant's control step. The variants' kernels are compiled side by side in one process.
It then:

- flies each variant 300 control periods from the same start (N default runs of seeds 0..N-1) and
  says whether the state it leaves is bit-identical to the first variant's, and how many runs are
  still flying, since a variant that ends runs early would be faster for that alone;
- calls the variants in alternation (``--rounds`` rounds of ``--periods`` periods each, the order
  reversed every other round) and prints each variant's median and best steps/s, with the median
  paired ratio against the first.

VARIANTS.py defines ``VARIANTS = {name: spec}``, the first one the reference. A spec is a control
step compiled without reference counting (``quadsim.refcount.uncounted(module.control_step_table,
"a_unique_name")``, the module being a copy of quadsim/kernel.py with the change), or a dict of
globals of quadsim/analytic_batch.py to replace (``{"_control_step_table": ..., "_advance_block":
...}``). Compiling each variant takes one to two minutes. Example, the committed kernel against
itself::

    from quadsim import kernel
    from quadsim.refcount import uncounted
    VARIANTS = {"a": uncounted(kernel.control_step_table, "cst_a"),
                "b": uncounted(kernel.control_step_table, "cst_b")}
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
import types
from typing import Any


def _chain(spec: Any, tag: str) -> Any:
    """advance_parallel of quadsim.analytic_batch, recompiled with the variant's globals."""
    from numba import njit

    import quadsim.analytic_batch as ab

    over = spec if isinstance(spec, dict) else {"_control_step_table": spec}
    glb = dict(ab.__dict__)
    glb.update(over)

    def twin(dispatcher: Any, name: str) -> Any:
        fn = dispatcher.py_func
        f = types.FunctionType(fn.__code__, glb, f"{name}_{tag}", fn.__defaults__, fn.__closure__)
        f.__module__ = fn.__module__
        opts = {k: v for k, v in dispatcher.targetoptions.items() if k not in ("nopython", "cache")}
        return njit(**opts)(f)

    if "_advance_block" not in over:
        glb["_advance_block"] = twin(ab._advance_block, "advance_block")
    glb["_advance_block_many"] = twin(ab._advance_block_many, "advance_block_many")
    return twin(ab.advance_parallel, "advance_parallel")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("variants", help="a Python file defining VARIANTS = {name: spec}")
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--n", type=int, default=16384, help="runs (rows) flown together")
    ap.add_argument("--periods", type=int, default=40, help="control periods per timed call")
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.n < 64 or args.periods < 1:
        print("kernel_ab: --rounds >= 1, --n >= 64 and --periods >= 1", file=sys.stderr)
        return 2
    try:
        spec = importlib.util.spec_from_file_location("kernel_ab_variants", args.variants)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        variants = dict(mod.VARIANTS)
    except (OSError, AttributeError, ImportError, SyntaxError) as e:
        print(f"kernel_ab: variants = {args.variants!r}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    if len(variants) < 2:
        print(f"kernel_ab: variants = {args.variants!r}: VARIANTS needs at least two entries", file=sys.stderr)
        return 2

    import numpy as np

    from quadsim import analytic_batch as ab
    from quadsim import config
    from quadsim.layout import S
    from quadsim.schema import ST

    chains = {name: _chain(s, f"v{i}") for i, (name, s) in enumerate(variants.items())}
    n, k = args.n, args.periods
    drv = ab.AnalyticDriver(n)
    drv.fill(range(n), iter(enumerate(config.build({"sim.seed": i}) for i in range(n))), lambda i, rec: None)
    e, r = drv.phys, drv.runs
    arrays = (r.S, e.qpos, e.qvel, e.ctrl, e.xfrc, e.warn)
    start = [a.copy() for a in arrays]

    def restore() -> None:
        for dst, src in zip(arrays, start, strict=True):
            dst[:] = src

    def call(f: Any, periods: int) -> None:
        f(periods, False, e.nblk, r.P, r.S, e.qpos, e.qvel, e.ctrl, e.mocap_pos, e.mocap_quat, e.xfrc, e.I,
          e._nolog, r.ptab, e.h, e.nsub, e.warn)

    names = list(chains)
    ends = {}
    for name, f in chains.items():
        restore()
        call(f, 1)  # compiles
        call(f, 300)
        ends[name] = (r.S.copy(), e.qpos.copy(), e.qvel.copy())
        flying = int((r.S[:, S.STATUS] == ST.RUNNING).sum())
        print(f"{name}: {flying} of {n} runs still flying after 301 periods", flush=True)
    ref = ends[names[0]]
    for name in names[1:]:
        same = all(np.array_equal(a, b, equal_nan=True) for a, b in zip(ends[name], ref, strict=True))
        print(f"{name}: bit-identical to {names[0]}: {same}")
    restore()
    rates: dict[str, list[float]] = {name: [] for name in names}
    for rnd in range(args.rounds):
        for name in names if rnd % 2 == 0 else names[::-1]:
            t0 = time.perf_counter()
            call(chains[name], k)
            rates[name].append(n * k / (time.perf_counter() - t0))
    for name in names:
        print(f"{name}: median {statistics.median(rates[name]) / 1e6:.3f} M steps/s, best "
              f"{max(rates[name]) / 1e6:.3f}")
    for name in names[1:]:
        ratio = statistics.median(b / a for a, b in zip(rates[names[0]], rates[name], strict=True))
        print(f"{name} / {names[0]}: paired median ratio {ratio:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
