"""The paper against our reproduction: Table II side by side, and each results claim judged.

:func:`paper_comparison` writes ``results/paper_comparison.md``; :func:`paper_check` is the
``paper_check`` target's table of Table II cells within a tolerance of the paper's. Verdicts are
"holds", "partly", "does not hold" or "not testable" (a case the grid did not train), each with
the number behind it. RadDQN means the restricted and partially restricted explorations.
"""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pandas as pd

from .hyper import VARIANTS, variant_label
from .metrics import frechet
from .stats import kendall_tau
from .tables import CASE_LABELS

__all__ = ["paper_comparison", "paper_check", "claims"]

RADDQN = ("restricted", "partial")
EFFECT = 0.01  #: smallest Table II difference (reward per step) counted as an effect
NT = "not testable"


def _label(v):
    return variant_label(v)


def _verdict(k: int, n: int) -> str:
    if n == 0:
        return NT
    return "holds" if k == n else ("partly" if k > 0 else "does not hold")


def _paths(sel: pd.DataFrame) -> list[list[tuple[int, int]]]:
    return [[tuple(c) for c in json.loads(p)] for p in sel["greedy_path"]]


def _cell(t, case, v):
    r = t[(t["case"] == case) & (t["exploration"] == v[0]) & (t["sync"] == v[1])]
    return r.iloc[0] if len(r) else None


