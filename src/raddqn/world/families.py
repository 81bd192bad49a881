"""Generated floor families: floors drawn from a seed alone, with train and test splits.

A family (a row of ``config/floors.yaml``, :func:`load_families`) states a grid size, how many
sources and of which strengths, a wall model, where S and E go, a shielding and its seed
splits; the move cap of every family is ``moves_per_side`` times the longer side (30 on the
paper's 10 x 10). :func:`generate` draws floor ``seed`` of a family as a mapping in the
floor-file format (:mod:`raddqn.world.floors`), validated like a floor file; a draw whose E
cannot be reached from S within the cap is rejected and drawn again from the same stream.

The generator: ``numpy.random.PCG64(seed)`` (seeded through numpy's ``SeedSequence``, both
fixed algorithms), of which only the raw 64-bit outputs are read (``random_raw``); every draw
is an integer made from them in Python (:class:`Draws`: rejection to a uniform integer below
n, Fisher-Yates shuffles), with no floating point, so a family and seed give the same floor
on every machine and library version. The order of the draws: the walls, S and E, the number
of sources, their cells, their strengths.

The wall models, one generator each (:data:`WALL_MODELS`): ``none``, ``rooms`` (a binary space
partition into rooms joined by doors), ``maze`` (a maze of corridors with loops) and
``pillars`` (a hall with a lattice of pillars). Walls are straight runs of cells joined side to
side, so that no diagonal move slips between two of them.

Splits: each family's ``train`` and ``test`` ranges of seeds (disjoint); the test floors are
the test range's seeds whose floor is neither a train floor nor a catalogue case nor an
earlier test floor, by :func:`raddqn.world.floors.floor_hash`, and they are listed with their
hashes in the committed manifest ``config/floors-test-manifest.json`` (:func:`make_manifest`,
:func:`split_seeds`). A generated floor's ``id`` is ``FAMILY-sSEED`` (:func:`floor_info`).

Every problem of a family table is one :class:`FamilyError` line, ``FILE: FIELD: reason``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..data import data_file
from .cases import Case, CaseError, _one_line, load_catalogue
from .floors import FloorError, floor_from_dict, floor_hash

__all__ = ["Draws", "Family", "FamilyError", "GENERATOR", "MAX_DRAWS", "PLACEMENTS",
           "WALL_MODELS", "default_families_path", "default_manifest_path", "draw_floor",
           "family_of", "floor_info", "generate", "load_families", "load_manifest",
           "make_manifest", "manifest_text", "split_seeds"]

#: the generator, in words (the manifest and the docs state it)
GENERATOR = ("numpy.random.PCG64(seed) raw 64-bit outputs; integers below n by rejection, "
             "shuffles by Fisher-Yates (raddqn.world.families.Draws)")
#: a family whose every one of this many draws is rejected is an error (never met: the
#: measured rates are in the manifest)
MAX_DRAWS = 1000
_TWO64 = 1 << 64
_NAME = re.compile(r"[a-z][a-z0-9]*(-[a-z0-9]+)*")
_ID = re.compile(r"(?P<family>.+)-s(?P<seed>[0-9]+)")


class FamilyError(CaseError):
    """A bad family table or family name, or a bad split; one line, ``FILE: FIELD: reason``."""


# ----------------------------------------------------------------------------- the draws --
class Draws:
    """Integers from ``numpy.random.PCG64(seed)``'s raw 64-bit outputs alone.

    ``below(n)`` is uniform on 0..n-1: a raw output r is kept when r < 2**64 - (2**64 mod n)
    and gives r mod n (otherwise the next output is read). Nothing else of numpy's random
    module is used, so the draws do not depend on numpy's version (PCG64 and SeedSequence are
    fixed algorithms)."""

    def __init__(self, seed: int):
        self._bits = np.random.PCG64(seed)

    def below(self, n: int) -> int:
        if n < 1:
            raise ValueError(f"below({n}): n must be at least 1")
        limit = _TWO64 - _TWO64 % n
        while True:
            r = int(self._bits.random_raw())
            if r < limit:
                return r % n

    def between(self, lo: int, hi: int) -> int:
        """Uniform on lo..hi, both included."""
        return lo + self.below(hi - lo + 1)

    def shuffle(self, items: list) -> list:
        """Fisher-Yates in place (from the last item down); returns ``items``."""
        for i in range(len(items) - 1, 0, -1):
            j = self.below(i + 1)
            items[i], items[j] = items[j], items[i]
        return items

    def sample(self, items: list, k: int) -> list:
        """k distinct items, in draw order (the first k steps of a Fisher-Yates shuffle from
        the front)."""
        items = list(items)
        for i in range(k):
            j = i + self.below(len(items) - i)
            items[i], items[j] = items[j], items[i]
        return items[:k]


# --------------------------------------------------------------------------- wall models --
Cell = tuple[int, int]
#: a wall model's generator: (draws, width, height, parameters) -> (walls, cells kept free of
#: sources: doors)
WallModel = Callable[[Draws, int, int, Mapping], tuple[set[Cell], set[Cell]]]


def no_walls(draws: Draws, w: int, h: int, params: Mapping) -> tuple[set[Cell], set[Cell]]:
    """``none``: an open floor, as the paper's (no draw)."""
    return set(), set()


