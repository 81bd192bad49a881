"""Path similarity: the discrete Fréchet distance (paper section II-D, eq. 3).

The paper compares the ensemble of RadDQN trajectories with the ground-truth path by the
Fréchet distance, "the minimum cord-length that allows traversing both of these trajectories
from beginning to end". Trajectories are sequences of grid points, so the discrete Fréchet
distance (Eiter and Mannila, 1994) is used: over all monotone couplings of the two point
sequences (both start together, both end together, each step advances one or both), the
smallest possible largest Euclidean distance between coupled points.

:func:`frechet` computes it for one pair; :func:`frechet_many` computes it for many paths
against one reference at once (deduplicated, then one dynamic programme vectorised over the
batch), which is what comparing hundreds of thousands of episodes needs.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import chain

import numpy as np

__all__ = ["frechet", "frechet_many"]


def _as_points(path, name: str) -> np.ndarray:
    a = np.asarray(path, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty sequence of points, got shape {a.shape}")
    return a


def frechet(P, Q) -> float:
    """Discrete Fréchet distance (paper eq. 3) between two point paths of any lengths.

    ``P`` and ``Q`` are sequences of points (e.g. cells ``(x, y)``) of the same dimension;
    point distance is Euclidean. Symmetric; zero exactly when the two paths coincide up to
    repeated consecutive points.
    """
    p, q = _as_points(P, "P"), _as_points(Q, "Q")
    if p.shape[1] != q.shape[1]:
        raise ValueError(f"P and Q have points of different dimension ({p.shape[1]}, {q.shape[1]})")
    d = np.sqrt(((p[:, None, :] - q[None, :, :]) ** 2).sum(-1)).tolist()
    m, n = len(d), len(d[0])
    prev = [0.0] * n
    acc = -np.inf
    for j in range(n):  # first row: P stays on its first point
        acc = max(acc, d[0][j])
        prev[j] = acc
    for i in range(1, m):
        di = d[i]
        cur = [0.0] * n
        cur[0] = max(prev[0], di[0])
        for j in range(1, n):
            cur[j] = max(min(prev[j], prev[j - 1], cur[j - 1]), di[j])
        prev = cur
    return float(prev[n - 1])


def _pad_sequences(paths: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """A sequence of point paths as a zero-padded array (B, L, D) and lengths (B,)."""
    b = len(paths)
    lengths = np.fromiter(map(len, paths), dtype=np.int64, count=b)
    if b == 0:
        return np.zeros((0, 1, 2)), lengths
    if lengths.min() == 0:
        raise ValueError("frechet_many: every path needs at least one point")
    dim = len(paths[0][0])
    total = int(lengths.sum())
    flat = np.fromiter(chain.from_iterable(chain.from_iterable(paths)), dtype=np.float64)
    if flat.size != total * dim:
        raise ValueError(f"frechet_many: every point needs {dim} coordinates")
    offsets = np.cumsum(lengths) - lengths
    row = np.repeat(np.arange(b), lengths)
    col = np.arange(total) - np.repeat(offsets, lengths)
    pts = np.zeros((b, int(lengths.max()), dim), dtype=np.float64)
    pts[row, col] = flat.reshape(total, dim)
    return pts, lengths


def _dedup(pts: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique rows of a zero-padded (B, L, D) array: (points (U, L, D), lengths (U,), inverse
    (B,) with ``paths[i] == unique[inverse[i]]``)."""
    b = len(lengths)
    key = np.concatenate([lengths[:, None].astype(np.float64), pts.reshape(b, -1)], axis=1)
    rows = key.view(np.dtype((np.void, key.itemsize * key.shape[1]))).ravel().tolist()
    index: dict[bytes, int] = {}
    # ids in order of first appearance: a row is new exactly where the running max grows
    inverse = np.fromiter((index.setdefault(r, len(index)) for r in rows), dtype=np.int64,
                          count=b)
    top = np.maximum.accumulate(inverse)
    first = np.flatnonzero(np.r_[True, top[1:] > top[:-1]])
    return pts[first], lengths[first], inverse


def frechet_many(paths, Q, lengths=None) -> np.ndarray:
    """Discrete Fréchet distance of every path in ``paths`` to the one reference path ``Q``.

    ``paths`` is either a sequence of point paths of any lengths (lists of ``(x, y)``, arrays,
    ...) or a padded array ``(B, L, D)`` with ``lengths`` (B,) giving each path's number of
    points (default: all L). Returns a float64 array (B,), equal to :func:`frechet` path by
    path. Identical paths are computed once; the dynamic programme then runs on squared
    distances (max and min commute with the square root) over the unique paths sorted by
    length, as numpy vectors over the batch.
    """
    q = _as_points(Q, "Q")
    if isinstance(paths, np.ndarray) and paths.ndim == 3:
        b, length, _ = paths.shape
        lens = (np.full(b, length, dtype=np.int64) if lengths is None
                else np.asarray(lengths, dtype=np.int64))
        if lens.shape != (b,) or (b and (lens.min() < 1 or lens.max() > length)):
            raise ValueError(f"frechet_many: lengths must be {b} integers in [1, {length}]")
        pts = np.array(paths, dtype=np.float64)
        pts[np.arange(length)[None, :] >= lens[:, None]] = 0.0  # canonical padding
    else:
        if lengths is not None:
            raise ValueError("frechet_many: lengths is only for a padded (B, L, D) array")
        pts, lens = _pad_sequences(paths)
    if len(lens) == 0:
        return np.zeros(0, dtype=np.float64)
    if pts.shape[2] != q.shape[1]:
        raise ValueError(f"paths and Q have points of different dimension "
                         f"({pts.shape[2]}, {q.shape[1]})")
    pts, lens, inverse = _dedup(pts, lens)
    order = np.argsort(-lens, kind="stable")  # longest first: the active rows are a prefix
    lens = lens[order]
    coords = np.ascontiguousarray(pts[order].transpose(1, 2, 0))  # (L, D, U)
    n, u = q.shape[0], len(lens)
    out = np.empty(u, dtype=np.float64)
    # active[i]: how many paths have more than i points
    active = np.searchsorted(-lens, -np.arange(1, coords.shape[0] + 2), side="right")
    prev, cur = np.empty((n, u)), np.empty((n, u))
    di = np.empty((n, u))
    tmp = np.empty((n, u))
    for i in range(coords.shape[0]):
        k = int(active[i])
        d2, t = di[:, :k], tmp[:, :k]
        np.subtract(coords[i, 0, None, :k], q[:, 0, None], out=d2)
        np.multiply(d2, d2, out=d2)
        for dim in range(1, q.shape[1]):
            np.subtract(coords[i, dim, None, :k], q[:, dim, None], out=t)
            np.multiply(t, t, out=t)
            np.add(d2, t, out=d2)
        c, p, m = cur[:, :k], prev[:, :k], tmp[0, :k]
        if i == 0:
            np.maximum.accumulate(d2, axis=0, out=c)
        else:
            np.maximum(p[0], d2[0], out=c[0])
            for j in range(1, n):
                np.minimum(p[j], p[j - 1], out=m)
                np.minimum(m, c[j - 1], out=m)
                np.maximum(m, d2[j], out=c[j])
        done = int(active[i + 1])  # paths done..k-1 end with point i
        out[done:k] = c[n - 1, done:k]
        prev, cur = cur, prev
    result = np.empty(u, dtype=np.float64)
    result[order] = np.sqrt(out)
    return result[inverse]
