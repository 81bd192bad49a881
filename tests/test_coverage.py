"""The intervals' measured coverage (raddqn.study.coverage, `raddqn coverage`): the simulation gives
textbook coverage on textbook data, the choosing rule flips where it should, and the study's
methods are the ones the rule picks from the committed table."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from raddqn.agent.hyper import VARIANTS
from raddqn.cli import main
from raddqn.study.coverage import choose, coverage_table, to_markdown
from raddqn.study.defaults import EFFECT_METHOD, GREEDY_METHOD, INTERVAL_METHOD

REPO = Path(__file__).resolve().parents[1]


def _normal_runs(seeds=5, seed=0):
    """Every cell of cases 2, 3 and 5 with normal values of every statistic's column."""
    rng = np.random.default_rng(seed)
    rows = []
    for case in ("case2", "case3", "case5"):
        for e, s in VARIANTS:
            for k in range(seeds):
                rows.append({"case": case, "exploration": e, "sync": s, "seed": k,
                             "mean_reward_per_step": rng.normal(),
                             "greedy_discounted_return": rng.normal(),
                             "early_reward_per_step": rng.normal()})
    return pd.DataFrame(rows)


def test_normal_data_gives_students_coverage_and_the_percentile_bootstrap_falls_short():
    t = coverage_table(_normal_runs(), None, draws=3000, resamples=400,
                       methods=("t", "percentile"))
    normal = t[t["population"] == "normal"].set_index(["statistic", "method"])["coverage"]
    for stat in ("Table II cell", "early-rise effect"):
        assert normal[(stat, "t")] == pytest.approx(0.95, abs=0.015)
        assert normal[(stat, "percentile")] < 0.9  # 5 seeds: the plug-in sd, a z quantile
    assert set(t["population"]) == {"pooled", "cells", "normal"}  # no many-seed population
    assert (t["draws"] >= 2900).all() and (t["coverage_se"] < 0.01).all()
    assert "| Table II cell | normal | 3000 |" in to_markdown(t)


def _table(cov: dict, infinite=None) -> pd.DataFrame:
    """A coverage table of one statistic: cov[method] = coverage per population (infinite[method]:
    its share of infinite intervals, default 0)."""
    width = infinite or {}
    return pd.DataFrame([{"statistic": "s", "population": p, "method": m, "coverage": c,
                          "coverage_se": 0.0015, "width_sd": 2.0, "infinite": width.get(m, 0.0)}
                         for m, cs in cov.items() for p, c in zip("ab", cs, strict=True)])


def test_the_rule_takes_the_worst_population_then_the_closest_without_going_under():
    # t's worst is under nominal; the bootstrap-t's is over, and closer than the wide one's
    assert choose(_table({"t": [0.951, 0.940], "bootstrap-t": [0.953, 0.958],
                          "wide": [0.99, 0.99]}))["s"] == "bootstrap-t"
    # within two simulation standard errors under nominal counts as reaching it
    assert choose(_table({"t": [0.951, 0.948], "bootstrap-t": [0.953, 0.958]}))["s"] == "t"
    # every method under: the highest worst coverage
    assert choose(_table({"t": [0.90, 0.80], "bca": [0.85, 0.84], "bootstrap-t": [0.95, 0.3]})
                  )["s"] == "bca"
    # an interval infinite for a typical draw does not qualify, however often it covers
    cov = {"t": [0.80, 0.75], "bootstrap-t": [0.90, 0.86]}
    assert choose(_table(cov))["s"] == "bootstrap-t"
    assert choose(_table(cov, {"bootstrap-t": 0.011}))["s"] == "t"
    assert choose(_table(cov, {"bootstrap-t": 0.01}))["s"] == "bootstrap-t"


def test_the_study_uses_the_methods_the_committed_coverage_table_picks():
    table = pd.read_csv(REPO / "benchmarks/data/coverage.csv")
    picks = choose(table)
    assert picks == {"Table II cell": INTERVAL_METHOD, "Table II greedy cell": GREEDY_METHOD,
                     "early-rise effect": EFFECT_METHOD}
    assert (table["draws"] >= 19900).all() and (table["seeds"] == 5).all()
    assert set(table["population"]) == {"pooled", "cells", "many seeds", "normal"}


def test_the_command_prints_the_table_and_refuses_bad_input(tmp_path, capsys, monkeypatch):
    runs = _normal_runs(seed=1)
    (tmp_path / "data/summary/case2").mkdir(parents=True)
    runs.to_csv(tmp_path / "data/summary/case2/runs.csv", index=False)
    pop = tmp_path / "pop.csv"
    runs[runs["case"] == "case2"].to_csv(pop, index=False)
    assert main(["coverage", "--results", str(tmp_path / "data"), "--population", str(pop),
                 "--draws", "300", "--resamples", "200", "--csv", str(tmp_path / "c.csv"),
                 "--out", str(tmp_path / "c.md")]) == 0
    out = capsys.readouterr().out
    assert "| early-rise effect | many seeds |" in out and (tmp_path / "c.md").read_text() == out
    assert len(pd.read_csv(tmp_path / "c.csv")) == 3 * 4 * 4
    monkeypatch.chdir(tmp_path)
    (tmp_path / "few.csv").write_text("case,seed\ncase2,1\n")
    for argv, needle in ((["--results", "nowhere"], "no summary/CASE/runs.csv"),
                         (["--results", "data", "--population", "missing.csv"], "no such file"),
                         (["--results", "data", "--draws", "0"], "--draws"),
                         (["--results", "data", "--population", "c.md"], "not a readable CSV"),
                         (["--results", "data", "--population", "few.csv"], "missing columns")):
        assert main(["coverage", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and needle in err, err
