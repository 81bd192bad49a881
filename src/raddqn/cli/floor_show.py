"""``raddqn floors show``: a generated floor as text (its map, sources, walls, hash and how
often it was drawn) and, with ``--png``, drawn like Fig. 3a with its Dijkstra path; a module of
its own because the path needs networkx (:mod:`raddqn.world.ground_truth`), which the other
``floors`` commands do without."""

from __future__ import annotations

from pathlib import Path

from ..study.drawing import draw_floor_map
from ..world.families import draw_floor
from ..world.floors import floor_hash
from ..world.grid import render_ascii
from ..world.ground_truth import dijkstra
from .common import print_floor_contents
from .floors import family

__all__ = ["cmd_show"]


def cmd_show(args) -> int:
    fam = family(args)
    _, case, stats = draw_floor(fam, args.seed)
    print(f"{case.id}: {case.title}")
    print(f"grid {case.width} x {case.height}, S = {case.start}, E = {case.exit}, "
          f"max_moves {case.max_moves}, sha256 {floor_hash(case)}")
    print_floor_contents(case)
    if stats["draws"] > 1:
        print(f"  drawn {stats['draws']} times ({stats['unreachable']} with E cut off, "
              f"{stats['too_far']} with E beyond the move cap)")
    print()
    print(render_ascii(case), end="")
    if args.png is not None:
        out = Path(args.png)
        d = dijkstra(case, max_moves=case.max_moves)
        draw_floor_map(case, d, out, title=f"{case.id}: exposure and the Dijkstra path")
        print(f"\nDijkstra path: exposure {d['exposure']:.4f}, {d['steps']} moves -> {out}")
    return 0
