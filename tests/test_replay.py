"""Experience replay and eq. 1's target (raddqn.replay)."""

from __future__ import annotations

import torch

from raddqn.hyper import Hyper
from raddqn.replay import sample_minibatch, td_target

H = Hyper()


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
    # max_a' Q_target(s', a') of two transitions; the second ends its episode with a win
    q_next_max = torch.tensor([[1.0, 3.0, -2.0], [0.5, 0.25, 4.0]]).amax(-1)
    discount = 0.9 * (1 - torch.tensor([0.0, 1.0]))  # gamma (1 - done), stored per slot
    y = td_target(torch.tensor([0.1, 9.0]), discount, q_next_max)
    assert torch.allclose(y, torch.tensor([0.1 + 0.9 * 3.0, 9.0]))  # done: no bootstrap
