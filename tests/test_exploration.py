"""Paper Algorithm 1 (raddqn.agent.exploration): each rule on hand-built situations."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from raddqn.agent.exploration import (
    choose_action,
    conversion,
    conversion_allowed,
    greedy_valid,
    next_epsilon,
    random_valid,
)
from raddqn.agent.hyper import Hyper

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


def test_conversion_gate_per_strategy():
    # vanilla never; restricted always (even before any episode); partial only past the gate
    wins = torch.tensor([[0] * 10, [0] * 10, [1] * 4 + [0] * 6, [1] * 4 + [0] * 6,
                         [1] * 3 + [0] * 7], dtype=torch.bool)
    out = conversion_allowed(t(0, 1, 2, 2, 2), t(50, 0, 11, 10, 50), wins, H)
    assert out.tolist() == [False, True, True, False, False]


def test_choose_action_explores_exploits_and_converts():
    # five runs, every move valid, the network prefers move 3, v = 0.99 picks random move 7;
    # a move's peeked reward is -1 for move 7 and 0.5 for move 3
    R = 5
    q = torch.zeros(R, 8)
    q[:, 3] = 1.0
    mask = torch.ones(R, 8, dtype=torch.bool)
    rewards = torch.zeros(8)
    rewards[7], rewards[3] = -1.0, 0.5

    def peek(a):
        return rewards[a]

    u = t(0.5, 0.05, 0.05, 0.05, 0.05, dtype=torch.float64)
    eps = torch.full((R,), 0.1, dtype=torch.float64)
    v = torch.full((R,), 0.99, dtype=torch.float64)
    first = t(F_, F_, F_, F_, T)
    allowed = t(T, T, T, F_, T)
    prev_r = t(0.0, 0.0, -2.0, 0.0, 0.0)
    action, atype = choose_action(q, mask, u, v, eps, first, allowed, peek, prev_r, H)
    # exploit; converted (random move worse than last); random (not worse); random (gate
    # closed); random (first move of an episode)
    assert action.tolist() == [3, 3, 7, 7, 7]
    assert atype.tolist() == [1, 2, 0, 0, 0]
    # the paper's box: convert when the greedy move earns more than the previous reward
    action, atype = choose_action(q, mask, u, v, eps, first, allowed, peek,
                                  t(0.0, 1.0, -2.0, 0.0, 0.0), Hyper(peek_test="paper"))
    assert action.tolist() == [3, 7, 3, 7, 7] and atype.tolist() == [1, 0, 2, 0, 0]
