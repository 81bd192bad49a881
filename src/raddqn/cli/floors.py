"""``raddqn floors``: the generated floor families (:mod:`raddqn.world.families`).

``floors list`` (the family names), ``floors generate`` (one floor as a floor file),
``floors split`` (the seeds of a split, with their floors' hashes) and ``floors manifest``
(the test floors' manifest written again); ``floors show`` (a floor as text, and with ``--png``
drawn like Fig. 3a) is :mod:`raddqn.cli.floor_show`, ``floors solve`` and ``floors
ground-truths`` (the ground truths of a split's floors) :mod:`raddqn.cli.floor_truths`, so that
these commands load no networkx. Bad input is one line on stderr and exit code 2, as
everywhere.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ..files import atomic_write
from ..study.defaults import PAPER_CASES
from ..world.cases import get_case
from ..world.families import (
    draw_floor,
    family_of,
    load_families,
    load_manifest,
    make_manifest,
    manifest_text,
    split_seeds,
)
from ..world.floors import floor_hash
from .common import UsageError

__all__ = ["floor_yaml", "family", "cmd_list", "cmd_generate", "cmd_split", "cmd_manifest"]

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


def family(args):
    """The family ``--family`` names, of the ``--families`` table."""
    return family_of(args.family, load_families(args.families), args.families)


def cmd_list(args) -> int:
    for name in load_families(args.families):
        print(name)
    return 0


def cmd_generate(args) -> int:
    d = draw_floor(family(args), args.seed)[0]
    text = floor_yaml(d)
    if args.out is None:
        print(text, end="")
        return 0
    atomic_write(Path(args.out), lambda t: Path(t).write_text(text, encoding="utf-8"))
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
