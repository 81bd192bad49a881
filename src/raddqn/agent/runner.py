"""Training many runs to completion: batches, checkpoints, resumption and run files.

:func:`train_runs` trains a list of runs (:class:`raddqn.agent.hyper.RunSpec`) as lockstep batches of
:class:`raddqn.agent.train.Trainer` and returns one :class:`raddqn.agent.hyper.RunResult` each. With output
directories it writes each run's files as soon as it finishes (:mod:`raddqn.agent.run_files`, with its
greedy path from :mod:`raddqn.agent.greedy`), checkpoints every run atomically, and resumes a run
whose directory holds a checkpoint of the same configuration, so that an interrupted job ends
with the numbers of an uninterrupted one (tested by killing a batch mid-training).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence

import torch

from ..world.cases import Case, get_case
from . import run_files as rio
from .episode_floors import EpisodeFloors, check_family_runs, family_floor
from .fingerprint import machine_fingerprint
from .fused import FusedTrainer, resolve_step
from .greedy import greedy_summary
from .hyper import CHECKPOINT_EVERY, Hyper, RunResult, RunSpec
from .train import Trainer

__all__ = ["train_runs"]


def _identity(spec: RunSpec, case: Case, h: Hyper, step: str) -> str:
    """What a checkpoint must match to be resumed: the run's case, variant, seed,
    hyperparameters and training step (fused or reference: their last bits differ); a family
    run's family and split too (its case: the floor of its first episode)."""
    d = {"case": case.to_dict(), "exploration": spec.exploration, "sync": spec.sync,
         "seed": spec.seed, "hyper": h.to_dict(), "step": step}
    if spec.family is not None:
        d.update(family=spec.family, split=spec.split)
    return json.dumps(d, sort_keys=True)


def _case(spec: RunSpec, cases_path) -> Case:
    """A run's case; a family run's, the floor of its first episode."""
    if spec.family is None:
        return get_case(spec.case, cases_path)
    fs = EpisodeFloors.of(spec)
    return family_floor(fs.family, fs.next())


def train_runs(
    specs: Sequence[RunSpec],
    hyper: Hyper | None = None,
    cases_path=None,
    device: str = "cpu",
    out_dirs: Sequence | None = None,
    checkpoint_every: int = CHECKPOINT_EVERY,
    progress: Callable[[Trainer], None] | None = None,
    meta: dict | None = None,
    note_every: float = 30.0,
    step: str = "auto",
) -> list[RunResult]:
    """Train ``specs`` as one batch and return one :class:`RunResult` per spec, in order.

    With ``out_dirs`` (one directory per spec) each run's files are written there as soon as
    it finishes (see :mod:`raddqn.agent.run_files`), and every run is checkpointed at the first chunk
    boundary after each ``checkpoint_every`` episodes of the slowest run in the batch; a run
    whose directory holds a matching checkpoint resumes from it. Runs of different floor shapes
    (grid size, source count), and runs resumed from different ticks, train in separate
    batches one after another, which changes no run's numbers. Every ``note_every``
    seconds each unfinished run's episode count goes to its ``progress.json``.

    ``step`` picks the trainer (:func:`raddqn.agent.fused.resolve_step`): the compiled fused step,
    the plain-PyTorch reference, or ``auto`` (fused where it builds and applies); each run's
    ``info`` records the one used.
    """
    h = hyper or Hyper()
    specs = list(specs)
    check_family_runs(specs, h)
    cases = [_case(s, cases_path) for s in specs]
    step = resolve_step(step, h, device)
    trainer_class = FusedTrainer if step == "fused" else Trainer
    ident = [_identity(s, c, h, step) for s, c in zip(specs, cases, strict=True)]
    states = _resumable(out_dirs, ident)
    out: dict[int, RunResult] = {}
    for members in _batches(states, cases, h.observation):
        t0 = time.perf_counter()  # the batch's wall time counts its trainer's set-up
        tr = trainer_class([specs[i] if specs[i].family is not None else
                            RunSpec(cases[i], specs[i].exploration, specs[i].sync, specs[i].seed)
                            for i in members], h, device=device)
        if states[members[0]] is not None:
            tr.load_lane_states([states[i] for i in members])
        job = _Batch(tr, members, specs, h, step, ident, out_dirs, meta, t0)
        job.train(checkpoint_every, note_every, progress)
        for run, i in enumerate(members):
            out[i] = tr.results[run]
    return [out[i] for i in range(len(specs))]


