"""RadDQN training: R independent runs in lockstep, one tick a move (Algorithms 1 and 2).

A *run* is one (case, exploration, sync, seed). A :class:`Trainer` holds R runs as one tensor
program: each run has its own floor (a :class:`raddqn.world.core.GridBatch` lane), network
(:mod:`raddqn.agent.qnet`), Adam state, replay memory, epsilon and statistics; every tick each run
makes exactly one move, and a finished episode resets only its own run. Everything a run draws
at random comes from its own generator, refilled in fixed-size chunks, so a run's numbers do
not depend on R or on the other runs (tested: alone, and inside batches, bit for bit on the
same machine). :func:`raddqn.agent.runner.train_runs` drives trainers, with checkpoints and files.

The algorithm, top to bottom in :meth:`Trainer.tick` (defaults follow the authors' release):

1. Act (paper Algorithm 1, :mod:`raddqn.agent.exploration`): greedy move on the online network's Q
   values over the valid moves; with probability epsilon a random valid move a_r, which
   ``restricted`` exploration turns back into the greedy move when its peeked reward is below
   the previous reward (not on an episode's first move), and ``partial`` does so only after 10
   episodes with more than 30 % of the last 10 won.
2. Move, observe with uniform noise in [0, 1/N), store (s, a, r, s', won) in the replay memory
   (:mod:`raddqn.agent.replay`; failures are stored with done = False).
3. Learn: once the memory holds more than 30 transitions, one Adam step on the MSE between
   Q(s, a) and eq. 1's target r + 0.9 (1 - done) max_a' Q_target(s', a') over 30 transitions
   drawn without replacement.
4. Sync the target network (paper Algorithm 2, :mod:`raddqn.agent.sync`): ``vanilla`` every 600
   moves; ``improvised`` by the release's fast / slow rules on the win history.
5. Episode end: log, lower epsilon by 1 / episodes while above 0.1, reset (a family run,
   :mod:`raddqn.agent.episode_floors`, first loads its next floor into its lane).

With ``Hyper.move_budget`` every run of a batch stops after that many ticks (its moves), the
partial episode dropped from its log (docs/trainer.md).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from ..world.cases import get_case
from ..world.core import GridBatch
from .episode_floors import EpisodeFloors, check_family_runs, family_floor
from .exploration import choose_action, conversion_allowed, next_epsilon
from .history import WinHistory, empty_history, record_episodes
from .hyper import ACTION_TYPES, EXPLORATIONS, LOG_COLUMN, LOG_FIELDS, Hyper, RunResult, RunSpec
from .qnet import MLP, adam_step, forward, mse_grad
from .replay import SLOT, SLOT_FIELDS, distinct_keys, random_keys, sample_minibatch, td_target
from .sync import improvised_gates, sync_decision, sync_now

__all__ = ["Trainer", "run_generator"]

C = LOG_COLUMN  # the episode log's columns by name
#: the floors of its family runs a trainer keeps built (case and tables), the least recently
#: drawn dropped first (a 16 x 16 floor's tables are some 10 kB)
FLOOR_CACHE = 2048
#: the log column counting each action type, indexed by the type's code (0, 1, 2)
ACTION_TYPE_COLUMNS = tuple(C[f"n_{t}"] for t in ACTION_TYPES)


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
        check_family_runs(self.specs, h)
        # With several intra-op threads, a batched product with a single batch entry and one
        # row takes another kernel path on CPU; a run alone then computes beside a ghost copy
        # whose results are dropped. With one thread (the default) no ghost is needed.
        self.lane_run = list(range(len(self.specs)))
        self.ghosts = self._needs_ghosts()
        if len(self.specs) == 1 and self.ghosts:
            self.lane_run = [0, -1]
        # a family run's floor stream, per lane (None: a run on one case); its first draw is
        # the floor of its first episode (raddqn.agent.episode_floors)
        self.lane_floors = [EpisodeFloors.of(self.specs[max(r, 0)]) for r in self.lane_run]
        self._floor_built: dict[tuple[str, int], tuple] = {}
        first = {max(r, 0): family_floor(fs.family, fs.next())
                 for r, fs in zip(self.lane_run, self.lane_floors, strict=True) if fs is not None}
        self.cases = [first[i] if s.family is not None else get_case(s.case, cases_path)
                      for i, s in enumerate(self.specs)]
        self.any_family = bool(first)
        lane_cases = [self.cases[max(r, 0)] for r in self.lane_run]
        # the network's input: the paper's per-source planes or the fixed planes
        # (h.observation; raddqn.world.core.observation_size)
        self.env = GridBatch(lane_cases, h.reward_config(), h.max_moves, dev, dt,
                             observation=h.observation)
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
        # each a list of the layers' weights and biases, stacked over the lanes (MLP.stack)
        self.online_params = self.mlp.stack([self.mlp.init(g, dev, dt) for g in self.gens])
        self.target_params = [t.clone() for t in self.online_params]  # the target network
        self.grads = self.mlp.zeros(R, dev, dt)  # the loss's gradient of online_params
        self.m = self.mlp.zeros(R, dev, dt)
        self.v = self.mlp.zeros(R, dev, dt)
        self.adam_step = torch.zeros((), dtype=dt, device=dev)

        # replay memory (the fill level is the same for every lane: one move per tick)
        M = h.replay_size
        self.states = torch.zeros(R, M, D, dtype=dt, device=dev)  # s of each stored transition
        self.next_states = torch.zeros(R, M, D, dtype=dt, device=dev)  # and its s'
        # per slot (SLOT_FIELDS): action, reward, gamma (1 - done), and the cached
        # max_a' Q_target(s', a'), computed when the transition is stored and for the whole
        # memory at each target update: target values change only then, so no minibatch
        # needs a target forward.
        self.slots = torch.zeros(R, M, len(SLOT_FIELDS), dtype=dt, device=dev)
        self.count = 0
        self.ptr = 0

        # episode and run statistics
        z = lambda dtype=torch.long: torch.zeros(R, dtype=dtype, device=dev)  # noqa: E731
        self.obs = self.env.observe()
        self.prev_r = z(dt)
        self.first = torch.ones(R, dtype=torch.bool, device=dev)
        self.eps = torch.full((R,), h.eps_start, dtype=torch.float64, device=dev)
        # the win history of Algorithms 1 and 2 (raddqn.agent.history), one attribute per field
        self._set_history(empty_history(R, h, dev))
        self.unsynced = z()
        # Algorithm 2's S_f per lane (compounded each move with compound_sf)
        self.sync_freq = torch.full((R,), float(h.sync_every), dtype=torch.float64, device=dev)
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
        self._type_col = torch.tensor(ACTION_TYPE_COLUMNS, device=dev)
        self._bind()

    def _needs_ghosts(self) -> bool:
        return torch.get_num_threads() > 1

    def _bind(self) -> None:
        """Views of the flat parameter rows (valid until the rows are reallocated) and the
        state derived from the lanes' statistics."""
        self.online_views = self.mlp.views(self.online_params)  # (weight, bias) per layer
        self.grad_views = self.mlp.views(self.grads)
        self.target_views = self.mlp.views(self.target_params)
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
            keys.append(random_keys(g, T, M, self.device))
        self.t_u = torch.stack(u, 1)  # (T, R)
        self.t_v = torch.stack(v, 1)
        self.t_noise = torch.stack(noise, 1).mul_(1.0 / self.N)  # (T, R, D)
        self.t_keys = distinct_keys(torch.stack(keys, 1), M)  # (T, R, M)

    # ------------------------------------------------------------------------------- tick --
    def tick(self) -> None:
        h, env, rows = self.h, self.env, self._rows
        k = self.tick_no % h.chunk
        if k == 0:
            self._refill()
            self._flushed = 0

        # 1. act (Algorithm 1; its gate `allowed` changes only at episode ends)
        q = forward(self.online_views, self.obs[:, None], h.leaky_slope)[:, 0]
        action, atype = choose_action(q, env.mask, self.t_u[k], self.t_v[k], self.eps,
                                      self.first, self.allowed, env.peek, self.prev_r, h)

        # 2. move, observe, remember
        cell, r, won, fail = env.step(action)
        s2 = env.observe(self.t_noise[k] if h.noise else None)
        p = self.ptr
        self.states[:, p] = self.obs
        self.next_states[:, p] = s2
        q_next = forward(self.target_views, s2[:, None], h.leaky_slope)[:, 0].amax(1)
        slot = {"action": action.to(self.dtype), "reward": r, "discount": h.gamma * ~won,
                "q_next_max": q_next}
        self.slots[:, p] = torch.stack([slot[f] for f in SLOT_FIELDS], 1)
        self.ptr = (p + 1) % h.replay_size
        self.count = min(self.count + 1, h.replay_size)
        self._code_buf[k] = cell * 4 + atype
        self.unsynced += 1

        # 3. learn
        loss = None
        if self.count > h.batch_size:
            idx = sample_minibatch(self.t_keys[k], self.count, h.batch_size)
            bi = rows[:, None]
            arq = self.slots[bi, idx]
            y = td_target(arq[..., SLOT["reward"]], arq[..., SLOT["discount"]],
                          arq[..., SLOT["q_next_max"]])  # eq. 1
            loss = mse_grad(self.online_views, self.grad_views, self.states[bi, idx],
                            arq[..., SLOT["action"]].long(), y, h.leaky_slope)
            self.adam_step += 1
            adam_step(self.online_params, self.grads, self.m, self.v, self.adam_step, h)
            # (a NaN or infinite loss shows in the episode's loss sum: checked at its end)
            # 4. sync (Algorithm 2), checked after every training step
            self._sync()

        # 5. bookkeeping (the episode's sums; steps, win and epsilon are filled in at its end)
        ended = won | (fail != 0)
        a = self.acc
        rr = r.double()
        a[:, C["return"]] += rr
        a[:, C["discounted_return"]] += self.disc * rr
        a.index_put_((rows, self._type_col[atype]), self._one64, accumulate=True)
        if loss is not None:
            a[:, C["loss_sum"]] += loss
            a[:, C["loss_count"]] += 1
        self.disc *= h.gamma
        self.prev_r = r
        self.first = ended
        self.obs = s2
        self.tick_no += 1
        if bool(ended.any()):
            self._end_episodes(ended, won)
        if k == h.chunk - 1:
            self._flush()
        if self.out_of_moves and self.R:  # the move budget ends every run left, mid-episode
            self._flush()
            self._retire(self.real.clone())

    @property
    def out_of_moves(self) -> bool:
        """Whether the runs have made ``h.move_budget`` moves (every lane of a batch moves
        once a tick from tick 0, so a run's moves are the tick count)."""
        return 0 < self.h.move_budget <= self.tick_no

    def _gates(self) -> None:
        """Algorithm 2's episode-level half, kept until the next episode ends (with
        ``compound_sf`` S_f changes every move, so :meth:`_sync` does it all every move)."""
        self.sync_F = self.fast_ok = self.slow_ok = None  # none while no lane needs them
        if self.any_improv and not self.h.compound_sf:
            self.sync_F, self.fast_ok, self.slow_ok, _ = improvised_gates(
                self.improv, self.ep, self.entries, self.wins, self.rwf, self.rwf_new_max,
                self.win_steps, self.steps_hist, self.steps_total, self.sync_freq, self.h)

    def _sync(self) -> None:
        h = self.h
        if self.any_improv:
            if h.compound_sf:  # S_f compounds per call: the whole rule, every move
                regular, fast, slow, self.sync_freq = sync_decision(
                    self.unsynced, self.improv, self.ep, self.entries, self.wins, self.rwf,
                    self.rwf_new_max, self.win_steps, self.steps_hist, self.steps_total,
                    self.sync_freq, h)
            else:  # the gates of the last episode end (:meth:`_gates`)
                regular, fast, slow = sync_now(self.unsynced, self.improv, self.sync_F,
                                               self.fast_ok, self.slow_ok, h)
            upd = regular | fast | slow
        else:
            regular = upd = self.unsynced % h.sync_every == 0
        if bool(upd.any()):
            idx = upd.nonzero()[:, 0]
            for t, tt in zip(self.online_params, self.target_params, strict=True):
                tt[idx] = t[idx]
            n = self.count
            synced = self.mlp.views([t[idx] for t in self.target_params])
            self.slots[idx, :n, SLOT["q_next_max"]] = forward(synced, self.next_states[idx, :n],
                                                              h.leaky_slope).amax(2)
            self.unsynced = torch.where(upd, 0, self.unsynced)
            self.acc[:, C["sync_regular"]] += regular.double()
            if self.any_improv:
                self.acc[:, C["sync_fast"]] += fast.double()
                self.acc[:, C["sync_slow"]] += slow.double()

    def _end_episodes(self, ended: torch.Tensor, won: torch.Tensor) -> None:
        h = self.h
        e = ended
        a = self.acc
        a[:, C["steps"]] = self.env.moves
        a[:, C["win"]] = won.double()
        a[:, C["epsilon"]] = self.eps
        self.bad |= e & ~torch.isfinite(a[:, C["loss_sum"]])
        lanes = e.nonzero()[:, 0]
        self.logs[lanes, self.ep[lanes].clamp(max=h.episodes - 1)] = a[lanes]
        self._set_history(record_episodes(self._history(), e, won, a[:, C["steps"]], h))
        self.eps = torch.where(e, next_epsilon(self.eps, h), self.eps)
        self.allowed = conversion_allowed(self.expl, self.ep, self.win_hist, h)
        self._gates()
        self.acc[e] = 0
        self.disc = torch.where(e, 1.0, self.disc)
        self.prev_r = torch.where(e, 0.0, self.prev_r)
        done = ((self.ep >= h.episodes) | self.bad | self.out_of_moves) & self.real
        if self.any_family:  # a new floor for each family run that goes on, before its reset
            self._next_floors((e & ~done).nonzero()[:, 0].tolist())
        self.env.reset(e)
        self.obs = torch.where(e[:, None], self.env.observe(), self.obs)
        if bool(done.any()):
            self._flush()
            self._retire(done)

    def _floor(self, family: str, k: int) -> tuple:
        """Floor ``k`` of ``family``: ``(case, tables)``, built once, then kept (shared by the
        lanes; the least recently drawn dropped first)."""
        key = (family, k)
        built = self._floor_built.pop(key, None)
        if built is None:
            case = family_floor(family, k)
            built = case, self.env.tables_of(case)
            if len(self._floor_built) >= FLOOR_CACHE:
                self._floor_built.pop(next(iter(self._floor_built)))
        self._floor_built[key] = built
        return built

    def _next_floors(self, lanes: Sequence[int]) -> None:
        """Each family lane of ``lanes`` draws its next floor from its floor stream and plays
        it from its next reset (its tables copied into the lane's in place)."""
        moved, cases, tables = [], [], []
        for lane in lanes:
            fs = self.lane_floors[lane]
            if fs is None:
                continue
            case, t = self._floor(fs.family, fs.next())
            moved.append(lane)
            cases.append(case)
            tables.append(t)
        self.env.set_floors(moved, cases, tables)

    def _history(self) -> WinHistory:
        return WinHistory(*(getattr(self, f) for f in WinHistory._fields))

    def _set_history(self, hs: WinHistory) -> None:
        for f, v in zip(WinHistory._fields, hs, strict=True):
            setattr(self, f, v)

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
            moves = int(logs[:, C["steps"]].sum()) if len(logs) else 0
            if not bad and n_ep < self.h.episodes:  # stopped by the move budget
                moves = self.h.move_budget
            spec = self.specs[run]
            fs = self.lane_floors[lane]
            self.results[run] = RunResult(
                spec=spec, case=self.cases[run], logs=logs, codes=codes[:moves].astype(np.int32),
                params=self.mlp.state_dict(self.online_params, lane), moves=moves,
                status="error" if bad else "complete",
                error=(f"run {spec.name}: loss became NaN or infinite during episode {n_ep + 1}"
                       if bad else ""),
                floors=None if fs is None else np.array(fs.played[:n_ep], dtype=np.int64),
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

    _PARAMS = ("online_params", "target_params", "grads", "m", "v")
    _LANE = ("expl", "improv", "states", "next_states", "slots",
             "obs", "prev_r", "first", "eps", *WinHistory._fields, "unsynced", "sync_freq",
             "acc", "disc", "logs", "bad")
    _ENV = ("pos", "visited", "moves", "mask")
    #: the names of attributes in a checkpoint where they differ: those they had before they
    #: were renamed, so that a checkpoint written before resumes
    _SAVED_AS = {"online_params": "P", "target_params": "P_target", "grads": "G", "states": "S",
                 "next_states": "S2", "slots": "ARQ", "sync_freq": "sf"}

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
        self.lane_floors = [self.lane_floors[i] for i in keep]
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
        key = lambda n: self._SAVED_AS.get(n, n)  # noqa: E731
        st = {key(n): getattr(self, n)[lane].cpu().clone() for n in self._LANE}
        st.update({key(n): [t[lane].cpu().clone() for t in getattr(self, n)]
                   for n in self._PARAMS})
        st.update({f"env_{n}": getattr(self.env, n)[lane].cpu().clone() for n in self._ENV})
        st["generator"] = self.gens[lane].get_state()
        codes = self._codes[lane]
        st["codes"] = torch.from_numpy(np.concatenate(codes) if codes else
                                       np.zeros(0, np.int32))
        st["scalars"] = torch.tensor([self.tick_no, self.count, self.ptr], dtype=torch.long)
        fs = self.lane_floors[lane]
        if fs is not None:  # a family run: the floors drawn so far, the current one last
            st["floors"] = torch.tensor(fs.played, dtype=torch.long)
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
        key = lambda n: self._SAVED_AS.get(n, n)  # noqa: E731
        for n in self._LANE:
            setattr(self, n, torch.stack([st[key(n)] for st in states]).to(self.device))
        for n in self._PARAMS:
            setattr(self, n, [t.to(self.device)
                              for t in self.mlp.stack([st[key(n)] for st in states])])
        for n in self._ENV:
            setattr(self.env, n, torch.stack([st[f"env_{n}"] for st in states]).to(self.device))
        for g, st in zip(self.gens, states, strict=True):
            g.set_state(st["generator"])
        if self.any_family:  # each family lane back on its stream and its episode's floor
            lanes = []
            for lane, (fs, st) in enumerate(zip(self.lane_floors, states, strict=True)):
                if (fs is None) != ("floors" not in st):
                    raise ValueError("a checkpoint of a family run resumes a family run only")
                if fs is not None:
                    self.lane_floors[lane] = fs = EpisodeFloors(fs.family, fs.split, fs.seed)
                    fs.restore(st["floors"].tolist())
                    lanes.append(lane)
            built = [self._floor(self.lane_floors[i].family, self.lane_floors[i].played[-1])
                     for i in lanes]
            self.env.set_floors(lanes, [c for c, _ in built], [t for _, t in built])
        self._codes = [[st["codes"].numpy()] for st in states]
        self.adam_step = states[0]["adam_step"].to(self.device)
        self._bind()

    @property
    def finished(self) -> bool:
        return all(r in self.results for r in range(len(self.specs)))


