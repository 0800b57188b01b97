"""The Table 2 score behind paper-best-fit, and the switches it searches."""

from __future__ import annotations

import numpy as np

from quadsim import config
from quadsim.params import PAPER_TABLE2
from quadsim.readings import AMBIGUITIES, score


def _rows(scale_t: float = 1.0, scale_v: float = 1.0, status: str = "captured") -> list[dict]:
    return [{"law": law, "speed_kmh": v, "status": status, "t_final_s": PAPER_TABLE2[(v, law)][0] * scale_t,
             "max_speed_mps": PAPER_TABLE2[(v, law)][1] * scale_v} for v in (10, 20, 30) for law in ("BPG", "LHG")]


def test_score_is_the_mean_relative_error() -> None:
    np.testing.assert_allclose(score(_rows()), 0.0, atol=1e-15)  # the paper against itself
    # 10 % off in t_F and 20 % in speed everywhere: mean of the two relative errors
    np.testing.assert_allclose(score(_rows(1.1, 0.8)), 0.15, rtol=1e-12)
    assert score(_rows(status="timeout")) == 1.0  # nothing captured


def test_every_reading_is_a_valid_config_value() -> None:
    for a in AMBIGUITIES:
        assert a.key in config.KEYS
        for r in a.readings:
            config.build({a.key: list(r) if isinstance(r, tuple) else r})
