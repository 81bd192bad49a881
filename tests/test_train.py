"""The trainer: each rule on hand-built situations, reproducibility, independence, resume."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from raddqn import results as rio
from raddqn.cases import get_case
from raddqn.train import (
    MLP,
    Hyper,
    RunSpec,
    Trainer,
    adam_step,
    conversion,
    conversion_allowed,
    greedy_path,
    improvised_gates,
    mse_grad,
    next_epsilon,
    random_valid,
    sample_minibatch,
    sync_decision,
    td_target,
    train_runs,
)

torch.set_num_threads(1)
H = Hyper()
T, F_ = True, False


def t(*v, dtype=None):
    return torch.tensor(v, dtype=dtype)


# --------------------------------------------------------------------- Algorithm 1 rules --
def test_conversion_rules_per_strategy():
    # lanes: vanilla, restricted, partial (gate open), partial (gate closed by win ratio)
    explore, worse, first = t(T, T, T, T), t(T, T, T, T), t(F_, F_, F_, F_)
    expl = t(0, 1, 2, 2)
    ep = t(50, 50, 50, 50)
    wins = torch.tensor([[1] * 10, [1] * 10, [1, 1, 1, 1] + [0] * 6, [1, 1, 1] + [0] * 7],
                        dtype=torch.bool)
    out = conversion(explore, worse, first, conversion_allowed(expl, ep, wins, H))
    # 4/10 = 0.4 > 0.3 converts; 3/10 = 0.3 is not above the threshold
    assert out.tolist() == [False, True, True, False]


def test_conversion_needs_exploration_peek_and_not_first_move():
    expl, ep = t(1, 1, 1, 1), t(50, 50, 50, 50)
    wins = torch.ones(4, 10, dtype=torch.bool)
    allowed = conversion_allowed(expl, ep, wins, H)
    out = conversion(t(T, F_, T, T), t(T, T, F_, T), t(F_, F_, F_, T), allowed)
    assert out.tolist() == [True, False, False, False]


def test_partial_waits_for_more_than_ten_episodes():
    wins = torch.ones(3, 10, dtype=torch.bool)
    allowed = conversion_allowed(t(2, 2, 2), t(10, 11, 5), wins, H)
    out = conversion(t(T, T, T), t(T, T, T), t(F_, F_, F_), allowed)
    assert out.tolist() == [False, True, False]


def test_greedy_and_random_moves_respect_the_mask():
    mask = torch.tensor([[F_, T, T, F_, T, F_, F_, F_]] * 4)
    q = torch.tensor([[9.0, 1, 2, 8, 0, 7, 7, 7]] * 4)
    from raddqn.train import greedy_valid

    assert greedy_valid(q, mask).tolist() == [2] * 4  # best valid, not the best overall
    v = torch.tensor([0.0, 0.34, 0.67, 0.9999], dtype=torch.float64)
    assert random_valid(mask, v).tolist() == [1, 2, 4, 4]


def test_random_move_is_uniform_over_valid_moves():
    g = torch.Generator().manual_seed(0)
    mask = torch.tensor([[T, F_, T, T, F_, F_, F_, T]]).expand(40000, 8)
    a = random_valid(mask, torch.rand(40000, generator=g, dtype=torch.float64))
    counts = np.bincount(a.numpy(), minlength=8)
    assert counts[[1, 4, 5, 6]].sum() == 0
    assert np.allclose(counts[[0, 2, 3, 7]] / 40000, 0.25, atol=0.01)


# ---------------------------------------------------------------------- epsilon, replay --
def test_epsilon_schedule():
    eps = torch.tensor([1.0], dtype=torch.float64)
    seen = []
    for _ in range(5000):
        eps = next_epsilon(eps, H)
        seen.append(float(eps))
    assert seen[0] == pytest.approx(1 - 1 / 5000)
    first_low = next(i for i, e in enumerate(seen) if e <= 0.1)
    assert 4495 <= first_low <= 4502  # about episode 4500, then constant
    assert seen[-1] == seen[first_low] and 0.1 - 1 / 5000 <= seen[-1] <= 0.1


def test_minibatch_without_replacement_within_filled_slots():
    g = torch.Generator().manual_seed(1)
    M = H.replay_size
    for count in (31, 500, M):
        keys = torch.randint(0, 2 ** 20, (64, M), generator=g, dtype=torch.int32) * M
        keys += torch.arange(M, dtype=torch.int32)
        idx = sample_minibatch(keys, count, 30)
        assert idx.shape == (64, 30)
        assert int(idx.max()) < count
        assert all(len(set(row)) == 30 for row in idx.tolist())


# -------------------------------------------------------------------------- update rule --
def test_td_target_by_hand():
    q_next = torch.tensor([[1.0, 3.0, -2.0], [0.5, 0.25, 4.0]])
    y = td_target(torch.tensor([0.1, 9.0]), torch.tensor([0.0, 1.0]), q_next, 0.9)
    assert torch.allclose(y, torch.tensor([0.1 + 0.9 * 3.0, 9.0]))  # done: no bootstrap


def test_manual_gradient_matches_autograd_on_a_tiny_network():
    torch.manual_seed(0)
    D, hidden, M, R = 6, (5, 4), 7, 3
    mlp = MLP(D, hidden)
    P = mlp.stack([mlp.init(torch.Generator().manual_seed(i), "cpu", torch.float64)
                   for i in range(R)])
    for t in mlp.views(P):
        t += 0.1 * torch.randn_like(t)  # non-zero biases
    x = torch.randn(R, M, D, dtype=torch.float64)
    a = torch.randint(0, 8, (R, M))
    y = torch.randn(R, M, dtype=torch.float64)
    G = mlp.zeros(R, "cpu", torch.float64)
    loss = mse_grad(mlp.views(P), mlp.views(G), x, a, y, 0.01)
    for r in range(R):
        net = torch.nn.Sequential(torch.nn.Linear(D, 5), torch.nn.LeakyReLU(),
                                  torch.nn.Linear(5, 4), torch.nn.LeakyReLU(),
                                  torch.nn.Linear(4, 8)).double()
        net.load_state_dict(mlp.state_dict(P, r))
        ref = torch.nn.functional.mse_loss(net(x[r]).gather(1, a[r][:, None])[:, 0], y[r])
        ref.backward()
        assert float(loss[r]) == pytest.approx(float(ref.detach()), rel=1e-12)
        got = mlp.state_dict(G, r)
        for name, p in net.named_parameters():
            assert torch.allclose(got[name], p.grad, atol=1e-12), name


def test_adam_steps_match_torch_adam():
    D, hidden = 4, (3, 2)
    mlp = MLP(D, hidden)
    P = mlp.stack([mlp.init(torch.Generator().manual_seed(3), "cpu", torch.float32)])
    x, a, y = torch.rand(1, 5, D), torch.randint(0, 8, (1, 5)), torch.randn(1, 5)
    net = torch.nn.Sequential(torch.nn.Linear(D, 3), torch.nn.LeakyReLU(), torch.nn.Linear(3, 2),
                              torch.nn.LeakyReLU(), torch.nn.Linear(2, 8))
    net.load_state_dict(mlp.state_dict(P, 0))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    m, v, step = mlp.zeros(1, "cpu", torch.float32), mlp.zeros(1, "cpu", torch.float32), torch.zeros(())
    for _ in range(3):
        G = mlp.zeros(1, "cpu", torch.float32)
        mse_grad(mlp.views(P), mlp.views(G), x, a, y, 0.01)
        step += 1
        adam_step(P, G, m, v, step, Hyper())
        opt.zero_grad()
        torch.nn.functional.mse_loss(net(x[0]).gather(1, a[0][:, None])[:, 0], y[0]).backward()
        opt.step()
    got = mlp.state_dict(P, 0)
    for name, p in net.named_parameters():
        assert torch.allclose(got[name], p.detach(), atol=1e-6), name
    assert all(float(t[:, 8:].abs().max()) == 0 for t in P[5:])  # bias padding stays zero


def test_network_init_is_xavier_normal_with_zero_biases():
    mlp = MLP(500, (200, 100))
    sd = mlp.state_dict(mlp.stack([mlp.init(torch.Generator().manual_seed(0), "cpu",
                                            torch.float32)]), 0)
    assert sd["0.weight"].shape == (200, 500) and sd["4.weight"].shape == (8, 100)
    assert float(sd["0.weight"].std()) == pytest.approx(math.sqrt(2 / 700), rel=0.02)
    assert all(float(sd[b].abs().max()) == 0 for b in ("0.bias", "2.bias", "4.bias"))


# ------------------------------------------------------------------- Algorithm 2 rules --
def _sync(unsynced, improv, ep, wins, rwf, new_max, last5, older_hist, total, h=H):
    R = len(unsynced)
    return sync_decision(
        torch.tensor(unsynced), torch.tensor(improv), torch.tensor(ep), torch.tensor(wins),
        torch.tensor(rwf, dtype=torch.float64), torch.tensor(new_max),
        torch.tensor(last5, dtype=torch.float64).reshape(R, 5),
        torch.tensor(older_hist, dtype=torch.float64).reshape(R, 10),
        torch.tensor(total, dtype=torch.float64), torch.full((R,), 600.0, dtype=torch.float64),
        h)


def test_vanilla_sync_every_600_moves():
    reg, fast, slow, _ = _sync([600, 599, 1200, 0 + 601], [F_] * 4, [5] * 4, [0] * 4,
                               [0.0] * 4, [F_] * 4, [0] * 20, [0] * 40, [0] * 4)
    assert reg.tolist() == [True, False, True, False]
    assert not fast.any() and not slow.any()


def test_improvised_waits_for_more_than_20_episodes_and_stops_at_full_win_rate():
    # ep 20: nothing; ep 21 with everything favourable: fast; rwf = 1: nothing
    reg, fast, slow, _ = _sync([10 ** 4] * 3, [T] * 3, [20, 21, 21], [2, 2, 21],
                               [0.1, 2 / 21, 1.0], [T] * 3, [0] * 15, [0] * 30, [0] * 3)
    assert fast.tolist() == [False, True, False]
    assert not reg.any() and not slow.any()


def test_improvised_few_wins_fast_and_slow():
    # 30 episodes, W = 3 -> R = 0.1, F = 540. Lanes: (a) counter 541, new max -> fast;
    # (b) 541 no new max -> nothing (not above 2F); (c) 1081 no new max -> slow;
    # (d) 540 new max -> not above F -> nothing
    reg, fast, slow, _ = _sync([541, 541, 1081, 540], [T] * 4, [30] * 4, [3] * 4,
                               [0.1] * 4, [T, F_, F_, T], [0] * 20, [0] * 40, [0] * 4)
    assert fast.tolist() == [True, False, False, False]
    assert slow.tolist() == [False, False, True, False]


def test_improvised_many_wins_needs_shorter_recent_wins():
    # 40 episodes, W = 20 -> R = 0.5, F = 300; all episodes' steps: total 800 over 40, the
    # last 10 sum 100 -> older mean (800 - 100) / 30 = 23.33
    last_short, last_long = [10.0] * 5, [30.0] * 5
    reg, fast, slow, _ = _sync(
        [301, 301, 601, 601], [T] * 4, [40] * 4, [20] * 4, [0.5] * 4, [T, T, T, F_],
        last_short + last_long + last_long + last_short, [10.0] * 40, [800.0] * 4)
    assert fast.tolist() == [True, False, False, False]
    assert slow.tolist() == [False, False, True, True]


def test_improvised_exactly_five_wins_never_updates():
    reg, fast, slow, _ = _sync([10 ** 5] * 2, [T] * 2, [30, 30], [5, 4], [5 / 30, 4 / 30],
                               [T, T], [1.0] * 10, [30.0] * 20, [900.0] * 2)
    assert fast.tolist() == [False, True] and not slow[0] and not reg.any()


def test_compounded_sf_option_shrinks_the_period():
    h = Hyper(compound_sf=True)
    args = ([100], [T], [30], [15], [0.5], [F_], [0] * 5, [0] * 10, [0])
    _, _, _, sf = _sync(*args, h=h)
    assert float(sf[0]) == pytest.approx(300.0)
    _, _, _, sf_plain = _sync(*args)
    assert float(sf_plain[0]) == 600.0  # the release recomputes F from 600 every time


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
            tr.improv, tr.ep, tr.wins, tr.rwf, tr.rwf_new_max, tr.win_steps, tr.steps_hist,
            tr.steps_total, tr.sf, tr.h)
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


def test_same_seed_twice_is_identical_and_other_seed_differs():
    s = RunSpec("case1", "partial", "improvised", 7)
    a, b = train_runs([s], SMALL)[0], train_runs([s], SMALL)[0]
    _same(a, b)
    c = train_runs([RunSpec("case1", "partial", "improvised", 8)], SMALL)[0]
    assert not np.array_equal(a.logs, c.logs)


def test_a_run_does_not_depend_on_its_batch():
    target = RunSpec("case1", "restricted", "improvised", 3007)
    alone = train_runs([target], SMALL)[0]
    others = [RunSpec("case2", "vanilla", "vanilla", 1), RunSpec("case1", "partial", "vanilla", 2),
              RunSpec("case2", "restricted", "improvised", 3007)]
    batch = train_runs([others[0], target, others[1], others[2]], SMALL)
    _same(alone, batch[1])
    # and the other runs of the batch match their own solo runs too
    _same(batch[0], train_runs([others[0]], SMALL)[0])
    # the sync and exploration rules really ran: updates and conversions happened
    assert alone.logs[:, 8:11].sum() > 0 and alone.logs[:, 7].sum() > 0


def test_progress_callback_sees_every_finished_episode():
    """The progress callback (the CLI's bar) is called every 256 ticks and once when the batch
    ends, so its last view counts every episode (the bar used to stop short of its total)."""
    seen = []
    specs = [RunSpec("case1", "vanilla", "vanilla", 1), RunSpec("case1", "restricted", "vanilla", 2)]
    train_runs(specs, Hyper(episodes=30),
               progress=lambda tr: seen.append(sum(len(r.logs) for r in tr.results.values())))
    assert len(seen) >= 2 and seen[-1] == 60 and seen[0] < 60


def test_kill_and_resume_gives_identical_results(tmp_path):
    specs = [RunSpec("case2", "partial", "improvised", 11), RunSpec("case2", "vanilla", "vanilla", 12)]
    ref = train_runs(specs, SMALL)
    dirs = [tmp_path / "a", tmp_path / "b"]

    class Kill(Exception):
        pass

    def kill_after_checkpoint(tr):
        if (dirs[0] / rio.CHECKPOINT).exists() and tr.tick_no > 600:
            raise Kill

    with pytest.raises(Kill):
        train_runs(specs, SMALL, out_dirs=dirs, checkpoint_every=20,
                   progress=kill_after_checkpoint)
    assert not (dirs[0] / "run.json").exists()
    ck = rio.load_checkpoint(dirs[0])
    assert int(ck["scalars"][0]) > 0
    resumed = train_runs(specs, SMALL, out_dirs=dirs, checkpoint_every=20)
    for a, b in zip(ref, resumed, strict=True):
        _same(a, b)
    assert not (dirs[0] / rio.CHECKPOINT).exists()  # removed once complete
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


def test_a_diverging_run_fails_alone_with_a_clear_error():
    base = get_case("case1").to_dict()
    hot = dict(base, id="hot", sources=[dict(base["sources"][0], strength=3e38),
                                         base["sources"][1]])
    ok = RunSpec("case1", "restricted", "vanilla", 1)
    res = train_runs([RunSpec(hot, "vanilla", "vanilla", 1), ok], Hyper(episodes=30))
    assert res[0].status == "error" and "NaN or infinite" in res[0].error
    assert "hot/vanilla-vanilla/seed1" in res[0].error
    assert res[1].status == "complete"
    _same(res[1], train_runs([ok], Hyper(episodes=30))[0])


def test_outputs_are_written_in_open_formats(tmp_path):
    spec = RunSpec("case1", "restricted", "vanilla", 3)
    res = train_runs([spec], Hyper(episodes=12), out_dirs=[tmp_path])[0]
    import json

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


def test_learning_check_case1_restricted():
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
        res = train_runs(specs, h)
        wins = np.mean([r.logs[-100:, 1].mean() for r in res])
        reach = sum(greedy_path(r.params, r.case, h)[2] for r in res)
        return wins, reach

    learned, frozen = score(1e-3), score(0.0)
    assert learned[0] > 0.8 and learned[1] == 4
    assert frozen[1] <= 2 and frozen[0] < learned[0] - 0.3


def _sum_sensing_net(d_in: int) -> dict[str, torch.Tensor]:
    """A hand-set network: Q(right) = sum of the inputs, Q(diagonal to E) = 10, others -100."""
    sd = {"0.weight": torch.zeros(200, d_in), "0.bias": torch.zeros(200),
          "2.weight": torch.zeros(100, 200), "2.bias": torch.zeros(100),
          "4.weight": torch.zeros(8, 100), "4.bias": torch.full((8,), -100.0)}
    sd["0.weight"][0] = 1.0
    sd["2.weight"][0, 0] = 1.0
    sd["4.weight"][3, 0] = 1.0  # ACTIONS[3] = (1, 0), right
    sd["4.bias"][3] = 0.0
    sd["4.bias"][4] = 10.0  # ACTIONS[4] = (1, -1), the diagonal towards E
    return sd


def test_greedy_walk_sees_the_training_observation():
    """Case I's planes sum to 4; the training noise adds 400 x 0.05 = 20 on average. The first
    observation is noise-free in every mode (as in training): the diagonal (10 > 4). After it,
    ``mean`` and ``noisy`` see about 24 and go right; ``clean`` sees 4 and keeps the diagonal."""
    case = get_case("case1")
    sd = _sum_sensing_net(400)
    clean, _, _ = greedy_path(sd, case, observation="clean")
    mean, _, _ = greedy_path(sd, case)
    noisy, _, _ = greedy_path(sd, case, observation="noisy",
                              generator=torch.Generator().manual_seed(1))
    assert clean[:3] == [(0, 9), (1, 8), (2, 7)]
    assert mean[:3] == noisy[:3] == [(0, 9), (1, 8), (2, 8)]
    with pytest.raises(ValueError, match="observation must be one of"):
        greedy_path(sd, case, observation="blurred")


def test_greedy_summary_and_regreedy_from_the_saved_model(tmp_path):
    from raddqn.train import greedy_summary

    spec = RunSpec("case1", "restricted", "vanilla", 3)
    res = train_runs([spec], Hyper(episodes=30), out_dirs=[tmp_path])[0]
    g = json.loads((tmp_path / "greedy.json").read_text())
    assert g["observation"] == "mean" and g["noisy_walks"] == 20
    assert 0.0 <= g["noisy_win_rate"] <= 1.0
    assert g == json.loads(json.dumps(greedy_summary(res.params, res.case, Hyper(episodes=30),
                                                     seed=3)))
    (tmp_path / "greedy.json").write_text("{}")
    assert rio.regreedy(tmp_path) == g
    assert json.loads((tmp_path / "greedy.json").read_text()) == g


def test_conversion_gate_per_strategy():
    # vanilla never; restricted always (even before any episode); partial only past the gate
    wins = torch.tensor([[0] * 10, [0] * 10, [1] * 4 + [0] * 6, [1] * 4 + [0] * 6,
                         [1] * 3 + [0] * 7], dtype=torch.bool)
    out = conversion_allowed(t(0, 1, 2, 2, 2), t(50, 0, 11, 10, 50), wins, H)
    assert out.tolist() == [False, True, True, False, False]
