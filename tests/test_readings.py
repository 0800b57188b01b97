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


def test_seed_score_is_the_mean_over_seeds_with_a_bootstrap_interval() -> None:
    from quadsim.readings import bootstrap_mean_ci, seed_score

    s = seed_score([_rows(), _rows(status="timeout"), _rows(1.1, 0.8)])
    np.testing.assert_allclose(s["seed_scores"], [0.0, 1.0, 0.15], atol=1e-12)
    np.testing.assert_allclose(s["score"], 1.15 / 3, rtol=1e-12)
    lo, hi = s["score_ci"]
    assert 0.0 <= lo < s["score"] < hi <= 1.0
    np.testing.assert_allclose(bootstrap_mean_ci([0.3] * 10), (0.3,) * 3, rtol=1e-15)  # no spread, no interval
    # 0..99: the bootstrap interval of the mean is close to the normal one, 1.96 s / sqrt(n) = 5.66;
    # 2000 resamples give its half-width to a few percent, hence the 10 % tolerance
    m, lo, hi = bootstrap_mean_ci(np.arange(100.0))
    assert m == 49.5
    np.testing.assert_allclose((hi - lo) / 2, 1.96 * np.arange(100.0).std(ddof=1) / 10, rtol=0.1)
    assert bootstrap_mean_ci(np.arange(100.0)) == (m, lo, hi)  # seeded: the same interval every call


class _FakeEvaluator:
    """A score landscape by hand: flat at 1 unless two switches move together (a pair is needed)."""

    def __init__(self) -> None:
        self.calls = []

    def __call__(self, cands, seeds=None):
        self.calls.append(seeds)
        out = []
        for o in cands:
            pair = o.get("control.thrust") == "projection" and o.get("control.feedforward") == "velocity"
            out.append({"overrides": dict(o), "score": 0.4 if pair else 1.0, "seeds": seeds})
        return out


def test_search_takes_a_pair_where_single_moves_are_flat() -> None:
    from quadsim.readings import SCREEN_SEEDS, coordinate_search

    start = {"control.thrust": "norm", "control.feedforward": "difference"}
    ev = _FakeEvaluator()
    best, hist = coordinate_search(start, ev, passes=3)
    assert best["control.thrust"] == "projection" and best["control.feedforward"] == "velocity"
    assert min(e["score"] for e in hist) == 0.4
    assert SCREEN_SEEDS in ev.calls  # the pairs were screened on the short seed list first


def test_lhg_against_bpg_is_paired_by_seed() -> None:
    from quadsim.readings import paired_lhg_vs_bpg
    from quadsim.table2 import wilson_interval

    # speed 10: LHG faster on seeds 0, 1, BPG on 2, LHG alone captured on 3; the others: LHG never captured
    t = [[9.0, 8.0, 5.0, None], [6.0, 7.0, 6.0, 5.0]] + [[5.0] * 4, [None] * 4] * 2
    p = paired_lhg_vs_bpg({"t_final_s": t})
    assert p[0]["lhg_wins"] == 3 and p[0]["both_captured"] == 3
    np.testing.assert_allclose(p[0]["dt_bpg_minus_lhg_mean"], (3.0 + 1.0 - 1.0) / 3, rtol=1e-12)
    assert p[0]["lhg_win_ci"] == list(wilson_interval(3, 4))
    assert p[1]["lhg_wins"] == 0 and p[1]["dt_bpg_minus_lhg_mean"] is None
