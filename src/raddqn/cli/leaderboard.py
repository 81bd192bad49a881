"""``raddqn leaderboard {agents, references, run, report, bundle}`` (:mod:`raddqn.leaderboard`)."""

from __future__ import annotations

import json
from pathlib import Path

from ..leaderboard.agents import BUILTIN_NAMES, AgentError
from ..leaderboard.bundle import add_leaderboard
from ..leaderboard.config import LeaderboardConfigError, load_board
from ..leaderboard.jobs import agent_job, reference_job, split_floors
from ..leaderboard.registry import agent_names
from ..leaderboard.report import write_report
from ..study.bundle import BundleError
from .common import UsageError

__all__ = ["cmd_agents", "cmd_references", "cmd_run", "cmd_report", "cmd_bundle"]


def _board(path, check_agents: bool = True):
    try:
        return load_board(path, check_agents)
    except LeaderboardConfigError as e:
        raise UsageError("; ".join(e.problems)) from None


def _protocol_split(board, protocol: str, split: str):
    if protocol not in board.protocols:
        raise UsageError(f"leaderboard: --protocol {protocol}: not in {board.file} (it has "
                         f"{', '.join(board.protocols)})")
    splits = board.protocols[protocol].splits
    if split not in splits:
        raise UsageError(f"leaderboard: --split {split}: not a split of {protocol} in "
                         f"{board.file} (it has {', '.join(splits)})")


def cmd_agents(args) -> int:
    for name in agent_names():
        print(f"{name}\t{'built in' if name in BUILTIN_NAMES else 'entry point'}")
    return 0


def cmd_references(args) -> int:
    board = _board(args.config, check_agents=False)
    _protocol_split(board, args.protocol, args.split)
    refs = reference_job(board, args.protocol, args.split, Path(args.out))
    print(f"{len(refs)} floors' references to {args.out}")
    return 0


def cmd_run(args) -> int:
    board = _board(args.config)
    _protocol_split(board, args.protocol, args.split)
    if args.agent not in board.agents:
        raise UsageError(f"leaderboard: --agent {args.agent}: not an agent of {board.file} "
                         f"(it has {', '.join(board.agents)})")
    try:
        refs = json.loads(Path(args.references).read_text())
    except (OSError, ValueError) as e:
        raise UsageError(f"leaderboard: --references {args.references}: cannot read: "
                         f"{getattr(e, 'strerror', None) or e}") from None
    bar = None
    if not args.quiet:
        from tqdm import tqdm


        p = board.protocols[args.protocol]
        n = len(board.seeds) * (1 if p.name == "generalise"
                                else len(split_floors(p.splits[args.split])))
        bar = tqdm(total=n, desc=f"{args.agent} {args.protocol} {args.split}", unit="run")
    try:
        table = agent_job(board, args.agent, args.protocol, args.split, Path(args.out), refs,
                          progress=None if bar is None else (lambda: bar.update(1)))
    except AgentError as e:
        raise UsageError(str(e)) from None
    finally:
        if bar is not None:
            bar.close()
    ok = int(table["success"].sum())
    print(f"{args.agent} on {args.protocol}/{args.split}: {len(table)} scores, {ok} reach E; "
          f"{Path(args.out) / 'scores.csv'}")
    return 0


def cmd_report(args) -> int:
    board = _board(args.config, check_agents=False)
    md = Path(args.md) if args.md else Path(args.out) / "leaderboard.md"
    try:  # the scores are all read before anything is written
        write_report(board, [Path(s) for s in args.scores], Path(args.out), md=md,
                     figures=args.figures, data=args.data, copy_scores=not args.no_scores)
    except FileNotFoundError as e:
        raise UsageError(f"leaderboard report: --scores {e.filename}: no such file") from None
    except ValueError as e:  # a table without the leaderboard's columns
        raise UsageError(f"leaderboard report: {e}") from None
    print(f"the leaderboard to {md}")
    return 0


def cmd_bundle(args) -> int:
    _board(args.config, check_agents=False)
    try:
        m = add_leaderboard(args.out, args.results, args.config, commit=args.commit,
                            machine=args.machine, wall_time_s=args.wall_time,
                            command=args.command)
    except BundleError as e:
        raise UsageError(f"leaderboard bundle: {e}") from None
    lb = m["provenance"]["leaderboard"]
    n = sum(f["path"].startswith("leaderboard/") for f in m["files"])
    print(f"{args.out}/leaderboard: {n} files, {lb['runs']} runs, {lb['scores']} scores")
    return 0
