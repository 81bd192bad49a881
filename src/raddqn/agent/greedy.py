"""The trained policy's path: the paper's "connect the most visited states", made exact.

After training, the final online network walks greedily from S (argmax of Q over the valid
moves, at most ``max_moves + 1`` moves). The release has no code for this step; what the walk
feeds the network is our choice, stated in ``docs/fidelity.md`` (row "greedy path after
training"). :func:`greedy_summary` is what a run's ``greedy.json`` holds, and :func:`regreedy`
rewrites that file for a finished run from its saved network (``raddqn regreedy``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch

from ..world.cases import Case
from ..world.core import GridBatch, observation_size
from ..world.floors import resolve_case
from ..world.reward import discounted_return
from .hyper import Hyper
from .qnet import STATE_DICT_NAMES, state_dict_problem
from .run_files import write_greedy

__all__ = ["GREEDY_OBSERVATIONS", "greedy_path", "greedy_summary", "recompute_greedy", "regreedy"]

GREEDY_OBSERVATIONS = ("mean", "noisy", "clean")


def greedy_path(params: dict[str, torch.Tensor], case: Case, hyper: Hyper | None = None,
                observation: str = "mean", generator: torch.Generator | None = None):
    """The final policy's greedy walk from S: argmax over valid moves, at most max_moves + 1
    moves. Returns (cells [(x, y)], rewards, won).

    The network only ever saw noisy observations after the first move of an episode (noise
    U[0, 1/N) on every entry, the release's rule), so the walk feeds it, after its first move:
    ``mean`` the planes plus the noise's expectation 1/(2N) (default, deterministic), ``noisy``
    the planes plus a fresh noise draw from ``generator`` (the release's environment), or
    ``clean`` the planes alone (off the training distribution: in Case III most trained
    policies then miss the exit while they reach it on the other two)."""
    if observation not in GREEDY_OBSERVATIONS:
        raise ValueError(f"observation must be one of {GREEDY_OBSERVATIONS}, got {observation!r}")
    h = hyper or Hyper()
    env = GridBatch([case], h.reward_config(), h.max_moves, observation=h.observation)
    W = [params[k].double() for k in STATE_DICT_NAMES]
    path, rewards = [case.start], []
    x = env.observe()[0].double()  # the first observation of an episode is noise-free
    while True:
        h1 = torch.nn.functional.leaky_relu(W[0] @ x + W[1], h.leaky_slope)
        h2 = torch.nn.functional.leaky_relu(W[2] @ h1 + W[3], h.leaky_slope)
        q = W[4] @ h2 + W[5]
        a = q.masked_fill(~env.mask[0], -math.inf).argmax()
        cell, r, won, fail = env.step(a[None])
        y, xx = divmod(int(cell[0]), case.grid_size)
        path.append((xx, y))
        rewards.append(float(r[0]))
        if bool(won[0]) or int(fail[0]):
            return path, rewards, bool(won[0])
        x = env.observe()[0].double()
        if observation == "mean":
            x += 0.5 / case.grid_size
        elif observation == "noisy":
            x += torch.rand(x.shape, generator=generator, dtype=torch.float32).double() / case.grid_size


def greedy_summary(params: dict[str, torch.Tensor], case: Case, hyper: Hyper | None = None,
                   seed: int = 0, noisy_walks: int = 20) -> dict:
    """What ``greedy.json`` holds: the ``mean``-observation greedy path with its returns, and
    the share of ``noisy_walks`` walks with the release's observation noise (a stream seeded
    with ``seed``) that reach the exit."""
    h = hyper or Hyper()
    path, rewards, won = greedy_path(params, case, h)
    gen = torch.Generator().manual_seed(seed)
    noisy = [greedy_path(params, case, h, "noisy", gen)[2] for _ in range(noisy_walks)]
    return {"path": [list(p) for p in path], "steps": len(rewards), "won": won,
            "rewards": rewards, "return": float(sum(rewards)),
            "discounted_return": discounted_return(rewards, h.gamma),
            "reward_per_step": float(sum(rewards)) / len(rewards), "observation": "mean",
            "noisy_walks": noisy_walks, "noisy_win_rate": sum(noisy) / noisy_walks}


def recompute_greedy(directory) -> dict:
    """A finished run's ``greedy.json`` computed again from its ``model.pt`` and ``run.json``
    (the trained weights, case and hyperparameters) with the current greedy-walk rule; nothing
    is written. A bad file raises ``ValueError`` with one line naming it."""
    d = Path(directory)
    info_p, model_p = d / "run.json", d / "model.pt"
    try:
        info = json.loads(info_p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{info_p}: not a readable run.json ({e})") from None
    if not isinstance(info, dict) or not {"case", "hyper", "seed", "status"} <= set(info):
        raise ValueError(f"{info_p}: not a run.json (needs case, hyper, seed and status)")
    if info["status"] != "complete":
        raise ValueError(f"{d}: run is not complete (status {info['status']!r})")
    try:
        case, h = resolve_case(info["case"]), Hyper.from_dict(info["hyper"])
        seed = int(info["seed"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"{info_p}: {e}") from None
    try:
        params = torch.load(model_p, weights_only=True)
    except Exception as e:  # a truncated or foreign file: zip, pickle or torch errors alike
        raise ValueError(f"{model_p}: not a readable model ({type(e).__name__}: "
                         f"{str(e).splitlines()[0] if str(e) else 'no detail'})") from None
    problem = state_dict_problem(params, observation_size(case, h.observation), h.hidden)
    if problem:
        raise ValueError(f"{model_p}: not this run's network: {problem}")
    return greedy_summary(params, case, h, seed=seed)


def regreedy(directory) -> dict:
    """Rewrite a finished run's ``greedy.json`` (:func:`recompute_greedy`)."""
    g = recompute_greedy(directory)
    write_greedy(Path(directory), g)
    return g
