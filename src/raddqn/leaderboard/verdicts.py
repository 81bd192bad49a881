"""The leaderboard's claims, each judged by a rule stated beside it.

Each claim is a function returning one row per comparison, with the columns of
:data:`COLUMNS`: claim, protocol, split, a, b (empty for a claim about one agent), verdict,
rule, detail (the numbers, in plain words), stability (the share of seed resamples giving the
same verdict), shown (the verdict as printed) and n_seeds.

Rules common to all:

- two agents differ only when the stratified bootstrap intervals of their IQM
  (:func:`raddqn.leaderboard.aggregate.aggregate`) do not overlap: "better" when a's lies wholly
  above b's, "worse" when wholly below, else "tie" (touching intervals tie, as in
  :func:`raddqn.study.tables.cis_overlap`); an interval that is missing (one run per floor)
  overlaps everything;
- a cell in which an agent has no scored runs (it did not complete) is neither a win nor a
  loss: the verdict is "no data";
- stability: the verdict is recomputed on ``resamples`` draws of the seeds, each agent's seeds
  in each cell drawn again with replacement (seeded by ``stability_seed``, the same draw of a
  cell for every claim), a drawn seed bringing its runs on every floor; ``stability`` is the
  share of draws that give the verdict on all the seeds, and ``shown`` prints it by the study's
  rule (:func:`raddqn.study.stability.shown_verdict`): the verdict when at least
  :data:`raddqn.study.defaults.STABILITY_LEVEL` agree, else "inconclusive with N seeds". "no data"
  is shown as it is.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np
import pandas as pd

from ..agent.hyper import EXPLORATIONS, SYNCS
from ..study.defaults import (
    BOOTSTRAP_SEED,
    CONFIDENCE,
    STABILITY_LEVEL,
    STABILITY_SEED,
)
from ..study.stability import seeds_label, shown_verdict
from .aggregate import Cell, cell_row, cells

__all__ = ["COLUMNS", "NO_DATA", "BASELINES", "raddqn_agent", "compare_intervals",
           "success_verdict", "raddqn_vs_vanilla", "raddqn_vs_baselines", "generalises",
           "all_verdicts"]

COLUMNS = ["claim", "protocol", "split", "a", "b", "verdict", "rule", "detail", "stability",
           "shown", "n_seeds"]
NO_DATA = "no data"
BASELINES = ("sb3-dqn", "maskable-ppo")  #: the library baselines RadDQN is held against
GENERALISE = "generalise"  #: the protocol whose test floors were not trained on
#: the verdicts' stability: seed resamples, and bootstrap resamples of each interval in them
RESAMPLES, STABILITY_REPS = 200, 1000
#: generalises: the success rate a policy must reach on held-out floors
SUCCESS_TARGET = 0.5

INTERVAL_RULE = ("a better when its IQM interval lies wholly above b's, worse when wholly "
                 "below, tie when they overlap; no data when either has no runs")


def raddqn_agent(exploration: str, sync: str) -> str:
    """The leaderboard's name of a RadDQN variant: "raddqn-restricted-improvised"."""
    return f"raddqn-{exploration}-{sync}"


def compare_intervals(a_lo, a_hi, b_lo, b_hi) -> str:
    """"better" when [a_lo, a_hi] lies wholly above [b_lo, b_hi], "worse" when wholly below,
    "tie" when they overlap (touching counts) or either is missing (NaN)."""
    if any(np.isnan(x) for x in (a_lo, a_hi, b_lo, b_hi)):
        return "tie"
    if a_lo > b_hi:
        return "better"
    if a_hi < b_lo:
        return "worse"
    return "tie"


def success_verdict(lo, hi, target: float = SUCCESS_TARGET) -> str:
    """"holds" when the success rate's interval lies wholly above ``target`` (lo > target),
    "does not hold" when wholly below (hi < target), else (or without an interval)
    "undecided"."""
    if np.isnan(lo) or np.isnan(hi):
        return "undecided"
    if lo > target:
        return "holds"
    if hi < target:
        return "does not hold"
    return "undecided"


def _fmt(row, stat: str) -> str:
    lo, hi = row[f"{stat}_lo"], row[f"{stat}_hi"]
    ci = "no interval (one run per floor)" if np.isnan(lo) else f"[{lo:.2f}, {hi:.2f}]"
    return f"{row[stat]:.2f} {ci}"


#: the statistics a verdict reads
_STATS = ("iqm", "success_rate")


def _pair_judge(a_name: str, b_name: str, budget_tolerance: float | None = None):
    def judge(cs: dict, row_of: Callable[[Cell], dict]):
        a, b = cs.get("a"), cs.get("b")
        missing = [n for n, c in ((a_name, a), (b_name, b)) if c is None or c.n_runs == 0]
        if missing:
            return NO_DATA, f"no runs of {' and '.join(missing)}"
        if budget_tolerance is not None and not _same_budget(a, b, budget_tolerance):
            return NO_DATA, (f"not at the same budget: {a.env_steps:.0f} against "
                             f"{b.env_steps:.0f} env steps")
        ra, rb = row_of(a), row_of(b)
        v = compare_intervals(ra["iqm_lo"], ra["iqm_hi"], rb["iqm_lo"], rb["iqm_hi"])
        said = {"better": f"{a_name} wins", "worse": f"{a_name} loses",
                "tie": "no difference shown"}[v]
        return v, f"IQM {a_name} {_fmt(ra, 'iqm')} vs {b_name} {_fmt(rb, 'iqm')}: {said}"
    return judge


