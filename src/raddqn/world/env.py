"""``RadGrid-v0``: the contaminated floor as a Gymnasium environment (paper section II-B).

``gymnasium.make("RadGrid-v0", case="case1")`` after ``import raddqn``; the class docstring of
:class:`RadGridEnv` describes its spaces, rewards and episode ends.
"""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from .cases import Case
from .core import (
    ACTIONS,
    FAIL_DEAD_END,
    FAIL_MOVE_LIMIT,
    MAX_MOVES,
    OBSERVATION_NOISE,
    GridBatch,
    render_ascii,
)
from .floors import load_floor, resolve_case
from .reward import RewardConfig

__all__ = ["ACTIONS", "RadGridEnv"]

_FAILURES = {FAIL_MOVE_LIMIT: "move_limit", FAIL_DEAD_END: "dead_end"}


class RadGridEnv(gym.Env):
    """
    The RadGrid floor: an agent walks from the entry S to the exit E of a contaminated floor
    while radioactive point sources irradiate it (paper section II-B).

    ## Description
    An N x N grid of cells in the paper's frame (x to the right, y up; 10 x 10 in every
    catalogue case, S = (0, 9) top left, E = (9, 0) bottom right) holds K point sources, each
    with a strength (``config/cases.yaml``: Cases I-V, V1-V3 and the release's layout), or a
    floor file's N x M grid with walls (``floor=``, ``docs/floors.md``). A source or wall cell
    is impassable and the agent may not revisit a cell in an episode. A thin
    wrapper of :class:`raddqn.world.core.GridBatch` with one floor: the trainer steps the same core,
    so both share one implementation of the rules.

    ## Action Space
    ``Discrete(8)``: the moves :data:`raddqn.world.core.ACTIONS` as (dx, dy), in the release's index
    order up, down, left, right, up-right, up-left, down-right, down-left. A move off the grid,
    onto a source, onto a wall or onto a visited cell is invalid (``info["action_mask"]`` lists the valid
    ones); an invalid action is replaced by the next valid one in index order, the paper's
    "asked to choose the next available valid action" (``info["invalid_action"]`` says so).

    ## Observation Space
    ``Box(0, 1 + 1/N, ((K + 2) N^2,), float32)``: one 0/1 plane each for the player, the goal
    and the K sources (cells indexed ``y * N + x``), plus uniform noise in [0, 1/N) on every
    entry after each move (none after ``reset``), as the authors' release does.

    ## Rewards
    Eq. 2 (:mod:`raddqn.world.reward`): r = n / d(p, E)^2 - sum_i Gamma S_i / d(p, s_i)^2 for the
    cell p entered (``reward_mode="release"``), or eq. 2 as printed with n / d(p, E)
    (``"paper"``); entering E earns n / 0.1 - exposure(E).

    ## Starting State
    The agent stands on S, the only visited cell; the first observation carries no noise.

    ## Episode End
    - Termination: the agent enters E (a win; the test comes first, so E on the last allowed
      move is a win).
    - Truncation: a failure, after move ``max_moves + 1`` (31) or on a cell with no valid move
      left (``info["failure"]`` is ``"move_limit"`` or ``"dead_end"``). Failures are truncations
      because the release bootstraps through them (it stores them with done = False).

    ``info``: ``position`` (x, y), ``action_mask`` (8 ``np.int8``, 1 for a valid move, as
    ``action_space.sample(mask=...)`` takes it), ``exposure`` of the cell
    entered, ``won``, ``failure`` ("", "move_limit" or "dead_end"), ``moves``, and after a step
    ``action`` (the move made) and ``invalid_action``.

    ## Arguments
    ```python
    import gymnasium as gym, raddqn
    env = gym.make("RadGrid-v0", case="case1", reward_mode="release", n=1.0, gamma_const=1.0,
                   noise=True, max_moves=30, cases_path=None, render_mode="ansi")
    env = gym.make("RadGrid-v0", floor="my_floor.yaml")
    ```
    - ``case``: a catalogue id, a case mapping or a :class:`raddqn.world.cases.Case`.
    - ``floor``: a floor file (:func:`raddqn.world.floors.load_floor`), instead of ``case``.
    - ``reward_mode``, ``n``, ``gamma_const``: eq. 2's mode, exit weight n and constant Gamma
      (defaults: :class:`raddqn.world.reward.RewardConfig`).
    - ``noise``: the observation noise on or off.
    - ``max_moves``: an episode fails after move ``max_moves + 1`` (default: the floor's
      ``max_moves``, else :data:`raddqn.world.core.MAX_MOVES`).
    - ``cases_path``: another catalogue YAML.
    - ``render_mode``: ``"ansi"`` draws the floor as text (``S``, ``E``, source digits,
      ``X`` walls, ``A`` agent, ``o`` visited).

    ## Version History
    - v0: the initial version.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        case: str | Mapping | Case = "case1",
        reward_mode: str = RewardConfig.mode,
        n: float = RewardConfig.n,
        gamma_const: float = RewardConfig.gamma_const,
        noise: bool = OBSERVATION_NOISE,
        max_moves: int | None = None,
        cases_path: str | None = None,
        render_mode: str | None = None,
        floor: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.case = load_floor(floor) if floor is not None else resolve_case(case, cases_path)
        if max_moves is None:
            max_moves = MAX_MOVES if self.case.max_moves is None else self.case.max_moves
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
            # np.int8, 1 for a valid move: the mask format of action_space.sample(mask=...)
            "action_mask": self.core.mask[0].numpy().astype(np.int8),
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
