"""The CI check's references and its measured power (``raddqn check-power``).

Trains the quick grid of ``config/quick.yaml`` (its cases, six variants, 300 episodes) in
several ways, each as the workflow would (``raddqn train-batch``, one one-thread job per case,
two side by side, then ``raddqn.study.summary``), caching every grid under a work directory:

1. the check's own seeds, unperturbed: the **exact reference** of this machine's fingerprint;
2. a pool of other seeds, unperturbed, cut in three disjoint sets: ``A`` gives the
   **statistical reference** (mean and sd of each number), ``B`` sets the thresholds ``z``
   and ``q_max`` (each the 99.75th percentile over every triple of B's seeds, ``z`` at least
   the two-sided normal quantile of a 0.25 % family-wise Bonferroni level), and ``C``, never
   used to set anything, gives the **false-alarm rate**: the share of C's seed triples that the
   statistical check fails (other seeds against a reference of other seeds);
3. the **panel**: every training option of the fidelity table flipped, and plain
   hyperparameter slips, each on the check's seeds; both modes then judge each grid.

Writes ``quick-exact.json`` (this machine's entry added), ``quick.csv``, ``power.csv`` and
``power.md`` into the output directory (``config/reference``).
"""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pandas as pd
import yaml

from ..agent.fingerprint import describe, fingerprint_id
from ..agent.hyper import VARIANTS, Hyper
from ..agent.run_id import RunId
from ..files import write_table
from ..world.cases import get_case
from ..world.ground_truth import ground_truth
from .check import (
    METRICS,
    check_exact,
    check_statistical,
    exact_entry,
    omnibus,
    standardized,
    statistical_reference,
    write_exact,
    write_statistical,
)
from .paired import (
    EXACT_COLUMNS,
    LOSS,
    RUN_KEYS,
    TARGET_FALSE_ALARMS,
    binomial_upper,
    calibrate,
    judge,
    paired_runs,
    window_bound,
    write_limits,
)
from .summary import summarize_case

__all__ = ["PANEL", "run_grid", "check_power"]

#: (name, hyperparameters over the defaults, training step): the perturbations
PANEL = [
    ("reward_mode: paper", {"reward_mode": "paper"}, "auto"),
    ("noise: false", {"noise": False}, "auto"),
    ("max_moves: 29", {"max_moves": 29}, "auto"),
    ("peek_test: paper", {"peek_test": "paper"}, "auto"),
    ("compound_sf: true", {"compound_sf": True}, "auto"),
    ("win_history: clean", {"win_history": "clean"}, "auto"),
    ("slowness: 1.0", {"slowness": 1.0}, "auto"),
    ("step: reference", {}, "reference"),
    ("lr -20 % (0.0008)", {"lr": 0.0008}, "auto"),
    ("lr +20 % (0.0012)", {"lr": 0.0012}, "auto"),
    ("gamma 0.85", {"gamma": 0.85}, "auto"),
    ("sync_every -20 % (480)", {"sync_every": 480}, "auto"),
    ("eps_min -20 % (0.08)", {"eps_min": 0.08}, "auto"),
    ("pr_threshold -20 % (0.24)", {"pr_threshold": 0.24}, "auto"),
    ("replay_size -20 % (1600)", {"replay_size": 1600}, "auto"),
    ("batch_size -20 % (24)", {"batch_size": 24}, "auto"),
    ("eps_min doubled (0.2)", {"eps_min": 0.2}, "auto"),
    ("pr_threshold 0.5", {"pr_threshold": 0.5}, "auto"),
]
#: the perturbation that changes the rounding only: the paired test's null model, which it
#: passes by design (as it must another machine's runs)
ROUNDING_ONLY = "step: reference"
#: seeds of the paired test's null runs: the check's and this many of the pool's
NULL_POOL_SEEDS = 27
#: the columns of the reference episodes the paired test reads (quick-episodes.csv.gz)
EPISODE_KEEP = [*RUN_KEYS, "episode", *EXACT_COLUMNS, "epsilon", LOSS]
_MAIN = "import sys; from raddqn.cli import main; sys.exit(main(sys.argv[1:]))"
#: the metric sets whose statistical power is compared (the check's: raddqn.study.check.METRICS)
METRIC_SETS = {
    "the old check's five": ("mean_reward_per_step", "win_rate", "mean_steps", "frac_random",
                             "frac_converted"),
    "the five and the early reward": ("mean_reward_per_step", "early_reward_per_step",
                                      "win_rate", "mean_steps", "frac_random",
                                      "frac_converted"),
    "the five and the sync counts (the check's)": METRICS,
    "the five, the early reward and the sync counts": (*METRICS, "early_reward_per_step"),
}
FAMILY_ALPHA = 0.0025  #: the Bonferroni floor of z: this family-wise level over all numbers
QUANTILE = 0.9975  #: of B's triples, for z and q_max


