"""``raddqn cases`` and ``raddqn show``: the catalogue's case ids, and one floor printed (its
map, sources, walls and exposure field)."""

from __future__ import annotations

from ..world.cases import load_catalogue
from ..world.grid import render_ascii
from ..world.reward import exposure_field
from .common import case_of, print_floor_contents

__all__ = ["cmd_cases", "cmd_show"]


def cmd_cases(args) -> int:
    for cid in load_catalogue(args.cases):
        print(cid)
    return 0


def cmd_show(args) -> int:
    case = case_of(args, positional=True)
    print(f"{case.id}: {case.title}")
    print(f"grid {case.width} x {case.height}, S = {case.start}, E = {case.exit}")
    print_floor_contents(case)
    print()
    print(render_ascii(case))
    print("exposure sum_i S_i / d^2 (rows from y = N - 1 down to 0; 'src' on sources"
          + (", 'wall' on walls):" if case.walls else "):"))
    f = exposure_field(case)
    for y in range(case.height - 1, -1, -1):
        cells = ["  src" if not (v < float("inf")) else " wall" if (x, y) in case.walls
                 else f"{v:5.2f}" for x, v in enumerate(f[y])]
        print(f"{y:>2} " + " ".join(cells))
    print("   " + " ".join(f"{x:>5}" for x in range(case.width)))
    return 0
