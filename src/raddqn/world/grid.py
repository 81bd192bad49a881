"""The floor's rules and layout without tensors: the eight moves, the move limit, the
observations' planes and sizes, each cell's neighbours and the text map.

:mod:`raddqn.world.core` steps floors with these rules as torch tensors (:class:`GridBatch`);
this module needs only NumPy, so that what reads a floor (the floor files, the ground truth,
the run types, the command line's ``raddqn show``) loads without torch.
"""

from __future__ import annotations

import numpy as np

from .cases import Case
from .reward import exposure_field

__all__ = ["ACTIONS", "ACTION_NAMES", "FAIL_NONE", "FAIL_MOVE_LIMIT", "FAIL_DEAD_END",
           "render_ascii", "MAX_MOVES", "OBSERVATION_NOISE", "OBSERVATIONS", "PLANES",
           "check_observation", "observation_planes", "observation_size", "neighbour_table"]

#: the move limit (the release's): an episode fails after move MAX_MOVES + 1 without reaching E
MAX_MOVES = 30
#: the release adds uniform noise in [0, 1/N) to every observation after a move
OBSERVATION_NOISE = True

#: The eight moves as (dx, dy) in the paper frame (x right, y up). Index order is the release's
#: (row, col) order up, down, left, right, up-right, up-left, down-right, down-left with
#: row = y and col = x, so the release's "up" (row - 1) is dy = -1 here.
ACTIONS: tuple[tuple[int, int], ...] = (
    (0, -1), (0, 1), (-1, 0), (1, 0), (1, -1), (-1, -1), (1, 1), (-1, 1),
)
#: The release's names for the moves (its row axis points the other way from the paper's y).
ACTION_NAMES = ("up", "down", "left", "right", "up-right", "up-left", "down-right", "down-left")

FAIL_NONE, FAIL_MOVE_LIMIT, FAIL_DEAD_END = 0, 1, 2


#: the observations: ``sources``, the paper's (K + 2) planes (player, goal, one per source),
#: and ``planes``, the fixed :data:`PLANES`, the same number for any number of sources
OBSERVATIONS = ("sources", "planes")
#: the planes of ``observation="planes"``, in order (each N x M cells, ``y * N + x``):
#: ``agent`` 1 on the agent's cell; ``exit`` 1 on E; ``walls`` 1 on a wall cell; ``sources``
#: 1 on every source cell (all sources in one plane); ``visited`` 1 on each cell visited in
#: this episode (S and the agent's cell included); ``exposure`` the floor's exposure field
#: divided by its largest value over the passable cells (so in [0, 1]; 1 on a source cell,
#: 0 on a wall cell; all 0 on a floor without sources)
PLANES = ("agent", "exit", "walls", "sources", "visited", "exposure")


def check_observation(observation: str) -> None:
    if observation not in OBSERVATIONS:
        raise ValueError(f"observation must be one of {', '.join(OBSERVATIONS)}, got "
                         f"{observation!r}")


def observation_size(case: Case, observation: str = "sources") -> int:
    """Length of a case's flattened observation, the network's input width: for ``sources``,
    (K + 2) planes of N x N (player, goal, the K sources; N x M on a rectangle); for
    ``planes``, the six :data:`PLANES`, 6 N^2 whatever K."""
    check_observation(observation)
    if observation == "planes":
        return len(PLANES) * case.n_cells
    return (case.n_sources + 2) * case.n_cells


def observation_planes(case: Case, exposure: np.ndarray | None = None) -> np.ndarray:
    """``(len(PLANES), N*M)`` float64: the fixed planes of ``observation="planes"`` for a
    floor with the agent nowhere and nothing visited (the ``agent`` and ``visited`` planes are
    0; :meth:`GridBatch.observe` fills them). ``exposure``: the floor's exposure field if
    already computed (for any Gamma, which the normalisation cancels)."""
    planes = np.zeros((len(PLANES), case.n_cells))
    at = {name: i for i, name in enumerate(PLANES)}
    planes[at["exit"], case.cell(case.exit)] = 1
    for w in case.walls:
        planes[at["walls"], case.cell(w)] = 1
    for s in case.sources:
        planes[at["sources"], case.cell(s.pos)] = 1
    passable = case.passable().ravel()
    expo = (exposure_field(case) if exposure is None else exposure).ravel()
    top = expo[passable].max() if passable.any() else 0.0
    planes[at["exposure"]] = np.where(passable, expo / top if top > 0 else 0.0, 0.0)
    for s in case.sources:
        planes[at["exposure"], case.cell(s.pos)] = 1
    return planes


def neighbour_table(n: int, m: int | None = None) -> np.ndarray:
    """``(N*M, 8)`` target cell of each move from each cell of an N (x) by M (y, default N)
    grid, -1 where it leaves the grid."""
    m = n if m is None else m
    y, x = np.divmod(np.arange(n * m), n)
    out = np.full((n * m, len(ACTIONS)), -1, dtype=np.int64)
    for a, (dx, dy) in enumerate(ACTIONS):
        tx, ty = x + dx, y + dy
        ok = (tx >= 0) & (tx < n) & (ty >= 0) & (ty < m)
        out[ok, a] = ty[ok] * n + tx[ok]
    return out


def render_ascii(case: Case, visited=None, agent: tuple[int, int] | None = None) -> str:
    """Text map, top row y = M - 1: ``S`` entry, ``E`` exit, ``1``..``9`` sources (``#`` past
    nine), ``A`` agent, ``o`` visited, ``X`` wall, ``.`` free."""
    N, M = case.width, case.height
    grid = [["." for _ in range(N)] for _ in range(M)]
    for x, y in case.walls:
        grid[y][x] = "X"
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
    rows = [f"{y:>2} " + " ".join(grid[y]) for y in range(M - 1, -1, -1)]
    rows.append("   " + " ".join(str(x % 10) for x in range(N)))
    return "\n".join(rows) + "\n"
