"""The study commands of ``raddqn`` (the workflow's aggregation, tables and checks stages):
``summarize``, ``concat``, ``table2``, ``compare``, ``check`` and ``paper-check``, ``coverage``
(the intervals' measured coverage), and
``bundle`` (the published results as data), ``progress`` (where a long training study stands) and ``regreedy`` (greedy.json again from
a finished run's saved network).

Like the rest of the command line, bad input is one line on stderr and exit code 2; ``check``
and ``paper-check --strict`` exit with 1 when numbers drift.
"""

from __future__ import annotations

import json
import os
import shlex
import sys
import time
from collections import defaultdict
from pathlib import Path

import pandas as pd

from ..agent.fingerprint import describe, fingerprint_id, machine_fingerprint
from ..agent.fused import resolve_step
from ..agent.greedy import recompute_greedy
from ..agent.hyper import EXPLORATIONS, RELEASE_SEEDS, SYNCS, VARIANTS
from ..agent.run_files import run_progress, write_greedy
from ..data import data_file
from ..files import atomic_write, write_table
from ..study.bundle import BundleError, make_bundle, verify
from ..study.check import METRICS as CHECK_METRICS
from ..study.check import (
    check_exact,
    check_statistical,
    exact_entry,
    format_check,
    load_exact,
    load_statistical,
    summary_fingerprint,
    write_exact,
)
from ..study.compare import paper_check, paper_comparison
from ..study.coverage import STATISTICS as COVERAGE_STATISTICS
from ..study.coverage import quiet_coverage_table
from ..study.coverage import to_markdown as coverage_markdown
from ..study.defaults import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    COVERAGE_DRAWS,
    COVERAGE_POPULATION,
    COVERAGE_RESAMPLES,
    COVERAGE_SEED,
    DNC_LAST_EPISODES,
    DNC_MIN_WIN_RATE,
    EFFECT_METHOD,
    FIGURE_VARIANT,
    GREEDY_METHOD,
    INTERVAL_METHOD,
    INTERVAL_METHODS,
    PAPER_CASES,
    PAPER_TOLERANCE,
    STABILITY_LEVEL,
    STABILITY_RESAMPLES,
    STABILITY_SEED,
    TABLE2_CASES,
    WINDOW,
)
from ..study.fidelity import default_fidelity_path, load_fidelity, to_csv
from ..study.fidelity import to_markdown as fidelity_markdown
from ..study.figures import FIGURES, Results, draw
from ..study.paired import EXACT_COLUMNS, RUN_KEYS, judge, load_limits, paired_runs
from ..study.power import check_power
from ..study.summary import summarize_case
from ..study.tables import INTERVAL_NAMES, METRICS, read_paper_table, table2, to_latex, to_markdown
from ..world.cases import get_case
from .common import UsageError, add_cases_flag, nonnegative_int, positive_int, probability
from .scaling import read_timings

__all__ = ["add_study_commands"]


def _csv(path, usecols=None):
    try:
        return pd.read_csv(path, comment="#", usecols=usecols)
    except FileNotFoundError:
        raise UsageError(f"{path}: no such file") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise UsageError(f"{path}: not a readable CSV table ({str(e).splitlines()[0]})") from None


def _need(df, path, columns):
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise UsageError(f"{path}: missing columns {', '.join(missing)}")


def _ground_truths(paths, cases_file) -> dict:
    out = {}
    for p in paths:
        try:
            g = json.loads(Path(p).read_text())
        except FileNotFoundError:
            raise UsageError(f"{p}: no such file") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise UsageError(f"{p}: not a ground-truth JSON file ({e})") from None
        if not isinstance(g, dict) or not {"case", "dijkstra", "optimum"} <= set(g):
            raise UsageError(f"{p}: not a ground-truth JSON file (needs case, dijkstra, optimum)")
        g["grid_size"] = get_case(g["case"], cases_file).grid_size
        out[g["case"]] = g
    return out


def cmd_summarize(args) -> int:
    gts = _ground_truths([args.ground_truth], args.cases)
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


def cmd_concat(args) -> int:
    write_table(pd.concat([_csv(p) for p in args.inputs], ignore_index=True), args.out)
    return 0


