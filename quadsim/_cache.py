"""Point numba's on-disk cache at a folder keyed on quadsim's own source.

numba invalidates a cached function when its own file changes, but not when a function it calls,
in another file, does: after an edit to guidance.py a cached kernel.control_step (or a batch loop
that calls it) would run the old guidance. Keying the cache folder on a hash of every quadsim source
file makes any change start a fresh cache. Must run before numba is imported (quadsim/__init__.py).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def source_hash() -> str:
    h = hashlib.sha1()
    root = Path(__file__).resolve().parent
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def default_base() -> str:
    """Where the cache lives when nothing says: inside the virtual environment quadsim runs in (where
    ``make install`` warms it, :mod:`quadsim._warm`, and the Makefile's targets look), else the user's
    cache folder."""
    import sys

    if sys.prefix != sys.base_prefix:
        return os.path.join(sys.prefix, "numba-cache")
    return os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "quadsim")


def configure() -> None:
    base = os.environ.get("QUADSIM_NUMBA_CACHE") or os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        base = default_base()
    os.environ["QUADSIM_NUMBA_CACHE"] = base
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(base, f"numba-{source_hash()}")
    _prune(Path(base))


def _prune(base: Path, keep: int = 4, min_age_s: float = 3600.0) -> None:
    """Remove all but the newest ``keep`` cache folders (those untouched for an hour)."""
    import shutil
    import time

    try:
        olds = sorted(base.glob("numba-*"), key=lambda p: p.stat().st_mtime, reverse=True)[keep:]
    except OSError:
        return
    now = time.time()
    for p in olds:
        try:
            if now - p.stat().st_mtime > min_age_s:
                shutil.rmtree(p, ignore_errors=True)
        except OSError:
            pass


configure()
