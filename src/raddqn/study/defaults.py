"""The study's design, one home for each of its numbers: which cases it trains, how it
summarises them and how it judges them. The package's commands take these as their defaults,
and the Snakemake workflow fills in every key of ``config/config.yaml`` that the file leaves
out from :func:`workflow_defaults` (``config/README.md`` lists every key).

The hyperparameters (Table I, the episode count among them) and the release's seeds live in
:mod:`raddqn.agent.hyper`.
"""

from __future__ import annotations

from ..agent.hyper import CHECKPOINT_EVERY, EXPLORATIONS, RELEASE_SEEDS, SYNCS, Hyper

__all__ = ["PAPER_CASES", "TABLE2_CASES", "WINDOW", "DNC_LAST_EPISODES", "DNC_MIN_WIN_RATE",
           "BOOTSTRAP_RESAMPLES", "CONFIDENCE", "BOOTSTRAP_SEED", "INTERVAL_METHOD", "GREEDY_METHOD", "EFFECT_METHOD",
           "STABILITY_LEVEL",
           "STABILITY_RESAMPLES", "STABILITY_SEED", "COVERAGE_DRAWS", "COVERAGE_RESAMPLES",
           "COVERAGE_SEED", "COVERAGE_MAX_INFINITE", "DECIDE_SEEDS", "DECIDE_RESAMPLES", "RUN_CORE_SECONDS",
           "EXTRA_RUNS_BUDGET", "PAPER_TOLERANCE",
           "FIGURE_VARIANT", "CHECKPOINT_EVERY", "EXTRA_SEED_START", "EXTRA_SEEDS", "extra_seeds",
           "EARLY_FRACTION", "NEAR", "INTERVAL_METHODS", "COVERAGE_POPULATION", "SCALING_SIZES",
           "SCALING_LIMIT_S", "BENCH_SIZE_FAMILIES", "BENCH_SIZE_EPISODES",
           "workflow_defaults"]

