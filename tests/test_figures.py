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

from raddqn.agent.hyper import VARIANTS, variant_label
from raddqn.cli import main
from raddqn.study.figures import ALL, FIGURES, Results, _best_variant, _turns, optimality_gap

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


def _titles(fig):
    return [ax.get_title() for ax in fig.axes]


def test_single_variant_figures_show_the_best_converged_variant_and_say_so(tree):
    from raddqn.study.figures import fig5, fig6

    R = Results(tree, window=5)
    for cid in ("case3", "v1"):
        v, dnc = R.representative(cid)
        assert (v, dnc) == _best_variant(R.runs(cid), cid)
    fixed = Results(tree, window=5, variant="vanilla-improvised")
    assert fixed.representative("case3")[0] == ("vanilla", "improvised")
    titles = _titles(fig5(R, ["case3"]))
    v, _ = R.representative("case3")
    assert any(variant_label(v, "math") in t and "seeds reach E" in t for t in titles)
    fig = fig6(R, ["v1", "v2"])
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "S1 (100)" in texts and "S2 (5)" in texts  # v2's sources with their strengths
    assert all("seeds reach E" in t for t in _titles(fig)[:2])


def test_compare_figures_dash_improvised_sync_and_mark_dnc(tree):
    from raddqn.study.figures import compare_winmoves

    R = Results(tree, window=5)
    fig = compare_winmoves(R, ["case1"])
    top, bottom = fig.axes[0], fig.axes[1]
    lines = {ln.get_label(): ln for ln in top.get_lines() if not ln.get_label().startswith("_")}
    for e, s in VARIANTS:
        ln = next(ln for lab, ln in lines.items() if lab.startswith(variant_label((e, s), "math")))
        assert ln.get_linestyle() == ("--" if s == "improvised" else "-")
    t = pd.read_csv(tree / "summary" / "case1" / "runs.csv")
    if t["dnc"].all():  # on 20 episodes every run is DNC: every legend entry says so
        assert all(lab.endswith("(DNC)") for lab in lines)
    for coll in top.collections:  # win-rate bands stay within 0-100 %
        for path in coll.get_paths():
            y = path.vertices[:, 1]
            assert y.min() >= 0 and y.max() <= 100
    assert bottom.get_xlabel() == "index of the winning episode" or bottom.texts


def test_case_v_frechet_figure_draws_each_tied_path(tree):
    from raddqn.study.figures import frechet_fig

    eps = pd.read_csv(tree / "summary" / "case5" / "episodes.csv.gz")
    assert {"frechet_path1", "frechet_path2"} <= set(eps.columns)
    assert np.allclose(eps[["frechet_path1", "frechet_path2"]].min(axis=1), eps["frechet"])
    runs = pd.read_csv(tree / "summary" / "case5" / "runs.csv")
    assert runs[["late_near_path1", "late_near_path2"]].notna().all().all()
    fig = frechet_fig(Results(tree, window=5), ["case5"])
    labels = {t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().texts}
    assert labels == {"to Dijkstra path 1", "to Dijkstra path 2"}
    assert "frechet_path1" not in pd.read_csv(tree / "summary" / "case1" / "episodes.csv.gz")


def test_an_empty_panel_says_why(tree):
    from raddqn.study.figures import _winsteps

    plt = __import__("raddqn.study.figures", fromlist=["_plt"])._plt()
    fig, ax = plt.subplots()
    ep = pd.read_csv(tree / "summary" / "case1" / "episodes.csv.gz").assign(win=0)
    _winsteps(ax, ep, Results(tree).gt("case1"), 5)
    assert [t.get_text() for t in ax.texts] == ["no seed won an episode"]
    plt.close(fig)
