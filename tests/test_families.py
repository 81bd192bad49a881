"""Generated floor families (issue 24 part 3): floors drawn from a seed alone, the same on every
machine (committed hashes), every one valid and solvable within its move cap, disjoint and
deduplicated splits matching the committed manifest, and the ``raddqn floors`` commands."""

import json
import time
from pathlib import Path

import pytest
import yaml

from raddqn.cli.main import main
from raddqn.world.cases import load_catalogue
from raddqn.world.families import (
    Draws,
    FamilyError,
    draw_floor,
    floor_info,
    generate,
    load_families,
    load_manifest,
    make_manifest,
    split_seeds,
)
from raddqn.world.floors import fewest_moves, floor_from_dict, floor_hash, load_floor

REPO = Path(__file__).resolve().parents[1]
FAMILIES = load_families()

#: committed canonical hashes (raddqn.world.floors.floor_hash) of a few floors per family:
#: they must never change, on any machine or library version
HASHES = {
    ("paper-10", 0):
        "fa56d4c0fcaf1776bc26a0c28c53ad82191d6c98eda7e8bea80f75925337833e",
    ("paper-10", 1):
        "b802dcec7e013fcdcf3bb419c8dc4b6c6383a3062bcba7d256c3d94075c6faff",
    ("paper-10", 2 ** 64 - 1):
        "25f2dbadf081fbaa7fe9a6a886d6bc083ccb529f10c6b47edcc8594eb476b049",
    ("rooms-16", 0):
        "62284b3e4edb1fea085016dbefc2ae8d8a134b345a62b1d09308a6c26cc9e88d",
    ("rooms-16", 7):
        "2400da1cd8f7d4572aa3eee814c726b07dc851ca45283cbf4ad81daadb8f71f0",
    ("maze-24", 0):
        "70af923c068f1ebaa320a3d094e1e94899736bdaeac5e6131605e13e94fe8743",
    ("maze-24", 7):
        "194105cced7a4833dbae8fafd5129e2ffdc5f52f7aa3a04a216a8f278cfab798",
    ("hall-40", 0):
        "73fd14ebdc3d74167d8a909e40cdf965de4768d9b94979c0a99d0385be1e9bf9",
    ("hall-40", 7):
        "8033642d8712398def5056dbc5a3c3566dfbcc1636bd861cfdf91a32570b65d7",
}


def test_the_draws_are_pcg64_raw_outputs_made_integers():
    d = Draws(0)
    assert [d.below(10) for _ in range(8)] == [1, 7, 4, 3, 1, 4, 7, 7]  # committed
    assert Draws(12).shuffle(list(range(6))) == Draws(12).shuffle(list(range(6)))
    assert sorted(Draws(3).sample(range(20), 20)) == list(range(20))
    assert {Draws(s).between(2, 3) for s in range(40)} == {2, 3}


@pytest.mark.parametrize("key", sorted(HASHES))
def test_committed_hashes(key):
    family, seed = key
    assert floor_hash(floor_from_dict(generate(family, seed))) == HASHES[key]


def test_the_same_seed_gives_the_same_floor_and_another_seed_another():
    for name in FAMILIES:
        assert generate(name, 5) == generate(name, 5)
        assert floor_hash(floor_from_dict(generate(name, 5))) != \
            floor_hash(floor_from_dict(generate(name, 6)))


def test_the_families_are_the_four_of_the_issue():
    f = FAMILIES
    assert list(f) == ["paper-10", "rooms-16", "maze-24", "hall-40"]
    assert (f["paper-10"].width, f["paper-10"].count, f["paper-10"].wall_model) == (
        10, (2, 3), "none")
    assert f["paper-10"].max_moves == 30  # Table I's, on the paper's 10 x 10
    assert [(x.width, x.height, x.wall_model) for x in list(f.values())[1:]] == [
        (16, 16, "rooms"), (24, 24, "maze"), (40, 40, "pillars")]
    assert [x.max_moves for x in f.values()] == [30, 48, 72, 120]


@pytest.mark.parametrize("name", list(FAMILIES))
def test_every_floor_is_valid_and_solvable_within_its_cap(name):
    fam = FAMILIES[name]
    for seed in range(15):
        d = generate(name, seed)
        case = floor_from_dict(yaml.safe_load(yaml.safe_dump(d)))
        assert case.id == f"{name}-s{seed}" and case.shape == (fam.height, fam.width)
        assert case.max_moves == fam.max_moves
        assert fam.count[0] <= case.n_sources <= fam.count[1]
        assert fewest_moves(case) <= fam.max_moves + 1
        for s in case.sources:
            assert s.strength in fam.strengths
            for c in (case.start, case.exit):
                assert max(abs(s.pos[0] - c[0]), abs(s.pos[1] - c[1])) >= fam.clearance
        assert (case.transmission is not None) == (fam.transmission is not None
                                                   and bool(case.walls))
        assert floor_info(case) == {"family": name, "seed": seed, "hash": floor_hash(case)}
        assert f"floor sha256 {floor_hash(case)}" in case.provenance
    if fam.wall_model == "none":
        assert not case.walls
    else:
        assert case.walls


