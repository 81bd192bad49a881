"""The CI check: a reduced grid's numbers against committed references, exactly where the
machine allows and statistically where it does not.

The numbers: per (case, exploration, sync) of the quick grid, the mean over its seeds of each
metric in :data:`METRICS` (:func:`numbers`).

- **Exact mode** (``config/reference/quick-exact.json``). A run is bit-reproducible on one
  machine type (:mod:`raddqn.agent.fingerprint`). The file holds, per machine fingerprint, every
  number to full precision; when all runs of the summary carry one fingerprint and the file has
  it, every number must be equal to the last bit. Any change to a rule, a hyperparameter or the
  training step is then caught on that machine.
- **Statistical mode** (``config/reference/quick.csv``), on any other machine, where the runs
  diverge from the reference's bits and differ like fresh seeds. Per number the file holds the
  mean ``reference`` and the standard deviation ``sd`` of single-seed values over ``n_ref``
  reference seeds that the check does not use. A number passes when
  ``|now - reference| <= z * sd * sqrt(1/n + 1/n_ref)`` (``n``: the check's seeds), and the grid
  passes when every number does and the mean of the squared standardized differences (the
  omnibus statistic, which sees many small shifts that no single number shows) is at most
  ``q_max``. ``z`` and ``q_max`` were set, and the false-alarm rate measured, on two further sets
  of seeds (:mod:`raddqn.study.power`, ``docs/workflow.md``).

Both files are written by ``raddqn check-power`` (:mod:`raddqn.study.power`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..agent.fingerprint import FIELDS
from ..files import atomic_write

__all__ = ["METRICS", "GROUP", "numbers", "exact_entry", "check_exact", "check_statistical",
           "statistical_reference", "omnibus", "format_check", "load_statistical",
           "load_exact", "write_exact", "write_statistical", "summary_fingerprint"]

#: the metrics of a run compared per case x variant (columns of the summary's runs.csv): the
#: reward per step, wins, steps, the action types of Algorithm 1 and the target updates of
#: Algorithm 2 by kind. Of the sets raddqn.study.power compares, this one caught the most of the
#: panel in the statistical mode, tied with the five without the sync counts, which the exact
#: mode gains by (config/reference/power.md)
METRICS = ("mean_reward_per_step", "win_rate", "mean_steps", "frac_random", "frac_converted",
           "sync_fast", "sync_slow", "sync_regular")
GROUP = ["case", "exploration", "sync"]
KEY = [*GROUP, "metric"]
#: the counts among METRICS: one that the reference seeds never moved from a value other than 0
#: is given half a count of spread (a zero is structural: vanilla sync never updates fast or
#: slow, vanilla exploration never converts, improvised sync never updates regularly)
COUNTS = ("sync_fast", "sync_slow", "sync_regular")
COUNT_SD = 0.5


def numbers(runs: pd.DataFrame, metrics=METRICS) -> pd.DataFrame:
    """One row per (case, exploration, sync, metric): the seeds, their count, the episodes and
    the mean over the seeds (``value``)."""
    rows = []
    for key, g in runs.groupby(GROUP, sort=True):
        for m in metrics:
            rows.append({**dict(zip(GROUP, key, strict=True)), "metric": m,
                         "seeds": " ".join(str(s) for s in sorted(g["seed"])), "n": len(g),
                         "episodes": int(g["episodes"].iloc[0]),
                         "value": float(g[m].astype(float).mean())})
    return pd.DataFrame(rows)


def summary_fingerprint(runs: pd.DataFrame) -> str | None:
    """The one machine fingerprint of every run in ``runs``, or None (none, or several)."""
    if "fingerprint" not in runs.columns:
        return None
    ids = set(runs["fingerprint"].fillna("").astype(str))
    return ids.pop() if len(ids) == 1 and "" not in ids else None


# --------------------------------------------------------------------------- exact mode --
def _key(r) -> str:
    """A number's name in the exact references: CASE/EXPLORATION/SYNC/METRIC."""
    return f"{r.case}/{r.exploration}/{r.sync}/{r.metric}"


