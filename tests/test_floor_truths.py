"""The ground truths of the families' test floors: ``raddqn floors solve`` (one JSON per
floor, as ``raddqn ground-truth --floor FILE --json`` prints it), ``raddqn floors
ground-truths`` (one table, hashes checked against the manifest) and the ground truth's
budgets on the command line."""

import json

import pandas as pd
import pytest

from raddqn.cli import main
from raddqn.world.families import load_manifest


def _manifest(tmp_path, family="paper-10", k=3):
    man = load_manifest()
    man["families"][family]["test_floors"] = man["families"][family]["test_floors"][:k]
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps(man))
    return path, [s for s, _ in man["families"][family]["test_floors"]]


def test_solve_writes_what_ground_truth_prints_for_the_floor_file(tmp_path, capsys):
    man, seeds = _manifest(tmp_path)
    assert main(["floors", "solve", "--family", "paper-10", "--dir", str(tmp_path / "gt"),
                 "--manifest", str(man), "--quiet"]) == 0
    assert "3 ground truths" in capsys.readouterr().out
    floor = tmp_path / "f.yaml"
    assert main(["floors", "generate", "--family", "paper-10", "--seed", str(seeds[1]),
                 "--out", str(floor)]) == 0
    capsys.readouterr()
    assert main(["ground-truth", "--floor", str(floor), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads((tmp_path / "gt/paper-10/ground_truth" / f"{seeds[1]}.json").read_text())
    assert written == printed
    assert printed["floor"] == {"family": "paper-10", "seed": seeds[1],
                                "hash": dict(load_manifest()["families"]["paper-10"]
                                             ["test_floors"])[seeds[1]]}
    # the table over them: one row per floor, certified or with its gap
    out = tmp_path / "gt.csv"
    assert main(["floors", "ground-truths", "--dir", str(tmp_path / "gt"), "--family",
                 "paper-10", "--manifest", str(man), "--out", str(out)]) == 0
    assert "paper-10: optimum certified on" in capsys.readouterr().out
    t = pd.read_csv(out)
    assert t["seed"].tolist() == seeds and t["family"].eq("paper-10").all()
    assert (t["upper_bound"] >= t["discounted_return"] - 1e-12).all()
    assert ((t["gap"] == 0) == t["certified"]).all()


def test_the_table_refuses_another_floor_and_a_missing_one(tmp_path, capsys):
    man, seeds = _manifest(tmp_path, k=2)
    assert main(["floors", "solve", "--family", "paper-10", "--dir", str(tmp_path),
                 "--manifest", str(man), "--quiet"]) == 0
    f = tmp_path / "paper-10/ground_truth" / f"{seeds[0]}.json"
    gt = json.loads(f.read_text())
    gt["floor"]["hash"] = "0" * 64  # a floor of another generator
    f.write_text(json.dumps(gt))
    args = ["floors", "ground-truths", "--dir", str(tmp_path), "--family", "paper-10",
            "--manifest", str(man), "--out", str(tmp_path / "t.csv")]
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not the manifest's" in err and str(f) in err
    f.unlink()
    assert main(args) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "t.csv").exists()


def test_ground_truth_states_where_its_budget_stopped_it(tmp_path, capsys):
    floor = tmp_path / "f.yaml"
    assert main(["floors", "generate", "--family", "paper-10", "--seed", "1000",
                 "--out", str(floor)]) == 0  # a floor the branch and bound must search
    assert main(["ground-truth", "--floor", str(floor), "--node-budget", "5"]) == 0
    out = capsys.readouterr().out
    assert "not certified: stopped by the node budget 5" in out and "gap to the upper bound" in out
    assert main(["ground-truth", "--floor", str(floor), "--json", "--node-budget", "5"]) == 0
    o = json.loads(capsys.readouterr().out)["optimum"]
    assert not o["certified"] and o["stopped"] == "node budget 5" and o["gap"] > 0
    assert main(["ground-truth", "--floor", str(floor), "--json"]) == 0
    full = json.loads(capsys.readouterr().out)["optimum"]
    assert full["certified"] and "gap" not in full
    assert o["discounted_return"] <= full["discounted_return"] <= o["upper_bound"]


@pytest.mark.parametrize("flags", [["--time-budget", "-1"], ["--node-budget", "0"]])
def test_bad_budgets_are_one_line(flags, capsys):
    assert main(["ground-truth", "case1", *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--time-budget" in err


def test_the_committed_table_is_what_the_solver_gives_on_this_machine():
    # config/floors-test-ground-truth.csv: every family's 100 test floors; a result stopped by
    # the node budget is the same on every machine, so a few floors solved again match it
    from pathlib import Path

    from raddqn.agent.hyper import Hyper
    from raddqn.world.budgets import BATCH_NODE_BUDGET
    from raddqn.world.families import draw_floor, family_of, split_seeds
    from raddqn.world.ground_truth import ground_truth

    t = pd.read_csv(Path(__file__).parents[1] / "config" / "floors-test-ground-truth.csv")
    for fam, g in t.groupby("family"):
        assert g["seed"].tolist() == split_seeds(fam, "test")
    again = [t[t["family"] == "paper-10"].iloc[0],
             t[(t["family"] == "rooms-16") & ~t["certified"]].iloc[0]]
    for row in again:
        case = draw_floor(family_of(row["family"]), int(row["seed"]))[1]
        o = ground_truth(case, Hyper(max_moves=case.max_moves), BATCH_NODE_BUDGET,
                         None)["optimum"]
        assert (o["certified"], o["nodes"], o["method"]) == (row["certified"], row["nodes"],
                                                             row["method"])
        assert o["discounted_return"] == pytest.approx(row["discounted_return"], rel=1e-9)
        assert o["upper_bound"] == pytest.approx(row["upper_bound"], rel=1e-9)
