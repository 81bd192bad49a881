"""Shielding by walls: which cells the straight line from a source to a cell crosses.

A cell (x, y) is the unit square ``[x - 1/2, x + 1/2] x [y - 1/2, y + 1/2]`` and a source sits at
the centre of its cell. With shielding on (a floor's ``transmission`` T,
:attr:`raddqn.world.cases.Case.transmission`), a source's contribution to a cell's exposure is
multiplied by ``T ** k``, k the number of wall cells that the segment from the source's centre
to the cell's centre crosses (:func:`transmission_factors`, read by
:func:`raddqn.world.reward.exposure_field` and so by the reward, the batched floor and the
ground truth alike).

The traversal (:func:`crossed_cells`) is Amanatides and Woo's grid walk done in exact integer
arithmetic: the segment runs from centre to centre, so it crosses the vertical cell boundaries
``x = i + 1/2`` at parameters ``t = (2k + 1) / (2 |dx|)`` and the horizontal ones at
``t = (2k + 1) / (2 |dy|)``; the two are compared by cross-multiplication, with no rounding.

What counts as crossing: a cell whose open interior the segment meets (a piece of positive
length). A segment that passes exactly through a cell corner (both boundaries at the same t)
steps diagonally: the two cells that share only that corner with it are not crossed. The
source's cell and the target cell are never counted (a source is never on a wall; a wall cell
is impassable, so its own exposure is read by no walk).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

__all__ = ["crossed_cells", "wall_count", "transmission_factors"]

Cell = tuple[int, int]


def crossed_cells(a: Cell, b: Cell) -> Iterator[Cell]:
    """The cells strictly between cell ``a`` and cell ``b`` whose interior the segment from
    a's centre to b's centre passes through, in order from a (exact; corners do not count)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    sx, sy = (dx > 0) - (dx < 0), (dy > 0) - (dy < 0)
    nx, ny = abs(dx), abs(dy)
    x, y = a
    ix = iy = 0  # vertical / horizontal boundaries crossed so far
    while ix < nx or iy < ny:
        if iy >= ny:
            order = -1
        elif ix >= nx:
            order = 1
        else:  # next x crossing at (2ix+1)/(2nx), next y crossing at (2iy+1)/(2ny)
            order = (2 * ix + 1) * ny - (2 * iy + 1) * nx
        if order <= 0:
            x, ix = x + sx, ix + 1
        if order >= 0:
            y, iy = y + sy, iy + 1
        if (x, y) != b:
            yield x, y


def wall_count(a: Cell, b: Cell, walls) -> int:
    """How many wall cells (a set of (x, y)) the segment from a's centre to b's crosses."""
    return sum(1 for c in crossed_cells(a, b) if c in walls)


def transmission_factors(source: Cell, shape: tuple[int, int], walls,
                         transmission: float) -> np.ndarray:
    """``[y, x]`` factor ``transmission ** k`` of one source's contribution at every cell, k
    the number of wall cells crossed (:func:`wall_count`); 1 everywhere without walls."""
    h, w = shape
    out = np.ones(shape, dtype=np.float64)
    walls = frozenset(walls)
    if not walls:
        return out
    for y in range(h):
        for x in range(w):
            k = wall_count(source, (x, y), walls)
            if k:
                out[y, x] = transmission ** k
    return out
