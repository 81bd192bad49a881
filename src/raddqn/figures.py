"""The paper's figures (and two it lacked), rebuilt from the workflow's outputs.

Each figure is a function of a :class:`Results` view of the workflow's output tree
(``ground_truth/``, ``summary/{case}/``, ``runs/``) and writes one PNG. :data:`FIGURES` maps the
target name (``paper_figures/NAME.png``) to the cases it needs and the function that draws it;
:data:`CAPTIONS` holds the paper's captions adapted to what we show.

Conventions: the paper's frame (x right, y up), S and E marked, sources as stars; curves are
moving averages over ``window`` episodes, averaged over seeds, with a 95 % t-interval band over
seeds (the paper shows single runs).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd

from .cases import get_case
from .hyper import VARIANTS, variant_label
from .results import atomic_write
from .reward import RewardConfig, exposure_field, path_exposure, reward_field
from .stats import moving_average
from .study import FIGURE_VARIANT, PAPER_CASES, WINDOW
from .tables import CASE_LABELS, table2

__all__ = ["FIGURES", "CAPTIONS", "Results", "draw"]

COLOURS = dict(zip(VARIANTS, ["#9e9e9e", "#424242", "#64b5f6", "#0d47a1", "#ef9a9a", "#b71c1c"],
                   strict=True))
T95 = {1: 12.71, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
       9: 2.262, 10: 2.228}


class Results:
    """Read-only view of a workflow output root (``results/`` or ``results/quick/``)."""

    def __init__(self, root, cases_file=None, window: int = WINDOW,
                 variant: str = FIGURE_VARIANT):
        self.root, self.cases_file, self.window = Path(root), cases_file, window
        e, s = variant.split("-")
        self.variant = (e, s)

    def case(self, cid):
        return get_case(cid, self.cases_file)

    @cache  # noqa: B019 (one Results per figure process)
    def gt(self, cid) -> dict:
        return json.loads((self.root / "ground_truth" / f"{cid}.json").read_text())

    @cache  # noqa: B019
    def runs(self, cid) -> pd.DataFrame:
        return pd.read_csv(self.root / "summary" / cid / "runs.csv")

    @cache  # noqa: B019
    def episodes(self, cid) -> pd.DataFrame:
        return pd.read_csv(self.root / "summary" / cid / "episodes.csv.gz")

    def seeds(self, cid) -> list[int]:
        return sorted(self.runs(cid)["seed"].unique())

    def visits(self, cid, variant, key="all") -> np.ndarray:
        e, s = variant
        out = None
        for seed in self.seeds(cid):
            with np.load(self.root / "runs" / cid / f"{e}-{s}" / f"seed{seed}" / "visits.npz") as d:
                out = d[key].astype(float) if out is None else out + d[key]
        return out


# -------------------------------------------------------------------------------- helpers --
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "savefig.dpi": 150, "font.size": 9,
                         "axes.titlesize": 10})
    return plt


def _grid_axes(ax, n):
    ax.set_xlim(-0.5, n - 0.5)
    ax.set_ylim(-0.5, n - 0.5)
    ax.set_xticks(range(n))
    ax.set_yticks(range(n))
    ax.set_xlabel("x (cell)")
    ax.set_ylabel("y (cell)")
    ax.set_aspect("equal")


def _marks(ax, case, colour="white"):
    for (x, y), t in ((case.start, "S"), (case.exit, "E")):
        ax.text(x, y, t, ha="center", va="center", fontsize=11, fontweight="bold", color=colour,
                bbox={"boxstyle": "round,pad=0.15", "fc": "black", "alpha": 0.5, "lw": 0})
    for s in case.sources:
        ax.plot(*s.pos, marker="*", ms=13, color="yellow", mec="black", mew=0.8, ls="none")


def _field(ax, fig, case, values, label, log=True, cmap="magma", vmin=None, vmax=None):
    from matplotlib.colors import LogNorm

    v = np.where(np.isfinite(values), values, np.nan)
    m = np.ma.masked_invalid(v)
    pos = m[m > 0]
    norm = LogNorm(vmin=max(pos.min(), 1e-3), vmax=pos.max()) if log and pos.size else None
    kw = {} if norm is not None else {"vmin": vmin, "vmax": vmax}
    cm = _plt().get_cmap(cmap).with_extremes(bad="#2b2b2b")
    n = case.grid_size
    im = ax.imshow(m, origin="lower", extent=(-0.5, n - 0.5, -0.5, n - 0.5), cmap=cm,
                   norm=norm, **kw)
    if m.count():  # an empty field (vanilla exploration's converted moves) gets no scale
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label=label)
    _grid_axes(ax, n)
    return im


def _exposure(ax, fig, case):
    return _field(ax, fig, case, exposure_field(case), "exposure Σ S$_i$/d$^2$ (a.u.)")


def _path(ax, path, **kw):
    p = np.asarray(path)
    style = {"marker": "o", "ms": 3.5, "lw": 1.6, **kw}
    ax.plot(p[:, 0], p[:, 1], **style)


def _band(ax, curves: np.ndarray, x=None, label=None, colour=None, lw=1.4):
    """Mean over rows with a 95 % t-interval band (rows are seeds)."""
    curves = np.atleast_2d(curves)
    x = np.arange(1, curves.shape[1] + 1) if x is None else x
    mean = np.nanmean(curves, 0)
    ax.plot(x, mean, label=label, color=colour, lw=lw)
    n = curves.shape[0]
    if n > 1:
        half = T95.get(n - 1, 1.96) * np.nanstd(curves, 0, ddof=1) / math.sqrt(n)
        ax.fill_between(x, mean - half, mean + half, color=colour, alpha=0.2, lw=0)


def _per_seed(ep: pd.DataFrame, column: str, window: int, scale=1.0) -> np.ndarray:
    rows = [moving_average(g.sort_values("episode")[column].to_numpy() * scale, window)
            for _, g in ep.groupby("seed")]
    n = min(len(r) for r in rows)
    return np.stack([r[:n] for r in rows])


def _sel(df, variant):
    return df[(df["exploration"] == variant[0]) & (df["sync"] == variant[1])]


def _gt_line(ax, y, label="ground truth (Dijkstra)"):
    ax.axhline(y, color="black", ls="--", lw=1, label=label)


def _paths_of(runs):
    return [[tuple(c) for c in json.loads(p)] for p in runs["greedy_path"]]


def _modal_path(runs):
    c = Counter(tuple(p) for p in _paths_of(runs[runs["greedy_won"].astype(bool)]))
    return list(c.most_common(1)[0][0]) if c else None


def _vname(v):
    return variant_label(v, "math")


# ------------------------------------------------------------------------------- figures --
def fig2(R: Results, cases):
    """Fig. 2: exposure term, exit term and reward for unit sources at (2, 0) and (7, 7)."""
    plt = _plt()
    case = get_case({"title": "Fig. 2", "sources": [{"name": "S1", "pos": [2, 0], "strength": 1},
                                                     {"name": "S2", "pos": [7, 7], "strength": 1}],
                     "provenance": "paper Fig. 2"})
    cfg = RewardConfig(mode="paper", n=1.0)
    expo = exposure_field(case)
    reward = reward_field(case, cfg)
    pull = np.where(np.isfinite(reward), reward + np.where(np.isfinite(expo), expo, 0), np.nan)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    _field(axes[0], fig, case, expo, "Γ Σ S$_i$/R$_{s,i}^2$ (a.u.)")
    axes[0].set_title("(a) exposure term")
    _field(axes[1], fig, case, pull, "n / R$_e$ (a.u.)", cmap="viridis")
    axes[1].set_title("(b) exit term (n = 1; 10 at E)")
    off_exit = np.where(np.isfinite(reward), reward, np.nan)
    off_exit[case.exit[1], case.exit[0]] = np.nan
    lim = np.nanmax(np.abs(off_exit))
    _field(axes[2], fig, case, reward, "reward (a.u.)", log=False, cmap="coolwarm_r",
           vmin=-lim, vmax=lim)
    axes[2].set_title(f"(c) reward (E: {reward[case.exit[1], case.exit[0]]:.1f}, off scale)")
    for ax in axes:
        _marks(ax, case)
    fig.tight_layout()
    return fig


def fig3(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 3, figsize=(14, 4.3 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        case, gt = R.case(cid), R.gt(cid)
        _exposure(row[0], fig, case)
        for i, p in enumerate(gt["dijkstra"]["paths"] or [gt["dijkstra"]["path"]]):
            _path(row[0], p, color="cyan", label="Dijkstra path" if i == 0 else None)
        if cid == "case2":
            n = case.grid_size
            wall = [(x, n - 1) for x in range(n)] + [(n - 1, y) for y in range(n - 2, -1, -1)]
            _path(row[0], wall, color="white", ls="--", marker=None,
                  label=f"wall-hugging path (exposure {path_exposure(case, wall):.2f})")
        _marks(row[0], case)
        row[0].legend(loc="lower left", fontsize=7)
        row[0].set_title(f"(a) {CASE_LABELS[cid]}: exposure and ground truth")
        _density(row[1], fig, R, cid)
        ep = _sel(R.episodes(cid), R.variant)
        _band(row[2], _per_seed(ep, "return_per_step", R.window), label=_vname(R.variant),
              colour="#b71c1c")
        _gt_line(row[2], gt["dijkstra"]["reward_per_step"])
        row[2].set_xlabel("episode")
        row[2].set_ylabel(f"reward per step (moving average, {R.window} episodes)")
        row[2].set_title(f"(c) {CASE_LABELS[cid]}: average reward per step")
        row[2].legend(fontsize=7)
    fig.tight_layout()
    return fig


def _density(ax, fig, R, cid):
    case = R.case(cid)
    v = R.visits(cid, R.variant)
    _field(ax, fig, case, np.where(v > 0, v, np.nan), "visits (all episodes, all seeds)",
           cmap="viridis")
    n = case.grid_size
    xs = np.arange(n)
    if np.nanmax(v) > 0:
        ax.contour(xs, xs, np.log10(v + 1), levels=6, colors="white", linewidths=0.6)
    _marks(ax, case)
    ax.set_title(f"(b) {CASE_LABELS[cid]}: visit density, {_vname(R.variant)}")


def fig4(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 2, figsize=(10, 4.3 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        case, gt = R.case(cid), R.gt(cid)
        _exposure(row[0], fig, case)
        paths = gt["dijkstra"]["paths"] or [gt["dijkstra"]["path"]]
        for i, p in enumerate(paths):
            _path(row[0], p, color=["cyan", "lime", "white"][i % 3],
                  ls=["-", "--", ":"][i % 3], label=f"Dijkstra path {i + 1}")
        _marks(row[0], case)
        row[0].legend(loc="lower left", fontsize=7)
        row[0].set_title(f"(a) {CASE_LABELS[cid]}: exposure and ground truth")
        _density(row[1], fig, R, cid)
    fig.tight_layout()
    return fig


def fig5(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 3, figsize=(15, 3.6 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        gt = R.gt(cid)
        ep = _sel(R.episodes(cid), R.variant)
        _band(row[0], _per_seed(ep, "return", R.window), label=_vname(R.variant),
              colour="#b71c1c")
        _gt_line(row[0], gt["dijkstra"]["return"])
        row[0].set_ylabel(f"return per episode (moving avg, {R.window})")
        row[0].set_title(f"(a) {CASE_LABELS[cid]}: cumulative reward")
        _wins(row[1], ep, R, f"(b) {CASE_LABELS[cid]}: % of wins")
        _winsteps(row[2], ep, gt, R.window)
        row[2].set_title(f"(c) {CASE_LABELS[cid]}: steps of winning episodes")
        row[0].set_xlabel("episode")
        row[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def _wins(ax, ep, R, title):
    _band(ax, _per_seed(ep, "win", R.window, 100.0), colour="#0d47a1", label=_vname(R.variant))
    ax.set_ylim(-2, 102)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"wins (%, moving avg, {R.window})")
    ax.set_title(title)
    ax.legend(fontsize=7)


def _winsteps(ax, ep, gt, window):
    from matplotlib.ticker import MaxNLocator

    for seed, g in ep.groupby("seed"):
        w = g[g["win"] == 1]["steps"].to_numpy()
        i = np.arange(1, len(w) + 1)
        (line,) = ax.plot(i, moving_average(w, window), lw=1.3, label=f"seed {seed}")
        ax.plot(i, w, lw=0.4, alpha=0.25, color=line.get_color())  # each winning episode
    _gt_line(ax, gt["dijkstra"]["steps"], "Dijkstra steps")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("index of the winning episode")
    ax.set_ylabel(f"steps (moves; faint: each, solid: moving avg, {window})")
    ax.legend(fontsize=6, ncol=2)


def fig6(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 4.3), squeeze=False)
    for ax, cid in zip(axes[0], cases, strict=True):
        case = R.case(cid)
        _exposure(ax, fig, case)
        runs = R.runs(cid)
        path = _modal_path(_sel(runs, R.variant)) or _modal_path(runs)
        if path:
            _path(ax, path, color="black", ls="--", lw=2, ms=3)
            for k, i in enumerate(_turns(path)):
                ax.annotate(chr(65 + k), path[i], xytext=(6, 6), textcoords="offset points",
                            fontsize=10, fontweight="bold", color="white",
                            bbox={"boxstyle": "circle,pad=0.15", "fc": "black", "lw": 0})
            ax.set_title(f"{CASE_LABELS[cid]}: most frequent winning greedy path")
        else:
            ax.set_title(f"{CASE_LABELS[cid]}: no greedy path reached E")
        _marks(ax, case)
    fig.tight_layout()
    return fig


def _turns(path) -> list[int]:
    """Indices of the cells where the path's heading changes (diversion points)."""
    p = np.asarray(path)
    d = np.diff(p, axis=0)
    return [i for i in range(1, len(d)) if not np.array_equal(d[i], d[i - 1])]