def cmd_table2(args) -> int:
    runs = pd.concat([_csv(p) for p in args.runs], ignore_index=True)
    _need(runs, args.runs[0], ["case", "exploration", "sync", "dnc"]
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
    runs, t = _csv(args.runs), _csv(args.table)
    if not Path(args.paper).exists():
        raise UsageError(f"{args.paper}: no such file")
    paper = read_paper_table(args.paper)
    gts = _ground_truths(args.ground_truth, args.cases)
    episodes = None
    if args.episodes:
        cols = ["case", "exploration", "sync", "seed", "episode", "return_per_step"]
        try:
            episodes = _csv(args.episodes, usecols=cols)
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
    runs = pd.concat([_csv(p) for p in paths], ignore_index=True)
    cols = ["case", "exploration", "sync", "seed"] + [c for c, _ in COVERAGE_STATISTICS.values()]
    _need(runs, paths[0], cols)
    many = None
    if args.population != "none":
        many = _csv(args.population)
        _need(many, args.population, cols)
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


def _summary_machine(runs) -> dict | None:
    """This machine's fingerprint, if it is the one the summary's runs were trained on."""
    fid = summary_fingerprint(runs)
    if fid is None:
        return None
    for step in ("fused", "reference"):
        for threads in range(1, (os.cpu_count() or 1) + 1):
            fp = machine_fingerprint(threads, step)
            if fingerprint_id(fp) == fid:
                return fp
    return None


def cmd_check(args) -> int:
    runs = _csv(args.summary)
    _need(runs, args.summary, ["case", "exploration", "sync", "seed", "episodes", *CHECK_METRICS])
    fid = summary_fingerprint(runs)
    if args.write_exact:
        fp = _summary_machine(runs)
        if fp is None:
            raise UsageError(f"{args.summary}: its runs were not all trained on this machine "
                             f"(fingerprint {fid or 'mixed or unknown'}), so this machine cannot "
                             "write their exact reference")
        try:
            write_exact(args.write_exact, fid, exact_entry(runs, fp, "raddqn check " + " ".join(
                shlex.quote(a) for a in sys.argv[2:])))
        except ValueError as e:
            raise UsageError(str(e)) from None
        print(f"{args.write_exact}: the exact reference of machine {fid}")
        return 0
    paired = None
    try:
        exact = load_exact(args.exact)["machines"] if args.exact else {}
        entry = exact.get(fid) if fid else None
        mode = args.mode if args.mode != "auto" else ("exact" if entry else "statistical")
        if mode == "exact":
            if entry is None:
                raise UsageError(f"--mode exact: {args.exact}: no exact reference for the runs' "
                                 f"machine fingerprint {fid or '(mixed or unknown)'}")
            t, q, q_max = check_exact(runs, entry), None, None
            line = (f"mode: exact (machine fingerprint {fid} of {args.exact}: "
                    f"{describe(entry['fingerprint'])})")
        else:
            if not args.reference:
                raise UsageError("check: statistical mode needs --reference FILE")
            ref, z, q_max = load_statistical(args.reference)
            t, q = check_statistical(runs, ref, z, q_max)
            why = ("forced" if args.mode == "statistical" else
                   f"machine fingerprint {fid or '(mixed or unknown)'} has no exact reference"
                   + (f" in {args.exact}" if args.exact else ""))
            paired = _paired(args, why)
            line = (paired[0] if paired else
                    f"mode: statistical, unpaired ({why}; reference {args.reference}: "
                    f"{int(ref['n_ref'].iloc[0])} seeds, z = {z:.3f}, q_max = {q_max:.3f})")
    except ValueError as e:
        raise UsageError(str(e)) from None
    if paired:  # the paired test decides; the unpaired numbers follow for information
        text = "\n".join([line, "the paired test (it decides):", *paired[1]]) + "\n"
        text += format_check(t, "the unpaired numbers, for information:", q, q_max)
        ok = paired[2]
    else:
        text = format_check(t, line, q, q_max)
        ok = bool(t["pass"].all()) and (q is None or q <= q_max)
    text += ADD_A_MACHINE
    print(text, end="")
    if args.out and ok:
        atomic_write(Path(args.out), lambda p: Path(p).write_text(text))
    return 0 if ok else 1


#: what the check prints about exact references: how to add one's own and what it proves
ADD_A_MACHINE = (
    "exact references: a machine whose runs carry a fingerprint of config/reference/"
    "quick-exact.json is checked to the last bit; to add your own, run the quick grid once "
    "from a version you trust and then `raddqn check --summary results/quick/summary/runs.csv "
    "--write-exact config/reference/quick-exact.json`: later checks on that machine then catch "
    "any change against that earlier run of yours (a regression check), not whether that "
    "version reproduces the paper.\n")


def _paired(args, why: str):
    """The paired test (raddqn.study.paired) where its inputs are given and the random streams
    agree: (mode line, rule lines, pass); None to fall back on the unpaired numbers."""
    if not (args.episodes and args.paired):
        return None
    limits = load_limits(args.paired)
    ref_path = Path(args.paired).parent / limits.get("episodes_file", "quick-episodes.csv.gz")
    now, ref = _csv(args.episodes), _csv(ref_path)
    for path, df in ((args.episodes, now), (ref_path, ref)):
        _need(df, path, [*RUN_KEYS, "episode", *EXACT_COLUMNS, "epsilon", "mean_loss"])
    per_run = paired_runs(now, ref)
    if per_run.empty or not bool(per_run["streams"].all()):
        print(f"raddqn check: {int((~per_run['streams']).sum()) if len(per_run) else 'all'} "
              f"runs' first episode differs from the reference's ({ref_path}): the random "
              "streams differ (another torch?), so the runs cannot be paired; the unpaired "
              "numbers decide", file=sys.stderr)
        return None
    ok, lines = judge(per_run, limits)
    head = (f"mode: statistical, paired ({why}; each run against the reference's of the same "
            f"seed, episode by episode: {ref_path}, limits {args.paired}, set on "
            f"{limits.get('null_runs', '?')} runs that change the rounding only; false alarms "
            f"at most {limits.get('false_alarm_upper', float('nan')):.2%})")
    first = per_run.sort_values("diverge").head(5)
    lines.append("earliest divergences: " + ", ".join(
        f"{r.case}/{r.exploration}-{r.sync}/seed{r.seed} episode {r.diverge}"
        for r in first.itertuples()))
    return head, lines, ok


def cmd_check_power(args) -> int:
    try:
        s = check_power(args.work, args.out_dir, machine_fingerprint(1, resolve_step("auto")),
                        args.pool, args.grid)
    except (ValueError, RuntimeError) as e:
        raise UsageError(str(e)) from None
    print(f"{args.out_dir}: quick-exact.json (machine {s['fingerprint_id']}), quick.csv "
          f"(z {s['z']:.3f}, q_max {s['q_max']:.3f}), power.csv, power.md; false alarms "
          f"{s['false_alarms']} of {s['false_alarm_triples']} triples")
    return 0


def cmd_paper_check(args) -> int:
    t = _csv(args.table)
    if not Path(args.paper).exists():
        raise UsageError(f"{args.paper}: no such file")
    text, bad = paper_check(t, read_paper_table(args.paper), args.tolerance)
    print(text, end="")
    return 1 if (bad and args.strict) else 0


def cmd_fidelity(args) -> int:
    try:
        rows = load_fidelity(args.table)
    except ValueError as e:
        raise UsageError(str(e)) from None
    text = fidelity_markdown(rows) if args.format == "md" else to_csv(rows)
    if args.out:
        atomic_write(Path(args.out), lambda p: Path(p).write_text(text, encoding="utf-8"))
    else:
        print(text, end="")
    return 0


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


def add_study_commands(sub) -> None:
    """Add the study's commands to the sub-command parsers ``sub``, in this order."""
    _add_summarize(sub)
    _add_concat(sub)
    _add_table2(sub)
    _add_compare(sub)
    _add_coverage(sub)
    _add_check(sub)
    _add_check_power(sub)
    _add_figure(sub)
    _add_bundle(sub)
    _add_fidelity(sub)
    _add_progress(sub)
    _add_regreedy(sub)
    _add_paper_check(sub)


def _dnc_flags(p) -> None:
    """The DNC test's flags: its last episodes and its win rate."""
    p.add_argument("--dnc-last", type=positive_int, default=DNC_LAST_EPISODES, metavar="N",
                   help="DNC test: win rate over a run's last N episodes (default "
                   f"{DNC_LAST_EPISODES})")
    p.add_argument("--dnc-win", type=probability, default=DNC_MIN_WIN_RATE, metavar="RATE",
                   help=f"DNC test: ... below RATE (default {DNC_MIN_WIN_RATE})")


def _interval_flags(p) -> None:
    """The intervals' flags: method, greedy method, level, resamples and their seed."""
    p.add_argument("--interval", choices=INTERVAL_METHODS, default=INTERVAL_METHOD,
                   help="confidence interval of a Table II cell's mean over seeds (the mean "
                   "reward per step): t (Student's), percentile, bca (scipy.stats.bootstrap) "
                   f"or bootstrap-t (default {INTERVAL_METHOD}; each default chosen by "
                   "measured coverage: raddqn coverage)")
    p.add_argument("--greedy-interval", choices=INTERVAL_METHODS, default=GREEDY_METHOD,
                   help="the same for Table II greedy's cells (the greedy path's discounted "
                   f"return; default {GREEDY_METHOD})")
    p.add_argument("--confidence", type=probability, default=CONFIDENCE,
                   help=f"level of every interval (default {CONFIDENCE})")
    p.add_argument("--resamples", type=positive_int, default=BOOTSTRAP_RESAMPLES,
                   help="resamples of a bootstrap interval (not t; default "
                   f"{BOOTSTRAP_RESAMPLES})")
    p.add_argument("--seed", type=nonnegative_int, default=BOOTSTRAP_SEED,
                   help=f"seed of those resamples (default {BOOTSTRAP_SEED})")


def _window_flag(p) -> None:
    """The moving-average window."""
    p.add_argument("--window", type=positive_int, default=WINDOW,
                   help=f"moving-average window in episodes (default {WINDOW})")


def _add_summarize(sub) -> None:
    """``raddqn summarize``: one case's run summary."""
    p = sub.add_parser("summarize", help="tidy tables of one case's finished runs")
    p.add_argument("--run-dir", nargs="+", required=True, metavar="DIR")
    p.add_argument("--ground-truth", required=True, metavar="JSON",
                   help="the case's `raddqn ground-truth --json` output")
    _window_flag(p)
    _dnc_flags(p)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="writes DIR/runs.csv and DIR/episodes.csv.gz")
    add_cases_flag(p)
    p.set_defaults(func=cmd_summarize)