#: the paper's eight scenarios: Cases I-V (Table II's rows) and the strength variations V1-V3
PAPER_CASES = ("case1", "case2", "case3", "case4", "case5", "v1", "v2", "v3")
TABLE2_CASES = PAPER_CASES[:5]  #: the rows of the paper's Table II
#: moving-average window (episodes) of every curve and convergence statistic
WINDOW = 100
#: a run did not converge (DNC) when its win rate over its last DNC_LAST_EPISODES episodes is
#: below DNC_MIN_WIN_RATE or its final greedy path misses the exit; a Table II cell is DNC when
#: more than half of its seeds did not converge
DNC_LAST_EPISODES = 500
DNC_MIN_WIN_RATE = 0.5
CONFIDENCE = 0.95  #: level of every confidence interval
#: the methods of the confidence intervals over seeds (of INTERVAL_METHODS, below), each
#: chosen for its statistic by the coverage measured with ``raddqn coverage``
#: (raddqn.study.coverage.choose; the numbers: docs/results.md#how-sure-the-intervals-are):
#: INTERVAL_METHOD for a mean over seeds of the mean reward per step (Table II, the V1-V3
#: table, and the figures' bands at each episode), Student's t; GREEDY_METHOD for a mean over
#: seeds of the greedy path's discounted return (Table II greedy), Student's t; EFFECT_METHOD
#: for the paper comparison's early-rise effect (a weighted difference of six cells' means),
#: the bootstrap-t
INTERVAL_METHOD = "t"
GREEDY_METHOD = "t"
EFFECT_METHOD = "bootstrap-t"
#: the interval methods raddqn.study.stats.combination_intervals knows
INTERVAL_METHODS = ("t", "percentile", "bca", "bootstrap-t")
BOOTSTRAP_RESAMPLES = 10000  #: resamples of an interval by a bootstrap method (not ``t``)
BOOTSTRAP_SEED = 0  #: the seed of those resamples
#: a verdict of the paper comparison is printed only when at least STABILITY_LEVEL of
#: STABILITY_RESAMPLES resamples of the seeds (each cell's seeds drawn with replacement, seeded
#: by STABILITY_SEED) give the same verdict; else "inconclusive with N seeds"
STABILITY_LEVEL = 0.9
STABILITY_RESAMPLES = 1000
STABILITY_SEED = 0
#: an inconclusive verdict: the seeds per cell tried to decide it (each cell's measured seeds
#: taken as its population; raddqn.study.compare.seeds_to_decide) and the resamples of each try
DECIDE_SEEDS = (10, 15, 20, 30, 40, 60, 80)
DECIDE_RESAMPLES = 400
#: what extra seeds cost: core-seconds of one 5000-episode run (the default study, 240 runs,
#: took 68 min 57 s on 2 cores: 34.5 s a run), and the extra runs counted affordable (as many
#: as the default study trains: at most doubling its time)
RUN_CORE_SECONDS = 35
EXTRA_RUNS_BUDGET = 240
#: raddqn coverage: draws of the study's seed count per statistic and population, bootstrap
#: resamples of each drawn interval (bootstrap methods), and the simulation's seed
COVERAGE_DRAWS = 20000
COVERAGE_RESAMPLES = 2000
COVERAGE_SEED = 29
#: raddqn coverage's population: one cell trained with many seeds (its per-run summary)
COVERAGE_POPULATION = "benchmarks/data/coverage_population.csv"
#: ... and the share of a population's draws in which a method's interval may be infinite for
#: the method to be chosen (raddqn.study.coverage.choose)
COVERAGE_MAX_INFINITE = 0.01
PAPER_TOLERANCE = 0.15  #: paper_check: |ours - paper| allowed per Table II cell
#: the paper's "steeper rise" of improvised sync is judged on the mean reward per step over the
#: first EARLY_FRACTION of a run's episodes (the first 1000 of 5000)
EARLY_FRACTION = 0.2
#: a training episode or greedy path is "near" a path within this Fréchet distance (cells)
NEAR = 1.0
#: the variant that single-variant figures show: "best", each case's best non-DNC variant of
#: Table II (the method at its best, never a variant that did not converge), or one
#: EXPLORATION-SYNC for every case
FIGURE_VARIANT = "best"
#: the workflow option ``extra_seeds`` (not in the default study): the cases whose cells get
#: ``count`` more seeds, the seeds being the first ``count`` integers from EXTRA_SEED_START that
#: are not among the study's ``seeds`` (raddqn.study.defaults.extra_seeds)
EXTRA_SEED_START = 10001
EXTRA_SEEDS = {"cases": [], "count": 0}
#: raddqn scaling measure (raddqn.study.scaling): the floor sides timed (N x N open floors),
#: and the time after which a part is timed on no larger size (seconds)
SCALING_SIZES = (10, 16, 24, 32, 48, 64, 128, 256)
SCALING_LIMIT_S = 60.0
#: ``raddqn bench --sizes`` (raddqn.study.trainer_speed): the floor benched at each side N, the
#: first test floor of this family (config/floors.yaml)
BENCH_SIZE_FAMILIES = {10: "paper-10", 16: "rooms-16", 24: "maze-24", 40: "hall-40"}
#: and the episodes per run at each side: a lone run at least a few hundred moves past the
#: minibatch's warm-up (its first 30 moves do not learn), each row at most about two minutes on
#: a 2-core CPU
BENCH_SIZE_EPISODES = {10: 100, 16: 40, 24: 30, 40: 8}


def extra_seeds(count: int, seeds=RELEASE_SEEDS) -> list[int]:
    """The ``count`` extra seeds of the workflow option ``extra_seeds``: the integers from
    :data:`EXTRA_SEED_START` upwards that are not in ``seeds``."""
    out, s = [], EXTRA_SEED_START
    while len(out) < count:
        if s not in set(seeds):
            out.append(s)
        s += 1
    return out


def workflow_defaults() -> dict:
    """The workflow configuration's study keys with their defaults (plain YAML types)."""
    return {
        "cases": list(PAPER_CASES),
        "explorations": list(EXPLORATIONS),
        "syncs": list(SYNCS),
        "seeds": list(RELEASE_SEEDS),
        "episodes": Hyper.episodes,
        "checkpoint_every": CHECKPOINT_EVERY,
        "window": WINDOW,
        "table2_cases": list(TABLE2_CASES),
        "dnc": {"last_episodes": DNC_LAST_EPISODES, "min_win_rate": DNC_MIN_WIN_RATE},
        "intervals": {"method": INTERVAL_METHOD, "greedy_method": GREEDY_METHOD,
                      "effect_method": EFFECT_METHOD, "confidence": CONFIDENCE,
                      "resamples": BOOTSTRAP_RESAMPLES, "seed": BOOTSTRAP_SEED},
        "stability": {"level": STABILITY_LEVEL, "resamples": STABILITY_RESAMPLES,
                      "seed": STABILITY_SEED},
        "extra_seeds": {"cases": list(EXTRA_SEEDS["cases"]), "count": EXTRA_SEEDS["count"]},
        "paper_tolerance": PAPER_TOLERANCE,
        "figure_variant": FIGURE_VARIANT,
    }
