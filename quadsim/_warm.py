"""Compile quadsim's kernels into numba's on-disk cache (``make install`` runs it), so that the first
``quadsim run``, ``sweep`` or ``table2 --backend analytic`` does not wait for them.

Each backend has its own compiled loop: the single-run engine (about 30 s on 2 cores), the engine's
Batch (its arrays have another layout: about 35 s) and the analytic backend (its kernel without
reference counting, quadsim.refcount: about 70 s). ``python -m quadsim._warm`` flies one short run on
each and prints the time of each; a second call finds them cached and takes a few seconds.
"""

from __future__ import annotations

import sys
import time


def main() -> int:
    from quadsim import batch, config, sim

    cfg = config.build({"sim.t_max_s": 0.1})
    for what, fn in (("the analytic backend", lambda: batch.run_many([cfg], "analytic")),
                     ("one engagement on MuJoCo", lambda: sim.run(cfg)),
                     ("a Batch of engagements on MuJoCo", lambda: batch.run_many([cfg, cfg], "engine"))):
        t0 = time.perf_counter()
        fn()
        sys.stdout.write(f"quadsim: compiled {what} in {time.perf_counter() - t0:.0f} s\n")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
