"""The published bundle: a trained study's results as data, with a manifest.

Everything the figures, Table II, the paper comparison and the report read, copied out of a
workflow results tree (``results/``) into ``paper_figures/data/`` so that a fresh clone redraws
them in minutes (``snakemake --profile profiles/published``) instead of training for an hour:

- ``ground_truth/{case}.json``, the workflow's ground truths;
- ``summary/{case}/runs.csv``, one row per run (its greedy path among the columns);
- ``summary/{case}/episodes.csv.xz``, one row per episode per run: the workflow's
  ``episodes.csv.gz``, the same CSV text recompressed with xz (a third smaller);
- ``runs/{case}/{exploration}-{sync}/seed{seed}/visits.npz``, each run's visit and action-type
  counts;
- ``manifest.json``: every file with its size and sha256, and the provenance (training commit,
  machine, Python, torch, step, threads, cases, seeds, episodes, runs, moves, wall time,
  command), and ``README.md``, what the folder is.

Open formats only (CSV, xz, NPZ without pickled objects, JSON). :func:`verify` checks a bundle
against its manifest; the workflow does so before it reads one.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import lzma
import os
import platform
import shutil
import subprocess
from pathlib import Path

import pandas as pd

from ..agent.run_id import RunId

__all__ = ["BundleError", "make_bundle", "verify", "read_manifest", "machine_name",
           "file_sha256", "git_commit", "LEADERBOARD"]

#: the bundle's folder of the committed leaderboard (raddqn.leaderboard.bundle writes it;
#: make_bundle carries it over when it writes the study's part anew)
LEADERBOARD = "leaderboard"

MANIFEST = "manifest.json"
README = "README.md"


class BundleError(ValueError):
    """A results tree that cannot be bundled, or a bundle that does not match its manifest;
    the message names the file and the reason."""


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_sha256(path) -> str:
    """The sha256 of a file's bytes, as the manifest lists it."""
    return _sha256(Path(path))


def machine_name() -> str:
    """"2-core Intel(R) Xeon(R) ... (x86_64)": the CPU model, its core count and architecture."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()}-core {model} ({platform.machine()})"


def git_commit(where=".") -> str | None:
    """The short commit of the checkout at ``where``, or None outside a git checkout."""
    try:
        p = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=where,
                           capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if p.returncode != 0:
        return None
    return p.stdout.strip() or None


def _runs_of(results: Path, case: str) -> pd.DataFrame:
    path = results / "summary" / case / "runs.csv"
    try:
        return pd.read_csv(path)
    except FileNotFoundError:
        raise BundleError(f"{path}: no such file (summarize the case first: snakemake "
                          f"{path})") from None


def _distinct(values) -> list:
    return sorted(set(values), key=str)


def make_bundle(results, out, cases, *, commit=None, machine=None, wall_time_s=None,
                command=None, progress=None) -> dict:
    """Copy the published files of ``cases`` from the results tree ``results`` into ``out``
    (emptied first) and write its manifest and README; returns the manifest.

    Every run in the cases' summaries must be complete. ``commit`` (default: the checkout's),
    ``machine`` (default: :func:`machine_name`), ``wall_time_s`` and ``command`` are the
    provenance the results tree cannot tell.
    """
    results, out = Path(results), Path(out)
    if not cases:
        raise BundleError("bundle: no cases given")
    plan, metas = _plan(results, cases)
    tmp = out.with_name(f".{out.name}.tmp")  # written whole, then renamed onto out
    files = _copy(plan, tmp, progress)
    provenance = {"commit": commit, "machine": machine, "wall_time_s": wall_time_s,
                  "command": command}
    manifest = _manifest(metas, cases, files, **provenance)
    _carry_leaderboard(out, tmp, manifest)
    (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    (tmp / README).write_text(readme(manifest), encoding="utf-8")
    old = out.with_name(f".{out.name}.old")
    shutil.rmtree(old, ignore_errors=True)
    if out.exists():
        out.rename(old)
    tmp.rename(out)
    shutil.rmtree(old, ignore_errors=True)
    return manifest


def _carry_leaderboard(out: Path, tmp: Path, manifest: dict) -> None:
    """Keep the old bundle's leaderboard part (files, manifest entries, provenance) in the new
    one: writing the study's part anew does not drop it."""
    try:
        old = read_manifest(out)
    except BundleError:
        return
    if LEADERBOARD not in old["provenance"] or not (out / LEADERBOARD).is_dir():
        return
    shutil.copytree(out / LEADERBOARD, tmp / LEADERBOARD)
    manifest["files"] += [f for f in old["files"] if f["path"].startswith(LEADERBOARD + "/")]
    manifest["provenance"][LEADERBOARD] = old["provenance"][LEADERBOARD]