def exact_entry(runs: pd.DataFrame, fingerprint: dict, command: str) -> dict:
    """The exact reference of one machine: its fingerprint and every number of ``runs``."""
    t = numbers(runs)
    return {"fingerprint": {k: fingerprint.get(k) for k in FIELDS}, "command": command,
            "seeds": str(t["seeds"].iloc[0]), "episodes": int(t["episodes"].iloc[0]),
            "values": {_key(r): r.value for r in t.itertuples()}}


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def check_exact(runs: pd.DataFrame, entry: dict) -> pd.DataFrame:
    """Every number of the exact reference ``entry`` against ``runs``: equal to the last bit.
    A number missing from ``runs`` or run with other seeds or episodes fails."""
    now = {_key(r): r for r in numbers(runs).itertuples()}
    rows = []
    for key, ref in entry["values"].items():
        case, exploration, sync, metric = key.split("/")
        r = now.get(key)
        same = r is not None and r.seeds == entry["seeds"] and r.episodes == entry["episodes"]
        val = float(r.value) if same else math.nan
        rows.append({"case": case, "exploration": exploration, "sync": sync, "metric": metric,
                     "reference": float(ref), "reproduced": val, "tolerance": "exact",
                     "pass": bool(same) and _same(val, float(ref)),
                     "note": "" if same else "not run with the reference's seeds and episodes"})
    return pd.DataFrame(rows)


def load_exact(path) -> dict:
    """The exact references: ``{"machines": {fingerprint id: entry}}``."""
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a JSON file of exact references ({e})") from None
    if not isinstance(d, dict) or not isinstance(d.get("machines"), dict):
        raise ValueError(f"{path}: not a file of exact references (needs machines)")
    return d


def write_exact(path, fid: str, entry: dict) -> None:
    """Add (or replace) machine ``fid``'s entry in the exact references at ``path``."""
    path = Path(path)
    d = load_exact(path) if path.exists() else {
        "what": "exact references of the CI check: per machine fingerprint (raddqn.agent.fingerprint), "
                "the quick grid's numbers (raddqn.study.check.numbers) to full precision",
        "machines": {}}
    d["machines"][fid] = entry
    text = json.dumps(d, indent=1, sort_keys=False) + "\n"
    atomic_write(path, lambda t: Path(t).write_text(text, encoding="utf-8"))


# --------------------------------------------------------------------- statistical mode --
def statistical_reference(runs: pd.DataFrame, metrics=METRICS) -> pd.DataFrame:
    """Per number, the mean and standard deviation of single-seed values over the seeds of
    ``runs`` (the reference seeds) and their count; a count without spread away from 0 gets
    :data:`COUNT_SD`."""
    rows = []
    for key, g in runs.groupby(GROUP, sort=True):
        for m in metrics:
            v = g[m].to_numpy(dtype=float)
            sd = float(v.std(ddof=1)) if len(v) > 1 else 0.0
            if sd == 0 and m in COUNTS and v.mean() != 0:
                sd = COUNT_SD
            rows.append({**dict(zip(GROUP, key, strict=True)), "metric": m,
                         "episodes": int(g["episodes"].iloc[0]), "n_ref": len(v),
                         "reference": float(v.mean()), "sd": sd})
    return pd.DataFrame(rows)


def standardized(now: pd.DataFrame, ref: pd.DataFrame) -> pd.DataFrame:
    """``ref`` joined with ``now``'s numbers: the difference and its standardized value ``zs``
    (NaN where the reference has no spread)."""
    now = numbers(now, tuple(dict.fromkeys(ref["metric"])))  # the reference's metrics
    t = ref.merge(now[[*KEY, "value", "n", "seeds", "episodes"]], on=KEY, how="left",
                  suffixes=("", "_now"))
    scale = t["sd"] * np.sqrt(1.0 / t["n"] + 1.0 / t["n_ref"])
    t["zs"] = np.where(scale > 0, (t["value"] - t["reference"]) / scale.where(scale > 0, 1),
                       np.nan)
    t["scale"] = scale
    return t


