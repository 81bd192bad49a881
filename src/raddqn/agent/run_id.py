"""A run's identity and the one home of its path below a results root.

A run is named ``CASE/VARIANT/seedSEED`` (:data:`RUN_PATTERN`), which is also its directory
below ``results/runs`` (:mod:`raddqn.agent.run_files`). ``VARIANT`` is either a RadDQN
variant, ``EXPLORATION-SYNC`` (Algorithm 1's exploration and Algorithm 2's sync, e.g.
``restricted-improvised``), or the name of another agent (one lower-case word without a dash,
e.g. ``ppo``), so that runs of other agents can sit beside RadDQN's.

:func:`run_name` builds a name (also from Snakemake wildcards such as ``"{case}"``);
:meth:`RunId.parse` reads one back, raising a one-line :class:`ValueError` for a bad name.
This module checks a name's form; which explorations and syncs exist is
:mod:`raddqn.agent.hyper`'s (``RunSpec`` checks them), so that it can name :class:`RunSpec`'s
runs without importing it.
"""

from __future__ import annotations

import operator
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["RUN_PATTERN", "RunId", "run_name", "variant_name"]

#: a run's name and its directory below the runs root
RUN_PATTERN = "{case}/{variant}/seed{seed}"
_WORD = r"[a-z][a-z0-9_]*"  #: an agent's name, an exploration, a sync: one lower-case word
_VARIANT = re.compile(rf"{_WORD}(-{_WORD})?")
_EXAMPLE = "e.g. case1/restricted-vanilla/seed3007 or case1/ppo/seed3"


def variant_name(exploration: str, sync: str) -> str:
    """The VARIANT part of a RadDQN run's name: ``EXPLORATION-SYNC``."""
    return f"{exploration}-{sync}"


def run_name(case, variant, seed) -> str:
    """``CASE/VARIANT/seedSEED`` (:data:`RUN_PATTERN`); checks nothing, so that Snakemake's
    wildcards (``"{case}"``) may stand for any part."""
    return RUN_PATTERN.format(case=case, variant=variant, seed=seed)


@dataclass(frozen=True)
class RunId:
    """One run: a case id, a variant (``EXPLORATION-SYNC`` or an agent's name) and a seed."""

    case: str
    variant: str
    seed: int

    def __post_init__(self):
        if not isinstance(self.case, str) or not re.fullmatch(r"[^/\s]+", self.case):
            raise ValueError(f"run case must be a case id (no '/' or space), got {self.case!r}")
        try:  # a NumPy integer (a seed read from a table) too
            seed = operator.index(self.seed)
        except TypeError:
            seed = None
        if seed is None or isinstance(self.seed, bool | np.bool_) or seed < 0:
            raise ValueError(f"run seed must be a non-negative integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(seed))
        if not isinstance(self.variant, str) or not _VARIANT.fullmatch(self.variant):
            raise ValueError("run variant must be EXPLORATION-SYNC or an agent's name (one "
                             f"lower-case word), got {self.variant!r}")

    @classmethod
    def of(cls, case: str, exploration: str, sync: str, seed: int) -> RunId:
        """A RadDQN run of the variant (exploration, sync)."""
        return cls(case, variant_name(exploration, sync), seed)

    @classmethod
    def parse(cls, name: str) -> RunId:
        """The run of a name ``CASE/VARIANT/seedSEED`` (a leading or trailing ``/`` is
        ignored); a bad name raises a one-line ValueError."""
        parts = str(name).strip("/").split("/")
        if len(parts) != 3 or not parts[2].startswith("seed"):
            raise ValueError(f"expected CASE/EXPLORATION-SYNC/seedSEED or CASE/AGENT/seedSEED, "
                             f"{_EXAMPLE}")
        digits = parts[2][4:]
        if not digits.isdecimal() or not digits.isascii():
            raise ValueError(f"seed: expected an integer after 'seed', got {parts[2]!r}")
        return cls(parts[0], parts[1], int(digits))

    @property
    def name(self) -> str:
        """``CASE/VARIANT/seedSEED``."""
        return run_name(self.case, self.variant, self.seed)

    @property
    def raddqn_variant(self) -> tuple[str, str] | None:
        """(exploration, sync) of a RadDQN run, None for another agent's."""
        if "-" not in self.variant:
            return None
        e, _, s = self.variant.partition("-")
        return e, s

    def directory(self, root) -> Path:
        """The run's directory below the runs root ``root``."""
        return Path(root) / self.name
