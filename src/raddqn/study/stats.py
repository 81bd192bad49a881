"""Statistics over seeds: confidence intervals of means and of combinations of means, the
interquartile mean, Kendall's tau.

Five seeds per cell is a small sample. Every interval of the study (Table II's cells, the paper
comparison's effects, the figures' bands) comes from :func:`combination_intervals` at
:data:`raddqn.study.defaults.CONFIDENCE`, by the method :mod:`raddqn.study.defaults` sets for its statistic
(``INTERVAL_METHOD``, ``GREEDY_METHOD``, ``EFFECT_METHOD``), each chosen by
measured coverage (:mod:`raddqn.study.coverage`, ``raddqn coverage``; the numbers are in
``docs/results.md``) among :data:`raddqn.study.defaults.INTERVAL_METHODS`:

- ``t``: Student's t interval of a mean, and for a weighted sum of the means of several samples
  the Welch-Satterthwaite t interval (the quantile from ``scipy.stats.t``; scipy has no
  k-sample linear-combination interval, so the standard error and degrees of freedom are
  written out here);
- ``percentile`` and ``bca``: ``scipy.stats.bootstrap`` (each sample resampled on its own);
- ``bootstrap-t``: the studentized bootstrap, written out here (scipy has none): the t
  quantiles are those of the resampled (estimate - estimate*) / se*. A resample of n values
  repeats one value (no spread: t* infinite) with probability n^(1 - n): 11 % for 3 values,
  above a 95 % interval's 2.5 % tail, so that interval would always be infinite; with fewer
  than :data:`BOOTSTRAP_T_MIN` values in a sample it falls back to ``t``.

Cells whose values are all equal get the zero-width interval (v, v) by every method; one value
gives (v, v), none (nan, nan). Each cell also reports the interquartile mean (IQM, rliable's),
which is robust to one diverging seed. Everything is deterministic given its ``seed``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats as _st

from .defaults import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    INTERVAL_METHOD,
    INTERVAL_METHODS,
)

__all__ = ["iqm", "mean_interval", "combination_interval",
           "combination_intervals", "kendall_tau", "moving_average", "convergence_episode"]

_SCIPY = {"percentile": "percentile", "bca": "BCa"}
_BATCH = 1000  #: bootstrap resamples evaluated at once (memory: rows x batch floats a sample)
_HUGE = np.finfo(float).max / 4
BOOTSTRAP_T_MIN = 4  #: values a sample needs for the bootstrap-t (fewer: Student t)


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the mean of the values left after cutting floor(n / 4) of the lowest
    and of the highest, as ``scipy.stats.trim_mean(x, 0.25)`` (rliable's IQM) does. NaN for
    no values."""
    x = np.sort(np.asarray(values, dtype=float))
    if len(x) == 0:
        return math.nan
    k = len(x) // 4
    return float(x[k:len(x) - k].mean())


def combination_intervals(samples, weights, confidence: float = CONFIDENCE,
                          method: str = INTERVAL_METHOD, resamples: int = BOOTSTRAP_RESAMPLES,
                          seed: int = BOOTSTRAP_SEED):
    """The estimate ``sum_k weights[k] * mean(samples[k])`` and its ``confidence`` interval by
    ``method`` (one of :data:`~raddqn.study.defaults.INTERVAL_METHODS`), for many data sets at once.

    ``samples``: k arrays of shape (rows, n_k), row r of each holding the n_k values of data set
    r (a Table II cell: k = 1, weight 1, n = its seeds; the early-rise effect: k = 6 cells,
    weights +-1/3); each sample is resampled on its own by the bootstrap methods. Returns
    (estimate, low, high), arrays of shape (rows,). A row whose samples have no spread (every
    sample's values equal, or one value each) gets (estimate, estimate)."""
    if method not in INTERVAL_METHODS:
        raise ValueError(f"unknown interval method {method!r} (one of "
                         f"{', '.join(INTERVAL_METHODS)})")
    xs = [np.asarray(x, dtype=float) for x in samples]
    xs = [x.reshape(1, -1) if x.ndim == 1 else x for x in xs]
    w = np.asarray(weights, dtype=float)
    if len(xs) != len(w) or len({x.shape[0] for x in xs}) != 1:
        raise ValueError("combination_intervals needs one weight per sample and the same rows "
                         "in every sample")
    if any(x.shape[1] == 0 for x in xs):
        nan = np.full(xs[0].shape[0], math.nan)
        return nan, nan.copy(), nan.copy()
    est = sum(wk * x.mean(1) for wk, x in zip(w, xs, strict=True))
    # each sample's share of the estimate's variance, w^2 s^2 / n (no spread: 0)
    v = np.stack([wk ** 2 * (x.var(1, ddof=1) if x.shape[1] > 1 else 0.0 * x[:, 0])
                  / x.shape[1] for wk, x in zip(w, xs, strict=True)])
    se = np.sqrt(v.sum(0))
    lo, hi = est.copy(), est.copy()
    ok = se > 0
    if not ok.any():
        return est, lo, hi
    a = (1 - confidence) / 2
    if method == "bootstrap-t" and min(x.shape[1] for x in xs) < BOOTSTRAP_T_MIN:
        method = "t"
    if method == "t":
        # Welch-Satterthwaite: df = (sum v)^2 / sum v^2 / (n - 1), n - 1 for one sample
        dof = np.stack([vk ** 2 / max(x.shape[1] - 1, 1) for vk, x in zip(v, xs, strict=True)])
        df = se[ok] ** 4 / dof[:, ok].sum(0)
        q = _st.t.ppf(1 - a, df)
        lo[ok], hi[ok] = est[ok] - q * se[ok], est[ok] + q * se[ok]
        return est, lo, hi
    rng = np.random.default_rng(seed)
    data = [x[ok] for x in xs]
    if method == "bootstrap-t":
        tq = _bootstrap_t_quantiles(data, w, est[ok], se[ok], a, resamples, rng)
        lo[ok], hi[ok] = est[ok] - tq[1] * se[ok], est[ok] - tq[0] * se[ok]
        return est, lo, hi

    def statistic(*d, axis=-1):
        return sum(wk * dk.mean(axis) for wk, dk in zip(w, d, strict=True))

    r = _st.bootstrap(data, statistic, n_resamples=resamples, batch=_BATCH, vectorized=True,
                      axis=-1, confidence_level=confidence, method=_SCIPY[method], rng=rng)
    lo[ok], hi[ok] = r.confidence_interval.low, r.confidence_interval.high
    return est, lo, hi


