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

import numpy as np
import pandas as pd

from ..agent.hyper import VARIANTS, variant_label
from .defaults import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, CONFIDENCE, EARLY_FRACTION, NEAR, WINDOW
from .metrics import frechet
from .stats import kendall_tau, moving_average
from .tables import CASE_LABELS, best_variants, cis_overlap, fmt, table2

__all__ = ["paper_comparison", "paper_check", "claims", "verdict", "paper_in_ci", "compare_cells",
           "beats_vanilla", "episodes_to_target", "faster_to_target", "improvised_early_effect",
           "vanilla_fails", "tied_paths_found", "paths_change"]

RADDQN = ("restricted", "partial")
NT = "not testable"
#: the paper's claim about improvised sync: a steeper early rise in these cases, the opposite
#: in Case V (section III-B)
IMPROVISED_EXPECTED = {"case2": 1, "case3": 1, "case5": -1}
PATH_CHANGE = 1.0  #: V1-V3: two paths differ when their Fréchet distance exceeds this (cells)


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
    return [tuple(tuple(c) for c in json.loads(p)) for p in sel["greedy_path"]]


def _cell(t, case, v):
    r = t[(t["case"] == case) & (t["exploration"] == v[0]) & (t["sync"] == v[1])]
    return r.iloc[0] if len(r) else None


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
    for case in t["case"].unique():
        for s in ("vanilla", "improvised"):
            base = _cell(t, case, ("vanilla", s))
            for e in RADDQN:
                r = _cell(t, case, (e, s))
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


def faster_to_target(episodes: pd.DataFrame, case: str, target: float, window: int) -> dict:
    """Per exploration group (RadDQN, vanilla) of ``case``: the median over runs of
    :func:`episodes_to_target` and how many runs reach the target. RadDQN is faster when its
    median is lower (a group whose median never reaches it is slowest)."""
    ep = episodes[episodes["case"] == case]
    res = {}
    for name, explorations in (("raddqn", RADDQN), ("vanilla", ("vanilla",))):
        sel = ep[ep["exploration"].isin(explorations)]
        n = [episodes_to_target(g.sort_values("episode")["return_per_step"].to_numpy(), target,
                                window)
             for _, g in sel.groupby(["exploration", "sync", "seed"])]
        res[name] = {"median": float(np.median(n)) if n else math.nan,
                     "reached": int(np.isfinite(n).sum()), "runs": len(n)}
    r, v = res["raddqn"]["median"], res["vanilla"]["median"]
    res["faster"] = bool(res["raddqn"]["runs"] and res["vanilla"]["runs"] and r < v)
    return res


def improvised_early_effect(runs: pd.DataFrame, case: str, confidence: float = CONFIDENCE,
                            resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED):
    """Improvised minus vanilla sync on the early rise (``early_reward_per_step``, the mean
    reward per step over the first :data:`~raddqn.study.defaults.EARLY_FRACTION` of episodes): the mean
    over the three explorations of the difference of seed means, with a percentile-bootstrap
    interval (seeds resampled within each of the six cells). ``(nan, nan, nan)`` without runs."""
    if "early_reward_per_step" not in runs:
        return math.nan, math.nan, math.nan
    c = runs[runs["case"] == case]
    cells = {(e, s): c.loc[(c["exploration"] == e) & (c["sync"] == s),
                           "early_reward_per_step"].to_numpy(dtype=float)
             for e in ("vanilla", "restricted", "partial") for s in ("vanilla", "improvised")}
    if not c.size or any(len(v) == 0 for v in cells.values()):
        return math.nan, math.nan, math.nan

    def effect(means):
        return float(np.mean([means[(e, "improvised")] - means[(e, "vanilla")]
                              for e in ("vanilla", "restricted", "partial")]))

    d = effect({k: v.mean() for k, v in cells.items()})
    rng = np.random.default_rng(seed)
    boot = np.zeros(resamples)
    for k, v in cells.items():
        m = v[rng.integers(0, len(v), size=(resamples, len(v)))].mean(1)
        boot += (1 if k[1] == "improvised" else -1) * m / 3
    a = (1 - confidence) / 2
    lo, hi = np.quantile(boot, [a, 1 - a])
    return d, float(lo), float(hi)


