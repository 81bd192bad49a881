"""The committed leaderboard in the published bundle (raddqn.leaderboard.bundle) and its
redraw from there (the published profile's `leaderboard` rule)."""

from __future__ import annotations

import json
import lzma
import textwrap

import pandas as pd
import pytest

from raddqn.cli.main import main
from raddqn.leaderboard.bundle import add_leaderboard, leaderboard_scores
from raddqn.leaderboard.config import load_board
from raddqn.leaderboard.jobs import agent_job, reference_job
from raddqn.study.bundle import (
    LEADERBOARD,
    MANIFEST,
    BundleError,
    _carry_leaderboard,
    read_manifest,
    verify,
)
from test_leaderboard import BOARD as PLUGIN_BOARD

BOARD = "title: a small one\n" + PLUGIN_BOARD  # tests/test_leaderboard.py's, with a title


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A leaderboard results tree as the workflow writes it: references, runs, job times."""
    root = tmp_path_factory.mktemp("lb")
    cfg = root / "board.yaml"
    cfg.write_text(textwrap.dedent(BOARD))
    board = load_board(cfg)
    out = root / "leaderboard"
    refs = reference_job(board, "single-floor", "paper",
                         out / "references" / "single-floor" / "paper.json")
    for a in board.agents:
        agent_job(board, a, "single-floor", "paper", out / "runs" / "single-floor" / "paper" / a,
                  refs)
        tsv = out / "benchmarks" / "runs" / "single-floor" / "paper" / f"{a}.tsv"
        tsv.parent.mkdir(parents=True, exist_ok=True)
        tsv.write_text("s\th:m:s\n1.5\t0:00:01\n")
    return cfg, out


def _bundle(tmp_path):
    b = tmp_path / "data"
    b.mkdir()
    (b / "other.txt").write_text("the study's part\n")
    from raddqn.study.bundle import file_sha256

    # the committed bundle's study provenance, over a one-file study part
    study = read_manifest("paper_figures/data")["provenance"]
    study.pop(LEADERBOARD, None)
    (b / MANIFEST).write_text(json.dumps({"what": "x", "provenance": study, "files": [
        {"path": "other.txt", "bytes": 17, "sha256": file_sha256(b / "other.txt")}]}))
    return b


def test_the_leaderboard_enters_the_bundle_and_its_one_manifest(results, tmp_path):
    cfg, out = results
    b = _bundle(tmp_path)
    m = add_leaderboard(b, out, cfg, commit="abc1234", machine="a test machine",
                        wall_time_s=12.5, command="snakemake --cores 2 leaderboard")
    assert verify(b) == read_manifest(b) == m
    paths = {f["path"] for f in m["files"]}
    assert "other.txt" in paths  # the rest of the bundle as it was
    for name in ("leaderboard.yaml", "scores.csv", "runs.csv", "curves.csv.xz", "jobs.csv",
                 "references/single-floor/paper.json"):
        assert f"{LEADERBOARD}/{name}" in paths, name
    lb = m["provenance"][LEADERBOARD]
    assert lb["commit"] == "abc1234" and lb["wall_time_s"] == 12.5 and lb["runs"] == 12
    assert lb["agents"] == ["lowest-index", "oracle", "random"] and lb["seeds"] == [1, 2]
    scores = pd.read_csv(leaderboard_scores(b))
    assert len(scores) == 12 and set(scores["agent"]) == set(lb["agents"])
    with lzma.open(b / LEADERBOARD / "curves.csv.xz", "rt") as f:
        curves = pd.read_csv(f)
    assert {"agent", "trained_on", "seed", "episode", "env_steps", "return", "won"} <= set(
        curves.columns)
    assert set(curves["agent"]) == {"lowest-index"}  # the others learn from no episode
    assert "## The leaderboard" in (b / "README.md").read_text()
    # a second time replaces the part, and an edited file is caught by the manifest
    add_leaderboard(b, out, cfg, commit="def5678")
    assert read_manifest(b)["provenance"][LEADERBOARD]["commit"] == "def5678"
    assert sum(f["path"].startswith(LEADERBOARD) for f in read_manifest(b)["files"]) == \
        len(paths) - 1
    (b / LEADERBOARD / "scores.csv").write_text("edited\n")
    with pytest.raises(BundleError, match="differs"):
        leaderboard_scores(b)


def test_rewriting_the_studys_part_keeps_the_leaderboard(results, tmp_path):
    cfg, out = results
    b = _bundle(tmp_path)
    add_leaderboard(b, out, cfg, commit="abc1234")
    new = tmp_path / "new"
    new.mkdir()
    manifest = {"what": "x", "provenance": {}, "files": []}
    _carry_leaderboard(b, new, manifest)
    assert manifest["provenance"][LEADERBOARD]["commit"] == "abc1234"
    assert (new / LEADERBOARD / "scores.csv").read_bytes() == \
        (b / LEADERBOARD / "scores.csv").read_bytes()
    assert {f["path"] for f in manifest["files"]} == {
        f["path"] for f in read_manifest(b)["files"] if f["path"].startswith(LEADERBOARD)}


def test_the_published_redraw_gives_the_same_files_every_time(results, tmp_path, capsys):
    cfg, out = results
    b = _bundle(tmp_path)
    add_leaderboard(b, out, cfg)
    drawn = []
    for k in range(2):
        d = tmp_path / f"figs{k}"
        argv = ["leaderboard", "report", "--config", str(b / LEADERBOARD / "leaderboard.yaml"),
                "--scores", str(leaderboard_scores(b)), "--out", str(d / "tables" / "leaderboard"),
                "--md", str(d / "tables" / "leaderboard.md"), "--figures", str(d),
                "--data", str(d / "source_data"), "--no-scores"]
        assert main(argv) == 0
        drawn.append(d)
    a, c = drawn
    texts = sorted(p.relative_to(a) for p in a.rglob("*") if p.suffix in (".csv", ".md"))
    assert {str(p) for p in texts} >= {"tables/leaderboard.md",
                                       "tables/leaderboard/aggregates.csv",
                                       "tables/leaderboard/verdicts.csv",
                                       "source_data/leaderboard_iqm.csv"}
    assert not (a / "tables" / "leaderboard" / "scores.csv").exists()
    assert len(list(a.glob("leaderboard_*.png"))) == 4
    for p in texts:
        assert (a / p).read_bytes() == (c / p).read_bytes(), p
    assert "| 1 | oracle * |" in (a / "tables" / "leaderboard.md").read_text()


def test_the_readme_shows_the_committed_leaderboards_table():
    from pathlib import Path

    from raddqn.leaderboard.report import summary_table

    agg = pd.read_csv("paper_figures/tables/leaderboard/aggregates.csv")
    assert summary_table(agg) in Path("README.md").read_text()
    assert "paper_figures/leaderboard_iqm.png" in Path("README.md").read_text()
