"""How often each interval method covers the truth with the study's five seeds, measured by
simulation from runs we have (``raddqn coverage``).

Each population stands for "the values a cell's seeds could take"; a draw takes the study's
number of seeds from it (with replacement), every method of :data:`raddqn.study.defaults.INTERVAL_METHODS`
builds its interval, and the coverage is the share of draws whose interval holds the
population's mean. The populations, each from the committed bundle unless said otherwise:

- ``pooled``: every cell's values standardised within the cell ((x - mean) / sd, cells with
  spread), all cells pooled (240 values for a metric with spread in every cell). It keeps the
  metrics' skew and the mixtures of seeds that converge and seeds that do not, but five values
  standardised cannot lie beyond 1.79 sd, so its tails are lighter than a real cell's;
- ``cells``: each cell's own seeds are its population (the bootstrap's world), the draws split
  evenly over the cells with spread. A cell where one seed of five diverges stays such a cell:
  all five draws miss that seed in a third of the draws, which no interval built from the draws
  can recover from;
- ``many seeds``: one cell trained with many seeds (``--population``: Case II, partially
  restricted exploration, S_v, the bundle's 5 seeds and 30 more), standardised: the real tails
  of one cell;
- ``normal``: the textbook reference.

The statistics: a Table II cell (the mean over seeds of ``mean_reward_per_step``), a cell of
Table II greedy (``greedy_discounted_return``) and the early-rise effect of
:func:`raddqn.study.compare.improvised_early_effect` (improvised minus vanilla sync, the mean over the
three explorations: six cells, weights +-1/3), for which each population's shape is scaled by
the six cells' own standard deviations in Cases II, III and V in turn (the ``cells``
population: those cells' own seeds), a third of the draws each.

:func:`choose` applies the rule that picked the methods of :mod:`raddqn.study.defaults`
(``INTERVAL_METHOD``, ``GREEDY_METHOD``, ``EFFECT_METHOD``): per statistic, among the methods
whose interval is infinite in at most :data:`raddqn.study.defaults.COVERAGE_MAX_INFINITE` of the draws
of every population (the bootstrap-t is infinite wherever 2.5 % of its resamples repeat one
value: on seeds that share a greedy path, and on resampled seeds), a method's worst coverage
over the populations; the method whose worst coverage is closest to the nominal level without going
under it (by more than the simulation's own two standard errors), else, when every method goes
under, the one with the highest worst coverage.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd

from ..agent.hyper import RELEASE_SEEDS
from .defaults import (
    CONFIDENCE,
    COVERAGE_DRAWS,
    COVERAGE_MAX_INFINITE,
    COVERAGE_RESAMPLES,
    COVERAGE_SEED,
    INTERVAL_METHODS,
)
from .stats import combination_intervals

__all__ = ["STATISTICS", "POPULATIONS", "EARLY_CASES", "coverage_table", "choose", "to_markdown"]

#: statistic -> (the summary's column, what it is)
STATISTICS = {
    "Table II cell": ("mean_reward_per_step", "mean over seeds of the mean reward per step"),
    "Table II greedy cell": ("greedy_discounted_return",
                             "mean over seeds of the greedy path's discounted return"),
    "early-rise effect": ("early_reward_per_step",
                          "improvised minus vanilla sync over six cells (weights +-1/3)"),
}
POPULATIONS = ("pooled", "cells", "many seeds", "normal")
#: the cases whose six cells' spreads the early-rise effect is simulated with (the claim's)
EARLY_CASES = ("case2", "case3", "case5")
_CELL = ["case", "exploration", "sync"]
_EARLY = [(e, s) for e in ("vanilla", "restricted", "partial") for s in ("vanilla", "improvised")]
_CHUNK = 4000  #: draws evaluated at once (memory of the bootstrap methods)


def _standardised(values: pd.Series, cells: pd.DataFrame) -> np.ndarray:
    g = values.groupby([cells[c] for c in _CELL])
    sd = g.transform("std")
    z = ((values - g.transform("mean")) / sd)[sd > 0]
    return z.to_numpy(dtype=float)


def _cell_values(runs: pd.DataFrame, column: str) -> list[np.ndarray]:
    """Each cell's values, cells with spread only."""
    out = []
    for _, g in runs.groupby(_CELL, sort=True):
        v = g[column].to_numpy(dtype=float)
        if len(v) > 1 and v.std() > 0:
            out.append(v)
    return out


