"""The ``raddqn`` argument parser: every command's flags and help, and :data:`COMMANDS`, the
module and function that implement each command.

This module imports only what the flags need (their types, choices and defaults, from light
modules of the package: no torch, pandas, scipy, networkx or matplotlib), so that
``raddqn --help``, every command's ``--help`` and a bad flag answer at once;
:func:`raddqn.cli.main.main` imports a command's implementation only when that command runs.
"""

from __future__ import annotations

import argparse

from .. import __version__
from ..agent.hyper import CHECKPOINT_EVERY, EXPLORATIONS, RELEASE_SEEDS, SYNCS, VARIANTS, Hyper
from ..data import data_file
from ..study.defaults import (
    BENCH_SIZE_EPISODES,
    BENCH_SIZE_FAMILIES,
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
    SCALING_LIMIT_S,
    SCALING_SIZES,
    STABILITY_LEVEL,
    STABILITY_RESAMPLES,
    STABILITY_SEED,
    TABLE2_CASES,
    WINDOW,
)
from ..study.fidelity import default_fidelity_path
from ..world.budgets import BATCH_NODE_BUDGET, DEFAULT_NODE_BUDGET, DEFAULT_TIME_BUDGET
from ..world.families import default_families_path, default_manifest_path
from .common import (
    Parser,
    add_budget_flags,
    add_cases_flag,
    add_floor_flag,
    add_reward_flags,
    add_step_flag,
    nonnegative_int,
    positive_int,
    probability,
    seed,
)

__all__ = ["COMMANDS", "DESCRIPTION", "build_parser"]

DESCRIPTION = "``raddqn``: the command line of the RadDQN replication suite."

#: what implements each command: its path (``"cases"``, ``"floors list"``, the leaf parser's
#: ``command_path``) -> ``"MODULE:FUNCTION"``, MODULE a module of :mod:`raddqn.cli`.
#: :func:`raddqn.cli.main.main` imports MODULE when the command runs and calls FUNCTION with
#: the parsed arguments: the package's one import by name (``tests/test_imports.py`` holds
#: these modules to the layers like any other import), so that a command loads what it uses
#: and no other command's libraries.
COMMANDS = {
    "cases": "cases:cmd_cases",
    "show": "cases:cmd_show",
    "ground-truth": "ground_truth:cmd_ground_truth",
    "plan": "plan:cmd_plan",
    "train": "train:cmd_train",
    "train-batch": "train:cmd_train_batch",
    "replay-sync": "train:cmd_replay_sync",
    "summarize": "runs:cmd_summarize",
    "concat": "study:cmd_concat",
    "table2": "study:cmd_table2",
    "compare": "study:cmd_compare",
    "coverage": "study:cmd_coverage",
    "check": "check:cmd_check",
    "check-power": "check:cmd_check_power",
    "figure": "study:cmd_figure",
    "bundle": "study:cmd_bundle",
    "fidelity": "fidelity:cmd_fidelity",
    "progress": "runs:cmd_progress",
    "study-times": "study_times:cmd_study_times",
    "regreedy": "runs:cmd_regreedy",
    "paper-check": "study:cmd_paper_check",
    "bench": "speed:main",
    "floors list": "floors:cmd_list",
    "floors generate": "floors:cmd_generate",
    "floors show": "floor_show:cmd_show",
    "floors split": "floors:cmd_split",
    "floors manifest": "floors:cmd_manifest",
    "floors solve": "floor_truths:cmd_solve",
    "floors ground-truths": "floor_truths:cmd_ground_truths",
    "scaling measure": "scaling:cmd_measure",
    "scaling figure": "scaling:cmd_figure",
    "leaderboard references": "leaderboard:cmd_references",
    "leaderboard run": "leaderboard:cmd_run",
    "leaderboard report": "leaderboard:cmd_report",
    "leaderboard agents": "leaderboard:cmd_agents",
    "leaderboard bundle": "leaderboard:cmd_bundle",
}


