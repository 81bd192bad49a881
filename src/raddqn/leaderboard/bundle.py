"""The committed leaderboard: one full run's results as data in the published bundle.

:func:`add_leaderboard` copies a leaderboard's results (``results/leaderboard/``) into the
bundle's ``leaderboard/`` folder (``paper_figures/data/leaderboard/``) and enters every file
in the bundle's one manifest (size and sha256) with the run's provenance under
``provenance.leaderboard`` (commit, machine, wall time, command); the rest of the bundle is left
as it is. ``profiles/published`` then redraws the leaderboard's tables and figures from it in
seconds, and CI compares them with the committed ones byte for byte (``.ci/published``).

- ``leaderboard.yaml``: the configuration the run used (the report reads its title, seeds,
  budgets and bootstrap);
- ``scores.csv``: every run's scores (:data:`raddqn.leaderboard.jobs.SCORE_COLUMNS`);
- ``references/{protocol}/{split}.json``: the floors' references;
- ``runs.csv``: one row per run (its run.json: budget, steps, wall time, versions);
- ``curves.csv.xz``: every run's learning curve, one row per training episode;
- ``jobs.csv``: each job's wall time (Snakemake's benchmark files).
"""

from __future__ import annotations

import json
import lzma
import shutil
from pathlib import Path

import pandas as pd

from ..study.bundle import (
    LEADERBOARD,
    MANIFEST,
    README,
    BundleError,
    file_sha256,
    git_commit,
    machine_name,
    readme,
    verify,
)
from .report import gather

__all__ = ["PART", "add_leaderboard", "leaderboard_scores"]

PART = LEADERBOARD  #: the bundle's folder of the leaderboard


def _runs(root: Path) -> list[Path]:
    """The leaderboard runs' run.json (in a directory seedS; an agent's own files below it,
    such as RadDQN's trainer/run.json, are not the leaderboard's)."""
    return sorted(p for p in root.glob("runs/*/*/*/**/run.json")
                  if p.parent.name.startswith("seed"))


def _run_rows(root: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, curves = [], []
    for rj in _runs(root):
        m = json.loads(rj.read_text())
        key = {"agent": m["agent"], "protocol": m["protocol"], "split": m["split"],
               "trained_on": m["trained_on"], "seed": m["seed"]}
        v = m.get("versions") or {}
        rows.append({**key, "budget": m["budget"], "env_steps": m["env_steps"],
                     "wall_s": m["wall_s"], "privileged": m["privileged"],
                     **{f"version_{k}": v.get(k) for k in sorted(v)},
                     "cpu": (m.get("machine") or {}).get("cpu_model")})
        c = pd.read_csv(rj.parent / "curve.csv")
        for k, val in reversed(key.items()):
            c.insert(0, k, val)
        curves.append(c)
    if not rows:
        raise BundleError(f"{root}: no runs (runs/*/*/*/.../run.json): run the leaderboard first")
    order = ["protocol", "split", "agent", "trained_on", "seed"]
    runs = pd.DataFrame(rows).sort_values(order, ignore_index=True)
    curve = pd.concat(curves, ignore_index=True).sort_values([*order, "episode"],
                                                             ignore_index=True)
    return runs, curve


def _jobs(root: Path) -> pd.DataFrame:
    rows = []
    for tsv in sorted(root.glob("benchmarks/**/*.tsv")):
        t = pd.read_csv(tsv, sep="\t")
        rows.append({"job": str(tsv.relative_to(root / "benchmarks").with_suffix("")),
                     "wall_s": float(t["s"].iloc[-1])})
    return pd.DataFrame(rows, columns=["job", "wall_s"])


def add_leaderboard(bundle, results, config, *, commit=None, machine=None, wall_time_s=None,
                    command=None) -> dict:
    """Put the leaderboard results ``results`` (run with the configuration file ``config``)
    into the bundle ``bundle`` (module docstring); returns the new manifest. The bundle must
    match its manifest first; an earlier leaderboard part is replaced."""
    bundle, results = Path(bundle), Path(results)
    manifest = verify(bundle)
    scores = gather(sorted(results.glob("runs/*/*/*/scores.csv")))
    runs, curves = _run_rows(results)
    tmp = bundle / f".{PART}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir(parents=True)
        shutil.copyfile(config, tmp / "leaderboard.yaml")
        scores.to_csv(tmp / "scores.csv", index=False, float_format="%.10g")
        runs.to_csv(tmp / "runs.csv", index=False, float_format="%.10g")
        with lzma.open(tmp / "curves.csv.xz", "wt", preset=9) as f:
            curves.to_csv(f, index=False, float_format="%.8g")
        _jobs(results).to_csv(tmp / "jobs.csv", index=False, float_format="%.4f")
        for ref in sorted(results.glob("references/*/*.json")):
            dst = tmp / "references" / ref.parent.name / ref.name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(ref, dst)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = bundle / PART
    shutil.rmtree(old, ignore_errors=True)
    tmp.rename(old)
    files = [f for f in manifest["files"] if not f["path"].startswith(PART + "/")]
    for p in sorted(old.rglob("*")):
        if p.is_file():
            files.append({"path": str(p.relative_to(bundle)), "bytes": p.stat().st_size,
                          "sha256": file_sha256(p)})
    manifest["files"] = files
    manifest["provenance"][PART] = {
        "commit": commit if commit is not None else git_commit(),
        "machine": machine or machine_name(),
        "wall_time_s": wall_time_s,
        "command": command,
        "runs": int(len(runs)),
        "scores": int(len(scores)),
        "agents": sorted(set(runs["agent"])),
        "seeds": sorted(int(s) for s in set(runs["seed"])),
        "env_steps": int(runs["env_steps"].sum()),
    }
    (bundle / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    (bundle / README).write_text(readme(manifest), encoding="utf-8")
    return manifest


def leaderboard_scores(bundle) -> Path:
    """The bundle's leaderboard scores.csv (after checking the bundle against its manifest)."""
    verify(bundle)
    p = Path(bundle) / PART / "scores.csv"
    if not p.is_file():
        raise BundleError(f"{p}: the bundle holds no leaderboard (raddqn leaderboard bundle)")
    return p