def _add_concat(sub) -> None:
    """``raddqn concat``: concatenated tables."""
    p = sub.add_parser("concat", help="concatenate CSV tables (plain or .gz)")
    p.add_argument("--out", required=True)
    p.add_argument("inputs", nargs="+")
    p.set_defaults(func=cmd_concat)


def _add_table2(sub) -> None:
    """``raddqn table2``: Table II."""
    p = sub.add_parser("table2", help="Table II (CSV, Markdown, LaTeX) from the run summary")
    p.add_argument("--runs", nargs="+", required=True, metavar="CSV",
                   help="the summary's runs.csv (several are concatenated)")
    p.add_argument("--cases", nargs="+", default=list(TABLE2_CASES),
                   help=f"table rows (default {' '.join(TABLE2_CASES)})")
    p.add_argument("--out-prefix", default="results/table2",
                   help="writes PREFIX.{csv,md,tex} and PREFIX_greedy.{csv,md,tex}")
    _interval_flags(p)
    _dnc_flags(p)
    p.set_defaults(func=cmd_table2)


def _add_compare(sub) -> None:
    """``raddqn compare``: the paper comparison."""
    p = sub.add_parser("compare", help="the paper against the reproduction (Markdown)")
    p.add_argument("--runs", required=True, metavar="CSV")
    p.add_argument("--table", required=True, metavar="CSV", help="our table2.csv")
    p.add_argument("--paper", default=str(data_file("paper", "table2.csv")), metavar="CSV",
                   help="the paper's Table II (default: the shipped config/paper/table2.csv)")
    p.add_argument("--ground-truth", nargs="+", required=True, metavar="JSON")
    p.add_argument("--episodes", metavar="CSV",
                   help="the summary's episodes.csv.gz (for the convergence-speed claim)")
    _window_flag(p)
    _interval_flags(p)
    p.add_argument("--effect-interval", choices=INTERVAL_METHODS, default=EFFECT_METHOD,
                   help="confidence interval of the early-rise effect (improvised minus vanilla "
                   "sync over six cells): t (Welch's), percentile, bca or bootstrap-t (default "
                   f"{EFFECT_METHOD}, chosen by measured coverage: raddqn coverage)")
    p.add_argument("--stability-level", type=probability, default=STABILITY_LEVEL,
                   metavar="SHARE", help="a verdict is printed when at least SHARE of the seed "
                   "resamples give it, else 'inconclusive with N seeds' (default "
                   f"{STABILITY_LEVEL})")
    p.add_argument("--stability-resamples", type=positive_int, default=STABILITY_RESAMPLES,
                   metavar="N", help="resamples of the seeds (each cell's, with replacement) "
                   f"each verdict is judged on again (default {STABILITY_RESAMPLES})")
    p.add_argument("--stability-seed", type=nonnegative_int, default=STABILITY_SEED,
                   help=f"seed of those resamples (default {STABILITY_SEED})")
    p.add_argument("--scaling", metavar="CSV", default=None,
                   help="the ground truth's timings (raddqn scaling measure; the committed "
                   "paper_figures/timings/ground_truth_scaling.csv): the introduction's claim "
                   "of an exponential cost gets its row")
    p.add_argument("--out", default="results/paper_comparison.md")
    add_cases_flag(p)
    p.set_defaults(func=cmd_compare)


