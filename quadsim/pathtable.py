"""A platform path from a table: ``platform.path = "table"`` with ``platform.table_csv = PATH``.

The CSV has a header naming at least the columns ``t, x, y, z`` (s, m, world frame; other columns are
ignored) and one row per sample, times strictly increasing from t_0 <= 0. Point T is the piecewise-linear
interpolation of the positions; its velocity is the second-order finite difference of the table
(``numpy.gradient``) interpolated the same way, so a table sampled from a smooth path gives that path's
velocity to O(dt^2). After the last sample the platform stays at the last position with zero velocity.
The heading (the mocap body's yaw) is the direction of the velocity.

The file is read once per (path, size, mtime) and kept.
"""

from __future__ import annotations

import csv
import functools
import os
from collections.abc import Callable

import numpy as np

COLUMNS = ("t", "x", "y", "z")
MAX_ROWS = 10_000_000


@functools.lru_cache(maxsize=32)
def _load(path: str, size: int, mtime_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    with open(path, newline="") as f:
        header = [h.strip() for h in next(csv.reader(f), [])]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise ValueError(f"platform.table_csv = {path!r}: no column {missing[0]!r} (the header needs t, x, y, z)")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, comments="#",
                          usecols=[header.index(c) for c in COLUMNS])
    except ValueError as e:
        raise ValueError(f"platform.table_csv = {path!r}: not a table of numbers ({e})") from None
    if data.shape[0] < 2 or data.shape[0] > MAX_ROWS:
        raise ValueError(f"platform.table_csv = {path!r}: {data.shape[0]} rows; needs 2 to {MAX_ROWS}")
    if not np.isfinite(data).all():
        raise ValueError(f"platform.table_csv = {path!r}: has non-finite values")
    t, pos = data[:, 0], data[:, 1:4]
    if not np.all(np.diff(t) > 0):
        raise ValueError(f"platform.table_csv = {path!r}: column t must increase strictly")
    if t[0] > 0:
        raise ValueError(f"platform.table_csv = {path!r}: the table starts at t = {t[0]!r} s; it must cover t = 0")
    vel = np.gradient(pos, t, axis=0)
    return t, pos, vel


def load(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (K,), pos (K, 3), vel (K, 3)) of a table CSV; ValueError naming ``platform.table_csv`` when it is
    missing or malformed."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise ValueError(f"platform.table_csv = {path!r}: {e.strerror or e}") from None
    if not os.path.isfile(path):
        raise ValueError(f"platform.table_csv = {path!r}: not a regular file")
    return _load(os.path.abspath(path), st.st_size, st.st_mtime_ns)


def path_function(path: str) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The table as a path ``f(t) -> (pos (T, 3), vel (T, 3))`` (module docstring)."""
    tt, pos, vel = load(path)

    def f(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        p = np.column_stack([np.interp(t, tt, pos[:, j]) for j in range(3)])
        v = np.column_stack([np.interp(t, tt, vel[:, j]) for j in range(3)])
        v[t > tt[-1]] = 0.0
        return p, v

    return f


__all__ = ["COLUMNS", "load", "path_function"]
