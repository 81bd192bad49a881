"""Bad files get one line on stderr, exit 2 and nothing half-written: broken models, run.json
files and checkpoints, a catalogue whose exit cannot be reached, a figure written onto a
directory."""

import shutil

import pytest

from raddqn.agent.run_files import CHECKPOINT
from raddqn.cli import main


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    assert main(["train-batch", "--run", "case1/restricted-vanilla/seed1",
                 "case1/vanilla-vanilla/seed2", "--episodes", "12", "--out", str(root),
                 "--quiet"]) == 0
    return root


def _one_line(capsys, *needles):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("raddqn: "), err
    for n in needles:
        assert n in err, err


def _copy(runs, tmp_path, name):
    d = tmp_path / name
    shutil.copytree(runs / "case1" / name, d)
    return d


@pytest.mark.parametrize("damage, needle", [
    (lambda p: p.write_bytes(p.read_bytes()[:200]), "not a readable model"),
    (lambda p: p.write_bytes(b"garbage" * 40), "not a readable model"),
    (lambda p: __import__("torch").save({"0.weight": __import__("torch").zeros(3, 3)}, p),
     "not this run's network"),
])
def test_regreedy_checks_every_model_before_writing_anything(runs, tmp_path, capsys, damage,
                                                              needle):
    good = _copy(runs, tmp_path, "restricted-vanilla/seed1")
    bad = _copy(runs, tmp_path, "vanilla-vanilla/seed2")
    (good / "greedy.json").write_text("{}")  # would be rewritten by a run that got that far
    damage(bad / "model.pt")
    assert main(["regreedy", str(good), str(bad)]) == 2
    _one_line(capsys, str(bad / "model.pt"), needle)
    assert (good / "greedy.json").read_text() == "{}"


def test_regreedy_names_a_broken_run_json(runs, tmp_path, capsys):
    d = _copy(runs, tmp_path, "vanilla-vanilla/seed2")
    (d / "run.json").write_text('{"case":\n')
    assert main(["regreedy", str(d)]) == 2
    _one_line(capsys, str(d / "run.json"), "not a readable run.json")


def test_a_truncated_checkpoint_is_named_and_nothing_trains(tmp_path, capsys):
    root = tmp_path / "runs"
    d = root / "case1" / "vanilla-vanilla" / "seed3"

    class Stop(Exception):
        pass

    from raddqn.agent.hyper import Hyper, RunSpec
    from raddqn.agent.runner import train_runs

    def stop(tr):
        if (d / CHECKPOINT).exists():
            raise Stop

    with pytest.raises(Stop):
        train_runs([RunSpec("case1", "vanilla", "vanilla", 3)], Hyper(episodes=40),
                   out_dirs=[d], checkpoint_every=10, progress=stop)
    ck = d / CHECKPOINT
    ck.write_bytes(ck.read_bytes()[:300])
    before = sorted(p.name for p in d.iterdir())
    assert main(["train-batch", "--run", "case1/vanilla-vanilla/seed3", "--episodes", "40",
                 "--out", str(root), "--quiet"]) == 2
    _one_line(capsys, str(ck), "unreadable checkpoint", "delete it")
    assert sorted(p.name for p in d.iterdir()) == before
    assert main(["progress", "--runs", str(root)]) == 0
    out = capsys.readouterr().out
    assert "1 unreadable checkpoint" in out


def test_a_catalogue_whose_exit_cannot_be_reached_is_rejected(tmp_path, capsys):
    p = tmp_path / "walled.yaml"
    p.write_text("cases:\n  walled:\n    title: t\n    provenance: p\n    sources:\n"
                 + "".join(f"      - {{name: S{i}, pos: [{x}, {y}], strength: 5}}\n"
                           for i, (x, y) in enumerate([(8, 0), (8, 1), (9, 1)])))
    for argv in (["cases"], ["ground-truth", "walled"], ["train", "--case", "walled",
                 "--exploration", "vanilla", "--sync", "vanilla", "--seed", "1", "--out",
                 str(tmp_path / "out")]):
        assert main([*argv, "--cases", str(p)]) == 2
        _one_line(capsys, str(p), "walled", "cannot be reached")
    assert not (tmp_path / "out").exists()


def test_a_figure_onto_a_directory_is_one_line(tmp_path, capsys):
    assert main(["figure", "fig2_reward_function", "--out", str(tmp_path)]) == 2
    _one_line(capsys, "--out", "a directory")
    assert main(["figure", "fig2_reward_function", "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
