"""``raddqn``: the command line of the RadDQN replication suite.

Every bad input (unknown case, bad catalogue, bad flag or hyperparameter) ends with one line
on stderr naming what is wrong, exit code 2, and nothing written.

:func:`main` parses the arguments (:func:`raddqn.cli.parser.build_parser`, which loads no
command's implementation) and only then imports the module that implements the command it
names (:data:`raddqn.cli.parser.COMMANDS`), so each command loads what it uses: ``raddqn
--help``, ``raddqn cases`` and the floor commands no torch, pandas, scipy or matplotlib,
``raddqn train`` none of the study's scipy, networkx or matplotlib.
"""

from __future__ import annotations

import importlib
import sys

from ..world.cases import CaseError
from ..world.floors import FloorError
from .common import EXIT_USAGE, UsageError, one_line
from .parser import COMMANDS, build_parser

__all__ = ["main", "implementation"]


def implementation(command_path: str):
    """The function that implements the command ``command_path`` (a key of
    :data:`~raddqn.cli.parser.COMMANDS`), its module imported now: the one place the
    package imports one of its modules by name (``tests/test_imports.py``)."""
    module, _, function = COMMANDS[command_path].partition(":")
    return getattr(importlib.import_module(f"{__package__}.{module}"), function)


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return implementation(args.command_path)(args)
    except FloorError as e:  # every problem of a floor file, one line each
        for line in e.problems:
            print(f"raddqn: {line}", file=sys.stderr)
        return EXIT_USAGE
    except (UsageError, CaseError) as e:
        print(f"raddqn: {one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("raddqn: interrupted", file=sys.stderr)
        return 130
