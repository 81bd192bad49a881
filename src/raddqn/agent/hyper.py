"""Table I and the run types: what one training run is and what it records.

- :class:`Hyper`: every hyperparameter in one frozen dataclass. The defaults are the paper's
  Table I (learning rate, discount factor, minibatch, replay buffer, number of epochs, update
  frequency) and, where the paper is silent, the authors' release; the paper's other readings
  are fields (``peek_test``, ``compound_sf``, ``slowness``, ``reward_mode``, ``max_moves``...).
  Where the two differ: ``docs/fidelity.md`` (data: ``config/paper/fidelity.csv``).
- :class:`RunSpec`: one run, a (case, exploration, sync, seed); :class:`RunResult`: what it
  produced. :data:`EXPLORATIONS` x :data:`SYNCS` are the paper's six variants, in Table II's
  column order in :data:`VARIANTS`, labelled by :func:`variant_label`.
- :data:`LOG_FIELDS`: the per-episode log of a run, one column per field;
  :data:`LOG_COLUMN` maps a field to its column, so no code indexes the log by position.
- :data:`RELEASE_SEEDS`: the five seeds of the authors' release.
- :data:`STEPS` and :data:`CHECKPOINT_EVERY`: how a run trains beside its hyperparameters (the
  training step, the checkpoints' spacing), the command line's choices and defaults.

This module and those it imports need no torch (nor pandas or networkx), so that the command
line reads these values without loading the trainer.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING

from ..world.cases import Case
from ..world.grid import MAX_MOVES, OBSERVATION_NOISE, OBSERVATIONS
from ..world.reward import GAMMA, OBJECTIVE_FIELDS, RewardConfig
from .run_id import run_name, variant_name

if TYPE_CHECKING:  # annotations only: the run types need neither at run time
    import numpy as np
    import torch

__all__ = [
    "EXPLORATIONS", "SYNCS", "VARIANTS", "variant_label", "ACTION_TYPES", "LOG_FIELDS",
    "LOG_COLUMN", "RELEASE_SEEDS", "WIN_HISTORIES", "OBJECTIVE_FIELDS", "Hyper", "RunSpec",
    "RunResult", "STEPS", "CHECKPOINT_EVERY", "SPLITS",
]

EXPLORATIONS = ("vanilla", "restricted", "partial")  #: exp_v, exp_r, exp_pr (Algorithm 1)
SYNCS = ("vanilla", "improvised")  #: S_v, S_improv (Algorithm 2)
#: the six variants (exploration, sync) in the paper's Table II column order
VARIANTS = (("vanilla", "vanilla"), ("vanilla", "improvised"), ("partial", "vanilla"),
            ("partial", "improvised"), ("restricted", "vanilla"), ("restricted", "improvised"))
_SUBSCRIPT = {"exploration": {"vanilla": "v", "partial": "pr", "restricted": "r"},
              "sync": {"vanilla": "v", "improvised": "improv"}}
ACTION_TYPES = ("random", "model", "converted")  #: the paper's r, nr, p/f
RELEASE_SEEDS = (3007, 2111, 2010, 412, 1802)  #: the authors' release's five seeds
WIN_HISTORIES = ("release", "clean")  #: readings of the win history (raddqn.agent.history)
#: the trainer's step (raddqn.agent.fused.resolve_step): fused where it can, or one
STEPS = ("auto", "fused", "reference")
#: episodes between checkpoints of a training run (its numbers do not depend on it;
#: raddqn.agent.run_files writes them)
CHECKPOINT_EVERY = 500

LOG_FIELDS = (
    "steps", "win", "return", "discounted_return", "epsilon", "n_random", "n_model",
    "n_converted", "sync_fast", "sync_slow", "sync_regular", "loss_sum", "loss_count",
)
LOG_COLUMN = {name: i for i, name in enumerate(LOG_FIELDS)}  #: field -> column of the log


def variant_label(variant: tuple[str, str], style: str = "plain") -> str:
    """The paper's name of a variant (exploration, sync): ``plain`` "exp_r & S_improv",
    ``math`` (matplotlib) "exp$_{r}$ & S$_{improv}$", ``latex`` with ``\\&``."""
    e, s = (_SUBSCRIPT["exploration"][variant[0]], _SUBSCRIPT["sync"][variant[1]])
    if style == "plain":
        return f"exp_{e} & S_{s}"
    amp = {"math": "&", "latex": r"\&"}[style]
    return f"exp$_{{{e}}}$ {amp} S$_{{{s}}}$"


#: fields added after runs were published: :meth:`Hyper.to_dict` leaves them out at their default
OMITTED_AT_DEFAULT = ("observation", "move_budget")
#: the splits of a floor family a run may train on (raddqn.world.families.split_seeds)
SPLITS = ("train", "test")


@dataclass(frozen=True)
class Hyper:
    """Hyperparameters; the defaults are the paper's Table I and the release's choices."""

    episodes: int = 5000  #: Table I "number of epoch"
    lr: float = 1e-3  #: Adam learning rate (Table I)
    gamma: float = GAMMA  #: discount factor (Table I; raddqn.world.reward.GAMMA)
    batch_size: int = 30  #: minibatch (Table I); learning starts above this many transitions
    replay_size: int = 2000  #: replay memory (Table I)
    sync_every: int = 600  #: target update frequency S_f (Table I)
    hidden: tuple[int, int] = (200, 100)  #: MLP widths (section II-B-4)
    leaky_slope: float = 0.01  #: LeakyReLU negative slope (PyTorch's default)
    max_moves: int = MAX_MOVES  #: an episode fails after move max_moves + 1
    eps_start: float = 1.0
    eps_min: float = 0.1  #: epsilon is lowered only while above this
    noise: bool = OBSERVATION_NOISE  #: uniform [0, 1/N) observation noise after each move
    reward_mode: str = RewardConfig.mode  #: "release" or "paper" (see raddqn.world.reward)
    reward_n: float = RewardConfig.n  #: eq. 2's n
    peek_test: str = "release"  #: "release" (peek(a_r) < r_prev) or "paper" (greedy > r_prev)
    pr_min_episodes: int = 10  #: exp_pr: episodes before conversion may happen
    pr_window: int = 10  #: exp_pr: win ratio over this many last episodes ...
    pr_threshold: float = 0.3  #: ... must exceed this
    improv_min_episodes: int = 20  #: S_improv: no update until more episodes than this
    improv_min_wins: int = 5  #: S_improv: the W threshold (W = 5 exactly: no update, as released)
    improv_last_wins: int = 5  #: S_improv: mean steps of this many last wins ...
    improv_exclude_last: int = 10  #: ... vs all episodes but this many last ones
    slowness: float = 2.0  #: S_improv: slow update when the counter exceeds slowness * F
    compound_sf: bool = False  #: paper's Algorithm 2 box: S_f <- S_f (1 - R) compounded
    #: how the win history of Algorithms 1 and 2 is kept: "release" (its lag on wins and double
    #: entries for a win on the last move) or "clean" (see raddqn.agent.history)
    win_history: str = "release"
    adam_betas: tuple[float, float] = (0.9, 0.999)
    adam_eps: float = 1e-8
    chunk: int = 128  #: ticks per refill of each run's random streams (part of the stream)
    #: what the network sees (raddqn.world.grid.OBSERVATIONS): "sources", the paper's (K + 2)
    #: planes, or "planes", the six fixed planes of raddqn.world.grid.PLANES whatever the
    #: number of sources (one network for floors of different source counts). Left out of
    #: to_dict() at its default, so that runs of the paper's observation write the same files
    observation: str = "sources"
    #: a run stops after exactly this many moves (environment steps), even within an
    #: episode (whose partial log is dropped: RunResult.logs holds the episodes it completed);
    #: ``episodes`` is then an upper bound, and epsilon still falls by 1 / episodes per
    #: episode. 0: no budget (a run plays ``episodes`` episodes). Left out of to_dict() at 0
    move_budget: int = 0

    def __post_init__(self):
        for f in fields(self):
            v, default = getattr(self, f.name), f.default
            if isinstance(default, bool):
                ok = isinstance(v, bool)
            elif isinstance(default, int):
                ok = isinstance(v, int) and not isinstance(v, bool)
            elif isinstance(default, float):
                ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            elif isinstance(default, str):
                ok = isinstance(v, str)
            else:  # pairs of numbers
                ok = (isinstance(v, tuple) and len(v) == len(default)
                      and all(isinstance(x, type(d)) and not isinstance(x, bool)
                              for x, d in zip(v, default, strict=True)))
            if not ok:
                raise ValueError(f"hyperparameter {f.name} must be like {default!r}, got {v!r}")
        for k in ("episodes", "batch_size", "replay_size", "sync_every", "max_moves", "chunk",
                  "pr_window", "improv_last_wins", "improv_exclude_last"):
            if getattr(self, k) <= 0:
                raise ValueError(f"hyperparameter {k} must be a positive integer")
        if self.move_budget < 0:
            raise ValueError(f"hyperparameter move_budget must be a non-negative integer (0: no "
                             f"budget), got {self.move_budget!r}")
        if min(self.hidden) <= 0:
            raise ValueError("hyperparameter hidden must hold positive widths")
        for k in ("gamma", "eps_start", "eps_min", "pr_threshold", "leaky_slope"):
            if not 0 <= getattr(self, k) <= 1:
                raise ValueError(f"hyperparameter {k} must lie in [0, 1]")
        if self.lr < 0 or self.slowness <= 0 or self.adam_eps <= 0:
            raise ValueError("hyperparameters lr, slowness and adam_eps must not be negative")
        if self.replay_size <= self.batch_size:
            raise ValueError("replay_size must exceed batch_size")
        if self.peek_test not in ("release", "paper"):
            raise ValueError(f"peek_test must be 'release' or 'paper', got {self.peek_test!r}")
        if self.win_history not in WIN_HISTORIES:
            raise ValueError(f"win_history must be one of {WIN_HISTORIES}, got "
                             f"{self.win_history!r}")
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {', '.join(OBSERVATIONS)}, got "
                             f"{self.observation!r}")
        RewardConfig(self.reward_mode, self.reward_n)  # validates both

    @property
    def eps_decay(self) -> float:
        return 1.0 / self.episodes

    def reward_config(self) -> RewardConfig:
        return RewardConfig(mode=self.reward_mode, n=self.reward_n)

    def objective(self) -> dict:
        """The fields of :data:`OBJECTIVE_FIELDS`: what a ground truth must be solved for."""
        return {k: getattr(self, k) for k in OBJECTIVE_FIELDS}

    def to_dict(self) -> dict:
        """The fields as JSON values; the fields of :data:`OMITTED_AT_DEFAULT` only where they
        differ from their default (a run's ``run.json`` and checkpoint identity stay those of
        the runs before the field existed)."""
        d = asdict(self)
        d["hidden"], d["adam_betas"] = list(self.hidden), list(self.adam_betas)
        for k in OMITTED_AT_DEFAULT:
            if d[k] == Hyper.__dataclass_fields__[k].default:
                del d[k]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Hyper:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown hyperparameter {unknown[0]!r}")
        d = dict(d)
        for k in ("hidden", "adam_betas"):
            if isinstance(d.get(k), list):
                d[k] = tuple(d[k])
        return cls(**d)


@dataclass(frozen=True)
class RunSpec:
    """One run: a case (id or :class:`~raddqn.world.cases.Case`), exploration, sync and seed.

    Or, with ``family`` (a family of ``config/floors.yaml``) and ``case`` None, a run that
    plays a new floor of the family's ``split`` each episode (the "generalise" protocol:
    :mod:`raddqn.agent.episode_floors`; it needs ``observation="planes"``);
    :meth:`on_family` builds one."""

    case: str | Case | None
    exploration: str
    sync: str
    seed: int
    family: str | None = None
    split: str = "train"

    def __post_init__(self):
        if self.family is None:
            if self.case is None:
                raise ValueError("a run needs a case (or a family)")
            if self.split != "train":
                raise ValueError(f"split={self.split!r} needs a family")
        else:
            if not isinstance(self.family, str) or not self.family:
                raise ValueError(f"family must be a family's name, got {self.family!r}")
            if self.case is not None:
                case = self.case.id if isinstance(self.case, Case) else self.case
                raise ValueError(f"a run plays a case or a family, not both (case {case!r}, "
                                 f"family {self.family!r})")
            if self.split not in SPLITS:
                raise ValueError(f"split must be one of {SPLITS}, got {self.split!r}")
        if self.exploration not in EXPLORATIONS:
            raise ValueError(f"exploration must be one of {EXPLORATIONS}, got {self.exploration!r}")
        if self.sync not in SYNCS:
            raise ValueError(f"sync must be one of {SYNCS}, got {self.sync!r}")

    @classmethod
    def on_family(cls, family: str, exploration: str, sync: str, seed: int,
                  split: str = "train") -> RunSpec:
        """A run that plays a new floor of ``family``'s ``split`` each episode."""
        return cls(None, exploration, sync, seed, family=family, split=split)

    @property
    def case_id(self) -> str:
        """The case's id; for a family run the family's name (``FAMILY-test`` on the test
        split), the first part of its :attr:`name`."""
        if self.family is not None:
            return self.family if self.split == "train" else f"{self.family}-{self.split}"
        return self.case.id if isinstance(self.case, Case) else str(self.case)

    @property
    def name(self) -> str:
        """``CASE/EXPLORATION-SYNC/seedSEED`` (:mod:`raddqn.agent.run_id`)."""
        return run_name(self.case_id, variant_name(self.exploration, self.sync), self.seed)


@dataclass
class RunResult:
    """Everything one run produced (arrays are NumPy, on the CPU)."""

    spec: RunSpec
    case: Case  #: the floor (a family run: the floor of its first episode)
    logs: np.ndarray  #: (episodes, len(LOG_FIELDS)) float64, the episodes completed
    #: per move: cell entered * 4 + action type, int32; all ``moves`` moves (with a move
    #: budget, the last ``moves - logs[:, steps].sum()`` are those of the dropped partial episode)
    codes: np.ndarray
    params: dict[str, torch.Tensor]  #: final online network, nn.Sequential state-dict names
    moves: int  #: the moves (environment steps) made; Hyper.move_budget where it stopped the run
    status: str = "complete"
    error: str = ""
    #: a family run: the floor seed (of the family's split) each logged episode played, int64,
    #: one per row of ``logs``; None for a run on one case
    floors: np.ndarray | None = None