# the floor and training commands ---------------------------------------------------------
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
    top = Parser(prog="raddqn", description=DESCRIPTION,
                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("--version", action="version", version=f"raddqn {__version__}")
    sub = top.add_subparsers(dest="command", required=True, parser_class=Parser)

    p = sub.add_parser("cases", help="list the case ids of the catalogue, one a line")
    add_cases_flag(p)
    p.set_defaults(command_path="cases")

    p = sub.add_parser("show", help="print a case's map and exposure field")
    p.add_argument("case", nargs="?", default=None)
    add_floor_flag(p)
    add_cases_flag(p)
    p.set_defaults(command_path="show")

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
    p.set_defaults(command_path="ground-truth")

    p = sub.add_parser(
        "plan", help="the least-dose route across a floor in real units (uSv, s, m)",
        description="Plan a walk across a floor in real units (docs/planner.md): the "
        "least-dose route, the fastest route and the trade-off between them, with the dose "
        "H*(10) in uSv, the time in s, the length in m and the peak dose rate on the route; "
        "prints a table (or --json) and draws a map (PNG).")
    p.add_argument("floor", nargs="?", default=None, metavar="FLOOR.yaml",
                   help="a floor in real units (docs/planner.md#the-floor-file), or a plan "
                   "YAML naming a ROS map_server map")
    p.add_argument("--case", default=None,
                   help="instead of FLOOR.yaml: a catalogue case in the paper's units "
                   "(exposure as eq. 2, one time unit a move), its Dijkstra path as "
                   "`raddqn ground-truth` finds it")
    add_cases_flag(p)
    p.add_argument("--max-time", type=float, default=None, metavar="S",
                   help="also the least-dose route of the trade-off within S seconds (moves "
                   "with --case), with a lower bound on any route's dose within it")
    p.add_argument("--policy", default=None, metavar="RUN_DIR",
                   help="a trained run (`raddqn train --out RUN_DIR`) on this floor: its "
                   "greedy path (greedy.json) with its dose, beside the planner's routes")
    p.add_argument("--map", default=None, metavar="PNG",
                   help="where to draw the map (default NAME-map.png in the current "
                   "directory, NAME the floor file's name or the case's id)")
    p.add_argument("--no-map", action="store_true", help="draw no map")
    p.add_argument("--json", action="store_true",
                   help="print JSON (routes.min_dose, routes.fastest, front, ...) instead of "
                   "the table")
    p.set_defaults(command_path="plan")

    p = sub.add_parser("train", help="train one run into --out DIR")
    p.add_argument("--case", default=None,
                   help="a catalogue case (or give --floor FILE, or --family NAME)")
    add_floor_flag(p)
    p.add_argument("--family", default=None, metavar="NAME",
                   help="a floor family of config/floors.yaml: a new floor of --split each "
                   "episode (needs --set observation=planes; docs/trainer.md)")
    p.add_argument("--split", choices=("train", "test"), default=None,
                   help="the family's split (default train)")
    p.add_argument("--exploration", choices=EXPLORATIONS, required=True)
    p.add_argument("--sync", choices=SYNCS, required=True)
    p.add_argument("--seed", type=seed, required=True, help="0 <= seed < 2**64")
    p.add_argument("--out", required=True, metavar="DIR", help="the run's directory")
    _train_flags(p)
    p.set_defaults(command_path="train")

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
    p.set_defaults(command_path="train-batch")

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
    p.set_defaults(command_path="replay-sync", episodes=None)

    add_study_commands(sub)
    add_bench_command(sub)
    add_floors_command(sub)
    add_scaling_command(sub)
    add_leaderboard_command(sub)
    return top


# the study --------------------------------------------------------------------------------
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
    _add_study_times(sub)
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
    p.set_defaults(command_path="summarize")


def _add_concat(sub) -> None:
    """``raddqn concat``: concatenated tables."""
    p = sub.add_parser("concat", help="concatenate CSV tables (plain or .gz)")
    p.add_argument("--out", required=True)
    p.add_argument("inputs", nargs="+")
    p.set_defaults(command_path="concat")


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
    p.set_defaults(command_path="table2")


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
    p.set_defaults(command_path="compare")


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
    p.set_defaults(command_path="coverage")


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
    p.set_defaults(command_path="check")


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
    p.set_defaults(command_path="check-power")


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
    p.set_defaults(command_path="figure")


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
    p.set_defaults(command_path="bundle")


def _add_fidelity(sub) -> None:
    """``raddqn fidelity``: the fidelity table."""
    p = sub.add_parser("fidelity", help="the fidelity table (paper, release, ours, option) as "
                       "Markdown (docs/fidelity.md) or CSV (the workflow report)")
    p.add_argument("--table", metavar="CSV", default=None,
                   help=f"the table's data (default {default_fidelity_path()})")
    p.add_argument("--format", choices=("md", "csv"), default="md")
    p.add_argument("--out", metavar="FILE", help="write here (atomically) instead of stdout")
    p.set_defaults(command_path="fidelity")


def _add_progress(sub) -> None:
    """``raddqn progress``: a training study's progress."""
    p = sub.add_parser("progress", help="where a training study stands: runs complete, "
                       "running (episodes reached at the last checkpoint), errors")
    p.add_argument("--runs", default="results/runs", metavar="DIR",
                   help="the run directories' root (default results/runs)")
    p.set_defaults(command_path="progress")


def _add_study_times(sub) -> None:
    """``raddqn study-times``: how a study's wall time split over its jobs."""
    p = sub.add_parser(
        "study-times", help="how a study's wall time split over its jobs (the workflow's "
        "benchmark files): each stage, the jobs' sum against the span, idle core time",
        description="Read the Snakemake benchmark file every job of the workflow writes "
        "(ROOT/benchmarks/STAGE/JOB.tsv) and print each stage's jobs and seconds, the jobs' "
        "own times summed and divided by the cores, the span from the first job's start to "
        "the last one's end (a file's modification time is its job's end) and the core time "
        "no job used, with the verdict of the rule: the span within 10 %% of the jobs' sum "
        "over the cores (raddqn.study.job_times; docs/workflow.md#the-job-layout).")
    p.add_argument("--benchmarks", default="results/benchmarks", metavar="DIR",
                   help="the benchmark files' root (default results/benchmarks)")
    p.add_argument("--cores", type=positive_int, default=2,
                   help="the cores the workflow ran on (snakemake --cores; default 2)")
    p.add_argument("--wall", type=float, default=None, metavar="S",
                   help="the whole workflow's wall seconds, measured outside (e.g. by time), "
                   "to set beside the span")
    p.set_defaults(command_path="study-times")


def _add_regreedy(sub) -> None:
    """``raddqn regreedy``: greedy paths rewritten."""
    p = sub.add_parser("regreedy", help="rewrite finished runs' greedy.json from their saved "
                       "network (model.pt), with the current greedy-walk rule")
    p.add_argument("run_dir", nargs="+", metavar="RUN_DIR")
    p.add_argument("--quiet", action="store_true", help="only the closing line")
    p.set_defaults(command_path="regreedy")


def _add_paper_check(sub) -> None:
    """``raddqn paper-check``: our Table II against the paper's."""
    p = sub.add_parser("paper-check", help="our Table II against the paper's, cell by cell")
    p.add_argument("--table", required=True, metavar="CSV", help="our table2.csv")
    p.add_argument("--paper", default=str(data_file("paper", "table2.csv")), metavar="CSV",
                   help="the paper's Table II (default: the shipped config/paper/table2.csv)")
    p.add_argument("--tolerance", type=float, default=PAPER_TOLERANCE,
                   help=f"|ours - paper| allowed per cell (default {PAPER_TOLERANCE})")
    p.add_argument("--strict", action="store_true", help="exit 1 when a cell differs")
    p.set_defaults(command_path="paper-check")


# bench ------------------------------------------------------------------------------------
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
                   help="print where the time of each step goes (a and b only; with --sizes, "
                   "the fused step's on each size's 30 runs)")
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
    z = p.add_argument_group(
        "floor sizes (--sizes)",
        "instead of (a)-(c): a lone run (1 thread) and 30 runs (every thread) on one floor of "
        "each side N, the reference and the fused step alternately, with the share of the "
        "fp32 GEMM peak and the targets judged (raddqn.cli.trainer_sizes)")
    z.add_argument("--sizes", type=positive_int, nargs="+", default=None, metavar="N",
                   help="floor sides, each the first test floor of a family ("
                   + ", ".join(f"{n}: {f}" for n, f in BENCH_SIZE_FAMILIES.items()) + ")")
    z.add_argument("--size-episodes", type=positive_int, nargs="+", default=None, metavar="E",
                   help="episodes per run at each of --sizes (default "
                   + ", ".join(f"{n}: {e}" for n, e in BENCH_SIZE_EPISODES.items()) + ")")
    z.add_argument("--csv", default=None, metavar="CSV", help="write the table here")
    z.add_argument("--figure", default=None, metavar="PNG",
                   help="draw the table (run-moves/s and the share of the peak against N)")
    z.add_argument("--from", dest="from_csv", default=None, metavar="CSV",
                   help="with --figure: redraw a table written by --csv, measuring nothing")
    p.set_defaults(command_path="bench")


