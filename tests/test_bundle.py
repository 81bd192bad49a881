"""The published bundle (raddqn.study.bundle), the figures' source data (raddqn.study.figure_data) and the
published profile that redraws everything from the bundle without training."""

import contextlib
import gzip
import io
import json
import lzma
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest

from raddqn.agent.hyper import VARIANTS
from raddqn.cli import main
from raddqn.study.bundle import BundleError, make_bundle, verify
from raddqn.study.figure_data import COLUMNS, figure_data, write_figure_data
from raddqn.study.figures import FIGURES, Results, draw, fig3
from raddqn.study.stats import moving_average

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parents[1]
BIN = str(Path(sys.executable).parent)
SEEDS = (3007, 2111)
CASES = ("case1", "case2")


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """A trained results tree of Cases I and II: 6 variants x 2 seeds, 12 episodes."""
    root = tmp_path_factory.mktemp("results")
    batch = [f"{c}/{e}-{s}/seed{seed}" for c in CASES for e, s in VARIANTS for seed in SEEDS]
    assert main(["train-batch", "--run", *batch, "--episodes", "12", "--out",
                 str(root / "runs"), "--quiet"]) == 0
    (root / "ground_truth").mkdir()
    for c in CASES:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(["ground-truth", c, "--json"]) == 0
        (root / "ground_truth" / f"{c}.json").write_text(buf.getvalue())
        assert main(["summarize", "--run-dir", *[str(root / "runs" / n) for n in batch
                                                 if n.startswith(c + "/")],
                     "--ground-truth", str(root / "ground_truth" / f"{c}.json"), "--window", "5",
                     "--out", str(root / "summary" / c)]) == 0
    return root


@pytest.fixture(scope="module")
def bundle(tree, tmp_path_factory):
    out = tmp_path_factory.mktemp("published") / "data"
    make_bundle(tree, out, list(CASES), commit="abc1234", machine="test machine",
                wall_time_s=12.5, command="pytest")
    return out


def test_bundle_holds_what_the_figures_read_with_a_manifest(tree, bundle):
    m = verify(bundle)
    p = m["provenance"]
    assert p["cases"] == list(CASES) and p["runs"] == 24 and p["episodes"] == [12]
    assert p["seeds"] == sorted(SEEDS) and p["training_commit"] == "abc1234"
    assert p["moves"] == sum(json.loads(f.read_text())["moves"]
                             for f in tree.glob("runs/*/*/*/run.json"))
    paths = {f["path"] for f in m["files"]}
    assert paths == {str(f.relative_to(bundle)) for f in bundle.rglob("*") if f.is_file()
                     and f.name not in ("manifest.json", "README.md")}
    assert len([x for x in paths if x.endswith("visits.npz")]) == 24
    # the per-episode table is the workflow's CSV text, recompressed
    with gzip.open(tree / "summary/case1/episodes.csv.gz", "rb") as a, \
            lzma.open(bundle / "summary/case1/episodes.csv.xz", "rb") as b:
        assert a.read() == b.read()
    for f in bundle.rglob("*.npz"):
        with np.load(f, allow_pickle=False) as d:  # no pickled objects
            assert {"all", "action_types"} <= set(d.files)
    assert "abc1234" in (bundle / "README.md").read_text()


def test_figures_from_the_bundle_are_those_from_the_results_tree(tree, bundle, tmp_path):
    for name in ("fig3_two_sources", "figS4_two_sources_training_compare_winmoves",
                 "figS12_action_types_case2", "fig2_reward_function"):
        for src in (tree, bundle):
            draw(name, Results(src, window=5), tmp_path / f"{src.name}.png",
                 tmp_path / f"{src.name}-{name}.csv.gz")
        a = (tmp_path / f"{tree.name}-{name}.csv.gz").read_bytes()
        assert a == (tmp_path / f"{bundle.name}-{name}.csv.gz").read_bytes()
        assert a[4:8] == b"\0\0\0\0"  # gzip header without a time stamp


