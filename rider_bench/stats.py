"""Uncertainty on the paper's metrics: Wilson intervals on FR, bootstrap intervals on DT/TT
means, and Fisher's exact test of one planner's failures against another's.

All three come from scipy; this module only fixes the conventions (95 %, two-sided,
seeded resampling) so every table computes them the same way.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import stats as sps

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 9999


def wilson_interval(failures: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval on the failure rate failures / n. (nan, nan) when n is 0."""
    if n <= 0:
        return (float("nan"), float("nan"))
    ci = sps.binomtest(int(failures), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def bootstrap_mean_interval(
    values: np.ndarray | list[float],
    rng: np.random.Generator,
    confidence: float = CONFIDENCE,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
) -> tuple[float, float]:
    """Bootstrap (BCa) interval on the mean of ``values``, resampled with ``rng``.

    Needs two or more values: one value has no spread to resample (nan, nan). Where every
    value is the same the interval is that value. Falls back to the percentile method when
    BCa is degenerate (it needs some spread in the jackknife).
    """
    data = np.asarray(values, dtype=float)
    data = data[np.isfinite(data)]
    if data.size < 2:
        return (float("nan"), float("nan"))
    if np.all(data == data[0]):
        return (float(data[0]), float(data[0]))
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # BCa warns on degenerate samples; we fall back instead
            result = sps.bootstrap(
                (data,), np.mean, n_resamples=n_resamples, confidence_level=confidence,
                method=method, rng=rng,
            )
        low, high = result.confidence_interval
        if np.isfinite(low) and np.isfinite(high):
            return (float(low), float(high))
    return (float("nan"), float("nan"))


def fisher_failures_p(failures_a: int, n_a: int, failures_b: int, n_b: int) -> float:
    """Two-sided Fisher's exact p-value that planners a and b fail at the same rate."""
    table = [[failures_a, n_a - failures_a], [failures_b, n_b - failures_b]]
    return float(sps.fisher_exact(table, alternative="two-sided").pvalue)
