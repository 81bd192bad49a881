"""A new floor each episode (family runs) and the move budget, with both training steps."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from raddqn.agent import run_files as rio
from raddqn.agent.episode_floors import EpisodeFloors, family_floor
from raddqn.agent.hyper import LOG_COLUMN, Hyper, RunSpec
from raddqn.agent.runner import train_runs
from raddqn.agent.train import Trainer
from raddqn.world.cases import get_case
from raddqn.world.core import ACTIONS
from raddqn.world.families import split_seeds
from test_fused import _steps_agree

C = LOG_COLUMN
BOTH_STEPS = pytest.mark.parametrize("step", ["fused", "reference"])
#: paper-10: 10 x 10 floors of 2 or 3 sources, move cap 30 (the default); a small memory
FAM = Hyper(episodes=40, observation="planes", replay_size=200, sync_every=90)
FSPEC = RunSpec.on_family("paper-10", "restricted", "improvised", 3007)


def _same(a, b):
    assert a.moves == b.moves
    assert np.array_equal(a.logs, b.logs, equal_nan=True)
    assert np.array_equal(a.codes, b.codes)
    assert (a.floors is None) == (b.floors is None)
    if a.floors is not None:
        assert np.array_equal(a.floors, b.floors)
    for k in a.params:
        assert torch.equal(a.params[k], b.params[k]), k


def _episodes(res):
    """Each logged episode's cells entered (flat indices)."""
    off = np.concatenate([[0], np.cumsum(res.logs[:, C["steps"]].astype(int))])
    cells = res.codes // 4
    return [cells[off[e]:off[e + 1]] for e in range(len(res.logs))]


def _played_on_its_floor(res):
    """Every episode walked its own floor: its first cell is a neighbour of that floor's S,
    each next cell a neighbour of the last, none a wall or a source of that floor, and a won
    episode ends on that floor's E (a lost one not)."""
    n_checked_exits = 0
    for e, cells in enumerate(_episodes(res)):
        case = family_floor("paper-10", int(res.floors[e]))
        blocked = case.passable().ravel()
        path = [case.cell(case.start), *cells.tolist()]
        for a, b in zip(path, path[1:], strict=False):
            (ax, ay), (bx, by) = divmod(a, case.width)[::-1], divmod(b, case.width)[::-1]
            assert (bx - ax, by - ay) in [tuple(m) for m in ACTIONS]
            assert blocked[b], (e, b)
        won = bool(res.logs[e, C["win"]])
        assert (path[-1] == case.cell(case.exit)) == won
        n_checked_exits += won
    return n_checked_exits


@BOTH_STEPS
def test_a_family_run_plays_a_new_floor_each_episode_from_its_own_stream(step):
    res = train_runs([FSPEC], FAM, step=step)[0]
    stream = EpisodeFloors("paper-10", "train", FSPEC.seed)
    assert res.floors.tolist() == [stream.next() for _ in range(FAM.episodes)]
    assert len(set(res.floors.tolist())) > 30  # distinct floors, of the train split
    assert set(res.floors.tolist()) <= set(split_seeds("paper-10", "train"))
    assert res.case == family_floor("paper-10", int(res.floors[0]))
    # the floors' own S and E differ between episodes, and each episode walked its own floor
    assert len({family_floor("paper-10", int(k)).sources for k in res.floors}) > 30
    assert _played_on_its_floor(res) > 0


def test_the_floor_sequence_depends_on_the_seed_alone():
    a = EpisodeFloors("paper-10", "train", 5)
    b = EpisodeFloors("paper-10", "train", 5)
    c = EpisodeFloors("paper-10", "train", 6)
    seq = [a.next() for _ in range(50)]
    assert seq == [b.next() for _ in range(50)] != [c.next() for _ in range(50)]
    test = EpisodeFloors("paper-10", "test", 5)
    assert {test.next() for _ in range(50)} <= set(split_seeds("paper-10", "test"))
    # a run's torch streams are those of a run on one case: its first moves' random draws
    # (the network's init included) do not depend on the floor stream
    fam = Trainer([FSPEC], FAM)
    one = Trainer([RunSpec(fam.cases[0], FSPEC.exploration, FSPEC.sync, FSPEC.seed)], FAM)
    for t_a, t_b in zip(fam.online_params, one.online_params, strict=True):
        assert torch.equal(t_a, t_b)
    for _ in range(10):  # the first episode on the same floor: the same moves
        fam.tick()
        one.tick()
    assert torch.equal(fam._code_buf[:10], one._code_buf[:10])


