"""RadDQN training: the paper's six variants, many independent runs in lockstep.

A *run* is one (case, exploration, sync, seed). :func:`train_runs` trains R runs at once as one
tensor program: each run has its own floor (:class:`raddqn.core.GridBatch` lane), MLP, Adam
state, replay memory, epsilon and statistics; every tick each run makes exactly one move, and a
finished episode resets only its own run. Everything a run draws at random comes from its own
generator, refilled in fixed-size chunks, so a run's numbers do not depend on R or on the other
runs (tested: alone, and inside batches, bit for bit on the same machine).

The algorithm, top to bottom in :meth:`Trainer.tick` (defaults follow the authors' release):

1. Act (paper Algorithm 1): greedy move on the online network's Q values over the valid moves;
   with probability epsilon a random valid move a_r, which ``restricted`` exploration turns
   back into the greedy move when its peeked reward is below the previous reward (not on an
   episode's first move), and ``partial`` does so only after 10 episodes with more than 30 %
   of the last 10 won.
2. Move, observe with uniform noise in [0, 1/N), store (s, a, r, s', won) in the replay memory
   (failures are stored with done = False).
3. Learn: once the memory holds more than 30 transitions, one Adam step on the MSE between
   Q(s, a) and r + 0.9 (1 - done) max_a' Q_target(s', a') over 30 transitions drawn without
   replacement.
4. Sync the target network (paper Algorithm 2): ``vanilla`` every 600 moves; ``improvised``
   by the release's fast / slow rules on the win history.
5. Episode end: log, lower epsilon by 1 / episodes while above 0.1, reset.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields

import numpy as np
import torch

from .cases import Case, get_case
from .core import ACTIONS, GridBatch
from .reward import RewardConfig

__all__ = [
    "EXPLORATIONS",
    "SYNCS",
    "Hyper",
    "RunSpec",
    "RunResult",
    "Trainer",
    "train_runs",
    "greedy_path",
    "greedy_summary",
    "GREEDY_OBSERVATIONS",
    "TrainingError",
]

EXPLORATIONS = ("vanilla", "restricted", "partial")
SYNCS = ("vanilla", "improvised")
ACTION_TYPES = ("random", "model", "converted")  # the paper's r, nr, p/f
LOG_FIELDS = (
    "steps", "win", "return", "discounted_return", "epsilon", "n_random", "n_model",
    "n_converted", "sync_fast", "sync_slow", "sync_regular", "loss_sum", "loss_count",
)


class TrainingError(RuntimeError):
    """A run that cannot go on (for example its loss became NaN)."""


@dataclass(frozen=True)
class Hyper:
    """Hyperparameters; the defaults are the paper's Table I and the release's choices."""

    episodes: int = 5000  #: Table I "number of epoch"
    lr: float = 1e-3  #: Adam learning rate (Table I)
    gamma: float = 0.9  #: discount factor (Table I)
    batch_size: int = 30  #: minibatch (Table I); learning starts above this many transitions
    replay_size: int = 2000  #: replay memory (Table I)
    sync_every: int = 600  #: target update frequency S_f (Table I)
    hidden: tuple[int, int] = (200, 100)  #: MLP widths (section II-B-4)
    leaky_slope: float = 0.01  #: LeakyReLU negative slope (PyTorch's default)
    max_moves: int = 30  #: an episode fails after move max_moves + 1
    eps_start: float = 1.0
    eps_min: float = 0.1  #: epsilon is lowered only while above this
    noise: bool = True  #: uniform [0, 1/N) observation noise after each move
    reward_mode: str = "release"  #: "release" or "paper" (see raddqn.reward)
    reward_n: float = 1.0  #: eq. 2's n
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
    adam_betas: tuple[float, float] = (0.9, 0.999)
    adam_eps: float = 1e-8
    chunk: int = 128  #: ticks per refill of each run's random streams (part of the stream)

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
        RewardConfig(self.reward_mode, self.reward_n)  # validates both

    @property
    def eps_decay(self) -> float:
        return 1.0 / self.episodes

    def reward_config(self) -> RewardConfig:
        return RewardConfig(mode=self.reward_mode, n=self.reward_n)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"], d["adam_betas"] = list(self.hidden), list(self.adam_betas)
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
    case: str | Case
    exploration: str
    sync: str
    seed: int

    def __post_init__(self):
        if self.exploration not in EXPLORATIONS:
            raise ValueError(f"exploration must be one of {EXPLORATIONS}, got {self.exploration!r}")
        if self.sync not in SYNCS:
            raise ValueError(f"sync must be one of {SYNCS}, got {self.sync!r}")

    @property
    def case_id(self) -> str:
        return self.case.id if isinstance(self.case, Case) else str(self.case)

    @property
    def name(self) -> str:
        return f"{self.case_id}/{self.exploration}-{self.sync}/seed{self.seed}"


@dataclass
class RunResult:
    """Everything one run produced (arrays are NumPy, on the CPU)."""

    spec: RunSpec
    case: Case
    logs: np.ndarray  #: (episodes, len(LOG_FIELDS)) float64
    codes: np.ndarray  #: per move: cell entered * 4 + action type, int32
    params: dict[str, torch.Tensor]  #: final online network, nn.Sequential state-dict names
    moves: int
    status: str = "complete"
    error: str = ""
    extra: dict = field(default_factory=dict)


# --------------------------------------------------------------------------------------------
# The per-run MLP, batched: parameters of all runs are rows of one flat tensor.


class MLP:
    """The network D -> H1 -> LeakyReLU -> H2 -> LeakyReLU -> 8 (section II-B-4) for R runs.

    Parameters are six tensors with a leading run axis, [W1 (R, D, H1), b1, W2 (R, H1, H2), b2,
    W3 (R, H2, 8), b3], weights stored (in, out). Bias rows are padded to a multiple of 64
    (padding stays zero) so that every run's block has the same alignment in elementwise
    kernels whatever the number of runs."""

    def __init__(self, d_in: int, hidden: tuple[int, int], n_out: int = len(ACTIONS)):
        h1, h2 = hidden
        self.widths = (h1, h2, n_out)
        pad = lambda n: -(-n // 64) * 64  # noqa: E731
        self.shapes = [(d_in, h1), (pad(h1),), (h1, h2), (pad(h2),), (h2, n_out), (pad(n_out),)]

    def zeros(self, R: int, device, dtype) -> list[torch.Tensor]:
        return [torch.zeros(R, *s, device=device, dtype=dtype) for s in self.shapes]

    def init(self, gen: torch.Generator, device, dtype) -> list[torch.Tensor]:
        """One run's Xavier-normal weights and zero biases (drawn in nn.Linear's (out, in))."""
        out = []
        for s in self.shapes:
            if len(s) == 2:
                std = math.sqrt(2.0 / (s[0] + s[1]))
                w = torch.randn(s[1], s[0], generator=gen, device=device, dtype=dtype) * std
                out.append(w.t().contiguous())
            else:
                out.append(torch.zeros(s, device=device, dtype=dtype))
        return out

    @staticmethod
    def stack(runs: Sequence[list[torch.Tensor]]) -> list[torch.Tensor]:
        return [torch.stack(ts) for ts in zip(*runs, strict=True)]

    def views(self, params: list[torch.Tensor]) -> list[torch.Tensor]:
        """[W1, b1, W2, b2, W3, b3] with the bias padding cut off."""
        w = self.widths
        return [params[0], params[1][:, :w[0]], params[2], params[3][:, :w[1]], params[4],
                params[5][:, :w[2]]]

    def state_dict(self, params: list[torch.Tensor], lane: int) -> dict[str, torch.Tensor]:
        """One run's parameters with ``nn.Sequential(Linear, LeakyReLU, Linear, LeakyReLU,
        Linear)`` names, loadable with ``torch.load(..., weights_only=True)``."""
        names = ["0.weight", "0.bias", "2.weight", "2.bias", "4.weight", "4.bias"]
        return {n: (t[lane].t() if t.dim() == 3 else t[lane]).contiguous().cpu().clone()
                for n, t in zip(names, self.views(params), strict=True)}


def adam_step(params, grads, exp_avg, exp_avg_sq, step: torch.Tensor, h: Hyper) -> None:
    """One Adam step (PyTorch's update, no weight decay) of every run at once; ``step`` is
    the step count after this update. Elementwise, so runs cannot affect each other."""
    torch._fused_adam_(params, grads, exp_avg, exp_avg_sq, [], [step] * len(params), lr=h.lr,
                       beta1=h.adam_betas[0], beta2=h.adam_betas[1], weight_decay=0.0,
                       eps=h.adam_eps, amsgrad=False, maximize=False)


def forward(views, x: torch.Tensor, slope: float, keep: bool = False):
    """Q values (R, M, 8) of inputs x (R, M, D); with ``keep`` also the pre-activations."""
    W1, b1, W2, b2, W3, b3 = views
    z1 = torch.baddbmm(b1[:, None], x, W1)
    h1 = torch.nn.functional.leaky_relu(z1, slope)
    z2 = torch.baddbmm(b2[:, None], h1, W2)
    h2 = torch.nn.functional.leaky_relu(z2, slope)
    q = torch.baddbmm(b3[:, None], h2, W3)
    return (q, z1, h1, z2, h2) if keep else q


def mse_grad(views, grads, x, a, y, slope: float) -> torch.Tensor:
    """Gradient of mean_j (Q(x_j, a_j) - y_j)^2 into ``grads`` (views of the flat gradient);
    returns the per-run loss (R,). Written out by hand: no autograd graph per tick."""
    W1, b1, W2, b2, W3, b3 = views
    gW1, gb1, gW2, gb2, gW3, gb3 = grads
    q, z1, h1, z2, h2 = forward(views, x, slope, keep=True)
    qa = q.gather(2, a[..., None])[..., 0]
    diff = qa - y
    loss = (diff * diff).mean(1)
    dq = torch.zeros_like(q).scatter_(2, a[..., None], (2.0 / x.shape[1]) * diff[..., None])
    torch.bmm(h2.transpose(1, 2), dq, out=gW3)  # weight gradients: contiguous outputs
    gb3.copy_(dq.sum(1))
    dz2 = torch.bmm(dq, W3.transpose(1, 2))
    dz2 = torch.ops.aten.leaky_relu_backward(dz2, z2, slope, False)
    torch.bmm(h1.transpose(1, 2), dz2, out=gW2)
    gb2.copy_(dz2.sum(1))
    dz1 = torch.bmm(dz2, W2.transpose(1, 2))
    dz1 = torch.ops.aten.leaky_relu_backward(dz1, z1, slope, False)
    torch.bmm(x.transpose(1, 2), dz1, out=gW1)
    gb1.copy_(dz1.sum(1))
    return loss


# --------------------------------------------------------------------------------------------
# The rules of the paper, as pure functions of per-run tensors (each unit-tested on its own).


def greedy_valid(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """argmax of Q over the valid moves (first index on ties)."""
    return q.masked_fill(~mask, -math.inf).argmax(1)


def random_valid(mask: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """The floor(v * n_valid)-th valid move (v uniform in [0, 1)): a uniform valid move."""
    n_valid = mask.sum(1)
    pick = (v * n_valid).long().clamp(max=n_valid - 1)
    return (mask.cumsum(1) <= pick[:, None]).sum(1)


def conversion_allowed(expl, episodes_done, win_hist, h: Hyper) -> torch.Tensor:
    """Algorithm 1's gate per run: ``restricted`` (expl 1) may always convert; ``partial``
    (expl 2) only after more than ``pr_min_episodes`` finished episodes with a win ratio above
    ``pr_threshold`` over the last ``pr_window``; ``vanilla`` (expl 0) never. It changes only
    when an episode ends."""
    gate = (episodes_done > h.pr_min_episodes) & (win_hist.float().mean(1) > h.pr_threshold)
    return (expl == 1) | ((expl == 2) & gate)


def conversion(explore, worse, first, allowed) -> torch.Tensor:
    """Algorithm 1: which exploratory moves become greedy ("converted", the paper's p/f): an
    exploratory move of a run whose gate ``allowed`` (:func:`conversion_allowed`) is open, when
    the peek test ``worse`` holds, except on an episode's first move."""
    return explore & ~first & worse & allowed


def next_epsilon(eps: torch.Tensor, h: Hyper) -> torch.Tensor:
    """After each episode: lowered by 1 / episodes while above eps_min (the release)."""
    return torch.where(eps > h.eps_min, eps - h.eps_decay, eps)


def sample_minibatch(keys: torch.Tensor, count: int, batch: int) -> torch.Tensor:
    """``batch`` distinct slots of the ``count`` filled ones per run, uniformly without
    replacement: the slots with the largest random keys (keys are distinct per run)."""
    if count < keys.shape[1]:
        keys = keys.masked_fill(torch.arange(keys.shape[1], device=keys.device) >= count, -1)
    return keys.topk(batch, 1).indices


def td_target(r, done, q_next_target, gamma: float) -> torch.Tensor:
    """r + gamma (1 - done) max_a' Q_target(s', a') (eq. 1's target; no mask on a')."""
    return r + gamma * (1 - done) * q_next_target.amax(-1)


def sync_decision(unsynced, improv, episodes_done, wins, rwf, rwf_new_max, win_steps,
                  steps_hist, steps_total, sf, h: Hyper):
    """Algorithm 2 as released: which runs update their target network now.

    Returns boolean (R,) tensors ``regular`` (vanilla: every ``sync_every`` moves), ``fast``
    and ``slow`` (improvised) and the new compounded S_f (only changed with
    ``compound_sf``). Improvised: nothing until more than ``improv_min_episodes`` episodes,
    and only while the running win fraction ``rwf`` is below 1. With R the win fraction and
    F = S_f (1 - R): if W < 5 wins, fast when the counter > F and ``rwf`` is a new maximum,
    else slow when the counter > uf F; if W > 5, fast also needs the mean steps of the last 5
    wins below the mean steps of all episodes but the last 10; W = 5 exactly: no update.

    It is the two halves below: :func:`improvised_gates`, which depends only on finished
    episodes (the trainer computes it when an episode ends), and :func:`sync_now`, the
    per-move comparison of the counter with the period."""
    F, fast_ok, slow_ok, sf = improvised_gates(improv, episodes_done, wins, rwf, rwf_new_max,
                                               win_steps, steps_hist, steps_total, sf, h)
    return (*sync_now(unsynced, improv, F, fast_ok, slow_ok, h), sf)


def improvised_gates(improv, episodes_done, wins, rwf, rwf_new_max, win_steps, steps_hist,
                     steps_total, sf, h: Hyper):
    """Algorithm 2's episode-level half (see :func:`sync_decision`): the period F per run,
    whether a fast update may happen (``fast_ok``: improvised, active, rwf < 1, W != 5, rwf a
    new maximum and, when W > 5, the recent wins shorter than older episodes) and whether a
    slow one may (``slow_ok``: improvised, active, rwf < 1, W != 5); and S_f, compounded
    once per call with ``compound_sf`` (so that reading needs a call every move)."""
    active = improv & (episodes_done > h.improv_min_episodes)
    R = wins.double() / episodes_done.clamp(min=1)
    if h.compound_sf:
        sf = torch.where(active, sf * (1 - R), sf)
        F = sf
    else:
        F = h.sync_every * (1 - R)
    go = active & (rwf < 1)
    last_wins = win_steps.mean(1)
    older = (steps_total - steps_hist.sum(1)) / (
        episodes_done - h.improv_exclude_last).clamp(min=1)
    few = go & (wins < h.improv_min_wins)
    many = go & (wins > h.improv_min_wins)
    fast_ok = (few | (many & (last_wins < older))) & rwf_new_max
    return F, fast_ok, few | many, sf


def sync_now(unsynced, improv, F, fast_ok, slow_ok, h: Hyper):
    """Algorithm 2's per-move half (see :func:`sync_decision`): ``regular`` every
    ``sync_every`` moves for vanilla sync; ``fast`` once the counter passes F; ``slow`` once
    it passes uf F when no fast update is due."""
    regular = ~improv & (unsynced % h.sync_every == 0)
    fast = fast_ok & (unsynced > F)
    slow = slow_ok & ~fast & (unsynced > h.slowness * F)
    return regular, fast, slow


def run_generator(seed: int, device) -> torch.Generator:
    g = torch.Generator(device=device)
    g.manual_seed(int(seed))
    return g


# --------------------------------------------------------------------------------------------


class Trainer:
    """R runs in lockstep. Lanes may be removed (finished or failed runs) between ticks."""

    def __init__(self, specs: Sequence[RunSpec], hyper: Hyper | None = None,
                 cases_path=None, device: str = "cpu"):
        if not specs:
            raise ValueError("no runs to train")
        self.h = h = hyper or Hyper()
        self.device = dev = torch.device(device)
        self.dtype = dt = torch.float32
        self.specs = list(specs)
        self.cases = [get_case(s.case, cases_path) for s in self.specs]
        # With several intra-op threads, a batched product with a single batch entry and one
        # row takes another kernel path on CPU; a run alone then computes beside a ghost copy
        # whose results are dropped. With one thread (the default) no ghost is needed.
        self.lane_run = list(range(len(self.specs)))
        self.ghosts = torch.get_num_threads() > 1
        if len(self.specs) == 1 and self.ghosts:
            self.lane_run = [0, -1]
        lane_cases = [self.cases[max(r, 0)] for r in self.lane_run]
        self.env = GridBatch(lane_cases, h.reward_config(), h.max_moves, dev, dt)
        if not bool(self.env.mask.any(1).all()):
            raise ValueError("the start cell has no valid move")
        R, D = self.env.R, self.env.obs_dim
        self.R, self.D, self.N = R, D, self.env.N
        lane_specs = [self.specs[max(r, 0)] for r in self.lane_run]
        self.expl = torch.tensor([EXPLORATIONS.index(s.exploration) for s in lane_specs],
                                 device=dev)
        self.improv = torch.tensor([s.sync == "improvised" for s in lane_specs], device=dev)

        # networks, Adam
        self.mlp = MLP(D, h.hidden)
        self.gens = [run_generator(s.seed, dev) for s in lane_specs]
        self.P = self.mlp.stack([self.mlp.init(g, dev, dt) for g in self.gens])
        self.P_target = [t.clone() for t in self.P]
        self.G = self.mlp.zeros(R, dev, dt)
        self.m = self.mlp.zeros(R, dev, dt)
        self.v = self.mlp.zeros(R, dev, dt)
        self.adam_step = torch.zeros((), dtype=dt, device=dev)

        # replay memory (the fill level is the same for every lane: one move per tick)
        M = h.replay_size
        self.S = torch.zeros(R, M, D, dtype=dt, device=dev)
        self.S2 = torch.zeros(R, M, D, dtype=dt, device=dev)
        # per slot: action, reward, gamma (1 - done), and the cached max_a' Q_target(s', a'),
        # computed when the transition is stored and for the whole memory at each target
        # update: target values change only then, so no minibatch needs a target forward.
        self.ARQ = torch.zeros(R, M, 4, dtype=dt, device=dev)
        self.count = 0
        self.ptr = 0
        self.slot_ids = torch.arange(M, device=dev, dtype=torch.int32)

        # episode and run statistics
        z = lambda dtype=torch.long: torch.zeros(R, dtype=dtype, device=dev)  # noqa: E731
        self.obs = self.env.observe()
        self.prev_r = z(dt)
        self.first = torch.ones(R, dtype=torch.bool, device=dev)
        self.eps = torch.full((R,), h.eps_start, dtype=torch.float64, device=dev)
        self.ep = z()
        self.wins = z()
        self.win_hist = torch.zeros(R, h.pr_window, dtype=torch.bool, device=dev)
        self.rwf = z(torch.float64)  # running win fraction after the last finished episode
        self.rwf_best = torch.full((R,), -1.0, dtype=torch.float64, device=dev)
        self.rwf_new_max = torch.zeros(R, dtype=torch.bool, device=dev)
        self.win_steps = torch.zeros(R, h.improv_last_wins, dtype=torch.float64, device=dev)
        self.steps_hist = torch.zeros(R, h.improv_exclude_last, dtype=torch.float64, device=dev)
        self.steps_total = z(torch.float64)
        self.unsynced = z()
        self.sf = torch.full((R,), float(h.sync_every), dtype=torch.float64, device=dev)
        self.acc = torch.zeros(R, len(LOG_FIELDS), dtype=torch.float64, device=dev)
        self.disc = torch.ones(R, dtype=torch.float64, device=dev)
        self.logs = torch.zeros(R, h.episodes, len(LOG_FIELDS), dtype=torch.float64, device=dev)
        self.bad = torch.zeros(R, dtype=torch.bool, device=dev)
        self._rows = torch.arange(R, device=dev)
        self.real = torch.tensor([r >= 0 for r in self.lane_run], device=dev)

        # random streams: per lane, refilled every `chunk` ticks in a fixed order
        self.tick_no = 0
        self._codes: list[list[np.ndarray]] = [[] for _ in range(R)]
        self._code_buf = torch.zeros(h.chunk, R, dtype=torch.int32, device=dev)
        self._flushed = 0
        self.results: dict[int, RunResult] = {}
        self._one64 = torch.ones((), dtype=torch.float64, device=dev)
        self._bind()

    def _bind(self) -> None:
        """Views of the flat parameter rows (valid until the rows are reallocated) and the
        state derived from the lanes' statistics."""
        self.vP, self.vG = self.mlp.views(self.P), self.mlp.views(self.G)
        self.vT = self.mlp.views(self.P_target)
        self.any_improv = bool(self.improv.any())
        self.allowed = conversion_allowed(self.expl, self.ep, self.win_hist, self.h)
        self._gates()

    # ---------------------------------------------------------------------------- streams --
    def _refill(self) -> None:
        T, M = self.h.chunk, self.h.replay_size
        u, v, noise, keys = [], [], [], []
        for g in self.gens:
            u.append(torch.rand(T, generator=g, device=self.device, dtype=torch.float64))
            v.append(torch.rand(T, generator=g, device=self.device, dtype=torch.float64))
            noise.append(torch.rand(T, self.D, generator=g, device=self.device, dtype=self.dtype))
            keys.append(torch.randint(0, 2 ** 20, (T, M), generator=g, device=self.device,
                                      dtype=torch.int32))
        self.t_u = torch.stack(u, 1)  # (T, R)
        self.t_v = torch.stack(v, 1)
        self.t_noise = torch.stack(noise, 1).mul_(1.0 / self.N)  # (T, R, D)
        self.t_keys = torch.stack(keys, 1).mul_(M).add_(self.slot_ids)  # (T, R, M), distinct

    # ------------------------------------------------------------------------------- tick --
    def tick(self) -> None:
        h, env, rows = self.h, self.env, self._rows
        k = self.tick_no % h.chunk
        if k == 0:
            self._refill()
            self._flushed = 0

        # 1. act (Algorithm 1)
        mask = env.mask
        q = forward(self.vP, self.obs[:, None], h.leaky_slope)[:, 0]
        greedy = greedy_valid(q, mask)
        rand_a = random_valid(mask, self.t_v[k])
        explore = self.t_u[k] < self.eps
        if h.peek_test == "release":
            worse = env.peek(rand_a) < self.prev_r
        else:  # Algorithm 1 box: follow the greedy move when it earns more than last time
            worse = env.peek(greedy) > self.prev_r
        convert = conversion(explore, worse, self.first, self.allowed)  # gate: episode ends
        action = torch.where(explore & ~convert, rand_a, greedy)
        atype = convert.long() * 2 + (~explore).long()  # 0 random, 1 model, 2 converted

        # 2. move, observe, remember
        cell, r, won, fail = env.step(action)
        s2 = env.observe(self.t_noise[k] if h.noise else None)
        p = self.ptr
        self.S[:, p] = self.obs
        self.S2[:, p] = s2
        q_next = forward(self.vT, s2[:, None], h.leaky_slope)[:, 0].amax(1)
        self.ARQ[:, p] = torch.stack([action.to(self.dtype), r, h.gamma * ~won, q_next], 1)
        self.ptr = (p + 1) % h.replay_size
        self.count = min(self.count + 1, h.replay_size)
        self._code_buf[k] = cell * 4 + atype
        self.unsynced += 1

        # 3. learn
        loss = None
        if self.count > h.batch_size:
            idx = sample_minibatch(self.t_keys[k], self.count, h.batch_size)
            bi = rows[:, None]
            arq = self.ARQ[bi, idx]
            y = arq[..., 1] + arq[..., 2] * arq[..., 3]  # r + gamma (1 - done) max Q_target
            loss = mse_grad(self.vP, self.vG, self.S[bi, idx], arq[..., 0].long(), y,
                            h.leaky_slope)
            self.adam_step += 1
            adam_step(self.P, self.G, self.m, self.v, self.adam_step, h)
            # (a NaN or infinite loss shows in the episode's loss sum: checked at its end)
            # 4. sync (Algorithm 2), checked after every training step
            self._sync()

        # 5. bookkeeping (the episode's sums; steps, win and epsilon are filled in at its end)
        ended = won | (fail != 0)
        a = self.acc
        rr = r.double()
        a[:, 2:4] += torch.stack([rr, self.disc * rr], 1)
        a.index_put_((rows, 5 + atype), self._one64, accumulate=True)
        if loss is not None:
            a[:, 11] += loss
            a[:, 12] += 1
        self.disc *= h.gamma
        self.prev_r = r
        self.first = ended
        self.obs = s2
        self.tick_no += 1
        if bool(ended.any()):
            self._end_episodes(ended, won)
        if k == h.chunk - 1:
            self._flush()

    def _gates(self) -> None:
        """Algorithm 2's episode-level half, kept until the next episode ends (with
        ``compound_sf`` S_f changes every move, so :meth:`_sync` does it all every move)."""
        self.sync_F = self.fast_ok = self.slow_ok = None  # none while no lane needs them
        if self.any_improv and not self.h.compound_sf:
            self.sync_F, self.fast_ok, self.slow_ok, _ = improvised_gates(
                self.improv, self.ep, self.wins, self.rwf, self.rwf_new_max, self.win_steps,
                self.steps_hist, self.steps_total, self.sf, self.h)

    def _sync(self) -> None:
        h = self.h
        if self.any_improv:
            if h.compound_sf:  # S_f compounds per call: the whole rule, every move
                regular, fast, slow, self.sf = sync_decision(
                    self.unsynced, self.improv, self.ep, self.wins, self.rwf, self.rwf_new_max,
                    self.win_steps, self.steps_hist, self.steps_total, self.sf, h)
            else:  # the gates of the last episode end (:meth:`_gates`)
                regular, fast, slow = sync_now(self.unsynced, self.improv, self.sync_F,
                                               self.fast_ok, self.slow_ok, h)
            upd = regular | fast | slow
        else:
            regular = upd = self.unsynced % h.sync_every == 0
        if bool(upd.any()):
            idx = upd.nonzero()[:, 0]
            for t, tt in zip(self.P, self.P_target, strict=True):
                tt[idx] = t[idx]
            n = self.count
            vT = self.mlp.views([t[idx] for t in self.P_target])
            self.ARQ[idx, :n, 3] = forward(vT, self.S2[idx, :n], h.leaky_slope).amax(2)
            self.unsynced = torch.where(upd, 0, self.unsynced)
            self.acc[:, 10] += regular.double()
            if self.any_improv:
                self.acc[:, 8] += fast.double()
                self.acc[:, 9] += slow.double()

    def _end_episodes(self, ended: torch.Tensor, won: torch.Tensor) -> None:
        h = self.h
        e = ended
        a = self.acc
        a[:, 0] = self.env.moves
        a[:, 1] = won.double()
        a[:, 4] = self.eps
        self.bad |= e & ~torch.isfinite(a[:, 11])
        lanes = e.nonzero()[:, 0]
        self.logs[lanes, self.ep[lanes].clamp(max=h.episodes - 1)] = a[lanes]
        self.ep += e.long()
        self.wins += (e & won).long()
        steps = a[:, 0]
        # histories: last pr_window outcomes, last wins' steps, last episodes' steps
        self.win_hist = torch.where(e[:, None], torch.cat([self.win_hist[:, 1:], won[:, None]], 1),
                                    self.win_hist)
        self.steps_hist = torch.where(
            e[:, None], torch.cat([self.steps_hist[:, 1:], steps[:, None]], 1), self.steps_hist)
        w = e & won
        self.win_steps = torch.where(
            w[:, None], torch.cat([self.win_steps[:, 1:], steps[:, None]], 1), self.win_steps)
        self.steps_total += torch.where(e, steps, 0)
        rwf = self.wins.double() / self.ep.clamp(min=1)
        self.rwf = torch.where(e, rwf, self.rwf)
        self.rwf_new_max = torch.where(e, rwf > self.rwf_best, self.rwf_new_max)
        self.rwf_best = torch.where(e, torch.maximum(self.rwf_best, rwf), self.rwf_best)
        self.eps = torch.where(e, next_epsilon(self.eps, h), self.eps)
        self.allowed = conversion_allowed(self.expl, self.ep, self.win_hist, h)
        self._gates()
        self.acc[e] = 0
        self.disc = torch.where(e, 1.0, self.disc)
        self.prev_r = torch.where(e, 0.0, self.prev_r)
        self.env.reset(e)
        self.obs = torch.where(e[:, None], self.env.observe(), self.obs)
        done = ((self.ep >= h.episodes) | self.bad) & self.real
        if bool(done.any()):
            self._flush()
            self._retire(done)

    def _flush(self) -> None:
        """Move the per-move codes recorded since the last flush to the CPU."""
        n = self.tick_no % self.h.chunk or self.h.chunk
        buf = self._code_buf[self._flushed:n].cpu().numpy()
        for lane in range(self.R):
            self._codes[lane].append(buf[:, lane].copy())
        self._flushed = n

    def _retire(self, done: torch.Tensor) -> None:
        """Collect finished (or failed) runs and drop their lanes from the batch."""
        for lane in done.nonzero()[:, 0].tolist():
            run = self.lane_run[lane]
            if run < 0 or run in self.results:
                continue
            bad = bool(self.bad[lane])
            n_ep = int(self.ep[lane])
            codes = np.concatenate(self._codes[lane]) if self._codes[lane] else np.zeros(0)
            logs = self.logs[lane, :n_ep].cpu().numpy()
            moves = int(logs[:, 0].sum()) if len(logs) else 0
            spec = self.specs[run]
            self.results[run] = RunResult(
                spec=spec, case=self.cases[run], logs=logs, codes=codes[:moves].astype(np.int32),
                params=self.mlp.state_dict(self.P, lane), moves=moves,
                status="error" if bad else "complete",
                error=(f"run {spec.name}: loss became NaN or infinite during episode {n_ep + 1}"
                       if bad else ""),
            )
        keep = [i for i in range(self.R) if not bool(done[i]) and self.lane_run[i] >= 0]
        if not keep:
            self.R = 0
            return
        if len(keep) == 1 and self.ghosts:  # keep a ghost lane beside the last run
            ghost = next(i for i in range(self.R) if i != keep[0])
            self.lane_run[ghost] = -1
            keep = sorted(keep + [ghost])
        self._select(keep)

    _PARAMS = ("P", "P_target", "G", "m", "v")
    _LANE = ("expl", "improv", "S", "S2", "ARQ",
             "obs", "prev_r", "first", "eps", "ep", "wins", "win_hist", "rwf", "rwf_best",
             "rwf_new_max", "win_steps", "steps_hist", "steps_total", "unsynced", "sf", "acc",
             "disc", "logs", "bad")
    _ENV = ("pos", "visited", "moves", "mask")

    def _select(self, keep: list[int]) -> None:
        idx = torch.tensor(keep, device=self.device)
        for name in self._LANE:
            setattr(self, name, getattr(self, name)[idx])
        for name in self._PARAMS:
            setattr(self, name, [t[idx] for t in getattr(self, name)])
        for name in ("t_u", "t_v", "t_noise", "t_keys", "_code_buf"):
            setattr(self, name, getattr(self, name)[:, idx])
        self.env.select(idx)
        self.gens = [self.gens[i] for i in keep]
        self.lane_run = [self.lane_run[i] for i in keep]
        self._codes = [self._codes[i] for i in keep]
        self.R = len(keep)
        self._rows = torch.arange(self.R, device=self.device)
        self.real = torch.tensor([r >= 0 for r in self.lane_run], device=self.device)
        self._bind()

    # ------------------------------------------------------------------------ checkpoints --
    def at_chunk_boundary(self) -> bool:
        return self.tick_no % self.h.chunk == 0

    def lane_state(self, lane: int) -> dict:
        """Everything run ``lane`` needs to resume, as tensors (``weights_only`` loadable).
        Taken between chunks, when the run's random streams hold nothing unused."""
        assert self.at_chunk_boundary()
        st = {n: getattr(self, n)[lane].cpu().clone() for n in self._LANE}
        st.update({n: [t[lane].cpu().clone() for t in getattr(self, n)] for n in self._PARAMS})
        st.update({f"env_{n}": getattr(self.env, n)[lane].cpu().clone() for n in self._ENV})
        st["generator"] = self.gens[lane].get_state()
        codes = self._codes[lane]
        st["codes"] = torch.from_numpy(np.concatenate(codes) if codes else
                                       np.zeros(0, np.int32))
        st["scalars"] = torch.tensor([self.tick_no, self.count, self.ptr], dtype=torch.long)
        st["adam_step"] = self.adam_step.cpu().clone()
        return st

    def load_lane_states(self, states: Sequence[dict]) -> None:
        """Resume every lane from :meth:`lane_state` dicts taken at the same tick."""
        if len(states) != self.R:
            raise ValueError("one state per lane is needed")
        ticks = {tuple(st["scalars"].tolist()) for st in states}
        if len(ticks) != 1:
            raise ValueError("lanes resumed together must come from the same tick")
        self.tick_no, self.count, self.ptr = next(iter(ticks))
        for n in self._LANE:
            setattr(self, n, torch.stack([st[n] for st in states]).to(self.device))
        for n in self._PARAMS:
            setattr(self, n, [t.to(self.device) for t in self.mlp.stack([st[n] for st in states])])
        for n in self._ENV:
            setattr(self.env, n, torch.stack([st[f"env_{n}"] for st in states]).to(self.device))
        for g, st in zip(self.gens, states, strict=True):
            g.set_state(st["generator"])
        self._codes = [[st["codes"].numpy()] for st in states]
        self.adam_step = states[0]["adam_step"].to(self.device)
        self._bind()

    @property
    def finished(self) -> bool:
        return all(r in self.results for r in range(len(self.specs)))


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
    env = GridBatch([case], h.reward_config(), h.max_moves)
    W = [params[k].double() for k in ("0.weight", "0.bias", "2.weight", "2.bias", "4.weight",
                                      "4.bias")]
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
    from .reward import discounted_return

    h = hyper or Hyper()
    path, rewards, won = greedy_path(params, case, h)
    gen = torch.Generator().manual_seed(seed)
    noisy = [greedy_path(params, case, h, "noisy", gen)[2] for _ in range(noisy_walks)]
    return {"path": [list(p) for p in path], "steps": len(rewards), "won": won,
            "rewards": rewards, "return": float(sum(rewards)),
            "discounted_return": discounted_return(rewards, h.gamma),
            "reward_per_step": float(sum(rewards)) / len(rewards), "observation": "mean",
            "noisy_walks": noisy_walks, "noisy_win_rate": sum(noisy) / noisy_walks}


def _identity(spec: RunSpec, case: Case, h: Hyper) -> str:
    import json

    return json.dumps({"case": case.to_dict(), "exploration": spec.exploration,
                       "sync": spec.sync, "seed": spec.seed, "hyper": h.to_dict()},
                      sort_keys=True)


def train_runs(
    specs: Sequence[RunSpec],
    hyper: Hyper | None = None,
    cases_path=None,
    device: str = "cpu",
    out_dirs: Sequence | None = None,
    checkpoint_every: int = 500,
    progress: Callable[[Trainer], None] | None = None,
    meta: dict | None = None,
    note_every: float = 30.0,
) -> list[RunResult]:
    """Train ``specs`` as one batch and return one :class:`RunResult` per spec, in order.

    With ``out_dirs`` (one directory per spec) each run's files are written there as soon as
    it finishes (see :mod:`raddqn.results`), and every run is checkpointed at the first chunk
    boundary after each ``checkpoint_every`` episodes of the slowest run in the batch; a run
    whose directory holds a matching checkpoint resumes from it. Runs resumed from different
    ticks train in separate batches, which changes no run's numbers. Every ``note_every``
    seconds each unfinished run's episode count goes to its ``progress.json``.
    """
    import time

    from . import results as rio

    h = hyper or Hyper()
    specs = list(specs)
    cases = [get_case(s.case, cases_path) for s in specs]
    ident = [_identity(s, c, h) for s, c in zip(specs, cases, strict=True)]
    states: list[dict | None] = [None] * len(specs)
    if out_dirs is not None:
        for i, d in enumerate(out_dirs):
            st = rio.load_checkpoint(d)
            if st is not None and st.get("identity") == ident[i]:
                states[i] = st
    groups: dict[int, list[int]] = {}
    for i, st in enumerate(states):
        groups.setdefault(-1 if st is None else int(st["scalars"][0]), []).append(i)

    out: dict[int, RunResult] = {}
    for _tick, members in sorted(groups.items()):
        t0 = time.perf_counter()
        tr = Trainer([RunSpec(cases[i], specs[i].exploration, specs[i].sync, specs[i].seed)
                      for i in members], h, device=device)
        if states[members[0]] is not None:
            tr.load_lane_states([states[i] for i in members])
        next_ck = checkpoint_every * (int(tr.ep[tr.real].min()) // checkpoint_every + 1)
        written: set[int] = set()
        noted = time.perf_counter()
        while not tr.finished:
            if out_dirs is not None and time.perf_counter() - noted >= note_every:
                noted = time.perf_counter()
                for lane, run in enumerate(tr.lane_run):
                    if run >= 0 and run not in tr.results:
                        rio.write_progress(out_dirs[members[run]], int(tr.ep[lane]))
            if (out_dirs is not None and tr.at_chunk_boundary() and tr.R
                    and int(tr.ep[tr.real].min()) >= next_ck):
                for lane, run in enumerate(tr.lane_run):
                    if run >= 0:
                        st = tr.lane_state(lane)
                        st["identity"] = ident[members[run]]
                        rio.save_checkpoint(out_dirs[members[run]], st)
                next_ck += checkpoint_every
            tr.tick()
            for run, res in tr.results.items():
                if run not in written:
                    written.add(run)
                    res.spec = specs[members[run]]
                    if out_dirs is not None:
                        rio.write_run(res, h, out_dirs[members[run]], {
                            "device": str(tr.device), "threads": torch.get_num_threads(),
                            "batch_runs": len(members), "wall_time_s": time.perf_counter() - t0,
                            **(meta or {})})
            if progress is not None and tr.tick_no % 256 == 0:
                progress(tr)
        if progress is not None:  # the batch's last state too (a progress bar ends full)
            progress(tr)
        for run, i in enumerate(members):
            out[i] = tr.results[run]
    return [out[i] for i in range(len(specs))]