def claims(runs: pd.DataFrame, t: pd.DataFrame, gts: dict) -> list[tuple[str, str, str]]:
    """(claim, verdict, evidence) for each claim of the paper's results section."""
    out = []
    have = set(runs["case"])
    rad = runs[runs["exploration"].isin(RADDQN)]

    # Case I follows the S-E diagonal
    if "case1" in have:
        sel = rad[rad["case"] == "case1"]
        near = int((sel["greedy_frechet"] <= 1.0).sum())
        out.append(("Case I's path follows the S-E diagonal",
                    "holds" if near > len(sel) / 2 else ("partly" if near else "does not hold"),
                    f"{near} of {len(sel)} RadDQN greedy paths lie within Fréchet distance 1 "
                    "of the Dijkstra path, which is the anti-diagonal"))
    else:
        out.append(("Case I's path follows the S-E diagonal", NT, "case1 not trained"))

    # Case II avoids the diagonal, round the right side (x + y > N - 1)
    if "case2" in have:
        sel = rad[(rad["case"] == "case2") & rad["greedy_won"]]
        n = int(gts["case2"].get("grid_size", 10))

        def right(path):
            s = np.array([x + y - (n - 1) for x, y in path])
            return s.max() >= 2 and s.mean() > 0

        k = sum(right(p) for p in _paths(sel))
        gt_right = right([tuple(c) for c in gts["case2"]["dijkstra"]["path"]])
        out.append(("Case II avoids the diagonal and goes round the right side",
                    "holds" if k > len(sel) / 2 else ("partly" if k else "does not hold"),
                    f"{k} of {len(sel)} winning RadDQN greedy paths leave the diagonal by 2 or "
                    f"more cells on the side x + y > {n - 1} (the Dijkstra path does"
                    f"{'' if gt_right else ' not'})"))
    else:
        out.append(("Case II avoids the diagonal and goes round the right side", NT,
                    "case2 not trained"))

    # restricted and partial beat vanilla in every case
    wins, total, worst = 0, 0, []
    for case in t["case"].unique():
        for s in ("vanilla", "improvised"):
            base = _cell(t, case, ("vanilla", s))
            for e in RADDQN:
                r = _cell(t, case, (e, s))
                if base is None or r is None:
                    continue
                total += 1
                if r["mean"] > base["mean"]:
                    wins += 1
                else:
                    worst.append(f"{CASE_LABELS.get(case, case)} {_label((e, s))}")
    out.append(("Restricted and partially restricted exploration beat vanilla in every case",
                _verdict(wins, total) if total else NT,
                f"{wins} of {total} (case, sync) comparisons on Table II"
                + (f"; not in {', '.join(worst)}" if worst else "")))

    # Case IV: restricted does not converge, partial does
    if "case4" in set(t["case"]):
        r_dnc = [bool(_cell(t, "case4", ("restricted", s))["dnc"]) for s in ("vanilla", "improvised")]
        p_ok = [not bool(_cell(t, "case4", ("partial", s))["dnc"]) for s in ("vanilla", "improvised")]
        k = sum(r_dnc) + sum(p_ok)
        out.append(("Restricted exploration does not converge in Case IV, partially restricted "
                    "does", _verdict(k, 4),
                    f"restricted DNC with S_v / S_improv: {r_dnc[0]} / {r_dnc[1]}; partial "
                    f"converged: {p_ok[0]} / {p_ok[1]}"))
    else:
        out.append(("Restricted exploration does not converge in Case IV, partially restricted "
                    "does", NT, "case4 not in Table II"))

    # Case V: both optimal paths
    if "case5" in have:
        ties = [tuple(map(tuple, p)) for p in gts["case5"]["dijkstra"]["paths"]]
        found = Counter(tuple(p) for p in _paths(runs[runs["case"] == "case5"]))
        k = sum(1 for p in ties if found[p])
        out.append(("In Case V the trained agent finds both optimal paths",
                    _verdict(k, len(ties)),
                    f"{k} of the {len(ties)} tied Dijkstra paths appear among the "
                    f"{int(sum(found.values()))} final greedy paths of Case V"))
    else:
        out.append(("In Case V the trained agent finds both optimal paths", NT, "case5 not trained"))

    # V1-V3 paths change with source strength
    vs = [c for c in ("v1", "v2", "v3") if c in have]
    if len(vs) >= 2:
        modal = {}
        for c in vs:
            sel = rad[(rad["case"] == c) & rad["greedy_won"]]
            cnt = Counter(tuple(p) for p in _paths(sel))
            modal[c] = cnt.most_common(1)[0][0] if cnt else None
        pairs = [(a, b) for i, a in enumerate(vs) for b in vs[i + 1:]]
        diff = [(a, b) for a, b in pairs
                if modal[a] and modal[b] and frechet(modal[a], modal[b]) > 0]
        ev = "; ".join(f"{a}-{b} Fréchet {frechet(modal[a], modal[b]):.2f}" if modal[a] and modal[b]
                       else f"{a}-{b}: no winning path" for a, b in pairs)
        out.append(("The V1-V3 paths change with source strength", _verdict(len(diff), len(pairs)),
                    f"most frequent winning RadDQN greedy path per case: {ev}"))
    else:
        out.append(("The V1-V3 paths change with source strength", NT, "v1-v3 not trained"))

    # seed insensitivity in Case I
    if "case1" in have:
        sel = rad[rad["case"] == "case1"]
        g = sel.groupby(["exploration", "sync"])["mean_reward_per_step"]
        cv = (g.std() / g.mean().abs()).max()
        same = sel.groupby(["exploration", "sync"])["greedy_path"].nunique().max()
        v = "holds" if cv < 0.1 else ("partly" if cv < 0.25 else "does not hold")
        out.append(("Training is insensitive to the seed in Case I", v,
                    f"largest coefficient of variation over seeds of the Table II metric among "
                    f"the RadDQN variants {cv:.3f}; at most {same} distinct greedy paths over "
                    "the seeds of a variant"))
    else:
        out.append(("Training is insensitive to the seed in Case I", NT, "case1 not trained"))

    # faster convergence, lower moving variance
    fast = low = n = 0
    ev = []
    for case in sorted(have):
        c = runs[runs["case"] == case]
        r, v = c[c["exploration"].isin(RADDQN)], c[c["exploration"] == "vanilla"]
        if not len(r) or not len(v):
            continue
        n += 1
        f = r["convergence_episode"].median() < v["convergence_episode"].median()
        lo = r["moving_sd_late"].median() < v["moving_sd_late"].median()
        fast += f
        low += lo
        ev.append(f"{case}: {r['convergence_episode'].median():.0f} vs "
                  f"{v['convergence_episode'].median():.0f} episodes, sd "
                  f"{r['moving_sd_late'].median():.3f} vs {v['moving_sd_late'].median():.3f}")
    out.append(("RadDQN's reward curves converge faster and with lower moving variance than "
                "vanilla DQN", _verdict(fast + low, 2 * n) if n else NT,
                f"faster in {fast} of {n} cases, lower late moving sd in {low} of {n} (median "
                "over runs, RadDQN vs vanilla): " + "; ".join(ev)))

    # improvised sync helps in II and III, hurts in V
    want = {"case2": 1, "case3": 1, "case5": -1}
    ok, k, ev = 0, 0, []
    for case, sign in want.items():
        if case not in set(t["case"]):
            continue
        d = np.mean([_cell(t, case, (e, "improvised"))["mean"] - _cell(t, case, (e, "vanilla"))["mean"]
                     for e in ("vanilla", "restricted", "partial")])
        k += 1
        ok += bool(abs(d) >= EFFECT and np.sign(d) == sign)
        ev.append(f"{CASE_LABELS[case]} {d:+.3f}")
    verdict = _verdict(int(ok), len(want)) if k else NT
    if k and k < len(want) and verdict == "holds":
        verdict = "partly"
    out.append(("Improvised sync helps in Cases II and III and hurts in Case V", verdict,
                "Table II, improvised minus vanilla sync, mean over the three explorations "
                f"(an effect needs a difference of at least {EFFECT} either way): " + ", ".join(ev)
                + ("" if k == len(want) else f"; {len(want) - k} of the 3 cases not trained")))
    return out


def _fmt(x, d=2):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{d}f}"


