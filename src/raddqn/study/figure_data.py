"""The source data of a drawn figure: every value it plots, as one tidy table.

Journals ask for a figure's "source data"; CI compares data instead of pixels. Rather than a
second, hand-kept table per figure (which could drift from the drawing), the table is read off
the drawn matplotlib figure itself, artist by artist, so it holds exactly what is plotted:

======================  ======================================================================
element                 rows
======================  ======================================================================
``title``, ``x label``,  one row each, the text in ``text``
``y label``
``x tick``              a category on the x axis (a variant): its position ``x`` and ``text``
``line``                one row per point (``x``, ``y``); a mean curve with a 95 % band over
                        seeds also carries the band's ``lo`` and ``hi`` (the band is not
                        repeated as a polygon); ``style`` its format (``--``: dashed, ``x``:
                        crosses, ``-o``: a line with dots) and ``colour``
``reference line``      a horizontal line across the panel: ``y`` only
``image``               one row per cell of a field (``x``, ``y`` the cell, ``value``; empty
                        ``value``: a masked cell, drawn grey); ``label``: its colour bar's label
``contour``             one row per contour level (``value``) of the image it outlines
``bar``                 one row per bar of a histogram: ``x`` its left edge, ``width``, ``y``
                        its height
``error bar``           one row per bar: ``x``, ``lo``, ``hi``
``text``                one row per text or annotation: its position and ``text``
``polygon``             any other filled shape: one row per vertex, ``value`` numbering the
                        shapes
======================  ======================================================================

``panel`` numbers the figure's axes from 1 in drawing order (colour bars are not panels; 0 is
the figure's own title); ``label`` is the legend entry of a line, a bar or a field, or, for a
line without one, the name the figure gives it in the table (``seed 412, each winning
episode``). Numbers are written with 6
significant digits, so that the table is the same text on every machine.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pandas as pd

from ..files import atomic_write
from .drawing import BAND, NAME, SKIP  # the tags the figures set on what they draw

__all__ = ["COLUMNS", "figure_data", "write_figure_data"]

COLUMNS = ["panel", "element", "label", "x", "y", "value", "lo", "hi", "width", "style",
           "colour", "text"]


def _label(artist) -> str:
    name = getattr(artist, NAME, None)
    if name is not None:
        return name
    lab = artist.get_label() or ""
    return "" if lab.startswith("_") else lab  # matplotlib's own names: _child0, _line1


def _style(line) -> str:
    """The line's format string: line style and marker, as in ``plt.plot(x, y, "--o")``."""
    ls = line.get_linestyle()
    marker = line.get_marker()
    return (("" if ls in ("None", "none", " ", "") else ls)
            + ("" if marker in (None, "None", "none", " ", "") else str(marker)))


def _colour(artist) -> str:
    from matplotlib.colors import to_hex

    try:
        return to_hex(artist.get_color())
    except (ValueError, TypeError, AttributeError):
        return ""


