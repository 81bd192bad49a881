"""Training speed benchmark (``raddqn bench``): prints a table, asserts nothing.

(a) one run, case ``release``, restricted exploration, vanilla sync, seed 3007;
(b) 30 runs in one batch: the case x the 6 variants x the release's 5 seeds;
(c) 240 runs: 8 cases x 6 variants x 5 seeds, one batch per source count (for a GPU).

For each: wall time, seconds per run, moves per second, milliseconds per lockstep tick (a
fresh batch ticks as often as its longest run moves), and the matrix-multiply work of the runs
(counted from the network shapes and the moves made) as a fraction of a peak fp32 GEMM rate
measured in the same process.

``--sizes`` measures the trainer on floors of several sizes instead
(:mod:`raddqn.cli.trainer_sizes`). ``--env`` measures the environments instead
(:mod:`raddqn.cli.env_speed`): steps per second of the single ``RadGrid-v0``, then of
``SyncVectorEnv`` over it and of the native vector environment, side by side.

``--step`` picks the training step (:mod:`raddqn.agent.fused`); ``--compare`` trains each benchmark
with the reference and the fused step alternately (``--repeat`` pairs, on the same work) and
prints both rows and the ratio of their rates; ``--profile`` prints where each step's time
goes (the fused step's own phase clock; PyTorch's profiler's top operations for the reference,
which itself slows the reference down). (c) trains one batch per (grid size, source count) group and
prints a line per group as it finishes: one after another, or with ``--jobs N`` in N processes
at once (on a GPU the groups then share the device; on a CPU each process gets
threads / N torch threads).
"""

from __future__ import annotations

import multiprocessing
import platform
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import torch

from ..agent.hyper import RELEASE_SEEDS, VARIANTS, Hyper, RunSpec
from ..study.defaults import PAPER_CASES
from ..world.cases import get_case
from .bench_rows import Row, _print, _row, peak_gemm_flops, print_profile
from .common import UsageError
from .env_speed import run_env_bench
from .train import checked_step, resolve_device
from .trainer_sizes import run_sizes

__all__ = ["main"]


def main(args) -> int:
    if args.sizes or args.from_csv:
        return run_sizes(args)
    if getattr(args, "env", False):
        kw = {"family": args.env_family} if args.env_family else {"case": args.env_case}
        if args.env_split:
            if not args.env_family:
                raise UsageError("raddqn bench --env: --env-split needs --env-family")
            kw["split"] = args.env_split
        if args.cases and not args.env_family:
            kw["cases_path"] = args.cases
        if args.threads:
            torch.set_num_threads(args.threads)
        try:
            run_env_bench(args.env_sizes, args.env_sync_max, args.env_seconds, **kw)
        except (KeyError, ValueError) as err:
            raise UsageError(f"raddqn bench --env: {err}") from None
        return 0
    # every check comes before anything is printed or measured
    try:
        h = Hyper(episodes=args.episodes)
    except (TypeError, ValueError) as e:
        raise UsageError(f"--episodes {args.episodes}: {e}") from None
    device = resolve_device(args.device)
    plans = []
    for w in args.which:
        if w == "a":
            specs = [RunSpec(args.case, "restricted", "vanilla", RELEASE_SEEDS[0])]
        elif w == "b":
            specs = [RunSpec(args.case, e, s, seed) for e, s in VARIANTS for seed in RELEASE_SEEDS]
        else:
            specs = [RunSpec(c, e, s, seed) for c in PAPER_CASES for e, s in VARIANTS
                     for seed in RELEASE_SEEDS]
        plans.append((w, specs))
    for c in dict.fromkeys(s.case for _, specs in plans for s in specs):
        get_case(c, args.cases)  # unknown cases fail before the table starts
    if args.threads:
        torch.set_num_threads(args.threads)
    steps = ["reference", "fused"] if args.compare else [checked_step(args.step, h, device)]
    if args.compare:
        checked_step("fused", h, device)
    peak = peak_gemm_flops(device)
    print(f"machine: {platform.processor() or platform.machine()}, {torch.get_num_threads()} "
          f"torch threads, device {device}"
          + (f" ({torch.cuda.get_device_name()})" if device.startswith("cuda") else ""))
    print(f"torch {torch.__version__}; peak fp32 GEMM (2048^3) {peak / 1e9:.0f} GFLOP/s; "
          f"{args.episodes} episodes per run; {' and '.join(steps)} step"
          + (f", alternating, {args.repeat} pair(s)" if args.compare else ""))
    rows = []
    for w, specs in plans:
        name = {"a": "(a) one run", "b": "(b) 30 runs", "c": "(c) 240 runs"}[w]
        done: dict[str, list[Row]] = {s: [] for s in steps}
        for _ in range(args.repeat if args.compare else 1):
            for step in steps:
                label = f"{name} {step}" if args.compare else name
                if w == "c":  # cases with different source counts train as separate batches
                    _print([], header=len(rows) == 0)
                    row = _grouped_row(label, specs, h, device, args.cases, peak, args.jobs,
                                       step)
                    rows.append(row)
                    _print([row], header=False)
                else:
                    rows.append(_row(label, specs, h, device, args.cases, peak, step))
                    _print(rows[-1:], header=len(rows) == 1)
                done[step].append(rows[-1])
        if args.compare:
            ref, fus = (sum(r.moves_s for r in done[s]) / len(done[s]) for s in steps)
            print(f"{name}: fused / reference = {fus / ref:.2f}x run-moves/s "
                  f"({fus:.0f} / {ref:.0f}, mean of {args.repeat})", flush=True)
        if args.profile and w != "c":
            for step in steps:
                print_profile(name, specs, h, device, args.cases, step)
    return 0


def _group_row(name, specs, h, device, cases_path, peak, threads, step):
    """One group's row, in a worker process of ``--jobs``."""
    torch.set_num_threads(threads)
    return _row(name, specs, h, device, cases_path, peak, step)


def _grouped_row(name, specs, h, device, cases_path, peak, jobs=1, step="auto"):
    groups: dict[tuple, list] = {}
    for s in specs:
        c = get_case(s.case, cases_path)
        groups.setdefault((c.grid_size, c.n_sources), []).append(s)
    named = [(f"  {n}x{n}, {k} src", g) for (n, k), g in groups.items()]
    parts = []
    t = time.perf_counter()
    if jobs == 1:
        for label, g in named:
            parts.append(_row(label, g, h, device, cases_path, peak, step))
            _print(parts[-1:], header=False)
    else:
        threads = max(1, torch.get_num_threads() // jobs)
        with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as ex:
            futures = [ex.submit(_group_row, label, g, h, device, cases_path, peak, threads, step)
                       for label, g in named]
            for f in as_completed(futures):
                parts.append(f.result())
                _print(parts[-1:], header=False)
    wall = time.perf_counter() - t
    moves = sum(p.moves for p in parts)
    gflop = sum(p.gflop_s * p.wall for p in parts)
    # ticks on the critical path: all of them one after another, else the longest group's
    ticks = sum(p.ticks for p in parts) if jobs == 1 else max(p.ticks for p in parts)
    return Row(name, len(specs), wall, wall / len(specs), moves, moves / wall, gflop / wall,
               gflop * 1e9 / wall / peak, 1e3 * wall / ticks, ticks)
