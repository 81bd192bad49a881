"""A new floor each episode: the floors a family run plays (the "generalise" protocol).

A :class:`raddqn.agent.hyper.RunSpec` with ``family`` (a family of ``config/floors.yaml``,
:mod:`raddqn.world.families`) and ``split`` trains on a floor of that split drawn anew for
each episode: episode e (from 0) plays the seed ``split[i_e]`` of the split's seed list
(:func:`raddqn.world.families.split_seeds`), ``i_e`` the e-th draw, uniform below the list's
length, of the run's own floor stream :class:`EpisodeFloors`: ``numpy.random.PCG64`` seeded
through ``SeedSequence([seed, FLOOR_TAG])`` and read as :class:`raddqn.world.families.Draws`
reads it (raw 64-bit outputs, rejection to a uniform integer), so the sequence depends on the
run's seed alone (not on its batch, its step, its checkpoints, numpy's version or the torch
generator, whose streams stay those of a run on one case).

The trainer (:class:`raddqn.agent.train.Trainer`) draws the next floor at each episode end
that does not end the run, before the reset, and copies its tables into the run's lane in
place (:meth:`raddqn.world.core.GridBatch.set_floors`). Such a run needs the
``observation="planes"`` (its input size does not depend on the floor's source count) and the
family's move cap as ``Hyper.max_moves`` (:func:`check_family_runs`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

from ..world.cases import Case
from ..world.families import Draws, FamilyError, draw_floor, family_of, split_seeds
from .hyper import Hyper, RunSpec

__all__ = ["FLOOR_TAG", "EpisodeFloors", "family_floor", "check_family_runs"]

#: the second word of a family run's floor-stream seed, ``SeedSequence([seed, FLOOR_TAG])``
#: ("floor" in ASCII): it keeps the stream apart from any other seeded by the run's seed alone
FLOOR_TAG = 0x666C6F6F72


@lru_cache(maxsize=4096)
def family_floor(family: str, seed: int) -> Case:
    """Floor ``seed`` of the shipped ``family`` (generated once per process, then kept)."""
    return draw_floor(family_of(family), int(seed))[1]


@lru_cache(maxsize=64)
def _split(family: str, split: str) -> tuple[int, ...]:
    try:
        return tuple(split_seeds(family_of(family), split))
    except FamilyError as e:
        raise ValueError(f"family {family!r}, split {split!r}: {e}") from None


class EpisodeFloors:
    """The floor sequence of one family run: :meth:`next` draws the floor seed of the next
    episode (the first call: episode 0's) and appends it to :attr:`played`."""

    def __init__(self, family: str, split: str, seed: int):
        self.family, self.split, self.seed = family, split, int(seed)
        self.seeds = _split(family, split)
        if not self.seeds:
            raise ValueError(f"family {family!r}: its {split} split holds no floor")
        self._draws = Draws([self.seed, FLOOR_TAG])
        self.played: list[int] = []

    @classmethod
    def of(cls, spec: RunSpec) -> EpisodeFloors | None:
        """A run's floor stream, None for a run on one case."""
        return None if spec.family is None else cls(spec.family, spec.split, spec.seed)

    def next(self) -> int:
        k = self.seeds[self._draws.below(len(self.seeds))]
        self.played.append(k)
        return k

    def restore(self, played: Sequence[int]) -> None:
        """Advance a fresh stream to the state after ``played`` (a checkpoint's), checking
        that it draws those floors."""
        if self.played:
            raise ValueError("restore needs a fresh floor stream")
        for k in played:
            if self.next() != int(k):
                raise ValueError(f"family {self.family!r}, seed {self.seed}: the checkpoint's "
                                 f"floors are not this run's floor stream")


def check_family_runs(specs: Sequence[RunSpec], h: Hyper) -> None:
    """One clear ValueError where a family run cannot train under ``h``: an unknown family or
    split, an observation other than ``planes``, or a move cap other than the family's."""
    for s in specs:
        if s.family is None:
            continue
        try:
            fam = family_of(s.family)
        except FamilyError as e:
            raise ValueError(f"run {s.name}: {e}") from None
        _split(s.family, s.split)
        if h.observation != "planes":
            raise ValueError(f"run {s.name}: a run on family {s.family} plays a new floor each "
                             f"episode and needs observation='planes' (whose input size does "
                             f"not depend on the floor's source count), not "
                             f"{h.observation!r}")
        if h.max_moves != fam.max_moves:
            raise ValueError(f"run {s.name}: family {s.family} fixes max_moves {fam.max_moves}"
                             f" (its floors' move cap); the hyperparameters say "
                             f"{h.max_moves}: set max_moves={fam.max_moves}")
