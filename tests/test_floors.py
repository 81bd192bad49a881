"""Floor files (issue 24 part 2): validation, one line per problem, the commands that read
them, and training on a floor with walls (both steps) without ever entering a wall."""

from pathlib import Path

import gymnasium as gym
import pytest
import yaml

import raddqn  # noqa: F401  (registers RadGrid-v0)
from raddqn.agent.fused import fused_step_problem
from raddqn.agent.hyper import LOG_COLUMN, Hyper, RunSpec
from raddqn.agent.runner import train_runs
from raddqn.cli.main import main
from raddqn.world.floors import FloorError, fewest_moves, floor_from_dict, load_floor

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples/floor-walls.yaml"


def base(**kw):
    d = {"title": "t", "grid_size": 6, "start": [0, 5], "exit": [5, 0],
         "sources": [{"name": "a", "pos": [2, 2], "strength": 1.0}],
         "walls": [[3, 3], [3, 4]]}
    d.update(kw)
    return d


def problems(d):
    with pytest.raises(FloorError) as e:
        floor_from_dict(d, "f", "F.yaml")
    for line in e.value.problems:
        assert line.startswith("F.yaml: ") and "\n" not in line
    return e.value.problems


def test_a_good_floor():
    c = floor_from_dict(base(), "f", "F.yaml")
    assert c.walls == {(3, 3), (3, 4)} and c.shape == (6, 6) and c.transmission is None
    assert fewest_moves(c) == 5


def test_the_example_floor_loads():
    c = load_floor(EXAMPLE)
    assert c.id == "floor-walls" and (c.width, c.height) == (12, 10)
    assert c.max_moves == 40 and c.transmission == 0.1 and len(c.walls) == 9


@pytest.mark.parametrize("change, field, reason", [
    ({"sources": [{"name": "a", "pos": [3, 3], "strength": 1.0}]}, "sources[0].pos",
     "is a wall"),
    ({"walls": [[0, 5]]}, "walls[0]", "start"),
    ({"walls": [[5, 0]]}, "walls[0]", "exit"),
    ({"sources": [{"name": "a", "pos": [0, 5], "strength": 1.0}]}, "sources[0].pos",
     "already taken by the start S"),
    ({"sources": [{"name": "a", "pos": [5, 0], "strength": 1.0}]}, "sources[0].pos",
     "already taken by the exit E"),
    ({"walls": [[6, 1]]}, "walls[0]", "outside the 6 x 6 grid"),
    ({"start": [0, -1]}, "start", "outside"),
    ({"sources": [{"name": "a", "pos": [2, 9], "strength": 1.0}]}, "sources[0].pos", "outside"),
    ({"colour": "red"}, "colour", "unknown key"),
    ({"shielding": {"transmission": 0.1, "depth": 2}}, "shielding.depth", "unknown key"),
    ({"sources": [{"name": "a", "pos": [2, 2], "strength": 1.0, "x": 1}]}, "sources[0].x",
     "unknown key"),
    ({"sources": [{"name": "a", "pos": [2, 2], "strength": 0}]}, "sources[0].strength",
     "positive"),
    ({"sources": [{"name": "a", "pos": [2, 2], "strength": -2.5}]}, "sources[0].strength",
     "positive"),
    ({"shielding": {"transmission": 1.5}}, "shielding.transmission", "[0, 1]"),
    ({"size": [6, 7]}, "size", "disagrees with grid_size 6"),
    ({"max_moves": -1}, "max_moves", "integer >= 0"),
])
def test_each_problem_is_one_line_naming_the_field(change, field, reason):
    lines = problems(base(**change))
    assert any(ln.startswith(f"F.yaml: {field}: ") and reason in ln for ln in lines), lines


def test_every_problem_is_reported_not_only_the_first():
    lines = problems(base(colour="red", walls=[[0, 5], [9, 9]],
                          sources=[{"name": "a", "pos": [2, 2], "strength": -1}]))
    assert len(lines) == 4


def test_an_exit_walled_off_is_unreachable():
    lines = problems(base(walls=[[4, 0], [4, 1], [5, 1]]))
    assert lines == ["F.yaml: walls: the exit [5, 0] cannot be reached from the start [0, 5]: "
                     "walls and sources close it off"]


def test_an_exit_beyond_the_move_cap():
    # S (0, 5) to E (5, 0) takes 5 diagonal moves; a cap of 3 allows 4 moves
    assert problems(base(max_moves=3)) == [
        "F.yaml: max_moves: the exit [5, 0] is 5 moves from the start [0, 5], more than the 4 "
        "an episode allows (max_moves 3)"]
    floor_from_dict(base(max_moves=4), "f", "F.yaml")  # 5 moves allowed: fine


