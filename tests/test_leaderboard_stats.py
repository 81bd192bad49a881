"""The leaderboard's statistics (raddqn.leaderboard.aggregate), verdicts
(raddqn.leaderboard.verdicts) and figures (raddqn.leaderboard.figures), on small synthetic
score tables."""

import warnings

import numpy as np
import pandas as pd
import pytest
from rliable import metrics

from raddqn.leaderboard.aggregate import (
    aggregate,
    bootstrap,
    cell_seed,
    cells,
    performance_profiles,
    probability_of_improvement,
)
from raddqn.leaderboard.figures import draw_floors, draw_improvement, draw_iqm, draw_profiles
from raddqn.leaderboard.verdicts import (
    COLUMNS,
    compare_intervals,
    generalises,
    raddqn_vs_baselines,
    raddqn_vs_vanilla,
    success_verdict,
)
from raddqn.study.stability import shown_verdict

RAD, VAN = "raddqn-restricted-improvised", "raddqn-restricted-vanilla"


def table(agents: dict, floors=4, seeds=5, protocol="single-floor", split="paper", sd=0.1,
          rng=0, steps=None) -> pd.DataFrame:
    """A scores table: agent -> mean normalised return, ``floors`` x ``seeds`` runs each,
    normal with ``sd``; success when the return exceeds 0.4."""
    rng = np.random.default_rng(rng)
    rows = []
    for a, mu in agents.items():
        for f in range(floors):
            for s in range(seeds):
                v = float(rng.normal(mu, sd))
                rows.append({"agent": a, "protocol": protocol, "split": split,
                             "floor": f"f{f}", "seed": 100 + s, "success": v > 0.4,
                             "normalised_return": v, "certified": True,
                             "exposure_ratio": 1.0 if v > 0.4 else np.nan,
                             "path_length": 12, "env_steps": (steps or {}).get(a, 1000),
                             "wall_s": 1.0})
    return pd.DataFrame(rows)


FAST = {"reps": 300, "resamples": 20, "stability_reps": 200}


# ----------------------------------------------------------------------------- aggregate --
def test_aggregate_is_reproducible_and_leaves_numpys_global_generator_alone():
    t = table({RAD: 0.7, VAN: 0.5})
    np.random.seed(7)
    before = np.random.get_state()[1].copy()
    a, b = aggregate(t, seed=3, reps=500), aggregate(t, seed=3, reps=500)
    assert np.array_equal(np.random.get_state()[1], before)
    pd.testing.assert_frame_equal(a, b)
    c = aggregate(t, seed=4, reps=500)
    assert not np.allclose(a["iqm_lo"], c["iqm_lo"])
    assert list(a["agent"]) == [RAD, VAN]
    assert set(a["n_runs"]) == {20} and set(a["n_floors"]) == {4} and set(a["n_seeds"]) == {5}
    assert (a["iqm_lo"] <= a["iqm"]).all() and (a["iqm"] <= a["iqm_hi"]).all()


def test_a_cells_interval_does_not_change_when_other_agents_are_added():
    one = aggregate(table({RAD: 0.7}), seed=0, reps=300)
    two = aggregate(pd.concat([table({RAD: 0.7}), table({VAN: 0.5}, rng=5)]), seed=0, reps=300)
    pd.testing.assert_frame_equal(one, two[two["agent"] == RAD].reset_index(drop=True))


def test_point_estimates_are_rliables_on_the_score_matrix():
    t = table({RAD: 0.6}, floors=3, seeds=4, sd=0.4)
    row = aggregate(t, seed=0, reps=100).iloc[0]
    m = t.sort_values(["floor", "seed"])["normalised_return"].to_numpy().reshape(3, 4).T
    s = t.sort_values(["floor", "seed"])["success"].to_numpy(float).reshape(3, 4).T
    assert row["iqm"] == pytest.approx(metrics.aggregate_iqm(m))
    assert row["optimality_gap"] == pytest.approx(metrics.aggregate_optimality_gap(m, 1.0))
    assert row["median"] == pytest.approx(metrics.aggregate_median(m))
    assert row["mean"] == pytest.approx(metrics.aggregate_mean(m))
    assert row["success_rate"] == pytest.approx(s.mean())


