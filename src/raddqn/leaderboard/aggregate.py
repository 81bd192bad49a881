"""The leaderboard's statistics over seeds and floors: rliable's aggregates with stratified
bootstrap intervals, performance profiles and the probability of improvement.

A cell is one agent on one protocol and split (:data:`CELL`). Its scores form rliable's score
matrix: one column per floor (rliable's tasks), one row per seed (its runs). Every interval is
rliable's stratified bootstrap (``rliable.library.StratifiedBootstrap``, ``task_bootstrap``
off): each resample draws, floor by floor, as many runs as the floor has from that floor's runs
with replacement, and the interval is the percentile one at ``confidence``. The statistics are
rliable's (``rliable.metrics``): the interquartile mean (IQM) of all runs, the optimality gap
(threshold 1: the certified optimum), the median and the mean over floors of each floor's mean,
and the success rate as the mean over floors of each floor's share of runs that reach E.

Why not ``rliable.library.get_interval_estimates`` itself: rliable 1.2.0's library imports
``arch``, and no release of arch works with it beside pandas 3 (arch 7.2 fails to import under
pandas 3; arch 8 no longer takes the ``random_state`` that rliable's bootstrap passes), and
calling it once per resample is too slow for the verdicts' stability (thousands of intervals).
So the bootstrap is written out here, vectorised, drawing exactly what rliable's draws:
for a cell whose floors all have N runs, the indices of resample r are
``RandomState(s).choice(N, (N, floors))``'s r-th draw, as rliable draws them from numpy's
global generator after ``np.random.seed(s)``, and the interval is numpy's percentile of the
resampled statistic as arch takes it. ``tests/test_leaderboard_stats.py`` checks that the
intervals equal rliable's own (where rliable.library imports) and that every resampled value
equals rliable.metrics' function applied to that resample. The point estimates are
rliable.metrics' functions on the cell's scores.

Seeding: the generator is a ``numpy.random.RandomState`` of the function's own, seeded by
``seed`` and the cell's name (:func:`cell_seed`), so the numbers are the same on every call
with the same ``seed``, a cell's interval does not change when other agents are added, and
numpy's global generator (which rliable's library would draw from) is left as it was.

Missing scores: a run whose ``normalised_return`` is NaN has no score; it is left out of every
statistic (with its success) and counted in ``n_missing``. A floor keeps the runs it has, so
floors with fewer seeds than others are stratified on their own runs (the IQM and the optimality
gap then weigh runs, the median, mean and success rate floors). A cell whose every floor has a
single run (one seed) has no interval: the bootstrap over one run always returns it, a
zero-width interval that would claim certainty, so its ``_lo`` and ``_hi`` are NaN (and
:mod:`raddqn.leaderboard.verdicts` counts a missing interval as overlapping every other).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import pandas as pd
from rliable import metrics

from ..study.defaults import CONFIDENCE

__all__ = ["CELL", "RUN", "STATISTICS", "GAMMA", "Cell", "cells", "cell_seed", "bootstrap",
           "cell_row", "aggregate", "performance_profiles", "probability_of_improvement",
           "floor_means"]

CELL = ["agent", "protocol", "split"]  #: the columns that name a cell
RUN = [*CELL, "floor", "seed"]  #: the columns that name a run
#: the statistics of :func:`aggregate`, each with ``_lo`` and ``_hi``
STATISTICS = ("iqm", "optimality_gap", "median", "mean", "success_rate")
GAMMA = 1.0  #: the optimality gap's threshold: the certified optimum's normalised return


@dataclass(frozen=True)
class Cell:
    """One cell's scores, floor by floor (floors sorted, each floor's runs by seed)."""

    key: tuple[str, str, str]
    floors: tuple[str, ...]
    seeds: tuple[np.ndarray, ...]  #: per floor, its runs' seeds
    values: tuple[np.ndarray, ...]  #: per floor, its runs' normalised returns
    success: tuple[np.ndarray, ...]  #: per floor, whether each run reached E (0 or 1)
    n_missing: int = 0  #: runs left out for a NaN normalised return
    env_steps: float = float("nan")  #: the median env_steps of the cell's runs

    @property
    def counts(self) -> list[int]:
        return [len(v) for v in self.values]

    @property
    def n_runs(self) -> int:
        return int(sum(self.counts))

    @property
    def distinct_seeds(self) -> list[int]:
        return sorted({int(s) for f in self.seeds for s in f})

    @property
    def rectangular(self) -> bool:
        """Whether every floor has the same number of runs (rliable's score matrix)."""
        return len(set(self.counts)) == 1

    @property
    def has_interval(self) -> bool:
        """Whether a floor has two runs or more (else the bootstrap interval is degenerate)."""
        return self.n_runs > 0 and max(self.counts) >= 2

    def matrix(self, which: str = "values") -> np.ndarray:
        """rliable's (runs, floors) score matrix; only for a rectangular cell."""
        return np.stack(getattr(self, which), axis=1)

    def restricted(self, floors) -> Cell:
        """The cell on ``floors`` only (those it has)."""
        keep = [i for i, f in enumerate(self.floors) if f in set(floors)]
        return Cell(self.key, tuple(self.floors[i] for i in keep),
                    tuple(self.seeds[i] for i in keep), tuple(self.values[i] for i in keep),
                    tuple(self.success[i] for i in keep), self.n_missing, self.env_steps)

    def with_seeds(self, drawn) -> Cell:
        """The cell with its seeds drawn again: each floor's runs of the seeds in ``drawn``, a
        seed drawn twice being two runs (a floor with none of them left out)."""
        floors, seeds, values, success = [], [], [], []
        for f, s, v, w in zip(self.floors, self.seeds, self.values, self.success, strict=True):
            pos = {int(x): i for i, x in enumerate(s)}
            take = [pos[int(d)] for d in drawn if int(d) in pos]
            if take:
                floors.append(f)
                seeds.append(s[take])
                values.append(v[take])
                success.append(w[take])
        return Cell(self.key, tuple(floors), tuple(seeds), tuple(values), tuple(success),
                    self.n_missing, self.env_steps)


def cells(scores: pd.DataFrame) -> dict[tuple[str, str, str], Cell]:
    """Every cell of a scores table: (agent, protocol, split) -> :class:`Cell`. A cell whose
    runs all lack a score is kept with no floors (n_runs 0)."""
    out = {}
    for key, g in scores.groupby(CELL, sort=True):
        ok = g[np.isfinite(g["normalised_return"].astype(float))]
        floors, seeds, values, success = [], [], [], []
        for f, h in ok.groupby(ok["floor"].astype(str), sort=True):
            h = h.sort_values("seed")
            floors.append(f)
            seeds.append(h["seed"].to_numpy(int))
            values.append(h["normalised_return"].to_numpy(float))
            success.append(h["success"].astype(bool).to_numpy(float))
        steps = (float(g["env_steps"].median()) if "env_steps" in g and len(g)
                 else float("nan"))
        out[tuple(str(k) for k in key)] = Cell(tuple(str(k) for k in key), tuple(floors),
                                               tuple(seeds), tuple(values), tuple(success),
                                               len(g) - len(ok), steps)
    return out


def cell_seed(seed: int, key, *more: int) -> list[int]:
    """The seed of a cell's generator: ``seed``, the CRC-32 of its name, then ``more``."""
    return [int(seed) % 2**32, zlib.crc32("|".join(map(str, key)).encode()), *map(int, more)]


def _indices(rs: np.random.RandomState, counts: list[int], reps: int) -> list[np.ndarray]:
    """Per floor, (reps, n) run indices of rliable's stratified bootstrap: for a rectangular
    cell the very draws of rliable's ``StratifiedBootstrap.update_indices``, reps in a row."""
    if len(set(counts)) == 1:
        n = counts[0]
        idx = rs.choice(n, (reps, n, len(counts)), replace=True)
        return [idx[:, :, t] for t in range(len(counts))]
    return [rs.choice(n, (reps, n), replace=True) for n in counts]


def _trim_mean_rows(a: np.ndarray, cut: float) -> np.ndarray:
    """``scipy.stats.trim_mean(a, cut, axis=1)`` (rliable's IQM at 0.25), its very operations
    (the same partition and mean, so the same bits) without scipy's per-call argument
    handling, which costs more than the sum itself on a resample of a few dozen runs."""
    n = a.shape[1]
    lo = int(cut * n)
    hi = n - lo
    return np.mean(np.partition(a, (lo, hi - 1), 1)[:, lo:hi], axis=1)


def _statistics(values: list[np.ndarray], success: list[np.ndarray],
                stats=None) -> dict[str, np.ndarray]:
    """Each statistic of :data:`STATISTICS` (or only ``stats``) for every resample:
    ``values[t]`` and ``success[t]`` are floor t's (reps, n) resampled runs. Vectorised forms
    of rliable.metrics' aggregate_iqm, aggregate_optimality_gap (over all runs),
    aggregate_median and aggregate_mean (over floors of the floors' means)."""
    want = set(STATISTICS if stats is None else stats)
    out: dict[str, np.ndarray] = {}
    if want & {"iqm", "optimality_gap"}:
        runs = np.concatenate(values, axis=1)
        if "iqm" in want:
            out["iqm"] = _trim_mean_rows(runs, 0.25)
        if "optimality_gap" in want:
            out["optimality_gap"] = GAMMA - np.mean(np.minimum(runs, GAMMA), axis=1)
    if want & {"median", "mean"}:
        means = np.stack([v.mean(axis=1) for v in values], axis=1)
        if "median" in want:
            out["median"] = np.median(means, axis=1)
        if "mean" in want:
            out["mean"] = means.mean(axis=1)
    if "success_rate" in want:
        out["success_rate"] = np.stack([w.mean(axis=1) for w in success], axis=1).mean(axis=1)
    return out


def bootstrap(cell: Cell, reps: int, rs: np.random.RandomState,
              stats=None) -> dict[str, np.ndarray]:
    """The (reps,) resampled values of each statistic of a cell (or only ``stats``; rliable's
    stratified bootstrap over its runs, floor by floor), drawn from ``rs``."""
    idx = _indices(rs, cell.counts, reps)
    return _statistics([v[i] for v, i in zip(cell.values, idx, strict=True)],
                       [w[i] for w, i in zip(cell.success, idx, strict=True)], stats)


def _point(cell: Cell) -> dict[str, float]:
    """The statistics on the cell's own scores, by rliable.metrics' functions."""
    runs = np.concatenate(cell.values)
    means = np.array([[v.mean() for v in cell.values]])
    wins = np.array([[w.mean() for w in cell.success]])
    if cell.rectangular:  # rliable's score matrix, as rliable takes it
        m = cell.matrix()
        return {"iqm": float(metrics.aggregate_iqm(m)),
                "optimality_gap": float(metrics.aggregate_optimality_gap(m, GAMMA)),
                "median": float(metrics.aggregate_median(m)),
                "mean": float(metrics.aggregate_mean(m)),
                "success_rate": float(metrics.aggregate_mean(cell.matrix("success")))}
    return {"iqm": float(metrics.aggregate_iqm(runs)),
            "optimality_gap": float(metrics.aggregate_optimality_gap(runs, GAMMA)),
            "median": float(metrics.aggregate_median(means)),
            "mean": float(metrics.aggregate_mean(means)),
            "success_rate": float(metrics.aggregate_mean(wins))}


def _interval(values: np.ndarray, confidence: float) -> tuple[float, float]:
    """The percentile interval of resampled values, as arch's ``conf_int`` takes it."""
    tail = 100 * (1 - confidence) / 2
    lo, hi = np.percentile(values, [tail, 100 - tail])
    return float(lo), float(hi)


def cell_row(cell: Cell, *, seed: int, reps: int = 2000, confidence: float = CONFIDENCE,
             stats=STATISTICS, extra: tuple[int, ...] = (), point: bool = True) -> dict:
    """A cell's row of :func:`aggregate`: counts, and for each of ``stats`` its point
    estimate with ``_lo`` and ``_hi`` (NaN without an interval: one run per floor, or none);
    ``point`` False: the intervals only (the point estimates NaN; a verdict's seed resamples
    read nothing else)."""
    row = dict(zip(CELL, cell.key, strict=True))
    row.update(n_floors=len(cell.floors), n_seeds=len(cell.distinct_seeds),
               n_runs=cell.n_runs, n_missing=cell.n_missing, env_steps=cell.env_steps)
    if cell.n_runs == 0:
        return {**row, **{f"{s}{e}": np.nan for s in stats for e in ("", "_lo", "_hi")}}
    est = _point(cell) if point else dict.fromkeys(stats, np.nan)
    boot = (bootstrap(cell, reps, np.random.RandomState(cell_seed(seed, cell.key, *extra)),
                      stats) if cell.has_interval else None)
    for s in stats:
        lo, hi = _interval(boot[s], confidence) if boot is not None else (np.nan, np.nan)
        row.update({s: est[s], f"{s}_lo": lo, f"{s}_hi": hi})
    return row


def aggregate(scores: pd.DataFrame, *, seed: int, reps: int = 2000,
              confidence: float = CONFIDENCE) -> pd.DataFrame:
    """One row per agent, protocol and split: n_floors, n_seeds (distinct seeds), n_runs,
    n_missing (runs without a score, left out), env_steps (median), and iqm, optimality_gap,
    median, mean, success_rate, each with its stratified bootstrap interval (``_lo``,
    ``_hi``) at ``confidence`` from ``reps`` resamples seeded by ``seed``."""
    rows = [cell_row(c, seed=seed, reps=reps, confidence=confidence)
            for c in cells(scores).values()]
    cols = [*CELL, "n_floors", "n_seeds", "n_runs", "n_missing", "env_steps",
            *[f"{s}{e}" for s in STATISTICS for e in ("", "_lo", "_hi")]]
    return pd.DataFrame(rows, columns=cols)


def performance_profiles(scores: pd.DataFrame, taus, *, seed: int, reps: int = 2000,
                         confidence: float = CONFIDENCE) -> pd.DataFrame:
    """rliable's performance profile (score distribution) of each cell: at each ``tau`` the
    fraction of runs whose normalised return exceeds tau (rliable's
    ``library.run_score_distribution``: over all runs of all floors), with its stratified
    bootstrap interval. Columns agent, protocol, split, tau, fraction, lo, hi; a cell with one
    run per floor has NaN lo and hi."""
    taus = np.asarray(taus, float)
    rows = []
    for c in cells(scores).values():
        if c.n_runs == 0:
            continue
        runs = np.concatenate(c.values)
        point = (runs[:, None] > taus[None, :]).mean(axis=0)
        if c.has_interval:
            rs = np.random.RandomState(cell_seed(seed, c.key))
            idx = _indices(rs, c.counts, reps)
            res = np.concatenate([v[i] for v, i in zip(c.values, idx, strict=True)], axis=1)
            dist = (res[:, :, None] > taus[None, None, :]).mean(axis=1)  # (reps, taus)
            tail = 100 * (1 - confidence) / 2
            lo, hi = np.percentile(dist, [tail, 100 - tail], axis=0)
        else:
            lo = hi = np.full(len(taus), np.nan)
        rows += [dict(zip(CELL, c.key, strict=True), tau=t, fraction=p, lo=a, hi=b)
                 for t, p, a, b in zip(taus, point, lo, hi, strict=True)]
    return pd.DataFrame(rows, columns=[*CELL, "tau", "fraction", "lo", "hi"])


def _improvement(xs: list[np.ndarray], ys: list[np.ndarray]) -> np.ndarray:
    """rliable.metrics.probability_of_improvement for every resample: per floor the
    Mann-Whitney U of x over y divided by n_x n_y (P(X > Y) + P(X = Y) / 2), averaged over
    floors; ``xs[t]``, ``ys[t]``: floor t's (reps, n) runs."""
    per = [((x[:, :, None] > y[:, None, :]) + 0.5 * (x[:, :, None] == y[:, None, :]))
           .mean(axis=(1, 2)) for x, y in zip(xs, ys, strict=True)]
    return np.mean(per, axis=0)


def probability_of_improvement(scores: pd.DataFrame, *, seed: int, reps: int = 2000,
                               confidence: float = CONFIDENCE) -> pd.DataFrame:
    """rliable's probability of improvement P(X > Y) of agent_x over agent_y, for each ordered
    pair of agents on the same protocol and split, on the floors both have: the mean over those
    floors of P(a run of x scores above a run of y), ties counting half. Its interval is
    rliable's ``StratifiedIndependentBootstrap``: x's and y's runs resampled independently,
    each floor by floor. Columns agent_x, agent_y, protocol, split, n_floors, p, p_lo, p_hi
    (NaN lo and hi when both have one run per floor; no row when they share no floor)."""
    cs = cells(scores)
    rows = []
    groups: dict[tuple[str, str], list[Cell]] = {}
    for c in cs.values():
        if c.n_runs:
            groups.setdefault(c.key[1:], []).append(c)
    for (protocol, split), group in sorted(groups.items()):
        for cx in group:
            for cy in group:
                if cx.key == cy.key:
                    continue
                common = sorted(set(cx.floors) & set(cy.floors))
                if not common:
                    continue
                x, y = cx.restricted(common), cy.restricted(common)
                if x.rectangular and y.rectangular:
                    p = float(metrics.probability_of_improvement(x.matrix(), y.matrix()))
                else:
                    p = float(_improvement([v[None] for v in x.values],
                                           [v[None] for v in y.values])[0])
                lo = hi = np.nan
                if x.has_interval or y.has_interval:
                    rs = np.random.RandomState(cell_seed(seed, (*cx.key, *cy.key)))
                    ix, iy = _indices(rs, x.counts, reps), _indices(rs, y.counts, reps)
                    boot = _improvement([v[i] for v, i in zip(x.values, ix, strict=True)],
                                        [v[i] for v, i in zip(y.values, iy, strict=True)])
                    lo, hi = _interval(boot, confidence)
                rows.append({"agent_x": cx.key[0], "agent_y": cy.key[0], "protocol": protocol,
                             "split": split, "n_floors": len(common), "p": p,
                             "p_lo": lo, "p_hi": hi})
    return pd.DataFrame(rows, columns=["agent_x", "agent_y", "protocol", "split", "n_floors",
                                       "p", "p_lo", "p_hi"])


def floor_means(scores: pd.DataFrame) -> pd.DataFrame:
    """Each agent's mean normalised return on each floor over its seeds (a run without a score
    left out): agent, protocol, split, floor, mean, n_seeds, success_rate."""
    ok = scores[np.isfinite(scores["normalised_return"].astype(float))].copy()
    ok["floor"] = ok["floor"].astype(str)
    ok["success"] = ok["success"].astype(bool).astype(float)
    g = ok.groupby([*CELL, "floor"], sort=True)
    return g.agg(mean=("normalised_return", "mean"), n_seeds=("seed", "nunique"),
                 success_rate=("success", "mean")).reset_index()
