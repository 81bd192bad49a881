"""Time how fast ``raddqn`` commands start and finish (not a test).

Run: ``python benchmarks/bench_startup.py [--runs 7] [--tree SRC ...] [--only WORD ...]`` from
the repository root. Each command runs ``--runs`` times as a subprocess of the ``raddqn`` on
PATH (the console script the workflow and the tests call), output discarded, with
``PYTHONPATH`` set to each ``--tree`` in turn (default: ``src``, this checkout), the trees
alternating run by run so that a busy machine slows them alike; the table gives each
command's fastest wall time per tree (on a shared machine the fastest is the one to
compare) and its exit code. ``python -c pass`` and ``import raddqn`` (which registers
``RadGrid-v0`` and so imports Gymnasium and NumPy) are the floor under every command. To
compare with another commit: ``git archive COMMIT | tar -x -C /tmp/old`` and
``--tree /tmp/old/src src``.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: (name, argv); ``{out}`` is a fresh empty directory for each run
COMMANDS = (
    ("python -c pass", [sys.executable, "-c", "pass"]),
    ("import raddqn", [sys.executable, "-c", "import raddqn"]),
    ("raddqn --help", ["raddqn", "--help"]),
    ("raddqn train --help", ["raddqn", "train", "--help"]),
    ("raddqn cases", ["raddqn", "cases"]),
    ("raddqn show case1", ["raddqn", "show", "case1"]),
    ("raddqn floors list", ["raddqn", "floors", "list"]),
    ("raddqn floors show paper-10 0", ["raddqn", "floors", "show", "paper-10", "0"]),
    ("raddqn floors split paper-10 test", ["raddqn", "floors", "split", "paper-10", "test"]),
    ("raddqn ground-truth case1", ["raddqn", "ground-truth", "case1"]),
    ("raddqn fidelity", ["raddqn", "fidelity"]),
    ("raddqn figure fig2_reward_function", ["raddqn", "figure", "fig2_reward_function",
                                            "--results", "paper_figures/data", "--out",
                                            "{out}/fig.png"]),
    ("raddqn concat", ["raddqn", "concat", "--out", "{out}/runs.csv",
                       "paper_figures/data/summary/case1/runs.csv"]),
    ("raddqn paper-check", ["raddqn", "paper-check", "--table",
                            "paper_figures/tables/table2.csv"]),
    ("raddqn check (case1 runs)", ["raddqn", "check", "--summary",
                                   "paper_figures/data/summary/case1/runs.csv", "--reference",
                                   "config/reference/quick.csv", "--exact",
                                   "config/reference/quick-exact.json"]),
    ("raddqn train --episodes 1", ["raddqn", "train", "--case", "case1", "--exploration",
                                   "restricted", "--sync", "vanilla", "--seed", "3007",
                                   "--episodes", "1", "--quiet", "--out", "{out}"]),
)


def time_command(argv: list[str], trees: list[str], runs: int) -> tuple[dict, dict]:
    """Wall seconds of ``runs`` runs of ``argv`` under each tree (alternating), and each
    tree's last exit code."""
    times: dict[str, list[float]] = {t: [] for t in trees}
    rc: dict[str, int] = {}
    for _ in range(runs):
        for tree in trees:
            tmp = tempfile.mkdtemp(prefix="raddqn-startup-")
            cmd = [a.replace("{out}", str(Path(tmp) / "run")) for a in argv]
            env = {**os.environ, "PYTHONPATH": str(Path(tree).resolve())}
            t = time.perf_counter()
            rc[tree] = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      env=env).returncode
            times[tree].append(time.perf_counter() - t)
            shutil.rmtree(tmp)
    return times, rc


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="runs of each command (default 7)")
    ap.add_argument("--tree", nargs="+", default=["src"], metavar="SRC",
                    help="source trees to time, PYTHONPATH of each (default: src)")
    ap.add_argument("--only", nargs="+", metavar="WORD", default=None,
                    help="only the commands whose name contains one of these words")
    args = ap.parse_args()
    print(f"machine: {_cpu()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"fastest of {args.runs} runs, s")
    for i, tree in enumerate(args.tree):
        print(f"  tree {i + 1}: {tree}")
    print(f"{'command':<40}" + "".join(f"{f'tree {i + 1}':>10}{'exit':>6}"
                                       for i in range(len(args.tree))))
    for name, argv in COMMANDS:
        if args.only and not any(w in name for w in args.only):
            continue
        times, rc = time_command(argv, args.tree, args.runs)
        print(f"{name:<40}" + "".join(f"{min(times[t]):>10.2f}{rc[t]:>6}" for t in args.tree),
              flush=True)


if __name__ == "__main__":
    main()
