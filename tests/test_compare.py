"""The paper comparison's verdict rules, each on synthetic results where its verdict flips."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from raddqn.agent.hyper import VARIANTS, variant_label
from raddqn.study.compare import (
    beats_vanilla,
    claims,
    compare_cells,
    episodes_to_target,
    faster_to_target,
    improvised_early_effect,
    judged_claims,
    paper_comparison,
    paper_in_ci,
    paths_change,
    tied_paths_found,
    vanilla_fails,
    verdict,
)
from raddqn.study.stability import SeedResamples, seeds_label, shown_verdict
from raddqn.study.tables import best_variants, fmt, table2, to_markdown

DIAG = [[i, 9 - i] for i in range(10)]


def _row(mean, lo=None, hi=None, dnc=False, case="case1", v=("vanilla", "vanilla")):
    return pd.Series({"case": case, "exploration": v[0], "sync": v[1], "mean": mean,
                      "ci_low": mean - 0.01 if lo is None else lo,
                      "ci_high": mean + 0.01 if hi is None else hi, "dnc": dnc})


def _table(cells: dict, case="case1") -> pd.DataFrame:
    """Table II rows of one case: cells[variant] = (mean, half-width, dnc)."""
    return pd.DataFrame([_row(m, m - w, m + w, d, case, v) for v, (m, w, d) in cells.items()])


def _runs(case="case1", seeds=3, **columns) -> pd.DataFrame:
    """Synthetic run summaries: columns[name] = {variant: value or list over seeds}."""
    rows = []
    for v in VARIANTS:
        for i in range(seeds):
            r = {"case": case, "exploration": v[0], "sync": v[1], "seed": i, "dnc": False,
                 "greedy_won": True, "greedy_path": json.dumps(DIAG), "greedy_frechet": 0.0,
                 "moving_sd_late": 0.1, "mean_reward_per_step": 0.0}
            for name, by in columns.items():
                x = by.get(v, 0.0) if isinstance(by, dict) else by
                r[name] = x[i] if isinstance(x, list) else x
            rows.append(r)
    return pd.DataFrame(rows)


def test_verdict_counts():
    assert [verdict(2, 2), verdict(1, 2), verdict(0, 2), verdict(0, 0)] == [
        "holds", "partly", "does not hold", "not testable"]


def test_paper_value_inside_or_outside_our_interval():
    q = pd.Series({"paper": 0.14, "paper_dnc": False})
    assert paper_in_ci(q, _row(0.05, 0.04, 0.06)) is False  # Case V exp_r & S_v, as measured
    assert paper_in_ci(q, _row(0.12, 0.10, 0.15)) is True
    assert paper_in_ci(q, _row(0.12, dnc=True)) is None
    assert paper_in_ci(pd.Series({"paper": math.nan, "paper_dnc": True}), _row(0.1)) is None


def test_overlapping_intervals_tie_and_dnc_is_no_comparison():
    assert compare_cells(_row(0.30, 0.25, 0.35), _row(0.10, 0.05, 0.15)) == "higher"
    assert compare_cells(_row(0.30, 0.25, 0.35), _row(0.28, 0.20, 0.26)) == "tie"
    assert compare_cells(_row(0.10, 0.05, 0.15), _row(0.30, 0.25, 0.35)) == "lower"
    assert compare_cells(_row(0.90, dnc=True), _row(0.1)) == "dnc"


def test_tied_best_variants_are_all_best_and_all_bold():
    cells = {v: (0.1 * k, 0.01, False) for k, v in enumerate(VARIANTS)}
    t = _table(cells)
    assert best_variants(t) == [VARIANTS[-1]]
    cells[VARIANTS[-2]] = (0.498, 0.01, False)  # 0.5 and 0.498: intervals overlap, a tie
    t = _table(cells)
    assert best_variants(t) == [VARIANTS[-2], VARIANTS[-1]]
    t = t.assign(iqm=t["mean"], n_seeds=5)
    row = next(ln for ln in to_markdown(t, "T", "m", 0.95, "rule").splitlines()
               if ln.startswith("| Case I"))
    assert row.count("**") == 4  # two bold cells
    cells[VARIANTS[-1]] = (0.9, 0.01, True)  # a DNC best is no best
    assert best_variants(_table(cells)) == [VARIANTS[-2]]
    assert best_variants(_table({v: (0.1, 0.01, True) for v in VARIANTS})) == []


def test_no_negative_zero():
    assert fmt(-0.004) == "0.00" and fmt(-0.3) == "-0.30" and fmt(0.001, 3) == "0.001"
    assert fmt(math.nan) == "n/a" and fmt(None) == "n/a"


def test_raddqn_beats_vanilla_counts_numeric_cells_only():
    cells = {v: (0.0, 0.02, False) for v in VARIANTS}
    for v in VARIANTS[2:]:
        cells[v] = (0.5, 0.02, False)
    t = _table(cells)
    b = beats_vanilla(t)
    assert (b["higher"], b["tie"], b["lower"], b["dnc"]) == (4, 0, 0, 0)
    assert claims(_runs(), t, {})[2][1] == "holds"
    # a DNC RadDQN cell with a high mean is not a win: it is counted apart
    cells[("restricted", "vanilla")] = (0.9, 0.02, True)
    b = beats_vanilla(_table(cells))
    assert (b["higher"], b["dnc"]) == (3, 1)
    assert claims(_runs(), _table(cells), {})[2][1] == "holds"
    assert "1 comparisons with a DNC cell not counted" in claims(_runs(), _table(cells), {})[2][2]
    # an overlapping interval is a tie, not a win
    cells[("partial", "vanilla")] = (0.01, 0.02, False)
    b = beats_vanilla(_table(cells))
    assert (b["higher"], b["tie"]) == (2, 1)
    assert claims(_runs(), _table(cells), {})[2][1] == "partly"


def test_episodes_to_a_fixed_target():
    assert episodes_to_target([0, 0, 1, 1], 0.5, 1) == 3
    assert episodes_to_target([0, 0, 0], 0.5, 1) == math.inf
    rows = []
    for e, s in VARIANTS:
        early = 10 if e == "vanilla" else 2  # the episode from which the run is at 1
        for seed in range(2):
            for ep in range(1, 21):
                rows.append({"case": "case1", "exploration": e, "sync": s, "seed": seed,
                             "episode": ep, "return_per_step": float(ep >= early)})
    episodes = pd.DataFrame(rows)
    f = faster_to_target(episodes, "case1", 0.5, 1)
    assert f["faster"] and f["raddqn"]["median"] == 2 and f["vanilla"]["median"] == 10
    slow = episodes.assign(exploration=episodes["exploration"].map(
        {"vanilla": "restricted", "restricted": "vanilla", "partial": "partial"}))
    assert not faster_to_target(slow, "case1", 0.5, 1)["faster"]
    assert not faster_to_target(episodes, "case1", 2.0, 1)["faster"]  # nobody reaches it


def _early(effects: dict, noise=0.01):
    """early_reward_per_step per case: improvised = vanilla + effects[case], three seeds."""
    out = []
    for case, d in effects.items():
        early = {v: [0.1 + (d if v[1] == "improvised" else 0.0) + noise * k for k in range(3)]
                 for v in VARIANTS}
        out.append(_runs(case, early_reward_per_step=early))
    return pd.concat(out, ignore_index=True)


def test_improvised_early_rise_needs_an_interval_that_excludes_zero():
    d, lo, hi = improvised_early_effect(_early({"case2": 0.2}), "case2", resamples=500)
    assert d == pytest.approx(0.2) and lo > 0
    d, lo, hi = improvised_early_effect(_early({"case2": 0.0}), "case2", resamples=500)
    assert lo <= 0 <= hi
    claim = "Improvised sync gives a steeper early rise in Cases II and III, the opposite in Case V"

    def judged(effects):
        runs = _early(effects)
        t = table2(runs, "mean_reward_per_step", list(effects), resamples=200)
        return dict((c, v) for c, v, _ in claims(runs, t, {}, resamples=500))[claim]

    assert judged({"case2": 0.2, "case3": 0.2, "case5": -0.2}) == "holds"
    assert judged({"case2": 0.2, "case3": 0.2, "case5": 0.2}) == "partly"
    assert judged({"case2": 0.0, "case3": -0.2, "case5": 0.0}) == "does not hold"


def test_vanilla_fails_only_below_the_best_raddqn_cell():
    cells = {v: (1.0, 0.05, False) for v in VARIANTS}
    cells[("vanilla", "vanilla")] = cells[("vanilla", "improvised")] = (0.5, 0.05, False)
    assert vanilla_fails(_table(cells))[0] is True
    cells[("vanilla", "improvised")] = (0.97, 0.05, False)  # overlaps the best: a tie
    assert vanilla_fails(_table(cells))[0] is False
    cells[("vanilla", "improvised")] = (0.2, 0.05, True)  # DNC counts as failing to converge
    assert vanilla_fails(_table(cells))[0] is True
    rad_dnc = {v: (1.0, 0.05, v[0] != "vanilla") for v in VARIANTS}
    assert vanilla_fails(_table(rad_dnc))[0] is None


def test_the_vanilla_claim_on_greedy_returns():
    claim = "Vanilla DQN fails to converge to the best possible path at the end of training"
    greedy = {v: [1.0, 1.01, 0.99] for v in VARIANTS}
    greedy[("vanilla", "vanilla")] = greedy[("vanilla", "improvised")] = [0.2, 0.21, 0.19]
    runs = _runs(greedy_discounted_return=greedy)
    t = table2(runs, "mean_reward_per_step", ["case1"], resamples=200)
    assert dict((c, v) for c, v, _ in claims(runs, t, {}))[claim] == "holds"
    greedy[("vanilla", "improvised")] = [1.0, 1.02, 0.98]
    runs = _runs(greedy_discounted_return=greedy)
    assert dict((c, v) for c, v, _ in claims(runs, t, {}))[claim] == "does not hold"


def test_case_v_paths_found_among_raddqn_runs_only():
    a = [[0, 9], [1, 9], [2, 9]]
    b = [[0, 9], [0, 8], [0, 7]]
    rad = pd.DataFrame({"greedy_path": [json.dumps(a), json.dumps(a)],
                        "late_near_path1": [0.6, 0.4], "late_near_path2": [0.1, 0.3]})
    k, shares = tied_paths_found(rad, [a, b])
    assert k == 1 and shares == pytest.approx([0.5, 0.2])
    rad.loc[1, "greedy_path"] = json.dumps(b)
    assert tied_paths_found(rad, [a, b])[0] == 2


def test_strength_changes_the_path_only_beyond_one_cell():
    p = [[i, 9 - i] for i in range(10)]
    shifted = [[x + 1, y] for x, y in p]  # one cell to the right: Fréchet distance 1
    far = [[x, y - 3] for x, y in p]
    assert paths_change({"v1": p, "v2": shifted})[:2] == (0, 1)
    assert paths_change({"v1": p, "v2": far})[:2] == (1, 1)
    assert paths_change({"v1": p, "v2": far, "v3": None})[:2] == (1, 3)


def test_the_document_counts_the_paper_inside_our_interval_and_names_screened_layouts():
    runs = _runs("case3", mean_reward_per_step={v: [0.1 * k - 0.01, 0.1 * k, 0.1 * k + 0.01]
                                               for k, v in enumerate(VARIANTS)})
    t = table2(runs, "mean_reward_per_step", ["case3"], resamples=200)
    paper = pd.DataFrame({"case": "case3", "exploration": [e for e, _ in VARIANTS],
                          "sync": [s for _, s in VARIANTS],
                          "value": ["0.00", "0.10", "0.20", "0.50", "0.45", "0.50"]})
    paper["paper_dnc"] = False
    paper["paper"] = paper["value"].astype(float)
    text = paper_comparison(runs, t, paper, {}, 0.95, resamples=200)
    assert "Paper inside our 95% interval in 4 of 6 numeric cells" in text
    assert "Chosen to agree" not in text
    text = paper_comparison(runs, t, paper, {}, 0.95, screened=["case3"], resamples=200)
    assert "Chosen to agree" in text and "### Case III (layout chosen by a training screen)" in text
    assert f"ours {variant_label(VARIANTS[-1])} (agree)" in text
    assert np.isfinite(t["mean"]).all()


def _claim(runs, t, gts, name):
    return dict((c, v) for c, v, _ in claims(runs, t, gts, resamples=200))[name]


def test_case_i_diagonal_and_case_ii_right_side_need_a_majority():
    gt2 = {"case2": {"grid_size": 10, "dijkstra": {"path": [[x, 9] for x in range(10)]
                                                   + [[9, y] for y in range(8, -1, -1)]}}}
    right = json.dumps([[x, 9] for x in range(10)] + [[9, y] for y in range(8, -1, -1)])
    for name, case, good, bad, gts in (
            ("Case I's path follows the S-E diagonal", "case1", 0.0, 3.0, {}),
            ("Case II avoids the diagonal and goes round the right side", "case2", right,
             json.dumps(DIAG), gt2)):
        col = "greedy_frechet" if case == "case1" else "greedy_path"
        runs = _runs(case, **{col: good})
        t = table2(runs, "mean_reward_per_step", [case], resamples=200)
        assert _claim(runs, t, gts, name) == "holds"
        runs = _runs(case, **{col: bad})
        assert _claim(runs, t, gts, name) == "does not hold"


def test_case_iv_needs_restricted_dnc_and_partial_converged():
    name = "Restricted exploration does not converge in Case IV, partially restricted does"
    cells = {v: (0.1, 0.01, v[0] == "restricted") for v in VARIANTS}
    assert _claim(_runs("case4"), _table(cells, "case4"), {}, name) == "holds"
    cells = {v: (0.1, 0.01, v[0] == "partial") for v in VARIANTS}  # the other way round
    assert _claim(_runs("case4"), _table(cells, "case4"), {}, name) == "does not hold"


def test_seed_insensitivity_needs_a_small_spread_over_seeds():
    name = "Training is insensitive to the seed in Case I"
    steady = _runs(mean_reward_per_step={v: [0.50, 0.51, 0.49] for v in VARIANTS})
    t = table2(steady, "mean_reward_per_step", ["case1"], resamples=200)
    assert _claim(steady, t, {}, name) == "holds"
    spread = _runs(mean_reward_per_step={v: [0.1, 0.5, 0.9] for v in VARIANTS})
    assert _claim(spread, t, {}, name) == "does not hold"


def test_lower_moving_variance_flips_the_convergence_claim():
    name = ("RadDQN's reward curves converge faster and with lower moving variance than "
            "vanilla DQN")
    sd = {v: (0.3 if v[0] == "vanilla" else 0.1) for v in VARIANTS}
    runs = _runs(moving_sd_late=sd)
    t = table2(runs, "mean_reward_per_step", ["case1"], resamples=200)
    assert _claim(runs, t, {}, name) == "holds"
    runs = _runs(moving_sd_late={v: 0.4 - x for v, x in sd.items()})
    assert _claim(runs, t, {}, name) == "does not hold"


# ------------------------------------------------------------------- stability of verdicts --
def _judged(runs, name, gts=None, resamples=300, **kw):
    """The claim's row of judged_claims on synthetic runs (Table II of the runs' cases)."""
    cases = list(dict.fromkeys(runs["case"]))
    rows = judged_claims(runs, cases, gts or {}, stability_resamples=resamples, resamples=1000,
                         decide=kw.pop("decide", False), **kw)
    return next(r for r in rows if r["claim"] == name)


def _stable(r, verdict):
    assert r["verdict"] == verdict and r["shown"] == verdict and r["share"] >= 0.9, r


def _unstable(r, verdict, seeds="5"):
    assert r["verdict"] == verdict and r["share"] < 0.9, r
    assert r["shown"] == f"inconclusive with {seeds} seeds", r


def _rad(by_cell: dict, default):
    """Per-variant values over 5 seeds: the RadDQN cells from by_cell (in order), vanilla's
    default."""
    rad = [v for v in VARIANTS if v[0] in ("restricted", "partial")]
    out = {v: default for v in VARIANTS}
    out.update(dict(zip(rad, by_cell, strict=True)))
    return out


def test_shown_verdict_flips_at_the_stability_level():
    assert shown_verdict("holds", 0.9, "5") == "holds"
    assert shown_verdict("holds", 0.899, "5") == "inconclusive with 5 seeds"
    assert shown_verdict("partly", 0.5, "5-15", level=0.4) == "partly"
    assert shown_verdict("not testable", 0.0, "5") == "not testable"
    assert seeds_label([5, 5, 5]) == "5" and seeds_label([5, 15, 10]) == "5-15"


def test_seed_resamples_are_deterministic_per_cell_and_keep_fixed_cells():
    runs = _runs(seeds=5, mean_reward_per_step={v: [0.1 * k for k in range(5)] for v in VARIANTS})
    a, b = SeedResamples(runs, 50, 7), SeedResamples(runs, 50, 7)
    key = ("case1", "partial", "vanilla")
    assert (a.positions[key] == b.positions[key]).all() and a.positions[key].shape == (50, 5)
    cell = set(np.flatnonzero((runs["exploration"] == "partial") & (runs["sync"] == "vanilla")))
    assert set(a.positions[key].ravel()) <= cell  # a cell's seeds stay in their cell
    assert len(a.runs(3)) == len(runs)
    wide = SeedResamples(runs, 10, 7, size={"case1": 12})
    assert wide.values(key, "mean_reward_per_step").shape == (10, 12)
    two = pd.concat([runs, runs.assign(case="case2")], ignore_index=True)
    fixed = SeedResamples(two, 10, 7, only={"case2"})
    assert (fixed.positions[key] == np.flatnonzero((two["case"] == "case1")
                                                   & (two["exploration"] == "partial")
                                                   & (two["sync"] == "vanilla"))).all()


def test_stability_of_the_case_i_diagonal():
    name = "Case I's path follows the S-E diagonal"
    _stable(_judged(_runs(seeds=5, greedy_frechet=0.0), name), "holds")
    near = [0.0, 0.0, 0.0, 3.0, 3.0]  # 11 of the 20 RadDQN paths: a bare majority
    runs = _runs(seeds=5, greedy_frechet=_rad([near, near, near, [0.0, 0.0, 3, 3, 3]], 3.0))
    _unstable(_judged(runs, name), "holds")


def test_stability_of_the_case_ii_right_side():
    name = "Case II avoids the diagonal and goes round the right side"
    route = [[x, 9] for x in range(10)] + [[9, y] for y in range(8, -1, -1)]
    gt2 = {"case2": {"grid_size": 10, "dijkstra": {"path": route}}}
    right, diag = json.dumps(route), json.dumps(DIAG)
    _stable(_judged(_runs("case2", 5, greedy_path=right), name, gt2), "holds")
    mixed = [right, right, right, diag, diag]
    runs = _runs("case2", 5, greedy_path=_rad([mixed, mixed, mixed, [right, right, diag, diag,
                                                                       diag]], diag))
    _unstable(_judged(runs, name, gt2), "holds")


def test_stability_of_raddqn_beating_vanilla():
    name = "Restricted and partially restricted exploration beat vanilla in every case"
    far = [0.5, 0.51, 0.52, 0.53, 0.54]
    steady = _runs(seeds=5, mean_reward_per_step=_rad([far] * 4, [0.0, 0.01, 0.02, 0.03, 0.04]))
    _stable(_judged(steady, name), "holds")
    # one RadDQN cell's interval clears the vanilla cell's (zero-width at 0) only just
    edge = [0.02, 0.3, 0.5, 0.7, 0.98]
    runs = _runs(seeds=5, mean_reward_per_step=_rad([edge, far, far, far], [0.0] * 5))
    _unstable(_judged(runs, name), "holds")


def test_stability_of_case_iv_dnc():
    name = "Restricted exploration does not converge in Case IV, partially restricted does"
    dnc = {v: v[0] == "restricted" for v in VARIANTS}
    _stable(_judged(_runs("case4", 5, dnc=dnc), name), "holds")
    three = [True, True, True, False, False]  # 3 of 5: DNC, by one seed
    dnc = {v: three if v[0] == "restricted" else False for v in VARIANTS}
    _unstable(_judged(_runs("case4", 5, dnc=dnc), name), "holds")


def test_stability_of_case_v_finding_both_paths():
    name = "In Case V the trained agent finds both optimal paths"
    a, b = [[0, 9], [1, 9], [2, 9]], [[0, 9], [0, 8], [0, 7]]
    gt5 = {"case5": {"dijkstra": {"paths": [a, b], "path": a}}}
    ja, jb = json.dumps(a), json.dumps(b)
    both = _runs("case5", 5, greedy_path=_rad([[ja, jb, ja, jb, ja]] * 4, ja))
    _stable(_judged(both, name, gt5), "holds")
    once = _runs("case5", 5, greedy_path=_rad([[jb, ja, ja, ja, ja]] + [[ja] * 5] * 3, ja))
    _unstable(_judged(once, name, gt5), "holds")  # one run of 20 found path b


def test_stability_of_the_strength_variations():
    name = "The V1-V3 paths change with source strength"
    far = json.dumps([[x, y - 3] for x, y in DIAG])
    diag = json.dumps(DIAG)
    same = pd.concat([_runs("v1", 5, greedy_path=diag), _runs("v2", 5, greedy_path=far)],
                     ignore_index=True)
    _stable(_judged(same, name), "holds")
    split = [far, far, far, diag, diag]  # v2's most frequent path: 11 of 20 far
    runs = pd.concat([_runs("v1", 5, greedy_path=diag),
                      _runs("v2", 5, greedy_path=_rad([split, split, split,
                                                       [far, far, diag, diag, diag]], diag))],
                     ignore_index=True)
    _unstable(_judged(runs, name), "holds")


def test_stability_of_seed_insensitivity():
    name = "Training is insensitive to the seed in Case I"
    steady = _runs(seeds=5, mean_reward_per_step={v: [0.50, 0.51, 0.49, 0.50, 0.50]
                                                  for v in VARIANTS})
    _stable(_judged(steady, name), "holds")
    edge = [0.45, 0.5, 0.5, 0.5, 0.57]  # coefficient of variation 0.086, just below 0.1
    runs = _runs(seeds=5, mean_reward_per_step={v: edge for v in VARIANTS})
    _unstable(_judged(runs, name), "holds")


def test_stability_of_the_lower_moving_variance():
    name = ("RadDQN's reward curves converge faster and with lower moving variance than "
            "vanilla DQN")
    sd = {v: (0.3 if v[0] == "vanilla" else 0.1) for v in VARIANTS}
    _stable(_judged(_runs(seeds=5, moving_sd_late=sd), name), "holds")
    rad, van = [0.1, 0.2, 0.3, 0.4, 0.5], [0.12, 0.22, 0.32, 0.42, 0.52]  # medians 0.30, 0.32
    runs = _runs(seeds=5, moving_sd_late={v: van if v[0] == "vanilla" else rad
                                          for v in VARIANTS})
    _unstable(_judged(runs, name), "holds")


def _early5(effects: dict, spread=0.05):
    """early_reward_per_step per case over 5 seeds: improvised = vanilla + effects[case]."""
    noise = [-2, -1, 0, 1, 2]
    return pd.concat([_runs(case, 5, early_reward_per_step={
        v: [0.1 + (d if v[1] == "improvised" else 0.0) + spread * k for k in noise]
        for v in VARIANTS}) for case, d in effects.items()], ignore_index=True)


IMPROVISED = "Improvised sync gives a steeper early rise in Cases II and III, the opposite in Case V"


def test_stability_of_the_improvised_early_rise_and_the_seeds_that_decide_it():
    _stable(_judged(_early5({"case2": 0.5, "case3": 0.5, "case5": -0.5}), IMPROVISED), "holds")
    runs = _early5({"case2": 0.07, "case3": 0.5, "case5": -0.5})  # Case II's just excludes 0
    r = _judged(runs, IMPROVISED, decide=True)
    _unstable(r, "holds")
    dec = r["decide"]
    assert dec["cases"] == ["case2"] and dec["seeds"] >= 10 and dec["share"] >= 0.9
    assert dec["verdict"] == "holds" and dec["runs"] == 6 * (dec["seeds"] - 5)


def test_stability_of_vanilla_failing():
    name = "Vanilla DQN fails to converge to the best possible path at the end of training"
    low = [0.2, 0.21, 0.19, 0.2, 0.2]
    greedy = {v: [1.0] * 5 if v[0] != "vanilla" else low for v in VARIANTS}
    _stable(_judged(_runs(seeds=5, greedy_discounted_return=greedy), name), "holds")
    # vanilla S_improv's interval ends just below the best RadDQN cell's (zero-width at 1)
    greedy[("vanilla", "improvised")] = [0.55, 0.7, 0.8, 0.9, 0.96]
    _unstable(_judged(_runs(seeds=5, greedy_discounted_return=greedy), name), "holds")


def test_an_even_split_is_never_decided():
    name = "Case I's path follows the S-E diagonal"
    half = [0.0, 0.0, 3.0, 3.0, 0.0]
    runs = _runs(seeds=5, greedy_frechet=_rad([half, half, [0.0, 3, 3, 3, 0.0],
                                                [3.0, 3, 3, 0.0, 0.0]], 3.0))  # 10 of 20
    r = _judged(runs, name, decide=True)
    _unstable(r, "partly")
    assert r["decide"]["seeds"] is None and r["decide"]["cases"] == ["case1"]


def test_the_document_prints_inconclusive_verdicts_with_their_stability():
    runs = _early5({"case2": 0.07, "case3": 0.5, "case5": -0.5})
    t = table2(runs, "mean_reward_per_step", ["case2", "case3", "case5"], resamples=200)
    paper = pd.DataFrame({"case": "case2", "exploration": [e for e, _ in VARIANTS],
                          "sync": [s for _, s in VARIANTS], "value": "0.1", "paper": 0.1,
                          "paper_dnc": False})
    text = paper_comparison(runs, t, paper, {}, 0.95, resamples=1000, stability_resamples=200)
    row = next(ln for ln in text.splitlines() if ln.startswith(f"| {IMPROVISED} |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "**inconclusive with 5 seeds**"
    assert "of 200 resamples agree" in cells[2] and "seeds per cell of Case II" in cells[2]
    assert cells[3].startswith("on all seeds: holds; ")
    assert "| Case I's path follows the S-E diagonal | **not testable** | n/a | " in text
    # every reward per step 0: every comparison ties, in every resample
    assert ("| Restricted and partially restricted exploration beat vanilla in every case | "
            "**does not hold** | 100% of 200 resamples agree | Table II") in text


def test_the_ground_truths_timings_judge_the_introductions_claim_in_its_own_row():
    from raddqn.study.scaling import CLAIM

    runs = _runs("case3", mean_reward_per_step={v: [0.1 * k - 0.01, 0.1 * k, 0.1 * k + 0.01]
                                               for k, v in enumerate(VARIANTS)})
    t = table2(runs, "mean_reward_per_step", ["case3"], resamples=200)
    paper = pd.DataFrame({"case": "case3", "exploration": [e for e, _ in VARIANTS],
                          "sync": [s for _, s in VARIANTS], "value": "0.10",
                          "paper_dnc": False, "paper": 0.1})

    def timings(seconds_of):
        return pd.DataFrame([{"part": "dijkstra", "n": n, "grid_points": n * n,
                              "seconds": seconds_of(n * n), "machine": "a test machine"}
                             for n in (10, 16, 24, 32, 48, 64)])

    def row(text):
        return [ln for ln in text.splitlines() if ln.startswith(f"| {CLAIM} |")]

    assert row(paper_comparison(runs, t, paper, {}, 0.95, resamples=200)) == []
    for shape, want in ((lambda p: 1e-6 * p ** 1.1, "does not hold"),
                        (lambda p: 1e-3 * np.exp(p / 1000), "holds")):
        (r,) = row(paper_comparison(runs, t, paper, {}, 0.95, resamples=200,
                                    scaling=timings(shape)))
        assert f"| **{want}** |" in r and "a test machine" in r and "no seeds" in r