# floors -----------------------------------------------------------------------------------
def _manifest_flag(p) -> None:
    p.add_argument("--manifest", metavar="JSON", default=None,
                   help=f"the test floors' manifest (default the shipped "
                   f"{default_manifest_path().name})")


def _families_flag(p) -> None:
    p.add_argument("--families", metavar="YAML", default=None,
                   help=f"the family table (default the shipped {default_families_path().name}"
                   ", config/floors.yaml)")


def add_floors_command(sub) -> None:
    """``raddqn floors {list, generate, show, split, manifest, solve, ground-truths}``."""
    top = sub.add_parser("floors", help="generated floor families: list, generate, show, "
                         "split, manifest, solve, ground-truths (docs/floors.md)",
                         description="Floors drawn from a family and a seed alone "
                         "(config/floors.yaml, docs/floors.md#generated-floor-families).")
    fsub = top.add_subparsers(dest="floors_command", metavar="COMMAND", required=True,
                              parser_class=type(top))

    p = fsub.add_parser("list", help="the family names, one a line")
    _families_flag(p)
    p.set_defaults(command_path="floors list")

    p = fsub.add_parser("generate", help="write floor SEED of a family as a floor file")
    p.add_argument("--family", required=True, metavar="NAME")
    p.add_argument("--seed", type=seed, required=True, help="0 <= seed < 2**64")
    p.add_argument("--out", metavar="FILE", default=None, help="the floor file (default: "
                   "print it)")
    _families_flag(p)
    p.set_defaults(command_path="floors generate")

    p = fsub.add_parser("show", help="print a generated floor as text; --png draws it")
    p.add_argument("family", metavar="FAMILY")
    p.add_argument("seed", metavar="SEED", type=seed)
    p.add_argument("--png", metavar="FILE", default=None,
                   help="draw it like Fig. 3a: exposure, walls, sources, Dijkstra path")
    _families_flag(p)
    p.set_defaults(command_path="floors show")

    p = fsub.add_parser("split", help="the seeds of a split (test: with their floors' "
                        "hashes); paper: the eight cases",
                        description="raddqn floors split paper | FAMILY train | FAMILY test")
    p.add_argument("name", metavar="paper|FAMILY")
    p.add_argument("split", nargs="?", choices=("train", "test"), default=None)
    _manifest_flag(p)
    _families_flag(p)
    add_cases_flag(p)
    p.set_defaults(command_path="floors split")

    p = fsub.add_parser("solve", help="the ground truth of every floor of a split, one JSON "
                        "each (the workflow's family_ground_truths)",
                        description="Write DIR/FAMILY/ground_truth/SEED.json for each floor of "
                        "the split: what raddqn ground-truth --floor FILE --json prints for "
                        "the floor file of that seed, in one process (no start-up per floor).")
    p.add_argument("--family", required=True, metavar="NAME")
    p.add_argument("--split", choices=("test",), default="test")
    p.add_argument("--dir", required=True, metavar="DIR")
    add_budget_flags(p, BATCH_NODE_BUDGET)  # an eighth of raddqn ground-truth's
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _manifest_flag(p)
    _families_flag(p)
    p.set_defaults(command_path="floors solve")

    p = fsub.add_parser("ground-truths", help="one table of the ground truths of a split's "
                        "floors (the workflow's floors_ground_truth)",
                        description="Read DIR/FAMILY/ground_truth/SEED.json (raddqn "
                        "ground-truth --floor FILE --json of each floor of the split), check "
                        "each floor's hash against the manifest, write one row per floor to "
                        "--out and print per family how many the optimum certified.")
    p.add_argument("--dir", required=True, metavar="DIR")
    p.add_argument("--split", choices=("test",), default="test")
    p.add_argument("--family", nargs="+", metavar="NAME", default=None,
                   help="these families only (default: every family of the table)")
    p.add_argument("--out", required=True, metavar="CSV")
    _manifest_flag(p)
    _families_flag(p)
    p.set_defaults(command_path="floors ground-truths")

    p = fsub.add_parser("manifest", help="the test floors' manifest, computed again (about a "
                        "minute)")
    p.add_argument("--out", metavar="FILE", default=None, help="write it here (default: "
                   "print it); the committed one is config/floors-test-manifest.json")
    _families_flag(p)
    p.set_defaults(command_path="floors manifest")


