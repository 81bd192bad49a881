"""SB3's hyperparameters and how each maps from the paper's Table I:
``config/leaderboard/sb3-hyper.csv`` (agent, parameter, value, table_i, note), read here
without importing Stable-Baselines3. A value of ``-`` is a difference without a parameter."""

from __future__ import annotations

import csv
from functools import cache

from ..data import data_file

__all__ = ["hyper_table", "hyper_markdown", "params", "rollout_steps"]


@cache
def hyper_table() -> tuple[dict, ...]:
    """The table's rows."""
    with open(data_file("leaderboard", "sb3-hyper.csv"), newline="") as f:
        return tuple(csv.DictReader(f))


def hyper_markdown() -> str:
    """The table as Markdown (docs/leaderboard.md holds it; a test compares them)."""
    lines = ["| agent | parameter | value | Table I / the paper | note |",
             "|---|---|---|---|---|"]
    lines += [f"| {r['agent']} | `{r['parameter']}` | {r['value']} | {r['table_i']} | "
              f"{r['note']} |".replace("|  |", "| |") for r in hyper_table()]
    return "\n".join(lines) + "\n"


def _value(text: str):
    """A value of the table: an int, a float, a bool, a list of ints, or a name."""
    if text in ("True", "False"):
        return text == "True"
    if text.startswith("[") and text.endswith("]"):
        return [int(v) for v in text[1:-1].split(",")]
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def params(agent: str) -> dict:
    """An agent's parameters (rows whose value is not ``-``)."""
    return {r["parameter"]: _value(r["value"]) for r in hyper_table() if r["agent"] == agent
            and r["value"] != "-"}


def rollout_steps(agent: str) -> int:
    """The environment steps of one rollout of an on-policy agent (its budget's unit)."""
    p = params(agent)
    return int(p["n_envs"]) * int(p["n_steps"])
