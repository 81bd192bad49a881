"""``RadGrid-v0``: the contaminated floor as a Gymnasium environment (paper section II-B).

``gymnasium.make("RadGrid-v0", case="case1")`` after ``import raddqn`` (or ``floor="FILE.yaml"``,
or ``family="rooms-16", split="train"``); the class docstring of :class:`RadGridEnv` describes
its spaces, rewards and episode ends.
"""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .cases import Case
from .core import (
    ACTIONS,
    FAIL_DEAD_END,
    FAIL_MOVE_LIMIT,
    MAX_MOVES,
    OBSERVATION_NOISE,
    OBSERVATIONS,
    GridBatch,
    GridLane,
    render_ascii,
)
from .families import FamilyError, draw_floor, family_of, floor_info, split_seeds
from .floors import load_floor, resolve_case
from .reward import RewardConfig

__all__ = ["ACTIONS", "RadGridEnv"]

_FAILURES = {FAIL_MOVE_LIMIT: "move_limit", FAIL_DEAD_END: "dead_end"}
#: the floors of a family an environment keeps built (floor and core), the least recently
#: drawn dropped first
FLOOR_CACHE = 64


class RadGridEnv(gym.Env):
    """
    The RadGrid floor: an agent walks from the entry S to the exit E of a contaminated floor
    while radioactive point sources irradiate it (paper section II-B).

    ## Description
    An N x N grid of cells in the paper's frame (x to the right, y up; 10 x 10 in every
    catalogue case, S = (0, 9) top left, E = (9, 0) bottom right) holds K point sources, each
    with a strength (``config/cases.yaml``: Cases I-V, V1-V3 and the release's layout), or a
    floor file's N x M grid with walls (``floor=``, ``docs/floors.md``), or a floor drawn from
    a generated family's split at each ``reset`` (``family=``, ``split=``). A source or wall
    cell is impassable and the agent may not revisit a cell in an episode. A thin
    wrapper of the core :mod:`raddqn.world.core` with one floor: a
    :class:`~raddqn.world.core.GridBatch` builds the floor's tables (``core``; the trainer steps
    such a batch) and a :class:`~raddqn.world.core.GridLane` over them steps the episode in
    scalar Python (``lane``), so all share one implementation of the rules.

    ## Action Space
    ``Discrete(8)``: the moves :data:`raddqn.world.core.ACTIONS` as (dx, dy), in the release's index
    order up, down, left, right, up-right, up-left, down-right, down-left. A move off the grid,
    onto a source, onto a wall or onto a visited cell is invalid (``info["action_mask"]`` and
    :meth:`action_masks` list the valid ones); an invalid action is replaced by the next valid
    one in index order, the paper's "asked to choose the next available valid action"
    (``info["invalid_action"]`` says so).

    ## Observation Space
    ``Box(0, 1 + 1/N, (D,), float32)``, two kinds (``observation=``):

    - ``"sources"`` (the default for a case or a floor file; the paper's and the release's):
      D = (K + 2) N M, one 0/1 plane each for the player, the goal and the K sources (cells
      indexed ``y * N + x``);
    - ``"planes"`` (the default, and the only one, for a family whose floors' source counts
      differ): D = 6 N M whatever K, the planes :data:`raddqn.world.core.PLANES`: ``agent``,
      ``exit``, ``walls``, ``sources`` (all K in one plane), ``visited`` (0/1 each) and
      ``exposure`` (the floor's exposure field divided by its largest value over the passable
      cells: in [0, 1], 1 on a source cell, 0 on a wall).

    Either carries uniform noise in [0, 1/N) on every entry after each move (none after
    ``reset``), as the authors' release does.

    ## Rewards
    Eq. 2 (:mod:`raddqn.world.reward`): r = n / d(p, E)^2 - sum_i Gamma S_i / d(p, s_i)^2 for the
    cell p entered (``reward_mode="release"``), or eq. 2 as printed with n / d(p, E)
    (``"paper"``); entering E earns n / 0.1 - exposure(E).

    ## Starting State
    The agent stands on S, the only visited cell; the first observation carries no noise. With
    ``family=``, ``reset(seed=...)`` first draws the floor: a seed of the split, picked
    uniformly by the environment's ``np_random`` (so ``reset(seed=s)`` gives the same floor
    for the same s, and a reset without a seed the next draw of the stream), or the seed
    ``options={"floor_seed": k}`` names (it must be in the split).

    ## Episode End
    - Termination: the agent enters E (a win; the test comes first, so E on the last allowed
      move is a win).
    - Truncation: a failure, after move ``max_moves + 1`` (31) or on a cell with no valid move
      left (``info["failure"]`` is ``"move_limit"`` or ``"dead_end"``). Failures are truncations
      because the release bootstraps through them (it stores them with done = False).

    ``info``: ``position`` (x, y), ``action_mask`` (8 ``np.int8``, 1 for a valid move, as
    ``action_space.sample(mask=...)`` takes it), ``exposure`` of the cell
    entered, ``won``, ``failure`` ("", "move_limit" or "dead_end"), ``moves``, ``floor`` (the
    floor's ``{"family", "seed", "hash"}``, :func:`raddqn.world.families.floor_info`; family
    and seed None for a floor not drawn from a family), and after a step ``action`` (the move
    made) and ``invalid_action``.

    :meth:`action_masks` returns the valid moves as 8 booleans, sb3-contrib's convention for
    MaskablePPO (through Gymnasium's wrappers: ``env.unwrapped.action_masks()`` or
    ``env.get_wrapper_attr("action_masks")()``).

    ## Arguments
    ```python
    import gymnasium as gym, raddqn
    env = gym.make("RadGrid-v0", case="case1", reward_mode="release", n=1.0, gamma_const=1.0,
                   noise=True, max_moves=30, cases_path=None, render_mode="ansi")
    env = gym.make("RadGrid-v0", floor="my_floor.yaml")
    env = gym.make("RadGrid-v0", family="rooms-16", split="train")
    ```
    - ``case``: a catalogue id, a case mapping or a :class:`raddqn.world.cases.Case` (default
      ``"case1"``).
    - ``floor``: a floor file (:func:`raddqn.world.floors.load_floor`), instead of ``case``.
    - ``family``, ``split``: a family of ``config/floors.yaml`` and its split, ``"train"``
      (the default) or ``"test"`` (the manifest's test floors), instead of ``case``.
    - ``observation``: ``"sources"`` or ``"planes"`` (above; default ``"sources"``, with
      ``family=`` ``"planes"``).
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
        case: str | Mapping | Case | None = None,
        reward_mode: str = RewardConfig.mode,
        n: float = RewardConfig.n,
        gamma_const: float = RewardConfig.gamma_const,
        noise: bool = OBSERVATION_NOISE,
        max_moves: int | None = None,
        cases_path: str | None = None,
        render_mode: str | None = None,
        floor: str | None = None,
        family: str | None = None,
        split: str | None = None,
        observation: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        given = [k for k, v in (("case", case), ("floor", floor), ("family", family))
                 if v is not None]
        if len(given) > 1:
            raise ValueError(f"RadGrid-v0: give one of case=, floor= and family=, not "
                             f"{' and '.join(f'{k}=' for k in given)}")
        if split is not None and family is None:
            raise ValueError(f"RadGrid-v0: split={split!r} needs family=")
        if observation is not None and observation not in OBSERVATIONS:
            raise ValueError(f"RadGrid-v0: observation={observation!r}: expected one of "
                             f"{', '.join(OBSERVATIONS)}")
        self.reward_cfg = RewardConfig(mode=reward_mode, n=n, gamma_const=gamma_const)
        self.noise, self.render_mode, self._max_moves = noise, render_mode, max_moves
        self.family, self.split, self.floor_seeds = None, None, None
        self._floors: dict[int, tuple[Case, GridBatch, dict, GridLane]] = {}
        self._xy_key: tuple[int, int] | None = None
        if family is not None:
            self._family(family, "train" if split is None else split, observation)
            self._use(self.floor_seeds[0])
        else:
            case = load_floor(floor) if floor is not None else resolve_case(
                "case1" if case is None else case, cases_path)
            self.observation = "sources" if observation is None else observation
            built = self._build(case)
            self._set_floor(*built, GridLane(built[1]))
        N = self.case.grid_size
        self.observation_space = spaces.Box(0.0, 1.0 + 1.0 / N, (self.core.obs_dim,), np.float32)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._done = True

    # -- floors ----------------------------------------------------------------------------
    def _family(self, family: str, split: str, observation: str | None) -> None:
        try:
            fam = family_of(family)
        except FamilyError as e:
            raise ValueError(f"RadGrid-v0: family={family!r}: {e}") from None
        if split not in ("train", "test"):
            raise ValueError(f"RadGrid-v0: split={split!r}: expected train or test")
        try:
            seeds = split_seeds(fam, split)
        except FamilyError as e:
            raise ValueError(f"RadGrid-v0: split={split!r}: {e}") from None
        lo, hi = fam.count
        if observation == "sources" and lo != hi:
            raise ValueError(f"RadGrid-v0: observation='sources' has one plane per source, "
                             f"and the floors of family {fam.name} hold {lo} to {hi} sources: "
                             f"use observation='planes' (the default with family=)")
        self.fam, self.family, self.split, self.floor_seeds = fam, fam.name, split, seeds
        self._seed_set = frozenset(seeds)
        self.observation = "planes" if observation is None else observation

    def _build(self, case: Case) -> tuple[Case, GridBatch, dict]:
        max_moves = self._max_moves
        if max_moves is None:
            max_moves = MAX_MOVES if case.max_moves is None else case.max_moves
        core = GridBatch([case], self.reward_cfg, max_moves=max_moves,
                         observation=self.observation)
        return case, core, floor_info(case)

    def _set_floor(self, case: Case, core: GridBatch, info: dict, lane: GridLane) -> None:
        # core: the floor's tables (its own state is not the episode's); lane: the episode
        self.case, self.core, self._floor_info, self.lane = case, core, info, lane
        N = case.grid_size
        self._noise_high = 1.0 / N
        if self._xy_key != (N, core.C):  # once: a family's floors share one size
            # the (x, y) of each cell, the info's position
            self._xy_key, self._xy_of = (N, core.C), [divmod(c, N)[::-1] for c in range(core.C)]

    def _use(self, floor_seed: int) -> None:
        """Play floor ``floor_seed`` of the family (built once, then kept in a cache)."""
        built = self._floors.pop(floor_seed, None)
        if built is None:
            built = self._build(draw_floor(self.fam, floor_seed)[1])
            built = (*built, GridLane(built[1]))
            if len(self._floors) >= FLOOR_CACHE:
                self._floors.pop(next(iter(self._floors)))
        self._floors[floor_seed] = built
        self._set_floor(*built)
        self.floor_seed = floor_seed

    def _xy(self) -> tuple[int, int]:
        return self._xy_of[self.lane.pos]

    def _info(self, exposure: float = 0.0, won: bool = False, failure: str = "", **kw) -> dict:
        lane = self.lane
        return {
            "position": self._xy_of[lane.pos],
            # np.int8, 1 for a valid move: the mask format of action_space.sample(mask=...)
            "action_mask": np.array(lane.mask, dtype=np.int8),
            "exposure": exposure,
            "won": won,
            "failure": failure,
            "moves": lane.moves,
            "floor": dict(self._floor_info),
            **kw,
        }

    def action_masks(self) -> np.ndarray:
        """The valid moves from the agent's cell: 8 booleans in action order (sb3-contrib's
        ``action_masks()`` for MaskablePPO; ``info["action_mask"]`` as booleans)."""
        return np.array(self.lane.mask, dtype=bool)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if self.family is not None:
            floor_seed = (options or {}).get("floor_seed")
            if floor_seed is None:
                floor_seed = self.floor_seeds[int(self.np_random.integers(len(self.floor_seeds)))]
            elif floor_seed not in self._seed_set:
                raise ValueError(f"RadGrid-v0: options floor_seed={floor_seed!r} is not a seed "
                                 f"of {self.family}'s {self.split} split")
            self._use(int(floor_seed))
        self.lane.reset()
        self._done = False
        return self.lane.observe(), self._info()

    def step(self, action):
        if self._done:
            raise RuntimeError("the episode has ended: call reset() before step()")
        a = int(action)
        lane = self.lane
        mask = lane.mask
        invalid = not mask[a]
        if invalid:  # the next valid move in index order (a dead end ends the episode earlier)
            a = next((a + i) % len(ACTIONS) for i in range(1, len(ACTIONS) + 1)
                     if mask[(a + i) % len(ACTIONS)])
        cell, reward, won, fail = lane.step(a)
        noise = None
        if self.noise:
            # Generator.uniform(0, h, D) is 0 + h * random(D), element by element (NumPy's
            # random_uniform): the same numbers, without uniform's own overhead
            noise = (self.np_random.random(lane.obs_dim) * self._noise_high).astype(lane.dtype)
        obs = lane.observe(noise)
        self._done = won or fail != 0
        info = self._info(lane.exposure[cell], won, _FAILURES.get(fail, ""), action=a,
                          invalid_action=invalid)
        return obs, reward, won, fail != 0, info

    def render(self):
        if self.render_mode != "ansi":
            return None
        return render_ascii(self.case, np.array(self.lane.visited), self._xy())