def _add_coverage(sub) -> None:
    """``raddqn coverage``: the intervals' measured coverage."""
    p = sub.add_parser("coverage", help="how often each interval method covers the truth with "
                       "the study's seeds, by simulation from the bundle's runs (a few minutes)",
                       description="Draw --seeds seeds many times from populations built from "
                       "runs we have (the bundle's per-seed values standardised and pooled; each "
                       "cell's own seeds; one cell trained with many seeds, --population; a "
                       "normal reference) and print, per statistic (a Table II cell, a Table II "
                       "greedy cell, the early-rise effect of six cells) and population, the "
                       "share of draws whose interval holds the population's mean, for every "
                       "interval method (raddqn.study.coverage). docs/results.md states the numbers.")
    p.add_argument("--results", default="paper_figures/data", metavar="DIR",
                   help="the runs: DIR/summary/*/runs.csv (default the published bundle)")
    p.add_argument("--population", default=COVERAGE_POPULATION, metavar="CSV",
                   help="per-run summary of one cell trained with many seeds, or none (default "
                   f"{COVERAGE_POPULATION})")
    p.add_argument("--seeds", type=positive_int, default=len(RELEASE_SEEDS),
                   help=f"seeds per drawn cell (default {len(RELEASE_SEEDS)}, the study's)")
    p.add_argument("--draws", type=positive_int, default=COVERAGE_DRAWS,
                   help=f"draws per statistic and population (default {COVERAGE_DRAWS})")
    p.add_argument("--confidence", type=probability, default=CONFIDENCE,
                   help=f"level of the intervals (default {CONFIDENCE})")
    p.add_argument("--resamples", type=positive_int, default=COVERAGE_RESAMPLES,
                   help="resamples of each bootstrap interval drawn (default "
                   f"{COVERAGE_RESAMPLES})")
    p.add_argument("--seed", type=nonnegative_int, default=COVERAGE_SEED,
                   help=f"seed of the simulation (default {COVERAGE_SEED})")
    p.add_argument("--out", metavar="MD", help="also write the table here (Markdown)")
    p.add_argument("--csv", metavar="CSV", help="also write every number here")
    p.set_defaults(func=cmd_coverage)


