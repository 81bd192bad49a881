"""The radiation exposure field and the radiation-aware reward (paper eq. 2).

This module is the one place where exposure and reward are computed: the environment, the
batched core, the trainer, the ground truth and the figures all read these tables.

Fields are NumPy arrays indexed ``[y, x]`` (so ``imshow(field, origin="lower")`` shows the
paper's frame); flattened, cell (x, y) is entry ``y * N + x``.

Reward modes (``RewardConfig.mode``):

``release`` (default, what the authors' code does)
    r(p) = n / d(p, E)^2 - exposure(p) for a cell p other than the exit, and
    r(E) = n / offset - exposure(E) with offset = 0.1 (so 10 - exposure(E) for n = 1).
``paper`` (eq. 2 as printed)
    r(p) = n / d(p, E) - exposure(p); R_e = 0 at the exit, so the same stated exit bonus
    n / offset - exposure(E) is used there.

In both, exposure(p) = sum_i Gamma * S_i / d(p, s_i)^2 with Euclidean distances in cells
(inverse-square law), each term multiplied by T^k on a floor with shielding (k wall cells
crossed, :mod:`raddqn.world.shielding`); it is infinite on a source cell, which is
impassable. Where the paper and the release differ: ``docs/fidelity.md``, rows "exit pull",
"reward at E".
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .cases import Case
from .shielding import transmission_factors

__all__ = ["RewardConfig", "exposure_field", "reward_field", "path_exposure", "path_rewards",
           "discounted_return", "GAMMA", "MODES", "OBJECTIVE_FIELDS", "objective"]

#: the discount of the return (Table I's discount factor 0.9): the objective the agent
#: maximises and the one its certified optimum solves (raddqn.world.ground_truth)
GAMMA = 0.9

MODES = ("release", "paper")
#: the fields that define the agent's objective (reward, discount, move limit): a ground truth
#: is comparable with a run only when they agree (raddqn.world.ground_truth records them)
OBJECTIVE_FIELDS = ("reward_mode", "reward_n", "gamma", "max_moves")


@dataclass(frozen=True)
class RewardConfig:
    """Options of the reward; defaults reproduce the release."""

    mode: str = "release"  #: "release" (n / d^2 exit pull) or "paper" (eq. 2, n / d)
    n: float = 1.0  #: weight of the pull towards the exit (eq. 2's n)
    gamma_const: float = 1.0  #: specific gamma-ray constant Gamma (eq. 2)
    exit_offset: float = 0.1  #: distance used at the exit, where R_e = 0: bonus n / offset

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"reward mode must be one of {MODES}, got {self.mode!r}")
        for k in ("n", "gamma_const", "exit_offset"):
            v = getattr(self, k)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ValueError(f"reward {k} must be a positive number, got {v!r}")

    def to_dict(self) -> dict:
        return asdict(self)


def _grid(case: Case) -> tuple[np.ndarray, np.ndarray]:
    y, x = np.mgrid[0:case.height, 0:case.width]
    return x.astype(np.float64), y.astype(np.float64)


def exposure_field(case: Case, gamma_const: float = 1.0) -> np.ndarray:
    """Exposure sum_i Gamma S_i / R_{s,i}^2 at every cell, ``[y, x]``; ``inf`` on sources.
    With the floor's shielding on (``case.transmission``), source i's term is multiplied by
    T^k, k the wall cells its line to the cell crosses (:mod:`raddqn.world.shielding`)."""
    x, y = _grid(case)
    field = np.zeros_like(x)
    shielded = case.transmission is not None and bool(case.walls)
    with np.errstate(divide="ignore"):
        for s in case.sources:
            d2 = (x - s.pos[0]) ** 2 + (y - s.pos[1]) ** 2
            term = gamma_const * s.strength / d2
            if shielded:
                term = term * transmission_factors(s.pos, case.shape, case.walls,
                                                   case.transmission)
            field += term
    return field


def reward_field(case: Case, cfg: RewardConfig | None = None,
                 exposure: np.ndarray | None = None) -> np.ndarray:
    """Reward received on entering each cell, ``[y, x]``; ``-inf`` on source cells.
    ``exposure``: ``exposure_field(case, cfg.gamma_const)`` if already computed (on a
    shielded floor it costs most of building the floor's tables)."""
    cfg = cfg or RewardConfig()
    x, y = _grid(case)
    ex, ey = case.exit
    d2 = (x - ex) ** 2 + (y - ey) ** 2
    d2[ey, ex] = 1.0  # replaced below
    pull = cfg.n / d2 if cfg.mode == "release" else cfg.n / np.sqrt(d2)
    pull[ey, ex] = cfg.n / cfg.exit_offset
    return pull - (exposure_field(case, cfg.gamma_const) if exposure is None else exposure)


def path_exposure(case: Case, path, gamma_const: float = 1.0) -> float:
    """Ground-truth cost of a cell path (paper II-C): sum over its edges of the mean of the
    two end cells' exposures."""
    f = exposure_field(case, gamma_const)
    e = [f[y, x] for x, y in path]
    return float(sum((a + b) / 2 for a, b in zip(e[:-1], e[1:], strict=True)))


def path_rewards(case: Case, path, cfg: RewardConfig | None = None) -> np.ndarray:
    """Rewards r_1 .. r_T an agent receives walking ``path`` (cells after the first)."""
    f = reward_field(case, cfg)
    return np.array([f[y, x] for x, y in list(path)[1:]], dtype=np.float64)


def discounted_return(rewards, gamma: float = 0.9) -> float:
    """sum_t gamma^t r_{t+1}, in Horner's form r_1 + gamma (r_2 + gamma (r_3 + ...)) with Python
    floats: one multiply and one add per reward, in a fixed order, so the same bits on every
    machine (NumPy's vectorised power and summation round differently on an AVX-512 Intel and an
    AVX2 AMD), and the arithmetic of the ground truth's dynamic programme, so the return of a
    path that programme certifies equals its ``upper_bound`` exactly."""
    total = 0.0
    for r in reversed(np.asarray(rewards, dtype=np.float64).tolist()):
        total = r + gamma * total
    return total


def objective(reward: RewardConfig, gamma: float, max_moves: int) -> dict:
    """The fields of :data:`OBJECTIVE_FIELDS` of a reward, discount and move limit: what a
    ground truth is solved for, and what a run must share with it to be compared."""
    return dict(zip(OBJECTIVE_FIELDS, (reward.mode, reward.n, gamma, max_moves), strict=True))
