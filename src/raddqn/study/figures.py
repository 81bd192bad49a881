"""The paper's figures (and two it lacked), rebuilt from the workflow's outputs.

Each figure is a function of a :class:`Results` view of the workflow's output tree
(``ground_truth/``, ``summary/{case}/``, ``runs/``) and writes one PNG. :data:`FIGURES` maps the
target name (``paper_figures/NAME.png``) to the cases it needs and the function that draws it;
:data:`CAPTIONS` holds the paper's captions adapted to what we show.

Conventions: the paper's frame (x right, y up), S and E marked, sources as stars; curves are
moving averages over ``window`` episodes, averaged over seeds, with a band of the study's
confidence interval over seeds at each episode (:func:`raddqn.study.stats.combination_intervals`:
:data:`raddqn.study.defaults.INTERVAL_METHOD` at :data:`raddqn.study.defaults.CONFIDENCE`, 95 % Student t; the
paper shows single runs).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd

from ..agent.hyper import VARIANTS, variant_label
from ..agent.run_id import RunId
from ..files import atomic_write
from ..world.cases import get_case
from ..world.reward import RewardConfig, exposure_field, path_exposure, reward_field
from .defaults import CONFIDENCE, FIGURE_VARIANT, INTERVAL_METHOD, PAPER_CASES, WINDOW
from .drawing import (
    BAND,
    DIJKSTRA,
    DIJKSTRA_STYLES,
    NAME,
    OPTIMUM,
    SKIP,
    TRAINED,
    _exposure,
    _field,
    _marks,
    _path,
    _plt,
)
from .figure_data import write_figure_data
from .stats import combination_intervals, moving_average
from .tables import CASE_LABELS, table2

__all__ = ["FIGURES", "CAPTIONS", "Results", "draw"]

#: one colour per exploration; S_v solid, S_improv dashed (training-compare figures)
EXPLORATION_COLOURS = {"vanilla": "#616161", "partial": "#1565c0", "restricted": "#c62828"}
SYNC_STYLES = {"vanilla": "-", "improvised": "--"}
COLOURS = {v: EXPLORATION_COLOURS[v[0]] for v in VARIANTS}


def episodes_file(summary_dir) -> Path:
    """A case's per-episode table in ``summary_dir``: the workflow's ``episodes.csv.gz``, or
    the bundle's ``episodes.csv.xz`` (:mod:`raddqn.study.bundle`); the first when neither exists."""
    gz, xz = Path(summary_dir, "episodes.csv.gz"), Path(summary_dir, "episodes.csv.xz")
    return xz if xz.exists() and not gz.exists() else gz


class Results:
    """Read-only view of a workflow output root (``results/`` or ``results/quick/``) or of the
    published bundle (``paper_figures/data/``), which has the same tree."""

    def __init__(self, root, cases_file=None, window: int = WINDOW,
                 variant: str = FIGURE_VARIANT):
        self.root, self.cases_file, self.window = Path(root), cases_file, window
        #: None: each case's Table II best; else one (exploration, sync) for every case
        self.variant = None if variant == "best" else tuple(variant.split("-"))

    def representative(self, cid) -> tuple[tuple[str, str], bool]:
        """The variant a single-variant figure shows for ``cid`` and whether it is DNC: the
        configured one, or Table II's best non-DNC variant (only when every variant is DNC,
        the best of those, said so in the title)."""
        if self.variant is not None:
            return self.variant, self.dnc(cid, self.variant)
        return _best_of(self.table(cid))

    @cache  # noqa: B019
    def table(self, cid) -> pd.DataFrame:
        """The case's Table II rows (means and DNC flags; the intervals are not used here)."""
        return table2(self.runs(cid), "mean_reward_per_step", [cid], resamples=10)

    def dnc(self, cid, variant) -> bool:
        return bool(_sel(self.table(cid), variant)["dnc"].any())

    def variant_title(self, cid, variant) -> str:
        """"exp_r & S_v, 4/5 seeds reach E" (", DNC" when it did not converge)."""
        sel = _sel(self.runs(cid), variant)
        return (f"{_vname(variant)}, {int(sel['greedy_won'].astype(bool).sum())}/{len(sel)} "
                f"seeds reach E{', DNC' if self.dnc(cid, variant) else ''}")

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
        return pd.read_csv(episodes_file(self.root / "summary" / cid))

    def seeds(self, cid) -> list[int]:
        return sorted(self.runs(cid)["seed"].unique())

    def visits(self, cid, variant, key="all") -> np.ndarray:
        e, s = variant
        out = None
        for seed in self.seeds(cid):
            with np.load(RunId.of(cid, e, s, seed).directory(self.root / "runs")
                         / "visits.npz") as d:
                out = d[key].astype(float) if out is None else out + d[key]
        return out