# scaling ----------------------------------------------------------------------------------
def add_scaling_command(sub) -> None:
    """``raddqn scaling {measure, figure}``."""
    top = sub.add_parser("scaling", help="the ground truth's cost against the floor's size: "
                         "measure, figure",
                         description="Time Dijkstra, the tied paths and the certified optimum "
                         "on open N x N floors (raddqn.study.scaling) and draw the log-log "
                         "figure with fitted exponents; the paper's claim of exponential cost "
                         "is judged from it (docs/floors.md#ground-truth-at-any-size).")
    ssub = top.add_subparsers(dest="scaling_command", metavar="COMMAND", required=True,
                              parser_class=type(top))
    p = ssub.add_parser("measure", help="time the parts on open floors and write the timings")
    p.add_argument("--sizes", type=int, nargs="+", default=list(SCALING_SIZES), metavar="N",
                   help=f"the floors' sides (default {' '.join(map(str, SCALING_SIZES))})")
    p.add_argument("--limit", type=float, default=SCALING_LIMIT_S, metavar="S",
                   help="stop timing a part after a size that took longer (default %(default)s)")
    p.add_argument("--time-budget", type=float, default=DEFAULT_TIME_BUDGET, metavar="S",
                   help="the optimum's time budget per floor (default %(default)s; 0: none)")
    p.add_argument("--out", required=True, metavar="CSV")
    p.set_defaults(command_path="scaling measure")
    p = ssub.add_parser("figure", help="draw fig_scaling_ground_truth from timings")
    p.add_argument("--timings", required=True, metavar="CSV")
    p.add_argument("--out", required=True, metavar="PNG")
    p.add_argument("--data", metavar="CSV.GZ", default=None, help="its source data")
    p.set_defaults(command_path="scaling figure")


