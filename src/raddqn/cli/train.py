"""``raddqn train``, ``raddqn train-batch`` and ``raddqn replay-sync``: training runs into
their directories (:func:`raddqn.agent.runner.train_runs`) and Algorithm 2 replayed over a
training log; with :func:`resolve_device` and :func:`checked_step`, which ``raddqn bench``
shares.

Every check comes before anything is written: a bad hyperparameter, case, run list or output
directory is one line on stderr and exit code 2.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import torch
import yaml
from tqdm import tqdm

from ..agent.episode_floors import EpisodeFloors, check_family_runs, family_floor
from ..agent.fused import resolve_step
from ..agent.hyper import EXPLORATIONS, LOG_COLUMN, SYNCS, Hyper, RunSpec
from ..agent.run_files import CheckpointError
from ..agent.run_id import RunId
from ..agent.runner import train_runs
from ..study.release_log import agreement, format_updates, read_log, read_log_syncs, replay_sync
from ..world.cases import Case, get_case
from ..world.floors import load_floor
from .common import (
    UsageError,
    case_of,
    floor_max_moves,
    one_line,
    read_yaml,
    seed_problem,
    yaml_problem,
)

__all__ = ["cmd_train", "cmd_train_batch", "cmd_replay_sync", "resolve_device", "checked_step"]


def resolve_device(name: str) -> str:
    """``auto`` -> cuda when available, else cpu; ``cuda`` without a device is a UsageError."""
    if name == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise UsageError("--device cuda: no CUDA device is available")
    return name


def checked_step(step: str, hyper, device: str) -> str:
    """The step that will train (``auto`` resolved); a :class:`UsageError` where ``fused`` was
    asked for and cannot run."""
    try:
        return resolve_step(step, hyper, device)
    except RuntimeError as e:
        raise UsageError(f"--step fused: {e}") from None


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
    try:
        cases = [family_floor(s.family, EpisodeFloors.of(s).next()) if s.family is not None
                 else s.case if isinstance(s.case, Case) else get_case(s.case, args.cases)
                 for s in specs]
    except ValueError as e:  # an unknown family or split
        raise UsageError(one_line(str(e))) from None
    cap = floor_max_moves(cases, hyper.max_moves, Hyper.max_moves, "max_moves")
    if cap != hyper.max_moves:
        hyper = dataclasses.replace(hyper, max_moves=cap)
    try:
        check_family_runs(specs, hyper)
    except ValueError as e:
        raise UsageError(str(e)) from None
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


def _spec(case, exploration, sync, seed, **family):
    try:
        return RunSpec(case, exploration, sync, seed, **family)
    except ValueError as e:
        raise UsageError(str(e)) from None


def cmd_train(args) -> int:
    if getattr(args, "family", None) is not None:
        if args.case is not None or args.floor is not None:
            raise UsageError("train: give --case, --floor or --family, not two of them")
        spec = _spec(None, args.exploration, args.sync, args.seed, family=args.family,
                     split=args.split or "train")
        return _train(args, [spec], [args.out])
    if getattr(args, "split", None) is not None:
        raise UsageError("train: --split needs --family")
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
