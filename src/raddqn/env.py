"""``RadGrid-v0``: the contaminated floor as a Gymnasium environment (paper section II-B).

An agent walks from the entry S to the exit E of an N x N floor while point sources
irradiate it. ``gymnasium.make("RadGrid-v0", case="case1")`` after ``import raddqn``.

- Observation: ``Box(0, 1 + 1/N, ((K + 2) N^2,), float32)``, one-hot planes player, goal,
  sources (indexed ``y * N + x``), plus uniform noise in [0, 1/N) after every move (none after
  ``reset``), as the authors' release does. ``noise=False`` turns the noise off.
- Actions: ``Discrete(8)``, the moves :data:`ACTIONS` as (dx, dy) in the paper frame. Moves off
  the grid, onto a source or onto a visited cell are invalid; ``info["action_mask"]`` lists the
  valid ones. An invalid action is replaced by the next valid one in index order (the paper's
  "asked to choose the next available valid action"); ``info["invalid_action"]`` says so.
- Reward: :mod:`raddqn.reward` (``reward_mode`` "release" by default, or "paper").
- Episode end: ``terminated`` on entering the exit (a win); ``truncated`` on failure, after
  move ``max_moves + 1`` or at a dead end (no valid move left). Failures are truncations
  because the release bootstraps through them (it stores them with done = False).
- ``info``: ``position`` (x, y), ``action_mask`` (8 booleans), ``exposure`` of the cell entered,
  ``won``, ``failure`` ("", "move_limit" or "dead_end"), ``moves``, ``action`` (the move made).
"""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from .cases import Case, get_case
from .core import ACTIONS, FAIL_DEAD_END, FAIL_MOVE_LIMIT, GridBatch
from .reward import RewardConfig

__all__ = ["ACTIONS", "RadGridEnv"]

_FAILURES = {FAIL_MOVE_LIMIT: "move_limit", FAIL_DEAD_END: "dead_end"}


class RadGridEnv(gym.Env):
    """The RadGrid floor; a thin wrapper of :class:`raddqn.core.GridBatch` with one floor."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        case: str | Mapping | Case = "case1",
        reward_mode: str = "release",
        n: float = 1.0,
        gamma_const: float = 1.0,
        noise: bool = True,
        max_moves: int = 30,
        cases_path: str | None = None,
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.case = get_case(case, cases_path)
        self.reward_cfg = RewardConfig(mode=reward_mode, n=n, gamma_const=gamma_const)
        self.core = GridBatch([self.case], self.reward_cfg, max_moves=max_moves)
        self.noise, self.render_mode = noise, render_mode
        N = self.case.grid_size
        self.observation_space = spaces.Box(0.0, 1.0 + 1.0 / N, (self.core.obs_dim,), np.float32)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._done = True

    def _xy(self) -> tuple[int, int]:
        y, x = divmod(int(self.core.pos[0]), self.case.grid_size)
        return x, y

    def _info(self, exposure: float = 0.0, won: bool = False, failure: str = "", **kw) -> dict:
        return {
            "position": self._xy(),
            "action_mask": self.core.mask[0].numpy().copy(),
            "exposure": exposure,
            "won": won,
            "failure": failure,
            "moves": int(self.core.moves[0]),
            **kw,
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.core.reset()
        self._done = False
        return self.core.observe()[0].numpy(), self._info()

    def step(self, action):
        if self._done:
            raise RuntimeError("the episode has ended: call reset() before step()")
        a = int(action)
        mask = self.core.mask[0].numpy()
        invalid = not mask[a]
        if invalid:  # the next valid move in index order (a dead end ends the episode earlier)
            a = next((a + i) % len(ACTIONS) for i in range(1, len(ACTIONS) + 1)
                     if mask[(a + i) % len(ACTIONS)])
        cell, reward, won, fail = self.core.step(torch.tensor([a]))
        noise = None
        if self.noise:
            noise = torch.from_numpy(self.np_random.uniform(
                0.0, 1.0 / self.case.grid_size, self.core.obs_dim).astype(np.float32))[None]
        obs = self.core.observe(noise)[0].numpy()
        won, fail = bool(won[0]), int(fail[0])
        self._done = won or fail != 0
        info = self._info(float(self.core.exposure_table[0, cell[0]]), won,
                          _FAILURES.get(fail, ""), action=a, invalid_action=invalid)
        return obs, float(reward[0]), won, fail != 0, info

    def render(self):
        if self.render_mode != "ansi":
            return None
        return render_ascii(self.case, self.core.visited[0].numpy(), self._xy())


def render_ascii(case: Case, visited=None, agent: tuple[int, int] | None = None) -> str:
    """Text map, top row y = N - 1: ``S`` entry, ``E`` exit, ``1``..``9`` sources (``#`` past
    nine), ``A`` agent, ``o`` visited, ``.`` free."""
    N = case.grid_size
    grid = [["." for _ in range(N)] for _ in range(N)]
    if visited is not None:
        for c in np.flatnonzero(visited):
            y, x = divmod(int(c), N)
            grid[y][x] = "o"
    for i, s in enumerate(case.sources):
        grid[s.pos[1]][s.pos[0]] = str(i + 1) if i < 9 else "#"
    grid[case.start[1]][case.start[0]] = "S"
    grid[case.exit[1]][case.exit[0]] = "E"
    if agent is not None and agent not in (case.start, case.exit):
        grid[agent[1]][agent[0]] = "A"
    rows = [f"{y:>2} " + " ".join(grid[y]) for y in range(N - 1, -1, -1)]
    rows.append("   " + " ".join(str(x % 10) for x in range(N)))
    return "\n".join(rows) + "\n"
