"""``raddqn scaling``: how the ground truth's cost grows with the floor
(:mod:`raddqn.study.scaling`).

``scaling measure`` times Dijkstra, the tied paths and the certified optimum on open N x N
floors and writes the timings (the committed ones: paper_figures/timings/); ``scaling figure``
draws ``fig_scaling_ground_truth.png`` and its source data from such timings, with the fitted
exponents and the introduction's claim judged by its rule.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..files import atomic_write
from ..study.figure_data import write_figure_data
from ..study.scaling import (
    CLAIM,
    exponential_claim,
    fit,
    measure,
    scaling_figure,
)
from .common import UsageError

__all__ = ["cmd_measure", "cmd_figure", "read_timings"]

TIMING_COLUMNS = ("part", "n", "grid_points", "seconds")


def read_timings(path) -> pd.DataFrame:
    """Timings written by ``scaling measure``; a UsageError of one line when unreadable."""
    try:
        t = pd.read_csv(path)
    except FileNotFoundError:
        raise UsageError(f"{path}: no such file (raddqn scaling measure writes it)") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise UsageError(f"{path}: not a CSV of timings ({e})") from None
    missing = [c for c in TIMING_COLUMNS if c not in t.columns]
    if missing:
        raise UsageError(f"{path}: missing columns {', '.join(missing)}")
    return t


def cmd_measure(args) -> int:
    if any(n < 2 for n in args.sizes):
        raise UsageError(f"--sizes {' '.join(map(str, args.sizes))}: each side must be >= 2")
    print(f"timing the ground truth on open floors N = {', '.join(map(str, args.sizes))} "
          f"(each part until a size takes over {args.limit:g} s)")
    t = measure(args.sizes, args.limit, args.time_budget or None)
    out = Path(args.out)
    atomic_write(out, lambda p: t.to_csv(p, index=False, float_format="%.6g"))
    _report(t, out)
    return 0


def _report(t: pd.DataFrame, where) -> None:
    for r in fit(t).itertuples(index=False):
        print(f"  {r.part}: t ~ P^{r.exponent:.2f} over {r.points} sizes (power-law residual "
              f"{r.power_rss:.3g}, exponential {r.exponential_rss:.3g})")
    verdict, _ = exponential_claim(t)
    print(f"{where}: {len(t)} timings; \"{CLAIM}\": {verdict}")


def cmd_figure(args) -> int:
    t = read_timings(args.timings)
    if args.data and not args.data.endswith((".csv", ".csv.gz")):
        raise UsageError(f"--data {args.data}: expected a .csv or .csv.gz file path")
    fig = scaling_figure(t)
    if args.data:
        write_figure_data(fig, args.data)
    atomic_write(Path(args.out), lambda p: fig.savefig(p, format="png", bbox_inches="tight"))
    _report(t, args.out)
    return 0
