"""The scenario catalogue: rooms with radioactive point sources (paper section III).

A case is a floor of ``width`` x ``height`` cells in the paper's frame (x to the right, y up;
square, ``grid_size`` x ``grid_size``, in the catalogue), an entry S, an exit E, point sources
with a strength each and, on floors beyond the paper's, impassable wall cells and an optional
shielding by them (:mod:`raddqn.world.floors` reads such floors from a floor file). Cases are
read from ``config/cases.yaml`` (or another file given with ``--cases``) and validated: every
problem is reported as one :class:`CaseError` line naming the file, the case and the field.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..data import data_file

__all__ = [
    "Case",
    "CaseError",
    "Source",
    "case_from_dict",
    "default_cases_path",
    "get_case",
    "load_catalogue",
]

_CASE_KEYS = {"title", "sources", "provenance", "grid_size", "start", "exit", "screened"}
_REQUIRED_CASE_KEYS = {"title", "sources", "provenance"}
_DEFAULT_KEYS = {"grid_size", "start", "exit"}
_SOURCE_KEYS = {"name", "pos", "strength"}
_BUILTIN_DEFAULTS = {"grid_size": 10, "start": [0, 9], "exit": [9, 0]}


class CaseError(ValueError):
    """A bad case or catalogue; the message is one line: ``file: case 'id': field: reason``."""


@dataclass(frozen=True)
class Source:
    name: str
    pos: tuple[int, int]
    strength: float


@dataclass(frozen=True)
class Case:
    """One scenario. Positions are paper-frame cells (x, y)."""

    id: str
    title: str
    grid_size: int
    start: tuple[int, int]
    exit: tuple[int, int]
    sources: tuple[Source, ...]
    provenance: str = ""
    #: the layout was chosen by a training screen for agreeing with the paper's results, so
    #: that agreement is not independent evidence (the paper comparison says so)
    screened: bool = False
    #: wall cells (x, y): impassable (none in the catalogue)
    walls: frozenset[tuple[int, int]] = frozenset()
    #: rows of the floor (its y extent); 0 means square, ``grid_size`` rows. ``grid_size`` is
    #: the width (x extent), so the flat index ``y * grid_size + x`` holds for a rectangle too
    rows: int = 0
    #: shielding: each wall cell crossed by the line from a source to a cell multiplies that
    #: source's contribution by this transmission (:mod:`raddqn.world.shielding`); None: off
    transmission: float | None = None
    #: the floor's own move limit (an episode fails after move max_moves + 1); None: the
    #: trainer's (:data:`raddqn.world.core.MAX_MOVES` by default)
    max_moves: int | None = None

    @property
    def n_sources(self) -> int:
        return len(self.sources)

    @property
    def width(self) -> int:
        """Cells along x (``grid_size``)."""
        return self.grid_size

    @property
    def height(self) -> int:
        """Cells along y (``rows``, or ``grid_size`` for a square floor)."""
        return self.rows or self.grid_size

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)``: the shape of a ``[y, x]`` field."""
        return self.height, self.width

    @property
    def n_cells(self) -> int:
        return self.width * self.height

    @property
    def impassable(self) -> frozenset[tuple[int, int]]:
        """The cells (x, y) a walk may not enter: the sources', where the exposure is infinite
        (:func:`raddqn.world.reward.exposure_field`), and the walls. The one home of the rule:
        the catalogue's reachability check, the batched floor (hence the action mask, the
        next-valid-move rule, the peek test and the fused step, which reads its tables) and
        the ground truth read it."""
        return frozenset(s.pos for s in self.sources) | self.walls

    def passable(self) -> np.ndarray:
        """``[y, x]`` booleans, True where a walk may enter (every cell but the
        :attr:`impassable` ones)."""
        ok = np.ones(self.shape, dtype=bool)
        for x, y in self.impassable:
            ok[y, x] = False
        return ok

    def cell(self, pos: tuple[int, int]) -> int:
        """Flat index of cell (x, y): ``y * N + x`` (the release's row-major (row, col))."""
        return pos[1] * self.grid_size + pos[0]

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "title": self.title,
            # a rectangle says its size with "size" below
            **({} if self.rows else {"grid_size": self.grid_size}),
            "start": list(self.start),
            "exit": list(self.exit),
            "sources": [
                {"name": s.name, "pos": list(s.pos), "strength": s.strength} for s in self.sources
            ],
            "provenance": self.provenance,
            **({"screened": True} if self.screened else {}),
            # beyond the paper's floors only, so that a catalogue case's dict is unchanged
            **({"size": [self.width, self.height]} if self.rows else {}),
            **({"walls": [list(w) for w in sorted(self.walls)]} if self.walls else {}),
            **({"shielding": {"transmission": self.transmission}}
               if self.transmission is not None else {}),
            **({"max_moves": self.max_moves} if self.max_moves is not None else {}),
        }


