"""``raddqn floors``: the generated floor families (:mod:`raddqn.world.families`).

``floors list`` (the family names), ``floors generate`` (one floor as a floor file),
``floors show`` (a floor as text, and with ``--png`` drawn like Fig. 3a), ``floors split``
(the seeds of a split, with their floors' hashes), ``floors manifest`` (the test floors'
manifest written again), ``floors solve`` (the ground truth of every floor of a split) and
``floors ground-truths`` (one table of them). Bad input is one line on stderr and exit code 2, as everywhere.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
import yaml
from tqdm import tqdm

from ..agent.hyper import Hyper
from ..files import atomic_write, write_table
from ..study.defaults import PAPER_CASES
from ..study.drawing import draw_floor_map
from ..study.floor_truths import family_summary, floor_truths
from ..world.budgets import BATCH_NODE_BUDGET
from ..world.cases import get_case
from ..world.families import (
    default_families_path,
    default_manifest_path,
    draw_floor,
    family_of,
    floor_info,
    load_families,
    load_manifest,
    make_manifest,
    manifest_text,
    split_seeds,
)
from ..world.floors import floor_hash
from ..world.grid import render_ascii
from ..world.ground_truth import dijkstra, ground_truth
from .common import (
    UsageError,
    add_budget_flags,
    add_cases_flag,
    budgets,
    print_floor_contents,
    seed,
)

__all__ = ["add_floors_command", "floor_yaml"]

#: the split of the paper's eight cases (the catalogue's), beside each family's train and test
PAPER_SPLIT = "paper"


def floor_yaml(d: dict) -> str:
    """A floor mapping as a floor file: one key a line, cells and sources in flow style."""
    def flow(v) -> str:
        return yaml.safe_dump(v, default_flow_style=True, width=10 ** 9).strip()

    lines = ["# a generated floor (docs/floors.md#generated-floor-families)"]
    for k, v in d.items():
        if k == "sources":
            lines.append("sources:" if v else "sources: []")
            lines += [f"  - {flow(s)}" for s in v]
        elif k == "walls":
            lines.append("walls: [" if v else "walls: []")
            for i in range(0, len(v), 10):
                lines.append("  " + ", ".join(flow(c) for c in v[i:i + 10])
                             + ("," if i + 10 < len(v) else ""))
            if v:
                lines.append("]")
        elif isinstance(v, list | dict):
            lines.append(f"{k}: {flow(v)}")
        else:  # a scalar: a block mapping of one key ("key: value", quoted where YAML needs it)
            lines.append(yaml.safe_dump({k: v}, default_flow_style=False, width=10 ** 9)
                         .strip())
    return "\n".join(lines) + "\n"


def _family(args):
    return family_of(args.family, load_families(args.families), args.families)


def cmd_list(args) -> int:
    for name in load_families(args.families):
        print(name)
    return 0


def cmd_generate(args) -> int:
    d = draw_floor(_family(args), args.seed)[0]
    text = floor_yaml(d)
    if args.out is None:
        print(text, end="")
        return 0
    atomic_write(Path(args.out), lambda t: Path(t).write_text(text, encoding="utf-8"))
    return 0


def cmd_show(args) -> int:
    fam = _family(args)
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


def cmd_split(args) -> int:
    if args.name == PAPER_SPLIT:
        if args.split is not None:
            raise UsageError(f"floors split: the split {PAPER_SPLIT} has no train or test")
        for cid in PAPER_CASES:
            print(f"{cid} {floor_hash(get_case(cid, args.cases))}")
        return 0
    if args.split is None:
        raise UsageError(f"floors split {args.name}: give the split, train or test")
    fams = load_families(args.families)
    fam = family_of(args.name, fams, args.families)
    manifest = load_manifest(args.manifest)
    if args.split == "test":
        entry = manifest["families"][fam.name]
        split_seeds(fam, "test", fams, manifest)  # checks the manifest's ranges
        for s, h in entry["test_floors"]:
            print(f"{s} {h}")
        return 0
    for s in split_seeds(fam, args.split, fams, manifest):
        print(s)
    return 0


def cmd_manifest(args) -> int:
    fams = load_families(args.families)
    text = manifest_text(make_manifest(fams))
    if args.out is None:
        print(text, end="")
    else:
        atomic_write(Path(args.out), lambda t: Path(t).write_text(text, encoding="utf-8"))
    return 0


def cmd_ground_truths(args) -> int:
    fams = load_families(args.families)
    chosen = [family_of(name, fams, args.families) for name in args.family or list(fams)]
    try:
        t = floor_truths(args.dir, chosen, args.split, load_manifest(args.manifest))
    except ValueError as e:
        raise UsageError(str(e)) from None
    write_table(t, args.out)
    s = family_summary(t)
    print(f"{args.out}: {len(t)} floors")
    for r in s.to_dict("records"):
        rest = ("" if pd.isna(r["largest gap"]) else
                f"; the rest stopped with gaps of median {r['median gap of the rest']:.1%}, "
                f"largest {r['largest gap']:.1%}")
        print(f"  {r['family']}: optimum certified on {r['certified']} of {r['floors']} "
              f"({r['by the DP alone']} by the DP alone){rest}")
    return 0


def cmd_solve(args) -> int:
    fam = _family(args)
    node_budget, time_budget = budgets(args)
    seeds = split_seeds(fam, args.split, manifest=load_manifest(args.manifest))
    out = Path(args.dir) / fam.name / "ground_truth"
    certified = 0
    for s in tqdm(seeds, desc=f"{fam.name} {args.split} floors", unit="floor",
                  file=sys.stderr, disable=args.quiet):
        case = draw_floor(fam, s)[1]
        gt = ground_truth(case, Hyper(max_moves=case.max_moves), node_budget, time_budget)
        gt["floor"] = floor_info(case)
        certified += gt["optimum"]["certified"]
        text = json.dumps(gt, indent=1) + "\n"
        atomic_write(out / f"{s}.json", lambda t, text=text: Path(t).write_text(text))
    print(f"{out}: {len(seeds)} ground truths, the optimum certified on {certified}")
    return 0


def _manifest_flag(p) -> None:
    p.add_argument("--manifest", metavar="JSON", default=None,
                   help=f"the test floors' manifest (default the shipped "
                   f"{default_manifest_path().name})")


def _families_flag(p) -> None:
    p.add_argument("--families", metavar="YAML", default=None,
                   help=f"the family table (default the shipped {default_families_path().name}"
                   ", config/floors.yaml)")


def add_floors_command(sub) -> None:
    """``raddqn floors {list, generate, show, split, manifest, solve, ground-truths}``."""
    top = sub.add_parser("floors", help="generated floor families: list, generate, show, "
                         "split, manifest, solve, ground-truths (docs/floors.md)",
                         description="Floors drawn from a family and a seed alone "
                         "(config/floors.yaml, docs/floors.md#generated-floor-families).")
    fsub = top.add_subparsers(dest="floors_command", metavar="COMMAND", required=True,
                              parser_class=type(top))

    p = fsub.add_parser("list", help="the family names, one a line")
    _families_flag(p)
    p.set_defaults(func=cmd_list)

    p = fsub.add_parser("generate", help="write floor SEED of a family as a floor file")
    p.add_argument("--family", required=True, metavar="NAME")
    p.add_argument("--seed", type=seed, required=True, help="0 <= seed < 2**64")
    p.add_argument("--out", metavar="FILE", default=None, help="the floor file (default: "
                   "print it)")
    _families_flag(p)
    p.set_defaults(func=cmd_generate)

    p = fsub.add_parser("show", help="print a generated floor as text; --png draws it")
    p.add_argument("family", metavar="FAMILY")
    p.add_argument("seed", metavar="SEED", type=seed)
    p.add_argument("--png", metavar="FILE", default=None,
                   help="draw it like Fig. 3a: exposure, walls, sources, Dijkstra path")
    _families_flag(p)
    p.set_defaults(func=cmd_show)

    p = fsub.add_parser("split", help="the seeds of a split (test: with their floors' "
                        "hashes); paper: the eight cases",
                        description="raddqn floors split paper | FAMILY train | FAMILY test")
    p.add_argument("name", metavar="paper|FAMILY")
    p.add_argument("split", nargs="?", choices=("train", "test"), default=None)
    _manifest_flag(p)
    _families_flag(p)
    add_cases_flag(p)
    p.set_defaults(func=cmd_split)

    p = fsub.add_parser("solve", help="the ground truth of every floor of a split, one JSON "
                        "each (the workflow's family_ground_truths)",
                        description="Write DIR/FAMILY/ground_truth/SEED.json for each floor of "
                        "the split: what raddqn ground-truth --floor FILE --json prints for "
                        "the floor file of that seed, in one process (no start-up per floor).")
    p.add_argument("--family", required=True, metavar="NAME")
    p.add_argument("--split", choices=("test",), default="test")
    p.add_argument("--dir", required=True, metavar="DIR")
    add_budget_flags(p, BATCH_NODE_BUDGET)  # an eighth of raddqn ground-truth's
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _manifest_flag(p)
    _families_flag(p)
    p.set_defaults(func=cmd_solve)

    p = fsub.add_parser("ground-truths", help="one table of the ground truths of a split's "
                        "floors (the workflow's floors_ground_truth)",
                        description="Read DIR/FAMILY/ground_truth/SEED.json (raddqn "
                        "ground-truth --floor FILE --json of each floor of the split), check "
                        "each floor's hash against the manifest, write one row per floor to "
                        "--out and print per family how many the optimum certified.")
    p.add_argument("--dir", required=True, metavar="DIR")
    p.add_argument("--split", choices=("test",), default="test")
    p.add_argument("--family", nargs="+", metavar="NAME", default=None,
                   help="these families only (default: every family of the table)")
    p.add_argument("--out", required=True, metavar="CSV")
    _manifest_flag(p)
    _families_flag(p)
    p.set_defaults(func=cmd_ground_truths)

    p = fsub.add_parser("manifest", help="the test floors' manifest, computed again (about a "
                        "minute)")
    p.add_argument("--out", metavar="FILE", default=None, help="write it here (default: "
                   "print it); the committed one is config/floors-test-manifest.json")
    _families_flag(p)
    p.set_defaults(func=cmd_manifest)
