"""Verdicts that survive a second draw: the seeds of every cell resampled.

A verdict of the paper comparison comes from five seeds per cell; another five could give
another verdict. :class:`SeedResamples` draws, for every cell (case, exploration, sync), that
cell's seeds again with replacement (seeded, deterministic), so the comparison can recompute
each verdict on every resample and print the share that agrees with the verdict on all the
seeds. :func:`shown_verdict` is the rule that prints it: at or above
:data:`raddqn.study.defaults.STABILITY_LEVEL` the verdict, below it "inconclusive with N seeds".

The same resampling, drawing m seeds per cell from a cell's measured seeds instead of its own
number, estimates how many seeds would decide an inconclusive verdict (the measured spread taken
as the population's): the smallest m of :data:`raddqn.study.defaults.DECIDE_SEEDS` at which one verdict
reaches the level.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .defaults import STABILITY_LEVEL

__all__ = ["CELL", "SeedResamples", "shown_verdict", "seeds_label", "inconclusive"]

CELL = ["case", "exploration", "sync"]  #: the columns that name a cell


class SeedResamples:
    """``resamples`` resamples of ``runs``' seeds, cell by cell, with replacement.

    ``size``: case -> seeds per cell drawn in that case's cells (default: each cell's own
    number); ``only``: when given, only the cells of these cases are resampled and every other
    cell keeps its own seeds. ``positions[cell]`` is a (resamples, seeds) array of row positions
    into ``runs``; :meth:`runs` is one resample as a table, :meth:`values` one cell's column
    over every resample."""

    def __init__(self, runs: pd.DataFrame, resamples: int, seed: int,
                 size: dict | None = None, only=None):
        self.base = runs.reset_index(drop=True)
        self.resamples = resamples
        self.only = None if only is None else set(only)
        rng = np.random.default_rng(seed)
        cells = self.base.groupby(CELL, sort=True).indices
        self.positions = {}
        for key in sorted(cells):
            pos = np.asarray(cells[key])
            if only is not None and key[0] not in only:
                self.positions[key] = np.tile(pos, (resamples, 1))
                continue
            m = (size or {}).get(key[0]) or len(pos)
            self.positions[key] = pos[rng.integers(0, len(pos), size=(resamples, m))]
        self._flat = np.concatenate(list(self.positions.values()), axis=1)

    def runs(self, b: int) -> pd.DataFrame:
        """Resample ``b`` as a table of runs (a seed drawn twice is two rows)."""
        return self.base.iloc[self._flat[b]].reset_index(drop=True)

    def values(self, key, column: str) -> np.ndarray:
        """(resamples, seeds) values of ``column`` in cell ``key``; (resamples, 0) when the
        cell has no runs."""
        pos = self.positions.get(tuple(key))
        if pos is None:
            return np.zeros((self.resamples, 0))
        return self.base[column].to_numpy()[pos]


def seeds_label(counts) -> str:
    """"5" when every cell has 5 seeds, "5-15" when they range from 5 to 15."""
    counts = sorted({int(c) for c in counts})
    if not counts:
        return "0"
    return str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"


def inconclusive(n_seeds: str) -> str:
    """The verdict printed for an unstable one."""
    return f"inconclusive with {n_seeds} seeds"


def shown_verdict(verdict: str, share: float, n_seeds: str,
                  level: float = STABILITY_LEVEL) -> str:
    """The verdict the comparison prints: ``verdict`` when at least ``level`` of the resamples
    agree with it (``share``), else "inconclusive with N seeds". "not testable" stays."""
    if verdict == "not testable" or share >= level:
        return verdict
    return inconclusive(n_seeds)
