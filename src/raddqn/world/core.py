"""Batched grid dynamics: R independent floors stepping in lockstep as tensors.

This is the single implementation of the transition rules (paper section II-B-1, as the
authors' release does them): :class:`GridBatch` over R floors as tensors, which the trainer
steps with one environment per run; :class:`GridArrays`, the same rules over a batch's lanes
as NumPy arrays, which the native vector environment steps with one lane per sub-environment;
and :class:`GridLane`, the same rules for one lane of a batch in scalar Python, which the
Gymnasium class :class:`raddqn.world.env.RadGridEnv` steps (the batch builds the tables all
three read; ``tests/test_core.py`` checks them bit for bit against the batch).

Rules:
- Eight moves, :data:`ACTIONS`, in the release's order mapped into the paper frame.
- A move is valid when its target is inside the grid, is not a source or a wall and was not
  visited in this episode (the start counts as visited).
- After each move: the episode is won on entering the exit; otherwise it fails when the move
  counter exceeds ``max_moves`` (right after move 31 for 30) or when the new cell has no valid
  move (a dead end). The win test comes first, so reaching the exit on move 31 is a win.
- Observation (``observation="sources"``, the default, the paper's): one 0/1 plane of N x N
  per piece in the order player, goal, source 1..K, flattened to (K + 2) N^2; planes are
  indexed ``y * N + x`` (N x M, ``y * N + x``, on a rectangular floor of width N).
  ``observation="planes"``: the :data:`PLANES`, six planes whatever the number of sources, so
  that one network can play floors with different source counts (:func:`observation_planes`).
  Noise is supplied by the caller (uniform in [0, 1/N) after every move in the release; none
  on the first observation), so the dynamics hold no random state.

The rules' constants and everything that needs no tensors (the moves, the move limit, the
planes and observation sizes, the neighbour table, the text map) live in
:mod:`raddqn.world.grid`, which this module re-exports, so that reading a floor needs no torch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from .cases import Case
from .grid import (  # the rules' constants and layout, re-exported for GridBatch's users
    ACTION_NAMES,
    ACTIONS,
    FAIL_DEAD_END,
    FAIL_MOVE_LIMIT,
    FAIL_NONE,
    MAX_MOVES,
    OBSERVATION_NOISE,
    OBSERVATIONS,
    PLANES,
    check_observation,
    neighbour_table,
    observation_planes,
    observation_size,
    render_ascii,
)
from .reward import RewardConfig, exposure_field, reward_field

__all__ = ["ACTIONS", "ACTION_NAMES", "GridBatch", "GridArrays", "GridLane", "FAIL_NONE", "FAIL_MOVE_LIMIT",
           "FAIL_DEAD_END",
           "render_ascii", "MAX_MOVES", "OBSERVATION_NOISE", "OBSERVATIONS", "PLANES",
           "observation_planes", "observation_size", "neighbour_table"]


class GridBatch:
    """R floors of the same shape and source count (cases may differ run by run; walls
    too). With ``observation="planes"`` (:data:`PLANES`) the source counts may differ.

    A lane may change its floor in place (:meth:`set_floors`, :meth:`set_floor`; the
    per-floor tables are :data:`FLOOR_TABLES`), for a new floor each episode."""

    #: the per-floor tables of a lane (what a lane's floor change copies, :meth:`set_floors`)
    FLOOR_TABLES = ("passable", "open_moves", "reward_table", "exposure_table", "start", "exit",
                    "base_obs")

    def __init__(
        self,
        cases: Sequence[Case],
        reward: RewardConfig | None = None,
        max_moves: int = MAX_MOVES,
        device: str | torch.device = "cpu",
        dtype: torch.dtype = torch.float32,
        observation: str = "sources",
    ):
        if not cases:
            raise ValueError("GridBatch needs at least one case")
        check_observation(observation)
        n, m, k = cases[0].width, cases[0].height, cases[0].n_sources
        if any((c.width, c.height) != (n, m) for c in cases):
            raise ValueError("all cases of a batch need the same grid size and source count")
        if observation == "sources" and any(c.n_sources != k for c in cases):
            raise ValueError("all cases of a batch need the same grid size and source count "
                             "(or observation='planes')")
        reward = reward or RewardConfig()
        self.cases, self.reward_cfg, self.max_moves = list(cases), reward, max_moves
        self.R, self.N, self.K, self.C = len(cases), n, k, n * m
        self.observation = observation
        self.obs_dim = observation_size(cases[0], observation)
        self.device, self.dtype = torch.device(device), dtype
        dev = self.device

        nbr = torch.as_tensor(neighbour_table(n, m), device=dev)
        self.nbr = nbr
        self.nbr_in = nbr >= 0
        self.nbr_safe = nbr.clamp(min=0)
        # once per distinct floor: a batch's runs often share one (30 runs of one floor), and
        # on a shielded floor the field's wall crossings cost most of building its tables
        field_of: dict[Case, np.ndarray] = {}
        for c in cases:
            if c not in field_of:
                field_of[c] = exposure_field(c, reward.gamma_const)
        fields = [field_of[c] for c in cases]
        expo = np.stack([f.ravel() for f in fields])
        rew = np.stack([reward_field(c, reward, f).ravel()
                        for c, f in zip(cases, fields, strict=True)])
        passable = np.stack([c.passable().ravel() for c in cases])  # not a source or wall
        self.passable = torch.as_tensor(passable, device=dev)
        # (R, C, 8): the move stays inside the grid and does not enter a source or a wall
        # (fixed per floor); only the visited test changes during an episode
        self.open_moves = self.nbr_in & self.passable[:, self.nbr_safe]
        # Source and wall cells are never entered; keep their entries finite but meaningless.
        self.reward_table = torch.as_tensor(np.where(passable, rew, 0.0), dtype=dtype,
                                            device=dev)
        self.exposure_table = torch.as_tensor(np.where(passable, expo, 0.0),
                                              dtype=dtype, device=dev)
        self.start = torch.tensor([c.cell(c.start) for c in cases], device=dev)
        self.exit = torch.tensor([c.cell(c.exit) for c in cases], device=dev)
        rows = torch.arange(self.R, device=dev)
        if observation == "planes":
            base = torch.as_tensor(np.stack([observation_planes(c, e) for c, e in
                                             zip(cases, expo, strict=True)]),
                                   dtype=dtype, device=dev)
        else:
            base = torch.zeros(self.R, k + 2, self.C, dtype=dtype, device=dev)
            base[rows, 1, self.exit] = 1
            for i in range(k):
                src = torch.tensor([c.cell(c.sources[i].pos) for c in cases], device=dev)
                base[rows, 2 + i, src] = 1
        self.base_obs = base.reshape(self.R, self.obs_dim)
        self._rows = rows
        self._one = torch.ones((), dtype=dtype, device=dev)

        self.pos = self.start.clone()
        self.visited = torch.zeros(self.R, self.C, dtype=torch.bool, device=dev)
        self.moves = torch.zeros(self.R, dtype=torch.long, device=dev)
        self.reset()

    # -- state ---------------------------------------------------------------------------
    def reset(self, which: torch.Tensor | None = None) -> None:
        """Put the runs selected by the boolean mask ``which`` (all if None) back on S."""
        if which is None:
            which = torch.ones(self.R, dtype=torch.bool, device=self.device)
        self.pos = torch.where(which, self.start, self.pos)
        self.moves = torch.where(which, 0, self.moves)
        fresh = torch.zeros_like(self.visited)
        fresh[self._rows, self.start] = True
        self.visited = torch.where(which[:, None], fresh, self.visited)
        self.mask = self.valid_mask()

    def select(self, lanes: torch.Tensor) -> None:
        """Keep only the given lanes (indices), in that order."""
        for name in ("passable", "open_moves", "reward_table", "exposure_table", "start", "exit",
                     "base_obs", "pos", "visited", "moves", "mask"):
            setattr(self, name, getattr(self, name)[lanes])
        self.cases = [self.cases[i] for i in lanes.tolist()]
        self.R = len(self.cases)
        self._rows = torch.arange(self.R, device=self.device)

    def floor_tables(self, lane: int = 0) -> tuple[torch.Tensor, ...]:
        """Lane ``lane``'s floor tables, :data:`FLOOR_TABLES` in order (views)."""
        return tuple(getattr(self, name)[lane] for name in self.FLOOR_TABLES)

    def tables_of(self, case: Case) -> tuple[torch.Tensor, ...]:
        """The floor tables of ``case`` built as this batch builds its own (reward, move
        limit, observation, device, dtype), for :meth:`set_floors`."""
        one = GridBatch([case], self.reward_cfg, self.max_moves, self.device, self.dtype,
                        observation=self.observation)
        return one.floor_tables(0)

    def set_floors(self, lanes: Sequence[int], cases: Sequence[Case],
                   tables: Sequence[Sequence[torch.Tensor]] | None = None) -> None:
        """Lanes ``lanes`` play ``cases`` from now on: their floor tables (:data:`FLOOR_TABLES`,
        ``tables[i]`` for lane ``lanes[i]`` as :meth:`tables_of` builds them; built here if
        None) are copied into the batch's in place, one copy per table for all the lanes (the
        tensors stay the same objects, so views and pointers of them stay valid). A floor must
        have the batch's grid size (and source count, with the ``sources`` observation). The
        lanes' position, visited cells and mask are left as they are: call :meth:`reset` for
        them next, which puts them on their new floors' S."""
        lanes = [int(i) for i in lanes]
        if len(cases) != len(lanes) or (tables is not None and len(tables) != len(lanes)):
            raise ValueError("set_floors: one case (and tables) per lane")
        if not lanes:
            return
        for c in cases:
            if (c.width, c.height) != (self.N, self.C // self.N) or (
                    self.observation == "sources" and c.n_sources != self.K):
                raise ValueError(f"floor {c.id}: a lane of this batch plays {self.N} x "
                                 f"{self.C // self.N} floors"
                                 + (f" of {self.K} sources" if self.observation == "sources"
                                    else ""))
        if tables is None:
            tables = [self.tables_of(c) for c in cases]
        idx = torch.tensor(lanes, device=self.device)
        for j, name in enumerate(self.FLOOR_TABLES):
            getattr(self, name)[idx] = torch.stack([t[j] for t in tables]).to(self.device)
        for i, c in zip(lanes, cases, strict=True):
            self.cases[i] = c

    def set_floor(self, lane: int, case: Case,
                  tables: Sequence[torch.Tensor] | None = None) -> None:
        """Lane ``lane`` plays ``case`` from its next :meth:`reset` (:meth:`set_floors`)."""
        self.set_floors([lane], [case], None if tables is None else [tables])

    def valid_mask(self) -> torch.Tensor:
        """``(R, 8)`` boolean: the moves allowed from the current cells."""
        open_now = self.open_moves[self._rows, self.pos]
        return open_now & ~self.visited.gather(1, self.nbr_safe[self.pos])

    def target(self, actions: torch.Tensor) -> torch.Tensor:
        """Cells the moves ``actions`` lead to (only meaningful for valid moves)."""
        return self.nbr_safe[self.pos, actions]

    def peek(self, actions: torch.Tensor) -> torch.Tensor:
        """Reward the moves would earn, without moving (the restricted explorations' test)."""
        return self.reward_table.gather(1, self.target(actions)[:, None])[:, 0]

    def observe(self, noise: torch.Tensor | None = None,
                out: torch.Tensor | None = None) -> torch.Tensor:
        """``(R, obs_dim)`` observation of the current state, plus ``noise`` if given: a new
        tensor, or written into ``out`` (an ``(R, obs_dim)`` tensor of the batch's dtype) and
        that returned."""
        if out is None:
            obs = self.base_obs.clone() if noise is None else self.base_obs + noise
        else:
            obs = out.copy_(self.base_obs) if noise is None else torch.add(self.base_obs, noise,
                                                                           out=out)
        obs = obs.index_put_((self._rows, self.pos), self._one, accumulate=True)
        if self.observation == "planes":  # the visited plane, after the agent's
            at = PLANES.index("visited") * self.C
            obs[:, at:at + self.C] += self.visited.to(self.dtype)
        return obs

    def step(self, actions: torch.Tensor):
        """Move every run by its (valid) action.

        Returns ``(cell, reward, won, fail)``: the cell entered, its reward, whether it is the
        exit, and the failure code (``FAIL_NONE``, ``FAIL_MOVE_LIMIT``, ``FAIL_DEAD_END``).
        ``self.mask`` is updated to the new cell's valid moves.
        """
        cell = self.target(actions)
        self.pos = cell
        self.visited[self._rows, cell] = True
        self.moves = self.moves + 1
        self.mask = self.valid_mask()
        reward = self.reward_table.gather(1, cell[:, None])[:, 0]
        won = cell == self.exit
        # FAIL_MOVE_LIMIT (1) over the move limit, else FAIL_DEAD_END (2) with no valid move;
        # FAIL_NONE (0) on a win
        over = self.moves > self.max_moves
        fail = (over | ~self.mask.any(1)).long() * (2 - over.long()) * (~won)
        return cell, reward, won, fail