@BOTH_STEPS
def test_a_family_run_does_not_depend_on_its_batch(step):
    alone = train_runs([FSPEC], FAM, step=step)[0]
    others = [RunSpec("case1", "vanilla", "vanilla", 1),
              RunSpec.on_family("paper-10", "partial", "vanilla", 2),
              RunSpec("case3", "restricted", "improvised", 3007)]
    batch = train_runs([others[0], FSPEC, others[1], others[2]], FAM, step=step)
    _same(alone, batch[1])
    _same(batch[2], train_runs([others[1]], FAM, step=step)[0])
    _same(batch[0], train_runs([others[0]], FAM, step=step)[0])
    assert batch[0].floors is None
    syncs = [C[k] for k in ("sync_fast", "sync_slow", "sync_regular")]
    assert alone.logs[:, syncs].sum() > 0 and alone.logs[:, C["n_converted"]].sum() > 0


def test_with_a_frozen_network_the_steps_agree_on_family_runs():
    """lr = 0: no rounding can tip a decision, so the two steps make the same moves on the same
    floors, hundreds of ticks, episode ends and floor changes within the fused step's chunks."""
    h = Hyper(episodes=80, lr=0.0, observation="planes", replay_size=200, sync_every=90)
    specs = [FSPEC, RunSpec.on_family("paper-10", "partial", "vanilla", 2111),
             RunSpec("case1", "vanilla", "improvised", 5)]
    ref, fus, _ = _steps_agree(specs, h)  # the same moves and logs in both steps
    for r in range(len(specs)):
        a, b = ref.results[r], fus.results[r]
        assert a.moves == b.moves > 500
        if specs[r].family is not None:
            assert np.array_equal(a.floors, b.floors)
            _played_on_its_floor(a)  # every move on its episode's floor
    assert ref.results[2].floors is None


@BOTH_STEPS
@pytest.mark.parametrize("spec", [RunSpec("case1", "partial", "improvised", 7), FSPEC],
                         ids=["case", "family"])
def test_a_move_budget_stops_a_run_after_exactly_that_many_moves(step, spec):
    """Mid-chunk and mid-episode: the run keeps the episodes it completed, each as the run
    without a budget logged it, and every move it made."""
    h = Hyper(episodes=200, observation="planes", replay_size=200, sync_every=90)
    budget = 5 * 128 + 37
    got = train_runs([spec], dataclasses.replace(h, move_budget=budget), step=step)[0]
    ref = train_runs([spec], dataclasses.replace(h, move_budget=1500), step=step)[0]
    assert got.status == "complete" and got.moves == budget == len(got.codes)
    n = len(got.logs)
    done = int(got.logs[:, C["steps"]].sum())
    assert 0 < done <= budget and 0 < n < h.episodes
    assert np.array_equal(ref.logs[:n], got.logs) and np.array_equal(ref.codes[:budget], got.codes)
    # the partial episode was dropped: the longer run's next episode ends past the budget
    assert ref.logs[:n + 1, C["steps"]].sum() > budget or done == budget
    assert ref.moves == 1500 == len(ref.codes)
    if spec.family is not None:
        assert len(got.floors) == n and np.array_equal(got.floors, ref.floors[:n])
    # epsilon fell per episode by 1 / episodes, as without a budget
    assert np.allclose(np.diff(got.logs[:, C["epsilon"]]), -1 / h.episodes)


