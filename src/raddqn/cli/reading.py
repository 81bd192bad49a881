"""Reading the study commands' inputs: a CSV table, its columns and ground-truth JSON files,
each problem one :class:`~raddqn.cli.common.UsageError` naming the file."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ..world.cases import get_case
from .common import UsageError

__all__ = ["read_csv", "need_columns", "read_ground_truths"]


def read_csv(path, usecols=None):
    """The CSV table at ``path`` (``#`` lines are comments)."""
    try:
        return pd.read_csv(path, comment="#", usecols=usecols)
    except FileNotFoundError:
        raise UsageError(f"{path}: no such file") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise UsageError(f"{path}: not a readable CSV table ({str(e).splitlines()[0]})") from None


def need_columns(df, path, columns):
    """A UsageError naming the ``columns`` that the table ``df`` read from ``path`` lacks."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise UsageError(f"{path}: missing columns {', '.join(missing)}")


def read_ground_truths(paths, cases_file) -> dict:
    """``{case: ground truth}`` of ``raddqn ground-truth --json`` files, each with the case's
    ``grid_size`` (from the catalogue ``cases_file``)."""
    out = {}
    for p in paths:
        try:
            g = json.loads(Path(p).read_text())
        except FileNotFoundError:
            raise UsageError(f"{p}: no such file") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise UsageError(f"{p}: not a ground-truth JSON file ({e})") from None
        if not isinstance(g, dict) or not {"case", "dijkstra", "optimum"} <= set(g):
            raise UsageError(f"{p}: not a ground-truth JSON file (needs case, dijkstra, optimum)")
        g["grid_size"] = get_case(g["case"], cases_file).grid_size
        out[g["case"]] = g
    return out
