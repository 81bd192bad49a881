"""RadDQN's six variants as leaderboard agents: our trainer (the fused step where it builds).

``raddqn-EXPLORATION-SYNC`` (:data:`raddqn.leaderboard.agents.RADDQN_AGENTS`) trains one run of
:func:`raddqn.agent.runner.train_runs` with the protocol's hyperparameters (the paper's Table I
and the release's choices, :class:`raddqn.agent.hyper.Hyper`) and a move budget: the run stops
after exactly ``budget`` environment steps (``move_budget``), its epsilon falling by
1 / ``episodes`` per episode as in the paper (``episodes`` is the protocol's, an upper bound).
On ``generalise`` it trains on the family's train split, a new floor each episode, with the
K-independent observation (``observation: planes``). The RadDQN sync is the improvised one
(Algorithm 2), its vanilla DQN the vanilla sync.

Runs of one task train together in one batch (:func:`train_together`; a run's numbers do not
depend on its batch). The run's directory holds the trainer's own files (run.json,
episodes.csv, network.pt, ...). The greedy move is the argmax of the final online network's Q
values over the valid moves.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from ..agent.hyper import LOG_COLUMN as C
from ..agent.hyper import Hyper, RunSpec
from ..agent.qnet import STATE_DICT_NAMES
from ..agent.runner import train_runs
from .agents import RADDQN_AGENTS

__all__ = ["RadDQNAgent", "make", "train_together"]


class RadDQNAgent:
    """One RadDQN variant (module docstring)."""

    privileged = False

    def __init__(self, name: str, step: str = "auto"):
        self.name = name
        self.exploration, self.sync = RADDQN_AGENTS[name]
        self.step = step
        self.weights = None

    def train(self, task, budget: int, seed: int, out_dir) -> dict:
        case = task.floors[0] if task.floors else None
        return train_together([(self, seed, out_dir, case)], task, budget)[0]

    def _load(self, params: dict, hyper) -> None:
        self.weights = [params[k].double() for k in STATE_DICT_NAMES]
        self.slope = hyper.leaky_slope

    def act(self, obs, mask, env) -> int:
        W = self.weights
        x = torch.as_tensor(np.asarray(obs), dtype=torch.float32).double()
        h1 = torch.nn.functional.leaky_relu(W[0] @ x + W[1], self.slope)
        h2 = torch.nn.functional.leaky_relu(W[2] @ h1 + W[3], self.slope)
        q = W[4] @ h2 + W[5]
        m = torch.as_tensor(np.asarray(mask, dtype=bool))
        return int(q.masked_fill(~m, -math.inf).argmax())


def _hyper(task, budget: int):
    h = task.hyper if task.hyper is not None else Hyper()
    return replace(h, move_budget=int(budget))


def train_together(runs, task, budget: int) -> list[dict]:
    """Train ``runs`` ((agent, seed, out_dir, case) of RadDQN agents; ``case`` the floor of a
    single-floor run, None on generalise) with ``task``'s hyperparameters in one batch; each
    agent keeps its final network. Returns each run's ``{"curve", "env_steps"}``."""
    h = _hyper(task, budget)
    specs = []
    for agent, seed, _, case in runs:
        if task.family is not None:
            spec = RunSpec(case, agent.exploration, agent.sync, int(seed), family=task.family,
                           split="train")
        else:
            spec = RunSpec(case, agent.exploration, agent.sync, int(seed))
        specs.append(spec)
    steps = {r[0].step for r in runs}
    results = train_runs(specs, h, out_dirs=[Path(r[2]) for r in runs],
                         step=steps.pop() if len(steps) == 1 else "auto")
    out = []
    for (agent, *_), res in zip(runs, results, strict=True):
        agent._load(res.params, h)
        logs = res.logs
        steps_done = np.cumsum(logs[:, C["steps"]]).astype(int)
        curve = [{"env_steps": int(s), "return": float(r), "won": bool(w)}
                 for s, r, w in zip(steps_done, logs[:, C["return"]], logs[:, C["win"]],
                                    strict=True)]
        out.append({"curve": curve, "env_steps": int(res.moves)})
    return out


def make(name: str, **options) -> RadDQNAgent:
    """The factory of the six variants (option: ``step``, the trainer's step)."""
    return RadDQNAgent(name, **options)
