"""quadsim.refcount: borrowed views and the uncounted twin of a compiled function give the same bits."""

from __future__ import annotations

import numpy as np
from numba import njit

from quadsim import analytic_batch as ab
from quadsim import batch, config, kernel
from quadsim.refcount import borrowed, uncounted


@njit(cache=True)
def _rows_scaled(a, out):  # noqa: ANN001, ANN202 - a function that allocates with np.empty(literal)
    tmp = np.empty(3)
    for i in range(a.shape[0]):
        r = a[i]
        for j in range(3):
            tmp[j] = r[j] / 3.0
        out[i] = tmp[0] + tmp[1] * tmp[2]
    return out.sum()


_rows_scaled_uncounted = uncounted(_rows_scaled, "_rows_scaled_uncounted")


@njit
def _via_borrowed(a, out):  # noqa: ANN001, ANN202
    return _rows_scaled_uncounted(borrowed(a), borrowed(out))


def test_uncounted_twin_and_borrowed_views_give_the_same_bits() -> None:
    a = np.random.default_rng(0).normal(size=(50, 3))
    out1, out2 = np.empty(50), np.empty(50)
    s1 = _rows_scaled(a, out1)
    s2 = _via_borrowed(a, out2)
    assert out1.tobytes() == out2.tobytes() and np.float64(s1).tobytes() == np.float64(s2).tobytes()


def test_the_analytic_kernel_is_the_shared_kernels_code() -> None:
    assert ab._control_step_table.py_func.__code__ is kernel.control_step_table.py_func.__code__


def test_analytic_records_do_not_depend_on_the_launch() -> None:
    """The parallel launch (blocks, borrowed views, row pairs) and the serial one give the same bits."""
    cfgs = [config.build({"sim.seed": s, "sim.t_max_s": 0.6, "platform.path": "static",
                          "platform.start_m": [3.0, 2.0, 1.0]}) for s in range(67)]
    par = batch.run_many(cfgs, "analytic", batch=67)
    ser = batch.run_many(cfgs, "analytic", batch=67, nthread=1)
    for a, b in zip(par, ser, strict=True):
        a, b = dict(a), dict(b)
        a.pop("wall_s"), b.pop("wall_s")
        assert a == b
