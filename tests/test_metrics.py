"""The discrete Fréchet distance (paper section II-D, eq. 3): raddqn.study.metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from frechetdist import frdist

from raddqn.study.metrics import frechet, frechet_many
from raddqn.world.core import ACTIONS


def _random_walk(rng: np.random.Generator, length: int, grid: int = 10) -> list[tuple[int, int]]:
    pos = np.array([0, grid - 1])
    out = [tuple(int(c) for c in pos)]
    for a in rng.integers(0, len(ACTIONS), length - 1):
        pos = np.clip(pos + ACTIONS[a], 0, grid - 1)
        out.append((int(pos[0]), int(pos[1])))
    return out


def test_matches_frechetdist_on_random_equal_length_pairs():
    rng = np.random.default_rng(1)
    for _ in range(300):
        m = int(rng.integers(1, 15))
        p = rng.integers(0, 10, (m, 2))
        q = rng.uniform(-3.0, 12.0, (m, 2))
        assert frechet(p, q) == pytest.approx(frdist(p, q), abs=1e-12)


def test_identical_paths_and_repeated_points_are_at_distance_zero():
    p = [(0, 9), (1, 8), (2, 8), (3, 7)]
    assert frechet(p, p) == 0.0
    # the discrete distance ignores repeated consecutive points (the coupling may wait)
    assert frechet(p, [(0, 9), (1, 8), (1, 8), (2, 8), (3, 7), (3, 7)]) == 0.0


def test_single_points():
    assert frechet([(0, 0)], [(3, 4)]) == 5.0
    # a single point against a path: the farthest point of the path
    assert frechet([(0, 0)], [(1, 0), (0, 2), (-3, 0)]) == 3.0
    assert frechet([(1, 0), (0, 2), (-3, 0)], [(0, 0)]) == 3.0


def test_hand_worked_example_with_different_lengths():
    # P walks along y = 0; Q is one point longer, with a bump to (1, 1). The bump must be
    # coupled with some point of P, at best (1, 0): distance >= 1. The coupling (0,0)-(0,0),
    # (1,0)-(1,0), (1,0)-(1,1), (2,0)-(2,0), (3,0)-(3,0) achieves 1.
    p = [(0, 0), (1, 0), (2, 0), (3, 0)]
    q = [(0, 0), (1, 0), (1, 1), (2, 0), (3, 0)]
    assert frechet(p, q) == 1.0
    # Both paths start together and end together: against its reverse, the start pair
    # (0,0)-(2,0) is at distance 2, and the coupling (0,0)-(2,0), (1,0)-(1,0), (2,0)-(0,0)
    # achieves 2.
    assert frechet([(0, 0), (1, 0), (2, 0)], [(2, 0), (1, 0), (0, 0)]) == 2.0
    # The classic example from frechetdist's documentation: 2.0.
    assert frechet([[1, 1], [2, 1], [2, 2]], [[2, 2], [0, 1], [2, 4]]) == 2.0
    # A diagonal of 10 cells against an L-shaped path round the corner (0,0):
    diag = [(i, 9 - i) for i in range(10)]
    ell = [(0, y) for y in range(9, -1, -1)] + [(x, 0) for x in range(1, 10)]
    # the corner (0,0) must be coupled with some diagonal cell; the nearest is (4,5) or (5,4),
    # at sqrt(41); no coupling can do better, and one achieving it exists.
    assert frechet(diag, ell) == pytest.approx(math.sqrt(41))


def test_symmetric_and_lower_bounded_by_the_endpoints():
    rng = np.random.default_rng(2)
    for _ in range(200):
        p = _random_walk(rng, int(rng.integers(1, 20)))
        q = _random_walk(rng, int(rng.integers(1, 20)))
        d = frechet(p, q)
        assert d == frechet(q, p)
        ends = max(math.dist(p[0], q[0]), math.dist(p[-1], q[-1]))
        assert d >= ends - 1e-12


def test_rejects_empty_and_mismatched_paths():
    with pytest.raises(ValueError):
        frechet([], [(0, 0)])
    with pytest.raises(ValueError):
        frechet([(0, 0)], [(0, 0, 0)])
    with pytest.raises(ValueError):
        frechet_many([[(0, 0)], []], [(0, 0)])


def test_frechet_many_agrees_with_frechet_on_mixed_lengths_and_duplicates():
    rng = np.random.default_rng(3)
    ref = [(i, 9 - i) for i in range(10)]
    paths = [_random_walk(rng, int(rng.integers(1, 33))) for _ in range(400)]
    paths += [paths[i] for i in rng.integers(0, 400, 200)]  # duplicates
    paths.append(ref)  # distance 0
    paths.append([(9, 0)])  # a single point
    expected = np.array([frechet(p, ref) for p in paths])
    got = frechet_many(paths, ref)
    assert got.shape == (len(paths),)
    assert np.array_equal(got, expected)
    assert got[-2] == 0.0
    # as a zero-padded array with lengths, and with lists of lists as points
    lengths = np.array([len(p) for p in paths])
    padded = np.full((len(paths), lengths.max(), 2), 7, dtype=np.int64)  # junk padding
    for i, p in enumerate(paths):
        padded[i, : len(p)] = p
    assert np.array_equal(frechet_many(padded, ref, lengths=lengths), expected)
    as_lists = [[list(c) for c in p] for p in paths]
    assert np.array_equal(frechet_many(as_lists, np.array(ref)), expected)


def test_frechet_many_with_float_points_and_an_other_reference():
    rng = np.random.default_rng(4)
    paths = [rng.uniform(0, 9, (int(rng.integers(1, 12)), 2)) for _ in range(100)]
    ref = rng.uniform(0, 9, (6, 2))
    expected = np.array([frechet(p, ref) for p in paths])
    assert np.allclose(frechet_many(paths, ref), expected, rtol=0, atol=1e-12)
    assert frechet_many([], ref).shape == (0,)
