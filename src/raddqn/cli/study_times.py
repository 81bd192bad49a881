"""``raddqn study-times``: how a study's wall time split over its jobs
(:mod:`raddqn.study.job_times`, from the workflow's benchmark files; pandas, no torch)."""

from __future__ import annotations

from ..study.job_times import TOLERANCE, JobTimesError, job_times, no_idle_core, split
from .common import UsageError

__all__ = ["cmd_study_times"]


def cmd_study_times(args) -> int:
    try:
        t = job_times(args.benchmarks)
    except JobTimesError as e:
        raise UsageError(f"--benchmarks {e}") from None
    s = split(t, args.cores)
    print(f"{'stage':<14}{'jobs':>6}{'seconds':>11}{'longest s':>11}")
    for stage, g in t.groupby("stage", sort=False):
        print(f"{stage or '.':<14}{len(g):>6}{g['seconds'].sum():>11.0f}"
              f"{g['seconds'].max():>11.0f}")
    print(f"{s['jobs']} jobs: {s['sum_s']:.0f} s of jobs' own wall time, over {args.cores} "
          f"cores {s['per_core_s']:.0f} s ({s['per_core_s'] / 60:.1f} min)")
    print(f"span, the first job's start to the last one's end: {s['span_s']:.0f} s "
          f"({s['span_s'] / 60:.1f} min), {s['ratio']:.3f} x the jobs over the cores; "
          f"{s['unused_core_s']:.0f} core seconds used by no job")
    print(f"longest job: {s['longest'][0]} ({s['longest'][1]:.0f} s); the last job ran "
          f"{s['alone_s']:.0f} s after every other had ended")
    if args.wall is not None:
        print(f"the whole workflow (--wall): {args.wall:.0f} s, {args.wall / s['per_core_s']:.3f}"
              f" x the jobs over the cores")
    print(f"\"the span within {TOLERANCE:.0%} of the jobs' sum over the cores\": "
          f"{no_idle_core(s)}")
    return 0