def test_every_resample_is_rliables_statistic_of_a_stratified_resample():
    """Each resampled value equals rliable.metrics' function on the resampled score matrix,
    the resample drawn as rliable's StratifiedBootstrap draws it (runs within each floor)."""
    (cell,) = cells(table({RAD: 0.6}, floors=3, seeds=4, sd=0.4)).values()
    boot = bootstrap(cell, 5, np.random.RandomState(11))
    rs, m = np.random.RandomState(11), cell.matrix()
    for r in range(5):
        idx = rs.choice(4, (4, 3), replace=True)  # StratifiedBootstrap.update_indices
        x = m[idx, np.arange(3)]
        assert boot["iqm"][r] == pytest.approx(metrics.aggregate_iqm(x))
        assert boot["median"][r] == pytest.approx(metrics.aggregate_median(x))
        assert boot["mean"][r] == pytest.approx(metrics.aggregate_mean(x))
        assert boot["optimality_gap"][r] == pytest.approx(metrics.aggregate_optimality_gap(x))


def _rliable_library():
    """rliable.library, where it imports: rliable 1.2.0 imports arch, whose 7.x releases call
    pandas' private deprecate_kwarg with pandas 2's arguments (arch 8 no longer takes rliable's
    random_state); the call is let through while arch imports."""
    try:
        import rliable.library as rly

        return rly
    except TypeError:
        pass
    import sys

    import pandas.util._decorators as dec

    for name in [n for n in sys.modules if n == "arch" or n.startswith("arch.")]:
        del sys.modules[name]
    keep = dec.deprecate_kwarg
    dec.deprecate_kwarg = lambda *a, **k: (lambda f: f)
    try:
        import rliable.library as rly

        return rly
    except Exception as e:  # any other failure: no rliable.library to compare with
        pytest.skip(f"rliable.library does not import here: {e}")
    finally:
        dec.deprecate_kwarg = keep


def test_the_intervals_are_rliables_own():
    """rliable.library.get_interval_estimates, numpy's global generator seeded with the cell's
    seed, gives the very intervals of aggregate()."""
    rly = _rliable_library()
    t = table({RAD: 0.6}, floors=3, seeds=4, sd=0.4)
    row = aggregate(t, seed=5, reps=400).iloc[0]
    (cell,) = cells(t).values()
    state = np.random.get_state()
    np.random.seed(cell_seed(5, cell.key))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, ci = rly.get_interval_estimates(
            {"x": cell.matrix()}, lambda x: np.array([metrics.aggregate_iqm(x),
                                                      metrics.aggregate_median(x)]), reps=400)
    np.random.set_state(state)
    assert ci["x"][:, 0] == pytest.approx([row["iqm_lo"], row["iqm_hi"]])
    assert ci["x"][:, 1] == pytest.approx([row["median_lo"], row["median_hi"]])


def test_one_seed_has_no_interval_and_nan_scores_are_left_out():
    t = pd.concat([table({RAD: 0.7}, seeds=1), table({VAN: 0.5}, seeds=3)])
    t.loc[(t["agent"] == VAN) & (t["floor"] == "f0") & (t["seed"] == 100),
          "normalised_return"] = np.nan
    a = aggregate(t, seed=0, reps=200).set_index("agent")
    assert np.isfinite(a.loc[RAD, "iqm"]) and np.isnan(a.loc[RAD, "iqm_lo"])
    assert np.isnan(a.loc[RAD, "success_rate_hi"]) and a.loc[RAD, "n_seeds"] == 1
    assert a.loc[VAN, "n_missing"] == 1 and a.loc[VAN, "n_runs"] == 11
    assert np.isfinite(a.loc[VAN, "iqm_lo"]) and np.isfinite(a.loc[VAN, "iqm"])
    ok = t[(t["agent"] == VAN) & t["normalised_return"].notna()]
    floor_means = ok.groupby("floor")["normalised_return"].mean()
    assert a.loc[VAN, "mean"] == pytest.approx(floor_means.mean())


def test_performance_profiles_count_the_runs_above_tau():
    t = table({RAD: 0.7, VAN: 0.3}, sd=0.3)
    taus = [0.0, 0.5, 1.0]
    p = performance_profiles(t, taus, seed=0, reps=300)
    assert list(p.columns) == ["agent", "protocol", "split", "tau", "fraction", "lo", "hi"]
    for (agent, tau), f in p.set_index(["agent", "tau"])["fraction"].items():
        assert f == pytest.approx((t[t["agent"] == agent]["normalised_return"] > tau).mean())
    assert (p["lo"] <= p["fraction"]).all() and (p["fraction"] <= p["hi"]).all()


