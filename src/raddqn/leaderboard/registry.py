"""The agents by name: the built-in factories, and a user's through
:func:`raddqn.leaderboard.agents.user_factory` (docs/leaderboard.md#agents)."""

from __future__ import annotations

from collections.abc import Callable

from . import baselines, raddqn_agents, sb3_agents
from .agents import (
    BUILTIN_NAMES,
    RADDQN_AGENTS,
    Agent,
    AgentError,
    check_name,
    entry_points,
    user_factory,
)

__all__ = ["BUILTIN", "agent_names", "make_agent", "resolve_factory"]

#: the built-in agents: name -> factory(name, **options)
BUILTIN: dict[str, Callable] = {
    **{name: raddqn_agents.make for name in RADDQN_AGENTS},
    "sb3-dqn": sb3_agents.make,
    "maskable-ppo": sb3_agents.make,
    "random": baselines.make,
    "greedy-exposure": baselines.make,
    "oracle": baselines.make,
}
assert tuple(BUILTIN) == BUILTIN_NAMES


def resolve_factory(name: str, path: str | None = None) -> Callable:
    """The factory of agent ``name``: ``path`` ("module:attr", the configuration's plugins),
    else a built-in, else an installed entry point. Raises :class:`AgentError`."""
    check_name(name)
    if path is None and name in BUILTIN:
        return BUILTIN[name]
    return user_factory(name, path)


def make_agent(name: str, path: str | None = None, **options) -> Agent:
    """Build agent ``name`` (:func:`resolve_factory`) with ``options``; checks that it has the
    interface."""
    agent = resolve_factory(name, path)(name, **options)
    missing = [m for m in ("train", "act") if not callable(getattr(agent, m, None))]
    if missing:
        raise AgentError(f"agent {name!r}: its factory returned an object without "
                         f"{' and '.join(missing)}()")
    return agent


def agent_names() -> list[str]:
    """The built-in agents' names, then those of the installed entry points."""
    return list(BUILTIN) + sorted(set(entry_points()) - set(BUILTIN))
