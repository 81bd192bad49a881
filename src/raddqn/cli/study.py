"""The study's tables and figures (the workflow's aggregation, tables and figures stages):
``concat``, ``table2``, ``compare`` and ``paper-check``, ``coverage`` (the intervals' measured
coverage), ``figure`` and ``bundle`` (the published results as data). None of them loads
torch: they read tables. The commands that read trained runs are :mod:`raddqn.cli.runs`, the
CI check :mod:`raddqn.cli.check`, the fidelity table :mod:`raddqn.cli.fidelity`.

Like the rest of the command line, bad input is one line on stderr and exit code 2;
``paper-check --strict`` exits with 1 when a cell differs.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..agent.hyper import EXPLORATIONS, SYNCS, VARIANTS
from ..files import atomic_write, write_table
from ..study.bundle import BundleError, make_bundle, verify
from ..study.compare import paper_check, paper_comparison
from ..study.coverage import STATISTICS as COVERAGE_STATISTICS
from ..study.coverage import quiet_coverage_table
from ..study.coverage import to_markdown as coverage_markdown
from ..study.defaults import PAPER_CASES
from ..study.figures import FIGURES, Results, draw
from ..study.tables import INTERVAL_NAMES, METRICS, read_paper_table, table2, to_latex, to_markdown
from ..world.cases import get_case
from .common import UsageError
from .reading import need_columns, read_csv, read_ground_truths
from .scaling import read_timings

__all__ = ["cmd_concat", "cmd_table2", "cmd_compare", "cmd_coverage", "cmd_paper_check",
           "cmd_figure", "cmd_bundle"]


def cmd_concat(args) -> int:
    write_table(pd.concat([read_csv(p) for p in args.inputs], ignore_index=True), args.out)
    return 0


def cmd_table2(args) -> int:
    runs = pd.concat([read_csv(p) for p in args.runs], ignore_index=True)
    need_columns(runs, args.runs[0], ["case", "exploration", "sync", "dnc"]
          + [m for m, _ in METRICS.values()])
    missing = [c for c in args.cases if c not in set(runs["case"])]
    if missing:
        raise UsageError(f"{' '.join(args.runs)}: no runs of case {missing[0]}")
    dnc_rule = (f"DNC: more than half of the seeds did not converge (win rate over the last "
                f"{args.dnc_last} episodes below {args.dnc_win:.0%}, or a final greedy path "
                "that misses the exit).")
    for name, (metric, definition) in METRICS.items():
        method = args.interval if name == "main" else args.greedy_interval
        t = table2(runs, metric, args.cases, args.confidence, args.resamples, args.seed, method)
        stem = args.out_prefix + ("" if name == "main" else f"_{name}")
        title = "Table II" + ("" if name == "main" else ", final greedy policy")
        caption = (f"{definition[0].upper()}{definition[1:]}, mean over seeds "
                   f"[{args.confidence:.0%} {INTERVAL_NAMES[method]} CI] per exploration "
                   "and sync variant. " + dnc_rule)
        for ext, text in ((".md", to_markdown(t, title, definition, args.confidence, dnc_rule,
                                              method=method)),
                          (".tex", to_latex(t, caption))):
            atomic_write(Path(stem + ext), lambda p, text=text: Path(p).write_text(text))
        atomic_write(Path(stem + ".csv"), lambda p, t=t: t.to_csv(p, index=False,
                                                                  float_format="%.6g"))
    return 0


def cmd_compare(args) -> int:
    runs, t = read_csv(args.runs), read_csv(args.table)
    if not Path(args.paper).exists():
        raise UsageError(f"{args.paper}: no such file")
    paper = read_paper_table(args.paper)
    gts = read_ground_truths(args.ground_truth, args.cases)
    episodes = None
    if args.episodes:
        cols = ["case", "exploration", "sync", "seed", "episode", "return_per_step"]
        try:
            episodes = read_csv(args.episodes, usecols=cols)
        except ValueError as e:  # pandas: usecols not found
            raise UsageError(f"{args.episodes}: {str(e).splitlines()[0]}") from None
    screened = [c for c in t["case"].unique() if get_case(c, args.cases).screened]
    text = paper_comparison(runs, t, paper, gts, args.confidence, episodes, args.window,
                            screened, args.resamples, args.seed, args.interval,
                            args.greedy_interval, args.effect_interval, args.stability_level,
                            args.stability_resamples, args.stability_seed,
                            read_timings(args.scaling) if args.scaling else None)
    atomic_write(Path(args.out), lambda p: Path(p).write_text(text))
    return 0


def cmd_coverage(args) -> int:
    paths = sorted(Path(args.results).glob("summary/*/runs.csv"))
    if not paths:
        raise UsageError(f"--results {args.results}: no summary/CASE/runs.csv under it (the "
                         "published bundle paper_figures/data, or a workflow's results root)")
    runs = pd.concat([read_csv(p) for p in paths], ignore_index=True)
    cols = ["case", "exploration", "sync", "seed"] + [c for c, _ in COVERAGE_STATISTICS.values()]
    need_columns(runs, paths[0], cols)
    many = None
    if args.population != "none":
        many = read_csv(args.population)
        need_columns(many, args.population, cols)
        if len(many) < 10:
            raise UsageError(f"{args.population}: {len(many)} runs: a population needs at least "
                             "10")
    table = quiet_coverage_table(runs, many, args.seeds, args.draws, args.confidence,
                                 args.resamples, args.seed)
    text = coverage_markdown(table, args.confidence)
    print(text, end="")
    if args.out:
        atomic_write(Path(args.out), lambda p: Path(p).write_text(text))
    if args.csv:
        atomic_write(Path(args.csv), lambda p: table.to_csv(p, index=False, float_format="%.6g"))
    return 0


def cmd_paper_check(args) -> int:
    t = read_csv(args.table)
    if not Path(args.paper).exists():
        raise UsageError(f"{args.paper}: no such file")
    text, bad = paper_check(t, read_paper_table(args.paper), args.tolerance)
    print(text, end="")
    return 1 if (bad and args.strict) else 0


def cmd_figure(args) -> int:
    if args.name not in FIGURES:
        raise UsageError(f"figure: unknown figure {args.name!r} (one of {', '.join(FIGURES)})")
    e, _, s = args.variant.partition("-")
    if args.variant != "best" and (e not in EXPLORATIONS or s not in SYNCS):
        raise UsageError(f"--variant {args.variant}: expected best or EXPLORATION-SYNC (one of "
                         f"{', '.join(f'{x}-{y}' for x, y in VARIANTS)})")
    out = Path(args.out)
    if out.is_dir() or (out.parent.exists() and not out.parent.is_dir()):
        raise UsageError(f"--out {args.out}: expected a PNG file path, got "
                         f"{'a directory' if out.is_dir() else 'a path under a file'}")
    if args.data and not args.data.endswith((".csv", ".csv.gz")):
        raise UsageError(f"--data {args.data}: expected a .csv or .csv.gz file path")
    try:
        draw(args.name, Results(args.results, args.cases, args.window, args.variant), args.out,
             args.data)
    except FileNotFoundError as e:
        raise UsageError(f"figure {args.name}: missing input {e.filename}") from None
    return 0


def cmd_bundle(args) -> int:
    try:
        if args.verify:
            m = verify(args.verify)
            p = m["provenance"]
            print(f"{args.verify}: {len(m['files'])} files match the manifest ({p['runs']} runs "
                  f"of cases {', '.join(p['cases'])}, training commit {p['training_commit']})")
            return 0
        if not args.out:
            raise UsageError("bundle: --out DIR is required (or --verify DIR)")
        cases = args.case or _summarized_cases(Path(args.results))
        if not cases:
            raise UsageError(f"bundle: no case summaries under {args.results}/summary/ "
                             "(run the workflow first)")
        m = make_bundle(args.results, args.out, cases, commit=args.commit,
                        machine=args.machine, wall_time_s=args.wall_time,
                        command=args.command)
    except BundleError as e:
        raise UsageError(str(e)) from None
    total = sum(f["bytes"] for f in m["files"])
    print(f"{args.out}: {len(m['files'])} files, {total / 2**20:.1f} MiB, "
          f"{m['provenance']['runs']} runs of cases {', '.join(cases)}")
    return 0


def _summarized_cases(results: Path) -> list[str]:
    """The cases with a summary under ``results``, the paper's first, in its order."""
    have = {p.parent.name for p in results.glob("summary/*/runs.csv")}
    return [c for c in PAPER_CASES if c in have] + sorted(have - set(PAPER_CASES))