def rooms(draws: Draws, w: int, h: int, params: Mapping) -> tuple[set[Cell], set[Cell]]:
    """``rooms``: a binary space partition into rooms joined by doors.

    A rectangle whose longer side exceeds ``max_room`` cells (and can be cut into two sides of
    at least ``min_room``) is cut across that side (a drawn one where the sides are equal) by a
    wall one cell thick at a drawn position; a door of ``door`` cells at a drawn place in the
    wall joins the two halves, which are cut in turn. A cut never ends against a door of the
    walls around it, so every room is reachable from every other (the doors are returned, and
    kept free of sources)."""
    lo, hi, door = params["min_room"], params["max_room"], params["door"]
    walls: set[Cell] = set()
    doors: set[Cell] = set()
    todo = [(0, 0, w, h)]  # x0, y0, width, height
    while todo:
        x0, y0, rw, rh = todo.pop()
        cut_x = rw >= rh if rw != rh else draws.below(2) == 0
        side, across = (rw, rh) if cut_x else (rh, rw)
        if side <= hi or side < 2 * lo + 1:
            continue
        # positions a wall may take: lo..side-lo-1 from the low edge, not next to a door
        if cut_x:
            ok = [a for a in range(lo, side - lo)
                  if (x0 + a, y0 - 1) not in doors and (x0 + a, y0 + rh) not in doors]
        else:
            ok = [a for a in range(lo, side - lo)
                  if (x0 - 1, y0 + a) not in doors and (x0 + rw, y0 + a) not in doors]
        if not ok:
            continue
        a = ok[draws.below(len(ok))]
        d = draws.below(across - door + 1)
        for b in range(across):
            c = (x0 + a, y0 + b) if cut_x else (x0 + b, y0 + a)
            (doors if d <= b < d + door else walls).add(c)
        if cut_x:
            todo += [(x0, y0, a, rh), (x0 + a + 1, y0, rw - a - 1, rh)]
        else:
            todo += [(x0, y0, rw, a), (x0, y0 + a + 1, rw, rh - a - 1)]
    return walls, doors


