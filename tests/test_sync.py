"""Paper Algorithm 2 (raddqn.agent.sync): each branch on hand-built situations."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from raddqn.agent import fused
from raddqn.agent.hyper import Hyper
from raddqn.agent.sync import improvised_gates, period, sync_decision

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


# ------------------------------------------------------------ the period, as released --
def _all_fractions(n_max=5000):
    """Every win fraction w / n with 0 <= w <= n <= n_max (n = 0: no entries, R = 0)."""
    n = np.repeat(np.arange(n_max + 1), np.arange(n_max + 1) + 1)
    w = np.arange(len(n)) - np.repeat(np.cumsum(np.arange(n_max + 1)), np.arange(n_max + 1) + 1)
    return w, n


def test_the_period_is_the_releases_for_every_win_fraction_in_both_steps():
    """F and the first counter value that fires (counter > F) are bit for bit the release's
    ``600 - 600 * (w / n)`` in Python floats for every w / n up to 5000 entries, in the
    reference step (raddqn.agent.sync.improvised_gates, chunk by chunk) and the fused one; the
    other order, 600 * (1 - R), differs (so the sweep can fail)."""
    w, n = _all_fractions()
    assert len(w) == 12_507_501 and (w <= n).all() and (w >= 0).all()
    R = w / np.maximum(n, 1)
    release = 600 - 600 * R  # numpy's float64 operations are Python's floats, one at a time
    rng = np.random.default_rng(0)
    for i in rng.integers(0, len(w), 2000):  # ... checked against Python floats themselves
        assert release[i] == 600 - 600 * (int(w[i]) / max(int(n[i]), 1))
    fused_F = fused.periods(torch.from_numpy(w), torch.from_numpy(n), 600).numpy()
    assert np.array_equal(fused_F.view(np.int64), release.view(np.int64))
    h = Hyper()
    for lo in range(0, len(w), 1_000_000):
        ww = torch.from_numpy(w[lo:lo + 1_000_000])
        k = len(ww)
        z = torch.zeros(k, dtype=torch.float64)
        F, *_ = improvised_gates(torch.ones(k, dtype=torch.bool), torch.full((k,), 30), torch.from_numpy(n[lo:lo + k]),
                                 ww, z, torch.zeros(k, dtype=torch.bool),
                                 torch.zeros(k, 5, dtype=torch.float64),
                                 torch.zeros(k, 10, dtype=torch.float64), z, z + 600, h)
        assert np.array_equal(F.numpy().view(np.int64), release[lo:lo + k].view(np.int64))
    first = np.floor(release) + 1  # the first counter value with counter > F (F >= 0)
    other = 600 * (1 - R)
    assert (other != release).sum() > 100_000
    assert (np.floor(other) + 1 != first).sum() > 1000  # 8,220 of them fire a move early
    assert (np.floor(2 * other) + 1 != np.floor(2 * release) + 1).sum() > 0  # the slow period


def test_the_periods_function_is_the_releases_order():
    assert period(74 / 150, 600) == 304.0 and 600 * (1 - 74 / 150) < 304.0
    assert period(torch.tensor([74 / 150], dtype=torch.float64), 600).item() == 304.0
