"""``raddqn floors solve`` and ``raddqn floors ground-truths``: the ground truth of every
floor of a family's split (one JSON each), and one table of them
(:mod:`raddqn.study.floor_truths`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from ..agent.hyper import Hyper
from ..files import atomic_write, write_table
from ..study.floor_truths import family_summary, floor_truths
from ..world.families import (
    draw_floor,
    family_of,
    floor_info,
    load_families,
    load_manifest,
    split_seeds,
)
from ..world.ground_truth import ground_truth
from .common import UsageError, budgets
from .floors import family

__all__ = ["cmd_solve", "cmd_ground_truths"]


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
    fam = family(args)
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
