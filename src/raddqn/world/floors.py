"""Floor files: a floor beyond the catalogue's, with walls and shielding, in one YAML file.

A floor file holds one floor in the catalogue's case format (``title``, ``sources`` as
``{name, pos: [x, y], strength}``, ``grid_size``, ``start``, ``exit``, paper frame: x to the
right, y up) plus ``walls: [[x, y], ...]``, an optional ``size: [N, M]`` (N cells along x, M
along y) for a rectangle, ``max_moves``, ``shielding: {transmission: T}``, ``id`` and
``provenance``; every key is described in ``docs/floors.md``. :func:`load_floor` reads and
validates it into a :class:`raddqn.world.cases.Case`, which every layer above plays as it
plays a catalogue case.

Validation reports every problem it finds, one line each, ``FILE: FIELD: reason``
(:class:`FloorError`, a :class:`raddqn.world.cases.CaseError`); the command line prints them
and exits with code 2 before anything is written.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from .cases import Case, CaseError, Source, _one_line, get_case
from .grid import ACTIONS, MAX_MOVES

__all__ = ["FLOOR_KEYS", "FloorError", "canonical_floor", "fewest_moves", "floor_from_dict",
           "floor_hash", "load_floor", "resolve_case"]

#: every key a floor file may hold (required: title, sources, start, exit and one of
#: grid_size and size)
FLOOR_KEYS = ("id", "title", "provenance", "grid_size", "size", "start", "exit", "sources",
              "walls", "max_moves", "shielding")
_REQUIRED = ("title", "sources", "start", "exit")
_SOURCE_KEYS = ("name", "pos", "strength")
_SHIELDING_KEYS = ("transmission",)
#: keys only a floor (not the paper's catalogue) has: a case mapping holding one is a floor
_FLOOR_ONLY = {"size", "walls", "max_moves", "shielding"}


class FloorError(CaseError):
    """A bad floor file; ``problems`` holds one line per problem, ``str()`` joins them with
    line breaks."""

    def __init__(self, problems: list[str]):
        self.problems = [_one_line(p) for p in problems]
        super().__init__("\n".join(self.problems))


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


class _Problems:
    def __init__(self, file: str):
        self.file, self.lines = file, []

    def add(self, field: str, reason: str) -> None:
        self.lines.append(f"{self.file}: {field}: {reason}")


def _pair(p: _Problems, field: str, v: Any) -> tuple[int, int] | None:
    if isinstance(v, list | tuple) and len(v) == 2 and all(_is_int(c) for c in v):
        return int(v[0]), int(v[1])
    p.add(field, f"expected a pair of integers [x, y], got {v!r}")
    return None


def _cell(p: _Problems, field: str, v: Any, size) -> tuple[int, int] | None:
    c = _pair(p, field, v)
    if c is None or size is None:
        return c
    w, h = size
    if not (0 <= c[0] < w and 0 <= c[1] < h):
        p.add(field, f"{list(c)} is outside the {w} x {h} grid (0 <= x < {w}, 0 <= y < {h})")
        return None
    return c


def _size(p: _Problems, d: Mapping) -> tuple[int, int] | None:
    if "size" not in d and "grid_size" not in d:
        p.add("size", "missing: give grid_size: N (a square) or size: [N, M]")
        return None
    sizes = []
    if "grid_size" in d:
        g = d["grid_size"]
        if not _is_int(g) or g < 2:
            p.add("grid_size", f"expected an integer of at least 2, got {g!r}")
        else:
            sizes.append((g, g))
    if "size" in d:
        s = d["size"]
        if not (isinstance(s, list) and len(s) == 2 and all(_is_int(c) and c >= 2 for c in s)):
            p.add("size", f"expected [N, M], two integers of at least 2, got {s!r}")
        else:
            sizes.append((s[0], s[1]))
    if len(sizes) == 2 and sizes[0] != sizes[1]:
        p.add("size", f"{list(sizes[1])} disagrees with grid_size {sizes[0][0]}")
        return None
    return sizes[0] if sizes else None


def fewest_moves(case: Case) -> int | None:
    """The fewest moves from S to E over passable cells (the 8 moves; a breadth-first
    search), or None when E cannot be reached at all (or S or E is not passable)."""
    blocked = case.impassable
    if case.start in blocked or case.exit in blocked:
        return None
    moves = {case.start: 0}
    todo = deque([case.start])
    while todo:
        cell = todo.popleft()
        if cell == case.exit:
            return moves[cell]
        x, y = cell
        for dx, dy in ACTIONS:
            nxt = (x + dx, y + dy)
            if (nxt not in moves and 0 <= nxt[0] < case.width and 0 <= nxt[1] < case.height
                    and nxt not in blocked):
                moves[nxt] = moves[cell] + 1
                todo.append(nxt)
    return None


def canonical_floor(case: Case) -> dict[str, Any]:
    """What makes a floor the floor it is, in one canonical form: its size, S, E, sources as
    sorted ``[x, y, strength]`` (names and order do not count), sorted walls, the move cap
    (:data:`raddqn.world.core.MAX_MOVES` when the floor states none) and the transmission
    (None without shielding or without walls). Id, title and provenance do not count."""
    return {
        "size": [case.width, case.height],
        "start": list(case.start),
        "exit": list(case.exit),
        "sources": sorted([s.pos[0], s.pos[1], float(s.strength)] for s in case.sources),
        "walls": sorted(list(w) for w in case.walls),
        "max_moves": MAX_MOVES if case.max_moves is None else case.max_moves,
        "transmission": case.transmission if case.walls else None,
    }


def floor_hash(case: Case) -> str:
    """The floor's canonical hash: sha256 (hex) of :func:`canonical_floor` as JSON with sorted
    keys and no spaces (``json.dumps(..., sort_keys=True, separators=(",", ":"))``; floats as
    Python writes them, the shortest repr that reads back)."""
    text = json.dumps(canonical_floor(case), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def floor_from_dict(d: Any, floor_id: str = "floor", file: str = "<dict>") -> Case:
    """Validate one floor mapping (the floor-file format) and build its :class:`Case`; raises
    :class:`FloorError` with every problem found."""
    p = _Problems(file)
    if not isinstance(d, Mapping):
        p.add("file", f"expected a mapping of floor keys, got {type(d).__name__}")
        raise FloorError(p.lines)
    for k in d:
        if k not in FLOOR_KEYS:
            p.add(str(k), f"unknown key (allowed: {', '.join(sorted(FLOOR_KEYS))})")
    for k in _REQUIRED:
        if k not in d:
            p.add(k, "missing required key")
    fid = d.get("id", floor_id)
    if not (isinstance(fid, str) and re.fullmatch(r"[^/\s]+", fid)):
        p.add("id", f"expected a name without '/' or spaces, got {fid!r}")
    for k in ("title", "provenance"):
        if k in d and not isinstance(d[k], str):
            p.add(k, f"expected a string, got {type(d[k]).__name__}")
    size = _size(p, d)
    start = _cell(p, "start", d["start"], size) if "start" in d else None
    exit_ = _cell(p, "exit", d["exit"], size) if "exit" in d else None
    if start is not None and start == exit_:
        p.add("exit", f"start and exit are the same cell {list(start)}")

    walls: set[tuple[int, int]] = set()
    raw_walls = d.get("walls", [])
    if not isinstance(raw_walls, list):
        p.add("walls", f"expected a list of [x, y] cells, got {type(raw_walls).__name__}")
        raw_walls = []
    for i, w in enumerate(raw_walls):
        c = _cell(p, f"walls[{i}]", w, size)
        if c is None:
            continue
        if c in walls:
            p.add(f"walls[{i}]", f"{list(c)} is listed twice")
        walls.add(c)
        for name, cell in (("start", start), ("exit", exit_)):
            if c == cell:
                p.add(f"walls[{i}]", f"{list(c)} is the {name} {'S' if name == 'start' else 'E'}"
                      f": the {name} may not be a wall")

    sources: list[Source] = []
    raw_sources = d.get("sources", [])
    if not isinstance(raw_sources, list):
        p.add("sources", f"expected a list, got {type(raw_sources).__name__}")
        raw_sources = []
    taken = {c: n for c, n in ((start, "the start S"), (exit_, "the exit E")) if c is not None}
    for i, s in enumerate(raw_sources):
        f = f"sources[{i}]"
        if not isinstance(s, Mapping):
            p.add(f, f"expected a mapping {{name, pos, strength}}, got {type(s).__name__}")
            continue
        bad = [k for k in s if k not in _SOURCE_KEYS]
        for k in bad:
            p.add(f"{f}.{k}", f"unknown key (allowed: {', '.join(_SOURCE_KEYS)})")
        missing = [k for k in _SOURCE_KEYS if k not in s]
        for k in missing:
            p.add(f"{f}.{k}", "missing required key")
        name = s.get("name")
        if "name" in s and not (isinstance(name, str) and name):
            p.add(f"{f}.name", f"expected a non-empty string, got {name!r}")
        strength = s.get("strength")
        ok_strength = _is_number(strength) and math.isfinite(strength) and strength > 0
        if "strength" in s and not ok_strength:
            p.add(f"{f}.strength", f"must be a positive finite number, got {strength!r}")
        pos = _cell(p, f"{f}.pos", s["pos"], size) if "pos" in s else None
        if pos is not None:
            if pos in walls:
                p.add(f"{f}.pos", f"{list(pos)} is a wall: a source may not be on a wall")
            elif pos in taken:
                p.add(f"{f}.pos", f"{list(pos)} is already taken by {taken[pos]}")
            taken.setdefault(pos, f"source {name}")
        if pos is not None and ok_strength and isinstance(name, str) and name:
            sources.append(Source(name, pos, float(strength)))

    max_moves = d.get("max_moves")
    if "max_moves" in d and not (_is_int(max_moves) and max_moves >= 0):
        p.add("max_moves", f"expected an integer >= 0, got {max_moves!r}")
        max_moves = None
    transmission = None
    if "shielding" in d:
        sh = d["shielding"]
        if not isinstance(sh, Mapping):
            p.add("shielding", f"expected a mapping {{transmission: T}}, got {sh!r}")
        else:
            for k in sh:
                if k not in _SHIELDING_KEYS:
                    p.add(f"shielding.{k}", "unknown key (allowed: transmission)")
            t = sh.get("transmission")
            if not (_is_number(t) and 0 <= t <= 1):
                p.add("shielding.transmission", f"expected a number in [0, 1], got {t!r}")
            else:
                transmission = float(t)
    if p.lines:
        raise FloorError(p.lines)

    w, h = size
    case = Case(fid, d["title"], w, start, exit_, tuple(sources), d.get("provenance", ""),
                walls=frozenset(walls), rows=h if h != w else 0, transmission=transmission,
                max_moves=max_moves)
    cap = MAX_MOVES if max_moves is None else max_moves
    fewest = fewest_moves(case)
    if fewest is None:
        p.add("walls", f"the exit {list(exit_)} cannot be reached from the start "
              f"{list(start)}: walls and sources close it off")
    elif fewest > cap + 1:
        p.add("max_moves", f"the exit {list(exit_)} is {fewest} moves from the start "
              f"{list(start)}, more than the {cap + 1} an episode allows (max_moves {cap})")
    if p.lines:
        raise FloorError(p.lines)
    return case


def load_floor(path: str | os.PathLike) -> Case:
    """Read and validate a floor file (``yaml.safe_load``); its id is its ``id`` key or the
    file's stem. Raises :class:`FloorError`."""
    path = Path(path)
    p = _Problems(str(path))
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        p.add("file", f"cannot read it ({e.strerror or e})")
        raise FloorError(p.lines) from None
    except UnicodeDecodeError:
        p.add("file", "cannot read it (not UTF-8 text)")
        raise FloorError(p.lines) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        p.add("file", f"not valid YAML{f' at line {mark.line + 1}' if mark else ''}")
        raise FloorError(p.lines) from None
    if data is None:
        p.add("file", "the file is empty")
        raise FloorError(p.lines)
    return floor_from_dict(data, path.stem, str(path))


def resolve_case(case, cases_path=None) -> Case:
    """A :class:`Case` from a catalogue id, a case mapping (a floor's, with walls, size,
    shielding or a move cap, as :meth:`Case.to_dict` writes it into a run's ``run.json``) or a
    :class:`Case` as given."""
    if isinstance(case, Mapping) and _FLOOR_ONLY & set(case):
        d = {k: v for k, v in case.items() if k != "screened"}
        return floor_from_dict(d, str(d.get("id", "floor")))
    return get_case(case, cases_path)
