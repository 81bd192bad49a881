"""The study's commands that read trained runs: ``summarize`` (one case's run summary),
``progress`` (where a long training study stands) and ``regreedy`` (greedy.json again from a
finished run's saved network). Bad input is one line on stderr and exit code 2.
"""

from __future__ import annotations

import time
from collections import defaultdict
from pathlib import Path

from ..agent.greedy import recompute_greedy
from ..agent.run_files import run_progress, write_greedy
from ..files import write_table
from ..study.summary import summarize_case
from .common import UsageError
from .reading import read_ground_truths

__all__ = ["cmd_summarize", "cmd_progress", "cmd_regreedy", "progress_table"]


def cmd_summarize(args) -> int:
    gts = read_ground_truths([args.ground_truth], args.cases)
    (gt,) = gts.values()
    for d in args.run_dir:
        if not (Path(d) / "run.json").exists():
            raise UsageError(f"{d}: not a finished run directory (no run.json)")
    try:
        runs, eps = summarize_case(args.run_dir, gt, args.window, args.dnc_last, args.dnc_win)
    except ValueError as e:
        raise UsageError(str(e)) from None
    out = Path(args.out)
    write_table(eps, out / "episodes.csv.gz")
    write_table(runs, out / "runs.csv")
    return 0


def progress_table(rows, now: float) -> str:
    """Text table of :func:`raddqn.agent.run_files.run_progress` rows, one line per case x variant."""
    groups = defaultdict(list)
    for r in rows:
        groups[r["run"].rsplit("/", 1)[0]].append(r)
    lines = [f"{'case/variant':<28} {'complete':>8} {'running':>7} {'episodes reached':>17} "
             f"{'updated':>9}  errors"]
    for key in sorted(groups):
        g = groups[key]
        n = {s: sum(r["state"] == s for r in g)
             for s in ("complete", "error", "running", "unreadable checkpoint")}
        live = [r for r in g if r["state"] != "complete"]
        reach = (f"{min(r['episodes'] for r in live)}-{max(r['episodes'] for r in live)}"
                 if live else "-")
        age = now - max(r["updated"] for r in g)
        ago = f"{age / 60:.0f} min ago" if age < 6000 else f"{age / 3600:.0f} h ago"
        bad = [f"{n['error']} failed"] if n["error"] else []
        bad += ([f"{n['unreadable checkpoint']} unreadable checkpoint"]
                if n["unreadable checkpoint"] else [])
        lines.append(f"{key:<28} {n['complete']:>4}/{len(g):<3} {n['running']:>7} {reach:>17} "
                     f"{ago:>9}  {', '.join(bad)}")
    done = sum(r["state"] == "complete" for r in rows)
    lines.append(f"{done} of {len(rows)} run directories complete")
    return "\n".join(lines) + "\n"


def cmd_progress(args) -> int:
    if not Path(args.runs).is_dir():
        raise UsageError(f"--runs {args.runs}: no such directory")
    rows = run_progress(args.runs)
    if not rows:
        raise UsageError(f"--runs {args.runs}: no run directories (CASE/EXPLORATION-SYNC/seedN)")
    print(progress_table(rows, time.time()), end="")
    return 0


def cmd_regreedy(args) -> int:
    dirs = [Path(d) for d in args.run_dir]
    for d in dirs:
        if not (d / "run.json").exists() or not (d / "model.pt").exists():
            raise UsageError(f"{d}: not a finished run directory (needs run.json and model.pt)")
    new = {}
    for d in dirs:  # every directory is checked (and its walk computed) before any is written
        try:
            new[d] = recompute_greedy(d)
        except ValueError as e:
            raise UsageError(str(e)) from None
    reached = 0
    for d, g in new.items():
        write_greedy(d, g)
        reached += g["won"]
        if not args.quiet:
            print(f"{d}: {'reaches E' if g['won'] else 'misses E'} in {g['steps']} moves, "
                  f"noisy walks reach E {g['noisy_win_rate']:.0%}")
    print(f"{len(dirs)} greedy.json rewritten; {reached} greedy paths reach the exit")
    return 0