def compare_reward(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4), squeeze=False)
    for ax, cid in zip(axes[0], cases, strict=True):
        eps = R.episodes(cid)
        for v in VARIANTS:
            ep = _sel(eps, v)
            if len(ep):
                _band(ax, _per_seed(ep, "return_per_step", R.window), label=_vname(v),
                      colour=COLOURS[v], lw=1.1)
        _gt_line(ax, R.gt(cid)["dijkstra"]["reward_per_step"])
        ax.set_xlabel("episode")
        ax.set_ylabel(f"reward per step (moving avg, {R.window})")
        ax.set_title(CASE_LABELS[cid])
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def compare_winmoves(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(2, len(cases), figsize=(5.2 * len(cases), 7), squeeze=False)
    for j, cid in enumerate(cases):
        eps = R.episodes(cid)
        for v in VARIANTS:
            ep = _sel(eps, v)
            if len(ep):
                _band(axes[0][j], _per_seed(ep, "win", R.window, 100.0), label=_vname(v),
                      colour=COLOURS[v], lw=1.1)
                _band(axes[1][j], _per_seed(ep, "steps", R.window), colour=COLOURS[v], lw=1.1)
        _gt_line(axes[1][j], R.gt(cid)["dijkstra"]["steps"], "Dijkstra steps")
        axes[0][j].set_ylabel(f"wins (%, moving avg, {R.window})")
        axes[0][j].set_ylim(-2, 102)
        axes[1][j].set_ylabel(f"steps per episode (moving avg, {R.window})")
        axes[0][j].set_title(CASE_LABELS[cid])
        for ax in axes[:, j]:
            ax.set_xlabel("episode")
    axes[0][0].legend(fontsize=7)
    axes[1][0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def winmoves(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 2, figsize=(11, 3.6 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        ep = _sel(R.episodes(cid), R.variant)
        _wins(row[0], ep, R, f"{CASE_LABELS[cid]}: % of wins")
        _winsteps(row[1], ep, R.gt(cid), R.window)
        row[1].set_title(f"{CASE_LABELS[cid]}: steps of winning episodes")
    fig.tight_layout()
    return fig


def frechet_fig(R: Results, cases):
    plt = _plt()
    import seaborn as sns

    (cid,) = cases
    eps = R.episodes(cid)
    fig, axes = plt.subplots(3, 2, figsize=(9, 8.5), sharex=True)
    hi = float(eps["frechet"].max()) if len(eps) else 1.0
    for i, e in enumerate(("vanilla", "restricted", "partial")):
        for j, s in enumerate(("vanilla", "improvised")):
            ax = axes[i][j]
            d = _sel(eps, (e, s))["frechet"]
            if len(d):
                sns.histplot(d, ax=ax, stat="density", binwidth=0.25, kde=True,
                             color=COLOURS[(e, s)], kde_kws={"bw_adjust": 1.5})
            ax.set_xlim(0, hi + 0.5)
            ax.set_title(f"{_vname((e, s))}: {len(d)} episodes")
            ax.set_xlabel("Fréchet distance to the Dijkstra path (cells)")
            ax.set_ylabel("density")
    fig.suptitle(f"{CASE_LABELS[cid]}: Fréchet distances of the path ensemble")
    fig.tight_layout()
    return fig


def action_types(R: Results, cases):
    plt = _plt()
    (cid,) = cases
    case = R.case(cid)
    fig, axes = plt.subplots(3, 3, figsize=(13, 11.5))
    names = ("random (r)", "model-directed (nr)", "converted (p/f)")
    for i, e in enumerate(("partial", "restricted", "vanilla")):
        counts = sum(R.visits(cid, (e, s), "action_types") for s in ("vanilla", "improvised")
                     if len(_sel(R.runs(cid), (e, s))))
        for t in range(3):
            ax = axes[i][t]
            c = counts[t]
            _field(ax, fig, case, np.where(c > 0, c, np.nan), "moves from the cell",
                   cmap="viridis")
            _marks(ax, case)
            sub = {"partial": "pr", "restricted": "r", "vanilla": "v"}[e]
            ax.set_title(f"exp$_{{{sub}}}$: {names[t]}, {int(c.sum())} moves")
    fig.suptitle(f"{CASE_LABELS[cid]}: where each action type was taken (all seeds, both syncs)")
    fig.tight_layout()
    return fig


def seeds_fig(R: Results, cases):
    plt = _plt()
    (cid,) = cases
    ep = _sel(R.episodes(cid), R.variant)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for seed, g in ep.groupby("seed"):
        ax.plot(moving_average(g.sort_values("episode")["return_per_step"].to_numpy(),
                               R.window), lw=1, label=f"seed {seed}")
    _gt_line(ax, R.gt(cid)["dijkstra"]["reward_per_step"])
    ax.set_xlabel("episode")
    ax.set_ylabel(f"reward per step (moving avg, {R.window})")
    ax.set_title(f"{CASE_LABELS[cid]}, {_vname(R.variant)}: one curve per seed")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def optimality_gap(R: Results, cases):
    """Greedy discounted return per variant against the Dijkstra path's and the certified
    optimum's. Mean and s.d. are over the seeds whose greedy path reaches E; a path that misses
    E (x) is not comparable with the optimum, which must exit by the move limit."""
    from matplotlib.transforms import blended_transform_factory

    fig, panels = _case_panels(cases, 4.2, 3.8)
    for k, (cid, ax) in enumerate(panels):
        runs, gt = R.runs(cid), R.gt(cid)
        below = blended_transform_factory(ax.transData, ax.transAxes)
        for i, v in enumerate(VARIANTS):
            sel = _sel(runs, v)
            d = sel["greedy_discounted_return"].to_numpy(dtype=float)
            won = sel["greedy_won"].astype(bool).to_numpy()
            if not len(d):
                continue
            w = d[won]
            if len(w):
                ax.errorbar(i, w.mean(), yerr=w.std(ddof=1) if len(w) > 1 else 0, fmt="o",
                            color=COLOURS[v], capsize=3)
            ax.plot(np.full(len(w), i) + 0.15, w, ".", color=COLOURS[v], alpha=0.5, ms=4)
            ax.plot(np.full(len(d) - len(w), i) + 0.15, d[~won], "x", color=COLOURS[v],
                    ms=4, label="greedy path misses E" if k == 0 and i == 0 else None)
            ax.text(i, 0.02, f"{len(w)}/{len(d)}", transform=below, ha="center", fontsize=6)
        ax.axhline(gt["dijkstra"]["discounted_return"], color="black", ls="--", lw=1,
                   label="Dijkstra path")
        ax.axhline(gt["optimum"]["discounted_return"], color="green", ls="-", lw=1,
                   label="certified optimum")
        ax.set_xticks(range(len(VARIANTS)), [_vname(v) for v in VARIANTS], rotation=60,
                      fontsize=7)
        ax.set_ylabel("greedy discounted return (γ = 0.9)")
        ax.set_title(f"{CASE_LABELS[cid]} (k/n: seeds reaching E)", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _best_variant(runs: pd.DataFrame, cid: str) -> tuple[tuple[str, str], bool]:
    """Table II's best variant of a case (highest mean reward per step among the non-DNC
    variants) and whether every variant is DNC (then the highest mean of all)."""
    t = table2(runs, "mean_reward_per_step", [cid], resamples=10)
    ok = t[~t["dnc"]]
    r = (ok if len(ok) else t).sort_values("mean", ascending=False, kind="stable").iloc[0]
    return (r["exploration"], r["sync"]), not len(ok)


def _case_panels(cases, w, h):
    """A figure with one panel per case, at most 4 a row; unused panels hidden."""
    plt = _plt()
    cols = min(4, len(cases))
    rows = math.ceil(len(cases) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(w * cols, h * rows), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[len(cases):]:
        ax.axis("off")
    return fig, list(zip(cases, flat, strict=False))


def paths_overview(R: Results, cases):
    fig, panels = _case_panels(cases, 4.6, 4.2)
    for k, (cid, ax) in enumerate(panels):
        case, gt, runs = R.case(cid), R.gt(cid), R.runs(cid)
        _exposure(ax, fig, case)
        best, all_dnc = _best_variant(runs, cid)
        for i, p in enumerate(_paths_of(_sel(runs, best))):
            _path(ax, np.asarray(p) + (i - 2) * 0.04, color="black", lw=0.9, ms=0, alpha=0.8,
                  label="trained greedy paths" if i == 0 else None)
        _path(ax, gt["dijkstra"]["path"], color="cyan", ms=2.5, label="Dijkstra")
        _path(ax, gt["optimum"]["path"], color="lime", ls="--", ms=2.5, label="optimum")
        _marks(ax, case)
        ax.set_title(f"{CASE_LABELS[cid]} (best: {_vname(best)}{', all DNC' if all_dnc else ''})",
                     fontsize=8)
        if k == 0:
            ax.legend(loc="lower left", fontsize=6)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- the catalogue --
TWO, THREE, STRENGTH = ["case1", "case2"], ["case3", "case4", "case5"], ["v1", "v2", "v3"]
ALL = list(PAPER_CASES)
FIGURES = {
    "fig2_reward_function": ([], fig2),
    "fig3_two_sources": (TWO, fig3),
    "fig4_three_sources": (THREE, fig4),
    "fig5_three_sources_reward": (THREE, fig5),
    "fig6_strength_variation": (STRENGTH, fig6),
    "fig7_training_compare": (THREE, compare_reward),
    "figS2_two_sources_winmoves": (TWO, winmoves),
    "figS3_two_sources_training_compare": (TWO, compare_reward),
    "figS4_two_sources_training_compare_winmoves": (TWO, compare_winmoves),
    "figS5_three_sources_training_compare_winmoves": (THREE, compare_winmoves),
    **{f"figS{6 + i}_frechet_case{i + 1}": ([f"case{i + 1}"], frechet_fig) for i in range(5)},
    **{f"figS{11 + i}_action_types_case{i + 1}": ([f"case{i + 1}"], action_types)
       for i in range(5)},
    "figS16_seed_sensitivity": (["case1"], seeds_fig),
    "fig_optimality_gap": (ALL, optimality_gap),
    "fig_paths_overview": (ALL, paths_overview),
}

_W = "Curves: moving average over {window} episodes, mean over seeds with a 95 % t-interval band."
CAPTIONS = {
    "fig2_reward_function": "Paper Fig. 2: the radiation-aware reward (eq. 2, n = Γ = 1) for "
    "two unit sources at (2, 0) and (7, 7): (a) the exposure term, (b) the exit term n / R_e "
    "(10 at E), (c) the reward, exit term minus exposure term. Grey: source cells.",
    "fig3_two_sources": "Paper Fig. 3: Cases I and II. (a) Exposure field with the Dijkstra "
    "path (a dot per step; for Case II also the wall-hugging path, dashed white); (b) visit "
    "density of training ({variant}, all seeds) with contours of log visits; (c) average "
    "reward per step against episodes, ground truth dashed. " + _W,
    "fig4_three_sources": "Paper Fig. 4: Cases III, IV and V. Exposure field with the "
    "Dijkstra path(s) (Case V: both tied paths), and visit density of training ({variant}, all "
    "seeds) with contours.",
    "fig5_three_sources_reward": "Paper Fig. 5: Cases III-V with {variant}: (a) return per "
    "episode against episodes, Dijkstra return dashed; (b) % of wins; (c) steps of each "
    "winning episode against its index (faint; solid: its moving average over {window} winning "
    "episodes, one colour per seed), Dijkstra steps dashed. " + _W,
    "fig6_strength_variation": "Paper Fig. 6: V1, V2, V3 (S1 and S2 raised twenty-fold in "
    "turn): the trained agent's most frequent winning greedy path ({variant}, over seeds; black "
    "dashed) on the exposure field; A, B, C, ... mark the diversion points, where the path's "
    "heading changes.",
    "fig7_training_compare": "Paper Fig. 7: Cases III-V, reward per step against episodes for "
    "the six exploration x sync variants; ground truth dashed. " + _W,
    "figS2_two_sources_winmoves": "Paper Fig. S2: Cases I and II with {variant}: % of wins "
    "against episodes and steps of each winning episode (faint; solid: moving average over "
    "{window} winning episodes, one colour per seed), Dijkstra steps dashed. " + _W,
    "figS3_two_sources_training_compare": "Paper Fig. S3: Cases I and II, reward per step "
    "against episodes for the six variants; ground truth dashed. " + _W,
    "figS4_two_sources_training_compare_winmoves": "Paper Fig. S4: Cases I and II, % of wins "
    "and steps per episode for the six variants; Dijkstra steps dashed. " + _W,
    "figS5_three_sources_training_compare_winmoves": "Paper Fig. S5: Cases III-V, % of wins and "
    "steps per episode for the six variants; Dijkstra steps dashed. " + _W,
    **{f"figS{6 + i}_frechet_case{i + 1}": f"Paper Fig. S{6 + i}: Case {'I II III IV V'.split()[i]},"
       " histogram and kernel density of the Fréchet distance between each training trajectory "
       "(all episodes, all seeds) and the Dijkstra path; rows exp_v, exp_r, exp_pr; columns S_v, "
       "S_improv." for i in range(5)},
    **{f"figS{11 + i}_action_types_case{i + 1}": f"Paper Fig. S{11 + i}: Case "
       f"{'I II III IV V'.split()[i]}, per-cell counts of the moves of each action type during "
       "training (random r, model-directed nr, converted p/f), by the cell they were taken "
       "from, summed over seeds and both syncs; rows exp_pr, exp_r, exp_v." for i in range(5)},
    "figS16_seed_sensitivity": "Paper Fig. S16: Case I with {variant}, the convergence curve "
    "(reward per step, moving average over {window} episodes) of each of the five seeds; "
    "ground truth dashed.",
    "fig_optimality_gap": "Beyond the paper: per case, the discounted return (γ = 0.9) of the "
    "final greedy path of each variant against the Dijkstra path's (dashed) and the certified "
    "optimum of the agent's objective over paths that exit within the move limit (green). "
    "Dots: seeds whose greedy path reaches E, with their mean ± s.d.; crosses: seeds whose "
    "greedy path misses E (its return is not comparable with the optimum's and can lie above "
    "it); k/n under each variant: seeds reaching E.",
    "fig_paths_overview": "Beyond the paper: per case, the exposure field with the Dijkstra "
    "path (cyan), the certified optimum of the agent's discounted return (green dashed) and the "
    "trained greedy paths of the case's best variant over all seeds (black, offset slightly); "
    "best as in Table II: the highest mean reward per step among the variants that are not DNC.",
}


def caption(name: str, window: int, variant: str) -> str:
    """The report caption of figure ``name`` (plain text)."""
    e, s = variant.split("-")
    return CAPTIONS[name].format(window=window, variant=variant_label((e, s)))


def draw(name: str, R: Results, out) -> None:
    """Draw figure ``name`` from ``R`` into the PNG ``out`` (written atomically)."""
    cases, fn = FIGURES[name]
    fig = fn(R, cases)
    plt = _plt()
    atomic_write(Path(out), lambda t: fig.savefig(t, format="png", bbox_inches="tight"))
    plt.close(fig)