def _rows_of_axes(ax, panel: int) -> list[dict]:
    from matplotlib.collections import LineCollection
    from matplotlib.colors import to_hex
    from matplotlib.contour import ContourSet
    from matplotlib.patches import Rectangle

    rows = [{"panel": panel, "element": e, "text": t}
            for e, t in (("title", ax.get_title()), ("x label", ax.get_xlabel()),
                         ("y label", ax.get_ylabel())) if t]
    rows += [{"panel": panel, "element": "x tick", "x": float(x), "text": t.get_text()}
             for x, t in zip(ax.get_xticks(), ax.get_xticklabels(), strict=False)
             if _categorical(t.get_text())]
    for im in ax.images:
        a = np.ma.masked_invalid(np.ma.asarray(im.get_array(), dtype=float))
        x0, x1, y0, y1 = im.get_extent()
        ny, nx = a.shape[:2]
        xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        cb = getattr(im, "colorbar", None)
        label = cb.ax.get_ylabel() if cb is not None else _label(im)
        for j in range(ny):  # origin "lower": row j is the j-th cell from the bottom
            for i in range(nx):
                v = a[j, i]
                rows.append({"panel": panel, "element": "image", "label": label, "x": xs[i],
                             "y": ys[j], "value": np.nan if v is np.ma.masked else float(v)})
    for ln in ax.get_lines():
        if getattr(ln, SKIP, False):
            continue
        x = np.asarray(ln.get_xdata(), dtype=float)
        y = np.asarray(ln.get_ydata(), dtype=float)
        if ln.get_transform() != ax.transData and len(set(y.tolist())) == 1:  # axhline
            rows.append({"panel": panel, "element": "reference line", "label": _label(ln),
                         "y": float(y[0]), "style": _style(ln), "colour": _colour(ln)})
            continue
        lo, hi = getattr(ln, BAND, (np.full(len(x), np.nan), np.full(len(x), np.nan)))
        label, style, colour = _label(ln), _style(ln), _colour(ln)
        rows += [{"panel": panel, "element": "line", "label": label, "x": a, "y": b,
                  "lo": c, "hi": d, "style": style, "colour": colour}
                 for a, b, c, d in zip(x, y, lo, hi, strict=True)]
    for coll in ax.collections:
        if isinstance(coll, ContourSet):
            rows += [{"panel": panel, "element": "contour", "value": float(v)}
                     for v in coll.levels]
        elif isinstance(coll, LineCollection):  # the bars of ax.errorbar
            rows += [{"panel": panel, "element": "error bar", "label": _label(coll),
                      "x": float(s[0][0]),
                      "lo": float(min(s[0][1], s[-1][1])), "hi": float(max(s[0][1], s[-1][1]))}
                     for s in coll.get_segments() if len(s)]
        elif not getattr(coll, SKIP, False):  # any other shape: its outline
            rows += [{"panel": panel, "element": "polygon", "label": _label(coll),
                      "x": float(x), "y": float(y), "value": k}
                     for k, path in enumerate(coll.get_paths()) for x, y in path.vertices]
    for p in ax.patches:
        if isinstance(p, Rectangle):
            rows.append({"panel": panel, "element": "bar", "label": _label(p),
                         "x": p.get_x(), "width": p.get_width(), "y": p.get_height(),
                         "colour": to_hex(p.get_facecolor(), keep_alpha=False)})
    for t in ax.texts:
        x, y = t.get_position()
        rows.append({"panel": panel, "element": "text", "x": float(x), "y": float(y),
                     "text": t.get_text()})
    return rows


def _categorical(text: str) -> bool:
    """A tick label that names a category (a variant), not a number on the axis."""
    t = text.replace("\u2212", "-").replace(",", "")
    try:
        float(t)
    except ValueError:
        return bool(t.strip())
    return False


def figure_data(fig) -> pd.DataFrame:
    """The tidy table (:data:`COLUMNS`) of everything ``fig`` plots; see the module text."""
    rows, panel = [], 0
    if fig._suptitle is not None and fig._suptitle.get_text():
        rows.append({"panel": 0, "element": "title", "text": fig._suptitle.get_text()})
    for ax in fig.axes:
        if getattr(ax, "_colorbar", None) is not None or not ax.axison:
            continue  # a colour bar (its label sits on its image's rows) or a hidden panel
        panel += 1
        rows += _rows_of_axes(ax, panel)
    return pd.DataFrame(rows, columns=COLUMNS)


def write_figure_data(fig, path) -> None:
    """Write :func:`figure_data` of ``fig`` to ``path`` (CSV; gzip when it ends in .gz, with no
    time stamp, so that the same figure gives the same bytes), atomically."""
    text = figure_data(fig).to_csv(index=False, float_format="%.6g", lineterminator="\n")
    path = Path(path)

    def write(tmp):
        with open(tmp, "wb") as f:
            if path.suffix != ".gz":
                f.write(text.encode())
                return
            # no file name and no time in the header: the same table, the same bytes
            with gzip.GzipFile(filename="", mode="wb", fileobj=f, mtime=0) as g:
                g.write(text.encode())

    atomic_write(path, write)