def _bands(n: int, width: int) -> list[tuple[int, int]]:
    """Corridor bands (first cell, cells) across n cells: as many bands of ``width`` cells as
    fit with one wall cell between neighbours; the last band takes what is left over."""
    k = max(1, (n + 1) // (width + 1))
    bands = [(i * (width + 1), width) for i in range(k)]
    first, _ = bands[-1]
    bands[-1] = (first, n - first)
    return bands


def maze(draws: Draws, w: int, h: int, params: Mapping) -> tuple[set[Cell], set[Cell]]:
    """``maze``: corridors ``corridor`` cells wide between walls one cell thick.

    The floor is a lattice of rooms (:func:`_bands` along x and y) separated by wall lines; a
    random spanning tree of the rooms (Kruskal's algorithm over the shuffled list of
    neighbouring pairs) opens the wall between the pairs it takes, which makes a perfect maze;
    then ``open_percent`` per cent of the walls it left (their number rounded down) are opened
    too, in a second shuffled order, which makes loops. An opened wall is open over the whole
    shared side, so corridors keep their width; the cells where wall lines meet stay walls."""
    xs, ys = _bands(w, params["corridor"]), _bands(h, params["corridor"])
    kx, ky = len(xs), len(ys)
    walls = {(x, y) for x in range(w) for y in range(h)}
    for bx, nx in xs:  # rooms are free
        for by, ny in ys:
            walls -= {(x, y) for x in range(bx, bx + nx) for y in range(by, by + ny)}
    pairs = [((i, j), (i + 1, j)) for j in range(ky) for i in range(kx - 1)]
    pairs += [((i, j), (i, j + 1)) for i in range(kx) for j in range(ky - 1)]
    parent = {(i, j): (i, j) for i in range(kx) for j in range(ky)}

    def root(r):
        while parent[r] != r:
            parent[r] = parent[parent[r]]
            r = parent[r]
        return r

    kept = []
    for a, b in draws.shuffle(pairs):
        ra, rb = root(a), root(b)
        if ra == rb:
            kept.append((a, b))
        else:
            parent[ra] = rb
            _open(walls, xs, ys, a, b)
    extra = len(kept) * params["open_percent"] // 100
    for a, b in draws.shuffle(kept)[:extra]:
        _open(walls, xs, ys, a, b)
    return walls, set()


def _open(walls: set[Cell], xs, ys, a, b) -> None:
    """Open the wall between neighbouring rooms a and b (lattice indices)."""
    (i, j), (i2, _) = a, b
    if i2 != i:  # side by side: the wall column between them, over the rooms' height
        x = xs[i][0] + xs[i][1]
        walls -= {(x, y) for y in range(ys[j][0], ys[j][0] + ys[j][1])}
    else:
        y = ys[j][0] + ys[j][1]
        walls -= {(x, y) for x in range(xs[i][0], xs[i][0] + xs[i][1])}


def pillars(draws: Draws, w: int, h: int, params: Mapping) -> tuple[set[Cell], set[Cell]]:
    """``pillars``: square pillars of ``pillar`` x ``pillar`` cells on a lattice.

    Lattice sites repeat every ``pitch`` cells, centred, with every pillar at least ``margin``
    cells from the edges (:func:`_sites`); each site, row by row from the bottom left, holds a pillar when a draw below 100 is under
    ``percent``."""
    p, pitch, m, pct = params["pillar"], params["pitch"], params["margin"], params["percent"]
    walls: set[Cell] = set()
    for sy in _sites(h, p, pitch, m):
        for sx in _sites(w, p, pitch, m):
            if draws.below(100) < pct:
                walls |= {(sx + dx, sy + dy) for dx in range(p) for dy in range(p)}
    return walls, set()


def _sites(n: int, p: int, pitch: int, m: int) -> range:
    """Where pillars of p cells may start along n cells: every ``pitch`` cells, at least ``m``
    cells from both edges, the lattice centred (the spare cells split, the extra one on the
    far side)."""
    room = n - 2 * m - p  # the first site's last position
    if room < 0:
        return range(0)
    last = room // pitch * pitch
    first = m + (room - last) // 2
    return range(first, first + last + 1, pitch)


#: each wall model: its generator and its integer parameters with their least values
WALL_MODELS: dict[str, tuple[WallModel, dict[str, int]]] = {
    "none": (no_walls, {}),
    "rooms": (rooms, {"min_room": 1, "max_room": 2, "door": 1}),
    "maze": (maze, {"corridor": 1, "open_percent": 0}),
    "pillars": (pillars, {"pillar": 1, "pitch": 2, "margin": 1, "percent": 0}),
}


# ------------------------------------------------------------------------ S and E placed --
def _paper_corners(draws: Draws, w: int, h: int, walls) -> tuple[Cell, Cell]:
    """S at the top left, E at the bottom right, as in the paper (no draw)."""
    return (0, h - 1), (w - 1, 0)


def _opposite_corners(draws: Draws, w: int, h: int, walls) -> tuple[Cell, Cell]:
    """S at a drawn corner (bottom left, bottom right, top left, top right), E at the
    opposite one."""
    corners = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)]
    s = corners[draws.below(4)]
    return s, (w - 1 - s[0], h - 1 - s[1])