def quick_grid(path="config/quick.yaml") -> dict:
    """The quick grid's cases, seeds, episodes, window and DNC rule (its one home)."""
    with open(path, encoding="utf-8") as f:
        q = yaml.safe_load(f) or {}
    return {"cases": list(q["cases"]), "seeds": [int(s) for s in q["seeds"]],
            "episodes": int(q["episodes"]), "window": int(q["window"]),
            "dnc": (int(q["dnc"]["last_episodes"]), float(q["dnc"]["min_win_rate"]))}


def _name(s: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in s).strip("_")


def grid_episodes(work: Path, name: str) -> pd.DataFrame:
    """The episodes table of a grid that :func:`run_grid` trained."""
    return pd.read_csv(Path(work) / _name(name) / "episodes.csv.gz")


def run_grid(work: Path, name: str, grid: dict, seeds, sets: dict, step: str,
             say=print) -> pd.DataFrame:
    """Train (or read from ``work``) the grid ``name``: every case x variant x seed with the
    hyperparameters ``sets``, then summarize it; returns the runs table (the episodes table:
    :func:`grid_episodes`)."""
    d = Path(work) / _name(name)
    out = d / "runs.csv"
    if out.exists() and (d / "episodes.csv.gz").exists():
        return pd.read_csv(out)
    t0 = time.perf_counter()
    hyper = Hyper.from_dict({**sets, "episodes": grid["episodes"]})
    flags = [a for k, v in sorted(sets.items())
             for a in ("--set", f"{k}={json.dumps(v)}")]
    jobs = []
    for c in grid["cases"]:
        runs = [RunId.of(c, e, s, seed).name for e, s in VARIANTS for seed in seeds]
        jobs.append([sys.executable, "-c", _MAIN, "train-batch", "--run", *runs,
                     "--out", str(d / "runs"), "--episodes", str(grid["episodes"]), *flags,
                     "--step", step, "--threads", "1", "--quiet"])
    procs = []
    for cmd in jobs:  # two one-thread jobs side by side, as `snakemake --cores 2`
        while len([p for p in procs if p.poll() is None]) >= 2:
            time.sleep(0.2)
        procs.append(subprocess.Popen(cmd, env={**os.environ, "OMP_NUM_THREADS": "1"}))
    for p, cmd in zip(procs, jobs, strict=True):
        if p.wait() != 0:
            raise RuntimeError(f"check-power: training grid {name!r} failed: {' '.join(cmd)}")
    tables, episodes = [], []
    for c in grid["cases"]:
        gt = ground_truth(get_case(c), hyper)
        dirs = [RunId.of(c, e, s, seed).directory(d / "runs") for e, s in VARIANTS
                for seed in seeds]
        runs, eps = summarize_case(dirs, gt, grid["window"], *grid["dnc"])
        tables.append(runs)
        episodes.append(eps[EPISODE_KEEP])
    t = pd.concat(tables, ignore_index=True)
    # as the workflow writes its summary (10 significant digits)
    write_table(pd.concat(episodes, ignore_index=True), d / "episodes.csv.gz")
    write_table(t, out)
    t = pd.read_csv(out)
    say(f"  {name}: {len(t)} runs in {time.perf_counter() - t0:.0f} s")
    return t


