"""Time :func:`raddqn.study.metrics.frechet_many` on many random-walk trajectories (not a test).

Run: ``python benchmarks/bench_frechet.py [--n 200000] [--seed 0]``. Trajectories are random
walks of 5 to 32 cells on the 10 x 10 grid with the 8 moves (clipped at the walls), stored as
lists of ``(x, y)`` tuples as an episode log would hold them; the reference is a 10-cell path
(the S-E anti-diagonal of case1).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from raddqn.study.metrics import frechet, frechet_many
from raddqn.world.core import ACTIONS


def random_walks(n_paths: int, seed: int, grid: int = 10) -> list[list[tuple[int, int]]]:
    """``n_paths`` random walks from S = (0, grid - 1), 5 to 32 cells each."""
    rng = np.random.default_rng(seed)
    lengths = rng.integers(5, 33, n_paths)
    steps = np.asarray(ACTIONS)[rng.integers(0, len(ACTIONS), (n_paths, 31))]
    start = np.array([0, grid - 1])
    pos = np.empty((n_paths, 32, 2), dtype=np.int64)
    pos[:, 0] = start
    for t in range(1, 32):
        pos[:, t] = np.clip(pos[:, t - 1] + steps[:, t - 1], 0, grid - 1)
    return [list(map(tuple, pos[i, : lengths[i]].tolist())) for i in range(n_paths)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200_000, help="number of trajectories")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    paths = random_walks(args.n, args.seed)
    ref = [(i, 9 - i) for i in range(10)]
    n_unique = len({tuple(p) for p in paths})

    t0 = time.perf_counter()
    d = frechet_many(paths, ref)
    t_seq = time.perf_counter() - t0

    lengths = np.array([len(p) for p in paths])
    padded = np.zeros((len(paths), 32, 2), dtype=np.int64)
    for i, p in enumerate(paths):
        padded[i, : len(p)] = p
    t0 = time.perf_counter()
    d_arr = frechet_many(padded, ref, lengths=lengths)
    t_arr = time.perf_counter() - t0

    k = 2000
    t0 = time.perf_counter()
    d_one = np.array([frechet(p, ref) for p in paths[:k]])
    t_one = (time.perf_counter() - t0) / k
    assert np.array_equal(d, d_arr) and np.allclose(d[:k], d_one)

    print(f"{args.n} trajectories ({n_unique} distinct), lengths 5-32, reference of 10 cells")
    print(f"frechet_many, list of paths:   {t_seq:.3f} s ({t_seq / args.n * 1e6:.2f} us/path)")
    print(f"frechet_many, padded array:    {t_arr:.3f} s ({t_arr / args.n * 1e6:.2f} us/path)")
    print(f"frechet, one pair at a time:   {t_one * 1e6:.1f} us/path "
          f"(~{t_one * args.n:.1f} s for all)")
    print(f"mean distance {d.mean():.3f}, min {d.min():.3f}, max {d.max():.3f}")


if __name__ == "__main__":
    main()
