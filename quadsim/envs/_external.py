"""The kernel's closed loop with its guidance stage replaced by an external velocity command.

:func:`quadsim.kernel.control_step_table` is recompiled here from its own code with one global rebound:
``_guidance`` reads the command from three columns appended to each run's P row (``P[:, NP:NP + 3]``,
world frame, m/s) instead of running a law. Every other stage (observation and end of the run, velocity
loop, attitude loop, allocation, environment, log) is the kernel's, compiled from the same code, so an
external command flies exactly the inner loops that ``quadsim run`` flies. The kernel change that would
make this module unnecessary (a law code ``external``) is described in docs/envs.md.

The backends are the engine's (:class:`quadsim.engine.SingleEngine`, :class:`quadsim.engine.BatchEngine`)
with their ``advance`` rebound in the same way to this control step.
"""

from __future__ import annotations

import math
import types

import numpy as np
from numba import njit

from quadsim import control as ctl
from quadsim import engine, kernel
from quadsim.layout import LIMITS, P, S

CMD = kernel.NP  # first of the three command columns appended to P (vx, vy, vz world, m/s)
NP_EXT = kernel.NP + 3


@njit(cache=True, inline="always")
def _external_guidance(p, s, t, rx, ry, rz, miss, vx, vy, vz, speed, phi, theta, psi,  # noqa: ANN001
                       xt, yt, zt, vtx, vty, vtz, dt):
    """The command of P[CMD:CMD + 3] in place of a law (the kernel's command limit still applies)."""
    vcx, vcy, vcz = p[CMD], p[CMD + 1], p[CMD + 2]
    if p[P.LIMITS] == LIMITS.command:
        vcx, vcy, vcz = ctl.clip3_s(vcx, vcy, vcz, p[P.VLIM])
    s[S.VC] = math.sqrt(vcx * vcx + vcy * vcy + vcz * vcz)
    return vcx, vcy, vcz, math.nan, math.nan, math.nan


def _rebind(fn, suffix: str, **names):  # noqa: ANN001, ANN202
    """A copy of the Python function fn whose globals have ``names`` rebound (same code, new name)."""
    g = dict(fn.__globals__)
    g.update(names)
    new = types.FunctionType(fn.__code__, g, fn.__name__ + suffix, fn.__defaults__, fn.__closure__)
    new.__qualname__ = fn.__qualname__ + suffix  # its own entry in numba's cache
    new.__module__ = fn.__module__
    new.__doc__ = fn.__doc__
    return new


control_step_table = njit(cache=True)(_rebind(kernel.control_step_table.py_func, "_external",
                                              _guidance=_external_guidance))
control_step = njit(cache=True)(_rebind(kernel.control_step.py_func, "_external",
                                        control_step_table=control_step_table))


_KERNEL = types.ModuleType("quadsim.envs._external_kernel")  # what the rebound backends call as `kernel`
_KERNEL.control_step, _KERNEL.control_step_table = control_step, control_step_table
# The single run's loop embeds mj_step's address: compiled per process, as the engine's (cache=False).
_single_periods = njit(cache=False)(_rebind(engine._single_periods.py_func, "_external", kernel=_KERNEL))


class SingleEngine(engine.SingleEngine):
    """The engine's single MjData backend, flying the external command (:func:`control_step_table`)."""

    advance = _rebind(engine.SingleEngine.advance, "_external", _single_periods=_single_periods)

    def __init__(self, m, idx, nsub: int) -> None:  # noqa: ANN001 - MjModel, ModelIndex
        super().__init__(m, idx, nsub)
        self.qpos0, self.qvel0 = engine.initial_qpos_qvel(m, idx)

    def reset(self, slots: np.ndarray) -> None:
        """Back to the start state (point C at rest at the origin), as a new MjData would be."""
        import mujoco

        mujoco.mj_resetData(self.m, self.d)
        self.d.qpos[:], self.d.qvel[:] = self.qpos0, self.qvel0
        mujoco.mj_forward(self.m, self.d)


class BatchEngine(engine.BatchEngine):
    """The engine's ``mujoco.batch.Batch`` backend, flying the external command (:func:`control_step`)."""

    advance = _rebind(engine.BatchEngine.advance, "_external", kernel=_KERNEL)
