"""Experience replay and eq. 1's target (raddqn.agent.replay)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from raddqn.agent.hyper import Hyper, RunSpec
from raddqn.agent.replay import distinct_keys, random_keys, sample_minibatch, td_target
from raddqn.agent.runner import train_runs

H = Hyper()


@pytest.mark.parametrize("M", [H.replay_size, 2048, 2049, 4000])
def test_minibatch_without_replacement_within_filled_slots(M):
    g = torch.Generator().manual_seed(1)
    keys = distinct_keys(random_keys(g, 64, M, "cpu"), M)
    assert keys.dtype == (torch.int32 if M <= 2048 else torch.int64)
    assert int(keys.min()) >= 0  # no overflow
    assert all(len(set(row)) == M for row in keys.tolist())  # distinct within a draw
    assert (keys % M == torch.arange(M)).all()
    for count in (31, 500, M):
        idx = sample_minibatch(keys, count, 30)
        assert idx.shape == (64, 30)
        assert int(idx.max()) < count
        assert all(len(set(row)) == 30 for row in idx.tolist())


def test_a_replay_memory_above_2048_trains():
    h = Hyper(episodes=150, replay_size=4000)
    res = train_runs([RunSpec("case1", "restricted", "vanilla", 5)], h)[0]
    assert res.status == "complete" and res.moves > 2048  # the memory filled past 2048 slots
    assert np.isfinite(res.logs).all()


# -------------------------------------------------------------------------- update rule --
def test_td_target_by_hand():
    # max_a' Q_target(s', a') of two transitions; the second ends its episode with a win
    q_next_max = torch.tensor([[1.0, 3.0, -2.0], [0.5, 0.25, 4.0]]).amax(-1)
    discount = 0.9 * (1 - torch.tensor([0.0, 1.0]))  # gamma (1 - done), stored per slot
    y = td_target(torch.tensor([0.1, 9.0]), discount, q_next_max)
    assert torch.allclose(y, torch.tensor([0.1 + 0.9 * 3.0, 9.0]))  # done: no bootstrap