def omnibus(t: pd.DataFrame) -> float:
    """Mean over the numbers with a spread of their squared standardized differences."""
    z = t["zs"].to_numpy(dtype=float)
    z = z[np.isfinite(z)]
    return float(np.mean(z ** 2)) if len(z) else 0.0


def check_statistical(runs: pd.DataFrame, ref: pd.DataFrame, z: float,
                      q_max: float) -> tuple[pd.DataFrame, float]:
    """Every number against the statistical reference, and the omnibus statistic. A number
    passes within ``z`` standard errors of the difference (exactly, where the reference seeds
    show no spread); the grid also needs the omnibus at most ``q_max``."""
    t = standardized(runs, ref)
    same = t["value"].notna() & (t["episodes_now"] == t["episodes"])
    tol = z * t["scale"].fillna(0.0)
    ok = same & ((t["value"] - t["reference"]).abs() <= tol + 1e-12 * t["reference"].abs())
    out = pd.DataFrame({**{k: t[k] for k in KEY}, "reference": t["reference"],
                        "reproduced": t["value"].where(same), "tolerance": tol, "pass": ok,
                        "note": np.where(same, "", "not run with the reference's episodes")})
    return out, omnibus(t[same])


def load_statistical(path) -> tuple[pd.DataFrame, float, float]:
    """The statistical reference table and its ``z`` and ``q_max``."""
    try:
        t = pd.read_csv(path, comment="#")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    need = {*KEY, "episodes", "n_ref", "reference", "sd", "z", "q_max"}
    if missing := need - set(t.columns):
        raise ValueError(f"{path}: missing columns {', '.join(sorted(missing))}")
    for c in ("reference", "sd", "z", "q_max"):
        if not np.isfinite(t[c]).all():
            raise ValueError(f"{path}: {c}: every value must be a finite number")
    return t, float(t["z"].iloc[0]), float(t["q_max"].iloc[0])


def write_statistical(path, ref: pd.DataFrame, z: float, q_max: float, header: str) -> None:
    t = ref.assign(z=z, q_max=q_max)

    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            f.write("".join(f"# {line}\n" for line in header.splitlines()))
            t.to_csv(f, index=False, float_format="%.10g")
    atomic_write(Path(path), w)


# ----------------------------------------------------------------------------- output --
def format_check(t: pd.DataFrame, mode_line: str, q: float | None = None,
                 q_max: float | None = None) -> str:
    """The per-number table (reference, now, tolerance or "exact", pass), the mode and the
    verdict."""
    lines = [mode_line,
             f"{'case':<8}{'exploration':<12}{'sync':<11}{'metric':<22}{'reference':>14}"
             f"{'now':>14}{'tolerance':>11}  pass"]
    for _, r in t.iterrows():
        tol = r["tolerance"] if isinstance(r["tolerance"], str) else f"{r['tolerance']:.4g}"
        lines.append(f"{r['case']:<8}{r['exploration']:<12}{r['sync']:<11}{r['metric']:<22}"
                     f"{r['reference']:>14.6g}{r['reproduced']:>14.6g}{tol:>11}  "
                     f"{'yes' if r['pass'] else 'NO'}" + (f"  ({r['note']})" if r["note"] else ""))
    n_bad = int((~t["pass"]).sum())
    lines.append(f"{len(t) - n_bad} of {len(t)} numbers within tolerance"
                 + (f"; {n_bad} drifted" if n_bad else ""))
    if q is not None:
        lines.append(f"omnibus (mean squared standardized difference): {q:.3f}, at most "
                     f"{q_max:.3f}: {'pass' if q <= q_max else 'FAIL'}")
    return "\n".join(lines) + "\n"