def vanilla_fails(g: pd.DataFrame) -> tuple[bool | None, str]:
    """The paper's "vanilla DQN failed to converge to the best possible path", on one case's
    Table II of the final greedy policy's discounted return: vanilla fails when each of its
    cells is DNC or lies below (interval below, no overlap) the best RadDQN cell. None when no
    RadDQN cell is numeric (nothing to compare with)."""
    rad = [r for _, r in g.iterrows() if r["exploration"] in RADDQN and not r["dnc"]
           and not math.isnan(r["mean"])]
    if not rad:
        return None, "every RadDQN cell DNC"
    best = max(rad, key=lambda r: r["mean"])
    van = [r for _, r in g.iterrows() if r["exploration"] == "vanilla"]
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
        d = frechet(modal[a], modal[b])
        diff += d > threshold
        ev.append(f"{a}-{b} {d:.2f}")
    return diff, len(pairs), "; ".join(ev)


# ---------------------------------------------------------------------------- the claims --
def claims(runs: pd.DataFrame, t: pd.DataFrame, gts: dict, paper: pd.DataFrame | None = None,
           episodes: pd.DataFrame | None = None, window: int = WINDOW,
           confidence: float = CONFIDENCE, resamples: int = BOOTSTRAP_RESAMPLES,
           seed: int = BOOTSTRAP_SEED) -> list[tuple[str, str, str]]:
    """(claim, verdict, evidence with its rule) for each claim of the paper's results."""
    out = []
    have = set(runs["case"])
    rad = runs[runs["exploration"].isin(RADDQN)]

    c = "Case I's path follows the S-E diagonal"
    if "case1" in have:
        sel = rad[rad["case"] == "case1"]
        near = int((sel["greedy_frechet"] <= NEAR).sum())
        out.append((c, "holds" if near > len(sel) / 2 else ("partly" if near else "does not hold"),
                    f"{near} of {len(sel)} RadDQN greedy paths lie within Fréchet distance "
                    f"{NEAR:g} of the Dijkstra path, which is the anti-diagonal (rule: holds for "
                    "a majority)"))
    else:
        out.append((c, NT, "case1 not trained"))

    c = "Case II avoids the diagonal and goes round the right side"
    if "case2" in have and "case2" in gts:
        sel = rad[(rad["case"] == "case2") & rad["greedy_won"].astype(bool)]
        n = int(gts["case2"].get("grid_size", 10))

        def right(path):
            s = np.array([x + y - (n - 1) for x, y in path])
            return s.max() >= 2 and s.mean() > 0

        k = sum(right(p) for p in _paths(sel))
        gt_right = right([tuple(p) for p in gts["case2"]["dijkstra"]["path"]])
        out.append((c, "holds" if k > len(sel) / 2 else ("partly" if k else "does not hold"),
                    f"{k} of {len(sel)} winning RadDQN greedy paths leave the diagonal by 2 or "
                    f"more cells on the side x + y > {n - 1} (the Dijkstra path does"
                    f"{'' if gt_right else ' not'}; rule: holds for a majority)"))
    else:
        out.append((c, NT, "case2 not trained"))

    c = "Restricted and partially restricted exploration beat vanilla in every case"
    b = beats_vanilla(t)
    n_num = b["higher"] + b["tie"] + b["lower"]
    out.append((c, verdict(b["higher"], n_num),
                f"Table II, each RadDQN cell against the vanilla cell of its sync: higher in "
                f"{b['higher']} of {n_num} numeric comparisons, tied (intervals overlap) in "
                f"{b['tie']}, lower in {b['lower']}; {b['dnc']} comparisons with a DNC cell not "
                "counted" + (f"; not higher: {', '.join(b['not_won'])}" if b["not_won"] else "")))

    c = "Restricted exploration does not converge in Case IV, partially restricted does"
    if "case4" in set(t["case"]):
        r_dnc = [bool(_cell(t, "case4", ("restricted", s))["dnc"]) for s in ("vanilla", "improvised")]
        p_ok = [not bool(_cell(t, "case4", ("partial", s))["dnc"]) for s in ("vanilla", "improvised")]
        out.append((c, verdict(sum(r_dnc) + sum(p_ok), 4),
                    f"restricted DNC with S_v / S_improv: {r_dnc[0]} / {r_dnc[1]}; partial "
                    f"converged: {p_ok[0]} / {p_ok[1]}"))
    else:
        out.append((c, NT, "case4 not in Table II"))

    c = "In Case V the trained agent finds both optimal paths"
    if "case5" in have and len(gts.get("case5", {}).get("dijkstra", {}).get("paths", [])) > 1:
        ties = gts["case5"]["dijkstra"]["paths"]
        sel = rad[rad["case"] == "case5"]
        k, shares = tied_paths_found(sel, ties)
        out.append((c, verdict(k, len(ties)),
                    f"{k} of the {len(ties)} tied Dijkstra paths are the final greedy path of a "
                    f"RadDQN run ({len(sel)} runs); share of their last 10 % of training "
                    f"episodes within Fréchet distance {NEAR:g} of each path: "
                    + ", ".join(f"path {i} {s:.0%}" for i, s in enumerate(shares, start=1))))
    else:
        out.append((c, NT, "case5 not trained (or its Dijkstra paths do not tie)"))

    c = "The V1-V3 paths change with source strength"
    vs = [v for v in ("v1", "v2", "v3") if v in have]
    if len(vs) >= 2:
        modal = {}
        for v in vs:
            cnt = Counter(_paths(rad[(rad["case"] == v) & rad["greedy_won"].astype(bool)]))
            modal[v] = [list(p) for p in cnt.most_common(1)[0][0]] if cnt else None
        k, n, ev = paths_change(modal)
        out.append((c, verdict(k, n),
                    f"most frequent winning RadDQN greedy path per case, Fréchet distance of "
                    f"each pair (differ: above {PATH_CHANGE:g} cell): {ev}"))
    else:
        out.append((c, NT, "v1-v3 not trained"))

    c = "Training is insensitive to the seed in Case I"
    if "case1" in have:
        sel = rad[rad["case"] == "case1"]
        g = sel.groupby(["exploration", "sync"])["mean_reward_per_step"]
        cv = (g.std() / g.mean().abs()).max()
        same = sel.groupby(["exploration", "sync"])["greedy_path"].nunique().max()
        v = "holds" if cv < 0.1 else ("partly" if cv < 0.25 else "does not hold")
        out.append((c, v, f"largest coefficient of variation over seeds of the Table II metric "
                    f"among the RadDQN variants {cv:.3f} (rule: holds below 0.1, partly below "
                    f"0.25); at most {same} distinct greedy paths over the seeds of a variant"))
    else:
        out.append((c, NT, "case1 not trained"))

    c = ("RadDQN's reward curves converge faster and with lower moving variance than vanilla "
         "DQN")
    targets = {}
    if paper is not None:
        for case, p in paper[~paper["paper_dnc"]].groupby("case"):
            targets[case] = float(p["paper"].max())
    fast = low = n = n_sd = 0
    ev = []
    for case in sorted(have):
        cr = runs[runs["case"] == case]
        r, v = cr[cr["exploration"].isin(RADDQN)], cr[cr["exploration"] == "vanilla"]
        if not len(r) or not len(v):
            continue
        n_sd += 1
        lo = r["moving_sd_late"].median() < v["moving_sd_late"].median()
        if episodes is not None and case in targets:
            f = faster_to_target(episodes, case, targets[case], window)
            n += 1
            fast += f["faster"]
            ev.append(f"{_case(case)}: to {targets[case]:g}, median "
                      f"{fmt(f['raddqn']['median'], 0)} vs {fmt(f['vanilla']['median'], 0)} "
                      f"episodes ({f['raddqn']['reached']}/{f['raddqn']['runs']} vs "
                      f"{f['vanilla']['reached']}/{f['vanilla']['runs']} runs reach it)")
        low += lo
        ev.append(f"{_case(case)}: late moving sd {r['moving_sd_late'].median():.3f} vs "
                  f"{v['moving_sd_late'].median():.3f}")
    out.append((c, verdict(fast + low, n + n_sd) if n + n_sd else NT,
                f"faster in {fast} of {n} cases with a paper value (rule: the median over runs "
                f"of the first episode at which the moving average over {window} episodes of "
                "the reward per step reaches the case's best numeric value in the paper's "
                "Table II, never = infinitely late; RadDQN faster when its median is lower); "
                f"lower median late moving sd in {low} of {n_sd} cases: " + "; ".join(ev)))

    c = "Improvised sync gives a steeper early rise in Cases II and III, the opposite in Case V"
    ok, k, ev = 0, 0, []
    for case, sign in IMPROVISED_EXPECTED.items():
        d, lo, hi = improvised_early_effect(runs, case, confidence, resamples, seed)
        if math.isnan(d):
            continue
        k += 1
        seen = 0 if lo <= 0 <= hi else (1 if lo > 0 else -1)
        ok += seen == sign
        ev.append(f"{_case(case)} {d:+.3f} [{lo:+.3f}, {hi:+.3f}]"
                  f" ({'as claimed' if seen == sign else 'no effect' if seen == 0 else 'opposite'})")
    v = verdict(ok, k) if k else NT
    if k and k < len(IMPROVISED_EXPECTED) and v == "holds":
        v = "partly"
    out.append((c, v, f"improvised minus vanilla sync in the mean reward per step over the first "
                f"{EARLY_FRACTION:.0%} of episodes, mean over the three explorations, "
                f"{confidence:.0%} bootstrap interval over seeds (rule: an effect when the "
                "interval excludes 0): " + (", ".join(ev) or "no case trained")
                + ("" if k == len(IMPROVISED_EXPECTED)
                   else f"; {len(IMPROVISED_EXPECTED) - k} of the 3 cases not trained"
                   + ("" if "early_reward_per_step" in runs
                      else " (or summarised before early_reward_per_step existed)"))))

    c = "Vanilla DQN fails to converge to the best possible path at the end of training"
    if "greedy_discounted_return" in runs:
        tg = table2(runs, "greedy_discounted_return", list(t["case"].unique()), confidence,
                    resamples, seed)
        fails, tested, ev = 0, 0, []
        for case, g in tg.groupby("case", sort=False):
            f, words = vanilla_fails(g)
            if f is None:
                ev.append(f"{_case(case)}: {words}")
                continue
            tested += 1
            fails += f
            ev.append(f"{_case(case)}: {'fails' if f else 'does not fail'} ({words})")
        out.append((c, verdict(fails, tested),
                    f"final greedy policy's discounted return (Table II greedy): vanilla fails "
                    f"in {fails} of {tested} cases (rule: each vanilla cell DNC or with an "
                    "interval below the best RadDQN cell's; overlapping intervals are ties, and "
                    "a tie is not a failure): " + "; ".join(ev)))
    else:
        out.append((c, NT, "no greedy returns"))
    return out