def _same_budget(a: Cell, b: Cell, tolerance: float) -> bool:
    """Whether two cells' median env_steps are within ``tolerance`` (relative) of each other
    (unknown budgets pass)."""
    x, y = a.env_steps, b.env_steps
    if np.isnan(x) or np.isnan(y):
        return True
    return abs(x - y) <= tolerance * max(abs(x), abs(y))


def _success_judge(name: str, target: float):
    def judge(cs: dict, row_of: Callable[[Cell], dict]):
        a = cs.get("a")
        if a is None or a.n_runs == 0:
            return NO_DATA, f"no runs of {name}"
        r = row_of(a)
        v = success_verdict(r["success_rate_lo"], r["success_rate_hi"], target)
        return v, (f"success rate on held-out floors {_fmt(r, 'success_rate')} against "
                   f"{target:.2f}, over {r['n_floors']} floors and {r['n_seeds']} seeds")
    return judge


def _draw(cell: Cell, stability_seed: int, b: int) -> Cell:
    """Resample ``b`` of a cell's seeds: its distinct seeds drawn again with replacement, as
    many as it has (seeded by the cell's name, so every claim sees the same draw)."""
    seeds = np.asarray(cell.distinct_seeds)
    rng = np.random.default_rng([stability_seed % 2**32,
                                 zlib.crc32("|".join(cell.key).encode()), b])
    return cell.with_seeds(seeds[rng.integers(0, len(seeds), len(seeds))])


def _judged(claim: str, rule: str, comparisons, *, seed: int, reps: int, confidence: float,
            resamples: int, stability_reps: int, stability_seed: int,
            level: float, cache: dict | None = None) -> pd.DataFrame:
    """Rows of :data:`COLUMNS` for ``comparisons``: (protocol, split, a, b, {"a": Cell,
    "b": Cell}, judge) each, judged on all the seeds and on ``resamples`` draws of them.
    ``cache`` (a dict, empty at first) keeps each cell's statistics and draws for the next
    claim judged with the same options (:func:`all_verdicts`): the same numbers, once."""
    cache = {} if cache is None else cache
    memo: dict = cache.setdefault("rows", {})
    drawn: dict = cache.setdefault("draws", {})

    def _draws(cell: Cell, r: int) -> Cell:
        if (cell.key, r) not in drawn:
            drawn[cell.key, r] = _draw(cell, stability_seed, r)
        return drawn[cell.key, r]

    def row_of(r: int | None):
        """A cell's statistics on all the seeds (``r`` None) or on seed resample ``r``, each
        computed once for every claim that reads it."""
        def get(cell: Cell) -> dict:
            key = (cell.key, r)
            if key not in memo:
                memo[key] = cell_row(cell, seed=seed, confidence=confidence, stats=_STATS,
                                     reps=reps if r is None else stability_reps,
                                     extra=() if r is None else (r,), point=r is None)
            return memo[key]
        return get

    rows = []
    for protocol, split, a, b, cs, judge in comparisons:
        verdict, detail = judge(cs, row_of(None))
        present = [c for c in cs.values() if c is not None and c.n_runs]
        n = seeds_label(len(c.distinct_seeds) for c in present)
        if verdict == NO_DATA or not resamples:
            share, shown = (1.0 if verdict == NO_DATA else np.nan), verdict
        else:
            again = [judge({k: (None if c is None else _draws(c, r)) for k, c in cs.items()},
                           row_of(r))[0] for r in range(resamples)]
            share = float(np.mean([x == verdict for x in again]))
            shown = shown_verdict(verdict, share, n, level)
        rows.append({"claim": claim, "protocol": protocol, "split": split, "a": a, "b": b,
                     "verdict": verdict, "rule": rule, "detail": detail, "stability": share,
                     "shown": shown, "n_seeds": n})
    return pd.DataFrame(rows, columns=COLUMNS)


def _places(scores: pd.DataFrame) -> list[tuple[str, str]]:
    return sorted({(str(p), str(s)) for p, s in zip(scores["protocol"], scores["split"],
                                                    strict=True)})


def _options(seed, reps, confidence, resamples, stability_reps, stability_seed, level,
             cache=None):
    return dict(seed=seed, reps=reps, confidence=confidence, resamples=resamples,
                stability_reps=stability_reps, stability_seed=stability_seed, level=level,
                cache=cache)