def _add_check(sub) -> None:
    """``raddqn check``: the CI check."""
    p = sub.add_parser("check", help="the CI check: the quick grid's numbers against the "
                       "committed references, exactly on a known machine, else statistically "
                       "(exit 1 on drift)",
                       description="Compare the seed means of the summary's numbers per case x "
                       "variant (raddqn.study.check.METRICS) with the references. Exact mode, where "
                       "the runs' machine fingerprint has an exact reference: every number equal "
                       "to the last bit. Statistical mode elsewhere: with --episodes and "
                       "--paired, the paired test decides (each run against the reference "
                       "machine's run of the same seed, episode by episode: epsilon equal, the "
                       "loss within its limit while the moves agree, few runs leaving the "
                       "reference's moves early; raddqn.study.paired); where the random streams "
                       "differ from the reference's, or without those files, each number within "
                       "z standard errors and the omnibus at most q_max. Prints the mode and, "
                       "per rule or number, reference, now, tolerance (or exact) and pass, and "
                       "how to add this machine's exact reference.")
    p.add_argument("--summary", required=True, metavar="CSV", help="the summary's runs.csv")
    p.add_argument("--reference", metavar="CSV",
                   help="the statistical reference (config/reference/quick.csv)")
    p.add_argument("--exact", metavar="JSON",
                   help="the exact references per machine (config/reference/quick-exact.json)")
    p.add_argument("--mode", choices=("auto", "exact", "statistical"), default="auto",
                   help="auto (default): exact where the runs' machine has an exact reference, "
                   "else statistical; exact or statistical to force one")
    p.add_argument("--write-exact", metavar="JSON",
                   help="add this machine's exact reference from the summary instead of checking")
    p.add_argument("--episodes", metavar="CSV",
                   help="the summary's episodes table (episodes.csv.gz): with --paired, the "
                   "statistical mode pairs each run with the reference's of the same seed")
    p.add_argument("--paired", metavar="JSON",
                   help="the paired test's limits (config/reference/quick-paired.json; the "
                   "reference episodes are the file its episodes_file names beside it)")
    p.add_argument("--out", metavar="FILE", help="also write the table here when all pass")
    p.set_defaults(func=cmd_check)


