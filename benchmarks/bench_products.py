"""Time the fused step's matrix product on each floor size's first layer, tree against tree,
in one process (not a test).

Run: ``python benchmarks/bench_products.py [--tree SRC ...] [--rounds 5]`` from the repository
root. Each ``--tree`` (default: ``src``, this checkout) has its
``raddqn/agent/csrc/fused_step.cpp`` compiled with the flags the package builds it with
(:data:`raddqn.agent.fused.FLAGS`), and ``raddqn_gemm`` (the step's product, one thread) is
timed on the shapes of the first layer's forward pass at each benched side N (the acting row
and the 30-row minibatch: 31 rows; the acting row alone: 1 row) against (K + 2) N^2 inputs
and 200 outputs; the trees alternate round by round on fresh operands, so that a busy machine
slows them alike, and the table gives each tree's median GFLOP/s. Every tree's products must
have the same bits (the step's rule: a product's bits do not depend on its kernel); the script
fails where they do not. To compare with another commit: ``git archive COMMIT | tar -x -C
/tmp/old`` and ``--tree /tmp/old/src src``.
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def shapes() -> tuple[list[tuple[int, int]], int, tuple[int, int]]:
    """``(sides, outputs, rows)``: (N, inputs) of each side ``raddqn bench --sizes`` benches
    (its floors, the default observation), the first hidden layer's width, and the rows of a
    learning move's forward (the acting row and the minibatch) and of the acting row alone."""
    from raddqn.agent.hyper import Hyper
    from raddqn.cli.trainer_sizes import floor_of_size
    from raddqn.study.trainer_speed import SIZE_FAMILIES
    from raddqn.world.grid import observation_size

    h = Hyper()
    sides = [(n, observation_size(floor_of_size(n)[2], h.observation)) for n in SIZE_FAMILIES]
    return sides, h.hidden[0], (h.batch_size + 1, 1)


def build(tree: Path, out: Path) -> ctypes.CDLL:
    from raddqn.agent.compiler import find_compiler
    from raddqn.agent.fused import FLAGS

    cxx = find_compiler()
    if cxx is None:
        sys.exit("bench_products: no C++ compiler (c++, g++ or $CXX) on PATH")
    src = tree / "raddqn" / "agent" / "csrc" / "fused_step.cpp"
    if not src.is_file():
        sys.exit(f"bench_products: --tree {tree}: no {src.relative_to(tree)} there")
    subprocess.run([cxx, *FLAGS, str(src), "-o", str(out)], check=True)
    lib = ctypes.CDLL(str(out))
    lib.raddqn_gemm.restype = None
    lib.raddqn_gemm.argtypes = [ctypes.c_int64] * 3 + [ctypes.c_void_p] * 3
    return lib


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", nargs="+", type=Path, default=[Path("src")],
                    help="source trees to compare (default: src)")
    ap.add_argument("--rounds", type=int, default=5, help="rounds per shape (default 5)")
    args = ap.parse_args(argv)
    sides, outputs, rows = shapes()
    with tempfile.TemporaryDirectory() as tmp:
        libs = [build(t, Path(tmp) / f"tree{i}.so") for i, t in enumerate(args.tree)]
        rng = np.random.default_rng(0)
        rates: dict[tuple, list[float]] = {}
        for _ in range(args.rounds):
            for m, d in [(m, d) for _, d in sides for m in rows]:
                a = rng.standard_normal((m, d), dtype=np.float32)
                b = rng.standard_normal((d, outputs), dtype=np.float32)
                flops = 2 * m * d * outputs
                reps = max(3, int(2e8 / flops))
                first = None
                for i, lib in enumerate(libs):
                    c = np.zeros((m, outputs), np.float32)
                    ptrs = (a.ctypes.data, b.ctypes.data, c.ctypes.data)
                    lib.raddqn_gemm(m, outputs, d, *ptrs)
                    t = time.perf_counter()
                    for _ in range(reps):
                        lib.raddqn_gemm(m, outputs, d, *ptrs)
                    rates.setdefault((m, d, i), []).append(
                        flops * reps / (time.perf_counter() - t) / 1e9)
                    if first is None:
                        first = c.copy()
                    elif not np.array_equal(first.view(np.uint32), c.view(np.uint32)):
                        sys.exit(f"bench_products: {args.tree[i]} computes other bits than "
                                 f"{args.tree[0]} at {m} x {d} by {d} x {outputs}")
    from raddqn.study.bundle import machine_name

    print(f"machine: {machine_name()}; one thread; median of {args.rounds} rounds, GFLOP/s; "
          "bits equal across trees")
    head = f"{'N':>3} {'product':<24}" + "".join(f"{str(t):>16}" for t in args.tree)
    if len(libs) > 1:
        head += f"{'last / first':>14}"
    print(head)
    for n, d in sides:
        for m in rows:
            med = [statistics.median(rates[(m, d, i)]) for i in range(len(libs))]
            line = f"{n:>3} {f'{m} x {d} by {d} x {outputs}':<24}" + "".join(
                f"{v:>16.1f}" for v in med)
            if len(libs) > 1:
                line += f"{med[-1] / med[0]:>13.2f}x"
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
