"""Paper Algorithm 1, "Modified strategy on Exploitation vs. Exploration", and the epsilon
schedule, as pure functions of per-run tensors (each unit-tested on its own).

With probability epsilon a run takes a uniform random valid move a_r (``exp_v``, vanilla). The
RadDQN explorations turn such a move back into the greedy one ("converted", the paper's p/f)
when peeking at its reward says it is worse: ``exp_r`` (restricted) always, ``exp_pr``
(partially restricted) only once enough episodes are played and enough of the last ones won.
Where the paper's box and the release differ (the peek test, the gate's thresholds) the default
follows the release: ``docs/fidelity.md``, rows "exploration peek", "exp_pr gate", "epsilon",
"random move".
"""

from __future__ import annotations

import math

import torch

from .hyper import Hyper

__all__ = ["choose_action", "greedy_valid", "random_valid", "peek_worse", "conversion_allowed",
           "conversion", "next_epsilon"]


def choose_action(q, mask, u, v, eps, first, allowed, peek, prev_r, h: Hyper):
    """Algorithm 1 for one move of every run: returns (action, action type), the type 0 for a
    random move (the paper's r), 1 for a model-directed one (nr), 2 for a random move converted
    back into the greedy one (p/f); the order of :data:`raddqn.agent.hyper.ACTION_TYPES`.

    ``q`` (R, 8) the online network's Q values, ``mask`` the valid moves, ``u`` and ``v``
    uniform draws in [0, 1) (explore when ``u < eps``; ``v`` picks the random move), ``first``
    whether this is an episode's first move, ``allowed`` the conversion gate
    (:func:`conversion_allowed`), ``peek(actions)`` the rewards the moves would earn and
    ``prev_r`` the previous move's reward."""
    greedy = greedy_valid(q, mask)
    rand_a = random_valid(mask, v)
    explore = u < eps
    worse = peek_worse(peek, rand_a, greedy, prev_r, h.peek_test)
    convert = conversion(explore, worse, first, allowed)
    action = torch.where(explore & ~convert, rand_a, greedy)
    atype = convert.long() * 2 + (~explore).long()  # 0 random, 1 model, 2 converted
    return action, atype


def greedy_valid(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """argmax of Q over the valid moves (first index on ties)."""
    return q.masked_fill(~mask, -math.inf).argmax(1)


def random_valid(mask: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """The floor(v * n_valid)-th valid move (v uniform in [0, 1)): a uniform valid move."""
    n_valid = mask.sum(1)
    pick = (v * n_valid).long().clamp(max=n_valid - 1)
    return (mask.cumsum(1) <= pick[:, None]).sum(1)


def peek_worse(peek, rand_a, greedy, prev_r, test: str) -> torch.Tensor:
    """Algorithm 1's peek: should an exploratory move be turned into the greedy one? The
    release (``test="release"``, the paper's prose agrees) converts when the random move's
    reward is below the previous move's; the paper's box (``"paper"``) follows the greedy move
    when its reward is above the previous one."""
    if test == "release":
        return peek(rand_a) < prev_r
    return peek(greedy) > prev_r


def conversion_allowed(expl, episodes_done, win_hist, h: Hyper) -> torch.Tensor:
    """Algorithm 1's gate per run: ``restricted`` (expl 1) may always convert; ``partial``
    (expl 2) only after more than ``pr_min_episodes`` finished episodes with a win ratio above
    ``pr_threshold`` over the last ``pr_window``; ``vanilla`` (expl 0) never. It changes only
    when an episode ends."""
    gate = (episodes_done > h.pr_min_episodes) & (win_hist.float().mean(1) > h.pr_threshold)
    return (expl == 1) | ((expl == 2) & gate)


def conversion(explore, worse, first, allowed) -> torch.Tensor:
    """Algorithm 1: which exploratory moves become greedy ("converted", the paper's p/f): an
    exploratory move of a run whose gate ``allowed`` (:func:`conversion_allowed`) is open, when
    the peek test ``worse`` holds, except on an episode's first move."""
    return explore & ~first & worse & allowed


def next_epsilon(eps: torch.Tensor, h: Hyper) -> torch.Tensor:
    """After each episode: lowered by 1 / episodes while above eps_min (the release)."""
    return torch.where(eps > h.eps_min, eps - h.eps_decay, eps)