def raddqn_vs_vanilla(scores: pd.DataFrame, *, seed: int = BOOTSTRAP_SEED, reps: int = 2000,
                      confidence: float = CONFIDENCE, resamples: int = RESAMPLES,
                      stability_reps: int = STABILITY_REPS,
                      stability_seed: int = STABILITY_SEED,
                      level: float = STABILITY_LEVEL,
        cache: dict | None = None) -> pd.DataFrame:
    """Claim "RadDQN beats vanilla DQN": for each exploration and every protocol and split,
    RadDQN (improvised sync, a) against vanilla DQN (vanilla sync, b) of the same exploration.

    Rule: "better" when RadDQN's IQM interval lies wholly above vanilla DQN's, "worse" (RadDQN
    loses) when wholly below, "tie" when they overlap; "no data" when either has no runs."""
    cs = cells(scores)
    comparisons = []
    for protocol, split in _places(scores):
        for e in EXPLORATIONS:
            a, b = raddqn_agent(e, "improvised"), raddqn_agent(e, "vanilla")
            comparisons.append((protocol, split, a, b,
                                {"a": cs.get((a, protocol, split)),
                                 "b": cs.get((b, protocol, split))},
                                _pair_judge(f"RadDQN ({e})", f"vanilla DQN ({e})")))
    return _judged("RadDQN beats vanilla DQN", INTERVAL_RULE, comparisons,
                   **_options(seed, reps, confidence, resamples, stability_reps,
                              stability_seed, level, cache))


def raddqn_vs_baselines(scores: pd.DataFrame, *, seed: int = BOOTSTRAP_SEED,
                        reps: int = 2000, confidence: float = CONFIDENCE,
                        resamples: int = RESAMPLES, stability_reps: int = STABILITY_REPS,
                        stability_seed: int = STABILITY_SEED, level: float = STABILITY_LEVEL,
                        baselines=BASELINES,
                        budget_tolerance: float | None = 0.1,
        cache: dict | None = None) -> pd.DataFrame:
    """Claim "RadDQN beats the library baselines": each of the six RadDQN variants (a) against
    each of ``baselines`` (b: sb3-dqn, maskable-ppo) at the same budget, on every protocol and
    split.

    Rule: that of :func:`raddqn_vs_vanilla` on the IQM intervals; "no data" when either has no
    runs, or when their budgets (the cells' median env_steps) differ by more than
    ``budget_tolerance`` of the larger (None: not checked)."""
    cs = cells(scores)
    comparisons = []
    for protocol, split in _places(scores):
        for e in EXPLORATIONS:
            for s in SYNCS:
                a = raddqn_agent(e, s)
                for b in baselines:
                    comparisons.append((protocol, split, a, b,
                                        {"a": cs.get((a, protocol, split)),
                                         "b": cs.get((b, protocol, split))},
                                        _pair_judge(a, b, budget_tolerance)))
    rule = INTERVAL_RULE + (f", or when their median env_steps differ by more than "
                            f"{budget_tolerance:.0%}" if budget_tolerance is not None else "")
    return _judged("RadDQN beats the library baselines", rule, comparisons,
                   **_options(seed, reps, confidence, resamples, stability_reps,
                              stability_seed, level, cache))


def generalises(scores: pd.DataFrame, *, seed: int = BOOTSTRAP_SEED, reps: int = 2000,
                confidence: float = CONFIDENCE, resamples: int = RESAMPLES,
                stability_reps: int = STABILITY_REPS, stability_seed: int = STABILITY_SEED,
                level: float = STABILITY_LEVEL, target: float = SUCCESS_TARGET,
                protocol: str = GENERALISE,
        cache: dict | None = None) -> pd.DataFrame:
    """Claim "a policy trained on the train split reaches E on held-out floors", for each agent
    with runs on ``protocol`` (each of its splits).

    Rule: "holds" when the lower end of the bootstrap interval of the agent's success rate
    exceeds ``target`` (0.5), "does not hold" when its upper end is below it, else "undecided"
    (so is a success rate without an interval, one run per floor)."""
    cs = cells(scores)
    sel = scores[scores["protocol"] == protocol]
    comparisons = [(p, s, a, "", {"a": cs.get((a, p, s))}, _success_judge(a, target))
                   for a, p, s in sorted({(str(a), str(p), str(s)) for a, p, s in
                                          zip(sel["agent"], sel["protocol"], sel["split"],
                                              strict=True)})]
    rule = (f"holds when the success rate's interval lies wholly above {target:g}, does not "
            f"hold when wholly below, else undecided")
    return _judged("a policy trained on the train split reaches E on held-out floors", rule,
                   comparisons, **_options(seed, reps, confidence, resamples, stability_reps,
                                           stability_seed, level, cache))


def all_verdicts(scores: pd.DataFrame, **options) -> pd.DataFrame:
    """Every claim's rows, one table (a cell's statistics computed once for all claims)."""
    options.setdefault("cache", {})
    return pd.concat([raddqn_vs_vanilla(scores, **options),
                      raddqn_vs_baselines(scores, **options),
                      generalises(scores, **options)], ignore_index=True)