def _resumable(out_dirs: Sequence | None, ident: list[str]) -> list[dict | None]:
    """Each run's checkpoint where its directory holds one of the same identity, else None."""
    states: list[dict | None] = [None] * len(ident)
    if out_dirs is not None:
        for i, d in enumerate(out_dirs):
            st = rio.load_checkpoint(d)
            if st is not None and st.get("identity") == ident[i]:
                states[i] = st
    return states


def _batches(states: list[dict | None], cases: list[Case],
             observation: str = "sources") -> list[list[int]]:
    """The runs (indices) of each batch: one trainer per floor shape (its tensors have one
    input size: grid size, and source count for the ``sources`` observation) and resume tick;
    a run's numbers do not depend on its batch, so the split changes none of them, and with
    the fused step a batch costs the sum of its runs' moves whatever their mix."""
    groups: dict[tuple[int, int, int, int], list[int]] = {}
    for i, st in enumerate(states):
        key = (-1 if st is None else int(st["scalars"][0]), cases[i].width, cases[i].height,
               cases[i].n_sources if observation == "sources" else 0)
        groups.setdefault(key, []).append(i)
    return [members for _key, members in sorted(groups.items())]


class _Batch:
    """One batch's training loop: ticks, progress notes, checkpoints and each run's files."""

    def __init__(self, tr: Trainer, members: list[int], specs: list[RunSpec], h: Hyper,
                 step: str, ident: list[str], out_dirs: Sequence | None, meta: dict | None,
                 t0: float):
        self.tr, self.members, self.specs, self.h, self.step = tr, members, specs, h, step
        self.ident, self.out_dirs, self.meta, self.t0 = ident, out_dirs, meta, t0
        self.written: set[int] = set()

    def train(self, checkpoint_every: int, note_every: float,
              progress: Callable[[Trainer], None] | None) -> None:
        tr, out_dirs = self.tr, self.out_dirs
        next_ck = checkpoint_every * (int(tr.ep[tr.real].min()) // checkpoint_every + 1)
        noted = time.perf_counter()
        while not tr.finished:
            if out_dirs is not None and time.perf_counter() - noted >= note_every:
                noted = time.perf_counter()
                self._note_progress()
            if (out_dirs is not None and tr.at_chunk_boundary() and tr.R
                    and int(tr.ep[tr.real].min()) >= next_ck):
                self._checkpoint()
                next_ck += checkpoint_every
            before = tr.tick_no
            tr.tick()  # one tick (reference) or the rest of a chunk (fused)
            self._write_finished()
            if progress is not None and tr.tick_no // 256 > before // 256:
                progress(tr)
        if progress is not None:  # the batch's last state too (a progress bar ends full)
            progress(tr)

    def _note_progress(self) -> None:
        """Each unfinished run's episode count into its progress.json."""
        tr = self.tr
        for lane, run in enumerate(tr.lane_run):
            if run >= 0 and run not in tr.results:
                rio.write_progress(self.out_dirs[self.members[run]], int(tr.ep[lane]))

    def _checkpoint(self) -> None:
        """Every live run's checkpoint, with the identity it resumes only under."""
        tr = self.tr
        for lane, run in enumerate(tr.lane_run):
            if run >= 0:
                st = tr.lane_state(lane)
                st["identity"] = self.ident[self.members[run]]
                rio.save_checkpoint(self.out_dirs[self.members[run]], st)

    def _write_finished(self) -> None:
        """Name the runs that finished since the last call and write their files."""
        tr, h, step = self.tr, self.h, self.step
        for run, res in tr.results.items():
            if run in self.written:
                continue
            self.written.add(run)
            res.spec = self.specs[self.members[run]]
            if self.out_dirs is not None:
                info = {"device": str(tr.device), "step": step,
                        "threads": torch.get_num_threads(),
                        "machine": machine_fingerprint(torch.get_num_threads(), step),
                        "batch_runs": len(self.members),
                        "wall_time_s": time.perf_counter() - self.t0, **(self.meta or {})}
                greedy = (greedy_summary(res.params, res.case, h, seed=res.spec.seed)
                          if res.status == "complete" else None)
                rio.write_run(res, h, self.out_dirs[self.members[run]], info, greedy)
