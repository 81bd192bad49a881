"""What every ``raddqn`` command shares: the one-line usage error, argument types, common flags
and reading YAML files.

Every bad input ends as a :class:`UsageError` (or :class:`raddqn.world.cases.CaseError`), which
:func:`raddqn.cli.main` prints as one line on stderr with exit code :data:`EXIT_USAGE`. The
parser (:mod:`raddqn.cli.parser`) is built from this module, so it imports nothing heavy (no
torch, pandas, scipy, networkx or matplotlib).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from ..agent.hyper import STEPS
from ..world.budgets import DEFAULT_TIME_BUDGET
from ..world.cases import _one_line, get_case
from ..world.floors import load_floor
from ..world.reward import MODES, RewardConfig

__all__ = ["EXIT_USAGE", "print_floor_contents", "SEED_LIMIT", "UsageError", "Parser",
           "positive_int", "nonnegative_int", "probability", "seed", "seed_problem",
           "yaml_problem", "read_yaml", "add_cases_flag", "add_reward_flags", "one_line",
           "add_step_flag", "add_floor_flag", "add_budget_flags", "budgets", "case_of",
           "floor_max_moves"]

EXIT_USAGE = 2
SEED_LIMIT = 2 ** 64  #: seeds are 0 <= seed < 2**64 (what torch.Generator.manual_seed takes)
one_line = _one_line


class UsageError(Exception):
    """A bad command line or configuration value (printed as one line, exit 2)."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one-line :class:`UsageError` s."""

    def error(self, message):  # one line instead of usage + message
        # main() prefixes every message with "raddqn: "; name the subcommand, if any, once
        cmd = self.prog.partition(" ")[2]
        raise UsageError(f"{cmd + ': ' if cmd else ''}{message} (see {self.prog} --help)")


def _number(text: str, kind, what: str):
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    v = _number(text, int, "a positive integer")
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    v = _number(text, int, "an integer")
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be at least 0, got {v}")
    return v


def probability(text: str) -> float:
    """argparse type: a number strictly between 0 and 1."""
    v = _number(text, float, "a number")
    if not 0 < v < 1:
        raise argparse.ArgumentTypeError(f"must lie strictly between 0 and 1, got {v}")
    return v


def seed_problem(v) -> str | None:
    """Why ``v`` is not a usable seed, or None."""
    if not isinstance(v, int) or isinstance(v, bool):
        return f"expected an integer, got {v!r}"
    if not 0 <= v < SEED_LIMIT:
        return f"must lie in [0, 2**64), got {v}"
    return None


def seed(text: str) -> int:
    """argparse type: a seed, 0 <= seed < 2**64."""
    v = _number(text, int, "an integer")
    problem = seed_problem(v)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return v


def yaml_problem(e: yaml.YAMLError) -> str:
    """A one-line description of a YAML error (PyYAML's own text spans several lines)."""
    mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
    if mark is not None:
        where = f" at line {mark.line + 1}, column {mark.column + 1}"
    elif getattr(e, "position", None) is not None:  # yaml.reader.ReaderError
        where = f" at character {e.position + 1}"
    else:
        where = ""
    problem = getattr(e, "problem", None) or getattr(e, "reason", None)
    return f"not valid YAML{where}" + (f" ({_one_line(problem)})" if problem else "")


