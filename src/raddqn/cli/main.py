"""``raddqn``: the command line of the RadDQN replication suite.

Every bad input (unknown case, bad catalogue, bad flag or hyperparameter) ends with one line
on stderr naming what is wrong, exit code 2, and nothing written.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import torch
import yaml
from tqdm import tqdm

from .. import __version__
from ..agent.hyper import (
    CHECKPOINT_EVERY,
    EXPLORATIONS,
    LOG_COLUMN,
    RELEASE_SEEDS,
    SYNCS,
    Hyper,
    RunSpec,
)
from ..agent.run_files import CheckpointError
from ..agent.run_id import RunId
from ..agent.runner import train_runs
from ..study.release_log import agreement, format_updates, read_log, read_log_syncs, replay_sync
from ..world.budgets import DEFAULT_NODE_BUDGET
from ..world.cases import Case, CaseError, get_case, load_catalogue
from ..world.families import floor_info
from ..world.floors import FloorError, load_floor
from ..world.grid import render_ascii
from ..world.ground_truth import ground_truth
from ..world.reward import RewardConfig, exposure_field
from .common import (
    EXIT_USAGE,
    Parser,
    UsageError,
    add_budget_flags,
    add_cases_flag,
    add_floor_flag,
    add_reward_flags,
    add_step_flag,
    budgets,
    case_of,
    checked_step,
    floor_max_moves,
    one_line,
    positive_int,
    print_floor_contents,
    read_yaml,
    resolve_device,
    seed,
    seed_problem,
    yaml_problem,
)
from .floors import add_floors_command
from .scaling import add_scaling_command
from .speed import add_bench_command
from .study import add_study_commands


# ------------------------------------------------------------------------------ commands --
def cmd_cases(args) -> int:
    for cid in load_catalogue(args.cases):
        print(cid)
    return 0


def cmd_show(args) -> int:
    case = case_of(args, positional=True)
    print(f"{case.id}: {case.title}")
    print(f"grid {case.width} x {case.height}, S = {case.start}, E = {case.exit}")
    print_floor_contents(case)
    print()
    print(render_ascii(case))
    print("exposure sum_i S_i / d^2 (rows from y = N - 1 down to 0; 'src' on sources"
          + (", 'wall' on walls):" if case.walls else "):"))
    f = exposure_field(case)
    for y in range(case.height - 1, -1, -1):
        cells = ["  src" if not (v < float("inf")) else " wall" if (x, y) in case.walls
                 else f"{v:5.2f}" for x, v in enumerate(f[y])]
        print(f"{y:>2} " + " ".join(cells))
    print("   " + " ".join(f"{x:>5}" for x in range(case.width)))
    return 0


def cmd_ground_truth(args) -> int:
    case = case_of(args, positional=True)
    args.max_moves = floor_max_moves([case], args.max_moves, Hyper.max_moves, "--max-moves")
    try:
        RewardConfig(mode=args.reward_mode, n=args.n)
    except ValueError as e:
        raise UsageError(f"--n {args.n:g}: {e}") from None
    try:
        hyper = Hyper(reward_mode=args.reward_mode, reward_n=args.n, gamma=args.gamma,
                      max_moves=args.max_moves)
    except ValueError as e:
        raise UsageError(f"--gamma {args.gamma:g} / --max-moves {args.max_moves}: {e}") from None
    gt = ground_truth(case, hyper, *budgets(args))
    if args.floor is not None:  # the floor's identity: its family and seed, and its hash
        gt["floor"] = floor_info(case)
    if args.json:
        print(json.dumps(gt, indent=1))
        return 0
    d, o = gt["dijkstra"], gt["optimum"]
    print(f"{case.id}: Dijkstra (minimum exposure, paper II-C)")
    print(f"  path {d['path']}")
    print(f"  exposure {d['exposure']:.4f}, steps {d['steps']}, optimal paths {d['n_optimal']}")
    print(f"  return {d['return']:.4f}, discounted {d['discounted_return']:.4f}, "
          f"per step {d['reward_per_step']:.4f}")
    print(f"optimum of the agent's objective (largest discounted return, gamma {hyper.gamma:g})")
    print(f"  path {o['path']}")
    print(f"  discounted {o['discounted_return']:.4f} (upper bound {o['upper_bound']:.4f}, "
          f"certified {o['certified']})")
    if not o["certified"]:
        print(f"  not certified: stopped by the {o['stopped']}; the optimum lies within "
              f"{o['gap']:.2%} of this path's discounted return (the gap to the upper bound)")
    return 0


def _hyper(args):
    # precedence: Hyper's defaults < --hyper FILE < --set KEY=VALUE (in order) < --episodes
    d: dict = {}
    if getattr(args, "hyper", None):
        loaded = read_yaml(args.hyper, "hyperparameters")
        if not isinstance(loaded, dict):
            raise UsageError(f"{args.hyper}: expected a mapping of hyperparameters")
        d.update(loaded)
    for kv in getattr(args, "set", None) or []:
        if "=" not in kv:
            raise UsageError(f"--set {kv}: expected KEY=VALUE")
        k, v = kv.split("=", 1)
        try:
            d[k.strip()] = yaml.safe_load(v)
        except yaml.YAMLError as e:
            raise UsageError(f"--set {kv}: the value of {k.strip()} is {yaml_problem(e)}") \
                from None
        except RecursionError:
            raise UsageError(f"--set {kv}: the value is nested too deeply") from None
    if args.episodes is not None:
        d["episodes"] = args.episodes
    try:
        return Hyper.from_dict(d)
    except (TypeError, ValueError) as e:
        raise UsageError(f"hyperparameters: {e}") from None


def _check_out_dirs(specs, dirs) -> None:
    """Every run directory must be creatable: no existing file on its way, nothing read-only."""
    for s, d in zip(specs, dirs, strict=True):
        p = Path(d)
        for q in (p, *p.parents):
            if q.exists():
                if not q.is_dir():
                    raise UsageError(f"cannot write run {s.name} into {d}: {q} exists and is "
                                     "not a directory")
                if not os.access(q, os.W_OK | os.X_OK):
                    raise UsageError(f"cannot write run {s.name} into {d}: {q} is not writable")
                break


def _train(args, specs, dirs) -> int:
    # every check comes before anything is written (or torch's thread count is changed)
    hyper = _hyper(args)
    device = resolve_device(args.device)
    # unknown cases fail before anything is written
    cases = [s.case if isinstance(s.case, Case) else get_case(s.case, args.cases)
             for s in specs]
    cap = floor_max_moves(cases, hyper.max_moves, Hyper.max_moves, "max_moves")
    if cap != hyper.max_moves:
        hyper = dataclasses.replace(hyper, max_moves=cap)
    _check_out_dirs(specs, dirs)
    torch.set_num_threads(args.threads)
    step = checked_step(args.step, hyper, device)
    bar = _progress(args, hyper, len(specs))
    try:  # every checkpoint is read before any run trains
        results = train_runs(specs, hyper, args.cases, device, dirs,
                             checkpoint_every=args.checkpoint_every, progress=bar, step=step)
    except CheckpointError as e:
        if bar is not None:
            bar.close()
        raise UsageError(str(e)) from None
    if bar is not None:
        bar.close()
    failed = [r for r in results if r.status != "complete"]
    for r in failed:
        print(f"raddqn: {one_line(r.error)}", file=sys.stderr)
    if failed:
        print(f"raddqn: {len(failed)} of {len(results)} runs failed; the others completed and "
              "are unaffected", file=sys.stderr)
        return 1
    if not args.quiet:
        for r, d in zip(results, dirs, strict=True):
            g = json.loads((Path(d) / "greedy.json").read_text())
            late = r.logs[-max(1, len(r.logs) // 10):, LOG_COLUMN["win"]].mean()
            print(f"{r.spec.name}: {r.moves} moves, win rate (last 10 %) {late:.2f}, greedy path "
                  f"{'reaches E' if g['won'] else 'fails'} in {g['steps']} moves -> {d}")
    return 0


def _progress(args, hyper, n_runs):
    if args.quiet or not sys.stderr.isatty():
        return None
    bar = tqdm(total=hyper.episodes * n_runs, unit="ep", desc="training", file=sys.stderr)
    t0 = time.perf_counter()
    last = {"win": "-"}
    start: list[int] = []  # moves already made at the first call (a resumed run has some)

    def update(tr):
        done = sum(len(r.logs) for r in tr.results.values())
        moves = sum(r.moves for r in tr.results.values())
        if tr.R:  # the runs still training: finished episodes, the current one, recent wins
            real = tr.real
            done += int(tr.ep[real].sum())
            moves += int(tr.logs[..., LOG_COLUMN["steps"]][real].sum() + tr.env.moves[real].sum())
            last["win"] = f"{tr.win_hist[real].float().mean().item():.2f}"
        bar.update(done - bar.n)
        if not start:
            start.append(moves)
        rate = (moves - start[0]) / (time.perf_counter() - t0)
        bar.set_postfix(**last, moves_s=f"{rate:.0f}")

    update.close = bar.close
    return update


def _spec(case, exploration, sync, seed):
    try:
        return RunSpec(case, exploration, sync, seed)
    except ValueError as e:
        raise UsageError(str(e)) from None


def cmd_train(args) -> int:
    case = case_of(args) if args.floor is not None else args.case
    if case is None:
        raise UsageError("train: give --case or --floor FILE")
    return _train(args, [_spec(case, args.exploration, args.sync, args.seed)], [args.out])


def _runs_file_specs(path) -> list:
    """The runs of a ``{runs: [{case, exploration, sync, seed}, ...]}`` file, validated."""
    doc = read_yaml(path, "the run list")
    runs = doc.get("runs") if isinstance(doc, dict) else None
    if not isinstance(runs, list) or not runs:
        raise UsageError(f"{path}: runs: expected a non-empty list")
    specs, seen = [], {}
    for i, r in enumerate(runs):
        where = f"{path}: runs[{i}]"
        if not isinstance(r, dict) or set(r) != {"case", "exploration", "sync", "seed"}:
            raise UsageError(f"{where}: expected case, exploration, sync and seed")
        if not isinstance(r["case"], str) or not r["case"]:
            raise UsageError(f"{where}.case: expected a case id, got {r['case']!r}")
        for k, allowed in (("exploration", EXPLORATIONS), ("sync", SYNCS)):
            if not (isinstance(r[k], str) and r[k] in allowed):
                raise UsageError(f"{where}.{k}: expected one of {', '.join(allowed)}, "
                                 f"got {r[k]!r}")
        problem = seed_problem(r["seed"])
        if problem:
            raise UsageError(f"{where}.seed: {problem}")
        spec = _spec(r["case"], r["exploration"], r["sync"], r["seed"])
        if spec.name in seen:
            raise UsageError(f"{where}: run {spec.name} is already runs[{seen[spec.name]}]")
        seen[spec.name] = i
        specs.append(spec)
    return specs


def _run_name_spec(name: str):
    """The run of a name CASE/EXPLORATION-SYNC/seedSEED (a run directory below the root)."""
    try:
        rid = RunId.parse(name)
    except ValueError as e:
        raise UsageError(f"--run {name}: {e}") from None
    if rid.raddqn_variant is None:
        raise UsageError(f"--run {name}: expected CASE/EXPLORATION-SYNC/seedSEED (train-batch "
                         f"trains RadDQN; {rid.variant!r} is no exploration-sync variant), "
                         "e.g. case1/restricted-vanilla/seed3007")
    problem = seed_problem(rid.seed)
    if problem:
        raise UsageError(f"--run {name}: seed: {problem}")
    return _spec(rid.case, *rid.raddqn_variant, rid.seed)


def cmd_replay_sync(args) -> int:
    hyper = _hyper(args)
    try:
        updates = replay_sync(read_log(args.log), hyper, args.sync)
        logged = read_log_syncs(args.log) if _has_syncs(args.log) else None
    except ValueError as e:
        msg = str(e)
        raise UsageError(msg if msg.startswith(str(args.log)) else f"{args.log}: {msg}") from None
    print(format_updates(updates), end="")
    if logged is not None:
        print(f"{args.log}: {agreement(updates, logged)}", file=sys.stderr)
    return 0


def _has_syncs(path) -> bool:
    with open(path, encoding="utf-8") as f:
        header = next((ln for ln in f if not ln.startswith("#")), "")
    return "syncs" in [c.strip() for c in header.split(",")]


def cmd_train_batch(args) -> int:
    if args.runs_file and args.run:
        raise UsageError("train-batch: give --runs-file or --run, not both")
    if args.runs_file:
        specs = _runs_file_specs(args.runs_file)
    elif args.run:
        specs, seen = [], set()
        for name in args.run:
            spec = _run_name_spec(name)
            if spec.name in seen:
                raise UsageError(f"--run {name}: listed twice")
            seen.add(spec.name)
            specs.append(spec)
    else:
        floors = [load_floor(f) for f in args.floor] if args.floor else None
        if floors and args.case is not None:
            raise UsageError("train-batch: give --case or --floor, not both")
        specs = [_spec(c, e, s, seed) for c in (floors or args.case or ["case1"])
                 for e in args.exploration
                 for s in args.sync for seed in args.seed]
        seen = set()
        for s in specs:
            if s.name in seen:
                raise UsageError(f"run {s.name} is listed twice (a --case, --exploration, "
                                 "--sync or --seed value is repeated)")
            seen.add(s.name)
    dirs = [Path(args.out) / s.name for s in specs]
    return _train(args, specs, dirs)


# -------------------------------------------------------------------------------- parser --
def _train_flags(p):
    p.add_argument("--episodes", type=positive_int, default=None,
                   help=f"episodes per run (default Table I's {Hyper.episodes}); wins over "
                   "episodes from --hyper and --set episodes=")
    p.add_argument("--hyper", metavar="YAML", help="hyperparameters file (Hyper fields)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override one hyperparameter with a YAML value, e.g. --set "
                   "peek_test=paper (repeatable; wins over --hyper, a later --set wins over "
                   "an earlier one, --episodes wins over --set episodes=)")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    p.add_argument("--threads", type=positive_int, default=1,
                   help="torch intra-op threads (default 1: numbers do not depend on it)")
    add_step_flag(p)
    p.add_argument("--checkpoint-every", type=positive_int, default=CHECKPOINT_EVERY,
                   metavar="K", help=f"checkpoint every K episodes (default {CHECKPOINT_EVERY})")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    add_cases_flag(p)


def build_parser() -> argparse.ArgumentParser:
    top = Parser(prog="raddqn", description=__doc__.splitlines()[0],
                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("--version", action="version", version=f"raddqn {__version__}")
    sub = top.add_subparsers(dest="command", required=True, parser_class=Parser)

    p = sub.add_parser("cases", help="list the case ids of the catalogue, one a line")
    add_cases_flag(p)
    p.set_defaults(func=cmd_cases)

    p = sub.add_parser("show", help="print a case's map and exposure field")
    p.add_argument("case", nargs="?", default=None)
    add_floor_flag(p)
    add_cases_flag(p)
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("ground-truth", help="Dijkstra path and certified optimum of a case")
    p.add_argument("case", nargs="?", default=None)
    add_floor_flag(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    add_reward_flags(p)
    p.add_argument("--gamma", type=float, default=Hyper.gamma,
                   help=f"discount of the optimum's objective (default Table I's {Hyper.gamma})")
    p.add_argument("--max-moves", type=int, default=Hyper.max_moves,
                   help="an episode fails after move MAX_MOVES + 1 (default "
                   f"{Hyper.max_moves})")
    add_budget_flags(p, DEFAULT_NODE_BUDGET)
    add_cases_flag(p)
    p.set_defaults(func=cmd_ground_truth)

    p = sub.add_parser("train", help="train one run into --out DIR")
    p.add_argument("--case", default=None, help="a catalogue case (or give --floor FILE)")
    add_floor_flag(p)
    p.add_argument("--exploration", choices=EXPLORATIONS, required=True)
    p.add_argument("--sync", choices=SYNCS, required=True)
    p.add_argument("--seed", type=seed, required=True, help="0 <= seed < 2**64")
    p.add_argument("--out", required=True, metavar="DIR", help="the run's directory")
    _train_flags(p)
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("train-batch", help="train many runs in one process (lockstep batch)",
                       description="Train the grid --case x --exploration x --sync x --seed, "
                       "the runs named by --run, or those listed in --runs-file, into "
                       "OUT/{case}/{exp}-{sync}/seed{s}.")
    p.add_argument("--case", nargs="+", default=None, help="catalogue cases (default case1)")
    add_floor_flag(p, many=True)
    p.add_argument("--exploration", nargs="+", choices=EXPLORATIONS, default=list(EXPLORATIONS))
    p.add_argument("--sync", nargs="+", choices=SYNCS, default=list(SYNCS))
    p.add_argument("--seed", nargs="+", type=seed, default=[RELEASE_SEEDS[0]],
                   help=f"seeds (default {RELEASE_SEEDS[0]}, the release's first)")
    p.add_argument("--runs-file", metavar="YAML",
                   help="a file {runs: [{case, exploration, sync, seed}, ...]} instead of a grid")
    p.add_argument("--run", nargs="+", metavar="NAME",
                   help="runs CASE/EXPLORATION-SYNC/seedSEED instead of a grid")
    p.add_argument("--out", default="results/runs", help="root of the run directories")
    _train_flags(p)
    p.set_defaults(func=cmd_train_batch)

    p = sub.add_parser(
        "replay-sync", help="replay Algorithm 2 over a training log (the release's format)",
        description="Run the trainer's Algorithm 2 rules (and win history) over the episodes "
        "of LOG (CSV: episode, outcome W/L/WL, moves; other columns ignored) and print one "
        "CSV row per target update: episode,kind,F,unsynced. Where LOG has the release's "
        "syncs column (kind:win_fraction:F:counter per update, joined by ;), one line on "
        "stderr says how many of its updates ours repeat and where the first differs.")
    p.add_argument("log", metavar="LOG.csv")
    p.add_argument("--sync", choices=SYNCS, default="improvised",
                   help="the update rule replayed (default improvised)")
    p.add_argument("--hyper", metavar="YAML", help="hyperparameters file (Hyper fields)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override one hyperparameter, e.g. --set win_history=clean")
    p.set_defaults(func=cmd_replay_sync, episodes=None)

    add_study_commands(sub)
    add_bench_command(sub)
    add_floors_command(sub)
    add_scaling_command(sub)
    return top


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except FloorError as e:  # every problem of a floor file, one line each
        for line in e.problems:
            print(f"raddqn: {line}", file=sys.stderr)
        return EXIT_USAGE
    except (UsageError, CaseError) as e:
        print(f"raddqn: {one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("raddqn: interrupted", file=sys.stderr)
        return 130