class GridArrays:
    """The lanes of a CPU :class:`GridBatch` stepped as NumPy arrays, in place: the same rules
    as :meth:`GridBatch.reset`, :meth:`GridBatch.step` and :meth:`GridBatch.observe`, bit for
    bit (``tests/test_core.py``), in a dozen NumPy operations a step where the batch's torch
    operations cost microseconds of dispatch each (what the native vector environment,
    :mod:`raddqn.world.vector_env`, steps: docs/benchmark.md).

    The floor tables are views of the batch's tensors, so a lane's floor change
    (:meth:`GridBatch.set_floors`, in place) reaches them; make this after any
    :meth:`GridBatch.select`. The state, ``pos``, ``moves``, ``visited`` and ``mask``, is this
    object's own (the batch's is left as it was), changed in place.
    """

    def __init__(self, batch: GridBatch):
        if batch.device.type != "cpu":
            raise ValueError("GridArrays: the batch must be on the CPU")
        self.R, self.C, self.obs_dim = batch.R, batch.C, batch.obs_dim
        self.max_moves = batch.max_moves
        self.nbr = batch.nbr_safe.numpy()                      # (C, 8), shared by the lanes
        self._nbr_flat = self.nbr.reshape(-1)
        tables = {name: getattr(batch, name).numpy() for name in GridBatch.FLOOR_TABLES}
        for name, t in tables.items():  # views of the batch's memory, not copies
            if not t.flags.c_contiguous:
                raise ValueError(f"GridArrays: the batch's {name} is not contiguous (the "
                                 "flat views below would be copies)")
        self.open_moves, self.reward_table = tables["open_moves"], tables["reward_table"]
        self.exposure_table, self.base_obs = tables["exposure_table"], tables["base_obs"]
        self.start, self.exit = tables["start"], tables["exit"]
        self._open_flat = self.open_moves.reshape(self.R * self.C, 8)
        self._reward_flat = self.reward_table.reshape(-1)
        self._exposure_flat = self.exposure_table.reshape(-1)
        self.rows = np.arange(self.R)
        self._row_c = self.rows * self.C
        self._visited_at = PLANES.index("visited") * self.C \
            if batch.observation == "planes" else None
        self.pos = self.start.copy()
        self.moves = np.zeros(self.R, dtype=np.int64)
        self.visited = np.zeros((self.R, self.C), dtype=bool)
        self._visited_flat = self.visited.reshape(-1)
        self.mask = np.zeros((self.R, 8), dtype=bool)
        self._mask_bytes = self.mask.view(np.uint64)  # (R, 1): the mask's 8 bytes as a word
        self._row_d = self.rows * self.obs_dim
        self.restart(self.rows)

    def _valid(self, lanes: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """(len(lanes), 8): the moves allowed from ``cells`` (:meth:`GridBatch.valid_mask`)."""
        at = lanes * self.C  # (np.take: a gather without fancy indexing's overhead)
        return np.take(self._open_flat, at + cells, axis=0) & ~np.take(
            self._visited_flat, at[:, None] + np.take(self.nbr, cells, axis=0))

    def restart(self, lanes: np.ndarray) -> None:
        """Put the lanes ``lanes`` (indices) back on S (:meth:`GridBatch.reset`)."""
        start = self.start[lanes]
        self.pos[lanes] = start
        self.moves[lanes] = 0
        self.visited[lanes] = False
        self._visited_flat[lanes * self.C + start] = True
        self.mask[lanes] = self._valid(lanes, start)

    def reset(self, which: np.ndarray | None = None) -> None:
        """Put the lanes selected by the boolean mask ``which`` (all if None) back on S."""
        self.restart(self.rows if which is None else np.flatnonzero(which))

    def exposure(self, cells: np.ndarray) -> np.ndarray:
        """Each lane's exposure at its cell in ``cells``, in the batch's dtype."""
        return np.take(self._exposure_flat, self._row_c + cells)

    def step(self, actions: np.ndarray):
        """Move every lane by its (valid) action: ``(cell, reward, won, fail)`` as NumPy
        arrays, as :meth:`GridBatch.step` gives them (reward in the batch's dtype)."""
        cell = np.take(self._nbr_flat, self.pos * 8 + actions)
        self.pos[:] = cell
        at = self._row_c + cell
        np.put(self._visited_flat, at, True)
        self.moves += 1
        self.mask[:] = self._valid(self.rows, cell)
        reward = np.take(self._reward_flat, at)
        won = cell == self.exit
        over = self.moves > self.max_moves
        some_move = self._mask_bytes[:, 0] != 0  # mask.any(1): the 8 booleans as one word
        fail = np.where(won, FAIL_NONE, np.where(over, FAIL_MOVE_LIMIT, np.where(
            some_move, FAIL_NONE, FAIL_DEAD_END)))
        return cell, reward, won, fail

    def observe(self, noise: np.ndarray | None = None,
                out: np.ndarray | None = None) -> np.ndarray:
        """``(R, obs_dim)`` observation of the state, plus ``noise`` (an array of the batch's
        dtype) if given: a new array, or written into ``out`` and that returned
        (:meth:`GridBatch.observe`)."""
        base = self.base_obs
        if out is not None and not (out.flags.c_contiguous and out.shape == base.shape):
            raise ValueError(f"GridArrays.observe: out must be a C-contiguous {base.shape} array")
        if out is None:
            obs = base.copy() if noise is None else base + noise
        elif noise is None:
            np.copyto(out, base)
            obs = out
        else:
            obs = np.add(base, noise, out=out)
        flat, at = obs.reshape(-1), self._row_d + self.pos
        np.put(flat, at, np.take(flat, at) + obs.dtype.type(1))  # the agent's cell
        if self._visited_at is not None:  # the visited plane, after the agent's
            at = self._visited_at
            obs[:, at:at + self.C] += self.visited
        return obs


class GridLane:
    """One lane of a :class:`GridBatch` stepped with scalar Python: the same rules as
    :meth:`GridBatch.reset`, :meth:`GridBatch.step` and :meth:`GridBatch.observe` for one
    floor, on plain copies of the lane's tables (read once, here), without a tensor operation
    per step (a one-lane batch spends tens of microseconds a step in small tensor operations;
    this is what :class:`raddqn.world.env.RadGridEnv` steps). ``tests/test_core.py`` checks
    the two bit for bit on random walks (invalid moves are the caller's to replace, as
    with the batch).

    State: ``pos`` (the cell), ``moves``, ``visited`` (a list of C booleans) and ``mask``
    (the 8 valid moves from ``pos``, a list of booleans); ``reward`` and ``exposure`` are the
    lane's tables as Python floats (the batch's dtype rounded, as ``float(tensor)`` gives
    them).
    """

    def __init__(self, batch: GridBatch, lane: int = 0):
        i = lane
        self.N, self.C, self.obs_dim = batch.N, batch.C, batch.obs_dim
        self.max_moves, self.observation = batch.max_moves, batch.observation
        self.nbr = batch.nbr_safe.tolist()                 # (C, 8) target cells
        self.open_moves = batch.open_moves[i].tolist()     # (C, 8) inside, not a source/wall
        self.reward = batch.reward_table[i].tolist()
        self.exposure = batch.exposure_table[i].tolist()
        self.start, self.exit = int(batch.start[i]), int(batch.exit[i])
        self.base_obs = batch.base_obs[i].numpy().copy()
        self.dtype = self.base_obs.dtype
        # observe(): the agent plane is the first of both observations; the visited plane's
        # offset with "planes". Both planes are 0 in base_obs, so the state's ones can be
        # written into a copy of it (``_clean``) and the noise added after: x + 1 == 1 + x.
        self._visited_at = PLANES.index("visited") * self.C if self.observation == "planes" \
            else None
        self.reset()

    def reset(self) -> None:
        """Back on S, S the only visited cell (:meth:`GridBatch.reset`)."""
        self.pos, self.moves = self.start, 0
        self.visited = [False] * self.C
        self.visited[self.start] = True
        self.mask = self._valid()
        self._clean = clean = self.base_obs.copy()
        clean[self.start] = 1
        if self._visited_at is not None:
            clean[self._visited_at + self.start] = 1

    def _valid(self) -> list[bool]:
        # GridBatch.valid_mask: an open move onto a cell not visited
        visited = self.visited
        return [o and not visited[t]
                for o, t in zip(self.open_moves[self.pos], self.nbr[self.pos], strict=True)]

    def step(self, action: int) -> tuple[int, float, bool, int]:
        """Move by the (valid) ``action``: ``(cell, reward, won, fail)`` as
        :meth:`GridBatch.step` gives them for one lane, as Python scalars."""
        old = self.pos
        cell = self.pos = self.nbr[old][action]
        self.visited[cell] = True
        self.moves += 1
        self.mask = self._valid()
        won = cell == self.exit
        if won:
            fail = FAIL_NONE
        elif self.moves > self.max_moves:
            fail = FAIL_MOVE_LIMIT
        elif not any(self.mask):
            fail = FAIL_DEAD_END
        else:
            fail = FAIL_NONE
        clean = self._clean
        clean[old] = 0
        clean[cell] = 1
        if self._visited_at is not None:
            clean[self._visited_at + cell] = 1
        return cell, self.reward[cell], won, fail

    def observe(self, noise: np.ndarray | None = None) -> np.ndarray:
        """``(obs_dim,)`` observation of the state, plus ``noise`` (an array of ``obs_dim``
        in the lane's dtype) if given: a new array (:meth:`GridBatch.observe`)."""
        return self._clean.copy() if noise is None else self._clean + noise

