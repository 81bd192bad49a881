"""How the ground truth's cost grows with the floor, and the introduction's claim about it.

The paper's introduction says that Dijkstra-like methods suffer "exponential scaling in
computational cost with large number of grid points". :func:`measure` times the ground truth
(:mod:`raddqn.world.ground_truth`) on open N x N floors (:func:`open_floor`: two sources placed
at fixed fractions of the side, S and E in opposite corners, the families' move cap of three
moves per side), each part on its own:

``dijkstra``       the grid graph built and networkx's Dijkstra path found (paper section II-C);
``tied paths``     the tied minimum-exposure paths: the tight-edge DAG, their count and at most
                   :data:`~raddqn.world.ground_truth.MAX_LISTED_PATHS` of them listed;
``optimum``        the certified optimum of the agent's objective, under the default time
                   budget (stopped uncertified where it runs out: marked, never hidden).

A size is timed only while the previous size of that part took at most ``limit`` seconds (a
minute by default). :func:`fit` fits two models to each part's times by least squares on the
logarithm of the time: a power law ``t = a P^b`` in the number of grid points P = N^2 and an
exponential ``t = a e^(c P)``. The claim's rule (:func:`exponential_claim`): it **holds** when
the exponential model fits Dijkstra's times better (a smaller residual sum of squares of
log t) than the power law, and **does not hold** otherwise; the power law's exponent is
reported beside it. Only sizes whose time is at least :data:`MIN_SECONDS` enter a fit (below
it, fixed overheads dominate).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import networkx as nx
import numpy as np
import pandas as pd

from ..world import ground_truth as gt
from ..world.budgets import DEFAULT_TIME_BUDGET
from ..world.floors import floor_from_dict
from .bundle import machine_name
from .defaults import SCALING_LIMIT_S, SCALING_SIZES
from .drawing import _plt

__all__ = ["PARTS", "TIMINGS", "FIGURE", "open_floor", "measure", "fit",
           "exponential_claim", "scaling_figure", "CLAIM"]

PARTS = ("dijkstra", "tied paths", "optimum")
#: the shortest time that enters a fit (seconds)
MIN_SECONDS = 1e-3
#: the committed timings (``raddqn scaling measure --out``), from which the workflow draws the
#: figure and judges the claim
TIMINGS = "paper_figures/timings/ground_truth_scaling.csv"
#: the figure drawn from them
FIGURE = "fig_scaling_ground_truth"
#: the claim, as the paper comparison names it
CLAIM = ("Dijkstra's cost grows exponentially with the number of grid points (introduction)")


def open_floor(n: int):
    """An open ``n`` x ``n`` floor: S at the top left, E at the bottom right, a source of
    strength 10 at (n/4, 3n/5) and one of strength 5 at (7n/10, 3n/10), no walls, a move cap
    of 3 n."""
    return floor_from_dict({
        "title": f"open {n} x {n} floor", "size": [n, n], "start": [0, n - 1],
        "exit": [n - 1, 0], "max_moves": 3 * n,
        "sources": [{"name": "A", "pos": [n // 4, (3 * n) // 5], "strength": 10.0},
                    {"name": "B", "pos": [(7 * n) // 10, (3 * n) // 10], "strength": 5.0}],
        "walls": []}, floor_id=f"open-{n}")


def _timed(fn: Callable[[], object], min_total: float = 0.2, most: int = 20):
    """The fastest of repeated calls of ``fn`` (repeated until ``min_total`` seconds or
    ``most`` calls), its result and the number of calls."""
    best, calls, total, out = float("inf"), 0, 0.0, None
    while calls < most and (calls == 0 or total < min_total):
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        best, total, calls = min(best, dt), total + dt, calls + 1
    return best, out, calls


def measure(sizes: Sequence[int] = SCALING_SIZES, limit: float = SCALING_LIMIT_S,
            time_budget: float | None = DEFAULT_TIME_BUDGET,
            say: Callable[[str], None] = print) -> pd.DataFrame:
    """One row per part and size timed: ``part``, ``n``, ``grid_points``, ``seconds`` (the
    fastest of the calls made), ``calls``, and for the optimum ``certified``, ``method`` and
    ``gap``; ``machine`` names the processor."""
    rows, slow = [], set()
    machine = machine_name()
    for n in sizes:
        case = open_floor(n)
        mm = case.max_moves

        def dijkstra(case=case):
            g = gt.graph(case)
            return g, nx.dijkstra_path(g, case.start, case.exit, weight="weight")

        def tied(case=case):
            g = gt.graph(case)
            dag = gt._tied_dag(g, case.start, case.exit)
            count = gt._count_paths(dag, case.start, case.exit)
            listed = []
            for p in nx.all_simple_paths(dag, case.start, case.exit):
                listed.append(p)
                if len(listed) >= gt.MAX_LISTED_PATHS:
                    break
            return count

        parts = {"dijkstra": dijkstra, "tied paths": tied,
                 "optimum": lambda case=case, mm=mm: gt.optimum(
                     case, max_moves=mm, node_budget=10 ** 12, time_budget=time_budget)}
        for part, fn in parts.items():
            if part in slow:
                continue
            if part == "tied paths":  # the graph is built inside: time it apart and subtract
                build, _, _ = _timed(lambda case=case: gt.graph(case))
                s, out, calls = _timed(fn)
                s = max(s - build, 0.0)
            else:
                s, out, calls = _timed(fn)
            row = {"part": part, "n": n, "grid_points": n * n, "seconds": s, "calls": calls,
                   "certified": None, "method": None, "gap": None, "machine": machine}
            if part == "optimum":
                row.update({"certified": bool(out["certified"]), "method": out["method"],
                            "gap": out.get("gap", 0.0)})
            rows.append(row)
            say(f"  {part:10s} N = {n:3d}: {s:.4g} s" + (
                "" if part != "optimum" else f" ({out['method']}, certified {out['certified']})"))
            if s > limit:
                slow.add(part)
    return pd.DataFrame(rows)


def fit(times: pd.DataFrame) -> pd.DataFrame:
    """Per part: the power law's exponent ``b`` (t = a P^b) and the exponential's rate ``c``
    (t = a e^(c P)) fitted to log t by least squares over the sizes of at least
    :data:`MIN_SECONDS`, with the power law's log a (``intercept``), each model's residual sum
    of squares of log t, the points used and their range of P (NaN where fewer than
    three)."""
    out = []
    for part, g in times.groupby("part", sort=False):
        g = g[g["seconds"] >= MIN_SECONDS]
        row = {"part": part, "points": len(g), "exponent": np.nan, "intercept": np.nan,
               "power_rss": np.nan, "rate": np.nan, "exponential_rss": np.nan,
               "p_min": g["grid_points"].min(), "p_max": g["grid_points"].max()}
        if len(g) >= 3:
            y = np.log(g["seconds"].to_numpy(float))
            p = g["grid_points"].to_numpy(float)
            for key, x in (("power", np.log(p)), ("exponential", p)):
                A = np.column_stack([np.ones_like(x), x])
                coef, *_ = np.linalg.lstsq(A, y, rcond=None)
                rss = float(np.sum((y - A @ coef) ** 2))
                row[f"{key}_rss"] = rss
                row["exponent" if key == "power" else "rate"] = float(coef[1])
                if key == "power":
                    row["intercept"] = float(coef[0])
        out.append(row)
    return pd.DataFrame(out)


def exponential_claim(times: pd.DataFrame) -> tuple[str, str]:
    """The introduction's claim judged from the measured Dijkstra times (the module's rule):
    (verdict, evidence)."""
    f = fit(times).set_index("part")
    if "dijkstra" not in f.index or not f.loc["dijkstra", "points"] >= 3:
        return "not testable", "fewer than three timed sizes of Dijkstra"
    r = f.loc["dijkstra"]
    d = times[times["part"] == "dijkstra"]
    holds = r["exponential_rss"] < r["power_rss"]
    ev = (f"Dijkstra timed on open N x N floors, N = {d['n'].min()}-{d['n'].max()} "
          f"({d['grid_points'].min()}-{d['grid_points'].max()} grid points, "
          f"{d['seconds'].min():.3g}-{d['seconds'].max():.3g} s): a power law t ~ P^"
          f"{r['exponent']:.2f} fits log t with residual {r['power_rss']:.3g}, an exponential "
          f"t ~ e^(cP) with {r['exponential_rss']:.3g}; rule: holds when the exponential fits "
          "better")
    return ("holds" if holds else "does not hold"), ev


def scaling_figure(times: pd.DataFrame):
    """The log-log figure of the parts' times against the grid points: Dijkstra and the tied
    paths with their fitted power laws (dashed), the optimum with the sizes that needed the
    branch and bound (squares) and those it stopped uncertified (open circles)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    f = fit(times).set_index("part")
    colours = {"dijkstra": "#1565c0", "tied paths": "#6a1b9a", "optimum": "#c62828"}
    names = {"dijkstra": "Dijkstra", "tied paths": "tied paths", "optimum": "certified optimum"}
    for part, g in times.groupby("part", sort=False):
        c = colours.get(part, "black")
        b = f.loc[part, "exponent"]
        if part == "optimum":  # no one power law: the DP, then the branch and bound
            ax.plot(g["grid_points"], g["seconds"], "-o", color=c, ms=4,
                    label=f"{names[part]} (dots: by the DP alone)")
            bb = g[g["method"] == "branch-and-bound"]
            if len(bb):
                ax.plot(bb["grid_points"], bb["seconds"], "s", color=c, ms=6,
                        label="optimum by the branch and bound")
            un = g[g["certified"].astype(str).str.lower() == "false"]
            if len(un):
                ax.plot(un["grid_points"], un["seconds"], "o", mfc="white", mec=c, ms=10,
                        label="optimum stopped uncertified (time budget)")
            continue
        label = names.get(part, part) + ("" if np.isnan(b) else f" (fit: t ~ P^{b:.2f})")
        ax.plot(g["grid_points"], g["seconds"], "-o", color=c, label=label, ms=4)
        if not np.isnan(b):
            xs = np.array([f.loc[part, "p_min"], f.loc[part, "p_max"]], dtype=float)
            ax.plot(xs, np.exp(f.loc[part, "intercept"]) * xs ** b, "--", color=c, lw=1,
                    label="_" + part + " fit")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("grid points P = N² (open N x N floor)")
    ax.set_ylabel("wall time (s, fastest of repeated calls)")
    machine = times["machine"].iloc[0] if len(times) else ""
    ax.set_title(f"The ground truth's cost against the floor's size\n({machine})")
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=7.5, loc="lower right")
    return fig