def test_probability_of_improvement_is_rliables_on_the_floors_both_have():
    a = table({RAD: 0.7}, floors=4, sd=0.3)
    b = table({VAN: 0.5}, floors=3, sd=0.3, rng=1)  # no floor f3
    p = probability_of_improvement(pd.concat([a, b]), seed=0, reps=300)
    assert list(p.columns) == ["agent_x", "agent_y", "protocol", "split", "n_floors", "p",
                               "p_lo", "p_hi"]
    xy = p[(p["agent_x"] == RAD)].iloc[0]
    yx = p[(p["agent_x"] == VAN)].iloc[0]
    assert xy["n_floors"] == 3
    mx = a[a["floor"] != "f3"].sort_values(["floor", "seed"])["normalised_return"]
    my = b.sort_values(["floor", "seed"])["normalised_return"]
    want = metrics.probability_of_improvement(mx.to_numpy().reshape(3, 5).T,
                                              my.to_numpy().reshape(3, 5).T)
    assert xy["p"] == pytest.approx(want)
    assert xy["p"] + yx["p"] == pytest.approx(1.0)
    assert xy["p_lo"] <= xy["p"] <= xy["p_hi"]


# ------------------------------------------------------------------------------ verdicts --
def test_the_interval_rule_flips_where_the_intervals_separate():
    assert compare_intervals(0.6, 0.8, 0.3, 0.5) == "better"
    assert compare_intervals(0.3, 0.5, 0.6, 0.8) == "worse"
    assert compare_intervals(0.4, 0.7, 0.3, 0.5) == "tie"
    assert compare_intervals(0.5, 0.7, 0.3, 0.5) == "tie"  # touching intervals tie
    assert compare_intervals(np.nan, np.nan, 0.3, 0.5) == "tie"  # no interval: overlaps all


def test_the_success_rule_flips_around_one_half():
    assert success_verdict(0.55, 0.9) == "holds"
    assert success_verdict(0.1, 0.45) == "does not hold"
    assert success_verdict(0.4, 0.6) == "undecided"
    assert success_verdict(0.5, 0.6) == "undecided"
    assert success_verdict(np.nan, np.nan) == "undecided"


def _restricted(v: pd.DataFrame) -> pd.Series:
    return v[v["a"] == RAD].iloc[0]


def test_raddqn_vs_vanilla_flips_better_tie_worse():
    better = raddqn_vs_vanilla(table({RAD: 0.8, VAN: 0.4}), **FAST)
    assert list(better.columns) == COLUMNS
    assert len(better) == 3  # the three explorations
    r = _restricted(better)
    assert (r["verdict"], r["b"], r["stability"], r["shown"]) == ("better", VAN, 1.0, "better")
    assert "RadDQN (restricted) wins" in r["detail"]
    worse = _restricted(raddqn_vs_vanilla(table({RAD: 0.4, VAN: 0.8}), **FAST))
    assert worse["verdict"] == "worse" and "RadDQN (restricted) loses" in worse["detail"]
    tie = _restricted(raddqn_vs_vanilla(table({RAD: 0.6, VAN: 0.6}, sd=0.3), **FAST))
    assert tie["verdict"] == "tie"
    others = better[better["a"] != RAD]
    assert set(others["verdict"]) == {"no data"} and set(others["shown"]) == {"no data"}


def test_an_agent_without_runs_is_no_data_not_a_loss():
    t = table({RAD: 0.8})
    v = _restricted(raddqn_vs_vanilla(t, **FAST))
    assert v["verdict"] == "no data" and VAN.replace("raddqn-", "") not in v["detail"]
    assert "vanilla DQN (restricted)" in v["detail"]


def test_the_stability_share_is_deterministic_and_shown_by_the_study_rule():
    t = table({RAD: 0.62, VAN: 0.5}, sd=0.15, seeds=4)
    a = raddqn_vs_vanilla(t, **FAST)
    b = raddqn_vs_vanilla(t, **FAST)
    pd.testing.assert_frame_equal(a, b)
    r = _restricted(a)
    assert 0.0 <= r["stability"] <= 1.0 and r["n_seeds"] == "4"
    assert r["shown"] == shown_verdict(r["verdict"], r["stability"], "4")
    # the rule at a level the share falls short of prints the verdict as inconclusive
    strict = _restricted(raddqn_vs_vanilla(t, **FAST, level=1.01))
    assert strict["shown"] == "inconclusive with 4 seeds"