# leaderboard ------------------------------------------------------------------------------
def add_leaderboard_command(sub) -> None:
    """``raddqn leaderboard {agents, references, run, report, bundle}``."""
    top = sub.add_parser(
        "leaderboard", help="RadDQN's variants, maintained baselines and oracles on the same "
        "floors: agents, references, run, report, bundle",
        description="The leaderboard (docs/leaderboard.md): every agent of a configuration "
        "(config/leaderboard/leaderboard.yaml) trained with the same budget of environment "
        "steps and scored against the certified optimum of each floor. The workflow runs "
        "these commands: `snakemake --cores 2 leaderboard`.")
    lsub = top.add_subparsers(dest="leaderboard_command", metavar="COMMAND", required=True,
                              parser_class=type(top))

    def config_flag(p):
        p.add_argument("--config", default="config/leaderboard/leaderboard.yaml",
                       metavar="YAML", help="the leaderboard's configuration (default "
                       "%(default)s)")

    p = lsub.add_parser("agents", help="list the agents that can be named (built in and "
                        "installed entry points)")
    p.set_defaults(command_path="leaderboard agents")
    p = lsub.add_parser("references", help="a split's floors' references: the optimum, the "
                        "Dijkstra path, the random policy's expected return")
    config_flag(p)
    p.add_argument("--protocol", required=True, help="single-floor or generalise")
    p.add_argument("--split", required=True, help="a split of that protocol")
    p.add_argument("--out", required=True, metavar="JSON")
    p.set_defaults(command_path="leaderboard references")
    p = lsub.add_parser("run", help="train and score one agent on one split, every seed")
    config_flag(p)
    p.add_argument("--agent", required=True, help="an agent of the configuration")
    p.add_argument("--protocol", required=True, help="single-floor or generalise")
    p.add_argument("--split", required=True, help="a split of that protocol")
    p.add_argument("--references", required=True, metavar="JSON",
                   help="the split's references (raddqn leaderboard references)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the runs' directories and scores.csv (a run already there is kept)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(command_path="leaderboard run")
    p = lsub.add_parser("report", help="the leaderboard from the runs' scores: scores.csv, "
                        "aggregates.csv, the verdicts, the figures and leaderboard.md")
    config_flag(p)
    p.add_argument("--scores", nargs="+", required=True, metavar="CSV",
                   help="the runs' scores.csv files")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the tables (scores, aggregates, profiles, improvement, verdicts); also "
                   "leaderboard.md and figures/ unless given below")
    p.add_argument("--md", default=None, metavar="FILE", help="leaderboard.md here instead")
    p.add_argument("--figures", default=None, metavar="DIR",
                   help="the figures' PNGs here instead of DIR/figures")
    p.add_argument("--data", default=None, metavar="DIR",
                   help="the figures' source data (CSV) here instead of beside the PNGs")
    p.add_argument("--no-scores", action="store_true",
                   help="do not write the gathered scores.csv (the published bundle holds it)")
    p.set_defaults(command_path="leaderboard report")
    p = lsub.add_parser("bundle", help="put a full leaderboard run into the published bundle "
                        "(paper_figures/data/leaderboard/, in its manifest)")
    config_flag(p)
    p.add_argument("--results", default="results/leaderboard", metavar="DIR",
                   help="the leaderboard's results (default %(default)s)")
    p.add_argument("--out", default="paper_figures/data", metavar="DIR",
                   help="the bundle (default %(default)s)")
    p.add_argument("--commit", default=None, help="the commit that ran it (default: HEAD's)")
    p.add_argument("--machine", default=None, help="the machine, in words (default: the CPU "
                   "model and its cores)")
    p.add_argument("--wall-time", type=float, default=None, metavar="S",
                   help="the run's wall time in seconds")
    p.add_argument("--command", default=None, help="the command that ran it")
    p.set_defaults(command_path="leaderboard bundle")
