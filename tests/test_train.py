"""The trainer and the runner: reproducibility, independence, resume, failures, outputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from raddqn.agent import run_files as rio
from raddqn.agent.greedy import greedy_path
from raddqn.agent.hyper import LOG_COLUMN, VARIANTS, Hyper, RunSpec
from raddqn.agent.runner import train_runs
from raddqn.agent.sync import improvised_gates
from raddqn.agent.train import Trainer
from raddqn.world.cases import get_case

#: the guarantees below hold for both training steps (raddqn.agent.fused; tests/test_fused.py)
BOTH_STEPS = pytest.mark.parametrize("step", ["fused", "reference"])


def test_trainer_keeps_algorithm_2_gates_current_between_episode_ends():
    """The trainer computes Algorithm 2's episode-level half only when an episode ends (and
    after lanes change); at every tick it must equal the half computed from the state then."""
    tr = Trainer([RunSpec("case1", "partial", "improvised", 3), RunSpec("case1", "vanilla",
                  "improvised", 4), RunSpec("case1", "restricted", "vanilla", 5)],
                 Hyper(episodes=150))
    checked = fast_seen = slow_seen = 0
    while not tr.finished:
        tr.tick()
        if tr.finished:
            break
        if not tr.any_improv:  # the improvised runs have finished
            assert tr.sync_F is None
            continue
        F, fast_ok, slow_ok, _ = improvised_gates(
            tr.improv, tr.ep, tr.entries, tr.wins, tr.rwf, tr.rwf_new_max, tr.win_steps,
            tr.steps_hist, tr.steps_total, tr.sync_freq, tr.h)
        assert torch.equal(F, tr.sync_F) and torch.equal(fast_ok, tr.fast_ok)
        assert torch.equal(slow_ok, tr.slow_ok)
        checked += 1
        fast_seen += int(fast_ok.any())
        slow_seen += int(slow_ok.any())
    assert checked > 3000 and fast_seen > 100 and slow_seen > 1000  # both gates opened


# ------------------------------------------------------------------- whole-run behaviour --
SMALL = Hyper(episodes=60)


def _same(a, b):
    assert a.moves == b.moves
    assert np.array_equal(a.logs, b.logs, equal_nan=True)
    assert np.array_equal(a.codes, b.codes)
    for k in a.params:
        assert torch.equal(a.params[k], b.params[k]), k


@BOTH_STEPS
def test_same_seed_twice_is_identical_and_other_seed_differs(step):
    s = RunSpec("case1", "partial", "improvised", 7)
    a, b = train_runs([s], SMALL, step=step)[0], train_runs([s], SMALL, step=step)[0]
    _same(a, b)
    c = train_runs([RunSpec("case1", "partial", "improvised", 8)], SMALL, step=step)[0]
    assert not np.array_equal(a.logs, c.logs)


@BOTH_STEPS
def test_a_run_does_not_depend_on_its_batch(step):
    target = RunSpec("case1", "restricted", "improvised", 3007)
    alone = train_runs([target], SMALL, step=step)[0]
    others = [RunSpec("case2", "vanilla", "vanilla", 1), RunSpec("case1", "partial", "vanilla", 2),
              RunSpec("case2", "restricted", "improvised", 3007)]
    batch = train_runs([others[0], target, others[1], others[2]], SMALL, step=step)
    _same(alone, batch[1])
    # and the other runs of the batch match their own solo runs too
    _same(batch[0], train_runs([others[0]], SMALL, step=step)[0])
    # the sync and exploration rules really ran: updates and conversions happened
    syncs = [LOG_COLUMN[k] for k in ("sync_fast", "sync_slow", "sync_regular")]
    assert alone.logs[:, syncs].sum() > 0 and alone.logs[:, LOG_COLUMN["n_converted"]].sum() > 0


def test_progress_callback_sees_every_finished_episode():
    """The progress callback (the CLI's bar) is called every 256 ticks and once when the batch
    ends, so its last view counts every episode (the bar used to stop short of its total)."""
    seen = []
    specs = [RunSpec("case1", "vanilla", "vanilla", 1), RunSpec("case1", "restricted", "vanilla", 2)]
    train_runs(specs, Hyper(episodes=30),
               progress=lambda tr: seen.append(sum(len(r.logs) for r in tr.results.values())))
    assert len(seen) >= 2 and seen[-1] == 60 and seen[0] < 60


#: every variant, and the two runs that once changed with their checkpoints on an AVX2 machine
#: (the fused step rounded a one-row tile otherwise than the others: issue 22)
CHECKPOINTED = [RunSpec("case2", e, s, 11) for e, s in VARIANTS] + [
    RunSpec("case1", "vanilla", "vanilla", 7)]


@pytest.fixture(scope="module")
def uninterrupted():
    """A step's in-memory runs of CHECKPOINTED (no files, no checkpoints), trained once per
    step and only when a test of that step asks (a machine without a compiler, where .ci/run
    runs the reference step's tests alone, never trains the fused step)."""
    trained = {}

    def runs(step):
        if step not in trained:
            trained[step] = train_runs(CHECKPOINTED, SMALL, step=step)
        return trained[step]
    return runs


class Kill(Exception):
    pass


@BOTH_STEPS
@pytest.mark.parametrize("every", [1, 7, 10, 20])
def test_a_run_does_not_depend_on_its_checkpoints(tmp_path, monkeypatch, uninterrupted, step,
                                                  every):
    """Writing checkpoints (every 1, 7, 10, 20 episodes) changes no number of any variant."""
    saved = []
    real = rio.save_checkpoint
    monkeypatch.setattr(rio, "save_checkpoint", lambda d, st: (saved.append(d), real(d, st)))
    dirs = [tmp_path / s.name for s in CHECKPOINTED]
    got = train_runs(CHECKPOINTED, SMALL, out_dirs=dirs, checkpoint_every=every, step=step)
    assert len(saved) >= 2 * len(CHECKPOINTED)  # checkpoints were written, round after round
    for a, b in zip(uninterrupted(step), got, strict=True):
        _same(a, b)


@BOTH_STEPS
@pytest.mark.parametrize("kill_at, lanes", [(10, None), (21, None), (24, 1), (50, None)],
                         ids=["before-improvised", "just-after", "between-runs", "late"])
def test_kill_and_resume_gives_identical_results(tmp_path, monkeypatch, uninterrupted, step,
                                                 kill_at, lanes):
    """Killed just after a checkpoint (before Algorithm 2's improvised rules may update, at
    episode 20, just after, between two runs' checkpoints of one round, late), resumed: logs,
    codes and parameters are those of the uninterrupted run."""
    specs = [CHECKPOINTED[i] for i in (3, 1, 6)]  # partial/improvised, vanilla/improvised, 7
    ref = [uninterrupted(step)[i] for i in (3, 1, 6)]
    dirs = [tmp_path / s.name for s in specs]
    real, round_ = rio.save_checkpoint, []

    def save_then_kill(d, st):  # the real save, then a kill once this round reached kill_at
        real(d, st)
        round_.append(int(st["ep"]))
        n = len(round_) % len(specs) or len(specs)
        if n == (lanes or len(specs)) and min(round_[-n:]) >= kill_at:
            raise Kill

    monkeypatch.setattr(rio, "save_checkpoint", save_then_kill)
    with pytest.raises(Kill):
        train_runs(specs, SMALL, out_dirs=dirs, checkpoint_every=1, step=step)
    monkeypatch.setattr(rio, "save_checkpoint", real)
    assert not any((d / "run.json").exists() for d in dirs)
    at = [int(rio.load_checkpoint(d)["ep"]) for d in dirs]
    assert kill_at <= at[0] < kill_at + 10  # the kill fell where it was meant to
    if kill_at < SMALL.improv_min_episodes:
        assert max(at) <= SMALL.improv_min_episodes
    if lanes:  # the first run was saved a round later than the others: two resume ticks
        assert at[0] > at[1]
    resumed = train_runs(specs, SMALL, out_dirs=dirs, checkpoint_every=1, step=step)
    for a, b in zip(ref, resumed, strict=True):
        _same(a, b)
    assert not any((d / rio.CHECKPOINT).exists() for d in dirs)  # removed once complete
    df = rio.load_episodes(dirs[0])
    assert len(df) == 60 and list(df.columns) == list(rio.EPISODE_COLUMNS)


def test_a_stale_checkpoint_of_another_configuration_is_ignored(tmp_path):
    spec = RunSpec("case1", "vanilla", "vanilla", 5)
    d = tmp_path / "r"
    # a checkpoint of another run (other seed) in the directory: training must start fresh
    other = Trainer([RunSpec("case1", "vanilla", "vanilla", 6)], Hyper(episodes=40))
    st = other.lane_state(0)
    st["identity"] = "something else"
    rio.save_checkpoint(d, st)
    got = train_runs([spec], Hyper(episodes=40), out_dirs=[d])[0]
    _same(got, train_runs([spec], Hyper(episodes=40))[0])


@BOTH_STEPS
def test_a_diverging_run_fails_alone_with_a_clear_error(step):
    base = get_case("case1").to_dict()
    hot = dict(base, id="hot", sources=[dict(base["sources"][0], strength=3e38),
                                         base["sources"][1]])
    ok = RunSpec("case1", "restricted", "vanilla", 1)
    res = train_runs([RunSpec(hot, "vanilla", "vanilla", 1), ok], Hyper(episodes=30), step=step)
    assert res[0].status == "error" and "NaN or infinite" in res[0].error
    assert "hot/vanilla-vanilla/seed1" in res[0].error
    assert res[1].status == "complete"
    _same(res[1], train_runs([ok], Hyper(episodes=30), step=step)[0])


def test_outputs_are_written_in_open_formats(tmp_path):
    spec = RunSpec("case1", "restricted", "vanilla", 3)
    res = train_runs([spec], Hyper(episodes=12), out_dirs=[tmp_path])[0]

    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "complete" and info["seed"] == 3 and info["moves"] == res.moves
    assert info["hyper"]["episodes"] == 12 and "torch" in info["versions"]
    traj = np.load(tmp_path / "trajectories.npz")
    paths = rio.episode_paths(traj)
    assert len(paths) == 12 and all(p[0] == (0, 9) for p in paths)
    assert sum(len(p) - 1 for p in paths) == res.moves
    vis = np.load(tmp_path / "visits.npz")
    assert vis["all"].sum() == res.moves + 12 and vis["action_types"].sum() == res.moves
    assert vis["all"][9, 0] == 12  # S = (0, 9) visited once per episode
    sd = torch.load(tmp_path / "model.pt", weights_only=True)
    assert sd["0.weight"].shape == (200, 400)
    g = json.loads((tmp_path / "greedy.json").read_text())
    path, rewards, won = greedy_path(sd, res.case)
    assert g["path"] == [list(p) for p in path] and g["won"] == won
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@BOTH_STEPS
def test_learning_check_case1_restricted(step):
    """A real-learning guard on four seeds: a few hundred episodes of case1 with restricted
    exploration learn (high win rate, every greedy path reaches E); with lr = 0 they do not.

    A frozen random network is not hopeless on case1: E lies on the diagonal from S, so a net
    whose fixed preference is the diagonal move walks straight there, and the restricted rule
    alone (random moves that do not lower the reward) is a good heuristic: measured, two of
    these four frozen nets win over 90 % of their late episodes and walk to E greedily (on the
    expected training observation). Hence the margin is asserted over seeds, not per seed."""
    specs = [RunSpec("case1", "restricted", "vanilla", s) for s in (3007, 1, 2, 3)]

    def score(lr):
        h = Hyper(episodes=400, lr=lr)
        res = train_runs(specs, h, step=step)
        wins = np.mean([r.logs[-100:, LOG_COLUMN["win"]].mean() for r in res])
        reach = sum(greedy_path(r.params, r.case, h)[2] for r in res)
        return wins, reach

    learned, frozen = score(1e-3), score(0.0)
    assert learned[0] > 0.8 and learned[1] == 4
    assert frozen[1] <= 2 and frozen[0] < learned[0] - 0.3


@BOTH_STEPS
def test_the_planes_observation_trains_one_input_size_for_any_source_count(tmp_path, step):
    """``Hyper(observation="planes")``: runs on floors of two and three sources train in one
    batch with networks of one input size (6 N^2), their files record the observation, their
    greedy walks (and ``regreedy``) see the planes, and a network trained on one floor plays
    the other; the default observation leaves ``run.json``'s hyperparameters as they were."""
    from raddqn.agent.greedy import regreedy
    from raddqn.world.core import PLANES

    h = Hyper(episodes=6, observation="planes")
    specs = [RunSpec("case1", "restricted", "vanilla", 3), RunSpec("case3", "partial",
                                                                   "improvised", 4)]
    assert get_case("case1").n_sources != get_case("case3").n_sources
    dirs = [tmp_path / "a", tmp_path / "b"]
    res = train_runs(specs, h, out_dirs=dirs, step=step)
    for r, d in zip(res, dirs, strict=True):
        assert r.status == "complete" and len(r.logs) == 6
        assert r.params["0.weight"].shape == (200, len(PLANES) * 100)
        info = json.loads((d / "run.json").read_text())
        assert info["hyper"]["observation"] == "planes" and info["batch_runs"] == 2
        assert Hyper.from_dict(info["hyper"]) == h
        g = json.loads((d / "greedy.json").read_text())
        assert regreedy(d) == g
    path, _, _ = greedy_path(res[0].params, get_case("case3"), h)  # case1's net on case3
    assert path[0] == get_case("case3").start
    with pytest.raises(RuntimeError, match="size mismatch|shapes cannot be multiplied"):
        greedy_path(res[0].params, get_case("case3"))  # the paper's observation: 500 wide

    train_runs([specs[0]], Hyper(episodes=2), out_dirs=[tmp_path / "c"], step=step)
    info = json.loads((tmp_path / "c" / "run.json").read_text())
    assert "observation" not in info["hyper"] and "observation" not in Hyper().to_dict()
    with pytest.raises(ValueError, match="observation must be one of sources, planes"):
        Hyper(observation="pixels")
