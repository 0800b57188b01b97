"""quadsim: guidance and control of a quadrotor towards a moving land platform, on MuJoCo."""

from quadsim import (
    _cache,  # noqa: F401  - numba's cache keyed on quadsim's source (before numba loads)
    _gl,  # noqa: F401  - chooses MuJoCo's GL backend (EGL) before mujoco is imported
)

__version__ = "0.1.0"
