"""The data files the package reads at run time: the case catalogue, the floor families and
their test floors' manifest, and the paper's tables.

Their one copy is the repository's ``config/`` (``config/cases.yaml``, ``config/floors.yaml``,
``config/floors-test-manifest.json``, ``config/paper/*.csv``);
``src/raddqn/config`` links to it, so an editable install reads the repository's files and a
wheel carries them as package data (``pyproject.toml``). Overrides: ``--cases`` (or the
``RADDQN_CASES`` environment variable) for the catalogue, ``--paper`` and ``--table`` for the
tables.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["data_file"]


def data_file(*parts: str) -> Path:
    """The path of a shipped file, e.g. ``data_file("paper", "table2.csv")``."""
    return Path(str(files("raddqn").joinpath("config", *parts)))