def test_a_40_by_40_floor_in_well_under_a_second():
    t = time.perf_counter()
    generate("hall-40", 11)
    assert time.perf_counter() - t < 0.5


def test_a_rejected_draw_is_drawn_again_from_the_same_stream(tmp_path):
    table = yaml.safe_load((REPO / "config/floors.yaml").read_text())
    table["moves_per_side"] = 2  # a maze 24 x 24 is often longer than 48 moves
    p = tmp_path / "tight.yaml"
    p.write_text(yaml.safe_dump(table))
    fam = load_families(p)["maze-24"]
    runs = [draw_floor(fam, s)[2] for s in range(10)]
    assert any(r["draws"] > 1 for r in runs)
    assert all(r["draws"] == 1 + r["unreachable"] + r["too_far"] for r in runs)
    assert runs == [draw_floor(fam, s)[2] for s in range(10)]  # deterministic
    d, case, r = next(draw_floor(fam, s) for s in range(10) if runs[s]["draws"] > 1)
    assert fewest_moves(case) <= 49 and "rejected draws" in d["provenance"]


def _table(tmp_path, count, size=(6, 6), splits=((0, 2), (2, 5))):
    p = tmp_path / "f.yaml"
    p.write_text(yaml.safe_dump({"moves_per_side": 1, "families": {"open": {
        "title": "t", "size": list(size),
        "sources": {"count": list(count), "strengths": [1], "clearance": 0},
        "walls": {"model": "none"}, "placement": "paper-corners",
        "splits": {"train": list(splits[0]), "test": list(splits[1])}}}}))
    return load_families(p)


def test_a_family_no_draw_can_satisfy_is_an_error(tmp_path):
    # 32 sources leave 2 of the 34 cells besides S and E free: never a path from S to E
    fam = _table(tmp_path, (32, 32))["open"]
    with pytest.raises(FamilyError, match="no floor solvable within 6 moves in 1000 draws"):
        draw_floor(fam, 0)


def test_test_floors_are_deduplicated_against_train_catalogue_and_each_other(tmp_path):
    fams = _table(tmp_path, (0, 0))  # one floor only, whatever the seed
    m = make_manifest(fams, catalogue={})["families"]["open"]
    assert m["test_floors"] == [] and m["dropped"] == [
        {"seed": s, "duplicate_of": "train seed 0"} for s in (2, 3, 4)]
    fams = _table(tmp_path, (0, 0), splits=((5, 6), (0, 3)))
    case = floor_from_dict(generate(fams["open"], 9))
    m = make_manifest(fams, catalogue={"c": case})["families"]["open"]
    assert m["dropped"] == [{"seed": s, "duplicate_of": "catalogue case c"} for s in (0, 1, 2)]
    fams = _table(tmp_path, (1, 1), size=(3, 3), splits=((0, 1), (1, 40)))
    m = make_manifest(fams, catalogue={})["families"]["open"]
    # 3 x 3 with one source off S and E: 7 floors at most (one the train floor)
    assert 1 <= len(m["test_floors"]) <= 6
    assert any(d["duplicate_of"].startswith("test seed") for d in m["dropped"])


