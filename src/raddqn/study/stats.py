"""Statistics over seeds: bootstrap confidence intervals, interquartile mean, Kendall's tau.

Five seeds per cell is a small sample; following rliable's practice (Agarwal et al., 2021) every
Table II cell reports the mean with a percentile-bootstrap confidence interval and the
interquartile mean (IQM, the mean of the middle 50 % of the values), which is robust to one
diverging seed. All functions are deterministic given their ``seed``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["iqm", "bootstrap_ci", "kendall_tau", "moving_average", "convergence_episode"]


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the mean of the values left after cutting floor(n / 4) of the lowest
    and of the highest, as ``scipy.stats.trim_mean(x, 0.25)`` (rliable's IQM) does. NaN for
    no values."""
    x = np.sort(np.asarray(values, dtype=float))
    if len(x) == 0:
        return math.nan
    k = len(x) // 4
    return float(x[k:len(x) - k].mean())


def bootstrap_ci(values: Sequence[float], confidence: float = 0.95, resamples: int = 10000,
                 seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of the mean. One value gives (v, v); no values
    give (nan, nan)."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(resamples, len(x)))].mean(1)
    a = (1 - confidence) / 2
    lo, hi = np.quantile(means, [a, 1 - a])
    return float(lo), float(hi)


def kendall_tau(a: Sequence[float], b: Sequence[float]) -> float:
    """Kendall's tau-b between two rankings (ties allowed); NaN when either is constant."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(x) != len(y):
        raise ValueError("kendall_tau needs two sequences of the same length")
    i, j = np.triu_indices(len(x), 1)
    dx, dy = np.sign(x[i] - x[j]), np.sign(y[i] - y[j])
    n0 = len(i)
    tx, ty = n0 - np.count_nonzero(dx), n0 - np.count_nonzero(dy)
    denom = math.sqrt((n0 - tx) * (n0 - ty))
    return float((dx * dy).sum() / denom) if denom else math.nan


def moving_average(x: Sequence[float], window: int) -> np.ndarray:
    """Trailing moving average; the first window - 1 entries average what there is so far."""
    x = np.asarray(x, dtype=float)
    c = np.concatenate([[0.0], np.cumsum(x)])
    n = np.arange(1, len(x) + 1)
    lo = np.maximum(n - window, 0)
    return (c[n] - c[lo]) / (n - lo)


def convergence_episode(x: Sequence[float], window: int, fraction: float = 0.9) -> int:
    """First episode (1-based) from which the moving average of ``x`` stays at or above
    ``fraction`` of the way from its minimum to its final value; the length of ``x`` + 1 when
    it never settles (for example when the curve ends at its minimum)."""
    m = moving_average(x, window)
    if len(m) == 0:
        return 1
    final, low = m[-1], m.min()
    if final <= low:
        return len(m) + 1
    level = low + fraction * (final - low)
    below = np.nonzero(m < level)[0]
    return int(below[-1] + 2) if len(below) else 1
