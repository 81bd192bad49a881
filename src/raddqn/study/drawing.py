"""What every figure draws alike, without pandas or scipy: matplotlib set up (imported when a
figure is drawn, not with this module), a floor's axes, its fields, its S, E and sources, the
paths in their styles, the tags by which :mod:`raddqn.study.figure_data` reads the drawn
artists, and :func:`floor_map`, one floor drawn like Fig. 3a (``raddqn floors show --png``).

:mod:`raddqn.study.figures` draws the paper's figures with these.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import atomic_write
from ..world.reward import exposure_field

__all__ = ["BAND", "NAME", "SKIP", "DIJKSTRA", "DIJKSTRA_STYLES", "OPTIMUM", "TRAINED",
           "floor_map", "draw_floor_map"]

#: attribute that ties a mean line to its band: ``(lo, hi)`` arrays, set where it is drawn
BAND = "raddqn_band"
#: attribute that names, in the table only, an artist that has no legend entry
NAME = "raddqn_name"
#: attribute that marks an artist whose values already sit in other rows (a band's polygon,
#: an error bar's caps)
SKIP = "raddqn_skip"
#: the paths, drawn alike in every figure: Dijkstra (tied paths: solid, dashed, dotted), the
#: certified optimum of the agent's objective, the trained greedy path
DIJKSTRA = {"color": "cyan"}
DIJKSTRA_STYLES = ("-", "--", ":")
OPTIMUM = {"color": "lime", "ls": "--"}
TRAINED = {"color": "black", "ls": "--"}  # with a white outline, visible on dark and light cells


def _plt():
    """matplotlib.pyplot, set up for the figures (imported here, when a figure is drawn: the
    commands that draw nothing load none of matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "savefig.dpi": 150, "font.size": 9,
                         "axes.titlesize": 10})
    return plt


def _grid_axes(ax, n, m=None):
    m = n if m is None else m
    ax.set_xlim(-0.5, n - 0.5)
    ax.set_ylim(-0.5, m - 0.5)
    ax.set_xticks(range(n))
    ax.set_yticks(range(m))
    ax.set_xlabel("x (cell)")
    ax.set_ylabel("y (cell)")
    ax.set_aspect("equal")


def _marks(ax, case, colour="white", strengths=False):
    for (x, y), t in ((case.start, "S"), (case.exit, "E")):
        ax.text(x, y, t, ha="center", va="center", fontsize=11, fontweight="bold", color=colour,
                bbox={"boxstyle": "round,pad=0.15", "fc": "black", "alpha": 0.5, "lw": 0})
    for s in case.sources:
        (star,) = ax.plot(*s.pos, marker="*", ms=13, color="yellow", mec="black", mew=0.8,
                          ls="none")
        setattr(star, NAME, f"source {s.name} (strength {s.strength:g})")
        if strengths:
            ax.annotate(f"{s.name} ({s.strength:g})", s.pos, xytext=(0, -13),
                        textcoords="offset points", ha="center", fontsize=7, color="black",
                        bbox={"boxstyle": "round,pad=0.12", "fc": "yellow", "alpha": 0.85,
                              "lw": 0})


def _field(ax, fig, case, values, label, log=True, cmap="magma", vmin=None, vmax=None):
    from matplotlib.colors import LogNorm

    v = np.where(np.isfinite(values), values, np.nan)
    for x, y in case.walls:  # walls are drawn like sources' cells: dark, no value
        v[y, x] = np.nan
    m = np.ma.masked_invalid(v)
    pos = m[m > 0]
    norm = LogNorm(vmin=max(pos.min(), 1e-3), vmax=pos.max()) if log and pos.size else None
    kw = {} if norm is not None else {"vmin": vmin, "vmax": vmax}
    cm = _plt().get_cmap(cmap).with_extremes(bad="#2b2b2b")
    n, rows = case.width, case.height
    im = ax.imshow(m, origin="lower", extent=(-0.5, n - 0.5, -0.5, rows - 0.5), cmap=cm,
                   norm=norm, **kw)
    if m.count():  # an empty field (vanilla exploration's converted moves) gets no scale
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label=label)
    _grid_axes(ax, n, rows)
    return im


def _exposure(ax, fig, case):
    return _field(ax, fig, case, exposure_field(case), "exposure Σ S$_i$/d$^2$ (a.u.)")


def _path(ax, path, outline=False, name=None, **kw):
    """Draw a path of cells; ``name`` names an unlabelled one in the source data."""
    from matplotlib import patheffects

    p = np.asarray(path)
    style = {"marker": "o", "ms": 3.5, "lw": 1.6, **kw}
    if outline:  # a white rim keeps a dark line visible on dark cells
        style["path_effects"] = [patheffects.withStroke(linewidth=style["lw"] + 1.8,
                                                        foreground="white")]
    (line,) = ax.plot(p[:, 0], p[:, 1], **style)
    if name is not None:
        setattr(line, NAME, name)


def floor_map(case, dijkstra: dict, title: str | None = None):
    """A floor drawn like Fig. 3a: the exposure field (log scale, a.u.), the walls (grey),
    the sources with their strengths, S, E and the Dijkstra path(s) (``dijkstra``: the dict
    of :func:`raddqn.world.ground_truth.dijkstra`)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator

    plt = _plt()
    n, rows = case.width, case.height
    side = min(11.0, 3.2 + 0.2 * max(n, rows))
    fig, ax = plt.subplots(figsize=(side * n / max(n, rows) + 1.4, side * rows / max(n, rows)))
    _exposure(ax, fig, case)
    if case.walls:
        wall = np.zeros(case.shape)
        for x, y in case.walls:
            wall[y, x] = 1
        ax.imshow(np.ma.masked_equal(wall, 0), origin="lower", cmap=ListedColormap(["#b0b0b0"]),
                  extent=(-0.5, n - 0.5, -0.5, rows - 0.5), vmin=0, vmax=1)
    paths = dijkstra["paths"] or [dijkstra["path"]]
    for i, path in enumerate(paths[:3]):
        _path(ax, path, **DIJKSTRA, ls=DIJKSTRA_STYLES[i],
              label="Dijkstra path" + (f" {i + 1} of {dijkstra['n_optimal']}"
                                       if dijkstra["n_optimal"] > 1 else "")
              + f" (exposure {dijkstra['exposure']:.2f}, {dijkstra['steps']} moves)"
              if i == 0 else None)
    _marks(ax, case, strengths=True)
    handles, _ = ax.get_legend_handles_labels()
    if case.walls:
        shield = ("" if case.transmission is None
                  else f", transmission {case.transmission:g} per wall cell")
        handles.append(Patch(fc="#b0b0b0", ec="none", label=f"wall{shield}"))
    handles.append(Patch(fc="#2b2b2b", ec="none", label="source cell (strength in a.u.)"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.08), fontsize=7,
              ncol=1, frameon=False)
    if max(n, rows) > 16:  # one tick a cell would crowd the axes
        ax.xaxis.set_major_locator(MaxNLocator(10, integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(10, integer=True))
    ax.set_title(title or f"{case.id}: exposure and the Dijkstra path")
    fig.tight_layout()
    return fig


def draw_floor_map(case, dijkstra: dict, out, title: str | None = None) -> None:
    """:func:`floor_map` into the PNG ``out``, written atomically."""
    fig = floor_map(case, dijkstra, title)
    atomic_write(Path(out), lambda t: fig.savefig(t, format="png", bbox_inches="tight"))
    _plt().close(fig)