def default_cases_path() -> Path:
    """The catalogue used when none is given: ``$RADDQN_CASES`` or the shipped
    ``config/cases.yaml`` (:func:`raddqn.data.data_file`)."""
    env = os.environ.get("RADDQN_CASES")
    if env:
        return Path(env)
    return data_file("cases.yaml")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


class _Ctx:
    """Builds the one-line error messages."""

    def __init__(self, file: str, case: str | None = None):
        self.file, self.case = file, case

    def fail(self, field: str, reason: str) -> CaseError:
        where = f"case '{_one_line(self.case)}': " if self.case is not None else ""
        msg = f"{self.file}: {where}{_one_line(field) or ('file' if self.case is None else 'case')}: {_one_line(reason)}"
        return CaseError(msg)


def _one_line(text) -> str:
    """Escape line breaks so that every message stays on one line."""
    text = str(text)
    return text.replace("\r", "\\r").replace("\n", "\\n")


def _check_keys(ctx: _Ctx, where: str, d: Any, allowed: set, required: set) -> None:
    if not isinstance(d, Mapping):
        raise ctx.fail(where, f"expected a mapping, got {type(d).__name__}")
    unknown = sorted(set(map(str, d)) - allowed)
    if unknown:
        raise ctx.fail(f"{where}.{unknown[0]}" if where else unknown[0],
                       f"unknown key (allowed: {', '.join(sorted(allowed))})")
    missing = sorted(required - set(d))
    if missing:
        raise ctx.fail(f"{where}.{missing[0]}" if where else missing[0], "missing required key")


def _pos(ctx: _Ctx, field: str, v: Any, n: int | None) -> tuple[int, int]:
    if not (isinstance(v, list | tuple) and len(v) == 2 and all(_is_int(c) for c in v)):
        raise ctx.fail(field, f"expected a pair of integers [x, y], got {v!r}")
    if n is not None and not all(0 <= c < n for c in v):
        raise ctx.fail(field, f"{list(v)} is outside the {n} x {n} grid (0 <= x, y < {n})")
    return int(v[0]), int(v[1])


def _grid_size(ctx: _Ctx, field: str, v: Any) -> int:
    if not _is_int(v):
        raise ctx.fail(field, f"expected an integer, got {v!r}")
    if v < 2:
        raise ctx.fail(field, f"must be at least 2, got {v}")
    return v


def _defaults(ctx: _Ctx, d: Any) -> dict[str, Any]:
    _check_keys(ctx, "defaults", d, _DEFAULT_KEYS, set())
    out = dict(_BUILTIN_DEFAULTS)
    if "grid_size" in d:
        out["grid_size"] = _grid_size(ctx, "defaults.grid_size", d["grid_size"])
    for k in ("start", "exit"):
        if k in d:
            out[k] = list(_pos(ctx, f"defaults.{k}", d[k], None))
    return out


