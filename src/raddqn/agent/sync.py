"""Paper Algorithm 2, "Improvising the update frequency of target network", as pure functions of
per-run tensors (each unit-tested on its own).

``S_v`` (vanilla) copies the online network into the target network every ``sync_every`` (600,
Table I) moves. ``S_improv`` (improvised) makes the period depend on the agent's performance:
with R the win fraction, F = S_f (1 - R) (computed in the release's order, :func:`period`); a
*fast* update once the move counter passes F when the agent is improving, a *slow* one once it
passes uf F otherwise. The branches are the release's
(W < 5, W > 5 and its W = 5 quirk) and F is recomputed rather than compounded by default:
``docs/fidelity.md``, rows "S_f in Algorithm 2", "improvised branches", "Case V slowness".

The rule has two halves: :func:`improvised_gates` depends only on finished episodes (the
trainer computes it when an episode ends) and :func:`sync_now` compares the counter with the
period every move; :func:`sync_decision` is both at once.
"""

from __future__ import annotations

import torch

from .hyper import Hyper

__all__ = ["sync_decision", "improvised_gates", "sync_now", "period"]


def period(win_fraction, sync_every):
    """Algorithm 2's period F = S_f (1 - R), computed as the release computes it:
    ``600 - 600 * R`` in floats (a product, then a difference, each rounded), not
    ``600 * (1 - R)``, which rounds otherwise where F is a whole number (R = 74/150 gives 304.0
    one way and 303.99999999999994 the other, and "counter > F" would fire a move early). The
    slow period is ``slowness * F`` of this F. One expression per language: this one (torch
    float64 or Python floats) and ``period`` in ``csrc/fused_step.cpp``."""
    return sync_every - sync_every * win_fraction


def sync_decision(unsynced, improv, episodes_done, entries, wins, rwf, rwf_new_max, win_steps,
                  steps_hist, steps_total, sf, h: Hyper):
    """Algorithm 2 as released: which runs update their target network now.

    Returns boolean (R,) tensors ``regular`` (vanilla: every ``sync_every`` moves), ``fast``
    and ``slow`` (improvised) and the new compounded S_f (only changed with
    ``compound_sf``). Improvised: nothing until more than ``improv_min_episodes`` episodes,
    and only while the running win fraction ``rwf`` is below 1. With R the win fraction and
    F = S_f (1 - R): if W < 5 wins, fast when the counter > F and ``rwf`` is a new maximum,
    else slow when the counter > uf F; if W > 5, fast also needs the mean steps of the last 5
    wins below the mean steps of all episodes but the last 10; W = 5 exactly: no update."""
    F, fast_ok, slow_ok, sf = improvised_gates(improv, episodes_done, entries, wins, rwf,
                                               rwf_new_max, win_steps, steps_hist, steps_total,
                                               sf, h)
    return (*sync_now(unsynced, improv, F, fast_ok, slow_ok, h), sf)


def improvised_gates(improv, episodes_done, entries, wins, rwf, rwf_new_max, win_steps,
                     steps_hist, steps_total, sf, h: Hyper):
    """Algorithm 2's episode-level half (see :func:`sync_decision`): the period F per run,
    whether a fast update may happen (``fast_ok``: improvised, active, rwf < 1, W != 5, rwf a
    new maximum and, when W > 5, the recent wins shorter than older episodes) and whether a
    slow one may (``slow_ok``: improvised, active, rwf < 1, W != 5); and S_f, compounded
    once per call with ``compound_sf`` (so that reading needs a call every move)."""
    active = improv & (episodes_done > h.improv_min_episodes)
    R = wins.double() / entries.clamp(min=1)
    if h.compound_sf:
        sf = torch.where(active, sf * (1 - R), sf)
        F = sf
    else:
        F = period(R, h.sync_every)
    go = active & (rwf < 1)
    last_wins = win_steps.mean(1)
    older = (steps_total - steps_hist.sum(1)) / (
        entries - h.improv_exclude_last).clamp(min=1)
    few = go & (wins < h.improv_min_wins)
    many = go & (wins > h.improv_min_wins)
    fast_ok = (few | (many & (last_wins < older))) & rwf_new_max
    return F, fast_ok, few | many, sf


def sync_now(unsynced, improv, F, fast_ok, slow_ok, h: Hyper):
    """Algorithm 2's per-move half (see :func:`sync_decision`): ``regular`` every
    ``sync_every`` moves for vanilla sync; ``fast`` once the counter passes F; ``slow`` once
    it passes uf F when no fast update is due."""
    regular = ~improv & (unsynced % h.sync_every == 0)
    fast = fast_ok & (unsynced > F)
    slow = slow_ok & ~fast & (unsynced > h.slowness * F)
    return regular, fast, slow