def _sd0_fails(t: pd.DataFrame) -> bool:
    """A number without spread in the reference that moved (it must stay exact, as in
    :func:`raddqn.study.check.check_statistical`)."""
    flat = t["scale"].fillna(0) <= 0
    return bool((flat & ((t["value"] - t["reference"]).abs()
                         > 1e-12 * t["reference"].abs())).any())


def _null_stats(pool: pd.DataFrame, ref: pd.DataFrame, seeds) -> pd.DataFrame:
    """For every triple of ``seeds``: the largest |standardized difference|, the omnibus and
    whether a number without reference spread moved."""
    rows = []
    for tri in itertools.combinations(seeds, 3):
        t = standardized(pool[pool["seed"].isin(tri)], ref)
        z = t["zs"].abs().to_numpy(dtype=float)
        rows.append({"seeds": " ".join(map(str, tri)), "zmax": float(np.nanmax(z)),
                     "q": omnibus(t), "flat_moved": _sd0_fails(t)})
    return pd.DataFrame(rows)


def _bonferroni_z(k: int, alpha: float) -> float:
    return float(NormalDist().inv_cdf(1 - alpha / (2 * k)))


def _calibrate(pooled, A, B, C, metrics=METRICS):
    """Reference from A, thresholds from B's triples, alarms on C's triples."""
    ref = statistical_reference(pooled[pooled["seed"].isin(A)], metrics)
    nullB = _null_stats(pooled, ref, B)
    z = max(_bonferroni_z(len(ref), FAMILY_ALPHA), float(np.quantile(nullB["zmax"], QUANTILE)))
    q_max = float(np.quantile(nullB["q"], QUANTILE))
    nullC = _null_stats(pooled, ref, C)
    alarms = (nullC["zmax"] > z) | (nullC["q"] > q_max) | nullC["flat_moved"]
    return ref, z, q_max, nullB, nullC, alarms


def _caught(runs, ref, z, q_max) -> tuple[bool, int, float]:
    st, q = check_statistical(runs, ref, z, q_max)
    n = int((~st["pass"]).sum())
    return bool(n or q > q_max), n, q


#: how many of a grid's runs may leave the reference's moves early: the options compared
#: the allowances the paired test may use: one window (runs_max by the early episode) or two
#: (an early and a later one, each set for half the false-alarm target)
RUNS_MAX_OPTIONS = (*((m,) for m in range(0, 7)),
                    *((m, m2) for m in (2, 3, 4) for m2 in (12, 15, 18, 21)))


