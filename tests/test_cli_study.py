"""The study commands on a real (tiny) trained run, and their one-line errors."""

import json

import pandas as pd
import pytest

from raddqn.cli import main


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    assert main(["train-batch", "--run", "case1/restricted-vanilla/seed3007",
                 "case1/vanilla-vanilla/seed3007", "--episodes", "40", "--out",
                 str(root / "runs"), "--quiet"]) == 0
    gt = root / "case1.json"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["ground-truth", "case1", "--json"]) == 0
    gt.write_text(buf.getvalue())
    return root


def test_summarize_table2_compare_check(tiny, capsys):
    dirs = [str(tiny / "runs/case1" / v / "seed3007")
            for v in ("restricted-vanilla", "vanilla-vanilla")]
    out = tiny / "summary"
    assert main(["summarize", "--run-dir", *dirs, "--ground-truth", str(tiny / "case1.json"),
                 "--window", "10", "--dnc-last", "10", "--out", str(out)]) == 0
    runs = pd.read_csv(out / "runs.csv")
    eps = pd.read_csv(out / "episodes.csv.gz")
    assert len(runs) == 2 and len(eps) == 80
    ep_r = pd.read_csv(tiny / "runs/case1/restricted-vanilla/seed3007/episodes.csv")
    r = runs[runs["exploration"] == "restricted"].iloc[0]
    assert r["mean_reward_per_step"] == pytest.approx(ep_r["return_per_step"].mean())
    assert r["win_rate_last"] == pytest.approx(ep_r["win"].iloc[-10:].mean())
    assert r["frac_random"] + r["frac_model"] + r["frac_converted"] == pytest.approx(1.0)
    assert runs.loc[runs["exploration"] == "vanilla", "frac_converted"].iloc[0] == 0
    greedy = json.loads((tiny / "runs/case1/restricted-vanilla/seed3007/greedy.json").read_text())
    assert bool(r["dnc"]) == (r["win_rate_last"] < 0.5 or not greedy["won"])
    # a trajectory equal to the Dijkstra path (the anti-diagonal) has Frechet distance 0
    assert (eps["frechet"] >= 0).all()
    assert r["gt_dijkstra_discounted_return"] == pytest.approx(1.764, abs=1e-3)

    # the runs were trained here: this machine writes their exact reference and checks it
    ref = tiny / "exact.json"
    assert main(["check", "--summary", str(out / "runs.csv"), "--write-exact", str(ref)]) == 0
    capsys.readouterr()
    assert main(["check", "--summary", str(out / "runs.csv"), "--exact", str(ref)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("mode: exact") and "16 of 16 numbers within tolerance" in text

    # Table II needs every variant of a case: the two runs fill two cells, the rest are n/a
    assert main(["table2", "--runs", str(out / "runs.csv"), "--cases", "case1",
                 "--out-prefix", str(tiny / "t2"), "--resamples", "200"]) == 0
    t = pd.read_csv(tiny / "t2.csv")
    assert len(t) == 6 and t["n_seeds"].sum() == 2
    assert "Table II" in (tiny / "t2.md").read_text()
    assert main(["compare", "--runs", str(out / "runs.csv"), "--table", str(tiny / "t2.csv"),
                 "--ground-truth", str(tiny / "case1.json"), "--out",
                 str(tiny / "cmp.md")]) == 0
    text = (tiny / "cmp.md").read_text()
    assert "## The paper's claims" in text and "Case I" in text


@pytest.mark.parametrize("argv, needle", [
    (["summarize", "--run-dir", "/nonexistent/run", "--ground-truth", "x.json", "--out", "o"],
     "no such file"),
    (["check", "--summary", "/nonexistent.csv", "--reference", "r.csv"], "no such file"),
    (["table2", "--runs", "/nonexistent.csv"], "no such file"),
    (["train-batch", "--run", "case1/restricted/seed1"], "expected CASE/EXPLORATION-SYNC"),
    (["train-batch", "--run", "case1/greedy-vanilla/seed1"], "exploration must be one of"),
    (["train-batch", "--run", "case1/restricted-vanilla/seedX"], "seed"),
    (["train-batch", "--run", "case9/restricted-vanilla/seed1"], "case9"),
    (["paper-check", "--table", "/nonexistent.csv"], "no such file"),
    (["progress", "--runs", "/nonexistent"], "no such directory"),
    (["regreedy", "/nonexistent/run"], "not a finished run directory"),
])
def test_bad_input_is_one_line(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("raddqn: ") and needle in err
    assert not any(tmp_path.iterdir())


def test_progress_reports_complete_running_and_checkpointed_runs(tiny, tmp_path, capsys):
    import raddqn.agent.run_files as rio
    from raddqn.agent.hyper import Hyper, RunSpec
    from raddqn.agent.runner import train_runs

    class Kill(Exception):
        pass

    d = tmp_path / "runs/case2/partial-improvised/seed11"

    def kill_after_checkpoint(tr):
        if (d / rio.CHECKPOINT).exists():
            raise Kill

    with pytest.raises(Kill):
        train_runs([RunSpec("case2", "partial", "improvised", 11)], Hyper(episodes=60),
                   out_dirs=[d], checkpoint_every=20, progress=kill_after_checkpoint)
    reached = int(rio.load_checkpoint(d)["ep"])
    assert 20 <= reached < 60
    assert not (d / rio.PROGRESS).exists()  # none noted yet: read from the checkpoint
    (tmp_path / "runs/case2/partial-improvised/seed12").mkdir()  # a job that has just begun

    assert main(["progress", "--runs", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out.splitlines()
    row = next(line.split() for line in out if line.startswith("case2/partial-improvised"))
    assert row[1:4] == ["0/2", "1", f"0-{reached}"]
    assert out[-1] == "0 of 2 run directories complete"

    assert main(["progress", "--runs", str(tiny / "runs")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert any(line.split()[:4] == ["case1/restricted-vanilla", "1/1", "0", "-"] for line in out)
    assert out[-1] == "2 of 2 run directories complete"


def test_progress_notes_follow_training_and_vanish_when_complete(tmp_path, capsys):
    import raddqn.agent.run_files as rio
    from raddqn.agent.hyper import Hyper, RunSpec
    from raddqn.agent.runner import train_runs

    d = tmp_path / "runs/case1/vanilla-vanilla/seed5"
    seen = []

    def look(tr):
        if (d / rio.PROGRESS).exists():
            seen.append((int(json.loads((d / rio.PROGRESS).read_text())["episodes"]),
                         int(tr.ep[0])))

    train_runs([RunSpec("case1", "vanilla", "vanilla", 5)], Hyper(episodes=40), out_dirs=[d],
               progress=look, note_every=0.0, step="reference")
    # noted every tick (the reference step's tick is one move; the fused step's, the rest of a
    # chunk), so at each look the note is the episode count before that tick
    assert seen and all(0 <= now - noted <= 1 for noted, now in seen)
    assert seen[-1][0] > seen[0][0]
    assert not (d / rio.PROGRESS).exists() and (d / "run.json").exists()


def test_regreedy_rewrites_greedy_json_from_the_model(tiny, capsys):
    d = tiny / "runs/case1/vanilla-vanilla/seed3007"
    before = json.loads((d / "greedy.json").read_text())
    (d / "greedy.json").write_text('{"path": []}')
    assert main(["regreedy", str(d), "--quiet"]) == 0
    assert json.loads((d / "greedy.json").read_text()) == before
    assert capsys.readouterr().out == (f"1 greedy.json rewritten; {int(before['won'])} greedy "
                                       "paths reach the exit\n")


def test_summarize_refuses_a_ground_truth_of_another_objective(tiny, tmp_path, capsys):
    gt = json.loads((tiny / "case1.json").read_text())
    assert gt["objective"] == {"reward_mode": "release", "reward_n": 1.0, "gamma": 0.9,
                               "max_moves": 30}
    assert main(["ground-truth", "case1", "--json", "--max-moves", "29", "--gamma", "0.8"]) == 0
    other = json.loads(capsys.readouterr().out)
    assert other["objective"] == {**gt["objective"], "max_moves": 29, "gamma": 0.8}
    assert other["dijkstra"]["discounted_return"] != gt["dijkstra"]["discounted_return"]
    p = tmp_path / "case1.json"
    p.write_text(json.dumps(other))
    out = tmp_path / "summary"
    d = str(tiny / "runs/case1/vanilla-vanilla/seed3007")
    assert main(["summarize", "--run-dir", d, "--ground-truth", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the ground truth of case case1 is for the objective" in err
    assert not out.exists()
    for bad in (["--gamma", "1.5"], ["--max-moves", "0"]):
        assert main(["ground-truth", "case1", *bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and bad[0] in err
