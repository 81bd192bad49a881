"""The CI check's paired test: the check's runs against the reference machine's runs of the
same seeds, episode by episode (the statistical mode of :mod:`raddqn.study.check`, where
there is no exact reference).

Why it has power. A run's random streams come from its seed alone (torch's generator: the
initial weights, every exploration draw, the minibatch keys, the observation noise), so on any
machine a run of the same configuration and seed makes the same moves as the reference's until
a near tie of Q values falls the other way under other rounding: measured with the reference
step against the fused one (other kernels, other sums), 4 of 360 runs part by episode 9, 66 by
episode 27 (median first difference: episode 46; ``power.md``). A change of rule or
hyperparameter shows sooner, or in many runs at once: a learning rate 20 % off, another
discount, reward, observation noise, replay size or minibatch within the first 1-11 episodes;
the slow-update factor, the sync period or the compounded S_f in about half the runs by
episode 27; the exploration floor changes the logged epsilon, which is the same on every
machine.

Per run (:func:`paired_runs`): ``streams`` (its first episode equals the reference's: the
random streams agree), ``diverge`` (the first episode where a count, the outcome, the return
or the discounted return differs; the reference's episode count + 1 when none does),
``loss_rel`` (the largest relative difference of the mean loss over the episodes before
``diverge``) and ``epsilon`` (the epsilon of every episode equals the reference's). The grid
fails (:func:`judge`) when an epsilon differs, a run's ``loss_rel`` exceeds ``loss_rel_max``,
or, in a window of ``windows``, more than its ``runs_max`` runs diverge at or before its
``episode`` (an early window that allows few runs, a later one that allows many); the limits
are set by ``raddqn check-power`` from null runs that change only the rounding
(:func:`calibrate`), with the false-alarm rate's confidence bound, the windows sharing it.
Where the streams do not agree (another torch whose generator draws otherwise), the pairing
means nothing and the check falls back to its unpaired numbers
(:func:`raddqn.study.check.check_statistical`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from ..files import atomic_write

__all__ = ["EXACT_COLUMNS", "RUN_KEYS", "paired_runs", "judge", "calibrate", "latest_episode",
           "window_bound", "load_limits", "write_limits", "false_alarm_bound", "binomial_upper"]

RUN_KEYS = ["case", "exploration", "sync", "seed"]
#: the episode columns that agree exactly while two runs make the same moves
EXACT_COLUMNS = ("steps", "win", "n_random", "n_model", "n_converted", "sync_fast",
                 "sync_slow", "sync_regular", "return", "discounted_return")
LOSS = "mean_loss"
#: the false-alarm rate the limits are set for (a one-sided 95 % upper bound)
TARGET_FALSE_ALARMS = 0.01
CONFIDENCE = 0.95


def _same(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row: every column equal (both NaN counts as equal)."""
    return ((a == b) | (np.isnan(a) & np.isnan(b))).all(axis=1)


def paired_runs(now: pd.DataFrame, ref: pd.DataFrame) -> pd.DataFrame:
    """One row per run of ``now`` (episode tables as the summary writes them) with a run of
    the same case, variant and seed in ``ref``: ``streams``, ``diverge``, ``loss_rel``,
    ``epsilon`` (see the module text), and ``episodes`` compared."""
    rows = []
    refs = {k: g.sort_values("episode") for k, g in ref.groupby(RUN_KEYS, sort=False)}
    for key, g in now.groupby(RUN_KEYS, sort=True):
        r = refs.get(key)
        if r is None:
            continue
        g = g.sort_values("episode")
        n = min(len(g), len(r))
        a = g[list(EXACT_COLUMNS)].to_numpy(dtype=float)[:n]
        b = r[list(EXACT_COLUMNS)].to_numpy(dtype=float)[:n]
        same = _same(a, b)
        bad = np.flatnonzero(~same)
        diverge = int(bad[0]) + 1 if len(bad) else n + 1
        la = g[LOSS].to_numpy(dtype=float)[:diverge - 1]
        lb = r[LOSS].to_numpy(dtype=float)[:diverge - 1]
        ok = np.isfinite(la) & np.isfinite(lb) & (lb != 0)
        loss_rel = float(np.max(np.abs(la[ok] - lb[ok]) / np.abs(lb[ok]))) if ok.any() else 0.0
        ea, eb = g["epsilon"].to_numpy(dtype=float)[:n], r["epsilon"].to_numpy(dtype=float)[:n]
        rows.append({**dict(zip(RUN_KEYS, key, strict=True)), "episodes": n,
                     "streams": bool(n and same[0]), "diverge": diverge, "loss_rel": loss_rel,
                     "epsilon": bool(len(g) == len(r) and np.array_equal(ea, eb))})
    return pd.DataFrame(rows, columns=[*RUN_KEYS, "episodes", "streams", "diverge", "loss_rel",
                                       "epsilon"])