def _opposite_sides(draws: Draws, w: int, h: int, walls) -> tuple[Cell, Cell]:
    """S at a drawn free cell of the left edge, then E at a drawn free cell of the right."""
    left = [(0, y) for y in range(h) if (0, y) not in walls]
    right = [(w - 1, y) for y in range(h) if (w - 1, y) not in walls]
    return left[draws.below(len(left))], right[draws.below(len(right))]


#: where S and E go
PLACEMENTS = {"paper-corners": _paper_corners, "opposite-corners": _opposite_corners,
              "opposite-sides": _opposite_sides}


# ------------------------------------------------------------------------------ families --
@dataclass(frozen=True)
class Family:
    """One family of ``config/floors.yaml``."""

    name: str
    title: str
    width: int
    height: int
    #: fewest and most sources (both included)
    count: tuple[int, int]
    #: the strengths a source draws from, each as likely
    strengths: tuple[float, ...]
    #: a source is at least this many cells from S and from E (Chebyshev: the larger of
    #: |dx| and |dy|)
    clearance: int
    wall_model: str
    wall_params: dict = field(default_factory=dict)
    placement: str = "paper-corners"
    transmission: float | None = None
    max_moves: int = 30
    train: range = range(0)
    test: range = range(0)


def default_families_path() -> Path:
    """The shipped family table, ``config/floors.yaml``."""
    return data_file("floors.yaml")


def default_manifest_path() -> Path:
    """The shipped manifest of the test floors, ``config/floors-test-manifest.json``."""
    return data_file("floors-test-manifest.json")


_FAMILY_KEYS = {"title", "size", "sources", "walls", "placement", "shielding", "splits"}
_SOURCE_KEYS = {"count", "strengths", "clearance"}


class _Check:
    def __init__(self, file: str):
        self.file = file

    def fail(self, where: str, reason: str) -> FamilyError:
        return FamilyError(_one_line(f"{self.file}: {where}: {reason}"))

    def keys(self, where: str, d: Any, allowed: set, required: set) -> Mapping:
        if not isinstance(d, Mapping):
            raise self.fail(where, f"expected a mapping, got {type(d).__name__}")
        for k in d:
            if k not in allowed:
                raise self.fail(f"{where}.{k}", f"unknown key (allowed: "
                                f"{', '.join(sorted(allowed))})")
        for k in sorted(required - set(d)):
            raise self.fail(f"{where}.{k}", "missing required key")
        return d

    def int_at_least(self, where: str, v: Any, least: int) -> int:
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= least):
            raise self.fail(where, f"expected an integer of at least {least}, got {v!r}")
        return v

    def int_pair(self, where: str, v: Any, least: int) -> tuple[int, int]:
        if not (isinstance(v, list) and len(v) == 2):
            raise self.fail(where, f"expected a pair [a, b], got {v!r}")
        a, b = (self.int_at_least(where, c, least) for c in v)
        return a, b


