"""Figures drawn for real from a tiny trained results tree (all 8 cases, 6 variants, 2 seeds)."""

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from raddqn.cli import main
from raddqn.figures import ALL, FIGURES, Results, _best_variant, _turns, optimality_gap
from raddqn.hyper import VARIANTS

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    names = []
    for group in (("case1", "case2"), ("case3", "case4", "case5", "v1", "v2", "v3")):
        batch = [f"{c}/{e}-{s}/seed{seed}" for c in group for e, s in VARIANTS
                 for seed in (3007, 2111)]
        assert main(["train-batch", "--run", *batch, "--episodes", "20", "--out",
                     str(root / "runs"), "--quiet"]) == 0
        names += batch
    (root / "ground_truth").mkdir()
    for c in ALL:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(["ground-truth", c, "--json"]) == 0
        (root / "ground_truth" / f"{c}.json").write_text(buf.getvalue())
        dirs = [str(root / "runs" / n) for n in names if n.startswith(c + "/")]
        assert main(["summarize", "--run-dir", *dirs, "--ground-truth",
                     str(root / "ground_truth" / f"{c}.json"), "--window", "5",
                     "--out", str(root / "summary" / c)]) == 0
    return root


@pytest.mark.parametrize("name", list(FIGURES))
def test_figure_draws_a_png(tree, name):
    out = tree / "figs" / f"{name}.png"
    assert main(["figure", name, "--results", str(tree), "--out", str(out),
                 "--window", "5"]) == 0
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert w >= 600 and h >= 300


def test_missing_inputs_and_unknown_figure_are_one_line(tree, capsys):
    assert main(["figure", "fig4_three_sources", "--results", str(tree / "nowhere"), "--out",
                 str(tree / "x.png")]) == 2
    assert main(["figure", "fig99", "--results", str(tree), "--out", str(tree / "y.png")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "missing input" in err[0] and "unknown figure" in err[1]
    assert not (tree / "x.png").exists()


def test_turns_are_heading_changes():
    path = [(0, 9), (1, 8), (2, 7), (3, 7), (4, 7), (5, 6)]
    assert _turns(path) == [2, 4]


def _runs(rows):
    return pd.DataFrame([{"case": "case1", "exploration": e, "sync": s, "seed": i,
                          "mean_reward_per_step": m, "dnc": d}
                         for (e, s), vals in rows.items() for i, (m, d) in enumerate(vals)])


def test_best_variant_is_table2s_best_among_the_converged():
    rows = {v: [(0.1, False)] * 3 for v in VARIANTS}
    rows[("vanilla", "vanilla")] = [(0.9, True)] * 3        # highest, but DNC
    rows[("partial", "improvised")] = [(0.5, False)] * 2 + [(0.6, True)]  # 1 of 3 DNC: counts
    assert _best_variant(_runs(rows), "case1") == (("partial", "improvised"), False)
    all_dnc = {v: [(0.1 * k, True)] * 2 for k, v in enumerate(VARIANTS)}
    assert _best_variant(_runs(all_dnc), "case1") == (VARIANTS[-1], True)


def test_optimality_gap_marks_greedy_paths_that_miss_e(tree):
    R = Results(tree, window=5)
    runs = R.runs("case4")
    fig = optimality_gap(R, ["case4"])
    ax = fig.axes[0]
    crosses = sum(len(ln.get_xdata()) for ln in ax.get_lines() if ln.get_marker() == "x")
    dots = sum(len(ln.get_xdata()) for ln in ax.get_lines() if ln.get_marker() == ".")
    won = runs["greedy_won"].astype(bool)
    assert crosses == int((~won).sum()) and dots == int(won.sum())
    labels = sorted(t.get_text() for t in ax.texts)
    want = sorted(f"{int(won[(runs['exploration'] == e) & (runs['sync'] == s)].sum())}/2"
                  for e, s in VARIANTS)
    assert labels == want
    assert np.isfinite([ln.get_ydata() for ln in ax.get_lines() if ln.get_linestyle() == "--"]).all()


def test_one_figure_target_needs_only_its_cases(tmp_path):
    snakemake = str(Path(sys.executable).parent / "snakemake")
    where = ["--config", f"results={tmp_path}/r", f"figures_dir={tmp_path}/f"]
    for name, cases in (("fig3_two_sources", {"case1", "case2"}),
                        ("figS8_frechet_case3", {"case3"}), ("fig2_reward_function", set())):
        p = subprocess.run([snakemake, "-n", "--cores", "2", f"{tmp_path}/f/{name}.png", *where],
                           cwd=REPO, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        assert set(re.findall(r"wildcards: case=(\w+)", p.stdout)) == cases
        assert re.search(r"^figure\s+1$", p.stdout, flags=re.M), p.stdout[-1500:]
    p = subprocess.run([snakemake, "-n", "--cores", "2", "all", *where], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert set(re.findall(r"wildcards: name=(\w+)", p.stdout)) == set(FIGURES)
