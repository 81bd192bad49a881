import math

import pandas as pd
import pytest

from raddqn.check import (
    K_SE,
    METRICS,
    check_table,
    format_check,
    load_reference,
    reference_table,
    write_reference,
)


def _runs(shift=0.0, seeds=(1, 2, 3)):
    rows = []
    for i, seed in enumerate(seeds):
        rows.append({"case": "case1", "exploration": "restricted", "sync": "vanilla",
                     "seed": seed, "episodes": 300, "mean_reward_per_step": 0.1 * i + shift,
                     "win_rate": 0.5, "frac_random": 0.2, "frac_converted": 0.3,
                     "mean_steps": 12.0})
    return pd.DataFrame(rows)


def test_tolerance_is_the_floor_or_the_seed_spread():
    ref = reference_table(_runs())
    by = dict(zip(ref["metric"], ref["tolerance"], strict=True))
    se = pd.Series([0.0, 0.1, 0.2]).std() / math.sqrt(3)
    assert by["mean_reward_per_step"] == pytest.approx(K_SE * math.sqrt(2) * se)
    assert by["win_rate"] == METRICS["win_rate"]  # no spread: the floor
    assert set(by) == set(METRICS)


def test_check_passes_on_the_reference_and_fails_on_drift(tmp_path):
    path = tmp_path / "ref.csv"
    write_reference(_runs(), path, "test")
    ref = load_reference(path)
    assert path.read_text().startswith("# Reference values")
    ok = check_table(_runs(), ref)
    assert ok["pass"].all()
    tol = float(ref.loc[ref["metric"] == "mean_reward_per_step", "tolerance"].iloc[0])
    drift = check_table(_runs(shift=1.01 * tol), ref)
    assert not drift["pass"].all()
    assert drift.loc[~drift["pass"], "metric"].tolist() == ["mean_reward_per_step"]
    assert "drifted" in format_check(drift)
    other = check_table(_runs(seeds=(1, 2, 4)), ref)  # other seeds: not comparable
    assert not other["pass"].any()


def test_reference_file_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("case,metric\ncase1,win_rate\n")
    with pytest.raises(ValueError, match="missing columns"):
        load_reference(bad)