def _family(c: _Check, name: str, d: Any, moves_per_side: int) -> Family:
    at = f"families.{name}"
    if not (isinstance(name, str) and _NAME.fullmatch(name)):
        raise c.fail(at, "a family name is lower-case letters, digits and single hyphens, "
                     "starting with a letter")
    c.keys(at, d, _FAMILY_KEYS, _FAMILY_KEYS - {"shielding"})
    if not isinstance(d["title"], str):
        raise c.fail(f"{at}.title", f"expected a string, got {d['title']!r}")
    w, h = c.int_pair(f"{at}.size", d["size"], 2)
    s = c.keys(f"{at}.sources", d["sources"], _SOURCE_KEYS, _SOURCE_KEYS)
    lo, hi = c.int_pair(f"{at}.sources.count", s["count"], 0)
    if lo > hi:
        raise c.fail(f"{at}.sources.count", f"the fewest, {lo}, exceeds the most, {hi}")
    strengths = s["strengths"]
    if not (isinstance(strengths, list) and strengths and all(
            isinstance(v, int | float) and not isinstance(v, bool) and 0 < v < float("inf")
            for v in strengths)):
        raise c.fail(f"{at}.sources.strengths", "expected a non-empty list of positive finite "
                     f"numbers, got {strengths!r}")
    clearance = c.int_at_least(f"{at}.sources.clearance", s["clearance"], 0)
    walls = d["walls"]
    if not (isinstance(walls, Mapping) and walls.get("model") in WALL_MODELS):
        raise c.fail(f"{at}.walls.model", f"expected one of {', '.join(WALL_MODELS)}, got "
                     f"{walls.get('model') if isinstance(walls, Mapping) else walls!r}")
    model = walls["model"]
    least = WALL_MODELS[model][1]
    c.keys(f"{at}.walls", walls, {"model", *least}, {"model", *least})
    params = {k: c.int_at_least(f"{at}.walls.{k}", walls[k], v) for k, v in least.items()}
    if model == "rooms" and params["door"] > params["min_room"]:
        raise c.fail(f"{at}.walls.door", f"a door of {params['door']} cells does not fit a "
                     f"room side of min_room {params['min_room']}")
    if model == "pillars" and params["percent"] > 100:
        raise c.fail(f"{at}.walls.percent", f"a percentage is at most 100, got "
                     f"{params['percent']}")
    if d["placement"] not in PLACEMENTS:
        raise c.fail(f"{at}.placement", f"expected one of {', '.join(PLACEMENTS)}, got "
                     f"{d['placement']!r}")
    transmission = None
    if "shielding" in d:
        sh = c.keys(f"{at}.shielding", d["shielding"], {"transmission"}, {"transmission"})
        t = sh["transmission"]
        if not (isinstance(t, int | float) and not isinstance(t, bool) and 0 <= t <= 1):
            raise c.fail(f"{at}.shielding.transmission", f"expected a number in [0, 1], got "
                         f"{t!r}")
        transmission = float(t)
    sp = c.keys(f"{at}.splits", d["splits"], {"train", "test"}, {"train", "test"})
    ranges = {}
    for k in ("train", "test"):
        a, b = c.int_pair(f"{at}.splits.{k}", sp[k], 0)
        if a >= b:
            raise c.fail(f"{at}.splits.{k}", f"expected [first, end) with first < end, got "
                         f"{[a, b]}")
        ranges[k] = range(a, b)
    tr, te = ranges["train"], ranges["test"]
    if tr.start < te.stop and te.start < tr.stop:
        raise c.fail(f"{at}.splits", f"the train seeds {[tr.start, tr.stop]} and the test "
                     f"seeds {[te.start, te.stop]} overlap")
    return Family(name, d["title"], w, h, (lo, hi), tuple(float(v) for v in strengths),
                  clearance, model, params, d["placement"], transmission,
                  moves_per_side * max(w, h), tr, te)


