"""The ground truths of the generated families' test floors, one table (``raddqn floors
ground-truths``; the workflow's ``floors_ground_truth``, rules/floors.smk).

Each floor's ground truth is ``raddqn ground-truth --floor FILE --json`` of the floor file
``raddqn floors generate`` writes (Dijkstra and the optimum of the agent's objective,
:mod:`raddqn.world.ground_truth`); this module reads them back, checks each floor's hash
against the test floors' manifest (so that a table never mixes floors of another generator)
and says per family how many the optimum certified and how far from certified the others are.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ..world.families import Family, family_of, load_manifest, split_seeds

__all__ = ["COLUMNS", "floor_truths", "family_summary"]

COLUMNS = ["family", "seed", "hash", "dijkstra_steps", "dijkstra_exposure", "n_optimal",
           "method", "certified", "discounted_return", "upper_bound", "gap", "stopped",
           "nodes", "optimum_steps"]


def floor_truths(root, families, split: str = "test", manifest=None) -> pd.DataFrame:
    """One row per floor of ``split`` of each family (:class:`raddqn.world.families.Family`
    objects, or names of the shipped table): ``root/FAMILY/ground_truth/SEED.json``
    read back (a ValueError with one line naming the file where one is missing, unreadable or
    of another floor than the manifest's)."""
    man = load_manifest() if manifest is None else manifest
    hashes = {(f, s): h for f, e in man.get("families", {}).items()
              for s, h in e.get("test_floors", [])}
    rows = []
    for family in families:
        fam = family if isinstance(family, Family) else family_of(family)
        for s in split_seeds(fam, split, manifest=man):
            path = Path(root) / fam.name / "ground_truth" / f"{s}.json"
            try:
                gt = json.loads(path.read_text(encoding="utf-8"))
                d, o, info = gt["dijkstra"], gt["optimum"], gt["floor"]
            except FileNotFoundError:
                raise ValueError(f"{path}: no such file (run the floor_ground_truth rule)") \
                    from None
            except (ValueError, KeyError, TypeError) as e:
                raise ValueError(f"{path}: not a floor's ground truth ({e})") from None
            want = hashes.get((fam.name, s))
            if want is not None and info.get("hash") != want:
                raise ValueError(f"{path}: floor hash {info.get('hash')} is not the manifest's "
                                 f"{want} for {fam.name} seed {s} (another generator?)")
            rows.append({"family": fam.name, "seed": s, "hash": info.get("hash"),
                         "dijkstra_steps": d["steps"], "dijkstra_exposure": d["exposure"],
                         "n_optimal": d["n_optimal"], "method": o["method"],
                         "certified": bool(o["certified"]),
                         "discounted_return": o["discounted_return"],
                         "upper_bound": o["upper_bound"], "gap": o.get("gap", 0.0),
                         "stopped": o.get("stopped") or "", "nodes": o["nodes"],
                         "optimum_steps": o["steps"]})
    return pd.DataFrame(rows, columns=COLUMNS)


def family_summary(t: pd.DataFrame) -> pd.DataFrame:
    """Per family: floors, certified (by the DP alone and in all), and the gaps of the rest
    (median and largest)."""
    out = []
    for fam, g in t.groupby("family", sort=False):
        rest = g.loc[~g["certified"], "gap"]
        out.append({"family": fam, "floors": len(g), "certified": int(g["certified"].sum()),
                    "by the DP alone": int((g["method"] == "dp").sum()),
                    "median gap of the rest": float(rest.median()) if len(rest) else None,
                    "largest gap": float(rest.max()) if len(rest) else None,
                    "Dijkstra ties": int((g["n_optimal"] > 1).sum())})
    return pd.DataFrame(out)
