"""What a floor's scores are measured against (docs/leaderboard.md#scores).

For each floor, under the protocol's objective (the release's reward, discount 0.9 and move cap
unless the leaderboard's hyperparameters say otherwise):

- the **optimum** (:func:`raddqn.world.ground_truth.optimum`): the largest discounted return an
  agent can collect, its path, and whether the search certified it (where it did not, the best
  return found and the bound on the rest: the score's 1 is then the best known, not proven);
- the paper's **Dijkstra** path and its exposure (eq. 3's comparison);
- the **random** valid-move policy's expected discounted return: the mean over
  :data:`RANDOM_ROLLOUTS` episodes (each move uniform over the valid moves, numpy's PCG64
  seeded with :data:`RANDOM_SEED`), with its standard error. An exact value would need a
  dynamic programme over (cell, visited set), exponential in the floor's size, so it is
  estimated; the standard error is stated beside it (about 1 % of the return on the paper's
  floors).

Returns are computed from the cell path in float64 (:func:`raddqn.world.reward.path_rewards`
and :func:`~raddqn.world.reward.discounted_return`), the arithmetic of the ground truth, so an
agent walking the certified path scores exactly 1.
"""

from __future__ import annotations

import numpy as np
import torch

from ..agent.hyper import Hyper
from ..world.budgets import BATCH_NODE_BUDGET
from ..world.core import GridBatch
from ..world.floors import floor_hash
from ..world.ground_truth import dijkstra
from ..world.ground_truth import optimum as solve
from ..world.reward import discounted_return, path_exposure, path_rewards, reward_field

__all__ = ["RANDOM_ROLLOUTS", "RANDOM_SEED", "REFERENCE_TIME_BUDGET", "floor_reference",
           "normalised", "optimum", "optimum_path", "path_score", "random_return"]

#: episodes of the random valid-move policy averaged for a floor's zero
RANDOM_ROLLOUTS = 4096
#: the seed of those episodes' generator
RANDOM_SEED = 20261218
#: seconds the optimum's search may take per floor before it stops uncertified
REFERENCE_TIME_BUDGET = 20.0

_OPTIMA: dict[tuple, dict] = {}


def _objective(hyper):
    if hyper is None:
        hyper = Hyper()
    return hyper.reward_config(), hyper.gamma, hyper.max_moves


def _moves(case, hyper) -> int:
    _, _, max_moves = _objective(hyper)
    return max_moves if case.max_moves is None else case.max_moves


def optimum(case, hyper=None) -> dict:
    """The optimum of ``case`` under ``hyper``'s objective, searched once per process."""
    cfg, gamma, _ = _objective(hyper)
    max_moves = _moves(case, hyper)
    key = (floor_hash(case), cfg, gamma, max_moves)
    if key not in _OPTIMA:
        _OPTIMA[key] = solve(case, cfg, gamma, max_moves, node_budget=BATCH_NODE_BUDGET,
                             time_budget=REFERENCE_TIME_BUDGET)
    return _OPTIMA[key]


def optimum_path(case, hyper=None) -> list[tuple[int, int]]:
    """The optimum's path as (x, y) tuples."""
    return [tuple(c) for c in optimum(case, hyper)["path"]]


def random_return(case, hyper=None, rollouts: int = RANDOM_ROLLOUTS,
                  seed: int = RANDOM_SEED) -> tuple[float, float, float]:
    """The random valid-move policy's expected discounted return on ``case``: (mean, standard
    error, share of episodes that reach E), over ``rollouts`` episodes stepped together on the
    batched core."""
    cfg, gamma, _ = _objective(hyper)
    # one floor's tables built once, then its lane repeated: the same tables in every lane
    core = GridBatch([case], cfg, _moves(case, hyper))
    core.select(torch.zeros(rollouts, dtype=torch.long))
    rew = reward_field(case, cfg).ravel().astype(np.float64)
    rng = np.random.default_rng(seed)
    done = np.zeros(rollouts, dtype=bool)
    won_any = np.zeros(rollouts, dtype=bool)
    ret = np.zeros(rollouts)
    disc = np.ones(rollouts)
    while not done.all():
        mask = core.mask.numpy()
        counts = mask.sum(1)
        k = np.floor(rng.random(rollouts) * np.maximum(counts, 1)).astype(np.int64)
        # the k-th valid move: the first index where the running count of valid moves passes k
        actions = (np.cumsum(mask, 1) > k[:, None]).argmax(1)
        cell, _, won, fail = core.step(torch.from_numpy(actions))
        live = ~done
        ret[live] += disc[live] * rew[cell.numpy()[live]]
        disc *= gamma
        ended = won.numpy() | (fail.numpy() != 0)
        won_any |= live & won.numpy()
        done |= ended
    mean = float(ret.mean())
    se = float(ret.std(ddof=1) / np.sqrt(rollouts)) if rollouts > 1 else float("nan")
    return mean, se, float(won_any.mean())


def path_score(case, path, hyper=None) -> dict:
    """Discounted return, return, moves and exposure (eq. 3's, the Dijkstra cost) of a cell path
    from S, and whether it ends on E."""
    cfg, gamma, _ = _objective(hyper)
    r = path_rewards(case, path, cfg)
    return {"discounted_return": discounted_return(r, gamma), "return": float(np.sum(r)),
            "path_length": len(path) - 1, "success": tuple(path[-1]) == tuple(case.exit),
            "exposure": path_exposure(case, path, cfg.gamma_const)}


def floor_reference(case, hyper=None) -> dict:
    """A floor's references (module docstring) as a JSON-ready dict."""
    cfg, gamma, _ = _objective(hyper)
    opt = optimum(case, hyper)
    dij = dijkstra(case, cfg, gamma, _moves(case, hyper))
    mean, se, wins = random_return(case, hyper)
    return {
        "hash": floor_hash(case),
        "optimum_return": opt["discounted_return"],
        "optimum_upper_bound": opt["upper_bound"],
        "certified": bool(opt["certified"]),
        "optimum_path": opt["path"],
        "dijkstra_exposure": dij["exposure"],
        "dijkstra_path": dij["path"],
        "random_return": mean,
        "random_return_se": se,
        "random_success": wins,
        "random_rollouts": RANDOM_ROLLOUTS,
    }


def normalised(value: float, ref: dict) -> float:
    """0 for the random policy's expected return, 1 for the optimum's."""
    span = ref["optimum_return"] - ref["random_return"]
    return float((value - ref["random_return"]) / span) if span > 0 else float("nan")

