"""Compiled kernels without reference counting: borrowed array views and an uncounted twin of a kernel.

numba counts the references of every array a compiled function hands on: each array argument of an
inlined stage and each row view (``P_[i]``) costs an atomic increment and decrement of its owner's
count, about 25 pairs per row and control period in :func:`quadsim.kernel.control_step_table`, each an
out-of-line call that spills the floating point registers around it, and on numba's threads the
blocks of both cores increment the same counters. None of it is needed while the kernel runs: its
caller holds the arrays for the whole call. Two tools remove it for the analytic backend
(:mod:`quadsim.analytic_batch`), without touching the shared kernel's code or its numbers:

- :func:`borrowed`: a view of an array without its owner (meminfo NULL), whose counting is a no-op
  test. Valid while the array it views is alive.
- :func:`uncounted`: a twin of a compiled function, compiled from the same code with numba's runtime
  off (``_nrt=False``: no counting at all), where ``np.empty(n)`` of a literal n is a stack array.
  The twin's arithmetic is the function's own (same source, same flags but the runtime), so its
  results are bit-identical. A function that allocates otherwise cannot be twinned: the twin then
  fails to compile, loudly.
"""

from __future__ import annotations

import types as pytypes
from typing import Any

import numpy as np
from numba import config, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

if config.DISABLE_JIT:  # pure Python: nothing is counted, a view is the array itself
    def borrowed(a):  # noqa: ANN001, ANN201
        return a
else:
    @intrinsic
    def borrowed(typingctx, a):  # noqa: ARG001 - numba's intrinsic signature
        """The array ``a`` without its owner (meminfo and parent NULL): its views count nothing."""
        if not isinstance(a, types.Array):
            return None

        def codegen(context, builder, signature, args):
            ty = signature.args[0]
            src = context.make_array(ty)(context, builder, value=args[0])
            dst = context.make_array(ty)(context, builder)
            context.populate_array(dst, data=src.data, shape=cgutils.unpack_tuple(builder, src.shape),
                                   strides=cgutils.unpack_tuple(builder, src.strides), itemsize=src.itemsize,
                                   meminfo=None)
            return dst._getvalue()

        return a(a), codegen


@intrinsic(prefer_literal=True)
def _stack_empty(typingctx, n):  # noqa: ARG001 - numba's intrinsic signature
    """``np.empty(n)`` (float64) of a literal n on the stack of the calling function (no runtime)."""
    if not isinstance(n, types.IntegerLiteral) or n.literal_value < 0:
        return None
    size = n.literal_value
    arrty = types.Array(types.float64, 1, "C")

    def codegen(context, builder, signature, args):
        data = cgutils.alloca_once(builder, context.get_value_type(types.float64), size=max(size, 1))
        ary = context.make_array(arrty)(context, builder)
        intp = lambda v: context.get_constant(types.intp, v)  # noqa: E731
        context.populate_array(ary, data=data, shape=[intp(size)], strides=[intp(8)], itemsize=intp(8), meminfo=None)
        return ary._getvalue()

    return arrty(n), codegen


# The ``np`` an uncounted twin sees: numpy's own names, but np.empty on the stack.
_STACK_NP = pytypes.ModuleType("quadsim.refcount.stack_numpy")
_STACK_NP.__dict__.update({k: v for k, v in np.__dict__.items() if not k.startswith("__")})
_STACK_NP.empty = _stack_empty


def uncounted(dispatcher: Any, name: str) -> Any:
    """A twin of the compiled function ``dispatcher`` under the name ``name`` (its own cache entry),
    compiled without numba's runtime: no reference counting, ``np.empty(<literal>)`` on the stack.

    Its globals are those of the function's module with ``np`` replaced, so the inlined stages and the
    callees are the module's own. Call it only on arrays its caller keeps alive (:func:`borrowed` views).
    """
    fn = dispatcher.py_func
    glb = dict(fn.__globals__)
    glb["np"] = _STACK_NP
    twin = pytypes.FunctionType(fn.__code__, glb, name, fn.__defaults__, fn.__closure__)
    twin.__qualname__ = name
    twin.__doc__ = f"{fn.__qualname__} without reference counting (quadsim.refcount.uncounted)."
    twin.__module__ = fn.__module__
    if config.DISABLE_JIT:
        return fn
    opts = {k: v for k, v in dispatcher.targetoptions.items() if k != "nopython"}
    return njit(**{**opts, "_nrt": False})(twin)


__all__ = ["borrowed", "uncounted"]