def judge(per_run: pd.DataFrame, limits: dict) -> tuple[bool, list[str]]:
    """Whether the grid passes the paired test, and one line per rule (its value, limit and
    outcome): the epsilon, the loss, and one line per window of ``limits["windows"]``."""
    eps_bad = int((~per_run["epsilon"]).sum())
    loss_bad = int((per_run["loss_rel"] > limits["loss_rel_max"]).sum())
    rules = [
        (eps_bad == 0, f"epsilon of every episode as the reference's: {eps_bad} of "
                       f"{len(per_run)} runs differ (none may)"),
        (loss_bad == 0, f"loss while the moves agree within {limits['loss_rel_max']:.1e} "
                        f"relative: largest {per_run['loss_rel'].max():.2e}, {loss_bad} runs "
                        "over (none may)"),
    ]
    for w in limits["windows"]:
        early = int((per_run["diverge"] <= w["episode"]).sum())
        rules.append((early <= w["runs_max"],
                      f"runs whose moves leave the reference's by episode {w['episode']}: "
                      f"{early} of {len(per_run)} (at most {w['runs_max']})"))
    return all(ok for ok, _ in rules), [f"{'pass' if ok else 'FAIL'}: {t}" for ok, t in rules]


def binomial_upper(k: int, n: int, confidence: float = CONFIDENCE) -> float:
    """The exact one-sided upper confidence bound of a rate with ``k`` events in ``n``
    independent trials (Clopper-Pearson, by scipy's beta quantile)."""
    if n == 0 or k >= n:
        return 1.0
    return float(stats.beta.ppf(confidence, k + 1, n - k))


def false_alarm_bound(p_run: float, runs: int, runs_max: int) -> float:
    """The chance that more than ``runs_max`` of ``runs`` independent runs diverge early when
    each does with probability ``p_run`` (the binomial tail, scipy's)."""
    return float(stats.binom.sf(runs_max, runs, p_run))


def latest_episode(null: pd.DataFrame, runs: int, episodes: int, runs_max: int,
                   target: float) -> int:
    """The latest episode E (0 where none: a window that cannot fire) such that, with each
    run diverging by E at the upper confidence bound of the ``null`` runs' rate, a grid of
    ``runs`` runs has more than ``runs_max`` of them with probability at most ``target``."""
    best = 0
    for e in range(1, episodes + 1):
        if _window_alarm(null, runs, e, runs_max) > target:
            break
        best = e
    return best


def window_bound(null: pd.DataFrame, runs: int, windows) -> float:
    """The false-alarm bound of ``windows`` measured on ``null`` runs: the sum over windows
    (Bonferroni) of the chance that more than its ``runs_max`` of ``runs`` runs diverge by its
    episode, each at the upper confidence bound of the null runs' rate."""
    return sum(_window_alarm(null, runs, w["episode"], w["runs_max"]) for w in windows)


def _window_alarm(null: pd.DataFrame, runs: int, episode: int, runs_max: int) -> float:
    if episode < 1:  # no run diverges before its first episode: the window cannot fire
        return 0.0
    k = int((null["diverge"] <= episode).sum())
    return false_alarm_bound(binomial_upper(k, len(null)), runs, runs_max)


def calibrate(null: pd.DataFrame, runs: int, episodes: int, runs_max=(2,),
              target: float = TARGET_FALSE_ALARMS, loss_factor: float = 100.0,
              loss_floor: float = 1e-6) -> dict:
    """The limits from ``null`` runs (:func:`paired_runs` of runs that change only the
    rounding, against the reference's): ``loss_rel_max`` is ``loss_factor`` times their
    largest ``loss_rel`` (at least ``loss_floor``); one window per allowance of ``runs_max``
    (an int or a tuple), each with its episode set by :func:`latest_episode` for an equal share
    of ``target`` (so that the windows together alarm at most ``target``: a union bound).
    Also returns what the limits rest on."""
    n = len(null)
    if n == 0:
        raise ValueError("calibrate: no null runs")
    if not bool(null["epsilon"].all()):
        raise ValueError("calibrate: a null run's epsilon differs from the reference's (the "
                         "null runs must change the rounding only)")
    allow = (runs_max,) if isinstance(runs_max, int) else tuple(runs_max)
    windows = []
    for m in allow:
        e = latest_episode(null, runs, episodes, m, target / len(allow))
        k = int((null["diverge"] <= e).sum())
        windows.append({"episode": e, "runs_max": int(m), "null_early": k,
                        "null_rate_upper": binomial_upper(k, n),
                        "false_alarm_upper": _window_alarm(null, runs, e, m)})
    did = null.loc[null["diverge"] <= null["episodes"], "diverge"]
    return {"loss_rel_max": max(loss_floor, loss_factor * float(null["loss_rel"].max())),
            "windows": windows, "null_runs": n,
            "false_alarm_upper": sum(w["false_alarm_upper"] for w in windows),
            "null_loss_rel_max": float(null["loss_rel"].max()),
            "null_never_diverge": int((null["diverge"] > null["episodes"]).sum()),
            "null_diverge_median": (float(did.median()) if len(did) else None)}


def load_limits(path) -> dict:
    """The paired test's limits (``quick-paired.json``); ValueError with one line if bad."""
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a JSON file of the paired test's limits ({e})") from None
    def whole(v) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and v >= 0

    if not isinstance(d, dict) or not isinstance(d.get("loss_rel_max"), int | float):
        raise ValueError(f"{path}: needs the number loss_rel_max")
    w = d.get("windows")
    if (not isinstance(w, list) or not w or not all(
            isinstance(x, dict) and whole(x.get("episode")) and whole(x.get("runs_max"))
            for x in w)):
        raise ValueError(f"{path}: windows must be a list of {{episode, runs_max}} (whole "
                         "numbers), at least one")
    return d


def write_limits(path, limits: dict) -> None:
    text = json.dumps(limits, indent=1) + "\n"
    atomic_write(Path(path), lambda t: Path(t).write_text(text, encoding="utf-8"))
