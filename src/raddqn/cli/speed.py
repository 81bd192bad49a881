"""Training speed benchmark (``raddqn bench``): prints a table, asserts nothing.

(a) one run, case ``release``, restricted exploration, vanilla sync, seed 3007;
(b) 30 runs in one batch: the case x the 6 variants x the release's 5 seeds;
(c) 240 runs: 8 cases x 6 variants x 5 seeds, one batch per source count (for a GPU).

For each: wall time, seconds per run, moves per second, milliseconds per lockstep tick (a
fresh batch ticks as often as its longest run moves), and the matrix-multiply work of the runs
(counted from the network shapes and the moves made) as a fraction of a peak fp32 GEMM rate
measured in the same process.

``--env`` measures the environments instead (:mod:`raddqn.cli.env_speed`): steps per second of
the single ``RadGrid-v0``, then of ``SyncVectorEnv`` over it and of the native vector
environment, side by side.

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
from typing import NamedTuple

import torch

from ..agent.fused import FusedTrainer, resolve_step
from ..agent.hyper import RELEASE_SEEDS, VARIANTS, Hyper, RunSpec
from ..agent.runner import train_runs
from ..agent.train import Trainer
from ..study.defaults import PAPER_CASES
from ..world.cases import get_case
from ..world.core import observation_size
from .common import UsageError, add_cases_flag, checked_step, positive_int, resolve_device
from .env_speed import run_env_bench

__all__ = ["add_bench_command", "main", "matmul_flops", "peak_gemm_flops"]


def peak_gemm_flops(device: str, n: int = 2048, reps: int = 4, trials: int = 5) -> float:
    """The fastest of ``trials`` timings of ``reps`` n x n fp32 products (a peak: on a shared
    machine one timing can be far below it)."""
    a = torch.randn(n, n, device=device)
    b = torch.randn(n, n, device=device)
    for _ in range(2):
        a @ b
    best = 0.0
    for _ in range(trials):
        _sync(device)
        t = time.perf_counter()
        for _ in range(reps):
            a @ b
        _sync(device)
        best = max(best, 2 * n ** 3 * reps / (time.perf_counter() - t))
    return best


def _sync(device):
    if str(device).startswith("cuda"):
        torch.cuda.synchronize()


def matmul_flops(moves: int, obs_dim: int, h: Hyper) -> float:
    """Multiply-add work of ``moves`` moves: acting forward on 1 input every move; once
    learning has started, target forward, online forward and backward on a minibatch."""
    h1, h2 = h.hidden
    layer = [obs_dim * h1, h1 * h2, h2 * 8]
    fwd = 2 * sum(layer)
    bwd = 2 * (layer[0] + 2 * layer[1] + 2 * layer[2])  # no input gradient for layer 1
    learning = max(moves - h.batch_size, 0)
    return moves * fwd + learning * h.batch_size * (2 * fwd + bwd)


class Row(NamedTuple):
    name: str
    runs: int
    wall: float  #: s
    per_run: float  #: s
    moves: int
    moves_s: float
    gflop_s: float
    of_peak: float
    ms_tick: float
    ticks: int  #: on the critical path


def _row(name, specs, h, device, cases_path, peak, step="auto") -> Row:
    _sync(device)
    t = time.perf_counter()
    res = train_runs(specs, h, cases_path, device, step=step)
    _sync(device)
    wall = time.perf_counter() - t
    moves = sum(r.moves for r in res)
    d_in = observation_size(res[0].case, h.observation)
    flops = sum(matmul_flops(r.moves, d_in, h) for r in res)
    ticks = max(r.moves for r in res)
    return Row(name, len(specs), wall, wall / len(specs), moves, moves / wall,
               flops / wall / 1e9, flops / wall / peak, 1e3 * wall / ticks, ticks)


def add_bench_command(sub) -> None:
    """The ``raddqn bench`` subcommand."""
    p = sub.add_parser("bench", help="training speed benchmark (prints a table)")
    p.add_argument("--episodes", type=positive_int, default=Hyper.episodes,
                   help=f"episodes per run (default Table I's {Hyper.episodes})")
    p.add_argument("--which", nargs="+", choices=("a", "b", "c"), default=["a", "b"],
                   help=f"a: one run; b: {len(VARIANTS) * len(RELEASE_SEEDS)} runs (6 variants "
                   f"x 5 seeds); c: {len(PAPER_CASES) * len(VARIANTS) * len(RELEASE_SEEDS)} runs")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    p.add_argument("--threads", type=positive_int, default=None,
                   help="torch threads (default: all cores)")
    p.add_argument("--jobs", type=positive_int, default=1, metavar="N",
                   help="(c) only: train its groups (cases with 2 and with 3 sources) in N "
                   "processes at once (default 1: one after another)")
    p.add_argument("--step", choices=("auto", "fused", "reference"), default="auto",
                   help="training step (default auto: fused where it builds)")
    p.add_argument("--compare", action="store_true",
                   help="train each benchmark with the reference and the fused step "
                   "alternately and print both rates and their ratio")
    p.add_argument("--repeat", type=positive_int, default=1, metavar="N",
                   help="--compare: N alternating pairs (reference, fused) per benchmark")
    p.add_argument("--profile", action="store_true",
                   help="print where the time of each step goes (a and b only)")
    p.add_argument("--case", default="release")
    add_cases_flag(p)
    e = p.add_argument_group(
        "environment speed (--env)",
        "instead of training: steps/s of the single RadGrid-v0, then of SyncVectorEnv over it "
        "and of the native vector environment side by side, with and without the noise "
        "(raddqn.cli.env_speed)")
    e.add_argument("--env", action="store_true",
                   help="measure the environments instead of the training")
    e.add_argument("--env-sizes", type=positive_int, nargs="+", default=[1, 64, 1024, 4096],
                   metavar="B", help="sub-environments (default 1 64 1024 4096)")
    e.add_argument("--env-sync-max", type=positive_int, default=1024, metavar="B",
                   help="SyncVectorEnv only up to B sub-environments (default 1024)")
    e.add_argument("--env-seconds", type=float, default=1.0,
                   help="least time a row is measured (default 1 s)")
    e.add_argument("--env-family", default=None, metavar="NAME",
                   help="a family's floors (each sub-environment its own) instead of "
                   "--env-case")
    e.add_argument("--env-split", choices=("train", "test"), default=None,
                   help="--env-family's split (default train)")
    e.add_argument("--env-case", default="case1", help="the case stepped (default case1)")
    p.set_defaults(func=main)


def main(args) -> int:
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


def print_profile(name, specs, h, device, cases_path, step) -> None:
    """Where one step's time goes on this benchmark (a second, profiled training)."""
    step = resolve_step(step, h, device)
    if step == "fused":
        tr = FusedTrainer(specs, h, cases_path, device, profile=True)
    else:
        tr = Trainer(specs, h, cases_path, device)
    t = time.perf_counter()
    prof = None
    if step == "reference":
        prof = torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU])
        prof.__enter__()
    while not tr.finished:
        tr.tick()
    wall = time.perf_counter() - t
    moves = sum(r.moves for r in tr.results.values())
    print(f"profile of {name}, {step} step: {wall:.1f} s wall, {moves} run-moves, "
          f"{torch.get_num_threads()} threads", flush=True)
    if step == "fused":
        parts = tr.phase_seconds()
        threads = min(torch.get_num_threads(), len(specs))
        compiled = sum(parts.values()) / threads
        for k, v in parts.items():
            print(f"  {k:<40}{v / moves * 1e6:>9.1f} us per run-move "
                  f"{v / threads / wall:>7.1%} of wall")
        print(f"  {'Python (random streams, the rest)':<40}{'':>9} {'':<12}"
              f"{max(wall - compiled, 0) / wall:>7.1%} of wall", flush=True)
        return
    prof.__exit__(None, None, None)
    ops = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)
    total = sum(e.self_cpu_time_total for e in ops) / 1e6
    for e in ops[:10]:
        print(f"  {e.key:<40}{e.self_cpu_time_total / moves:>9.1f} us per run-move "
              f"{e.count / tr.tick_no:>6.1f} calls/tick", flush=True)
    print(f"  {'(all operations, profiled)':<40}{total / moves * 1e6:>9.1f} us per run-move "
          f"{total / wall:>7.1%} of wall", flush=True)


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


def _print(rows, header=True):
    if header:
        print(f"{'benchmark':<17}{'runs':>6}{'wall s':>10}{'s/run':>9}{'moves':>11}"
              f"{'moves/s':>10}{'ms/tick':>9}{'GFLOP/s':>9}{'of peak':>9}", flush=True)
    for r in rows:
        print(f"{r.name:<17}{r.runs:>6}{r.wall:>10.1f}{r.per_run:>9.1f}{r.moves:>11}"
              f"{r.moves_s:>10.0f}{r.ms_tick:>9.3f}{r.gflop_s:>9.1f}{r.of_peak:>9.1%}",
              flush=True)
