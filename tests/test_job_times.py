"""How the study's wall time splits over its jobs (raddqn.study.job_times): benchmark files
written as Snakemake writes them, their end times set, the split and its verdict."""

from __future__ import annotations

import os

import pytest

from raddqn.study.job_times import TOLERANCE, JobTimesError, job_times, no_idle_core, split

HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
T0 = 1_800_000_000.0


def _job(folder, name, start, seconds, cpu=None):
    path = folder / f"{name}.tsv"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + f"{seconds:.2f}\t0:00:00\t100\t200\t90\t95\t0\t0\t99.0\t"
                    f"{seconds if cpu is None else cpu:.2f}\n")
    os.utime(path, (T0 + start + seconds, T0 + start + seconds))


def _two_cores(folder, tail):
    """Two cores busy for 100 s each, then one job alone for ``tail`` seconds."""
    _job(folder, "ground_truth/case1", 0, 2)
    _job(folder, "train/case1/vanilla-vanilla", 2, 98)
    _job(folder, "train/case1/partial-vanilla", 0, 100)
    _job(folder, "train/case2/vanilla-vanilla", 100, tail)


def test_the_split_sums_the_jobs_and_measures_the_span(tmp_path):
    _two_cores(tmp_path, 30)
    t = job_times(tmp_path)
    assert list(t["job"])[0] in ("train/case1/partial-vanilla", "ground_truth/case1")
    assert set(t["stage"]) == {"ground_truth", "train"}
    s = split(t, cores=2)
    assert s["jobs"] == 4 and s["sum_s"] == pytest.approx(230)
    assert s["span_s"] == pytest.approx(130) and s["per_core_s"] == pytest.approx(115)
    assert s["unused_core_s"] == pytest.approx(30)  # the tail ran alone on one of two cores
    assert s["alone_s"] == pytest.approx(30)
    assert s["longest"] == ("train/case1/partial-vanilla", pytest.approx(100))


def test_the_verdict_flips_at_the_tolerance(tmp_path):
    # span 100 + tail against (200 + tail) / 2: within 10 % while tail <= 2 * 0.1 / 0.9 * 100
    limit = 200 * TOLERANCE / (1 - TOLERANCE)
    for tail, verdict in ((limit - 1, "holds"), (limit + 1, "does not hold")):
        folder = tmp_path / f"t{tail:.0f}"
        _two_cores(folder, tail)
        assert no_idle_core(split(job_times(folder), cores=2)) == verdict, tail
    # the same jobs one after another on one core leave nothing idle
    assert no_idle_core(split(job_times(folder), cores=1)) == "holds"


def test_unreadable_folders_and_files_are_one_line(tmp_path):
    with pytest.raises(JobTimesError, match="no such folder"):
        job_times(tmp_path / "missing")
    with pytest.raises(JobTimesError, match="no benchmark files"):
        job_times(tmp_path)
    (tmp_path / "x.tsv").write_text("not\ta benchmark\n")
    with pytest.raises(JobTimesError, match=r"x.tsv: not a Snakemake benchmark file"):
        job_times(tmp_path)


def test_the_command_prints_the_split_and_the_verdict(tmp_path, capsys):
    from raddqn.cli import main

    _two_cores(tmp_path, 30)
    assert main(["study-times", "--benchmarks", str(tmp_path), "--cores", "2",
                 "--wall", "140"]) == 0
    out = capsys.readouterr().out
    assert "4 jobs: 230 s of jobs' own wall time, over 2 cores 115 s" in out
    assert "span, the first job's start to the last one's end: 130 s" in out
    assert "the whole workflow (--wall): 140 s, 1.217 x" in out
    assert out.rstrip().endswith("does not hold")  # 130 / 115 = 1.13
    assert main(["study-times", "--benchmarks", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip()
    assert "no such folder" in err and len(err.splitlines()) == 1