def test_a_close_call_is_unstable_under_another_draw_of_seeds():
    """Two seeds far apart in each agent: resampling them moves the IQM intervals a lot, so
    the verdict on all the seeds is not the verdict of every draw."""
    rows = []
    for agent, values in ((RAD, (0.9, 0.3)), (VAN, (0.55, 0.45))):
        for f in range(3):
            for seed, v in enumerate(values):
                rows.append({"agent": agent, "protocol": "single-floor", "split": "paper",
                             "floor": f"f{f}", "seed": seed, "success": True,
                             "normalised_return": v + 0.01 * f, "env_steps": 1000})
    r = _restricted(raddqn_vs_vanilla(pd.DataFrame(rows), reps=300, resamples=60,
                                      stability_reps=200))
    assert r["stability"] < 0.9 and r["shown"] == "inconclusive with 2 seeds"


def test_the_baselines_at_the_same_budget_only():
    t = table({RAD: 0.8, "sb3-dqn": 0.4, "maskable-ppo": 0.8}, sd=0.05)
    v = raddqn_vs_baselines(t, **FAST).set_index(["a", "b"])
    assert v.loc[(RAD, "sb3-dqn"), "verdict"] == "better"
    assert v.loc[(RAD, "maskable-ppo"), "verdict"] == "tie"
    assert v.loc[(VAN, "sb3-dqn"), "verdict"] == "no data"
    assert len(v) == 12  # six variants against two baselines
    off = table({RAD: 0.8, "sb3-dqn": 0.4}, sd=0.05, steps={"sb3-dqn": 5000})
    w = raddqn_vs_baselines(off, **FAST).set_index(["a", "b"]).loc[(RAD, "sb3-dqn")]
    assert w["verdict"] == "no data" and "budget" in w["detail"]
    unchecked = raddqn_vs_baselines(off, **FAST, budget_tolerance=None)
    assert unchecked.set_index(["a", "b"]).loc[(RAD, "sb3-dqn"), "verdict"] == "better"


def test_generalises_holds_and_does_not_hold():
    t = pd.concat([table({RAD: 0.9, VAN: 0.1, "sb3-dqn": 0.4}, protocol="generalise",
                         split="rooms-16/test", sd=0.05),
                   table({"random": 0.0}, protocol="single-floor")])
    g = generalises(t, **FAST).set_index("a")
    assert list(g.index) == ["raddqn-restricted-improvised", "raddqn-restricted-vanilla",
                             "sb3-dqn"]  # only the generalise protocol
    assert g.loc[RAD, "verdict"] == "holds"
    assert g.loc[VAN, "verdict"] == "does not hold"
    t2 = table({"sb3-dqn": 0.4}, protocol="generalise", split="s", sd=0.4, seeds=6)
    assert generalises(t2, **FAST).iloc[0]["verdict"] == "undecided"


# ------------------------------------------------------------------------------- figures --
def test_each_figure_writes_its_png_and_the_numbers_it_draws(tmp_path):
    t = pd.concat([table({RAD: 0.8, VAN: 0.5, "random": 0.0}),
                   table({RAD: 0.7, VAN: 0.6}, protocol="generalise", split="rooms-16/test",
                         rng=2)])
    agg = aggregate(t, seed=0, reps=200)
    png, csv = draw_iqm(agg, tmp_path)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = pd.read_csv(csv)
    for col in ("iqm", "iqm_lo", "iqm_hi"):
        np.testing.assert_allclose(back[col], agg[col], rtol=1e-9)
    assert list(back["agent"]) == list(agg["agent"])
    prof = performance_profiles(t, np.linspace(-0.2, 1.2, 15), seed=0, reps=200)
    poi = probability_of_improvement(t, seed=0, reps=200)
    for draw, data in ((draw_profiles, prof), (draw_improvement, poi)):
        png, csv = draw(data, tmp_path)
        assert png.stat().st_size > 1000
        np.testing.assert_allclose(pd.read_csv(csv).select_dtypes("number"),
                                   data.select_dtypes("number"), rtol=1e-9)
    png, csv = draw_floors(t, tmp_path)
    means = pd.read_csv(csv)
    assert png.exists() and len(means) == 4 * 3 + 4 * 2
    one = means[(means["agent"] == RAD) & (means["protocol"] == "single-floor")
                & (means["floor"] == "f0")]["mean"].iloc[0]
    sel = t[(t["agent"] == RAD) & (t["protocol"] == "single-floor") & (t["floor"] == "f0")]
    assert one == pytest.approx(sel["normalised_return"].mean())
    assert not list(tmp_path.glob(".*tmp*"))  # atomic writes leave no temporary file