# -------------------------------------------------------------------------------- helpers --
def _no_data(ax, text):
    """Say in words why a panel is empty."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=9,
            wrap=True, bbox={"fc": "white", "ec": "0.6"})
    if not ax.images:  # no field under it: no axis scale either
        ax.set_xticks([])
        ax.set_yticks([])


def _ground_truth_paths(ax, gt, dijkstra_label="Dijkstra path"):
    """The Dijkstra path(s) and, where it differs from them, the certified optimum."""
    paths = gt["dijkstra"]["paths"] or [gt["dijkstra"]["path"]]
    for i, p in enumerate(paths):
        _path(ax, p, **DIJKSTRA, ls=DIJKSTRA_STYLES[i % 3],
              label=dijkstra_label + (f" {i + 1}" if len(paths) > 1 else ""))
    opt = gt["optimum"]["path"]
    if all(list(map(list, opt)) != list(map(list, p)) for p in paths):
        _path(ax, opt, **OPTIMUM, ms=2.5, label="certified optimum (agent's objective)")


def _band(ax, curves: np.ndarray, x=None, label=None, colour=None, lw=1.4, ls="-",
          clip=None, alpha=0.2):
    """Mean over rows (seeds) with the study's confidence interval over them at each column as
    a band, clipped to ``clip``."""
    curves = np.atleast_2d(curves)
    x = np.arange(1, curves.shape[1] + 1) if x is None else x
    mean = curves.mean(0)
    (line,) = ax.plot(x, mean, label=label, color=colour, lw=lw, ls=ls,
                      marker="." if len(x) <= 3 else None)  # a curve of one point stays visible
    n = curves.shape[0]
    if n > 1:
        _, lo, hi = combination_intervals([curves.T], [1.0], CONFIDENCE, INTERVAL_METHOD)
        if clip is not None:
            lo, hi = np.clip(lo, *clip), np.clip(hi, *clip)
        poly = ax.fill_between(x, lo, hi, color=colour, alpha=alpha, lw=0)
        setattr(line, BAND, (lo, hi))  # the source data: the band on its line's rows
        setattr(poly, SKIP, True)


def _fit_to_lines(ax, pad=0.08):
    """Y limits that show every line (the means and reference lines) in full; a wide band of
    few seeds then runs off the axes instead of squashing the curves."""
    ys = [np.asarray(ln.get_ydata(), dtype=float) for ln in ax.get_lines()]
    ys = np.concatenate([y[np.isfinite(y)] for y in ys if y.size]) if ys else np.zeros(0)
    if ys.size:
        lo, hi = float(ys.min()), float(ys.max())
        span = hi - lo or 1.0
        ax.set_ylim(lo - pad * span, hi + pad * span)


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


def _variant_label_line(R, cid, v):
    """A curve's legend entry: the variant, "DNC" when it did not converge."""
    return _vname(v) + (" (DNC)" if R.dnc(cid, v) else "")


