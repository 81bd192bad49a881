"""Paper Algorithm 2 (raddqn.sync): each branch on hand-built situations."""

from __future__ import annotations

import pytest
import torch

from raddqn.hyper import Hyper
from raddqn.sync import sync_decision

H = Hyper()
T, F_ = True, False


# ------------------------------------------------------------------- Algorithm 2 rules --
def _sync(unsynced, improv, ep, wins, rwf, new_max, last5, older_hist, total, h=H,
          entries=None):
    R = len(unsynced)
    return sync_decision(
        torch.tensor(unsynced), torch.tensor(improv), torch.tensor(ep),
        torch.tensor(ep if entries is None else entries), torch.tensor(wins),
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