def _add_check_power(sub) -> None:
    """``raddqn check-power``: the CI check's references and power."""
    p = sub.add_parser("check-power", help="train the quick grid's references and perturbation "
                       "panel, write the check's references and its power table",
                       description="Train (or reuse from --work) the quick grid on the check's "
                       "seeds (this machine's exact reference), on a pool of other seeds (the "
                       "statistical reference, its thresholds and its false-alarm rate, each "
                       "from a disjoint set) and once per perturbation of the panel "
                       "(raddqn.study.power.PANEL: the fidelity table's options flipped, "
                       "hyperparameter slips), and the null runs of the paired test (the "
                       "reference step, which changes the rounding only, on 30 seeds); write "
                       "quick-exact.json, quick.csv, quick-episodes.csv.gz, quick-paired.json, "
                       "power.csv and power.md into --out-dir. About 75 min on 2 cores (a few "
                       "minutes once cached).")
    p.add_argument("--work", default="results/check-power", metavar="DIR",
                   help="where the grids are trained and cached (a rerun reuses them)")
    p.add_argument("--out-dir", default="config/reference", metavar="DIR")
    p.add_argument("--pool", type=positive_int, default=60,
                   help="seeds of the unperturbed pool (reference 2/5, thresholds and false "
                   "alarms 3/10 each; default 60)")
    p.add_argument("--grid", default="config/quick.yaml", metavar="YAML",
                   help="the quick grid's definition")
    p.set_defaults(func=cmd_check_power)


def _add_figure(sub) -> None:
    """``raddqn figure``: one paper figure."""
    p = sub.add_parser("figure", help="draw one paper figure from the workflow's outputs")
    p.add_argument("name", help="figure name, e.g. fig3_two_sources (see raddqn.study.figures)")
    p.add_argument("--results", default="results",
                   help="the workflow's output root, or the published bundle paper_figures/data")
    p.add_argument("--out", required=True, metavar="PNG")
    p.add_argument("--data", metavar="CSV",
                   help="also write the figure's source data here: every plotted value, one "
                   "tidy table (.csv, or .csv.gz; see raddqn.study.figure_data)")
    _window_flag(p)
    p.add_argument("--variant", default=FIGURE_VARIANT,
                   help="the variant single-variant figures show: best (each case's best "
                   f"non-DNC variant of Table II) or EXPLORATION-SYNC (default {FIGURE_VARIANT})")
    add_cases_flag(p)
    p.set_defaults(func=cmd_figure)