# -------------------------------------------------------------------------- the document --
def _v_table(runs: pd.DataFrame, vs: list[str], confidence, resamples, seed) -> list[str]:
    t = table2(runs, "mean_reward_per_step", vs, confidence, resamples, seed)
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
                     seed: int = BOOTSTRAP_SEED) -> str:
    """The Markdown text of ``results/paper_comparison.md``. ``screened``: the cases whose
    layout was chosen by a training screen (their agreement is said not to be evidence)."""
    screened = [c for c in t["case"].unique() if c in set(screened)]
    L = ["# RadDQN: the paper against this reproduction", "",
         "Table II metric: mean over training episodes of the reward per step (see "
         "`table2.md`, beside this file); ours is the mean over seeds with its "
         f"{confidence:.0%} bootstrap interval. Two of our cells differ only when their "
         "intervals do not overlap (otherwise they tie); a DNC cell is neither a win nor a "
         "loss.", ""]
    if screened:
        names = ", ".join(_case(c) for c in screened)
        L += [f"**Chosen to agree.** The layouts of {names} are not in the paper's text; ours "
              "were chosen among layouts that fit its description by a training screen for "
              "agreeing with its Table II. Agreement in these cases shows that the trainer can "
              "produce the paper's behaviour on such a layout; it is not independent evidence "
              "for the paper's claims.", ""]
    L += ["## Table II, case by case", ""]
    summary = []
    for case in t["case"].unique():
        p = paper[paper["case"] == case]
        if not len(p):
            continue
        L += [f"### {_case(case)}" + (" (layout chosen by a training screen)"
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
        summary.append((case, inside, n_num, signs, n_paper, tau, agree, dnc_agree))
    if summary:
        L += ["### Summary", "",
              "| case | paper in our CI | same sign | Kendall tau | best agrees | DNC agrees |",
              "|---|---|---|---|---|---|"]
        L += [f"| {_case(c)}{' (screened)' if c in screened else ''} | {i}/{m} | {s}/{n} | "
              f"{fmt(tau)} | {'yes' if b else 'no'} | {d}/6 |"
              for c, i, m, s, n, tau, b, d in summary]
        tot_i, tot_m = sum(x[1] for x in summary), sum(x[2] for x in summary)
        L += ["", f"The paper's value lies inside our interval in {tot_i} of {tot_m} numeric "
              "cells; in the others it lies outside, however close the numbers look.", ""]
    vs = [v for v in ("v1", "v2", "v3") if v in set(runs["case"])]
    if vs:
        L += ["## V1-V3 (the paper prints no Table II row)", "",
              "Mean reward per step over training [" f"{confidence:.0%} bootstrap interval], "
              "DNC as in Table II, and how many seeds' final greedy paths reach E.", ""]
        L += _v_table(runs, vs, confidence, resamples, seed) + [""]
    L += ["## The paper's claims", "", "| claim | verdict | evidence and rule |", "|---|---|---|"]
    L += [f"| {c} | **{v}** | {e} |"
          for c, v, e in claims(runs, t, gts, paper, episodes, window, confidence, resamples,
                                seed)]
    L += ["", "## Ground truths: Dijkstra against the certified optimum of the agent's objective",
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
    return "\n".join(L) + "\n"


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
