"""Stable-Baselines3's ``VecEnv`` over the native vector environment (docs/environment.md).

SB3 steps its own :class:`stable_baselines3.common.vec_env.VecEnv` API, not Gymnasium's
``VectorEnv``, and ships no adapter from one; :class:`RadGridSB3VecEnv` is that adapter over
:class:`raddqn.world.vector_env.RadGridVectorEnv`:

- ``reset()`` returns the observations (``(B, D)`` float32) and keeps the infos, split into B
  dicts, as ``reset_infos``; :meth:`seed` gives the next reset the seeds s, s + 1, ...
- ``step_wait()`` returns ``(obs, rewards, dones, infos)`` with SB3's same-step autoreset
  (``DummyVecEnv``'s convention): ``dones = terminated | truncated``; a done sub-environment's
  info holds ``terminal_observation`` (a copy of its last observation) and
  ``TimeLimit.truncated`` (``truncated and not terminated``; a failure is a truncation here),
  and it is reset at once (``reset(options={"reset_mask": dones})``), its first observation
  replacing its last, so the vector environment's own next-step autoreset never runs.
  Rewards are float32, as ``DummyVecEnv`` hands them out.
- ``env_method("action_masks")`` returns the B rows of ``action_masks()``: sb3-contrib's
  ``get_action_masks`` stacks them for MaskablePPO.

Over the same seeds and actions it gives what ``DummyVecEnv`` over B single ``RadGrid-v0``
environments gives (``tests/test_leaderboard.py``). It also records every finished episode
(:attr:`episodes`: the steps used when it ended, its return and whether it won), the learning
curve the leaderboard writes.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

__all__ = ["RadGridSB3VecEnv", "split_infos"]


def split_infos(info: dict, n: int) -> list[dict]:
    """Gymnasium's ``_key``-masked info arrays as ``n`` per-sub-environment dicts."""
    out: list[dict] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        where = info["_" + key]
        if isinstance(value, dict):
            parts = split_infos(value, n)
            for i in np.flatnonzero(where):
                out[i][key] = parts[i]
        else:
            for i in np.flatnonzero(where):
                v = value[i]
                out[i][key] = v.item() if isinstance(v, np.generic) else v
    return out


class RadGridSB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a :class:`~raddqn.world.vector_env.RadGridVectorEnv`."""

    def __init__(self, venv):
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space,
                         venv.single_action_space)
        self._actions = None
        self._ret = np.zeros(self.num_envs)
        self._steps = 0
        #: finished episodes: (env steps used so far, return, won)
        self.episodes: list[tuple[int, float, bool]] = []

    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, info = self.venv.reset(seed=seeds)
        self.reset_infos = split_infos(info, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        self._ret[:] = 0.0
        return np.array(obs, dtype=np.float32, copy=True)

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions).reshape(-1)

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        obs = np.array(obs, dtype=np.float32, copy=True)
        dones = term | trunc
        infos = split_infos(info, self.num_envs)
        self._steps += self.num_envs
        self._ret += rew
        if dones.any():
            for i in np.flatnonzero(dones):
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                infos[i]["terminal_observation"] = obs[i].copy()
                self.episodes.append((self._steps, float(self._ret[i]), bool(term[i])))
                self._ret[i] = 0.0
            first, rinfo = self.venv.reset(options={"reset_mask": dones})
            obs[dones] = first[dones]
            parts = split_infos(rinfo, self.num_envs)
            for i in np.flatnonzero(dones):
                self.reset_infos[i] = parts[i]
        return obs, rew.astype(np.float32), dones, infos

    def action_masks(self) -> np.ndarray:
        return self.venv.action_masks()

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        value = getattr(self.venv, attr_name)  # one value for all the sub-environments
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        raise AttributeError(f"RadGridSB3VecEnv: cannot set {attr_name} per sub-environment")

    def env_method(self, method_name, *args, indices=None, **kwargs):
        idx = list(self._get_indices(indices))
        if method_name == "action_masks":
            masks = self.venv.action_masks()
            return [masks[i] for i in idx]
        raise AttributeError(f"RadGridSB3VecEnv: no per-sub-environment method {method_name}")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