def test_an_edited_bundle_file_is_named(bundle, tmp_path, capsys):
    copy = tmp_path / "data"
    shutil.copytree(bundle, copy)
    runs = copy / "summary/case2/runs.csv"
    runs.write_text(runs.read_text().replace(",", ";", 1))
    with pytest.raises(BundleError, match=r"summary/case2/runs.csv: differs from"):
        verify(copy)
    assert main(["bundle", "--verify", str(copy)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "case2/runs.csv" in err[0]
    (copy / "manifest.json").unlink()
    assert main(["bundle", "--verify", str(copy)]) == 2
    assert "no such file" in capsys.readouterr().err


def test_an_unfinished_run_is_not_bundled_and_nothing_is_written(tree, tmp_path, capsys):
    bad = tmp_path / "results"
    shutil.copytree(tree, bad, ignore=shutil.ignore_patterns("model.pt", "trajectories.npz"))
    meta = bad / "runs/case1/restricted-vanilla/seed3007/run.json"
    d = json.loads(meta.read_text())
    meta.write_text(json.dumps({**d, "status": "running"}))
    assert main(["bundle", "--results", str(bad), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not complete" in err[0] and "seed3007" in err[0]
    assert not (tmp_path / "b").exists()
    assert main(["bundle", "--results", str(tmp_path / "none"), "--out", str(tmp_path / "b")]) == 2
    assert "no case summaries" in capsys.readouterr().err


def test_the_bundle_command_line_writes_every_summarized_case(tree, tmp_path, capsys):
    assert main(["bundle", "--results", str(tree), "--out", str(tmp_path / "b"),
                 "--wall-time", "3"]) == 0
    assert "24 runs of cases case1, case2" in capsys.readouterr().out
    assert verify(tmp_path / "b")["provenance"]["wall_time_s"] == 3.0


def test_the_committed_bundle_matches_its_manifest_and_fits():
    m = verify(REPO / "paper_figures/data")
    assert sum(f["bytes"] for f in m["files"]) < 40 * 2**20
    p = m["provenance"]
    assert p["runs"] == 240 and p["episodes"] == [5000] and len(p["cases"]) == 8


# -------------------------------------------------------------------------- source data --
def test_source_data_holds_exactly_the_plotted_values(tree):
    R = Results(tree, window=5)
    fig = fig3(R, ["case1"])
    d = figure_data(fig)
    assert list(d.columns) == COLUMNS
    v, _ = R.representative("case1")
    ep = R.episodes("case1")
    ep = ep[(ep["exploration"] == v[0]) & (ep["sync"] == v[1])]
    curves = np.stack([moving_average(g.sort_values("episode")["return_per_step"].to_numpy(), 5)
                       for _, g in ep.groupby("seed")])
    line = d[(d["panel"] == 3) & (d["element"] == "line")]
    assert np.allclose(line["y"], curves.mean(0)) and np.array_equal(line["x"],
                                                                       np.arange(1, 13))
    assert (line["lo"] <= line["y"] + 1e-12).all() and (line["hi"] >= line["y"] - 1e-12).all()
    gt = R.gt("case1")["dijkstra"]
    ref = d[(d["panel"] == 3) & (d["element"] == "reference line")]
    assert ref["y"].tolist() == [gt["reward_per_step"]]
    path = d[(d["panel"] == 1) & (d["label"] == "Dijkstra path")]
    assert path[["x", "y"]].to_numpy().tolist() == gt["path"]
    visits = d[(d["panel"] == 2) & (d["element"] == "image")]
    want = R.visits("case1", v)
    assert len(visits) == want.size
    got = visits.pivot(index="y", columns="x", values="value").to_numpy()
    assert np.array_equal(np.nan_to_num(got), np.where(want > 0, want, 0))
    assert set(d.loc[d["element"] == "title", "text"]) >= {
        "(a) Case I: exposure and ground truth"}


def test_source_data_of_a_small_figure_by_hand(tmp_path):
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2)
    im = a.imshow(np.ma.masked_invalid([[1.0, np.nan], [3.0, 4.0]]), origin="lower",
                  extent=(-0.5, 1.5, -0.5, 1.5))
    fig.colorbar(im, ax=a, label="counts")
    b.errorbar([0], [2.0], yerr=[0.5], fmt="o", capsize=3)
    b.axhline(1.0, ls="--", label="limit")
    b.bar([0, 1], [5, 6], width=0.5)
    b.set_xticks([0, 1], ["exp_v", "exp_r"])
    b.text(0, 0, "k/n")
    d = figure_data(fig)
    img = d[d["element"] == "image"]
    assert img["value"].isna().tolist() == [False, True, False, False]
    assert set(img["label"]) == {"counts"} and img["x"].tolist() == [0, 1, 0, 1]
    assert d.loc[d["element"] == "reference line", ["label", "y", "style"]].values.tolist() == \
        [["limit", 1.0, "--"]]
    assert d.loc[d["element"] == "error bar", ["x", "lo", "hi"]].values.tolist() == \
        [[0.0, 1.5, 2.5]]
    assert d.loc[d["element"] == "bar", "y"].tolist() == [5, 6]
    assert d.loc[d["element"] == "x tick", "text"].tolist() == ["exp_v", "exp_r"]
    assert d.loc[d["element"] == "text", "text"].tolist() == ["k/n"]
    assert set(d["panel"]) == {1, 2}  # the colour bar is not a panel
    write_figure_data(fig, tmp_path / "a.csv")
    write_figure_data(fig, tmp_path / "b.csv.gz")
    text = (tmp_path / "a.csv").read_text()
    assert gzip.decompress((tmp_path / "b.csv.gz").read_bytes()).decode() == text
    assert text.splitlines()[0] == ",".join(COLUMNS)
    plt.close(fig)


def test_every_figure_writes_its_source_data(tree, tmp_path):
    for name, (cases, _) in FIGURES.items():
        if not set(cases) <= set(CASES):
            continue
        out = tmp_path / f"{name}.csv.gz"
        assert main(["figure", name, "--results", str(tree), "--out", str(tmp_path / "x.png"),
                     "--data", str(out), "--window", "5"]) == 0
        d = pd.read_csv(out)
        assert list(d.columns) == COLUMNS and (d["element"] == "title").any()
        assert len(d) > 20, name
    assert main(["figure", "fig2_reward_function", "--results", str(tree), "--out",
                 str(tmp_path / "y.png"), "--data", str(tmp_path / "y.json")]) == 2
    assert not (tmp_path / "y.png").exists()


# ---------------------------------------------------------------- the published profile --
def _workflow(tmp_path, bundle):
    for name in ("Snakefile",):
        shutil.copy(REPO / name, tmp_path / name)
    for name in ("rules", "config", "profiles", "report", "envs", "paper_figures/timings"):
        shutil.copytree(REPO / name, tmp_path / name)
    shutil.copytree(bundle, tmp_path / "data")
    return tmp_path


def _smk(wf, *targets, config=()):
    env = {**os.environ, "PATH": BIN + os.pathsep + os.environ.get("PATH", "")}
    settings = {"published": "data", "cases": "[case1,case2]", "table2_cases": "[case1,case2]",
                "seeds": "[3007,2111]", "episodes": "12", "window": "5", "figures_dir": "figs"}
    settings.update(kv.split("=", 1) for kv in config)
    return subprocess.run([os.path.join(BIN, "snakemake"), "--cores", "2", "--profile",
                           "profiles/published", *targets, "--config",
                           *[f"{k}={v}" for k, v in settings.items()]], cwd=wf, env=env,
                          capture_output=True, text=True, timeout=600)


def test_the_published_profile_draws_from_the_bundle_and_trains_nothing(bundle, tmp_path):
    wf = _workflow(tmp_path, bundle)
    p = _smk(wf, "-n", "all")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    jobs = set(re.findall(r"^rule (\w+):", p.stdout, flags=re.M))
    assert jobs == {"figure", "scaling_figure", "summarize", "table2", "paper_comparison",
                    "fidelity_table", "effective_config", "all"}, jobs
    p = _smk(wf, "figs/fig3_two_sources.png", "figs/tables/table2.md")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert (wf / "figs/fig3_two_sources.png").exists()
    assert (wf / "figs/source_data/fig3_two_sources.csv.gz").exists()
    assert "Case I" in (wf / "figs/tables/table2.md").read_text()
    assert not (wf / "results/published/runs").exists()
    # an edited bundle, a case it lacks, other seeds: one line before any job
    for extra, field in ((["cases=[case1,case2,case3]"], "cases"), (["seeds=[1,2]"], "seeds"),
                         (["episodes=13"], "episodes")):
        p = _smk(wf, "-n", "all", config=extra)
        line = next(ln for ln in (p.stdout + p.stderr).splitlines() if "config error" in ln)
        assert p.returncode != 0 and f": {field}: " in line, line
    runs = wf / "data/summary/case1/runs.csv"
    runs.write_text(runs.read_text() + "\n")
    p = _smk(wf, "-n", "all")
    line = next(ln for ln in (p.stdout + p.stderr).splitlines() if "config error" in ln)
    assert p.returncode != 0 and "published: " in line and "case1/runs.csv: differs" in line
