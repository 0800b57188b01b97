"""Presets: named sets of config values, nothing more (docs/paper-notes.md explains each reading).

- ``coherent`` (the default): the physically consistent reading of every ambiguous point.
- ``paper-literal``: every printed equation as printed.
- ``paper-best-fit``: the readings that come closest to Table 2, from the search documented in
  docs/paper-notes.md (``scripts/fit_table2.py``).
"""

from __future__ import annotations

from typing import Any

from quadsim.config import ConfigError

PRESETS: dict[str, dict[str, Any]] = {
    "coherent": {},
    "paper-literal": {
        "quad.gyro": "paper",
        "quad.yaw_damping": "eq9",
        "platform.pi": 3.14,
        "guidance.los": "literal",
        "guidance.aero_angles": "actual",
        "guidance.speed_mode": "measured",
        "guidance.lhg_no_root": "clamp",
        "guidance.lhg_speed": "current",
        "control.gravity_ff": False,
        "control.thrust": "norm",
        "control.feedforward": "difference",
        "control.attitude_model": "paper",
        "control.limits": "state",
        "control.tilt_max_deg": 180.0,
    },
    # scripts/fit_table2.py over seeds 0..63 (analytic backend): the greedy search from "coherent" ends
    # here, score 0.290 [0.280, 0.301] (bootstrap 95 % over seeds) against 0.402 [0.384, 0.421] for
    # coherent; paper-literal captures nothing (score 1.0);
    # docs/paper-notes.md, docs/readings.md.
    "paper-best-fit": {
        "control.limits": "state",
        "guidance.speed_mode": "measured",
        "guidance.lhg_speed": "current",
    },
}


def preset_overrides(name: str) -> dict[str, Any]:
    if name not in PRESETS:
        raise ConfigError(f"--preset {name!r}: must be one of {' | '.join(PRESETS)}")
    return dict(PRESETS[name])
