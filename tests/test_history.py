"""The win history of Algorithms 1 and 2 (raddqn.agent.history): the release's lag on wins and its
double entry for a win on the last move, against the clean reading, on hand-built episodes."""

import torch

from raddqn.agent.history import empty_history, record_episodes
from raddqn.agent.hyper import Hyper

REL, CLEAN = Hyper(), Hyper(win_history="clean")


def _play(h, episodes, R=1):
    """Record (won, steps) episodes one after another in lane 0 of R lanes; the other lanes
    never finish an episode."""
    hs = empty_history(R, h)
    seen = []
    for won, steps in episodes:
        ended = torch.tensor([True] + [False] * (R - 1))
        hs = record_episodes(hs, ended, torch.tensor([won] * R), torch.tensor([steps] * R,
                                                                             dtype=torch.float64), h)
        seen.append((float(hs.rwf[0]), bool(hs.rwf_new_max[0])))
    return hs, seen


def test_release_appends_the_fraction_before_a_win():
    _, seen = _play(REL, [(False, 31), (True, 12), (False, 31)])
    # L: 0/1; W: the fraction before the win, 0/1 (no new maximum); L: 1/3, a new maximum
    assert seen == [(0.0, True), (0.0, False), (1 / 3, True)]
    _, seen = _play(CLEAN, [(False, 31), (True, 12), (False, 31)])
    assert seen == [(0.0, True), (0.5, True), (1 / 3, False)]


def test_release_enters_a_win_on_the_last_move_twice():
    hs, seen = _play(REL, [(False, 20), (True, 31)])
    assert (int(hs.ep[0]), int(hs.entries[0]), int(hs.wins[0])) == (2, 3, 1)
    assert hs.win_hist[0, -3:].tolist() == [False, True, False]
    assert hs.win_steps[0, -1] == 31 and hs.steps_total[0] == 20 + 31 + 31
    # appended: 0/1 (before the win), then 1/3 after the failure entry
    assert seen[-1] == (1 / 3, True) and float(hs.rwf_best[0]) == 1 / 3
    hs, _ = _play(CLEAN, [(False, 20), (True, 31)])
    assert (int(hs.ep[0]), int(hs.entries[0]), int(hs.wins[0])) == (2, 2, 1)
    assert float(hs.rwf[0]) == 0.5 and hs.steps_total[0] == 51
    hs, _ = _play(REL, [(True, 30)])  # a win before the last move is one entry
    assert int(hs.entries[0]) == 1 and float(hs.rwf[0]) == 0.0


def test_lanes_that_did_not_finish_keep_their_history():
    hs, _ = _play(REL, [(True, 31), (False, 5)], R=3)
    fresh = empty_history(3, REL)
    for a, b in zip(hs, fresh, strict=True):
        assert torch.equal(a[1:], b[1:])