def paired_options(null: pd.DataFrame, null_seeds, tables: dict, runs: int,
                   episodes: int) -> pd.DataFrame:
    """Per allowance of early-diverging runs (``RUNS_MAX_OPTIONS``: one window or two): the
    windows' episodes set on all ``null`` runs and their false-alarm bound; the same windows
    set on the first half of the null seeds and the false-alarm bound measured on the other
    half (held out: runs that set nothing); and how many of the panel's changes of rule
    (``tables`` but the unperturbed grid and ``ROUNDING_ONLY``) they catch. ``chosen``: among
    the allowances whose held-out bound is within the target (1 %), the one that catches the
    most, the smallest in-sample bound among ties (where none is within the target, the one of
    the smallest held-out bound)."""
    half = set(null_seeds[:len(null_seeds) // 2])
    fit, held = null[null["seed"].isin(half)], null[~null["seed"].isin(half)]
    rows = []
    rules = [n for n in list(tables)[1:] if n != ROUNDING_ONLY]
    for m in RUNS_MAX_OPTIONS:
        lim = calibrate(null, runs, episodes, m)
        part = calibrate(fit, runs, episodes, m)
        caught = [n for n in rules if not judge(tables[n], lim)[0]]
        rows.append({"runs_max": " + ".join(map(str, m)),
                     "episodes": " + ".join(str(w["episode"]) for w in lim["windows"]),
                     "false alarms at most": lim["false_alarm_upper"],
                     "held-out: episodes": " + ".join(str(w["episode"])
                                                      for w in part["windows"]),
                     "held-out: runs": len(held),
                     "held-out: early": " + ".join(
                         str(int((held["diverge"] <= w["episode"]).sum()))
                         for w in part["windows"]),
                     "held-out: false alarms at most": window_bound(held, runs,
                                                                    part["windows"]),
                     "caught": len(caught), "of": len(rules),
                     "unperturbed passes": judge(next(iter(tables.values())), lim)[0],
                     "caught perturbations": "; ".join(caught), "allowance": m})
    t = pd.DataFrame(rows)
    t["chosen"] = False
    ok = t[t["held-out: false alarms at most"] <= TARGET_FALSE_ALARMS]
    if len(ok):
        pick = ok.sort_values(["caught", "false alarms at most"],
                              ascending=[False, True], kind="stable").index[0]
    else:
        pick = t["held-out: false alarms at most"].idxmin()
    t.loc[pick, "chosen"] = True
    return t


def check_power(work, out_dir, fingerprint: dict, pool_size: int = 60, grid_file=None,
                say=print) -> dict:
    """Train what is missing under ``work``, write the references and the power table into
    ``out_dir``; returns a summary (thresholds, false-alarm rate, power)."""
    work, out_dir = Path(work), Path(out_dir)
    grid = quick_grid(grid_file or "config/quick.yaml")
    check_seeds = grid["seeds"]
    pool = [s for s in range(1001, 1001 + pool_size + len(check_seeds)) if s not in check_seeds]
    pool = pool[:pool_size]
    nA = pool_size * 2 // 5
    nB = (pool_size - nA) // 2
    A, B, C = pool[:nA], pool[nA:nA + nB], pool[nA + nB:]
    say(f"check-power: the quick grid ({', '.join(grid['cases'])}, {grid['episodes']} episodes), "
        f"check seeds {check_seeds}, reference seeds {len(A)}, calibration {len(B)}, "
        f"false-alarm {len(C)}")
    base = run_grid(work, "none", grid, check_seeds, {}, "auto", say)
    pooled = run_grid(work, "pool", grid, pool, {}, "auto", say)
    calibrated = {METRICS: _calibrate(pooled, A, B, C)}  # the check's, reused below
    ref, z, q_max, nullB, nullC, alarms = calibrated[METRICS]
    k = int((ref["sd"] > 0).sum())
    disjoint = [" ".join(map(str, C[i:i + 3])) for i in range(0, len(C) - 2, 3)]
    alarms_disjoint = int(alarms[nullC["seeds"].isin(disjoint)].sum())
    fid = fingerprint_id(fingerprint)
    entry = exact_entry(base, fingerprint, "raddqn check-power")
    write_exact(out_dir / "quick-exact.json", fid, entry)
    header = (f"Statistical reference of the CI check (raddqn.study.check), written by raddqn "
              f"check-power: the quick grid over {len(A)} reference seeds "
              f"{A[0]}-{A[-1]}, not the check's.\n"
              f"z = {z:.4f} and q_max = {q_max:.4f} from the {len(nullB)} triples of "
              f"{len(B)} calibration seeds; false alarms on the {len(nullC)} triples of "
              f"{len(C)} further seeds: {int(alarms.sum())} ({alarms.mean():.2%}).")
    write_statistical(out_dir / "quick.csv", ref, z, q_max, header)
    # the paired test: the reference episodes, and its limits from null runs that change the
    # rounding only (the reference step) on the check's seeds and NULL_POOL_SEEDS of the pool
    base_eps = grid_episodes(work, "none")
    write_table(base_eps[EPISODE_KEEP], out_dir / "quick-episodes.csv.gz")
    null_seeds = [*check_seeds, *pool[:NULL_POOL_SEEDS]]
    run_grid(work, ROUNDING_ONLY, grid, check_seeds, {}, "reference", say)
    run_grid(work, "null: reference step, pool", grid, pool[:NULL_POOL_SEEDS], {}, "reference",
             say)
    null_eps = pd.concat([grid_episodes(work, ROUNDING_ONLY),
                          grid_episodes(work, "null: reference step, pool")])
    fused_eps = pd.concat([base_eps, grid_episodes(work, "pool")])
    null = paired_runs(null_eps, fused_eps)
    n_runs = len(grid["cases"]) * len(VARIANTS) * len(check_seeds)
    rows, grids, paired_tables = [], {}, {}
    for name, sets, step in [("none (the default configuration)", {}, "auto"), *PANEL]:
        runs = base if not sets and step == "auto" else run_grid(work, name, grid,
                                                                 check_seeds, sets, step, say)
        grids[name] = runs
        ex = check_exact(runs, entry)
        caught, n_st, q = _caught(runs, ref, z, q_max)
        paired_tables[name] = paired_runs(grid_episodes(work, "none" if runs is base else name),
                                          base_eps)
        rows.append({"perturbation": name,
                     "exact: numbers differing": int((~ex["pass"]).sum()),
                     "exact: caught": bool((~ex["pass"]).any()),
                     "statistical: numbers outside": n_st,
                     "statistical: omnibus": round(q, 3),
                     "statistical: caught": caught,
                     "of": len(ex)})
    options = paired_options(null, null_seeds, paired_tables, n_runs, grid["episodes"])
    best = options.loc[options["chosen"]].iloc[0]
    limits = {**calibrate(null, n_runs, grid["episodes"], best["allowance"]), "runs": n_runs,
              "held_out_episodes": best["held-out: episodes"],
              "held_out_runs": int(best["held-out: runs"]),
              "held_out_early": best["held-out: early"],
              "held_out_false_alarm_upper": float(best["held-out: false alarms at most"])}
    triples = [null_seeds[i:i + 3] for i in range(0, len(null_seeds) - 2, 3)]
    null_flagged = sum(not judge(null[null["seed"].isin(t)], limits)[0] for t in triples)
    write_limits(out_dir / "quick-paired.json", {
        **limits, "what": "the CI check's paired test (raddqn.study.paired), set by raddqn "
        f"check-power from {len(null)} runs of the reference step (the same rules, other "
        f"rounding) on seeds {', '.join(map(str, null_seeds))}, paired with the fused step's "
        "runs of the same seeds", "null_grids": len(triples), "null_grids_flagged": null_flagged,
        "episodes_file": "quick-episodes.csv.gz"})
    for row in rows:
        pr = paired_tables[row["perturbation"]]
        row.update({"paired: runs diverging early": " + ".join(
                        str(int((pr["diverge"] <= w["episode"]).sum()))
                        for w in limits["windows"]),
                    "paired: largest loss difference": float(pr["loss_rel"].max()),
                    "paired: epsilon differs": int((~pr["epsilon"]).sum()),
                    "paired: caught": not judge(pr, limits)[0]})
    power = pd.DataFrame(rows)
    sets_rows = []
    for label, metrics in METRIC_SETS.items():  # which numbers give the statistical mode power
        if metrics not in calibrated:
            calibrated[metrics] = _calibrate(pooled, A, B, C, metrics)
        r, zz, qq, _, nC, al = calibrated[metrics]
        hits = [n for n, g in list(grids.items())[1:] if _caught(g, r, zz, qq)[0]]
        sets_rows.append({"metrics": label, "numbers": len(r), "z": round(zz, 3),
                          "q_max": round(qq, 3), "false alarms": int(al.sum()),
                          "of triples": len(nC), "caught": len(hits), "of": len(grids) - 1,
                          "unperturbed passes": not _caught(base, r, zz, qq)[0],
                          "caught perturbations": "; ".join(hits)})
    power.to_csv(out_dir / "power.csv", index=False)
    summary = {"z": z, "q_max": q_max, "numbers": len(ref), "numbers_with_spread": k,
               "seeds": {"check": check_seeds, "reference": A, "calibration": B,
                         "false_alarm": C},
               "false_alarm_triples": len(nullC), "false_alarms": int(alarms.sum()),
               "false_alarm_rate": float(alarms.mean()),
               "disjoint_triples": len(disjoint), "false_alarms_disjoint": alarms_disjoint,
               "fingerprint": fingerprint, "fingerprint_id": fid, "episodes": grid["episodes"],
               "metric_sets": pd.DataFrame(sets_rows), "paired_options": options, "paired": {
                   **limits, "null_seeds": null_seeds, "null_grids": len(triples),
                   "null_grids_flagged": null_flagged}}
    (out_dir / "power.md").write_text(power_markdown(power, summary), encoding="utf-8")
    return summary


def _episode(e) -> str:
    return "none did" if e is None else f"episode {e:g}"


def _windows(ws) -> str:
    return ", or ".join(f"more than {w['runs_max']} by episode {w['episode']}" for w in ws)


def power_markdown(power: pd.DataFrame, s: dict) -> str:
    """``power.md``: both modes of the check on every perturbation, and what they rest on."""
    panel = power.iloc[1:]
    rules = panel[panel["perturbation"] != ROUNDING_ONLY]
    n_ex = int(panel["exact: caught"].sum())
    n_pa = int(rules["paired: caught"].sum())
    n_un = int(panel["statistical: caught"].sum())
    pa = s["paired"]
    ws = pa["windows"]
    lines = [
        "# The CI check's power",
        "",
        "Written by `raddqn check-power` (`raddqn.study.power`). The quick grid (`config/quick.yaml`)"
        " trained once per row on the check's seeds "
        f"({', '.join(map(str, s['seeds']['check']))}); each row is judged by both modes of "
        f"`raddqn check`: exact over its {int(power['of'].iloc[0])} numbers "
        "(`raddqn.study.check.numbers`), statistical by the paired test "
        "(`raddqn.study.paired`, its runs against the reference's of the same seeds, episode by "
        "episode), and the unpaired numbers that the statistical mode falls back on where the "
        "random streams differ from the reference's.",
        "",
        f"- **Exact mode** (machine `{s['fingerprint_id']}`: {describe(s['fingerprint'])}): "
        f"caught **{n_ex} of {len(panel)}** perturbations.",
        f"- **Statistical mode** (the paired test, forced): caught **{n_pa} of {len(rules)}** "
        f"changes of rule or hyperparameter; `{ROUNDING_ONLY}`, which changes the rounding only, "
        "is its null model and passes by design, as another machine's runs must. A grid fails "
        "when an episode's epsilon differs from the reference's, when the loss of an episode "
        f"before the moves part differs by more than {pa['loss_rel_max']:.1e} relative, or when "
        f"more of its runs leave the reference's moves than a window allows: {_windows(ws)}.",
        f"- **False alarms of the statistical mode**: the limits were set on {pa['null_runs']} "
        f"null runs (the reference step on seeds {', '.join(map(str, pa['null_seeds']))}, paired "
        f"with the fused step's runs of the same seeds): "
        + "; ".join(f"{w['null_early']} of them left the reference's moves by episode "
                    f"{w['episode']} (one-sided 95 % upper bound of the rate "
                    f"{w['null_rate_upper']:.2%}: a grid of {pa['runs']} runs has more than "
                    f"{w['runs_max']} such runs with probability at most "
                    f"{w['false_alarm_upper']:.3%})" for w in ws)
        + f". Median first divergence of those that did: "
        f"{_episode(pa['null_diverge_median'])}; {pa['null_never_diverge']} never did in "
        f"{s['episodes']} episodes; their largest loss difference was "
        f"{pa['null_loss_rel_max']:.1e}. The windows together (a union bound): false alarms at "
        f"most **{pa['false_alarm_upper']:.3%}** (target 1 %). Of the {pa['null_grids']} null "
        f"grids of three seeds, {pa['null_grids_flagged']} failed (in sample: they set the "
        f"limits). Held out: the windows set on the first half of the null seeds (episodes "
        f"{pa['held_out_episodes']}) let {pa['held_out_early']} of the other half's "
        f"{pa['held_out_runs']} runs diverge within them, a false-alarm bound of "
        f"**{pa['held_out_false_alarm_upper']:.3%}** from runs that set nothing.",
        f"- **Unpaired numbers** (the fallback): caught {n_un} of {len(panel)}, with a number "
        f"outside `z` = {s['z']:.3f} standard errors or the omnibus above `q_max` = "
        f"{s['q_max']:.3f}; false alarms {s['false_alarms']} of {s['false_alarm_triples']} seed "
        f"triples ({s['false_alarm_rate']:.2%}) of {len(s['seeds']['false_alarm'])} seeds that "
        f"set nothing (reference: {len(s['seeds']['reference'])} other seeds; thresholds: "
        f"{len(s['seeds']['calibration'])} more); its {s['disjoint_triples']} disjoint triples "
        f"alone: {s['false_alarms_disjoint']} alarms (exact one-sided 95 % upper bound "
        f"{binomial_upper(s['false_alarms_disjoint'], s['disjoint_triples']):.0%}).",
        "",
        "| perturbation | exact: numbers differing | exact | paired: runs leaving by each window "
        "| paired: largest loss difference | paired: epsilon differs | statistical (paired) "
        "| unpaired: numbers outside | unpaired: omnibus | unpaired |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    def word(caught: bool, unperturbed: bool) -> str:
        return ("FAIL" if caught else "pass") if unperturbed else ("caught" if caught else "missed")

    for i, r in enumerate(power.to_dict("records")):
        none = i == 0
        paired_word = word(r["paired: caught"], none)
        if r["perturbation"] == ROUNDING_ONLY:
            paired_word += " (null model)"
        lines.append(
            f"| {r['perturbation']} | {r['exact: numbers differing']} of {r['of']} | "
            f"{word(r['exact: caught'], none)} | {r['paired: runs diverging early']} | "
            f"{r['paired: largest loss difference']:.1e} | {r['paired: epsilon differs']} | "
            f"{paired_word} | {r['statistical: numbers outside']} | "
            f"{r['statistical: omnibus']:.3f} | {word(r['statistical: caught'], none)} |")
    o = s["paired_options"]
    lines += ["", "## How many early-diverging runs the paired test allows", "",
              "Per allowance (`runs_max`; two numbers: two windows, an early and a later one, "
              "each set for half the false-alarm target): the windows' episodes set on all the "
              "null runs and their false-alarm bound; set on half the null seeds and measured on "
              "the other half (held out); and the changes of rule caught. The check uses the "
              "allowance that catches the most among those whose held-out bound is within 1 %, "
              "the smallest in-sample bound among ties "
              "(`raddqn.study.power.paired_options`): chosen on this panel, so the power above "
              f"is in sample for this one choice of {len(o)}.", "",
              "| runs_max | episodes | false alarms at most | held out: episodes | held out: "
              "early runs | held out: false alarms at most | caught | unperturbed | chosen |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in o.to_dict("records"):
        lines.append(f"| {r['runs_max']} | {r['episodes']} | "
                     f"{r['false alarms at most']:.3%} | {r['held-out: episodes']} | "
                     f"{r['held-out: early']} of {r['held-out: runs']} | "
                     f"{r['held-out: false alarms at most']:.3%} | {r['caught']} of {r['of']} | "
                     f"{'passes' if r['unperturbed passes'] else 'FAILS'} | "
                     f"{'yes' if r['chosen'] else ''} |")
    m = s["metric_sets"]
    lines += ["", "## Which numbers give the unpaired fallback its power", "",
              "Each metric set calibrated the same way (reference, thresholds and false alarms "
              "on the same three sets of seeds) and judged on the same panel grids; the check "
              "uses the set that caught the most and, among ties, the larger, whose exact mode "
              "also sees Algorithm 2's target updates (`raddqn.study.check.METRICS`).", "",
              "| metrics | numbers | z | q_max | false alarms | caught | unperturbed |",
              "|---|---|---|---|---|---|---|"]
    for r in m.itertuples(index=False):
        lines.append(f"| {r.metrics} | {r.numbers} | {r.z:.3f} | {r.q_max:.3f} | "
                     f"{r[4]} of {r[5]} | {r.caught} of {r.of} | "
                     f"{'passes' if r[8] else 'FAILS'} |")
    return "\n".join(lines) + "\n"
