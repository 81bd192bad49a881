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
    paper_comparison,
    paper_in_ci,
    paths_change,
    tied_paths_found,
    vanilla_fails,
    verdict,
)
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
