"""Files a user names as input (``--config``, a sweep spec, ``--from``): checked before they are read.

A folder, a device (``/dev/zero`` never ends), a FIFO or a file too large to be what it claims to be
is refused with one line (exit 2) before any read, instead of a traceback or a read that never ends.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from quadsim.errors import ConfigError

MAX_TEXT_BYTES = 16 * 1024 * 1024  # a config or spec larger than 16 MiB is not one a person wrote
MAX_CSV_BYTES = 4 * 1024**3  # a trajectory CSV: 4 GiB (about 10 M rows of 39 columns)


def check_input(path: str | Path, what: str, max_bytes: int = MAX_TEXT_BYTES) -> Path:
    """``path`` as a Path once it is known to be a readable regular file of at most ``max_bytes``.

    Parameters
    ----------
    path : the file the user named.
    what : how the message names it (``--config``, ``spec``, ``--from``).
    max_bytes : the largest size accepted.

    Raises
    ------
    ConfigError : one line naming ``what``, the path and the reason.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise ConfigError(f"{what} {str(p)!r}: no such file") from None
    except OSError as e:
        raise ConfigError(f"{what} {str(p)!r}: {e.strerror or e}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{what} {str(p)!r}: is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{what} {str(p)!r}: not a regular file (a device, FIFO or socket)")
    if st.st_size > max_bytes:
        raise ConfigError(f"{what} {str(p)!r}: {st.st_size} bytes, more than the {max_bytes} allowed")
    if not os.access(p, os.R_OK):
        raise ConfigError(f"{what} {str(p)!r}: permission denied")
    return p