@BOTH_STEPS
def test_a_budget_run_resumes_from_its_checkpoints_to_the_same_numbers(tmp_path, monkeypatch,
                                                                        step):
    h = Hyper(episodes=500, observation="planes", replay_size=200, sync_every=90,
              move_budget=1500)
    specs = [FSPEC, RunSpec("case1", "restricted", "vanilla", 3)]
    ref = train_runs(specs, h, step=step)
    dirs = [tmp_path / s.name for s in specs]
    real, saved = rio.save_checkpoint, []

    class Kill(Exception):
        pass

    def save_then_kill(d, st):
        real(d, st)
        saved.append(int(st["scalars"][0]))
        if len(saved) == 2 * len(specs):  # the second round: killed after it
            raise Kill

    monkeypatch.setattr(rio, "save_checkpoint", save_then_kill)
    with pytest.raises(Kill):
        train_runs(specs, h, out_dirs=dirs, checkpoint_every=15, step=step)
    monkeypatch.setattr(rio, "save_checkpoint", real)
    st = rio.load_checkpoint(dirs[0])
    assert 0 < int(st["scalars"][0]) < h.move_budget and "floors" in st
    assert "floors" not in rio.load_checkpoint(dirs[1])
    resumed = train_runs(specs, h, out_dirs=dirs, checkpoint_every=15, step=step)
    for a, b in zip(ref, resumed, strict=True):
        _same(a, b)
        assert a.moves == h.move_budget
    info = json.loads((dirs[0] / "run.json").read_text())
    assert info["moves"] == 1500 and info["family"] == "paper-10" and info["split"] == "train"
    assert info["hyper"]["move_budget"] == 1500
    npz = np.load(dirs[0] / "trajectories.npz")
    assert np.array_equal(npz["floors"], ref[0].floors)
    assert "family" not in json.loads((dirs[1] / "run.json").read_text())


def test_bad_budgets_and_family_settings_raise_one_clear_error():
    for bad in (-1, 2.5, True, "10"):
        with pytest.raises(ValueError, match="move_budget"):
            Hyper(move_budget=bad)
    assert Hyper(move_budget=0).to_dict() == Hyper().to_dict()  # left out at its default
    assert "move_budget" not in Hyper().to_dict()
    with pytest.raises(ValueError, match="observation='planes'"):
        Trainer([FSPEC], Hyper(episodes=5))
    with pytest.raises(ValueError, match="observation='planes'"):
        train_runs([FSPEC], Hyper(episodes=5))
    with pytest.raises(ValueError, match="max_moves 48"):
        Trainer([RunSpec.on_family("rooms-16", "vanilla", "vanilla", 1)],
                Hyper(episodes=5, observation="planes"))
    with pytest.raises(ValueError, match="unknown family"):
        Trainer([RunSpec.on_family("no-such", "vanilla", "vanilla", 1)],
                Hyper(episodes=5, observation="planes"))
    with pytest.raises(ValueError, match="not both"):
        RunSpec("case1", "vanilla", "vanilla", 1, family="paper-10")
    with pytest.raises(ValueError, match="split"):
        RunSpec.on_family("paper-10", "vanilla", "vanilla", 1, split="validation")
    with pytest.raises(ValueError, match="needs a family"):
        RunSpec("case1", "vanilla", "vanilla", 1, split="test")
    with pytest.raises(ValueError, match="needs a case"):
        RunSpec(None, "vanilla", "vanilla", 1)
    assert RunSpec.on_family("paper-10", "vanilla", "vanilla", 1).name == \
        "paper-10/vanilla-vanilla/seed1"
    assert RunSpec.on_family("paper-10", "vanilla", "vanilla", 1, split="test").case_id == \
        "paper-10-test"


def test_a_lane_changes_floor_in_place():
    """GridBatch.set_floors copies a floor's tables into a lane in place: the tensors stay
    the same objects (the fused step's pointers stay valid), the other lanes keep theirs."""
    from raddqn.world.core import GridBatch

    a, b = family_floor("paper-10", 1), family_floor("paper-10", 2)
    env = GridBatch([a, a], observation="planes")
    before = {n: getattr(env, n) for n in GridBatch.FLOOR_TABLES}
    lane1 = [t.clone() for t in env.floor_tables(1)]
    env.set_floor(0, b)
    env.reset()
    fresh = GridBatch([b], observation="planes")
    for n, t in zip(GridBatch.FLOOR_TABLES, fresh.floor_tables(0), strict=True):
        assert getattr(env, n) is before[n]
        assert torch.equal(getattr(env, n)[0], t), n
    for t, u in zip(env.floor_tables(1), lane1, strict=True):
        assert torch.equal(t, u)
    assert torch.equal(env.observe()[0], fresh.observe()[0]) and env.cases[0] is b
    with pytest.raises(ValueError, match="10 x 10"):
        env.set_floor(0, family_floor("rooms-16", 1))
    with pytest.raises(ValueError, match="sources"):
        GridBatch([get_case("case1")]).set_floor(0, get_case("case3"))
