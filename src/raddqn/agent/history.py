"""The win history that Algorithms 1 and 2 read, kept as the authors' release keeps it.

After every episode a run records its outcome. Algorithm 1's ``exp_pr`` gate reads the last
``pr_window`` outcomes; Algorithm 2 reads the win count W, the win fraction R, the running win
fraction after the last episode (``rwf``: is it below 1, is it a new maximum?) and step counts.
How the series is kept is a reading (``docs/fidelity.md``, rows "win fraction after a win",
"win on move 31 in the win history"), chosen by ``Hyper.win_history``:

``release`` (default): as the release keeps it. Its outcome list has one entry per episode,
    and two for a win on the last allowed move (``max_moves + 1``), which the release records
    as a win and then as a failure. R is W over the entries. The running win fraction appended
    after a **won** episode is the one computed *before* that win is recorded; after a failed
    one, the one after it (a double entry appends both, in that order).
``clean``: the paper's reading: one entry per episode, a win on the last move is one win, and
    the running win fraction is always the one after the episode.

:func:`record_episodes` is the one implementation: the trainer calls it when episodes end, and
``raddqn replay-sync`` (:mod:`raddqn.study.release_log`) replays the release's own log through it.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from .hyper import Hyper

__all__ = ["WinHistory", "empty_history", "record_episodes"]


class WinHistory(NamedTuple):
    """Per-run tensors (leading axis R). ``entries`` counts the outcome list's entries
    (episodes, plus one per double entry), the denominator of R."""

    ep: torch.Tensor  #: finished episodes (long)
    entries: torch.Tensor  #: entries of the outcome list (long)
    wins: torch.Tensor  #: W (long)
    win_hist: torch.Tensor  #: (R, pr_window) bool, the last outcomes, oldest first
    win_steps: torch.Tensor  #: (R, improv_last_wins) float64, steps of the last wins
    steps_hist: torch.Tensor  #: (R, improv_exclude_last) float64, steps of the last entries
    steps_total: torch.Tensor  #: float64, steps summed over all entries
    rwf: torch.Tensor  #: float64, the last running win fraction appended
    rwf_best: torch.Tensor  #: float64, the largest running win fraction before it
    rwf_new_max: torch.Tensor  #: bool, rwf above every earlier one


def empty_history(R: int, h: Hyper, device=None) -> WinHistory:
    """The history of R runs before their first episode."""
    z = lambda dtype=torch.long: torch.zeros(R, dtype=dtype, device=device)  # noqa: E731
    f64 = torch.float64
    return WinHistory(
        ep=z(), entries=z(), wins=z(),
        win_hist=torch.zeros(R, h.pr_window, dtype=torch.bool, device=device),
        win_steps=torch.zeros(R, h.improv_last_wins, dtype=f64, device=device),
        steps_hist=torch.zeros(R, h.improv_exclude_last, dtype=f64, device=device),
        steps_total=z(f64), rwf=z(f64),
        rwf_best=torch.full((R,), -1.0, dtype=f64, device=device),
        rwf_new_max=z(torch.bool))


def _push(hist: torch.Tensor, mask: torch.Tensor, value: torch.Tensor) -> torch.Tensor:
    """Append ``value`` to the rolling window ``hist`` of the runs in ``mask``."""
    return torch.where(mask[:, None], torch.cat([hist[:, 1:], value[:, None].to(hist.dtype)], 1),
                       hist)


def _append_fraction(hs: WinHistory, mask, value) -> WinHistory:
    """Append a running win fraction for the runs in ``mask``: it becomes ``rwf``, and is a new
    maximum when it exceeds every earlier one."""
    return hs._replace(
        rwf=torch.where(mask, value, hs.rwf),
        rwf_new_max=torch.where(mask, value > hs.rwf_best, hs.rwf_new_max),
        rwf_best=torch.where(mask, torch.maximum(hs.rwf_best, value), hs.rwf_best))


def _append_outcome(hs: WinHistory, mask, won, steps) -> WinHistory:
    """Append one entry (an outcome and its steps) to the outcome list of the runs in ``mask``."""
    w = mask & won
    return hs._replace(
        entries=hs.entries + mask.long(), wins=hs.wins + w.long(),
        win_hist=_push(hs.win_hist, mask, won),
        steps_hist=_push(hs.steps_hist, mask, steps),
        win_steps=_push(hs.win_steps, w, steps),
        steps_total=hs.steps_total + torch.where(mask, steps, 0))


def _fraction(hs: WinHistory) -> torch.Tensor:
    return hs.wins.double() / hs.entries.clamp(min=1)


def record_episodes(hs: WinHistory, ended, won, steps, h: Hyper) -> WinHistory:
    """The history after the runs in ``ended`` finish an episode (``won``, in ``steps``
    moves; float64). Runs not in ``ended`` keep theirs."""
    steps = steps.double()
    hs = hs._replace(ep=hs.ep + ended.long())
    if h.win_history == "clean":
        hs = _append_outcome(hs, ended, won, steps)
        return _append_fraction(hs, ended, _fraction(hs))
    w = ended & won
    double = w & (steps == h.max_moves + 1)  # won on the last move: a win, then a failure
    hs = _append_fraction(hs, w, _fraction(hs))  # a win: the fraction before it
    hs = _append_outcome(hs, ended, won, steps)
    failed = (ended & ~won) | double
    hs = _append_outcome(hs, double, torch.zeros_like(won), steps)
    return _append_fraction(hs, failed, _fraction(hs))  # a failure: the fraction after it