def paper_comparison(runs: pd.DataFrame, t: pd.DataFrame, paper: pd.DataFrame, gts: dict,
                     confidence: float) -> str:
    """The Markdown text of ``results/paper_comparison.md``."""
    L = ["# RadDQN: the paper against this reproduction", "",
         "Table II metric: mean over training episodes of the reward per step (see "
         "`results/table2.md`); ours is the mean over seeds with its "
         f"{confidence:.0%} bootstrap interval.", ""]
    L += ["## Table II, case by case", ""]
    summary = []
    for case in t["case"].unique():
        p = paper[paper["case"] == case]
        if not len(p):
            continue
        L += [f"### {CASE_LABELS.get(case, case)}", "",
              "| variant | paper | ours | DNC paper | DNC ours | same sign |", "|---|---|---|---|---|---|"]
        pv, ov, signs, dnc_agree = [], [], 0, 0
        for v in VARIANTS:
            r = _cell(t, case, v)
            q = p[(p["exploration"] == v[0]) & (p["sync"] == v[1])].iloc[0]
            same = (not q["paper_dnc"] and not math.isnan(r["mean"])
                    and np.sign(q["paper"]) == np.sign(r["mean"]))
            signs += bool(same)
            dnc_agree += bool(q["paper_dnc"]) == bool(r["dnc"])
            pv.append(-math.inf if q["paper_dnc"] else q["paper"])
            ov.append(-math.inf if r["dnc"] else r["mean"])
            L.append(f"| {_label(v)} | {q['value']} | {_fmt(r['mean'])} "
                     f"[{_fmt(r['ci_low'])}, {_fmt(r['ci_high'])}] | "
                     f"{'yes' if q['paper_dnc'] else 'no'} | {'yes' if r['dnc'] else 'no'} | "
                     f"{'yes' if same else ('n/a' if q['paper_dnc'] else 'no')} |")
        big = 1e9
        tau = kendall_tau([x if x > -math.inf else -big for x in pv],
                          [x if x > -math.inf else -big for x in ov])
        # the best variant among the converged ones; none when every cell is DNC
        best_p = [v for v, x in zip(VARIANTS, pv, strict=True) if x == max(pv) > -math.inf]
        best_o = [v for v, x in zip(VARIANTS, ov, strict=True) if x == max(ov) > -math.inf]
        agree = bool(set(best_p) & set(best_o))
        n_num = int(sum(x > -math.inf for x in pv))
        L += ["", f"Same sign in {signs} of {n_num} numeric cells; Kendall tau of the rankings "
              f"(DNC ranked last) {_fmt(tau)}; best variant: paper "
              f"{', '.join(map(_label, best_p)) or 'none (all DNC)'}, ours "
              f"{', '.join(map(_label, best_o)) or 'none (all DNC)'} "
              f"({'agree' if agree else 'differ'}); DNC agrees in {dnc_agree} of 6.", ""]
        summary.append((case, signs, n_num, tau, agree, dnc_agree))
    if summary:
        L += ["### Summary", "", "| case | same sign | Kendall tau | best agrees | DNC agrees |",
              "|---|---|---|---|---|"]
        L += [f"| {CASE_LABELS.get(c, c)} | {s}/{n} | {_fmt(tau)} | {'yes' if b else 'no'} | {d}/6 |"
              for c, s, n, tau, b, d in summary]
        L.append("")
    L += ["## The paper's claims", "", "| claim | verdict | evidence |", "|---|---|---|"]
    L += [f"| {c} | **{v}** | {e} |" for c, v, e in claims(runs, t, gts)]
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
            pos = _fmt((best - dj["discounted_return"]) / gap) if abs(gap) > 1e-9 else "(same)"
            n_of = int(((c["exploration"] == be) & (c["sync"] == bs)).sum())
            n_won = int(((won["exploration"] == be) & (won["sync"] == bs)).sum())
            trained = f"{_fmt(best, 3)} ({_label((be, bs))}; {n_won} of {n_of} reach E)"
        L.append(f"| {CASE_LABELS.get(case, case)} | {dj['steps']} | {_fmt(dj['exposure'], 3)} | "
                 f"{_fmt(dj['discounted_return'], 3)} | {op['steps']} | "
                 f"{_fmt(op['discounted_return'], 3)} | {'yes' if op['certified'] else 'no'} | "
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
        ours = "DNC" if r["dnc"] else f"{r['mean']:.3f}"
        lines.append(f"{q['case']:<8}{_label((q['exploration'], q['sync'])):<20}"
                     f"{q['value']:>8}{ours:>9}{diff:>8}  {'agrees' if ok else 'differs'}")
    n = len(lines) - 1
    lines.append(f"{n - bad} of {n} cells agree with the paper (tolerance {tolerance} on the "
                 "reward per step; DNC must match DNC)")
    return "\n".join(lines) + "\n", bad