def fig3(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 3, figsize=(15, 4.4 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        case, gt = R.case(cid), R.gt(cid)
        v, _ = R.representative(cid)
        _exposure(row[0], fig, case)
        _ground_truth_paths(row[0], gt)
        if cid == "case2":
            n = case.grid_size
            wall = [(x, n - 1) for x in range(n)] + [(n - 1, y) for y in range(n - 2, -1, -1)]
            _path(row[0], wall, color="white", ls="--", marker=None,
                  label=f"wall-hugging path (exposure {path_exposure(case, wall):.2f})")
        _marks(row[0], case)
        row[0].legend(loc="lower left", fontsize=7)
        row[0].set_title(f"(a) {CASE_LABELS[cid]}: exposure and ground truth")
        _density(row[1], fig, R, cid, v)
        ep = _sel(R.episodes(cid), v)
        _band(row[2], _per_seed(ep, "return_per_step", R.window), label=_vname(v),
              colour=COLOURS[v])
        _gt_line(row[2], gt["dijkstra"]["reward_per_step"])
        _fit_to_lines(row[2])
        row[2].set_xlabel("episode")
        row[2].set_ylabel(f"reward per step (moving average, {R.window} episodes)")
        row[2].set_title(f"(c) {CASE_LABELS[cid]}: average reward per step\n"
                         f"{R.variant_title(cid, v)}")
        row[2].legend(fontsize=7)
    fig.tight_layout()
    return fig


def _density(ax, fig, R, cid, variant):
    case = R.case(cid)
    v = R.visits(cid, variant)
    _field(ax, fig, case, np.where(v > 0, v, np.nan), "visits (all episodes, all seeds)",
           cmap="viridis")
    xs, ys = np.arange(case.width), np.arange(case.height)
    if np.nanmax(v) > 0:
        level = np.log10(v + 1)
        for src in case.sources:  # a source cell is never visited: no contour around it
            level[src.pos[1], src.pos[0]] = np.nan
        ax.contour(xs, ys, np.ma.masked_invalid(level), levels=6, colors="white",
                   linewidths=0.6)
    _marks(ax, case)
    ax.set_title(f"(b) {CASE_LABELS[cid]}: visit density\n{R.variant_title(cid, variant)}")


def fig4(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 2, figsize=(10.5, 4.5 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        case, gt = R.case(cid), R.gt(cid)
        _exposure(row[0], fig, case)
        _ground_truth_paths(row[0], gt)
        _marks(row[0], case)
        row[0].legend(loc="lower left", fontsize=7)
        row[0].set_title(f"(a) {CASE_LABELS[cid]}: exposure and ground truth")
        _density(row[1], fig, R, cid, R.representative(cid)[0])
    fig.tight_layout()
    return fig


def fig5(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 3, figsize=(15, 3.8 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        gt = R.gt(cid)
        v, _ = R.representative(cid)
        ep = _sel(R.episodes(cid), v)
        _band(row[0], _per_seed(ep, "return", R.window), label=_vname(v), colour=COLOURS[v])
        _gt_line(row[0], gt["dijkstra"]["return"])
        _fit_to_lines(row[0])
        row[0].set_ylabel(f"return per episode (moving avg, {R.window})")
        row[0].set_title(f"(a) {CASE_LABELS[cid]}: cumulative reward\n"
                         f"{R.variant_title(cid, v)}")
        _wins(row[1], ep, R, f"(b) {CASE_LABELS[cid]}: % of wins", v)
        _winsteps(row[2], ep, gt, R.window)
        row[2].set_title(f"(c) {CASE_LABELS[cid]}: steps of winning episodes")
        row[0].set_xlabel("episode")
        row[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def _wins(ax, ep, R, title, variant):
    _band(ax, _per_seed(ep, "win", R.window, 100.0), colour=COLOURS[variant],
          label=_vname(variant), clip=(0, 100))
    ax.set_ylim(-2, 102)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"wins (%, moving avg, {R.window})")
    ax.set_title(title)
    ax.legend(fontsize=7)


def _win_steps(g: pd.DataFrame) -> np.ndarray:
    """The steps of one seed's winning episodes, in episode order."""
    return g[g["win"] == 1].sort_values("episode")["steps"].to_numpy()


def _winsteps(ax, ep, gt, window):
    from matplotlib.ticker import MaxNLocator

    drawn = 0
    for seed, g in ep.groupby("seed"):
        w = _win_steps(g)
        if not len(w):
            continue
        drawn += 1
        i = np.arange(1, len(w) + 1)
        (line,) = ax.plot(i, moving_average(w, window), lw=1.3, label=f"seed {seed}")
        setattr(line, NAME, f"seed {seed}, moving average")
        (each,) = ax.plot(i, w, lw=0.4, alpha=0.25, color=line.get_color())
        setattr(each, NAME, f"seed {seed}, each winning episode")
    if not drawn:
        _no_data(ax, "no seed won an episode")
        return
    _gt_line(ax, gt["dijkstra"]["steps"], "Dijkstra steps")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("index of the winning episode")
    ax.set_ylabel(f"steps (moves; faint: each, solid: moving avg, {window})")
    ax.legend(fontsize=6, ncol=2)


def fig6(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.8), squeeze=False)
    for ax, cid in zip(axes[0], cases, strict=True):
        case = R.case(cid)
        _exposure(ax, fig, case)
        v, _ = R.representative(cid)
        path = _modal_path(_sel(R.runs(cid), v))
        if path:
            _path(ax, path, outline=True, lw=2, ms=3, name="most frequent winning greedy path",
                  **TRAINED)
            for k, i in enumerate(_turns(path)):
                ax.annotate(chr(65 + k), path[i], xytext=(6, 6), textcoords="offset points",
                            fontsize=10, fontweight="bold", color="white",
                            bbox={"boxstyle": "circle,pad=0.15", "fc": "black", "lw": 0})
            ax.set_title(f"{CASE_LABELS[cid]}: most frequent winning greedy path\n"
                         f"{R.variant_title(cid, v)}", fontsize=9)
        else:
            _no_data(ax, f"no greedy path of {_vname(v)} reached E")
            ax.set_title(f"{CASE_LABELS[cid]}: {R.variant_title(cid, v)}", fontsize=9)
        _marks(ax, case, strengths=True)
    fig.tight_layout()
    return fig


def _turns(path) -> list[int]:
    """Indices of the cells where the path's heading changes (diversion points)."""
    p = np.asarray(path)
    d = np.diff(p, axis=0)
    return [i for i in range(1, len(d)) if not np.array_equal(d[i], d[i - 1])]


def _variant_curves(ax, R, cid, column, scale=1.0, clip=None):
    """One curve per variant: colour the exploration, S_v solid, S_improv dashed."""
    eps = R.episodes(cid)
    for v in VARIANTS:
        ep = _sel(eps, v)
        if len(ep):
            _band(ax, _per_seed(ep, column, R.window, scale),
                  label=_variant_label_line(R, cid, v), colour=COLOURS[v],
                  ls=SYNC_STYLES[v[1]], lw=1.2, clip=clip, alpha=0.06)


def compare_reward(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.2), squeeze=False)
    for ax, cid in zip(axes[0], cases, strict=True):
        _variant_curves(ax, R, cid, "return_per_step")
        _gt_line(ax, R.gt(cid)["dijkstra"]["reward_per_step"])
        _fit_to_lines(ax)
        ax.set_xlabel("episode")
        ax.set_ylabel(f"reward per step (moving avg, {R.window})")
        ax.set_title(CASE_LABELS[cid])
        ax.legend(fontsize=6)
    fig.tight_layout()
    return fig


def _winsteps_by_variant(ax, R, cid):
    """Steps of each winning episode against its index among the wins, per variant: the mean
    over the seeds that won (each seed's moving average cut to the fewest wins of them)."""
    eps = R.episodes(cid)
    top = float(eps["steps"].max()) if len(eps) else None  # the move limit: steps cannot pass it
    drawn = 0
    for v in VARIANTS:
        rows = [moving_average(_win_steps(g), R.window) for _, g in _sel(eps, v).groupby("seed")]
        rows = [r for r in rows if len(r)]
        if not rows:
            continue
        n = min(len(r) for r in rows)
        _band(ax, np.stack([r[:n] for r in rows]), colour=COLOURS[v], ls=SYNC_STYLES[v[1]],
              lw=1.2, label=f"{_vname(v)} ({len(rows)} seeds won)", clip=(0, top), alpha=0.06)
        drawn += 1
    if not drawn:
        _no_data(ax, "no variant won an episode")
        return
    _gt_line(ax, R.gt(cid)["dijkstra"]["steps"], "Dijkstra steps")
    _fit_to_lines(ax)
    ax.set_xlabel("index of the winning episode")
    ax.set_ylabel(f"steps of the winning episode (moving avg, {R.window})")
    ax.legend(fontsize=6)


def compare_winmoves(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(2, len(cases), figsize=(5.2 * len(cases), 7.4), squeeze=False)
    for j, cid in enumerate(cases):
        _variant_curves(axes[0][j], R, cid, "win", 100.0, clip=(0, 100))
        axes[0][j].set_ylabel(f"wins (%, moving avg, {R.window})")
        axes[0][j].set_ylim(-2, 102)
        axes[0][j].set_xlabel("episode")
        axes[0][j].set_title(CASE_LABELS[cid])
        axes[0][j].legend(fontsize=6)
        _winsteps_by_variant(axes[1][j], R, cid)
    fig.tight_layout()
    return fig


def winmoves(R: Results, cases):
    plt = _plt()
    fig, axes = plt.subplots(len(cases), 2, figsize=(11, 3.8 * len(cases)), squeeze=False)
    for row, cid in zip(axes, cases, strict=True):
        v, _ = R.representative(cid)
        ep = _sel(R.episodes(cid), v)
        _wins(row[0], ep, R, f"{CASE_LABELS[cid]}: % of wins\n{R.variant_title(cid, v)}", v)
        _winsteps(row[1], ep, R.gt(cid), R.window)
        row[1].set_title(f"{CASE_LABELS[cid]}: steps of winning episodes")
    fig.tight_layout()
    return fig


def frechet_fig(R: Results, cases):
    """Histograms and KDEs of each training episode's Fréchet distance to the Dijkstra path;
    where Dijkstra paths tie (Case V), to each tied path separately, so that an ensemble that
    follows both paths shows two humps (the distance to the nearer path would hide them)."""
    plt = _plt()
    import seaborn as sns

    (cid,) = cases
    eps = R.episodes(cid)
    tied = sorted(c for c in eps.columns if c.startswith("frechet_path"))
    columns = tied or ["frechet"]
    fig, axes = plt.subplots(3, 2, figsize=(9.5, 8.8), sharex=True)
    hi = float(eps[columns].max().max()) if len(eps) else 1.0
    palette = ["#00838f", "#ef6c00", "#6a1b9a"]
    for i, e in enumerate(("vanilla", "restricted", "partial")):
        for j, s in enumerate(("vanilla", "improvised")):
            ax = axes[i][j]
            sel = _sel(eps, (e, s))
            if not len(sel):
                _no_data(ax, f"{_vname((e, s))} not trained")
                continue
            for k, col in enumerate(columns):
                bars, lines = len(ax.patches), len(ax.lines)
                sns.histplot(sel[col], ax=ax, stat="density", binwidth=0.25, kde=True,
                             color=palette[k % 3] if tied else COLOURS[(e, s)], alpha=0.35,
                             kde_kws={"bw_adjust": 1.5},
                             label=f"to Dijkstra path {k + 1}" if tied else None)
                to = f"to Dijkstra path {k + 1}" if tied else "to the Dijkstra path"
                for p in ax.patches[bars:]:
                    setattr(p, NAME, f"{to}: histogram (density)")
                for ln in ax.lines[lines:]:
                    setattr(ln, NAME, f"{to}: KDE (density)")
            ax.set_xlim(0, hi + 0.5)
            ax.set_title(f"{_vname((e, s))}: {len(sel)} episodes")
            ax.set_xlabel("Fréchet distance to "
                          + ("each tied Dijkstra path" if tied else "the Dijkstra path")
                          + " (cells)")
            ax.set_ylabel("density")
            if tied:
                ax.legend(fontsize=7)
    fig.suptitle(f"{CASE_LABELS[cid]}: Fréchet distances of the path ensemble"
                 + (f" to each of the {len(tied)} tied Dijkstra paths" if tied else ""))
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
    v, _ = R.representative(cid)
    ep = _sel(R.episodes(cid), v)
    fig, ax = plt.subplots(figsize=(7, 4.4))
    for seed, g in ep.groupby("seed"):
        ax.plot(moving_average(g.sort_values("episode")["return_per_step"].to_numpy(),
                               R.window), lw=1, label=f"seed {seed}")
    _gt_line(ax, R.gt(cid)["dijkstra"]["reward_per_step"])
    ax.set_xlabel("episode")
    ax.set_ylabel(f"reward per step (moving avg, {R.window})")
    ax.set_title(f"{CASE_LABELS[cid]}: one curve per seed\n{R.variant_title(cid, v)}")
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
            name = _vname(v)
            if len(w):
                eb = ax.errorbar(i, w.mean(), yerr=w.std(ddof=1) if len(w) > 1 else 0,
                                 fmt="o", color=COLOURS[v], capsize=3)
                setattr(eb.lines[0], NAME, f"{name}: mean of the seeds reaching E")
                for cap in eb.lines[1]:
                    setattr(cap, SKIP, True)  # the bar's ends, already its lo and hi
                for bar in eb.lines[2]:
                    setattr(bar, NAME, f"{name}: ± s.d. of the seeds reaching E")
            (dots,) = ax.plot(np.full(len(w), i) + 0.15, w, ".", color=COLOURS[v], alpha=0.5,
                              ms=4)
            setattr(dots, NAME, f"{name}: seeds whose greedy path reaches E")
            (crosses,) = ax.plot(np.full(len(d) - len(w), i) + 0.15, d[~won], "x",
                                 color=COLOURS[v], ms=4,
                                 label="greedy path misses E" if k == 0 and i == 0 else None)
            setattr(crosses, NAME, f"{name}: seeds whose greedy path misses E")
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
    return _best_of(table2(runs, "mean_reward_per_step", [cid], resamples=10))


def _best_of(t: pd.DataFrame) -> tuple[tuple[str, str], bool]:
    """:func:`_best_variant` of a case's Table II rows."""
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
    for cid, ax in panels:
        case, gt, runs = R.case(cid), R.gt(cid), R.runs(cid)
        _exposure(ax, fig, case)
        best, _ = _best_of(R.table(cid))
        _ground_truth_paths(ax, gt, "Dijkstra")
        sel = _sel(runs, best)
        for i, (p, seed) in enumerate(zip(_paths_of(sel), sel["seed"], strict=True)):
            _path(ax, np.asarray(p) + (i - 2) * 0.04, outline=True, lw=1.1, ms=0,
                  name=f"greedy path, seed {seed} (drawn offset by {(i - 2) * 0.04:+.2f})",
                  **{**TRAINED, "ls": "-"})
        _marks(ax, case, strengths=True)
        ax.set_title(f"{CASE_LABELS[cid]}, best: {R.variant_title(cid, best)}", fontsize=8)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], marker="o", ms=3.5, **DIJKSTRA, label="Dijkstra path (tied: dashed)"),
               Line2D([], [], marker="o", ms=2.5, **OPTIMUM,
                      label="certified optimum of the agent's objective (where it differs)"),
               Line2D([], [], color="black", lw=1.1, label="trained greedy paths, one per seed")]
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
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
_V = ("Curves of the six variants: colour the exploration (grey exp_v, blue exp_pr, red exp_r), "
      "solid S_v, dashed S_improv; (DNC) in the legend marks a variant that did not converge.")
_PATHS = ("Paths: Dijkstra cyan (tied paths solid, dashed), the certified optimum of the "
          "agent's objective green dashed where it differs, trained greedy paths black.")
CAPTIONS = {
    "fig2_reward_function": "Paper Fig. 2: the radiation-aware reward (eq. 2, n = Γ = 1) for "
    "two unit sources at (2, 0) and (7, 7): (a) the exposure term, (b) the exit term n / R_e "
    "(10 at E), (c) the reward, exit term minus exposure term. Grey: source cells.",
    "fig3_two_sources": "Paper Fig. 3: Cases I and II. (a) Exposure field with the Dijkstra "
    "path (a dot per step; for Case II also the wall-hugging path, dashed white) and the "
    "certified optimum where it differs; (b) visit density of training ({variant}, all "
    "seeds) with contours of log visits; (c) average reward per step against episodes, ground "
    "truth dashed. Each panel names its variant and how many seeds' greedy paths reach E. "
    + _W + " " + _PATHS,
    "fig4_three_sources": "Paper Fig. 4: Cases III, IV and V. Exposure field with the "
    "Dijkstra path(s) (Case V: both tied paths) and the certified optimum where it differs, "
    "and visit density of training ({variant}, all seeds) with contours. " + _PATHS,
    "fig5_three_sources_reward": "Paper Fig. 5: Cases III-V with {variant}: (a) return per "
    "episode against episodes, Dijkstra return dashed; (b) % of wins; (c) steps of each "
    "winning episode against its index (faint; solid: its moving average over {window} winning "
    "episodes, one colour per seed), Dijkstra steps dashed. " + _W,
    "fig6_strength_variation": "Paper Fig. 6: V1, V2, V3 (S1 and S2 raised twenty-fold in "
    "turn): the trained agent's most frequent winning greedy path ({variant}, over seeds; black "
    "dashed, white rim) on the exposure field, sources labelled with their strengths; A, B, "
    "C, ... mark the diversion points, where the path's heading changes.",
    "fig7_training_compare": "Paper Fig. 7: Cases III-V, reward per step against episodes for "
    "the six exploration x sync variants; ground truth dashed. " + _W + " " + _V,
    "figS2_two_sources_winmoves": "Paper Fig. S2: Cases I and II with {variant}: % of wins "
    "against episodes and steps of each winning episode (faint; solid: moving average over "
    "{window} winning episodes, one colour per seed), Dijkstra steps dashed. " + _W,
    "figS3_two_sources_training_compare": "Paper Fig. S3: Cases I and II, reward per step "
    "against episodes for the six variants; ground truth dashed. " + _W + " " + _V,
    "figS4_two_sources_training_compare_winmoves": "Paper Fig. S4: Cases I and II, % of wins "
    "against episodes (top) and steps of each winning episode against its index among the "
    "wins (bottom; mean over the seeds that won, each cut to the fewest wins) for the six "
    "variants; Dijkstra steps dashed. " + _W + " " + _V,
    "figS5_three_sources_training_compare_winmoves": "Paper Fig. S5: Cases III-V, % of wins "
    "against episodes (top) and steps of each winning episode against its index among the "
    "wins (bottom; mean over the seeds that won, each cut to the fewest wins) for the six "
    "variants; Dijkstra steps dashed. " + _W + " " + _V,
    **{f"figS{6 + i}_frechet_case{i + 1}": f"Paper Fig. S{6 + i}: Case {'I II III IV V'.split()[i]},"
       " histogram and kernel density of the Fréchet distance between each training trajectory "
       "(all episodes, all seeds) and the Dijkstra path"
       + ("; Case V's two Dijkstra paths tie, so the distance to each is drawn apart (an "
          "ensemble that follows both shows a hump near 0 in each colour)" if i == 4 else "")
       + "; rows exp_v, exp_r, exp_pr; columns S_v, S_improv." for i in range(5)},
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
    "path(s) (cyan, as in Figs. 3 and 4), the certified optimum of the agent's discounted "
    "return (green dashed, where it differs) and the trained greedy paths of the case's best "
    "variant over all seeds (black, offset slightly); best as in Table II: the highest mean "
    "reward per step among the variants that are not DNC.",
}


def caption(name: str, window: int, variant: str) -> str:
    """The report caption of figure ``name`` (plain text); ``variant`` "best" or
    EXPLORATION-SYNC, as the figure's ``Results``."""
    shown = ("each case's best non-DNC variant of Table II" if variant == "best"
             else variant_label(tuple(variant.split("-"))))
    return CAPTIONS[name].format(window=window, variant=shown)


def draw(name: str, R: Results, out, data=None) -> None:
    """Draw figure ``name`` from ``R`` into the PNG ``out`` and, when ``data`` is a path, its
    source data there (:mod:`raddqn.study.figure_data`); both written atomically."""
    cases, fn = FIGURES[name]
    fig = fn(R, cases)
    plt = _plt()
    if data is not None:
        write_figure_data(fig, data)
    atomic_write(Path(out), lambda t: fig.savefig(t, format="png", bbox_inches="tight"))
    plt.close(fig)
