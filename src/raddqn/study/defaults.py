"""The study's design, one home for each of its numbers: which cases it trains, how it
summarises them and how it judges them. The package's commands take these as their defaults,
and the Snakemake workflow fills in every key of ``config/config.yaml`` that the file leaves
out from :func:`workflow_defaults` (``config/README.md`` lists every key).

The hyperparameters (Table I, the episode count among them) and the release's seeds live in
:mod:`raddqn.agent.hyper`.
"""

from __future__ import annotations

from ..agent.hyper import EXPLORATIONS, RELEASE_SEEDS, SYNCS, Hyper
from ..agent.run_files import CHECKPOINT_EVERY

__all__ = ["PAPER_CASES", "TABLE2_CASES", "WINDOW", "DNC_LAST_EPISODES", "DNC_MIN_WIN_RATE",
           "BOOTSTRAP_RESAMPLES", "CONFIDENCE", "BOOTSTRAP_SEED", "PAPER_TOLERANCE",
           "FIGURE_VARIANT", "CHECKPOINT_EVERY", "EARLY_FRACTION", "NEAR", "workflow_defaults"]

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
BOOTSTRAP_RESAMPLES = 10000  #: percentile-bootstrap resamples of a Table II cell's seed mean
CONFIDENCE = 0.95  #: level of every confidence interval
BOOTSTRAP_SEED = 0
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
        "bootstrap": {"resamples": BOOTSTRAP_RESAMPLES, "confidence": CONFIDENCE,
                      "seed": BOOTSTRAP_SEED},
        "paper_tolerance": PAPER_TOLERANCE,
        "figure_variant": FIGURE_VARIANT,
    }