def read_yaml(path, what: str):
    """The YAML document in ``path``; any problem is a one-line UsageError naming ``path``."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError(f"{path}: cannot read {what} ({e})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise UsageError(f"{path}: {what}: {yaml_problem(e)}") from None
    except RecursionError:
        raise UsageError(f"{path}: {what}: nested too deeply") from None


def add_cases_flag(p) -> None:
    p.add_argument("--cases", metavar="PATH", default=None,
                   help="case catalogue YAML (default: $RADDQN_CASES, else the shipped "
                   "config/cases.yaml)")


def add_floor_flag(p, many: bool = False) -> None:
    p.add_argument("--floor", metavar="FILE", nargs="+" if many else None, default=None,
                   help="a floor file (YAML: walls, shielding, any size; docs/floors.md) "
                   "instead of a catalogue case" + ("; several train one after another" if many
                                                     else ""))


def case_of(args, positional: bool = False):
    """The floor a command plays: ``--floor FILE`` or the case (``args.case``) from the
    catalogue; exactly one of them (a :class:`UsageError` otherwise)."""
    flag = "CASE" if positional else "--case"
    cmd = getattr(args, "command", None)
    where = f"{cmd}: " if cmd else ""
    if args.floor is not None and args.case is not None:
        raise UsageError(f"{where}give {flag} or --floor, not both")
    if args.floor is not None:
        return load_floor(args.floor)
    if args.case is None:
        raise UsageError(f"{where}give {flag} or --floor FILE")
    return get_case(args.case, args.cases)


def print_floor_contents(case) -> None:
    """A floor's sources and walls, a line each, as ``raddqn show`` and ``raddqn floors show``
    print them."""
    for i, s in enumerate(case.sources, 1):
        print(f"  source {i} ({s.name}) at {s.pos}, strength {s.strength:g}")
    if case.walls:
        shield = (f", shielding: transmission {case.transmission:g} per wall cell crossed"
                  if case.transmission is not None else ", no shielding")
        print(f"  {len(case.walls)} wall cells (X){shield}")


def floor_max_moves(cases, max_moves: int, default: int, what: str) -> int:
    """The move limit for ``cases``: ``max_moves`` unless it is the ``default`` and a floor
    fixes its own (then the floor's); a :class:`UsageError` where floors or the flag
    disagree."""
    own = {c.max_moves for c in cases if c.max_moves is not None}
    if not own:
        return max_moves
    if len(own) > 1:
        raise UsageError(f"the floors fix different max_moves ({', '.join(map(str, sorted(own)))})"
                         "; train them one at a time")
    cap = own.pop()
    if max_moves not in (default, cap):
        raise UsageError(f"{what} {max_moves}: the floor fixes max_moves {cap}")
    return cap


def add_reward_flags(p) -> None:
    p.add_argument("--reward-mode", choices=MODES, default=RewardConfig.mode,
                   help="release: n/d^2 pull to the exit; paper: eq. 2's n/d (default "
                   f"{RewardConfig.mode})")
    p.add_argument("--n", type=float, default=RewardConfig.n,
                   help=f"eq. 2's n (default {RewardConfig.n:g})")


def add_step_flag(p) -> None:
    p.add_argument("--step", choices=STEPS, default="auto",
                   help="training step: fused (compiled on first use with the machine's C++ "
                   "compiler; CPU), reference (plain PyTorch) or auto (default: fused where "
                   "it builds and applies, else reference, saying why in one line). Both "
                   "follow the same rules; their last bits differ (docs/trainer.md)")


def add_budget_flags(p, node_budget: int) -> None:
    """The optimum's search budgets (:func:`raddqn.world.ground_truth.optimum`): a time and a
    node budget (default ``node_budget``) per floor."""
    p.add_argument("--time-budget", type=float, default=DEFAULT_TIME_BUDGET, metavar="S",
                   help="seconds the optimum's search may take on a floor before it stops "
                   "uncertified, with its best path, upper bound and gap (default "
                   f"{DEFAULT_TIME_BUDGET:g}; 0: no limit)")
    p.add_argument("--node-budget", type=int, default=node_budget, metavar="N",
                   help="search nodes likewise (default %(default)s): a result stopped by it "
                   "is the same on every machine, one stopped by time is not")


def budgets(args) -> tuple[int, float | None]:
    """``(node_budget, time_budget)`` from :func:`add_budget_flags`' flags (time None: no
    limit); a :class:`UsageError` where one is out of range."""
    if args.time_budget < 0 or args.node_budget < 1:
        raise UsageError(f"--time-budget {args.time_budget:g} / --node-budget "
                         f"{args.node_budget}: expected a time >= 0 (0: no limit) and at least "
                         "1 node")
    return args.node_budget, args.time_budget or None
