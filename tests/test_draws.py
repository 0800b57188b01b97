"""The Sec. 8 disturbance from the counter-based generator (quadsim.draws)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadsim import draws, rng
from quadsim.params import DisturbanceParams

N = 200_000  # samples for the moment checks; the bands below are 5 sigma at this n


def test_layout_is_the_documented_blocks() -> None:
    dp = DisturbanceParams(distribution="uniform", force_max_n=100.0, torque_max_nm=50.0)
    x = draws.draw(7, dp, 5, first=40)
    for i in range(5):
        fu = rng.uniform4_s(7, rng.STREAM_FORCE, 40 + i)
        tu = rng.uniform4_s(7, rng.STREAM_TORQUE, 40 + i)
        np.testing.assert_array_equal(x[i, :3], (2.0 * np.array(fu[:3]) - 1.0) * 100.0)
        np.testing.assert_array_equal(x[i, 3:], (2.0 * np.array(tu[:3]) - 1.0) * 50.0)


def test_chunks_equal_one_draw() -> None:
    dp = DisturbanceParams(distribution="normal")
    whole = draws.draw(3, dp, 1000)
    parts = np.vstack([draws.draw(3, dp, 250, first=f) for f in (0, 250, 500, 750)])
    np.testing.assert_array_equal(whole, parts)
    assert not np.array_equal(whole, draws.draw(4, dp, 1000))


def test_uniform_moments() -> None:
    x = draws.draw(11, DisturbanceParams(distribution="uniform"), N) / np.array([100.0] * 3 + [50.0] * 3)
    assert x.min() >= -1.0 and x.max() < 1.0
    # U(-1, 1): mean 0 (sd sqrt(1/3 / n)), variance 1/3 (sd sqrt((1/5 - 1/9) / n)).
    assert np.all(np.abs(x.mean(axis=0)) < 5 * math.sqrt(1 / 3 / N))
    assert np.all(np.abs(x.var(axis=0) - 1 / 3) < 5 * math.sqrt((1 / 5 - 1 / 9) / N))
    # The six channels are independent: |corr| < 5 / sqrt(n).
    c = np.corrcoef(x.T) - np.eye(6)
    assert np.abs(c).max() < 5 / math.sqrt(N)


def test_normal_is_clipped_at_three_sigma() -> None:
    x = draws.draw(12, DisturbanceParams(distribution="normal"), N)[:, :3] / 100.0
    assert x.min() >= -1.0 and x.max() <= 1.0
    # sigma = max / 3; P(|z| > 3) = 0.0027, so the share at the clip is 0.0027 (binomial 5 sigma band).
    p = math.erfc(3 / math.sqrt(2))
    share = np.mean(np.abs(x) == 1.0)
    assert abs(share - p) < 5 * math.sqrt(p * (1 - p) / (3 * N))
    # Variance of clip(z, -3, 3) / 3: (1 - p - (6/sqrt(2 pi)) e^{-4.5} + 9 p) / 9, sd of it <= sqrt(2 / n) / 9.
    v = (1 - p - 6 / math.sqrt(2 * math.pi) * math.exp(-4.5) + 9 * p) / 9
    assert abs(x.var() - v) < 5 * math.sqrt(2 / (3 * N)) / 9


def test_bang_is_plus_minus_max() -> None:
    x = draws.draw(13, DisturbanceParams(distribution="bang", force_max_n=7.0, torque_max_nm=2.0), N)
    assert set(np.unique(x[:, :3])) == {-7.0, 7.0} and set(np.unique(x[:, 3:])) == {-2.0, 2.0}
    assert np.all(np.abs(np.mean(x[:, :3] > 0, axis=0) - 0.5) < 5 * math.sqrt(0.25 / N))


def test_disabled_gives_zeros() -> None:
    assert np.all(draws.draw(1, DisturbanceParams(enabled=False), 10) == 0.0)
    assert draws.draw(1, DisturbanceParams(), 0).shape == (0, 6)
    with pytest.raises(ValueError, match=r"sim\.seed = -1"):
        draws.draw(-1, DisturbanceParams(), 3)