def _plan(results: Path, cases) -> tuple[list[tuple[Path, str, str]], list[dict]]:
    """What the bundle holds: (source, destination relative to the bundle, how: "copy" or
    "xz") per file, and every run's run.json; a BundleError for a missing file or a run that
    is not complete."""
    plan, metas = [], []
    for c in cases:
        runs = _runs_of(results, c)
        gz = results / "summary" / c / "episodes.csv.gz"
        plan += [(results / "ground_truth" / f"{c}.json", f"ground_truth/{c}.json", "copy"),
                 (results / "summary" / c / "runs.csv", f"summary/{c}/runs.csv", "copy"),
                 (gz, f"summary/{c}/episodes.csv.xz", "xz")]
        for r in runs.itertuples():
            run = RunId.of(c, r.exploration, r.sync, int(r.seed))
            d = run.directory(results / "runs")
            try:
                meta = json.loads((d / "run.json").read_text())
            except (OSError, ValueError) as e:
                raise BundleError(f"{d / 'run.json'}: unreadable ({e})") from None
            if meta.get("status") != "complete":
                raise BundleError(f"{d / 'run.json'}: status {meta.get('status')!r}, not "
                                  "complete: finish training before bundling")
            metas.append(meta)
            plan.append((d / "visits.npz", f"runs/{run.name}/visits.npz", "copy"))
    for src, _, _ in plan:
        if not src.exists():
            raise BundleError(f"{src}: no such file")
    return plan, metas


def _copy(plan, tmp: Path, progress=None) -> list[dict]:
    """Copy (or recompress) the plan's files into ``tmp`` (emptied first; removed again if
    anything fails); returns the manifest's entry of each."""
    shutil.rmtree(tmp, ignore_errors=True)
    files = []
    try:
        for k, (src, rel, how) in enumerate(plan):
            dst = tmp / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            if how == "xz":  # the same CSV text, xz-compressed
                with gzip.open(src, "rb") as f, lzma.open(dst, "wb", preset=9) as g:
                    shutil.copyfileobj(f, g)
            else:
                shutil.copyfile(src, dst)
            files.append({"path": rel, "bytes": dst.stat().st_size, "sha256": _sha256(dst)})
            if progress:
                progress(k + 1, len(plan))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return files


def _manifest(metas: list[dict], cases, files: list[dict], *, commit, machine, wall_time_s,
              command) -> dict:
    """The manifest: the files and the provenance of the runs (``metas``, their run.json)."""
    versions = [m.get("versions") or {} for m in metas]
    return {
        "what": "the results the figures, Table II, the paper comparison and the report read, "
                "from one training of the study",
        "provenance": {
            "training_commit": commit if commit is not None else git_commit(),
            "machine": machine or machine_name(),
            "python": _distinct(v.get("python") for v in versions),
            "torch": _distinct(v.get("torch") for v in versions),
            "raddqn": _distinct(v.get("raddqn") for v in versions),
            "step": _distinct(m.get("step") for m in metas),
            "threads_per_job": _distinct(m.get("threads") for m in metas),
            "cases": list(cases),
            "runs": len(metas),
            "episodes": _distinct(m.get("episodes") for m in metas),
            "seeds": _distinct(m.get("seed") for m in metas),
            "moves": int(sum(m.get("moves") or 0 for m in metas)),
            "wall_time_s": wall_time_s,
            "command": command,
        },
        "files": files,
    }