def test_a_missing_key_and_a_bad_file(tmp_path):
    d = base()
    del d["exit"]
    assert problems(d) == ["F.yaml: exit: missing required key"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("title: [unclosed\n")
    with pytest.raises(FloorError, match="bad.yaml: file: not valid YAML"):
        load_floor(bad)


# -- the commands --------------------------------------------------------------------------

def test_the_cli_prints_each_problem_and_writes_nothing(tmp_path, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(base(colour="red", sources=[
        {"name": "a", "pos": [3, 3], "strength": 1.0}])))
    out = tmp_path / "run"
    for argv in (["train", "--floor", str(f), "--exploration", "vanilla", "--sync", "vanilla",
                  "--seed", "1", "--out", str(out), "--episodes", "2"],
                 ["ground-truth", "--floor", str(f)], ["show", "--floor", str(f)],
                 ["train-batch", "--floor", str(f), "--out", str(out), "--episodes", "2"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.splitlines()
        assert err == [f"raddqn: {f}: colour: unknown key (allowed: exit, grid_size, id, "
                       "max_moves, provenance, shielding, size, sources, start, title, walls)",
                       f"raddqn: {f}: sources[0].pos: [3, 3] is a wall: a source may not be "
                       "on a wall"]
    assert not out.exists()


def test_case_and_floor_exclude_each_other(capsys):
    assert main(["ground-truth", "case1", "--floor", str(EXAMPLE)]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["ground-truth"]) == 2
    assert "give CASE or --floor FILE" in capsys.readouterr().err


def test_ground_truth_and_show_of_a_floor(capsys):
    assert main(["ground-truth", "--floor", str(EXAMPLE), "--json"]) == 0
    import json
    gt = json.loads(capsys.readouterr().out)
    walls = {tuple(w) for w in load_floor(EXAMPLE).walls}
    assert gt["case"] == "floor-walls" and gt["objective"]["max_moves"] == 40
    assert not any(tuple(c) in walls for c in gt["dijkstra"]["path"] + gt["optimum"]["path"])
    assert [6, 7] in gt["dijkstra"]["path"]  # the door in the wall x = 6
    assert main(["show", "--floor", str(EXAMPLE)]) == 0
    text = capsys.readouterr().out
    assert "grid 12 x 10" in text and "9 wall cells (X), shielding: transmission 0.1" in text


def test_the_environment_plays_a_floor_file():
    env = gym.make("RadGrid-v0", floor=str(EXAMPLE), render_mode="ansi")
    obs, info = env.reset(seed=0)
    assert obs.shape == ((2 + 2) * 12 * 10,)
    assert env.unwrapped.core.max_moves == 40
    assert "X" in env.render()


# -- training on a floor with walls ------------------------------------------------------

def _cells(result):
    return (result.codes // 4).tolist()


@pytest.mark.parametrize("step", ["reference", "fused"])
def test_training_on_a_walled_floor_never_enters_a_wall(step):
    case = load_floor(EXAMPLE)
    h = Hyper(episodes=6, max_moves=case.max_moves)
    if step == "fused" and fused_step_problem(h, "cpu") is not None:
        pytest.skip(fused_step_problem(h, "cpu"))
    specs = [RunSpec(case, "restricted", "improvised", 3), RunSpec(case, "vanilla", "vanilla", 4)]
    results = train_runs(specs, h, step=step)
    wall_cells = {case.cell(w) for w in case.walls} | {case.cell(s.pos) for s in case.sources}
    for r in results:
        assert r.status == "complete" and r.moves > 0 and len(r.logs) == 6
        cells = _cells(r)
        assert not wall_cells & set(cells)
        # every move is one of the 8 steps from the cell before; each episode starts on S
        steps = r.logs[:, LOG_COLUMN["steps"]].astype(int)
        assert steps.sum() == len(cells)
        at = 0
        for n in steps:
            prev = case.cell(case.start)
            for c in cells[at:at + n]:
                py, px = divmod(prev, case.width)
                y, x = divmod(c, case.width)
                assert max(abs(x - px), abs(y - py)) == 1
                prev = c
            at += n


def test_raddqn_train_on_a_floor_file(tmp_path, capsys):
    import json

    from raddqn.agent.greedy import recompute_greedy

    out = tmp_path / "run"
    argv = ["train", "--floor", str(EXAMPLE), "--exploration", "restricted", "--sync",
            "vanilla", "--seed", "5", "--out", str(out), "--episodes", "3", "--quiet",
            "--step", "reference"]
    assert main(argv + ["--set", "max_moves=50"]) == 2
    assert "max_moves 50: the floor fixes max_moves 40" in capsys.readouterr().err
    assert not out.exists()
    assert main(argv) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["hyper"]["max_moves"] == 40
    assert info["case"]["walls"][0] == [6, 0] and info["case"]["size"] == [12, 10]
    g = json.loads((out / "greedy.json").read_text())
    assert recompute_greedy(out) == g  # the run's floor is read back from run.json


@pytest.mark.parametrize("step", ["reference", "fused"])
@pytest.mark.parametrize("family, seed", [("rooms-16", 8), ("maze-24", 2)])
def test_raddqn_train_on_a_generated_16_and_24_floor_file(family, seed, step, tmp_path):
    import json

    from raddqn.cli.floors import floor_yaml
    from raddqn.world.families import draw_floor, family_of

    if step == "fused" and fused_step_problem(Hyper(), "cpu") is not None:
        pytest.skip(fused_step_problem(Hyper(), "cpu"))
    floor = tmp_path / "floor.yaml"
    floor.write_text(floor_yaml(draw_floor(family_of(family), seed)[0]))
    case = load_floor(floor)
    out = tmp_path / "run"
    assert main(["train", "--floor", str(floor), "--exploration", "partial", "--sync",
                 "improvised", "--seed", "1", "--out", str(out), "--episodes", "3", "--quiet",
                 "--step", step]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["hyper"]["max_moves"] == case.max_moves == 3 * case.width
    assert info["case"]["grid_size"] == case.width and info["step"] == step
    assert info["status"] == "complete" and info["episodes"] == 3
    assert info["case"]["walls"] == [list(w) for w in sorted(case.walls)]
    assert (out / "greedy.json").exists()
