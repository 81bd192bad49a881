"""Algorithm 2 replayed over a training log, to check our rules against the authors' release.

A log lists a run's episodes in order: ``episode`` (consecutive integers), ``outcome`` (``W`` a
win, ``L`` a failure, ``WL`` a win on the last allowed move, which the release logs as both) and
``moves``; other columns are ignored, and lines starting with ``#`` are comments. The release's
own committed log (seed 3007, exp_v and S_improv on its default layout) has this form, with its
target updates in a ``syncs`` column (``kind:win_fraction:F:counter``, several joined by ``;``).

:func:`replay_sync` runs the trainer's own rules over the episode sequence, move by move: the
win history (:func:`raddqn.agent.history.record_episodes`) at every episode end, Algorithm 2's halves
(:func:`raddqn.agent.sync.improvised_gates`, :func:`raddqn.agent.sync.sync_now`, or
:func:`raddqn.agent.sync.sync_decision` every move with ``compound_sf``) after every move from the
first learning move on (the memory then holds more than ``batch_size`` transitions), a counter
of moves since the last update that every update resets. ``raddqn replay-sync`` prints the
updates.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import NamedTuple

import torch

from ..agent.history import empty_history, record_episodes
from ..agent.hyper import SYNCS, Hyper
from ..agent.sync import improvised_gates, sync_decision, sync_now

__all__ = ["OUTCOMES", "Episode", "Update", "read_log", "read_log_syncs", "replay_sync",
           "format_updates", "same_update", "agreement"]

OUTCOMES = ("W", "L", "WL")
_COLUMNS = ("episode", "outcome", "moves")


class Episode(NamedTuple):
    episode: int
    outcome: str  #: W, L or WL
    moves: int


class Update(NamedTuple):
    episode: int
    kind: str  #: fast, slow or regular
    F: float  #: the period the counter was compared with (improvised); sync_every for regular
    unsynced: int  #: the counter when the update happened


def _rows(path) -> tuple[Path, list[dict]]:
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{p}: is a directory, not a log file")
    try:
        with open(p, newline="", encoding="utf-8") as f:
            lines = [ln for ln in f if not ln.startswith("#")]
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{p}: cannot read the log ({e})") from None
    try:
        reader = csv.DictReader(lines)
        rows = list(reader)
    except csv.Error as e:
        raise ValueError(f"{p}: not a readable CSV log ({e})") from None
    if reader.fieldnames is None:
        raise ValueError(f"{p}: the log is empty")
    missing = [c for c in _COLUMNS if c not in reader.fieldnames]
    if missing:
        raise ValueError(f"{p}: missing columns {', '.join(missing)}")
    if not rows:
        raise ValueError(f"{p}: the log has no episodes")
    return p, rows


def read_log(path) -> list[Episode]:
    """The episodes of a log, checked; a bad file raises ``ValueError`` with one line naming
    the file, the line and the reason."""
    p, rows = _rows(path)
    out = []
    for i, r in enumerate(rows):
        line = i + 2
        try:
            ep, moves = int(r["episode"]), int(r["moves"])
        except (TypeError, ValueError):
            raise ValueError(f"{p}: line {line}: episode and moves must be integers") from None
        if r["outcome"] not in OUTCOMES:
            raise ValueError(f"{p}: line {line}: unknown outcome {r['outcome']!r} (one of "
                             f"{', '.join(OUTCOMES)})")
        if out and ep != out[-1].episode + 1:
            raise ValueError(f"{p}: line {line}: episode {ep} does not follow episode "
                             f"{out[-1].episode}")
        if moves < 1:
            raise ValueError(f"{p}: line {line}: moves must be at least 1")
        out.append(Episode(ep, r["outcome"], moves))
    return out


def read_log_syncs(path) -> list[Update]:
    """The target updates a log records in its ``syncs`` column (the release's log)."""
    p, rows = _rows(path)
    out = []
    for r in rows:
        for s in filter(None, (r.get("syncs") or "").split(";")):
            kind, _fraction, F, counter = s.split(":")
            out.append(Update(int(r["episode"]), kind, float(F), int(counter)))
    return out


def replay_sync(episodes: list[Episode], h: Hyper | None = None,
                sync: str = "improvised") -> list[Update]:
    """The target updates our Algorithm 2 makes over ``episodes`` (see the module text)."""
    if sync not in SYNCS:
        raise ValueError(f"sync must be one of {SYNCS}, got {sync!r}")
    h = h or Hyper()
    improv = torch.tensor([sync == "improvised"])
    hs = empty_history(1, h)
    sf = torch.full((1,), float(h.sync_every), dtype=torch.float64)
    unsynced = torch.zeros(1, dtype=torch.long)
    stored, out = 0, []

    def gates():
        return improvised_gates(improv, hs.ep, hs.entries, hs.wins, hs.rwf, hs.rwf_new_max,
                                hs.win_steps, hs.steps_hist, hs.steps_total, sf, h)

    _check_moves(episodes, h)
    F, fast_ok, slow_ok, _ = gates()
    for e in episodes:
        for _ in range(e.moves):
            unsynced += 1
            stored += 1
            if stored <= h.batch_size:  # no training step yet, so no check
                continue
            if h.compound_sf:  # S_f compounds per call: the whole rule, every move
                regular, fast, slow, sf = sync_decision(
                    unsynced, improv, hs.ep, hs.entries, hs.wins, hs.rwf, hs.rwf_new_max,
                    hs.win_steps, hs.steps_hist, hs.steps_total, sf, h)
                F = sf
            else:
                regular, fast, slow = sync_now(unsynced, improv, F, fast_ok, slow_ok, h)
            if bool(regular | fast | slow):
                kind = "fast" if bool(fast) else "slow" if bool(slow) else "regular"
                period = float(F[0]) if kind != "regular" else float(h.sync_every)
                out.append(Update(e.episode, kind, period, int(unsynced[0])))
                unsynced.zero_()
        won = e.outcome in ("W", "WL")
        steps = torch.tensor([float(e.moves)], dtype=torch.float64)
        hs = record_episodes(hs, torch.tensor([True]), torch.tensor([won]), steps, h)
        F, fast_ok, slow_ok, _ = gates()
    return out


def _check_moves(episodes: list[Episode], h: Hyper) -> None:
    """Episodes must fit the move limit; a win on the last allowed move is WL in the release's
    log, and WL is nothing else."""
    last = h.max_moves + 1
    for e in episodes:
        if e.moves > last:
            raise ValueError(f"episode {e.episode}: {e.moves} moves, more than the limit {last}")
        if e.outcome == "WL" and e.moves != last:
            raise ValueError(f"episode {e.episode}: WL (a win on the last move) needs {last} "
                             f"moves, got {e.moves}")
        if e.outcome == "W" and e.moves == last and h.win_history == "release":
            raise ValueError(f"episode {e.episode}: a win on move {last} is logged as WL")


def same_update(a: Update, b: Update) -> bool:
    """Two updates agree: the same episode, kind and counter, F within 1e-6 (a log prints F
    with few digits)."""
    return (a.episode, a.kind, a.unsynced) == (b.episode, b.kind, b.unsynced) and abs(
        a.F - b.F) <= 1e-6


def agreement(ours: list[Update], logged: list[Update]) -> str:
    """One line: how many of a log's own target updates ours repeat, position by position,
    and the first that differs."""
    n = sum(same_update(a, b) for a, b in zip(ours, logged, strict=False))
    line = f"agrees with {n} of the log's {len(logged)} target updates"
    if len(ours) != len(logged):
        line += f" (ours: {len(ours)})"
    first = next((i for i, (a, b) in enumerate(zip(ours, logged, strict=False))
                  if not same_update(a, b)), min(len(ours), len(logged)))
    if n < max(len(ours), len(logged)):
        def say(u):
            return "none" if u is None else f"{u.kind} F {u.F:g} counter {u.unsynced} (episode {u.episode})"
        at = lambda xs: xs[first] if first < len(xs) else None  # noqa: E731
        line += f"; first difference: update {first + 1}, log {say(at(logged))}, ours {say(at(ours))}"
    return line


def format_updates(updates: list[Update]) -> str:
    """CSV ``episode,kind,F,unsynced``, F with 6 decimals."""
    lines = ["episode,kind,F,unsynced"]
    lines += [f"{u.episode},{u.kind},{u.F:.6f},{u.unsynced}" for u in updates]
    return "\n".join(lines) + "\n"