def load_families(path: str | os.PathLike | None = None) -> dict[str, Family]:
    """Read and check a family table (``yaml.safe_load``; default ``config/floors.yaml``);
    returns ``{name: Family}`` in file order. Raises :class:`FamilyError`."""
    p = Path(path) if path is not None else default_families_path()
    c = _Check(str(p))
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise c.fail("file", f"cannot read it ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise c.fail("file", "cannot read it (not UTF-8 text)") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise c.fail("file", f"not valid YAML{f' at line {mark.line + 1}' if mark else ''}") \
            from None
    if data is None:
        raise c.fail("file", "the file is empty")
    c.keys("file", data, {"moves_per_side", "families"}, {"moves_per_side", "families"})
    per_side = c.int_at_least("moves_per_side", data["moves_per_side"], 1)
    fams = data["families"]
    if not isinstance(fams, Mapping) or not fams:
        raise c.fail("families", "expected a non-empty mapping of family name to family")
    return {name: _family(c, name, d, per_side) for name, d in fams.items()}


def family_of(name: str, families: Mapping[str, Family] | None = None,
              path: str | os.PathLike | None = None) -> Family:
    """A family by name (:class:`FamilyError` naming the known ones otherwise)."""
    fams = load_families(path) if families is None else families
    if name not in fams:
        p = path if path is not None else default_families_path()
        raise FamilyError(_one_line(f"{p}: families: unknown family {name!r} (known: "
                                    f"{', '.join(fams)})"))
    return fams[name]


# ---------------------------------------------------------------------------- generation --
def _draw(fam: Family, draws: Draws) -> dict[str, Any]:
    """One draw of a floor (not yet validated)."""
    w, h = fam.width, fam.height
    walls, keep_free = WALL_MODELS[fam.wall_model][0](draws, w, h, fam.wall_params)
    start, exit_ = PLACEMENTS[fam.placement](draws, w, h, walls)
    walls -= {start, exit_}  # S and E are never walls (no model puts one there)
    n = draws.between(*fam.count)
    free = [(x, y) for y in range(h) for x in range(w)
            if (x, y) not in walls and (x, y) not in keep_free and (x, y) not in (start, exit_)
            and all(max(abs(x - a), abs(y - b)) >= fam.clearance for a, b in (start, exit_))]
    if len(free) < n:
        raise FamilyError(f"family {fam.name}: only {len(free)} cells can take a source, "
                          f"{n} drawn")
    cells = draws.sample(free, n)
    sources = [{"name": f"S{i + 1}", "pos": list(c),
                "strength": fam.strengths[draws.below(len(fam.strengths))]}
               for i, c in enumerate(cells)]
    d: dict[str, Any] = {"size": [w, h], "start": list(start), "exit": list(exit_),
                         "sources": sources, "walls": [list(c) for c in sorted(walls)],
                         "max_moves": fam.max_moves}
    if fam.transmission is not None and walls:
        d["shielding"] = {"transmission": fam.transmission}
    return d


def draw_floor(fam: Family, seed: int) -> tuple[dict[str, Any], Case, dict[str, int]]:
    """Floor ``seed`` of ``fam``: its mapping in the floor-file format, its :class:`Case` and
    the draws it took (``draws``; ``unreachable`` and ``too_far``: the rejected ones, E cut off
    from S or farther than the cap)."""
    if not (isinstance(seed, int) and 0 <= seed < _TWO64):
        raise FamilyError(f"family {fam.name}: a seed is an integer in [0, 2**64), got {seed!r}")
    draws = Draws(seed)
    stats = {"draws": 0, "unreachable": 0, "too_far": 0}
    fid = f"{fam.name}-s{seed}"
    while stats["draws"] < MAX_DRAWS:
        stats["draws"] += 1
        d = {"id": fid, "title": f"{fam.title} ({fam.name}, seed {seed})", **_draw(fam, draws)}
        try:
            case = floor_from_dict(d, fid)
        except FloorError as e:
            fields = {p.split(": ")[1] for p in e.problems}
            if fields == {"walls"}:
                stats["unreachable"] += 1
            elif fields == {"max_moves"}:
                stats["too_far"] += 1
            else:  # the generator drew what no floor may hold: a bug, not a rejection
                raise
            continue
        h = floor_hash(case)
        again = stats["draws"] - 1
        out = {"id": fid, "title": d["title"],
               "provenance": f"generated: family {fam.name} of config/floors.yaml, seed {seed}"
               f"{f' (after {again} rejected draws)' if again else ''}; floor sha256 {h}",
               **{k: v for k, v in d.items() if k not in ("id", "title")}}
        return out, dataclasses.replace(case, provenance=out["provenance"]), stats
    raise FamilyError(f"family {fam.name}, seed {seed}: no floor solvable within "
                      f"{fam.max_moves} moves in {MAX_DRAWS} draws")


def generate(family: str | Family, seed: int, families: Mapping[str, Family] | None = None
             ) -> dict[str, Any]:
    """Floor ``seed`` of a family (a name of the shipped table, or ``families``) as a
    mapping in the floor-file format; :func:`raddqn.world.floors.floor_from_dict` reads it."""
    fam = family if isinstance(family, Family) else family_of(family, families)
    return draw_floor(fam, seed)[0]


def floor_info(case: Case) -> dict[str, Any]:
    """``{"family", "seed", "hash"}`` of a floor: its family and seed read from a generated
    floor's id ``FAMILY-sSEED`` (None for other floors) and its canonical hash
    (:func:`raddqn.world.floors.floor_hash`)."""
    m = _ID.fullmatch(case.id)
    fam, seed = (m["family"], int(m["seed"])) if m and _NAME.fullmatch(m["family"]) else (
        None, None)
    return {"family": fam, "seed": seed, "hash": floor_hash(case)}


# -------------------------------------------------------------------------------- splits --
def make_manifest(families: Mapping[str, Family] | None = None,
                  catalogue: Mapping[str, Case] | None = None) -> dict[str, Any]:
    """The manifest of every family's test floors: each family's ranges, its test floors
    (``[seed, sha256]``: the test seeds whose floor is no train floor, no catalogue case and
    no earlier test floor), the seeds dropped as duplicates, the digest of its train floors'
    hashes (sha256 of them joined by line breaks, in seed order) and how often a draw was
    rejected over the train range."""
    fams = load_families() if families is None else families
    cat = load_catalogue() if catalogue is None else catalogue
    known = {floor_hash(c): f"catalogue case {cid}" for cid, c in cat.items()}
    out: dict[str, Any] = {
        "about": "the test floors of every family of config/floors.yaml, written by raddqn "
                 "floors manifest; docs/floors.md#splits",
        "generator": GENERATOR, "families": {}}
    for name, fam in fams.items():
        seen = dict(known)
        train_hashes = []
        tally = {"floors": len(fam.train), "redrawn": 0, "draws": 0, "unreachable": 0,
                 "too_far": 0}
        for s in fam.train:
            _, case, st = draw_floor(fam, s)
            h = floor_hash(case)
            train_hashes.append(h)
            seen.setdefault(h, f"train seed {s}")
            tally["redrawn"] += st["draws"] > 1
            for k in ("draws", "unreachable", "too_far"):
                tally[k] += st[k]
        test, dropped = [], []
        for s in fam.test:
            h = floor_hash(draw_floor(fam, s)[1])
            if h in seen:
                dropped.append({"seed": s, "duplicate_of": seen[h]})
                continue
            seen[h] = f"test seed {s}"
            test.append([s, h])
        digest = hashlib.sha256("\n".join(train_hashes).encode()).hexdigest()
        out["families"][name] = {
            "train": [fam.train.start, fam.train.stop], "test": [fam.test.start, fam.test.stop],
            "train_sha256": digest, "train_draws": tally, "dropped": dropped,
            "test_floors": test}
    return out


def manifest_text(manifest: Mapping) -> str:
    """The manifest as the committed file holds it: JSON indented by one, every list of plain
    values (a range, a ``[seed, sha256]`` pair) on one line."""
    text = json.dumps(manifest, indent=1)
    return re.sub(r"\[([^\[\]{}]*)\]",
                  lambda m: "[" + ", ".join(v.strip() for v in m[1].split(",")) + "]"
                  if m[1].strip() else "[]", text) + "\n"


def load_manifest(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The committed manifest (default ``config/floors-test-manifest.json``)."""
    p = Path(path) if path is not None else default_manifest_path()
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FamilyError(_one_line(f"{p}: file: cannot read the manifest ({e})")) from None


def split_seeds(family: str | Family, split: str,
                families: Mapping[str, Family] | None = None,
                manifest: Mapping | None = None) -> list[int]:
    """The seeds of a family's split: ``train``, its whole train range; ``test``, the test
    floors of the manifest (whose ranges must be the family's)."""
    fam = family if isinstance(family, Family) else family_of(family, families)
    if split == "train":
        return list(fam.train)
    if split != "test":
        raise FamilyError(f"split {split!r}: expected train or test (or the split paper)")
    man = load_manifest() if manifest is None else manifest
    entry = man.get("families", {}).get(fam.name)
    if entry is None or entry["test"] != [fam.test.start, fam.test.stop] \
            or entry["train"] != [fam.train.start, fam.train.stop]:
        raise FamilyError(f"{default_manifest_path()}: families.{fam.name}: the manifest does "
                          "not hold this family's ranges; write it again with raddqn floors "
                          "manifest")
    return [s for s, _ in entry["test_floors"]]