def _bootstrap_t_quantiles(data, w, est, se, a, resamples, rng):
    """The a and 1 - a quantiles over resamples of (estimate* - estimate) / se*, per row. The
    resamples' seed choices are shared by the rows (each row's own bootstrap is still valid)
    and enter as counts, so a resample's means and variances are matrix products of the
    centred values. A resample without spread has t* = 0 when it hits the estimate, else -inf
    or +inf (a variance below 1e-12 of the data's counts as none: rounding)."""
    xcs = [x - x.mean(1, keepdims=True) for x in data]
    tiny = 1e-300 + 1e-12 * sum(wk ** 2 * (xc ** 2).sum(1) / xc.shape[1] ** 2
                                for wk, xc in zip(w, xcs, strict=True))[:, None]
    t = np.empty((len(est), resamples))
    for b0 in range(0, resamples, _BATCH):
        b = min(_BATCH, resamples - b0)
        d = np.zeros((len(est), b))
        v = np.zeros((len(est), b))
        for wk, xc in zip(w, xcs, strict=True):
            n = xc.shape[1]
            pick = rng.integers(0, n, size=(b, n)) + n * np.arange(b)[:, None]
            counts = np.ascontiguousarray(
                np.bincount(pick.ravel(), minlength=b * n).reshape(b, n).T / n)
            m = xc @ counts  # the resample's mean, centred
            d += wk * m
            if n > 1:  # w^2 s*^2 / n, s*^2 = (mean of squares - square of mean) n / (n - 1)
                q = (xc ** 2) @ counts
                m *= m
                q -= m
                v += (wk ** 2 / (n - 1)) * q
        v[v <= tiny] = 0.0
        np.sqrt(v, out=v)
        with np.errstate(divide="ignore", invalid="ignore"):
            t[:, b0:b0 + b] = np.where(v > 0, d / v, np.sign(d) * np.inf)
    t[np.isnan(t)] = 0.0  # no spread and on the estimate (sign 0 * inf)
    # infinities as the largest floats, so that the quantiles' interpolation stays defined
    q = np.quantile(np.clip(t, -_HUGE, _HUGE), [a, 1 - a], axis=1)
    return np.where(np.abs(q) >= _HUGE / 2, np.sign(q) * np.inf, q)


def combination_interval(samples, weights, confidence: float = CONFIDENCE,
                         method: str = INTERVAL_METHOD, resamples: int = BOOTSTRAP_RESAMPLES,
                         seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """(estimate, low, high) of ``sum_k weights[k] * mean(samples[k])`` for one data set (each
    sample a sequence of values): :func:`combination_intervals` with one row. NaN for an empty
    sample."""
    e, lo, hi = combination_intervals([np.asarray(s, dtype=float).reshape(1, -1)
                                       for s in samples], weights, confidence, method,
                                      resamples, seed)
    return float(e[0]), float(lo[0]), float(hi[0])


def mean_interval(values: Sequence[float], confidence: float = CONFIDENCE,
                  method: str = INTERVAL_METHOD, resamples: int = BOOTSTRAP_RESAMPLES,
                  seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """The ``confidence`` interval of the mean of ``values`` by ``method`` (Table II's cells).
    One value, or values that are all equal, give (v, v); no values give (nan, nan)."""
    _, lo, hi = combination_interval([values], [1.0], confidence, method, resamples, seed)
    return lo, hi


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