def case_from_dict(
    d: Any, case_id: str = "custom", file: str = "<dict>", defaults: Mapping | None = None
) -> Case:
    """Validate one case mapping (the catalogue's format) and build a :class:`Case`."""
    ctx = _Ctx(file, case_id)
    if isinstance(d, Mapping) and "id" in d:  # a Case.to_dict() round trip
        d = {k: v for k, v in d.items() if k != "id"}
    _check_keys(ctx, "", d, _CASE_KEYS, _REQUIRED_CASE_KEYS)
    base = dict(_BUILTIN_DEFAULTS if defaults is None else defaults)
    n = _grid_size(ctx, "grid_size", d.get("grid_size", base["grid_size"]))
    start = _pos(ctx, "start", d.get("start", base["start"]), n)
    exit_ = _pos(ctx, "exit", d.get("exit", base["exit"]), n)
    if start == exit_:
        raise ctx.fail("exit", f"start and exit are the same cell {list(start)}")
    for k in ("title", "provenance"):
        if not isinstance(d[k], str):
            raise ctx.fail(k, f"expected a string, got {type(d[k]).__name__}")
    if not isinstance(d["sources"], list):
        raise ctx.fail("sources", f"expected a list, got {type(d['sources']).__name__}")
    sources: list[Source] = []
    taken = {start: "start", exit_: "exit"}
    for i, s in enumerate(d["sources"]):
        f = f"sources[{i}]"
        _check_keys(ctx, f, s, _SOURCE_KEYS, _SOURCE_KEYS)
        if not isinstance(s["name"], str) or not s["name"]:
            raise ctx.fail(f"{f}.name", f"expected a non-empty string, got {s['name']!r}")
        pos = _pos(ctx, f"{f}.pos", s["pos"], n)
        if not _is_number(s["strength"]):
            raise ctx.fail(f"{f}.strength", f"expected a number, got {s['strength']!r}")
        if not s["strength"] > 0 or s["strength"] == float("inf"):
            raise ctx.fail(f"{f}.strength", f"must be a positive finite number, got {s['strength']}")
        if pos in taken:
            raise ctx.fail(f"{f}.pos", f"{list(pos)} is already taken by {taken[pos]}")
        taken[pos] = f"source {s['name']}"
        sources.append(Source(s["name"], pos, float(s["strength"])))
    screened = d.get("screened", False)
    case = Case(case_id, d["title"], n, start, exit_, tuple(sources), d["provenance"].strip(),
                screened)
    if not _reachable(case):
        raise ctx.fail("sources", f"the exit {list(exit_)} cannot be reached from the start "
                       f"{list(start)}: the sources wall it off")
    if not isinstance(screened, bool):
        raise ctx.fail("screened", f"expected true or false, got {screened!r}")
    return case


def _reachable(case: Case) -> bool:
    """Whether the exit can be reached from the start by the 8 moves over passable cells."""
    w, h, exit_, blocked = case.width, case.height, case.exit, case.impassable
    seen, todo = {case.start}, [case.start]
    while todo:
        x, y = todo.pop()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                c = (x + dx, y + dy)
                if c not in seen and 0 <= c[0] < w and 0 <= c[1] < h and c not in blocked:
                    if c == exit_:
                        return True
                    seen.add(c)
                    todo.append(c)
    return False


def load_catalogue(path: str | os.PathLike | None = None) -> dict[str, Case]:
    """Read and validate a whole catalogue file; returns ``{id: Case}`` in file order."""
    p = Path(path) if path is not None else default_cases_path()
    ctx = _Ctx(str(p))
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ctx.fail("file", f"cannot read it ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise ctx.fail("file", "cannot read it (not UTF-8 text)") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ctx.fail("file", f"not valid YAML{at}") from None
    if data is None:
        raise ctx.fail("file", "the file is empty")
    _check_keys(ctx, "", data, {"defaults", "cases"}, {"cases"})
    defaults = _defaults(ctx, data.get("defaults") or {})
    cases = data["cases"]
    if not isinstance(cases, Mapping) or not cases:
        raise ctx.fail("cases", "expected a non-empty mapping of case id to case")
    return {
        str(cid): case_from_dict(c, str(cid), str(p), defaults) for cid, c in cases.items()
    }


def get_case(case: str | Mapping | Case, path: str | os.PathLike | None = None) -> Case:
    """A case by catalogue id, from a mapping in the catalogue's format, or as given."""
    if isinstance(case, Case):
        return case
    if isinstance(case, Mapping):
        return case_from_dict(case, str(case.get("id", "custom")))
    catalogue = load_catalogue(path)
    if case not in catalogue:
        p = path if path is not None else default_cases_path()
        raise CaseError(_one_line(
            f"{p}: case '{case}': id: unknown case (known: {', '.join(catalogue)})"
        ))
    return catalogue[case]