@pytest.mark.parametrize("edit, where", [
    (lambda t: t["families"]["rooms-16"].update(colour=1), "families.rooms-16.colour: unknown"),
    (lambda t: t["families"]["rooms-16"]["walls"].update(model="caves"),
     "families.rooms-16.walls.model: expected one of none, rooms, maze, pillars"),
    (lambda t: t["families"]["maze-24"]["walls"].pop("corridor"),
     "families.maze-24.walls.corridor: missing"),
    (lambda t: t["families"]["hall-40"]["splits"].update(test=[500, 600]),
     "families.hall-40.splits: the train seeds [0, 1000] and the test seeds [500, 600] overlap"),
    (lambda t: t["families"]["paper-10"]["sources"].update(count=[3, 2]),
     "families.paper-10.sources.count: the fewest, 3, exceeds the most, 2"),
    (lambda t: t["families"]["paper-10"]["sources"].update(strengths=[0]),
     "families.paper-10.sources.strengths: expected a non-empty list of positive"),
    (lambda t: t.update(families={"Bad Name": t["families"]["paper-10"]}),
     "families.Bad Name: a family name is lower-case"),
])
def test_a_bad_family_table_is_one_line_naming_file_and_field(tmp_path, capsys, edit, where):
    table = yaml.safe_load((REPO / "config/floors.yaml").read_text())
    edit(table)
    p = tmp_path / "families.yaml"
    p.write_text(yaml.safe_dump(table))
    with pytest.raises(FamilyError, match=f"^{p}: " + where.replace("[", r"\[")
                       .replace("]", r"\]")):
        load_families(p)
    assert main(["floors", "list", "--families", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"raddqn: {p}: ")


# ------------------------------------------------------------------------------ splits --
MANIFEST = load_manifest()


def test_the_manifest_names_every_family_with_its_ranges():
    assert list(MANIFEST["families"]) == list(FAMILIES)
    for name, fam in FAMILIES.items():
        e = MANIFEST["families"][name]
        assert e["train"] == [fam.train.start, fam.train.stop]
        assert e["test"] == [fam.test.start, fam.test.stop]
        assert not set(fam.train) & set(fam.test)


@pytest.mark.parametrize("name", list(FAMILIES))
def test_the_test_split_is_deduplicated_and_matches_its_hashes(name):
    fam = FAMILIES[name]
    e = MANIFEST["families"][name]
    seeds = split_seeds(name, "test")
    assert seeds == [s for s, _ in e["test_floors"]] and set(seeds) <= set(fam.test)
    hashes = [h for _, h in e["test_floors"]]
    assert len(set(hashes)) == len(hashes)  # no floor twice
    assert not set(hashes) & {floor_hash(c) for c in load_catalogue().values()}
    assert sorted(seeds + [d["seed"] for d in e["dropped"]]) == list(fam.test)
    for s, h in e["test_floors"][:5]:  # all of them: test_the_manifest_is_the_one_computed
        assert floor_hash(draw_floor(fam, s)[1]) == h
    assert split_seeds(name, "train") == list(fam.train)


@pytest.mark.slow
def test_the_manifest_is_the_one_computed():
    """Every train and test floor drawn again (about a minute)."""
    assert make_manifest() == MANIFEST


def test_an_unknown_split_or_stale_manifest_is_an_error():
    with pytest.raises(FamilyError, match="expected train or test"):
        split_seeds("rooms-16", "validation")
    stale = json.loads(json.dumps(MANIFEST))
    stale["families"]["rooms-16"]["test"] = [1000, 1050]
    with pytest.raises(FamilyError, match="write it again with raddqn floors manifest"):
        split_seeds("rooms-16", "test", manifest=stale)


# ---------------------------------------------------------------------------- commands --
def test_floors_list(capsys):
    assert main(["floors", "list"]) == 0
    assert capsys.readouterr().out.splitlines() == list(FAMILIES)


def test_floors_generate_writes_a_floor_file(tmp_path, capsys):
    out = tmp_path / "r.yaml"
    assert main(["floors", "generate", "--family", "rooms-16", "--seed", "7",
                 "--out", str(out)]) == 0
    case = load_floor(out)
    assert floor_hash(case) == HASHES[("rooms-16", 7)] and case.id == "rooms-16-s7"
    assert main(["floors", "generate", "--family", "rooms-16", "--seed", "7"]) == 0
    assert capsys.readouterr().out == out.read_text()
    assert yaml.safe_load(out.read_text()) == generate("rooms-16", 7)


def test_floors_show_prints_the_floor_and_draws_it(tmp_path, capsys):
    png = tmp_path / "p.png"
    assert main(["floors", "show", "paper-10", "1", "--png", str(png)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("paper-10-s1: ") and " S " in out and out.count("E") >= 1
    assert HASHES[("paper-10", 1)] in out and "Dijkstra path: exposure" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["floors", "show", "maze-24", "3"]) == 0
    assert " X " in capsys.readouterr().out


def test_floors_split(capsys):
    assert main(["floors", "split", "paper"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == ["case1", "case2", "case3", "case4", "case5",
                                              "v1", "v2", "v3"]
    assert main(["floors", "split", "hall-40", "test"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split() for ln in lines] == [[str(s), h] for s, h in
                                           MANIFEST["families"]["hall-40"]["test_floors"]]
    assert main(["floors", "split", "hall-40"]) == 2


@pytest.mark.parametrize("argv", [
    ["floors", "generate", "--family", "rooms-99", "--seed", "1"],
    ["floors", "show", "rooms-99", "1"],
    ["floors", "split", "rooms-99", "test"],
    ["floors", "generate", "--family", "rooms-16", "--seed", "-1"],
])
def test_a_bad_family_or_seed_is_one_line_and_exit_2(capsys, argv, tmp_path):
    assert main([*argv, *(["--out", str(tmp_path / "x.yaml")] if "generate" in argv
                          else [])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("raddqn: ")
    if "rooms-99" in argv:
        assert "unknown family 'rooms-99' (known: paper-10, rooms-16, maze-24, hall-40)" in err
    assert not (tmp_path / "x.yaml").exists()
