"""Table II: the six exploration x sync variants per case, with statistics over seeds.

Two tables, from the per-run summary (:mod:`raddqn.study.summary`):

- ``main`` (``results/table2.*``): each run's mean over its training episodes of the episode's
  reward per step (return / steps), the quantity the paper's convergence plots show;
- ``greedy`` (``results/table2_greedy.*``): the discounted return (gamma 0.9) of the final
  policy's greedy path from S, the paper's caption's "sum of discounted rewards per episode after
  training".

Each cell is the mean over seeds, a confidence interval of the mean (each table's method chosen
by measured coverage, :data:`METHODS`: Student's t for both; :mod:`raddqn.study.stats`) and the
interquartile mean. A run did not converge (DNC) when its win rate over its last episodes is
below the configured rate or its greedy path misses the exit; a cell is DNC when more than half
of its seeds are.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..agent.hyper import VARIANTS, variant_label
from .defaults import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    GREEDY_METHOD,
    INTERVAL_METHOD,
    INTERVAL_METHODS,
)
from .stats import combination_intervals

__all__ = ["CASE_LABELS", "METRICS", "INTERVAL_NAMES", "cell_statistics", "table2",
           "resampled_table2", "best_variants", "cis_overlap", "fmt",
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


#: each table's interval method (raddqn.study.defaults): its metric -> method; other metrics: the main's
METHODS = {METRICS["main"][0]: INTERVAL_METHOD, METRICS["greedy"][0]: GREEDY_METHOD}
#: how the tables name each interval method
INTERVAL_NAMES = {"t": "Student t", "percentile": "percentile-bootstrap", "bca": "BCa bootstrap",
                  "bootstrap-t": "bootstrap-t"}
assert set(INTERVAL_NAMES) == set(INTERVAL_METHODS)


def cell_statistics(values: np.ndarray, dnc: np.ndarray, confidence: float = CONFIDENCE,
                    resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                    method: str = INTERVAL_METHOD) -> dict:
    """One Table II cell's statistics for many draws of its seeds at once: ``values`` and
    ``dnc`` are (draws, seeds) arrays (one row: the cell as measured). Returns arrays of shape
    (draws,): mean, ci_low, ci_high, iqm (the mean after cutting floor(n / 4) values at each
    end, rliable's), n_seeds, dnc_seeds and dnc (more than half of the seeds did not
    converge)."""
    values = np.asarray(values, dtype=float)
    rows, n = values.shape
    if n == 0:
        nan = np.full(rows, math.nan)
        zero = np.zeros(rows, dtype=int)
        return {"mean": nan, "ci_low": nan, "ci_high": nan, "iqm": nan, "n_seeds": zero,
                "dnc_seeds": zero, "dnc": np.zeros(rows, dtype=bool)}
    mean, lo, hi = combination_intervals([values], [1.0], confidence, method, resamples, seed)
    k = n // 4
    n_dnc = np.asarray(dnc, dtype=bool).sum(1)
    return {"mean": mean, "ci_low": lo, "ci_high": hi,
            "iqm": np.sort(values, axis=1)[:, k:n - k].mean(1), "n_seeds": np.full(rows, n),
            "dnc_seeds": n_dnc, "dnc": n_dnc > n / 2}


def table2(runs: pd.DataFrame, metric: str, cases, confidence: float = CONFIDENCE,
           resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
           method: str | None = None) -> pd.DataFrame:
    """Long table: one row per (case, exploration, sync) with mean, ci_low, ci_high (the
    ``confidence`` interval of the mean by ``method``; None: the metric's, :data:`METHODS`),
    iqm, n_seeds, dnc_seeds and dnc (more than half of the seeds did not converge)."""
    method = method or METHODS.get(metric, INTERVAL_METHOD)
    cells = runs.groupby(["case", "exploration", "sync"], sort=False).indices
    x, d = runs[metric].to_numpy(dtype=float), runs["dnc"].astype(bool).to_numpy()
    rows = []
    for case in cases:
        for e, s in VARIANTS:
            pos = cells.get((case, e, s), np.zeros(0, dtype=int))
            st = cell_statistics(x[pos][None], d[pos][None], confidence, resamples, seed,
                                 method)
            rows.append({"case": case, "exploration": e, "sync": s,
                         **{k: v[0].item() for k, v in st.items()}})
    return pd.DataFrame(rows)


def resampled_table2(draws, metric: str, cases, confidence: float = CONFIDENCE,
                     resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                     method: str | None = None) -> list[pd.DataFrame]:
    """:func:`table2` of every resample of a :class:`raddqn.study.stability.SeedResamples`, each
    cell's statistics computed for all resamples at once."""
    method = method or METHODS.get(metric, INTERVAL_METHOD)
    cols = {k: [] for k in ("case", "exploration", "sync", "mean", "ci_low", "ci_high", "iqm",
                            "n_seeds", "dnc_seeds", "dnc")}
    for case in cases:
        for e, s in VARIANTS:
            st = cell_statistics(draws.values((case, e, s), metric),
                                 draws.values((case, e, s), "dnc").astype(bool), confidence,
                                 resamples, seed, method)
            for k in ("case", "exploration", "sync"):
                cols[k].append({"case": case, "exploration": e, "sync": s}[k])
            for k, v in st.items():
                cols[k].append(v)
    keys = {k: cols[k] for k in ("case", "exploration", "sync")}
    stats = {k: np.stack(cols[k], axis=1) for k in cols if k not in keys}
    return [pd.DataFrame({**keys, **{k: v[b] for k, v in stats.items()}})
            for b in range(draws.resamples)]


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
                dnc_rule: str, digits: int = 2, method: str = INTERVAL_METHOD) -> str:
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
             f"{'/'.join(map(str, n))} seeds [{confidence:.0%} {INTERVAL_NAMES[method]} confidence "
             f"interval of the mean; its coverage with few seeds, measured: docs/results.md, "
             f"\"How sure the intervals are\"]; in bold the best non-DNC variant of each case "
             f"and every non-DNC variant whose interval overlaps its (a tie). {dnc_rule}",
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
