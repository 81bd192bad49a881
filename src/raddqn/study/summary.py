"""Tidy tables of finished runs (the workflow's aggregation stage).

:func:`summarize_case` reads every run directory of one case and returns two pandas tables:

- ``episodes``: one row per episode per run (the run's ``episodes.csv`` with the run's keys, and
  the Fréchet distance of the episode's trajectory to the Dijkstra path, the nearest one when
  several paths tie, and then also to each tied path: ``frechet_path1``, ``frechet_path2``...);
- ``runs``: one row per run with its final statistics, the greedy path of
  the final policy, Fréchet statistics, convergence statistics, the DNC flag and the case's
  ground-truth values beside them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..agent.fingerprint import fingerprint_id
from ..agent.hyper import Hyper
from ..agent.run_files import episode_paths
from .defaults import DNC_LAST_EPISODES, DNC_MIN_WIN_RATE, EARLY_FRACTION, NEAR, WINDOW
from .metrics import frechet_many
from .stats import convergence_episode, moving_average

__all__ = ["KEYS", "summarize_run", "summarize_case"]

KEYS = ["case", "exploration", "sync", "seed"]


def _frechet_each(paths, references) -> np.ndarray:
    """(len(references), len(paths)) Fréchet distances of every path to every reference."""
    return np.array([frechet_many(paths, ref) for ref in references])


def _frechet_to(paths, references) -> np.ndarray:
    return _frechet_each(paths, references).min(axis=0)


def summarize_run(directory, gt: dict, window: int, dnc_last: int, dnc_win: float):
    """(run row dict, episodes DataFrame) of one finished run directory."""
    d = Path(directory)
    info = json.loads((d / "run.json").read_text())
    if info.get("status") != "complete":
        raise ValueError(f"{d}: run status is {info.get('status')!r}: {info.get('error', '')}")
    ep = pd.read_csv(d / "episodes.csv")
    greedy = json.loads((d / "greedy.json").read_text())
    want = Hyper.from_dict(info["hyper"]).objective()
    if gt.get("objective") != want:
        raise ValueError(f"{d}: the ground truth of case {gt.get('case')} is for the objective "
                         f"{gt.get('objective')}, the run's is {want}: recompute it with "
                         "raddqn ground-truth (--reward-mode, --n, --gamma, --max-moves)")
    refs = gt["dijkstra"]["paths"] or [gt["dijkstra"]["path"]]
    each = _frechet_each(episode_paths(d / "trajectories.npz"), refs)
    ep["frechet"] = each.min(axis=0)
    if len(refs) > 1:  # tied Dijkstra paths (Case V): the distance to each one
        for k, dist in enumerate(each, start=1):
            ep[f"frechet_path{k}"] = dist
    key = {"case": info["case"]["id"], "exploration": info["exploration"], "sync": info["sync"],
           "seed": int(info["seed"])}
    n = len(ep)
    last = ep.iloc[-min(dnc_last, n):]
    tenth = ep.iloc[-max(1, n // 10):]
    moves = max(int(ep["steps"].sum()), 1)
    rps = ep["return_per_step"].to_numpy()
    half = rps[n // 2:]
    early = rps[:max(1, int(round(EARLY_FRACTION * n)))]
    moving_sd = (pd.Series(half).rolling(window, min_periods=2).std().mean()
                 if len(half) > 1 else float("nan"))
    win_last = float(last["win"].mean())
    row = {
        **key,
        "status": info["status"],
        "episodes": n,
        "moves": int(info["moves"]),
        "wall_time_s": float(info.get("wall_time_s", float("nan"))),
        "device": info.get("device", ""),
        # the machine fingerprint the run was trained on (raddqn.agent.fingerprint; "" if unknown)
        "fingerprint": fingerprint_id(info["machine"]) if info.get("machine") else "",
        "mean_reward_per_step": float(ep["return_per_step"].mean()),
        "mean_return": float(ep["return"].mean()),
        "mean_discounted_return": float(ep["discounted_return"].mean()),
        "final_reward_per_step": float(moving_average(rps, window)[-1]),
        "early_reward_per_step": float(early.mean()),
        "win_rate": float(ep["win"].mean()),
        "win_rate_last": win_last,
        "mean_steps": float(ep["steps"].mean()),
        "mean_steps_win_last": float(tenth.loc[tenth["win"] == 1, "steps"].mean())
        if tenth["win"].any() else float("nan"),
        "frac_random": float(ep["n_random"].sum() / moves),
        "frac_model": float(ep["n_model"].sum() / moves),
        "frac_converted": float(ep["n_converted"].sum() / moves),
        "sync_fast": int(ep["sync_fast"].sum()),
        "sync_slow": int(ep["sync_slow"].sum()),
        "sync_regular": int(ep["sync_regular"].sum()),
        "convergence_episode": convergence_episode(rps, window),
        "moving_sd_late": float(moving_sd),
        "frechet_mean": float(ep["frechet"].mean()),
        "frechet_mean_last": float(tenth["frechet"].mean()),
        "greedy_won": bool(greedy["won"]),
        "greedy_steps": int(greedy["steps"]),
        "greedy_return": float(greedy["return"]),
        "greedy_discounted_return": float(greedy["discounted_return"]),
        "greedy_reward_per_step": float(greedy["reward_per_step"]),
        "greedy_frechet": float(_frechet_to([greedy["path"]], refs)[0]),
        "greedy_path": json.dumps(greedy["path"], separators=(",", ":")),
        "greedy_noisy_win_rate": float(greedy.get("noisy_win_rate", float("nan"))),
        "dnc": bool(win_last < dnc_win or not greedy["won"]),
        "gt_dijkstra_reward_per_step": float(gt["dijkstra"]["reward_per_step"]),
        "gt_dijkstra_discounted_return": float(gt["dijkstra"]["discounted_return"]),
        "gt_optimum_discounted_return": float(gt["optimum"]["discounted_return"]),
        "gt_optimum_certified": bool(gt["optimum"]["certified"]),
    }
    if len(refs) > 1:  # share of the last 10 % of episodes near each tied path
        for k in range(1, len(refs) + 1):
            row[f"late_near_path{k}"] = float((tenth[f"frechet_path{k}"] <= NEAR).mean())
    for k, v in reversed(key.items()):
        ep.insert(0, k, v)
    return row, ep


def summarize_case(run_dirs: Sequence, gt: dict, window: int = WINDOW,
                   dnc_last: int = DNC_LAST_EPISODES, dnc_win: float = DNC_MIN_WIN_RATE,
                   ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(runs, episodes) tables of the given run directories of one case."""
    rows, eps = [], []
    for d in run_dirs:
        row, ep = summarize_run(d, gt, window, dnc_last, dnc_win)
        rows.append(row)
        eps.append(ep)
    runs = pd.DataFrame(rows).sort_values(KEYS, kind="stable").reset_index(drop=True)
    return runs, pd.concat(eps, ignore_index=True)
