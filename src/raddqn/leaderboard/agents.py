"""Agents through one interface, registered by name (docs/leaderboard.md#agents).

An agent is anything with two methods:

``train(task, budget, seed, out_dir) -> dict``
    Learn on ``task`` (a :class:`Task`: how to make the environment the protocol trains on, the
    floors it may see) for at most ``budget`` environment steps, drawing everything random from
    ``seed``; write what it likes under ``out_dir`` (its network, logs); return the learning
    curve as ``{"curve": rows}``, one dict per finished training episode with at least
    ``env_steps`` (the steps used when it ended), ``return`` (undiscounted) and ``won``, and
    ``env_steps`` (the steps it used in all, at most ``budget``).
``act(obs, mask, env) -> int``
    The greedy move for the observation ``obs`` with the valid moves ``mask`` (8 booleans).
    ``env`` is the unwrapped :class:`raddqn.world.env.RadGridEnv` being scored; a learning agent
    must not look at it. Agents that read the floor itself (``greedy-exposure``, ``oracle``)
    say so with ``privileged = True``, and the leaderboard marks their rows.

The built-in agents are listed in :data:`BUILTIN` (name -> ``"module:factory"``, imported only
when used, so that naming an agent costs no import of Stable-Baselines3). A user's agent plugs
in by a dotted path ``"package.module:factory"`` in the leaderboard's configuration
(``agents: {mine: "mypkg.agents:make"}``) or through the entry-point group
``raddqn.agents`` of an installed package. **That is user code by design**: the leaderboard
imports and runs it because the configuration names it, and never otherwise. A factory is
called as ``factory(name, **options)`` and returns the agent.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Protocol, runtime_checkable

__all__ = ["Agent", "Task", "AgentError", "BUILTIN", "ENTRY_POINT_GROUP", "RADDQN_AGENTS",
           "agent_names", "make_agent", "resolve_factory"]

ENTRY_POINT_GROUP = "raddqn.agents"

#: the six RadDQN variants, by the names the leaderboard gives them (exploration, sync): the
#: paper's RadDQN is the improvised sync (Algorithm 2), its vanilla DQN the vanilla sync
RADDQN_AGENTS = {
    f"raddqn-{e}-{s}": (e, s)
    for e, s in (("vanilla", "vanilla"), ("vanilla", "improvised"), ("partial", "vanilla"),
                 ("partial", "improvised"), ("restricted", "vanilla"),
                 ("restricted", "improvised"))
}

#: built-in agents: name -> "module:factory" (imported when the agent is made)
BUILTIN: dict[str, str] = {
    **{name: "raddqn.leaderboard.raddqn_agents:make" for name in RADDQN_AGENTS},
    "sb3-dqn": "raddqn.leaderboard.sb3_agents:make",
    "maskable-ppo": "raddqn.leaderboard.sb3_agents:make",
    "random": "raddqn.leaderboard.baselines:make",
    "greedy-exposure": "raddqn.leaderboard.baselines:make",
    "oracle": "raddqn.leaderboard.baselines:make",
}

_NAME = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")
_DOTTED = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


class AgentError(ValueError):
    """A bad agent name, path or budget: one readable line."""


@dataclass(frozen=True)
class Task:
    """What an agent trains on: a protocol's environment and floors.

    ``env_kwargs`` are ``gymnasium.make("RadGrid-v0", **env_kwargs)``'s arguments (one floor
    for ``single-floor``, a family's train split for ``generalise``); :meth:`make_env` builds
    one environment, :meth:`make_vec` the native vector environment over ``num_envs`` of them.
    ``floors`` are the :class:`raddqn.world.cases.Case` objects training may draw (one for
    ``single-floor``; for ``generalise`` empty: the environment draws them), ``hyper`` the
    RadDQN hyperparameters of the protocol (:class:`raddqn.agent.hyper.Hyper`), whose reward,
    discount and move cap every agent is scored with.
    """

    protocol: str
    split: str
    env_kwargs: Mapping[str, Any]
    floors: tuple = ()
    family: str | None = None
    hyper: Any = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def make_env(self, **over):
        import gymnasium as gym

        import raddqn  # noqa: F401  (registers RadGrid-v0)

        return gym.make("RadGrid-v0", **{**self.env_kwargs, **over})

    def make_vec(self, num_envs: int, **over):
        from ..world.vector_env import RadGridVectorEnv

        return RadGridVectorEnv(num_envs=num_envs, **{**self.env_kwargs, **over})


@runtime_checkable
class Agent(Protocol):
    """The interface (module docstring)."""

    name: str

    def train(self, task: Task, budget: int, seed: int, out_dir) -> dict: ...

    def act(self, obs, mask, env) -> int: ...


def resolve_factory(name: str, path: str | None = None) -> Callable:
    """The factory of agent ``name``: ``path`` ("module:attr", from the configuration), else a
    built-in, else an entry point of :data:`ENTRY_POINT_GROUP`. Raises :class:`AgentError`."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise AgentError(f"agent {name!r}: a name is lower-case letters, digits, '-', '_' "
                         f"and '.'")
    if path is None:
        path = BUILTIN.get(name)
    if path is None:
        eps = {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
        if name in eps:
            return eps[name].load()
        raise AgentError(f"agent {name!r}: unknown (built in: {', '.join(agent_names())}; "
                         f"or name its factory in the configuration's plugins: "
                         f"{{{name}: 'package.module:make'}})")
    if not isinstance(path, str) or not _DOTTED.match(path):
        raise AgentError(f"agent {name!r}: factory {path!r} is not 'package.module:function'")
    module, attr = path.split(":")
    try:
        obj = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise AgentError(f"agent {name!r}: cannot load {path}: {e}") from None
    if not callable(obj):
        raise AgentError(f"agent {name!r}: {path} is not callable")
    return obj


def make_agent(name: str, path: str | None = None, **options) -> Agent:
    """Build agent ``name`` (see :func:`resolve_factory`) with ``options``; checks that it has
    the interface."""
    agent = resolve_factory(name, path)(name, **options)
    missing = [m for m in ("train", "act") if not callable(getattr(agent, m, None))]
    if missing:
        raise AgentError(f"agent {name!r}: its factory returned an object without "
                         f"{' and '.join(missing)}()")
    return agent


def agent_names() -> list[str]:
    """The built-in agents' names and those of the installed entry points."""
    eps = [ep.name for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)]
    return list(BUILTIN) + sorted(set(eps) - set(BUILTIN))
