"""The trainer's checks on an accelerator, for a session that is lent a GPU (issue 3).

    PYTHONPATH=src python3 benchmarks/cuda_check.py [--device cuda] [--episodes 60]

The test suite runs on CPU machines only, so this script repeats on the device what the suite
asserts there, and measures what the GPU rows of ``docs/benchmark.md`` need:

1. reproducible: the same run trained twice gives identical logs, move codes and weights;
2. independent of its batch: a run trained alone and inside a batch of four (other cases,
   explorations, syncs, seeds) gives identical results, and so does another member; and
   inside a batch of 30 (on a GPU, kernels may be chosen by the batch's size);
3. learning: case1 with restricted exploration, 400 episodes, four seeds in one batch: late
   win rate above 0.8 and every greedy path reaches E; with learning rate 0 it does not
   (the margin of ``tests/test_train.py::test_learning_check_case1_restricted``);
4. the cost of one lockstep tick against the batch size (1, 30 and 240 runs of the release
   case, a few episodes): milliseconds per tick, the number the 240-run target hinges on.

A seed's numbers on a GPU differ from its numbers on a CPU (the devices' random streams and
kernels differ); what must hold is checks 1 and 2 on each device. It prints one line per check
and exits 1 if one fails. ``benchmarks/cuda_check.sh`` runs it and then ``raddqn bench``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch

from raddqn.agent.greedy import greedy_path
from raddqn.agent.hyper import EXPLORATIONS, LOG_COLUMN, RELEASE_SEEDS, SYNCS, Hyper, RunSpec
from raddqn.agent.runner import train_runs

SYNC_COLUMNS = [LOG_COLUMN[k] for k in ("sync_fast", "sync_slow", "sync_regular")]


def _diff(a, b) -> str:
    """'' when two runs' results are identical, else what differs first."""
    if a.moves != b.moves:
        return f"moves {a.moves} vs {b.moves}"
    if not np.array_equal(a.logs, b.logs, equal_nan=True):
        same = (a.logs == b.logs) | (np.isnan(a.logs) & np.isnan(b.logs))
        ep = int(np.argmin(same.all(1)))
        return f"episode logs differ from episode {ep}"
    if not np.array_equal(a.codes, b.codes):
        return "move codes differ"
    for k in a.params:
        if not torch.equal(a.params[k], b.params[k]):
            return f"weights {k} differ (max |diff| {(a.params[k] - b.params[k]).abs().max():.3g})"
    return ""


def _positive(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def check(name: str, ok: bool, detail: str) -> bool:
    print(f"{'PASS' if ok else 'FAIL'}  {name}: {detail}", flush=True)
    return ok


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cuda", help="torch device (default cuda)")
    p.add_argument("--episodes", type=_positive, default=60, help="episodes of checks 1 and 2")
    p.add_argument("--learn-episodes", type=_positive, default=400, help="episodes of check 3")
    p.add_argument("--big-batch", type=_positive, default=30, help="size of the larger batch check")
    p.add_argument("--tick-episodes", type=_positive, default=5, help="episodes of check 4")
    p.add_argument("--sizes", type=_positive, nargs="+", default=[1, 30, 240],
                   help="batch sizes of check 4")
    a = p.parse_args(argv)
    dev = a.device
    if dev.startswith("cuda") and not torch.cuda.is_available():
        print("cuda_check: no CUDA device is available", file=sys.stderr)
        return 2
    name = torch.cuda.get_device_name() if dev.startswith("cuda") else "cpu"
    print(f"device {dev} ({name}), torch {torch.__version__}, numpy {np.__version__}", flush=True)
    ok = True

    h = Hyper(episodes=a.episodes)
    target = RunSpec("case1", "restricted", "improvised", 3007)
    others = [RunSpec("case2", "vanilla", "vanilla", 1), RunSpec("case1", "partial", "vanilla", 2),
              RunSpec("case2", "restricted", "improvised", 3007)]
    t = time.perf_counter()
    alone, again = (train_runs([target], h, device=dev)[0] for _ in range(2))
    d = _diff(alone, again)
    ok &= check("same seed twice", not d, d or f"identical ({alone.moves} moves, "
                f"{a.episodes} episodes, {time.perf_counter() - t:.1f} s)")
    batch = train_runs([others[0], target, others[1], others[2]], h, device=dev)
    d = _diff(alone, batch[1]) or _diff(batch[0], train_runs([others[0]], h, device=dev)[0])
    ok &= check("alone = in a batch of 4", not d, d or "identical (two members checked)")
    # a larger batch: kernels (GEMM split-K, reductions) may be chosen by the batch's size
    n = a.big_batch
    crowd = [RunSpec(("case1", "case2")[i % 2], EXPLORATIONS[i % 3], SYNCS[i // 2 % 2], 100 + i)
             for i in range(n - 1)]
    big = train_runs(crowd[: n // 2] + [target] + crowd[n // 2:], h, device=dev)
    d = _diff(alone, big[n // 2])
    ok &= check(f"alone = in a batch of {n}", not d, d or "identical")
    used = (alone.logs[:, SYNC_COLUMNS].sum() > 0
            and alone.logs[:, LOG_COLUMN["n_converted"]].sum() > 0)
    ok &= check("rules ran", used, "target updates and converted moves happened" if used
                else "no target update or no converted move: the check is void")

    specs = [RunSpec("case1", "restricted", "vanilla", s) for s in (3007, 1, 2, 3)]
    scores = {}
    for lr in (1e-3, 0.0):
        hl = Hyper(episodes=a.learn_episodes, lr=lr)
        t = time.perf_counter()
        res = train_runs(specs, hl, device=dev)
        wins = float(np.mean([r.logs[-100:, LOG_COLUMN["win"]].mean() for r in res]))
        reach = sum(greedy_path(r.params, r.case, hl)[2] for r in res)
        scores[lr] = (wins, reach)
        print(f"      lr {lr:g}: late win rate {wins:.2f}, {reach} of 4 greedy paths reach E "
              f"({time.perf_counter() - t:.1f} s)", flush=True)
    (lw, lreach), (fw, freach) = scores[1e-3], scores[0.0]
    learned = lw > 0.8 and lreach == 4 and freach <= 2 and fw < lw - 0.3
    ok &= check("learning", learned,
                f"learned {lw:.2f} / {lreach} of 4, frozen {fw:.2f} / {freach} of 4")

    hs = Hyper(episodes=a.tick_episodes)
    seeds = RELEASE_SEEDS
    variants = [(e, s) for e in EXPLORATIONS for s in SYNCS]
    grid = [RunSpec("release", e, s, seed + 10_000 * k) for k in range(-(-max(a.sizes) // 30)) for seed in seeds
            for e, s in variants]
    for n in a.sizes:
        if dev.startswith("cuda"):
            torch.cuda.synchronize()
        t = time.perf_counter()
        res = train_runs(grid[:n], hs, device=dev)
        if dev.startswith("cuda"):
            torch.cuda.synchronize()
        wall = time.perf_counter() - t
        ticks = max(r.moves for r in res)
        print(f"      {n:>4} runs: {ticks} ticks, {1e3 * wall / ticks:.3f} ms per tick, "
              f"{sum(r.moves for r in res) / wall:,.0f} moves/s", flush=True)
    print("all checks passed" if ok else "a check FAILED", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
