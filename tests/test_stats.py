"""Intervals and p-values against hand formulas and direct scipy calls."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from rider_bench.stats import bootstrap_mean_interval, fisher_failures_p, wilson_interval


def _wilson_by_hand(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


@pytest.mark.parametrize(("k", "n"), [(3, 10), (0, 12), (12, 12), (7, 20)])
def test_wilson_matches_the_formula(k, n):
    low, high = wilson_interval(k, n)
    want = _wilson_by_hand(k, n)
    assert low == pytest.approx(max(want[0], 0.0), abs=1e-12)
    assert high == pytest.approx(min(want[1], 1.0), abs=1e-12)
    assert 0.0 <= low <= k / n <= high <= 1.0


def test_wilson_without_trials_is_undefined():
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_is_seeded_and_matches_scipy():
    values = np.array([560.0, 570.0, 580.0, 566.0, 575.0, 559.0, 590.0])
    ours = bootstrap_mean_interval(values, np.random.default_rng(7), n_resamples=2000)
    again = bootstrap_mean_interval(values, np.random.default_rng(7), n_resamples=2000)
    direct = sps.bootstrap((values,), np.mean, n_resamples=2000, method="BCa", rng=np.random.default_rng(7))
    assert ours == again
    assert ours == pytest.approx(tuple(direct.confidence_interval))
    assert ours[0] < values.mean() < ours[1]
    assert values.min() <= ours[0] and ours[1] <= values.max()


def test_bootstrap_edge_cases():
    rng = np.random.default_rng(0)
    assert all(math.isnan(v) for v in bootstrap_mean_interval([5.0], rng))
    assert all(math.isnan(v) for v in bootstrap_mean_interval([], rng))
    assert bootstrap_mean_interval([3.0, 3.0, 3.0], rng) == (3.0, 3.0)


def test_fisher_against_the_hypergeometric_by_hand():
    # 5/5 failures vs 1/5: the tables as extreme as observed are X=5 and X=1 of
    # Hypergeom(10, 6, 5), each C(6,5)C(4,0)/C(10,5) = 6/252.
    assert fisher_failures_p(5, 5, 1, 5) == pytest.approx(12 / 252)
    assert fisher_failures_p(2, 5, 2, 5) == pytest.approx(1.0)
    assert fisher_failures_p(3, 10, 8, 12) == pytest.approx(sps.fisher_exact([[3, 7], [8, 4]]).pvalue)
