"""The speed benchmark and the device check script, run the way a GPU image runs them: in a
fresh interpreter where Gymnasium cannot be imported (the trainer must not need it)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NO_GYM = "import sys; sys.modules['gymnasium'] = None; "


def _python(code: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", NO_GYM + code], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def test_bench_prints_its_table_without_gymnasium(tmp_path):
    r = _python("import raddqn; assert raddqn.gymnasium is None; from raddqn.cli import main; "
                "sys.exit(main(['bench', '--which', 'a', '--episodes', '2', '--threads', '1']))",
                tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    header = lines[2].split()
    assert header[:1] + header[-6:] == ["benchmark", "moves", "moves/s", "ms/tick", "GFLOP/s",
                                         "of", "peak"]
    row = lines[3]
    assert row.startswith("(a) one run")
    runs, wall, spr, moves, mps, ms_tick, gflops, frac = row[len("(a) one run"):].split()
    assert int(runs) == 1 and wall == spr and int(moves) > 2
    # one run alone ticks once per move, so ms per tick is the inverse of moves per second
    assert abs(float(ms_tick) - 1e3 / float(mps)) < 0.02 * float(ms_tick)
    assert 0 < float(frac.rstrip("%")) < 100 and float(gflops) > 0
    assert list(tmp_path.iterdir()) == []  # a benchmark writes nothing


def test_cuda_check_script_runs_its_checks_on_cpu(tmp_path):
    """The GPU session's script, on the CPU: the reproducibility and batch checks pass, the
    learning check fails when there is too little training to learn (it can fail), and the
    tick timings are printed for each batch size."""
    argv = ["x", "--device", "cpu", "--episodes", "30", "--big-batch", "6", "--learn-episodes", "2",
            "--tick-episodes", "1", "--sizes", "1", "3"]
    r = _python(f"import runpy; sys.argv = {argv!r}; "
                f"runpy.run_path({str(ROOT / 'benchmarks' / 'cuda_check.py')!r}, "
                "run_name='__main__')", tmp_path)
    assert r.returncode == 1, r.stderr
    out = r.stdout
    assert "PASS  same seed twice: identical" in out
    assert "PASS  alone = in a batch of 4: identical" in out
    assert "PASS  alone = in a batch of 6: identical" in out
    assert re.search(r"FAIL  learning: learned [\d.]+ / [0-4] of 4", out)
    for n in (1, 3):
        assert re.search(rf"^\s+{n} runs: \d+ ticks, [\d.]+ ms per tick", out, re.M)
    assert out.rstrip().endswith("a check FAILED")


def test_grouped_benchmark_same_work_one_after_another_or_in_parallel():
    """(c)'s groups (2 and 3 sources) trained one after another or in two processes at once
    make the same moves, and each group's row is printed as it finishes."""
    import contextlib
    import io

    from raddqn.agent.hyper import Hyper, RunSpec
    from raddqn.cli.speed import _grouped_row

    specs = [RunSpec("case1", "vanilla", "vanilla", 1), RunSpec("release", "partial", "vanilla", 2),
             RunSpec("case2", "restricted", "improvised", 3)]
    h = Hyper(episodes=2)
    rows = {}
    for jobs in (1, 2):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rows[jobs] = _grouped_row("(c)", specs, h, "cpu", None, 1e10, jobs)
        printed = buf.getvalue().splitlines()
        assert sorted(line.split()[:3] for line in printed) == [["10x10,", "2", "src"],
                                                                ["10x10,", "3", "src"]]
    assert rows[1][1] == rows[2][1] == 3
    assert rows[1][4] == rows[2][4]  # moves: the same runs, the same numbers
    # critical-path ticks: both groups' ticks in a row, the longer group's when in parallel
    assert rows[1][9] > rows[2][9]
