"""Atomic outputs: write beside the target, fsync, rename; a failure leaves the old file and no temporary.

Every file quadsim writes for a user goes through :func:`atomic_write` (an open file object) or
:func:`atomic_path` (a temporary path, for writers that want a name: ffmpeg, matplotlib, imageio).
The temporary lives in the target's own folder (a rename is atomic only within one file system),
is named ``.<target name>.<random>.tmp<suffix>`` (hidden, so a shell glob never picks it up; the
real suffix last, for writers that choose a format by name),
and is removed on any failure, including ``KeyboardInterrupt``. The target appears only complete: a
reader sees the old file or the new one, never a part, and a full disk fails before the rename.

Errors are ``OSError`` with ``filename`` set to the target (the CLI reports them as exit 2 naming
the path), also where the OS raised one without a name (``ENOSPC`` from ``write``).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_path", "atomic_write", "check_writable", "same_file"]


def _umask_mode() -> int:
    """The mode a plain ``open(path, "w")`` would give a new file (0o666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def check_writable(path: str | Path) -> Path:
    """The target as a Path, after the checks that can fail before any work is done.

    Raises ``IsADirectoryError`` for a folder, ``FileNotFoundError`` when the parent folder is
    missing, ``NotADirectoryError`` when the parent is a file, ``PermissionError`` when the folder
    cannot take a new file; each with ``filename`` = the target.
    """
    p = Path(path)
    if p.is_dir():
        raise IsADirectoryError(21, "is a directory", str(p))
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise FileNotFoundError(2, "no such directory", str(p))
    if not parent.is_dir():
        raise NotADirectoryError(20, f"{parent} is not a directory", str(p))
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PermissionError(13, f"cannot write in {parent}", str(p))
    return p


def same_file(a: str | Path, b: str | Path) -> bool:
    """True when two paths name one file (also through links or ``./``); False if either is missing."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - some file systems do not open folders
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - nor fsync them
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """A temporary path beside ``path``; on a clean exit it is fsynced and renamed onto ``path``.

    Parameters
    ----------
    path : the target file.
    suffix : the temporary's suffix (default the target's, e.g. ``.mp4``, for writers that pick a
        format from the name); the temporary is ``.<name>.<random>.tmp<suffix>``.

    The caller writes the file at the yielded path (it exists, empty). If the block raises, or the
    file is missing when it ends, the temporary is removed and the target is untouched.
    """
    target = check_writable(path)
    parent = target.parent if str(target.parent) else Path(".")
    sfx = target.suffix if suffix is None else suffix
    try:
        fd, tmp_name = tempfile.mkstemp(dir=parent, prefix=f".{target.name}.", suffix=f".tmp{sfx}")
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(target)) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, _umask_mode())
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except OSError as e:
        _unlink(tmp)
        raise OSError(e.errno, e.strerror, str(target)) from None
    except BaseException:
        _unlink(tmp)
        raise
    _fsync_dir(parent)


def _unlink(p: Path) -> None:
    with contextlib.suppress(OSError):
        p.unlink()


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "w", **open_kw: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; rename it onto ``path`` on a clean exit.

    Parameters
    ----------
    path : the target file.
    mode : ``"w"`` (text) or ``"wb"`` (binary).
    **open_kw : passed to ``open`` (``newline=""``, ``encoding=...``).

    Usage::

        with atomic_write("out.csv", newline="") as f:
            f.write(...)

    The data are flushed and fsynced before the rename, so a full disk raises here (``OSError``
    with ``filename`` = ``path``) and the old file stays as it was.
    """
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"atomic_write: mode {mode!r}: must be 'w' or 'wb'")
    with atomic_path(path) as tmp, open(tmp, mode, **open_kw) as f:
        yield f
        f.flush()
        os.fsync(f.fileno())