def _add_bundle(sub) -> None:
    """``raddqn bundle``: the published bundle."""
    p = sub.add_parser("bundle", help="copy a trained study's results into the published "
                       "bundle (paper_figures/data) with a manifest, or verify one",
                       description="Copy what the figures, Table II, the paper comparison and "
                       "the report read (ground truths, per-run and per-episode summaries, visit "
                       "counts) from a results tree into DIR, with manifest.json (sha256 of "
                       "every file, provenance) and README.md. The published profile "
                       "(snakemake --profile profiles/published) then redraws everything from "
                       "DIR without training. Every run must be complete.")
    p.add_argument("--results", default="results", help="the workflow's output root")
    p.add_argument("--out", metavar="DIR", help="the bundle to write (replaced as a whole)")
    p.add_argument("--case", nargs="+", metavar="CASE",
                   help="the cases to bundle (default: every case summarized under --results)")
    p.add_argument("--commit", help="the commit that trained the runs (default: this checkout's)")
    p.add_argument("--machine", help="the machine that trained them (default: this one's CPU)")
    p.add_argument("--wall-time", type=float, metavar="SECONDS",
                   help="the training's wall-clock time, for the provenance")
    p.add_argument("--command", help="the command that trained them, for the provenance")
    p.add_argument("--verify", metavar="DIR",
                   help="check DIR's files against its manifest instead (exit 2 naming the first "
                   "that differs)")
    p.set_defaults(func=cmd_bundle)


def _add_fidelity(sub) -> None:
    """``raddqn fidelity``: the fidelity table."""
    p = sub.add_parser("fidelity", help="the fidelity table (paper, release, ours, option) as "
                       "Markdown (docs/fidelity.md) or CSV (the workflow report)")
    p.add_argument("--table", metavar="CSV", default=None,
                   help=f"the table's data (default {default_fidelity_path()})")
    p.add_argument("--format", choices=("md", "csv"), default="md")
    p.add_argument("--out", metavar="FILE", help="write here (atomically) instead of stdout")
    p.set_defaults(func=cmd_fidelity)


def _add_progress(sub) -> None:
    """``raddqn progress``: a training study's progress."""
    p = sub.add_parser("progress", help="where a training study stands: runs complete, "
                       "running (episodes reached at the last checkpoint), errors")
    p.add_argument("--runs", default="results/runs", metavar="DIR",
                   help="the run directories' root (default results/runs)")
    p.set_defaults(func=cmd_progress)


def _add_regreedy(sub) -> None:
    """``raddqn regreedy``: greedy paths rewritten."""
    p = sub.add_parser("regreedy", help="rewrite finished runs' greedy.json from their saved "
                       "network (model.pt), with the current greedy-walk rule")
    p.add_argument("run_dir", nargs="+", metavar="RUN_DIR")
    p.add_argument("--quiet", action="store_true", help="only the closing line")
    p.set_defaults(func=cmd_regreedy)


def _add_paper_check(sub) -> None:
    """``raddqn paper-check``: our Table II against the paper's."""
    p = sub.add_parser("paper-check", help="our Table II against the paper's, cell by cell")
    p.add_argument("--table", required=True, metavar="CSV", help="our table2.csv")
    p.add_argument("--paper", default=str(data_file("paper", "table2.csv")), metavar="CSV",
                   help="the paper's Table II (default: the shipped config/paper/table2.csv)")
    p.add_argument("--tolerance", type=float, default=PAPER_TOLERANCE,
                   help=f"|ours - paper| allowed per cell (default {PAPER_TOLERANCE})")
    p.add_argument("--strict", action="store_true", help="exit 1 when a cell differs")
    p.set_defaults(func=cmd_paper_check)