def _early_sds(runs: pd.DataFrame, case: str) -> np.ndarray:
    c = runs[runs["case"] == case]
    return np.array([c.loc[(c["exploration"] == e) & (c["sync"] == s),
                           "early_reward_per_step"].std() for e, s in _EARLY])


def _covers(samples, weights, truth, method, confidence, resamples, seed):
    """How many of the rows of ``samples`` (k arrays (draws, n)) give an interval holding
    ``truth``, how many an infinite one, and the intervals' median width."""
    hits, infinite, widths = 0, 0, []
    rows = samples[0].shape[0]
    for i0 in range(0, rows, _CHUNK):
        part = [x[i0:i0 + _CHUNK] for x in samples]
        _, lo, hi = combination_intervals(part, weights, confidence, method, resamples,
                                          seed + i0)
        hits += int(((lo <= truth) & (truth <= hi)).sum())
        infinite += int((~np.isfinite(lo) | ~np.isfinite(hi)).sum())
        with np.errstate(invalid="ignore"):
            w = hi - lo
        widths.append(np.where(np.isnan(w), np.inf, w))  # nan: both ends infinite
    return hits, infinite, float(np.median(np.concatenate(widths)))


def _draws(rng, population, n_draws, n):
    return rng.choice(population, size=(n_draws, n), replace=True)


def coverage_table(runs: pd.DataFrame, many: pd.DataFrame | None = None,
                   n_seeds: int = len(RELEASE_SEEDS), draws: int = COVERAGE_DRAWS,
                   confidence: float = CONFIDENCE, resamples: int = COVERAGE_RESAMPLES,
                   seed: int = COVERAGE_SEED, methods=INTERVAL_METHODS) -> pd.DataFrame:
    """One row per (statistic, population, method): the coverage of the population's mean by
    ``draws`` draws of ``n_seeds`` seeds (``coverage``, with its simulation standard error
    ``coverage_se``), and the intervals' median width in the population's standard deviations
    (``width_sd``; for the early-rise effect, in the effect's standard error with one seed per
    cell) and the share of draws whose interval is infinite (``infinite``). ``runs``: the bundle's per-run summary; ``many``: the many-seed cell's (None: that
    population is left out). The same draws serve every method."""
    rows = []
    for stat, (column, _) in STATISTICS.items():
        early = stat == "early-rise effect"
        pops = [p for p in POPULATIONS if p != "many seeds" or many is not None]
        for pi, pop in enumerate(pops):
            rng = np.random.default_rng([seed, list(STATISTICS).index(stat), pi])
            sets = _population_draws(rng, runs, many, column, pop, early, n_seeds, draws)
            for method in methods:
                hits = total = infinite = 0
                width = []
                for samples, weights, truth, scale in sets:
                    h, inf, w = _covers(samples, weights, truth, method, confidence, resamples,
                                        seed)
                    hits += h
                    infinite += inf
                    total += samples[0].shape[0]
                    width.append(w / scale)
                p = hits / total
                rows.append({"statistic": stat, "population": pop, "method": method,
                             "seeds": n_seeds, "draws": total, "coverage": p,
                             "coverage_se": math.sqrt(p * (1 - p) / total),
                             "infinite": infinite / total, "width_sd": float(np.median(width))})
    return pd.DataFrame(rows)


