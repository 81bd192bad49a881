"""Table II: the six exploration x sync variants per case, with statistics over seeds.

Two tables, from the per-run summary (:mod:`raddqn.study.summary`):

- ``main`` (``results/table2.*``): each run's mean over its training episodes of the episode's
  reward per step (return / steps), the quantity the paper's convergence plots show;
- ``greedy`` (``results/table2_greedy.*``): the discounted return (gamma 0.9) of the final
  policy's greedy path from S, the paper's caption's "sum of discounted rewards per episode after
  training".

Each cell is the mean over seeds, a percentile-bootstrap confidence interval of the mean and the
interquartile mean. A run did not converge (DNC) when its win rate over its last episodes is
below the configured rate or its greedy path misses the exit; a cell is DNC when more than half
of its seeds are.
"""

from __future__ import annotations

import math

import pandas as pd

from ..agent.hyper import VARIANTS, variant_label
from .defaults import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, CONFIDENCE
from .stats import bootstrap_ci, iqm

__all__ = ["CASE_LABELS", "METRICS", "table2", "best_variants", "cis_overlap", "fmt",
           "to_markdown", "to_latex", "read_paper_table"]

CASE_LABELS = {"case1": "Case I", "case2": "Case II", "case3": "Case III", "case4": "Case IV",
               "case5": "Case V", "v1": "Case V1", "v2": "Case V2", "v3": "Case V3",
               "release": "release"}
METRICS = {
    "main": ("mean_reward_per_step",
             "mean over the training episodes of each episode's reward per step "
             "(return / steps), per run"),
    "greedy": ("greedy_discounted_return",
               "discounted return (gamma 0.9) of the final policy's greedy path from S, per run"),
}


def table2(runs: pd.DataFrame, metric: str, cases, confidence: float = CONFIDENCE,
           resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """Long table: one row per (case, exploration, sync) with mean, ci_low, ci_high, iqm,
    n_seeds, dnc_seeds and dnc (more than half of the seeds did not converge)."""
    rows = []
    for case in cases:
        for e, s in VARIANTS:
            sel = runs[(runs["case"] == case) & (runs["exploration"] == e) & (runs["sync"] == s)]
            vals = sel[metric].to_numpy(dtype=float)
            lo, hi = bootstrap_ci(vals, confidence, resamples, seed)
            n_dnc = int(sel["dnc"].astype(bool).sum())
            rows.append({"case": case, "exploration": e, "sync": s,
                         "mean": float(vals.mean()) if len(vals) else math.nan,
                         "ci_low": lo, "ci_high": hi, "iqm": iqm(vals), "n_seeds": len(vals),
                         "dnc_seeds": n_dnc, "dnc": bool(len(vals) and n_dnc > len(vals) / 2)})
    return pd.DataFrame(rows)


def fmt(x, digits: int = 2) -> str:
    """``x`` with ``digits`` decimals, "n/a" for None or NaN, and never "-0.00"."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    s = f"{x:.{digits}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s


def cis_overlap(a, b) -> bool:
    """Whether two rows' confidence intervals [ci_low, ci_high] overlap (then they tie)."""
    return bool(a["ci_low"] <= b["ci_high"] and b["ci_low"] <= a["ci_high"])


def best_variants(g: pd.DataFrame) -> list[tuple[str, str]]:
    """The best variants of one case's Table II rows, in Table II's order: the non-DNC cell
    with the highest mean and every non-DNC cell whose confidence interval overlaps its (a
    tie); none when every cell is DNC."""
    ok = g[~g["dnc"].astype(bool) & g["mean"].notna()]
    if not len(ok):
        return []
    top = ok.loc[ok["mean"].idxmax()]
    tied = {(r["exploration"], r["sync"]) for _, r in ok.iterrows()
            if r["mean"] == top["mean"] or cis_overlap(r, top)}
    return [v for v in VARIANTS if v in tied]


def _best(t: pd.DataFrame) -> set[tuple]:
    return {(case, e, s) for case, g in t.groupby("case", sort=False)
            for e, s in best_variants(g)}


def _cell(r, digits: int, latex: bool) -> str:
    if math.isnan(r["mean"]):
        return "n/a"
    v = fmt(r["mean"], digits)
    ci = f"[{fmt(r['ci_low'], digits)}, {fmt(r['ci_high'], digits)}]"
    if latex:
        return (r"DNC\,(" + v + ")") if r["dnc"] else v + r" {\scriptsize " + ci + "}"
    return f"DNC ({v} {ci})" if r["dnc"] else f"{v} {ci}"


def _grid(t: pd.DataFrame, fmt) -> list[list[str]]:
    out = []
    for case, g in t.groupby("case", sort=False):
        by = {(r["exploration"], r["sync"]): r for _, r in g.iterrows()}
        out.append([CASE_LABELS.get(case, case)] + [fmt(case, by[v]) for v in VARIANTS])
    return out


def to_markdown(t: pd.DataFrame, title: str, definition: str, confidence: float,
                dnc_rule: str, digits: int = 2) -> str:
    best = _best(t)
    n = sorted(set(t["n_seeds"]))
    head = "| case | " + " | ".join(variant_label(v) for v in VARIANTS) + " |"
    sep = "|---" * (len(VARIANTS) + 1) + "|"

    def main_cell(case, r):
        c = _cell(r, digits, False)
        return f"**{c}**" if (case, r["exploration"], r["sync"]) in best else c

    def iqm_cell(case, r):
        return fmt(r["iqm"], digits)

    lines = [f"# {title}", "", f"Metric: {definition}. Each cell: mean over "
             f"{'/'.join(map(str, n))} seeds [{confidence:.0%} percentile-bootstrap confidence "
             f"interval of the mean]; in bold the best non-DNC variant of each case and every non-DNC "
             f"variant whose interval overlaps its (a tie). {dnc_rule}",
             "", head, sep]
    lines += ["| " + " | ".join(row) + " |" for row in _grid(t, main_cell)]
    lines += ["", "Interquartile mean over seeds (rliable's IQM):", "", head, sep]
    lines += ["| " + " | ".join(row) + " |" for row in _grid(t, iqm_cell)]
    return "\n".join(lines) + "\n"


def to_latex(t: pd.DataFrame, caption: str, digits: int = 2) -> str:
    best = _best(t)

    def cell(case, r):
        c = _cell(r, digits, True)
        return r"\textbf{" + c + "}" if (case, r["exploration"], r["sync"]) in best else c

    lines = [r"\begin{table*}[]", r"\resizebox{\linewidth}{!}{", r"\begin{tabular}{@{}c|cccccc@{}}",
             r"\toprule", " & " + " & ".join(variant_label(v, "latex") for v in VARIANTS)
             + r" \\ \midrule"]
    lines += [" & ".join(row) + r" \\" for row in _grid(t, cell)]
    lines += [r"\bottomrule", r"\end{tabular}}", r"\caption{" + caption + "}", r"\end{table*}"]
    return "\n".join(lines) + "\n"


def read_paper_table(path) -> pd.DataFrame:
    """The paper's printed Table II (case, exploration, sync, value; value DNC or a number):
    adds ``paper`` (float, NaN for DNC) and ``paper_dnc``."""
    p = pd.read_csv(path, dtype={"value": str})
    p["paper_dnc"] = p["value"].str.strip().str.upper() == "DNC"
    p["paper"] = pd.to_numeric(p["value"].where(~p["paper_dnc"]), errors="coerce")
    return p
