"""Thin MuJoCo adapter: models per parameter set, initial states, and the compiled stepping loop.

Only this module (and :mod:`quadsim.render`) touches MjModel/MjData. The single-run loop is compiled
with numba and calls ``mj_step`` through its C symbol, so that no Python runs between physics steps:
one engagement then costs little more than bare ``mj_step`` (scripts/bench.py measures both).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os

import mujoco
import numpy as np
from numba import njit

from quadsim import kernel
from quadsim.model import ModelIndex, build_model
from quadsim.params import QuadParams, SimParams


def _libmujoco() -> ctypes.CDLL:
    here = os.path.dirname(mujoco.__file__)
    libs = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib"))
                  + glob.glob(os.path.join(here, "mujoco.dll")))
    if not libs:  # pragma: no cover - every mujoco wheel ships the shared library beside the bindings
        raise RuntimeError(f"no MuJoCo shared library found in {here}")
    return ctypes.CDLL(libs[0])


LAST_WARNINGS: list[str] = []


def _quiet_warning(msg: str) -> None:
    """MuJoCo's warnings are counted in MjData.warning and end the run as diverged; keep their text
    here instead of printing it to stdout (which carries JSON) and MUJOCO_LOG.TXT."""
    LAST_WARNINGS.append(str(msg))
    del LAST_WARNINGS[:-20]


mujoco.set_mju_user_warning(_quiet_warning)

_LIB = _libmujoco()
_mj_step = _LIB.mj_step
_mj_step.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
_mj_step.restype = None


@functools.lru_cache(maxsize=16)
def model_for(quad: QuadParams, sim: SimParams) -> tuple[mujoco.MjModel, ModelIndex]:
    """The compiled model of a parameter set (cached: parameters are frozen and hashable)."""
    return build_model(quad, sim)


def initial_qpos_qvel(m: mujoco.MjModel, idx: ModelIndex, pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Sec. 8's start: point C at rest at the origin, level, rotors stopped."""
    qpos = m.qpos0.copy()
    qpos[idx.qpos_root : idx.qpos_root + 7] = [*pos, 1.0, 0.0, 0.0, 0.0]
    return qpos, np.zeros(m.nv)


def warnings_raised(d: mujoco.MjData) -> int:
    """Number of MuJoCo warnings counted in d."""
    return int(sum(w.number for w in d.warning))


# The loop is compiled per process (cache=False): it embeds the address of mj_step, which changes
# from one process to the next; the kernels it calls are cached.
@njit(cache=False)
def _loop(m_ptr, d_ptr, P, S, qpos, qvel, ctrl, mpos, mquat, xfrc, dist, I, do_log, logbuf, nsub, kmax, ptab):
    steps = 0
    for _ in range(kmax):
        if kernel.control_step_table(P, S, qpos, qvel, ctrl, mpos, mquat, xfrc, dist, I, do_log, logbuf,
                                     ptab) == 0:
            break
        for _s in range(nsub):
            _mj_step(m_ptr, d_ptr)
        steps += nsub
    return steps


def run_loop(m: mujoco.MjModel, d: mujoco.MjData, P: np.ndarray, S: np.ndarray, dist: np.ndarray,
             I: np.ndarray, logbuf: np.ndarray | None, nsub: int, kmax: int,
             ptab: np.ndarray | None = None) -> int:
    """Run one engagement on (m, d) to its end; returns the number of physics steps taken.

    ptab: the tabulated platform path (1, K, 7) when P's path code is "table".
    """
    do_log = logbuf is not None
    lb = logbuf if do_log else np.zeros((1, 1, kernel.NCOL))
    tab = np.zeros((1, 1, 7)) if ptab is None else np.ascontiguousarray(ptab, dtype=float)
    return int(_loop(m._address, d._address, P, S, d.qpos.reshape(1, -1), d.qvel.reshape(1, -1),
                     d.ctrl.reshape(1, -1), d.mocap_pos.reshape(1, *d.mocap_pos.shape),
                     d.mocap_quat.reshape(1, *d.mocap_quat.shape),
                     d.xfrc_applied.reshape(1, *d.xfrc_applied.shape), dist, I, do_log, lb, nsub, kmax, tab))
