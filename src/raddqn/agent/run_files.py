"""What a training run writes, and reading it back (open formats only, no pickle).

``results/runs/{case}/{exploration}-{sync}/seed{seed}/`` (the run's name,
:mod:`raddqn.agent.run_id`):

- ``episodes.csv``: one row per episode (:data:`EPISODE_COLUMNS`).
- ``trajectories.npz``: ``cells`` (flat index ``y * N + x`` of every cell entered, all episodes
  one after another), ``types`` (action type of each move: 0 random, 1 model, 2 converted),
  ``offsets`` (episode e's moves are ``offsets[e]:offsets[e + 1]``), ``start``, ``grid_size``;
  for a run on a floor family, ``floors``, the floor seed of each episode (``start`` and the
  other files are those of its first episode's floor). With a move budget the moves of a
  partial last episode follow ``offsets[-1]`` in ``cells`` and ``types``.
- ``visits.npz``: ``all`` and ``last10`` (N x N ``[y, x]`` visit counts over the whole training
  and its last 10 % of episodes; the start cell counts once per episode) and ``action_types``
  (3 x N x N: moves of each type by the cell they were taken from).
- ``model.pt``: the final online network as an ``nn.Sequential`` state dict
  (``torch.load(path, weights_only=True)``).
- ``greedy.json``: the final policy's greedy path from S and its returns
  (:func:`raddqn.agent.greedy.greedy_summary`).
- ``run.json``: configuration, seed, versions, device, wall time, moves, the machine fingerprint
  (``machine``, :mod:`raddqn.agent.fingerprint`) and ``status``
  ("complete" or "error" with ``error``); written last.
- ``checkpoint.pt`` and ``progress.json`` (episodes done, rewritten about every 30 s) while
  training; both are removed when the run completes.

Every file is written to a temporary name and renamed into place.
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from .. import __version__
from ..files import atomic_write
from .hyper import LOG_COLUMN, LOG_FIELDS

__all__ = ["EPISODE_COLUMNS", "write_run", "load_episodes",
           "episode_paths", "save_checkpoint", "load_checkpoint", "CHECKPOINT", "PROGRESS",
           "write_progress", "run_progress", "write_greedy", "CheckpointError"]

EPISODE_COLUMNS = (
    "episode", "steps", "win", "return", "discounted_return", "return_per_step", "epsilon",
    "n_random", "n_model", "n_converted", "sync_fast", "sync_slow", "sync_regular", "mean_loss",
)
CHECKPOINT = "checkpoint.pt"
PROGRESS = "progress.json"


def _write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda t: Path(t).write_text(text, encoding="utf-8"))


def _write_npz(path: Path, **arrays) -> None:
    def w(t):
        with open(t, "wb") as f:
            np.savez_compressed(f, **arrays)
    atomic_write(path, w)


def episodes_table(logs: np.ndarray) -> str:
    """CSV text of the per-episode log (columns :data:`EPISODE_COLUMNS`)."""
    f = {k: logs[:, i] for i, k in enumerate(LOG_FIELDS)}
    steps = f["steps"]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_loss = np.where(f["loss_count"] > 0, f["loss_sum"] / f["loss_count"], np.nan)
    cols = {
        "episode": np.arange(1, len(logs) + 1), "steps": steps.astype(int),
        "win": f["win"].astype(int), "return": f["return"],
        "discounted_return": f["discounted_return"], "return_per_step": f["return"] / steps,
        "epsilon": f["epsilon"], "n_random": f["n_random"].astype(int),
        "n_model": f["n_model"].astype(int), "n_converted": f["n_converted"].astype(int),
        "sync_fast": f["sync_fast"].astype(int), "sync_slow": f["sync_slow"].astype(int),
        "sync_regular": f["sync_regular"].astype(int), "mean_loss": mean_loss,
    }
    lines = [",".join(EPISODE_COLUMNS)]
    ints = {"episode", "steps", "win", "n_random", "n_model", "n_converted", "sync_fast",
            "sync_slow", "sync_regular"}
    for i in range(len(logs)):
        lines.append(",".join(str(int(cols[c][i])) if c in ints else repr(float(cols[c][i]))
                              for c in EPISODE_COLUMNS))
    return "\n".join(lines) + "\n"


def load_episodes(directory):
    """``episodes.csv`` of a run as a pandas DataFrame."""
    return pd.read_csv(Path(directory) / "episodes.csv")


def episode_paths(npz) -> list[list[tuple[int, int]]]:
    """Every episode's path of cells (x, y), start included, from ``trajectories.npz``."""
    d = np.load(npz) if isinstance(npz, str | os.PathLike) else npz
    n, start = int(d["grid_size"]), int(d["start"])
    cells, off = d["cells"], d["offsets"]
    out = []
    for e in range(len(off) - 1):
        seq = np.concatenate([[start], cells[off[e]:off[e + 1]]])
        out.append([(int(c % n), int(c // n)) for c in seq])
    return out


def _visits(case, cells, types, offsets, first_episode: int) -> tuple[np.ndarray, np.ndarray]:
    c, shape = case.n_cells, case.shape
    start = case.cell(case.start)
    seg = slice(offsets[first_episode], offsets[-1])
    counts = np.bincount(cells[seg], minlength=c)
    counts[start] += len(offsets) - 1 - first_episode
    # the cell each move was taken from: the previous cell entered, or S on an episode's first
    frm = np.empty_like(cells)
    frm[1:] = cells[:-1]
    frm[offsets[:-1][offsets[:-1] < len(cells)]] = start
    by_type = np.stack([np.bincount(frm[seg][types[seg] == t], minlength=c)
                        for t in range(3)])
    return counts.reshape(shape), by_type.reshape(3, *shape)


def write_run(result, hyper, directory, meta: dict, greedy: dict | None = None) -> None:
    """Write every file of one finished run (``run.json`` last); ``greedy`` is its
    ``greedy.json`` (:func:`raddqn.agent.greedy.greedy_summary`), needed when it completed."""
    d = Path(directory)
    case = result.case
    steps = result.logs[:, LOG_COLUMN["steps"]].astype(np.int64)
    offsets = np.concatenate([[0], np.cumsum(steps)]).astype(np.int64)
    cells = (result.codes // 4).astype(np.int16)
    types = (result.codes % 4).astype(np.int8)
    if result.status == "complete":
        _write_text(d / "episodes.csv", episodes_table(result.logs))
        floors = {} if result.floors is None else {"floors": result.floors}
        _write_npz(d / "trajectories.npz", cells=cells, types=types, offsets=offsets,
                   start=np.int64(case.cell(case.start)), grid_size=np.int64(case.grid_size),
                   **floors)
        n_ep = len(steps)
        all_v, by_type = _visits(case, cells, types, offsets, 0)
        last_v, _ = _visits(case, cells, types, offsets, n_ep - max(1, n_ep // 10))
        _write_npz(d / "visits.npz", all=all_v, last10=last_v, action_types=by_type)
        atomic_write(d / "model.pt", lambda t: torch.save(result.params, t))
        write_greedy(d, greedy)
    info = {
        "run": result.spec.name, "case": case.to_dict(), "exploration": result.spec.exploration,
        "sync": result.spec.sync, "seed": result.spec.seed,
        **({} if result.spec.family is None else
           {"family": result.spec.family, "split": result.spec.split}),
        "hyper": hyper.to_dict(),
        "status": result.status, "error": result.error, "moves": result.moves,
        "episodes": len(steps),
        "versions": {"python": platform.python_version(), "torch": torch.__version__,
                     "numpy": np.__version__, "raddqn": __version__},
        **meta,
    }
    _write_text(d / "run.json", json.dumps(info, indent=1) + "\n")
    if result.status == "complete":
        for name in (CHECKPOINT, PROGRESS):
            (d / name).unlink(missing_ok=True)


def write_greedy(directory, greedy: dict) -> None:
    _write_text(Path(directory) / "greedy.json", json.dumps(greedy, indent=1) + "\n")


def write_progress(directory, episodes: int) -> None:
    """Note how many episodes a run in training has done (read by :func:`run_progress`)."""
    _write_text(Path(directory) / PROGRESS, json.dumps({"episodes": episodes}) + "\n")


def save_checkpoint(directory, state: dict) -> None:
    atomic_write(Path(directory) / CHECKPOINT, lambda t: torch.save(state, t))


class CheckpointError(ValueError):
    """A checkpoint that cannot be read (truncated, or not one of ours)."""


def load_checkpoint(directory) -> dict | None:
    """A run directory's checkpoint, None when it has none; an unreadable one raises
    :class:`CheckpointError` naming the file."""
    p = Path(directory) / CHECKPOINT
    if not p.exists():
        return None
    try:
        st = torch.load(p, weights_only=True)
    except Exception as e:  # a truncated or foreign file: zip, pickle or torch errors alike
        raise CheckpointError(f"{p}: unreadable checkpoint ({type(e).__name__}); delete it to "
                              "train this run from its start") from None
    if not isinstance(st, dict) or "scalars" not in st or "identity" not in st:
        raise CheckpointError(f"{p}: not a raddqn checkpoint; delete it to train this run "
                              "from its start")
    return st


def run_progress(root) -> list[dict]:
    """Where every run under ``root`` (``results/runs``) stands: one dict per run directory
    with ``run``, ``state`` (complete, error, running: it has noted progress or saved a
    checkpoint, "unreadable checkpoint", or started), ``episodes`` done (from run.json, else the newer of progress.json
    and the checkpoint) and ``updated`` (mtime, s)."""
    rows = []
    for d in sorted(Path(root).glob("*/*-*/seed*")):
        if not d.is_dir():
            continue
        run = "/".join(d.parts[-3:])
        info_p, ck, note = d / "run.json", d / CHECKPOINT, d / PROGRESS
        if info_p.exists():
            info = json.loads(info_p.read_text())
            state = "complete" if info.get("status") == "complete" else "error"
            rows.append({"run": run, "state": state, "episodes": int(info.get("episodes", 0)),
                         "updated": info_p.stat().st_mtime})
        elif note.exists() and (not ck.exists() or note.stat().st_mtime >= ck.stat().st_mtime):
            rows.append({"run": run, "state": "running",
                         "episodes": int(json.loads(note.read_text())["episodes"]),
                         "updated": note.stat().st_mtime})
        elif ck.exists():
            try:
                episodes, state = int(torch.load(ck, weights_only=True, mmap=True)["ep"]), "running"
            except Exception:  # truncated or foreign: shown, not fatal (train-batch names it)
                episodes, state = 0, "unreadable checkpoint"
            rows.append({"run": run, "state": state, "episodes": episodes,
                         "updated": ck.stat().st_mtime})
        else:
            rows.append({"run": run, "state": "started", "episodes": 0,
                         "updated": d.stat().st_mtime})
    return rows