def readme(manifest: dict) -> str:
    """The bundle's README.md: what it holds and where it came from."""
    p = manifest["provenance"]
    total = sum(f["bytes"] for f in manifest["files"])
    wall = (f"{p['wall_time_s'] / 60:.1f} min" if p.get("wall_time_s") is not None
            else "not recorded")
    return f"""# The study's results as data

What the figures, Table II, the paper comparison and the report read, from one training of
the study: {p['runs']} runs of {', '.join(map(str, p['episodes']))} episodes, cases
{', '.join(p['cases'])}, seeds {', '.join(map(str, p['seeds']))}; {p['moves']:,} moves.
Written by `raddqn bundle` (module `raddqn.study.bundle`); {len(manifest['files'])} files,
{total / 2**20:.1f} MiB.

- `ground_truth/{{case}}.json`: the workflow's ground truths;
- `summary/{{case}}/runs.csv`: one row per run (`raddqn summarize`), greedy paths included;
- `summary/{{case}}/episodes.csv.xz`: one row per episode per run, the workflow's
  `episodes.csv.gz` recompressed losslessly with xz (the same CSV text);
- `runs/{{case}}/{{exploration}}-{{sync}}/seed{{seed}}/visits.npz`: each run's visit and
  action-type counts;
- `manifest.json`: every file with its size and sha256, and the provenance below.

| provenance | |
|---|---|
| training commit | `{p['training_commit']}` |
| machine | {p['machine']} |
| Python, torch | {', '.join(p['python'])}; {', '.join(p['torch'])} |
| training step, threads per job | {', '.join(map(str, p['step']))}; {', '.join(map(str, p['threads_per_job']))} |
| wall time | {wall} |
| command | `{p['command'] or 'not recorded'}` |

Redraw every figure and table from it (no training):
`snakemake --cores 2 --profile profiles/published all`; see `docs/results.md`.
{_leaderboard_readme(p.get(LEADERBOARD))}"""


def _leaderboard_readme(lb: dict | None) -> str:
    """The README's section on the committed leaderboard (none without one)."""
    if not lb:
        return ""
    wall = (f"{lb['wall_time_s'] / 60:.1f} min" if lb.get("wall_time_s") is not None
            else "not recorded")
    return f"""
## The leaderboard

`leaderboard/`: one full run of `snakemake --cores 2 leaderboard` ({lb['runs']} runs of
{len(lb['agents'])} agents, seeds {', '.join(map(str, lb['seeds']))}; {lb['env_steps']:,}
environment steps), written by `raddqn leaderboard bundle`: its configuration
(`leaderboard.yaml`), `scores.csv`, the floors' `references/`, `runs.csv`, the learning curves
(`curves.csv.xz`) and the jobs' times (`jobs.csv`); see `docs/leaderboard.md`.

| provenance | |
|---|---|
| commit | `{lb['commit']}` |
| machine | {lb['machine']} |
| wall time | {wall} |
| command | `{lb['command'] or 'not recorded'}` |
"""


def read_manifest(bundle) -> dict:
    path = Path(bundle) / MANIFEST
    try:
        m = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BundleError(f"{path}: no such file (not a bundle written by raddqn bundle)") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise BundleError(f"{path}: not a JSON manifest ({e})") from None
    if not isinstance(m, dict) or not isinstance(m.get("files"), list) or \
            not isinstance(m.get("provenance"), dict):
        raise BundleError(f"{path}: not a bundle manifest (needs files and provenance)")
    return m


def verify(bundle) -> dict:
    """Check every file of the bundle against its manifest (present, size, sha256); returns
    the manifest, or raises :class:`BundleError` naming the first file that differs."""
    bundle = Path(bundle)
    m = read_manifest(bundle)
    for f in m["files"]:
        path = bundle / f["path"]
        if not path.is_file():
            raise BundleError(f"{path}: listed in {bundle / MANIFEST} but missing")
        if path.stat().st_size != f["bytes"] or _sha256(path) != f["sha256"]:
            raise BundleError(f"{path}: differs from {bundle / MANIFEST} (size or sha256): the "
                              "bundle was edited; `git checkout` it, or write it anew with "
                              "raddqn bundle")
    return m
