"""How the study's wall time splits over its jobs (``raddqn study-times``).

Every job of the workflow writes a Snakemake benchmark file beside its log,
``ROOT/benchmarks/STAGE/JOB.tsv`` (``train/case3/restricted-improvised.tsv``,
``summary/case3.tsv``, ...): its wall seconds ``s`` and CPU seconds ``cpu_time``. Snakemake
writes the file as the job ends, so the file's modification time is the job's end and the end
less ``s`` its start (a copied or touched folder loses this). :func:`job_times` reads them;
:func:`split` sums the jobs' own times and sets them against the span from the first job's
start to the last one's end: on ``cores`` cores the span cannot be shorter than the sum divided
by the cores, and what it is longer by is core time that no job used (Snakemake's own work
between jobs, or an idle core).

The rule of issue 25's target (:func:`no_idle_core`): the layout **holds** when the span is
within :data:`TOLERANCE` (10 %) of the jobs' sum divided by the cores, and **does not hold**
otherwise.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

__all__ = ["TOLERANCE", "job_times", "split", "no_idle_core"]

#: how much longer than the jobs' sum over the cores the span may be
TOLERANCE = 0.10


class JobTimesError(ValueError):
    """A benchmark folder or file that cannot be read (one line)."""


def job_times(folder) -> pd.DataFrame:
    """One row per benchmark file under ``folder`` (searched recursively): ``stage`` (the
    first folder below it: ``train``, ``summary``, ...), ``job`` (its path below the folder,
    without ``.tsv``), ``seconds`` (wall), ``cpu_seconds``, ``start`` and ``end`` (seconds
    since the epoch), sorted by start."""
    folder = Path(folder)
    if not folder.is_dir():
        raise JobTimesError(f"{folder}: no such folder (the workflow's jobs write "
                            f"their benchmark files there)")
    rows = []
    for path in sorted(folder.rglob("*.tsv")):
        try:
            t = pd.read_csv(path, sep="\t")
            seconds, cpu = float(t["s"].iloc[-1]), float(t["cpu_time"].iloc[-1])
        except (KeyError, IndexError, ValueError, UnicodeDecodeError, pd.errors.ParserError) as e:
            raise JobTimesError(f"{path}: not a Snakemake benchmark file "
                                f"({type(e).__name__}: {e})") from None
        end = os.stat(path).st_mtime
        rel = path.relative_to(folder)
        rows.append({"stage": rel.parts[0] if len(rel.parts) > 1 else "",
                     "job": str(rel.with_suffix("")), "seconds": seconds,
                     "cpu_seconds": cpu, "start": end - seconds, "end": end})
    if not rows:
        raise JobTimesError(f"{folder}: no benchmark files (*.tsv)")
    return pd.DataFrame(rows).sort_values("start", ignore_index=True)


def split(times: pd.DataFrame, cores: int) -> dict:
    """The split: ``jobs``, ``sum_s`` (the jobs' wall seconds summed), ``per_core_s`` (that
    over ``cores``), ``span_s`` (first start to last end), ``ratio`` (span over per_core),
    ``unused_core_s`` (core seconds in the span no job used), ``longest`` (job, seconds) and
    ``alone_s`` (how long the last job ran after every other had ended)."""
    if cores < 1:
        raise ValueError(f"cores must be at least 1, got {cores}")
    total = float(times["seconds"].sum())
    span = float(times["end"].max() - times["start"].min())
    last = times.loc[times["end"].idxmax()]
    others = times.drop(index=last.name)
    alone = float(last["end"] - max(others["end"].max(), last["start"])) if len(others) else \
        float(last["seconds"])
    longest = times.loc[times["seconds"].idxmax()]
    return {"jobs": len(times), "sum_s": total, "per_core_s": total / cores, "span_s": span,
            "ratio": span / (total / cores) if total > 0 else float("nan"),
            "unused_core_s": max(span * cores - total, 0.0),
            "longest": (str(longest["job"]), float(longest["seconds"])), "alone_s": alone}


def no_idle_core(s: dict) -> str:
    """"holds" when the span is within :data:`TOLERANCE` of the jobs' sum over the cores,
    else "does not hold"."""
    return "holds" if s["ratio"] <= 1 + TOLERANCE else "does not hold"