def _population_draws(rng, runs, many, column, pop, early, n, draws):
    """[(samples, weights, truth, scale)] whose draws add up to ``draws``."""
    if pop == "cells":
        if early:
            sets = []
            for case in EARLY_CASES:
                c = runs[runs["case"] == case]
                cells = [c.loc[(c["exploration"] == e) & (c["sync"] == s), column]
                         .to_numpy(dtype=float) for e, s in _EARLY]
                k = draws // len(EARLY_CASES)
                samples = [_draws(rng, v, k, n) for v in cells]
                w = _early_weights()
                truth = float(sum(wk * v.mean() for wk, v in zip(w, cells, strict=True)))
                sets.append((samples, w, truth, _one_seed_se(cells, w)))
            return sets
        cells = _cell_values(runs, column)
        k = max(1, draws // len(cells))
        return [([_draws(rng, v, k, n)], [1.0], float(v.mean()), float(v.std()))
                for v in cells]
    if pop == "normal":
        shape = None
    elif pop == "pooled":
        shape = _standardised(runs[column], runs)
    else:
        shape = _standardised(many[column], many)
    if not early:
        x = rng.standard_normal((draws, n)) if shape is None else _draws(rng, shape, draws, n)
        mu = 0.0 if shape is None else float(shape.mean())
        sd = 1.0 if shape is None else float(shape.std())
        return [([x], [1.0], mu, sd)]
    sets = []
    for case in EARLY_CASES:
        sds = _early_sds(runs, case)
        k = draws // len(EARLY_CASES)
        mu = 0.0 if shape is None else float(shape.mean())
        samples = [sd * (rng.standard_normal((k, n)) if shape is None
                         else _draws(rng, shape, k, n)) for sd in sds]
        w = _early_weights()
        truth = float(sum(wk * sd * mu for wk, sd in zip(w, sds, strict=True)))
        scale = math.sqrt(sum((wk * sd) ** 2 for wk, sd in zip(w, sds, strict=True)))
        sets.append((samples, w, truth, scale))
    return sets


def _early_weights():
    return [(1 if s == "improvised" else -1) / 3 for _, s in _EARLY]


def _one_seed_se(cells, w):
    return math.sqrt(sum((wk * v.std()) ** 2 for wk, v in zip(w, cells, strict=True)))


def choose(table: pd.DataFrame, confidence: float = CONFIDENCE,
           max_infinite: float = COVERAGE_MAX_INFINITE) -> dict[str, str]:
    """statistic -> the method the rule picks (module docstring): among the methods whose
    interval is infinite in at most ``max_infinite`` of the draws of every population (an
    infinite interval covers and says nothing; all methods when none qualifies), each method's
    worst coverage over the populations; the closest to ``confidence`` among those not under
    it by more than two simulation standard errors, else the highest."""
    out = {}
    for stat, g in table.groupby("statistic", sort=False):
        finite = g.groupby("method")["infinite"].max() <= max_infinite
        if finite.any():
            g = g[g["method"].map(finite)]
        worst = g.loc[g.groupby("method")["coverage"].idxmin()]
        ok = worst[worst["coverage"] >= confidence - 2 * worst["coverage_se"]]
        pick = (ok.loc[(ok["coverage"] - confidence).abs().idxmin()] if len(ok)
                else worst.loc[worst["coverage"].idxmax()])
        out[stat] = str(pick["method"])
    return out


def to_markdown(table: pd.DataFrame, confidence: float = CONFIDENCE) -> str:
    """The coverage table (statistic x population rows, one column per method: coverage % and
    the median width), the rule's pick per statistic."""
    methods = list(dict.fromkeys(table["method"]))
    r0 = table.iloc[0]
    lines = [f"Coverage of the population mean by {confidence:.0%} intervals from "
             f"{int(r0['seeds'])} seeds: % of draws (median width in population sd; early-rise "
             "effect: in its one-seed standard error)", "",
             "| statistic | population | draws | " + " | ".join(methods) + " |",
             "|---|---|---|" + "---|" * len(methods)]
    for (stat, pop), g in table.groupby(["statistic", "population"], sort=False):
        by = g.set_index("method")
        cells = [f"{100 * by.loc[m, 'coverage']:.1f} ({by.loc[m, 'width_sd']:.2f})"
                 for m in methods]
        lines.append(f"| {stat} | {pop} | {int(g['draws'].iloc[0])} | " + " | ".join(cells)
                     + " |")
    se = 100 * table["coverage_se"].max()
    inf = table.groupby(["statistic", "method"], sort=False)["infinite"].max()
    lines += ["", "Share of draws with an infinite interval, at most over the populations: "
              + "; ".join(f"{s} {m} {100 * v:.1f} %" for (s, m), v in inf.items() if v > 0)
              + " (every other: none).",
              "", f"Simulation standard error at most {se:.2f} points. The rule (methods with "
              f"an infinite interval in at most {COVERAGE_MAX_INFINITE:.0%} of the draws of "
              "every population; their worst population; closest to the nominal level without "
              "going under it, else the highest) picks: " + "; ".join(f"{s}: {m}" for s, m in choose(table, confidence)
                                            .items())]
    return "\n".join(lines) + "\n"


def quiet_coverage_table(*args, **kwargs) -> pd.DataFrame:
    """:func:`coverage_table` without scipy's warnings about degenerate resamples (BCa on
    draws with little spread): they are part of what is measured."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return coverage_table(*args, **kwargs)
