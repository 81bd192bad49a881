"""The paper against our reproduction: Table II side by side, and each results claim judged.

:func:`paper_comparison` writes ``results/paper_comparison.md``; :func:`paper_check` is the
``paper_check`` target's table of Table II cells within a tolerance of the paper's.

Every verdict is "holds", "partly", "does not hold" or "not testable" (a case the grid did not
train), comes from a rule stated beside it, and counts only what it claims:

- two cells differ only when their confidence intervals do not overlap; overlapping intervals
  are ties (:func:`raddqn.study.tables.cis_overlap`, also Table II's bold);
- DNC cells are neither wins nor losses: comparisons with one are counted apart;
- "RadDQN" means the restricted and partially restricted explorations.

Each rule is a function of its own here, unit-tested on synthetic results where its verdict
flips (``tests/test_compare.py``).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Callable
from functools import cached_property, lru_cache
from typing import NamedTuple

import numpy as np
import pandas as pd

from ..agent.hyper import VARIANTS, variant_label
from .defaults import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    DECIDE_RESAMPLES,
    DECIDE_SEEDS,
    EARLY_FRACTION,
    EFFECT_METHOD,
    EXTRA_RUNS_BUDGET,
    GREEDY_METHOD,
    INTERVAL_METHOD,
    NEAR,
    RUN_CORE_SECONDS,
    STABILITY_LEVEL,
    STABILITY_RESAMPLES,
    STABILITY_SEED,
    WINDOW,
)
from .metrics import frechet
from .scaling import CLAIM as SCALING_CLAIM
from .scaling import exponential_claim
from .stability import SeedResamples, seeds_label, shown_verdict
from .stats import combination_intervals, kendall_tau, moving_average
from .tables import (
    CASE_LABELS,
    INTERVAL_NAMES,
    best_variants,
    cis_overlap,
    fmt,
    resampled_table2,
    table2,
)

__all__ = ["CLAIMS", "Claim", "paper_comparison", "paper_check", "claims", "judged_claims",
           "seeds_to_decide", "verdict", "paper_in_ci", "compare_cells", "beats_vanilla",
           "episodes_to_target", "runs_to_target", "faster_to_target", "early_effects",
           "improvised_early_effect", "vanilla_fails", "tied_paths_found", "paths_change"]

RADDQN = ("restricted", "partial")
NT = "not testable"
#: the paper's claim about improvised sync: a steeper early rise in these cases, the opposite
#: in Case V (section III-B)
IMPROVISED_EXPECTED = {"case2": 1, "case3": 1, "case5": -1}
PATH_CHANGE = 1.0  #: V1-V3: two paths differ when their Fréchet distance exceeds this (cells)
MAIN_METRIC, GREEDY_METRIC = "mean_reward_per_step", "greedy_discounted_return"  #: Table II's
KEYS = ["case", "exploration", "sync", "seed"]  #: the columns that name a run
TO_TARGET = "episodes_to_paper_best"  #: the claims' per-run column: episodes to the target
_PATH = "_greedy_path"  #: the claims' per-run column: the greedy path, parsed
#: how the early-rise evidence names its interval
EFFECT_INTERVAL = {**INTERVAL_NAMES, "t": "Welch t"}


def _label(v):
    return variant_label(v)


def _case(c):
    return CASE_LABELS.get(c, c)


def verdict(k: int, n: int) -> str:
    """"holds" when all ``n`` tests hold, "partly" when some, "does not hold" when none,
    "not testable" when there is nothing to test."""
    if n == 0:
        return NT
    return "holds" if k == n else ("partly" if k > 0 else "does not hold")


def _paths(sel: pd.DataFrame) -> list[tuple[tuple[int, int], ...]]:
    if _PATH in sel:
        return list(sel[_PATH])
    return [tuple(tuple(c) for c in json.loads(p)) for p in sel["greedy_path"]]


def _cell(t, case, v):
    r = t[(t["case"] == case) & (t["exploration"] == v[0]) & (t["sync"] == v[1])]
    return r.iloc[0] if len(r) else None


def _cells(t) -> dict:
    """(case, exploration, sync) -> Table II row (a dict), for many look-ups."""
    return {(r["case"], r["exploration"], r["sync"]): r for r in t.to_dict("records")}


# ------------------------------------------------------------------------------ the rules --
def paper_in_ci(paper_row, ours) -> bool | None:
    """Whether the paper's value lies inside our confidence interval; None when either cell is
    DNC (no number to place)."""
    if paper_row["paper_dnc"] or ours["dnc"] or math.isnan(ours["mean"]):
        return None
    return bool(ours["ci_low"] <= paper_row["paper"] <= ours["ci_high"])


def compare_cells(a, b) -> str:
    """``a`` against ``b`` (Table II rows): "dnc" when either is DNC, "tie" when their
    intervals overlap, else "higher" or "lower"."""
    if a["dnc"] or b["dnc"] or math.isnan(a["mean"]) or math.isnan(b["mean"]):
        return "dnc"
    if cis_overlap(a, b):
        return "tie"
    return "higher" if a["mean"] > b["mean"] else "lower"


def beats_vanilla(t: pd.DataFrame) -> dict:
    """RadDQN against vanilla exploration, per case and sync: each RadDQN cell against the
    vanilla cell of the same sync. Counts "higher" (wins), ties, "lower" and comparisons with
    a DNC cell (not counted as either), and lists the cells that did not win."""
    out = {"higher": 0, "tie": 0, "lower": 0, "dnc": 0, "not_won": []}
    cells = _cells(t)
    for case in t["case"].unique():
        for s in ("vanilla", "improvised"):
            base = cells.get((case, "vanilla", s))
            for e in RADDQN:
                r = cells.get((case, e, s))
                if base is None or r is None:
                    continue
                c = compare_cells(r, base)
                out[c] += 1
                if c in ("tie", "lower"):
                    out["not_won"].append(f"{_case(case)} {_label((e, s))} ({c})")
    return out


def episodes_to_target(rps, target: float, window: int) -> float:
    """First episode (1-based) at which the moving average over ``window`` episodes of the
    reward per step reaches ``target``; infinity when it never does."""
    m = moving_average(rps, window)
    hit = np.nonzero(m >= target)[0]
    return float(hit[0] + 1) if len(hit) else math.inf


def runs_to_target(episodes: pd.DataFrame, targets: dict, window: int) -> dict:
    """(case, exploration, sync, seed) -> :func:`episodes_to_target` of each run in
    ``episodes`` whose case has a target in ``targets``."""
    ep = episodes[episodes["case"].isin(list(targets))]
    return {key: episodes_to_target(g.sort_values("episode")["return_per_step"].to_numpy(),
                                    targets[key[0]], window)
            for key, g in ep.groupby(KEYS, sort=False)}


def _faster(raddqn, vanilla) -> dict:
    """The rule on per-run episodes to the target: per group the median and how many runs
    reach it; RadDQN faster when its median is lower (a median that never reaches it is
    slowest)."""
    res = {}
    for name, n in (("raddqn", raddqn), ("vanilla", vanilla)):
        n = np.asarray(n, dtype=float)
        res[name] = {"median": float(np.median(n)) if len(n) else math.nan,
                     "reached": int(np.isfinite(n).sum()), "runs": len(n)}
    r, v = res["raddqn"]["median"], res["vanilla"]["median"]
    res["faster"] = bool(res["raddqn"]["runs"] and res["vanilla"]["runs"] and r < v)
    return res


def faster_to_target(episodes: pd.DataFrame, case: str, target: float, window: int) -> dict:
    """Per exploration group (RadDQN, vanilla) of ``case``: the median over runs of
    :func:`episodes_to_target` and how many runs reach the target. RadDQN is faster when its
    median is lower (a group whose median never reaches it is slowest)."""
    n = runs_to_target(episodes[episodes["case"] == case], {case: target}, window)
    return _faster([x for k, x in n.items() if k[1] in RADDQN],
                   [x for k, x in n.items() if k[1] == "vanilla"])


#: the six cells of the early-rise effect and their weights: improvised minus vanilla sync,
#: the mean over the three explorations
EARLY_CELLS = [(e, s) for e in ("vanilla", "restricted", "partial")
               for s in ("vanilla", "improvised")]
EARLY_WEIGHTS = [(1 if s == "improvised" else -1) / 3 for _, s in EARLY_CELLS]


def early_effects(cells: dict, confidence: float = CONFIDENCE,
                  resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                  method: str = EFFECT_METHOD):
    """(effect, low, high) arrays of the early-rise effect for many draws at once: ``cells``
    maps each of :data:`EARLY_CELLS` to a (draws, seeds) array of its
    ``early_reward_per_step``; the interval is over the six cells' seeds by ``method``
    (:func:`raddqn.study.stats.combination_intervals`; the study's:
    :data:`raddqn.study.defaults.EFFECT_METHOD`, the bootstrap-t; Welch's t for ``t``)."""
    return combination_intervals([cells[v] for v in EARLY_CELLS], EARLY_WEIGHTS, confidence,
                                 method, resamples, seed)


def improvised_early_effect(runs: pd.DataFrame, case: str, confidence: float = CONFIDENCE,
                            resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                            method: str = EFFECT_METHOD):
    """Improvised minus vanilla sync on the early rise (``early_reward_per_step``, the mean
    reward per step over the first :data:`~raddqn.study.defaults.EARLY_FRACTION` of episodes): the mean
    over the three explorations of the difference of seed means, with its ``confidence``
    interval by ``method`` (:func:`early_effects`). ``(nan, nan, nan)`` without runs."""
    if "early_reward_per_step" not in runs:
        return math.nan, math.nan, math.nan
    c = runs[runs["case"] == case]
    cells = {(e, s): c.loc[(c["exploration"] == e) & (c["sync"] == s),
                           "early_reward_per_step"].to_numpy(dtype=float)
             for e, s in EARLY_CELLS}
    if not c.size or any(len(v) == 0 for v in cells.values()):
        return math.nan, math.nan, math.nan
    d, lo, hi = early_effects({k: v[None] for k, v in cells.items()}, confidence, resamples,
                              seed, method)
    return float(d[0]), float(lo[0]), float(hi[0])


def vanilla_fails(g) -> tuple[bool | None, str]:
    """The paper's "vanilla DQN failed to converge to the best possible path", on one case's
    Table II of the final greedy policy's discounted return (a DataFrame, or its rows as
    dicts): vanilla fails when each of its cells is DNC or lies below (interval below, no
    overlap) the best RadDQN cell. None when no RadDQN cell is numeric (nothing to compare
    with)."""
    rows = g.to_dict("records") if isinstance(g, pd.DataFrame) else list(g)
    rad = [r for r in rows if r["exploration"] in RADDQN and not r["dnc"]
           and not math.isnan(r["mean"])]
    if not rad:
        return None, "every RadDQN cell DNC"
    best = max(rad, key=lambda r: r["mean"])
    van = [r for r in rows if r["exploration"] == "vanilla"]
    outcome = [compare_cells(r, best) for r in van]
    fails = all(o in ("dnc", "lower") for o in outcome)
    words = ", ".join(f"{_label((r['exploration'], r['sync']))} "
                      f"{'DNC' if o == 'dnc' else fmt(r['mean'])} ({o})"
                      for r, o in zip(van, outcome, strict=True))
    return fails, (f"best RadDQN {_label((best['exploration'], best['sync']))} "
                   f"{fmt(best['mean'])}; vanilla {words}")


def tied_paths_found(rad_case: pd.DataFrame, ties: list) -> tuple[int, list[float]]:
    """Of the tied Dijkstra paths of a case, how many are the final greedy path of some RadDQN
    run, and the share of the RadDQN runs' last 10 % of training episodes near each (Fréchet
    distance at most :data:`~raddqn.study.defaults.NEAR`; ``late_near_pathK`` of the summary)."""
    found = Counter(_paths(rad_case))
    k = sum(1 for p in ties if found[tuple(tuple(c) for c in p)])
    shares = [float(rad_case[f"late_near_path{i}"].mean())
              if f"late_near_path{i}" in rad_case and len(rad_case) else math.nan
              for i in range(1, len(ties) + 1)]
    return k, shares


@lru_cache(maxsize=4096)
def _frechet(a, b) -> float:
    return frechet(a, b)


def paths_change(modal: dict, threshold: float = PATH_CHANGE) -> tuple[int, int, str]:
    """(pairs whose paths differ by a Fréchet distance above ``threshold``, pairs, evidence)
    over all pairs of ``modal`` (case -> its most frequent winning path, or None)."""
    cases = list(modal)
    pairs = [(a, b) for i, a in enumerate(cases) for b in cases[i + 1:]]
    diff, ev = 0, []
    for a, b in pairs:
        if modal[a] is None or modal[b] is None:
            ev.append(f"{a}-{b}: no winning path")
            continue
        d = _frechet(tuple(map(tuple, modal[a])), tuple(map(tuple, modal[b])))
        diff += d > threshold
        ev.append(f"{a}-{b} {d:.2f}")
    return diff, len(pairs), "; ".join(ev)


# ---------------------------------------------------------------------------- the claims --
class _Data:
    """What the claims read: the runs (every seed, or one resample of the seeds), Table II and
    Table II greedy of the table's cases and the early-rise effects, each computed when first
    read unless given (a resample's are computed for all resamples at once)."""

    def __init__(self, runs, table_cases, gts, targets, window, stats, t=None, greedy=None,
                 early=None):
        self.runs, self.table_cases, self.gts = runs, list(table_cases), gts
        self.targets, self.window, self.stats = targets, window, stats
        self._t, self._greedy, self._early = t, greedy, early or {}
        self._cols = {}

    @cached_property
    def have(self) -> set:
        return set(self.runs["case"])

    def col(self, name) -> np.ndarray:
        """A column of the runs as an array (read once)."""
        if name not in self._cols:
            self._cols[name] = self.runs[name].to_numpy()
        return self._cols[name]

    @cached_property
    def rad(self) -> pd.DataFrame:
        return self.runs[self.runs["exploration"].isin(RADDQN)]

    @cached_property
    def t(self) -> pd.DataFrame:
        if self._t is not None:
            return self._t
        return table2(self.runs, MAIN_METRIC, self.table_cases, **_table(self.stats))

    @cached_property
    def greedy(self) -> pd.DataFrame:
        if self._greedy is not None:
            return self._greedy
        return table2(self.runs, GREEDY_METRIC, self.table_cases,
                      **_table(self.stats, "greedy_method"))

    def early(self, case):
        if case in self._early:
            return self._early[case]
        return improvised_early_effect(self.runs, case, **_effect(self.stats))


def _majority(k, n):
    return "holds" if k > n / 2 else ("partly" if k else "does not hold")


def _diagonal(d):
    if "case1" not in d.have:
        return NT, "case1 not trained"
    sel = d.rad[d.rad["case"] == "case1"]
    near = int((sel["greedy_frechet"] <= NEAR).sum())
    return _majority(near, len(sel)), (
        f"{near} of {len(sel)} RadDQN greedy paths lie within Fréchet distance {NEAR:g} of the "
        "Dijkstra path, which is the anti-diagonal (rule: holds for a majority)")


def _right_side(d):
    if "case2" not in d.have or "case2" not in d.gts:
        return NT, "case2 not trained"
    sel = d.rad[(d.rad["case"] == "case2") & d.rad["greedy_won"].astype(bool)]
    n = int(d.gts["case2"].get("grid_size", 10))

    def right(path):
        s = np.array([x + y - (n - 1) for x, y in path])
        return s.max() >= 2 and s.mean() > 0

    k = sum(right(p) for p in _paths(sel))
    gt_right = right([tuple(p) for p in d.gts["case2"]["dijkstra"]["path"]])
    return _majority(k, len(sel)), (
        f"{k} of {len(sel)} winning RadDQN greedy paths leave the diagonal by 2 or more cells "
        f"on the side x + y > {n - 1} (the Dijkstra path does{'' if gt_right else ' not'}; "
        "rule: holds for a majority)")


def _beats(d):
    b = beats_vanilla(d.t)
    n_num = b["higher"] + b["tie"] + b["lower"]
    return verdict(b["higher"], n_num), (
        f"Table II, each RadDQN cell against the vanilla cell of its sync: higher in "
        f"{b['higher']} of {n_num} numeric comparisons, tied (intervals overlap) in {b['tie']}, "
        f"lower in {b['lower']}; {b['dnc']} comparisons with a DNC cell not counted"
        + (f"; not higher: {', '.join(b['not_won'])}" if b["not_won"] else ""))


def _case4(d):
    if "case4" not in set(d.t["case"]):
        return NT, "case4 not in Table II"
    cells = _cells(d.t)
    r_dnc = [bool(cells[("case4", "restricted", s)]["dnc"]) for s in ("vanilla", "improvised")]
    p_ok = [not bool(cells[("case4", "partial", s)]["dnc"]) for s in ("vanilla", "improvised")]
    return verdict(sum(r_dnc) + sum(p_ok), 4), (
        f"restricted DNC with S_v / S_improv: {r_dnc[0]} / {r_dnc[1]}; partial converged: "
        f"{p_ok[0]} / {p_ok[1]}")


def _case5_paths(d):
    if "case5" not in d.have or len(d.gts.get("case5", {}).get("dijkstra", {})
                                    .get("paths", [])) <= 1:
        return NT, "case5 not trained (or its Dijkstra paths do not tie)"
    ties = d.gts["case5"]["dijkstra"]["paths"]
    sel = d.rad[d.rad["case"] == "case5"]
    k, shares = tied_paths_found(sel, ties)
    return verdict(k, len(ties)), (
        f"{k} of the {len(ties)} tied Dijkstra paths are the final greedy path of a RadDQN run "
        f"({len(sel)} runs); share of their last 10 % of training episodes within Fréchet "
        f"distance {NEAR:g} of each path: "
        + ", ".join(f"path {i} {s:.0%}" for i, s in enumerate(shares, start=1)))


def _strength(d):
    vs = [v for v in ("v1", "v2", "v3") if v in d.have]
    if len(vs) < 2:
        return NT, "v1-v3 not trained"
    modal = {}
    won = np.isin(d.col("exploration"), RADDQN) & d.col("greedy_won").astype(bool)
    paths = d.col(_PATH) if _PATH in d.runs else None
    for v in vs:
        m = won & (d.col("case") == v)
        cnt = Counter(paths[m] if paths is not None else _paths(d.runs[m]))
        modal[v] = [list(p) for p in cnt.most_common(1)[0][0]] if cnt else None
    k, n, ev = paths_change(modal)
    return verdict(k, n), (f"most frequent winning RadDQN greedy path per case, Fréchet distance "
                           f"of each pair (differ: above {PATH_CHANGE:g} cell): {ev}")


def _seed_insensitive(d):
    if "case1" not in d.have:
        return NT, "case1 not trained"
    x, paths = d.col(MAIN_METRIC).astype(float), d.col("greedy_path")
    cvs, same = [], 0
    for v in VARIANTS:
        m = (d.col("case") == "case1") & (d.col("exploration") == v[0]) & (d.col("sync") == v[1])
        if v[0] in RADDQN and m.any():
            with np.errstate(divide="ignore", invalid="ignore"):  # a mean of 0: no ratio
                cvs.append(np.std(x[m], ddof=1) / abs(np.mean(x[m])) if m.sum() > 1
                           else math.nan)
            same = max(same, len(set(paths[m])))
    cv = np.nanmax(cvs) if not all(map(math.isnan, cvs)) else math.nan
    v = "holds" if cv < 0.1 else ("partly" if cv < 0.25 else "does not hold")
    return v, (f"largest coefficient of variation over seeds of the Table II metric among the "
               f"RadDQN variants {cv:.3f} (rule: holds below 0.1, partly below 0.25); at most "
               f"{same} distinct greedy paths over the seeds of a variant")


def _faster_claim(d):
    fast = low = n = n_sd = 0
    ev = []
    cases, exp = d.col("case"), d.col("exploration")
    sd = d.col("moving_sd_late").astype(float)
    to = d.col(TO_TARGET).astype(float) if TO_TARGET in d.runs else None
    is_rad, is_van = np.isin(exp, RADDQN), exp == "vanilla"
    for case in sorted(d.have):
        here = cases == case
        r, v = here & is_rad, here & is_van
        if not r.any() or not v.any():
            continue
        n_sd += 1
        sd_r, sd_v = np.nanmedian(sd[r]), np.nanmedian(sd[v])
        lo = sd_r < sd_v
        if to is not None and case in d.targets:
            f = _faster(to[r][~np.isnan(to[r])], to[v][~np.isnan(to[v])])
            n += 1
            fast += f["faster"]
            ev.append(f"{_case(case)}: to {d.targets[case]:g}, median "
                      f"{fmt(f['raddqn']['median'], 0)} vs {fmt(f['vanilla']['median'], 0)} "
                      f"episodes ({f['raddqn']['reached']}/{f['raddqn']['runs']} vs "
                      f"{f['vanilla']['reached']}/{f['vanilla']['runs']} runs reach it)")
        low += lo
        ev.append(f"{_case(case)}: late moving sd {sd_r:.3f} vs {sd_v:.3f}")
    return (verdict(fast + low, n + n_sd) if n + n_sd else NT), (
        f"faster in {fast} of {n} cases with a paper value (rule: the median over runs of the "
        f"first episode at which the moving average over {d.window} episodes of the reward per "
        "step reaches the case's best numeric value in the paper's Table II, never = "
        "infinitely late; RadDQN faster when its median is lower); lower median late moving "
        f"sd in {low} of {n_sd} cases: " + "; ".join(ev))


def _improvised(d):
    ok, k, ev = 0, 0, []
    for case, sign in IMPROVISED_EXPECTED.items():
        e, lo, hi = d.early(case)
        if math.isnan(e):
            continue
        k += 1
        seen = 0 if lo <= 0 <= hi else (1 if lo > 0 else -1)
        ok += seen == sign
        ev.append(f"{_case(case)} {e:+.3f} [{lo:+.3f}, {hi:+.3f}]"
                  f" ({'as claimed' if seen == sign else 'no effect' if seen == 0 else 'opposite'})")
    v = verdict(ok, k) if k else NT
    if k and k < len(IMPROVISED_EXPECTED) and v == "holds":
        v = "partly"
    s = d.stats
    return v, (f"improvised minus vanilla sync in the mean reward per step over the first "
               f"{EARLY_FRACTION:.0%} of episodes, mean over the three explorations, "
               f"{s['confidence']:.0%} {EFFECT_INTERVAL[s['effect_method']]} interval over seeds "
               "(rule: an effect when the interval excludes 0): "
               + (", ".join(ev) or "no case trained")
               + ("" if k == len(IMPROVISED_EXPECTED)
                  else f"; {len(IMPROVISED_EXPECTED) - k} of the 3 cases not trained"
                  + ("" if "early_reward_per_step" in d.runs
                     else " (or summarised before early_reward_per_step existed)")))


def _vanilla_claim(d):
    if GREEDY_METRIC not in d.runs:
        return NT, "no greedy returns"
    fails, tested, ev = 0, 0, []
    by_case = {}
    for r in d.greedy.to_dict("records"):
        by_case.setdefault(r["case"], []).append(r)
    for case, g in by_case.items():
        f, words = vanilla_fails(g)
        if f is None:
            ev.append(f"{_case(case)}: {words}")
            continue
        tested += 1
        fails += f
        ev.append(f"{_case(case)}: {'fails' if f else 'does not fail'} ({words})")
    return verdict(fails, tested), (
        f"final greedy policy's discounted return (Table II greedy): vanilla fails in {fails} "
        f"of {tested} cases (rule: each vanilla cell DNC or with an interval below the best "
        "RadDQN cell's; overlapping intervals are ties, and a tie is not a failure): "
        + "; ".join(ev))


class Claim(NamedTuple):
    """One claim of the paper's results: its text, the cases it reads ("table": Table II's,
    "all": every trained case), what it reads of the data (runs, t, greedy, early) and its
    rule, a function of the data returning (verdict, evidence)."""
    name: str
    cases: tuple | str
    reads: frozenset
    judge: Callable


_R, _T, _G, _E = frozenset({"runs"}), frozenset({"t"}), frozenset({"runs", "greedy"}), \
    frozenset({"runs", "early"})
#: every claim of the paper's results section, in the comparison's order
CLAIMS = (
    Claim("Case I's path follows the S-E diagonal", ("case1",), _R, _diagonal),
    Claim("Case II avoids the diagonal and goes round the right side", ("case2",), _R,
          _right_side),
    Claim("Restricted and partially restricted exploration beat vanilla in every case", "table",
          _T, _beats),
    Claim("Restricted exploration does not converge in Case IV, partially restricted does",
          ("case4",), _T, _case4),
    Claim("In Case V the trained agent finds both optimal paths", ("case5",), _R, _case5_paths),
    Claim("The V1-V3 paths change with source strength", ("v1", "v2", "v3"), _R, _strength),
    Claim("Training is insensitive to the seed in Case I", ("case1",), _R, _seed_insensitive),
    Claim("RadDQN's reward curves converge faster and with lower moving variance than vanilla "
          "DQN", "all", _R, _faster_claim),
    Claim("Improvised sync gives a steeper early rise in Cases II and III, the opposite in Case V",
          tuple(IMPROVISED_EXPECTED), _E, _improvised),
    Claim("Vanilla DQN fails to converge to the best possible path at the end of training",
          "table", _G, _vanilla_claim),
)


def _targets(paper) -> dict:
    """Each case's best numeric value in the paper's Table II (the convergence-speed target)."""
    if paper is None:
        return {}
    return {case: float(p["paper"].max())
            for case, p in paper[~paper["paper_dnc"]].groupby("case")}


def _prepare(runs: pd.DataFrame, targets: dict, episodes, window: int) -> pd.DataFrame:
    """``runs`` with what the claims read of each run computed once: the episodes to the
    paper's target (:data:`TO_TARGET`, from ``episodes``) and the greedy path parsed."""
    runs = runs.reset_index(drop=True).copy()
    if episodes is not None:
        n = runs_to_target(episodes, targets, window)
        runs[TO_TARGET] = [n.get(tuple(k), math.nan) for k in runs[KEYS].itertuples(index=False)]
    if "greedy_path" in runs and _PATH not in runs:
        runs[_PATH] = [tuple(tuple(c) for c in json.loads(p)) for p in runs["greedy_path"]]
    return runs


def _stats(confidence, resamples, seed, method, greedy_method, effect_method) -> dict:
    """The interval settings the claims read: each statistic's method and the rest of
    table2's keywords."""
    return {"confidence": confidence, "resamples": resamples, "seed": seed, "method": method,
            "greedy_method": greedy_method, "effect_method": effect_method}


def _table(stats, which="method") -> dict:
    """table2's (or early_effects') keywords with the method of ``which`` statistic."""
    return {"confidence": stats["confidence"], "resamples": stats["resamples"],
            "seed": stats["seed"], "method": stats[which]}


def _effect(stats) -> dict:
    return _table(stats, "effect_method")


def claims(runs: pd.DataFrame, t: pd.DataFrame, gts: dict, paper: pd.DataFrame | None = None,
           episodes: pd.DataFrame | None = None, window: int = WINDOW,
           confidence: float = CONFIDENCE, resamples: int = BOOTSTRAP_RESAMPLES,
           seed: int = BOOTSTRAP_SEED, method: str = INTERVAL_METHOD,
           greedy_method: str = GREEDY_METHOD,
           effect_method: str = EFFECT_METHOD) -> list[tuple[str, str, str]]:
    """(claim, verdict, evidence with its rule) for each claim of the paper's results, on all
    the seeds (no stability: :func:`judged_claims`). ``t``: Table II (its cases are the table's
    cases of every claim that reads a table)."""
    targets = _targets(paper)
    d = _Data(_prepare(runs, targets, episodes, window), list(t["case"].unique()), gts, targets,
              window, _stats(confidence, resamples, seed, method, greedy_method, effect_method),
              t=t)
    return [(c.name, *c.judge(d)) for c in CLAIMS]


def _claim_cases(c: Claim, table_cases, have) -> list:
    cases = table_cases if c.cases == "table" else (sorted(have) if c.cases == "all"
                                                    else c.cases)
    return [x for x in cases if x in have]


def _resampled_verdicts(draws: SeedResamples, chosen, table_cases, gts, targets, window,
                        stats) -> dict:
    """claim name -> its verdict on every resample of ``draws``."""
    reads = frozenset().union(*(c.reads for c in chosen))
    B = draws.resamples
    ts = (resampled_table2(draws, MAIN_METRIC, table_cases, **_table(stats)) if "t" in reads
          else None)
    gs = (resampled_table2(draws, GREEDY_METRIC, table_cases, **_table(stats, "greedy_method"))
          if "greedy" in reads and GREEDY_METRIC in draws.base else None)
    early = {}
    if "early" in reads and "early_reward_per_step" in draws.base:
        for case in IMPROVISED_EXPECTED:
            cells = {v: draws.values((case, *v), "early_reward_per_step") for v in EARLY_CELLS}
            if not all(x.shape[1] for x in cells.values()):
                continue
            if draws.only is not None and case not in draws.only:  # not resampled: once
                one = early_effects({v: x[:1] for v, x in cells.items()}, **_effect(stats))
                early[case] = tuple(np.repeat(x, B) for x in one)
            else:
                early[case] = early_effects(cells, **_effect(stats))
    out = {c.name: [] for c in chosen}
    for b in range(B):
        d = _Data(draws.runs(b) if "runs" in reads else draws.base, table_cases, gts, targets,
                  window, stats, t=None if ts is None else ts[b],
                  greedy=None if gs is None else gs[b],
                  early={case: tuple(float(x[b]) for x in e) for case, e in early.items()})
        for c in chosen:
            out[c.name].append(c.judge(d)[0])
    return out


def judged_claims(runs: pd.DataFrame, table_cases, gts: dict, paper: pd.DataFrame | None = None,
                  episodes: pd.DataFrame | None = None, window: int = WINDOW,
                  confidence: float = CONFIDENCE, resamples: int = BOOTSTRAP_RESAMPLES,
                  seed: int = BOOTSTRAP_SEED, method: str = INTERVAL_METHOD,
                  greedy_method: str = GREEDY_METHOD, effect_method: str = EFFECT_METHOD,
                  level: float = STABILITY_LEVEL,
                  stability_resamples: int = STABILITY_RESAMPLES,
                  stability_seed: int = STABILITY_SEED, decide: bool = True) -> list[dict]:
    """Every claim judged on all the seeds and on ``stability_resamples`` resamples of them
    (:class:`raddqn.study.stability.SeedResamples`; Table II recomputed from each resample's runs).
    One dict per claim: claim, verdict (on all seeds), shown (the verdict printed:
    :func:`raddqn.study.stability.shown_verdict`), share (of the resamples that agree), seeds (the
    label of its cells' seed counts), evidence, and for an inconclusive claim with ``decide``
    the seeds that would decide it (:func:`seeds_to_decide`)."""
    targets = _targets(paper)
    runs = _prepare(runs, targets, episodes, window)
    stats = _stats(confidence, resamples, seed, method, greedy_method, effect_method)
    full = _Data(runs, table_cases, gts, targets, window, stats)
    judged = [(c, *c.judge(full)) for c in CLAIMS]
    testable = [c for c, v, _ in judged if v != NT]
    draws = SeedResamples(runs, stability_resamples, stability_seed)
    again = _resampled_verdicts(draws, testable, table_cases, gts, targets, window, stats)
    counts = runs.groupby(["case", "exploration", "sync"]).size()
    out = []
    for c, v, ev in judged:
        cases = _claim_cases(c, table_cases, full.have)
        n = seeds_label(counts[counts.index.get_level_values(0).isin(cases)])
        share = (float(np.mean([x == v for x in again[c.name]])) if c.name in again
                 else math.nan)
        row = {"claim": c.name, "verdict": v, "share": share, "seeds": n, "evidence": ev,
               "shown": shown_verdict(v, share, n, level) if c.name in again else v,
               "cases": cases, "decide": None}
        if decide and row["shown"] != v:
            row["decide"] = seeds_to_decide(c, runs, cases, table_cases, gts, targets, window,
                                            stats, level, stability_seed)
        out.append(row)
    return out


def seeds_to_decide(c: Claim, runs: pd.DataFrame, cases, table_cases, gts, targets, window,
                    stats, level: float = STABILITY_LEVEL, seed: int = STABILITY_SEED) -> dict:
    """How many seeds per cell would decide claim ``c``, from the measured spread: each cell's
    measured seeds taken as its population, m seeds drawn per cell of the deciding cases (those
    of ``cases`` whose own resampling alone moves the verdict below ``level``; all of ``cases``
    when none does alone), for m in :data:`raddqn.study.defaults.DECIDE_SEEDS`; the smallest m at which
    one verdict reaches ``level`` of :data:`raddqn.study.defaults.DECIDE_RESAMPLES` resamples. Returns
    {seeds (None: not within DECIDE_SEEDS), cases, verdict, share, runs (the extra runs)}."""
    v0 = c.judge(_Data(runs, table_cases, gts, targets, window, stats))[0]
    deciding = []
    for case in cases:
        draws = SeedResamples(runs, DECIDE_RESAMPLES, seed, only={case})
        again = _resampled_verdicts(draws, [c], table_cases, gts, targets, window, stats)[c.name]
        if np.mean([x == v0 for x in again]) < level:
            deciding.append(case)
    deciding = deciding or list(cases)
    counts = runs.groupby(["case", "exploration", "sync"]).size()
    have = counts[counts.index.get_level_values(0).isin(deciding)]
    for m in DECIDE_SEEDS:
        if m <= have.max():
            continue
        draws = SeedResamples(runs, DECIDE_RESAMPLES, seed, size={x: m for x in deciding})
        again = _resampled_verdicts(draws, [c], table_cases, gts, targets, window, stats)[c.name]
        top, k = Counter(again).most_common(1)[0]
        if k / len(again) >= level:
            return {"seeds": m, "cases": deciding, "verdict": top, "share": k / len(again),
                    "runs": int((m - have).clip(lower=0).sum())}
    return {"seeds": None, "cases": deciding, "verdict": None, "share": math.nan,
            "runs": int((DECIDE_SEEDS[-1] - have).clip(lower=0).sum())}


# -------------------------------------------------------------------------- the document --
def _v_table(runs: pd.DataFrame, vs: list[str], confidence, resamples, seed,
             method) -> list[str]:
    t = table2(runs, MAIN_METRIC, vs, confidence, resamples, seed, method)
    L = ["| case | " + " | ".join(_label(v) for v in VARIANTS) + " |",
         "|---" * (len(VARIANTS) + 1) + "|"]
    for case in vs:
        cells = []
        for v in VARIANTS:
            r = _cell(t, case, v)
            sel = runs[(runs["case"] == case) & (runs["exploration"] == v[0])
                       & (runs["sync"] == v[1])]
            reach = f"{int(sel['greedy_won'].astype(bool).sum())}/{len(sel)} reach E"
            num = f"{fmt(r['mean'])} [{fmt(r['ci_low'])}, {fmt(r['ci_high'])}]"
            cells.append(f"{'DNC (' + num + ')' if r['dnc'] else num}, {reach}")
        L.append(f"| {_case(case)} | " + " | ".join(cells) + " |")
    return L


def paper_comparison(runs: pd.DataFrame, t: pd.DataFrame, paper: pd.DataFrame, gts: dict,
                     confidence: float = CONFIDENCE, episodes: pd.DataFrame | None = None,
                     window: int = WINDOW, screened=(), resamples: int = BOOTSTRAP_RESAMPLES,
                     seed: int = BOOTSTRAP_SEED, method: str = INTERVAL_METHOD,
                     greedy_method: str = GREEDY_METHOD, effect_method: str = EFFECT_METHOD,
                     level: float = STABILITY_LEVEL,
                     stability_resamples: int = STABILITY_RESAMPLES,
                     stability_seed: int = STABILITY_SEED,
                     scaling: pd.DataFrame | None = None) -> str:
    """The Markdown text of ``results/paper_comparison.md``. ``screened``: the cases whose
    layout was chosen by a training screen (their agreement is said not to be evidence). The
    claims' verdicts come with their stability over ``stability_resamples`` resamples of the
    seeds (:func:`judged_claims`). ``scaling``: the ground truth's timings
    (:func:`raddqn.study.scaling.measure`), which judge the introduction's claim of an
    exponential cost (:func:`raddqn.study.scaling.exponential_claim`), a row of its own."""
    screened = [c for c in t["case"].unique() if c in set(screened)]
    L = _intro(confidence, method, screened)
    L += ["## Table II, case by case", ""]
    summary = []
    for case in t["case"].unique():
        if not len(paper[paper["case"] == case]):
            continue
        lines, row = _table2_case(case, t, paper, confidence, screened)
        L += lines
        summary.append(row)
    if summary:
        L += _table2_summary(summary, screened)
    vs = [v for v in ("v1", "v2", "v3") if v in set(runs["case"])]
    if vs:
        L += ["## V1-V3 (the paper prints no Table II row)", "",
              f"Mean reward per step over training [{confidence:.0%} {INTERVAL_NAMES[method]} "
              "interval], "
              "DNC as in Table II, and how many seeds' final greedy paths reach E.", ""]
        L += _v_table(runs, vs, confidence, resamples, seed, method) + [""]
    judged = judged_claims(runs, list(t["case"].unique()), gts, paper, episodes, window,
                           confidence, resamples, seed, method, greedy_method, effect_method,
                           level, stability_resamples, stability_seed)
    L += ["## The paper's claims", "", _stability_rule(level, stability_resamples), "",
          "| claim | verdict | stability | evidence and rule |", "|---|---|---|---|"]
    L += [f"| {r['claim']} | **{r['shown']}** | {_stability_words(r, stability_resamples)} | "
          + (f"on all seeds: {r['verdict']}; " if r["shown"] != r["verdict"] else "")
          + f"{r['evidence']} |" for r in judged]
    if scaling is not None:
        verdict, evidence = exponential_claim(scaling)
        machine = scaling["machine"].iloc[0] if "machine" in scaling and len(scaling) else "?"
        L.append(f"| {SCALING_CLAIM} | **{verdict}** | not a training claim: no seeds to "
                 f"resample; one machine's timings ({machine}) | {evidence} |")
    L += _ground_truths(runs, gts)
    return "\n".join(L) + "\n"


def _intro(confidence: float, method: str, screened: list) -> list[str]:
    """The comparison's opening: what Table II's metric is, and which cases were screened."""
    L = ["# RadDQN: the paper against this reproduction", "",
         "Table II metric: mean over training episodes of the reward per step (see "
         "`table2.md`, beside this file); ours is the mean over seeds with its "
         f"{confidence:.0%} {INTERVAL_NAMES[method]} interval. Two of our cells differ only when their "
         "intervals do not overlap (otherwise they tie); a DNC cell is neither a win nor a "
         "loss.", ""]
    if screened:
        names = ", ".join(_case(c) for c in screened)
        L += [f"**Chosen to agree.** The layouts of {names} are not in the paper's text; ours "
              "were chosen among layouts that fit its description by a training screen for "
              "agreeing with its Table II. Agreement in these cases shows that the trainer can "
              "produce the paper's behaviour on such a layout; it is not independent evidence "
              "for the paper's claims.", ""]
    return L


def _table2_case(case, t: pd.DataFrame, paper: pd.DataFrame, confidence: float,
                 screened: list) -> tuple[list[str], tuple]:
    """One case's Table II against the paper's: its lines, and its row of the summary
    (case, inside, numeric cells, same sign, paper's numeric cells, tau, best agrees, DNC
    agrees)."""
    p = paper[paper["case"] == case]
    L = [f"### {_case(case)}" + (" (layout chosen by a training screen)"
                                 if case in screened else ""), "",
         "| variant | paper | ours | paper in our CI | DNC paper | DNC ours | same sign |",
         "|---|---|---|---|---|---|---|"]
    pv, ov, signs, dnc_agree, inside, n_num = [], [], 0, 0, 0, 0
    for v in VARIANTS:
        r = _cell(t, case, v)
        q = p[(p["exploration"] == v[0]) & (p["sync"] == v[1])].iloc[0]
        same = (not q["paper_dnc"] and not math.isnan(r["mean"])
                and np.sign(q["paper"]) == np.sign(r["mean"]))
        signs += bool(same)
        dnc_agree += bool(q["paper_dnc"]) == bool(r["dnc"])
        pin = paper_in_ci(q, r)
        inside += bool(pin)
        n_num += pin is not None
        pv.append(-math.inf if q["paper_dnc"] else q["paper"])
        ov.append(-math.inf if r["dnc"] else r["mean"])
        L.append(f"| {_label(v)} | {q['value']} | {fmt(r['mean'])} "
                 f"[{fmt(r['ci_low'])}, {fmt(r['ci_high'])}] | "
                 f"{'n/a' if pin is None else ('yes' if pin else 'no')} | "
                 f"{'yes' if q['paper_dnc'] else 'no'} | {'yes' if r['dnc'] else 'no'} | "
                 f"{'yes' if same else ('n/a' if q['paper_dnc'] else 'no')} |")
    big = 1e9
    tau = kendall_tau([x if x > -math.inf else -big for x in pv],
                      [x if x > -math.inf else -big for x in ov])
    # the paper prints no intervals: its best are its equal largest values
    best_p = [v for v, x in zip(VARIANTS, pv, strict=True) if x == max(pv) > -math.inf]
    best_o = best_variants(t[t["case"] == case])
    agree = bool(set(best_p) & set(best_o))
    n_paper = int(sum(x > -math.inf for x in pv))
    tied = " (tied: intervals overlap)" if len(best_o) > 1 else ""
    L += ["", f"Paper inside our {confidence:.0%} interval in {inside} of {n_num} numeric "
          f"cells; same sign in {signs} of {n_paper}; Kendall tau of the rankings (DNC "
          f"ranked last) {fmt(tau)}; best variant: paper "
          f"{', '.join(map(_label, best_p)) or 'none (all DNC)'}, ours "
          f"{', '.join(map(_label, best_o)) or 'none (all DNC)'}{tied} "
          f"({'agree' if agree else 'differ'}); DNC agrees in {dnc_agree} of 6.", ""]
    return L, (case, inside, n_num, signs, n_paper, tau, agree, dnc_agree)


def _table2_summary(summary: list[tuple], screened: list) -> list[str]:
    """The summary over cases of :func:`_table2_case`'s rows."""
    L = ["### Summary", "",
         "| case | paper in our CI | same sign | Kendall tau | best agrees | DNC agrees |",
         "|---|---|---|---|---|---|"]
    L += [f"| {_case(c)}{' (screened)' if c in screened else ''} | {i}/{m} | {s}/{n} | "
          f"{fmt(tau)} | {'yes' if b else 'no'} | {d}/6 |"
          for c, i, m, s, n, tau, b, d in summary]
    tot_i, tot_m = sum(x[1] for x in summary), sum(x[2] for x in summary)
    L += ["", f"The paper's value lies inside our interval in {tot_i} of {tot_m} numeric "
          "cells; in the others it lies outside, however close the numbers look.", ""]
    return L


def _ground_truths(runs: pd.DataFrame, gts: dict) -> list[str]:
    """Dijkstra against the certified optimum, and where the best trained greedy path lies."""
    L = ["", "## Ground truths: Dijkstra against the certified optimum of the agent's objective",
         "", "The agent maximises its discounted return (gamma 0.9); the paper's ground truth "
         "minimises exposure. Both are paths that reach E. Trained greedy: the variant whose "
         "greedy paths that reach E have the highest mean discounted return (with how many of "
         "its seeds reach E). Position: where that mean lies between the Dijkstra path (0) and "
         "the optimum (1).", "",
         "| case | Dijkstra steps | Dijkstra exposure | Dijkstra disc. return | optimum steps | "
         "optimum disc. return | certified | trained greedy (best variant) | position |",
         "|---|---|---|---|---|---|---|---|---|"]
    for case in sorted(gts, key=lambda c: list(CASE_LABELS).index(c) if c in CASE_LABELS else 99):
        g = gts[case]
        dj, op = g["dijkstra"], g["optimum"]
        c = runs[runs["case"] == case]
        won = c[c["greedy_won"].astype(bool)]
        if not len(c):
            trained, pos = "not trained", "n/a"
        elif not len(won):
            trained, pos = f"no greedy path reaches E ({len(c)} runs)", "n/a"
        else:
            means = won.groupby(["exploration", "sync"])["greedy_discounted_return"].mean()
            (be, bs), best = means.idxmax(), means.max()
            gap = op["discounted_return"] - dj["discounted_return"]
            pos = fmt((best - dj["discounted_return"]) / gap) if abs(gap) > 1e-9 else "(same)"
            n_of = int(((c["exploration"] == be) & (c["sync"] == bs)).sum())
            n_won = int(((won["exploration"] == be) & (won["sync"] == bs)).sum())
            trained = f"{fmt(best, 3)} ({_label((be, bs))}; {n_won} of {n_of} reach E)"
        L.append(f"| {_case(case)} | {dj['steps']} | {fmt(dj['exposure'], 3)} | "
                 f"{fmt(dj['discounted_return'], 3)} | {op['steps']} | "
                 f"{fmt(op['discounted_return'], 3)} | {'yes' if op['certified'] else 'no'} | "
                 f"{trained} | {pos} |")
    return L


def _stability_rule(level, resamples) -> str:
    return (f"Stability: each verdict judged again on {resamples} resamples of the seeds (each "
            "cell's seeds drawn again with replacement, Table II and the effects recomputed), "
            "and the share of them that gives the verdict of all the seeds. Below "
            f"{level:.0%} the verdict reads \"inconclusive with N seeds\" (N the seeds per "
            "cell) and its evidence keeps the verdict of all the seeds; the seeds per cell that "
            "would decide it are estimated from the measured spread (each cell's seeds taken as "
            "its population, m seeds drawn per cell of the cases that move the verdict, for m "
            f"in {', '.join(map(str, DECIDE_SEEDS))}: the smallest m at which one verdict "
            f"reaches {level:.0%} of {DECIDE_RESAMPLES} resamples), with the extra runs they "
            f"cost (about {RUN_CORE_SECONDS} s of one core a run).")


def _stability_words(r: dict, resamples: int) -> str:
    if math.isnan(r["share"]):
        return "n/a"
    words = f"{r['share']:.0%} of {resamples} resamples agree"
    dec = r.get("decide")
    if dec is None:
        return words
    names = ", ".join(_case(c) for c in dec["cases"])
    if dec["seeds"] is None:
        return (f"{words}; not decided by {DECIDE_SEEDS[-1]} seeds per cell of {names} "
                f"({dec['runs']} more runs)")
    minutes = dec["runs"] * RUN_CORE_SECONDS / 2 / 60
    cost = "affordable" if dec["runs"] <= EXTRA_RUNS_BUDGET else "beyond the study's budget"
    return (f"{words}; about {dec['seeds']} seeds per cell of {names} would decide it "
            f"({dec['share']:.0%} then give {dec['verdict']}): {dec['runs']} more runs, about "
            f"{minutes:.0f} min on 2 cores ({cost})")


def paper_check(t: pd.DataFrame, paper: pd.DataFrame, tolerance: float) -> tuple[str, int]:
    """(text table, number of cells outside tolerance) of Table II against the paper's."""
    lines = [f"{'case':<8}{'variant':<20}{'paper':>8}{'ours':>9}{'|diff|':>8}  verdict"]
    bad = 0
    for _, q in paper.iterrows():
        r = _cell(t, q["case"], (q["exploration"], q["sync"]))
        if r is None:
            continue
        if q["paper_dnc"] or r["dnc"]:
            ok = bool(q["paper_dnc"]) == bool(r["dnc"])
            diff = "-"
        else:
            d = abs(r["mean"] - q["paper"])
            ok, diff = d <= tolerance, f"{d:.3f}"
        bad += not ok
        ours = "DNC" if r["dnc"] else fmt(r["mean"], 3)
        lines.append(f"{q['case']:<8}{_label((q['exploration'], q['sync'])):<20}"
                     f"{q['value']:>8}{ours:>9}{diff:>8}  {'agrees' if ok else 'differs'}")
    n = len(lines) - 1
    lines.append(f"{n - bad} of {n} cells agree with the paper (tolerance {tolerance} on the "
                 "reward per step; DNC must match DNC)")
    return "\n".join(lines) + "\n", bad
