"""The CI check's paired test (raddqn.study.paired): each run against the reference's of the
same seed, episode by episode; every rule flips on hand-made episode tables."""

import json

import numpy as np
import pandas as pd
import pytest

from raddqn.cli import main
from raddqn.study.paired import (
    binomial_upper,
    calibrate,
    false_alarm_bound,
    judge,
    load_limits,
    paired_runs,
    window_bound,
    write_limits,
)

LIMITS = {"loss_rel_max": 1e-4, "windows": [{"episode": 20, "runs_max": 1}]}


def _episodes(seeds=(1, 2, 3), n=30, cells=(("case1", "vanilla", "vanilla"),)):
    rng = np.random.default_rng(0)
    rows = []
    for case, e, s in cells:
        for seed in seeds:
            for ep in range(1, n + 1):
                rows.append({"case": case, "exploration": e, "sync": s, "seed": seed,
                             "episode": ep, "steps": int(rng.integers(5, 32)),
                             "win": int(rng.integers(0, 2)), "return": float(rng.normal()),
                             "discounted_return": float(rng.normal()),
                             "epsilon": 1 - (ep - 1) / n, "n_random": 3, "n_model": 2,
                             "n_converted": 0, "sync_fast": 0, "sync_slow": 0,
                             "sync_regular": int(ep % 10 == 0), "mean_loss": float(rng.random())})
    return pd.DataFrame(rows)


def _set(df, seed, episode, column, value):
    df = df.copy()
    df.loc[(df["seed"] == seed) & (df["episode"] == episode), column] = value
    return df


def test_identical_runs_agree_throughout():
    ref = _episodes()
    t = paired_runs(ref.sample(frac=1, random_state=1), ref)  # row order does not matter
    assert len(t) == 3 and t["streams"].all() and t["epsilon"].all()
    assert (t["diverge"] == 31).all() and (t["loss_rel"] == 0).all()
    assert judge(t, LIMITS)[0]


def test_each_measure_sees_its_own_difference():
    ref = _episodes()
    now = _set(ref, 2, 7, "steps", 99)  # run 2 leaves the reference's moves at episode 7
    now = _set(now, 3, 4, "mean_loss", float(ref.loc[(ref.seed == 3) & (ref.episode == 4),
                                                      "mean_loss"].iloc[0]) * 1.01)
    now = _set(now, 1, 25, "epsilon", 0.5)
    t = paired_runs(now, ref).set_index("seed")
    assert t.loc[2, "diverge"] == 7 and t.loc[1, "diverge"] == 31
    assert t.loc[3, "loss_rel"] == pytest.approx(0.01) and t.loc[1, "loss_rel"] == 0
    assert not t.loc[1, "epsilon"] and t.loc[2, "epsilon"]
    # a loss after the moves part is not compared: they are different runs from there
    late = _set(_set(ref, 2, 7, "steps", 99), 2, 9, "mean_loss", 123.0)
    assert paired_runs(late, ref).set_index("seed").loc[2, "loss_rel"] == 0
    # the first episode differs: the random streams are not the reference's
    assert not paired_runs(_set(ref, 1, 1, "win", 5), ref).set_index("seed").loc[1, "streams"]


@pytest.mark.parametrize("rule, make", [
    ("epsilon", lambda ref: _set(ref, 1, 30, "epsilon", 0.0)),
    ("loss", lambda ref: _set(ref, 2, 3, "mean_loss", 50.0)),
    ("leave", lambda ref: _set(_set(ref, 1, 20, "n_model", 9), 3, 2, "win", 7)),
])
def test_each_rule_flips_the_verdict(rule, make):
    ref = _episodes()
    ok, lines = judge(paired_runs(make(ref), ref), LIMITS)
    assert not ok
    failed = [ln for ln in lines if ln.startswith("FAIL")]
    assert len(failed) == 1 and {"epsilon": "epsilon", "loss": "loss", "leave": "leave"}[rule] \
        in failed[0]


def test_early_divergence_counts_up_to_its_limit_only():
    ref = _episodes()
    one = _set(ref, 1, 20, "n_model", 9)  # one run leaves by episode 20: allowed (1)
    assert judge(paired_runs(one, ref), LIMITS)[0]
    late = _set(_set(ref, 1, 21, "n_model", 9), 2, 25, "steps", 1)  # after episode 20: fine
    assert judge(paired_runs(late, ref), LIMITS)[0]


def test_each_window_flips_on_its_own():
    # an early window (none by episode 5) and a later one (at most 1 by episode 20)
    two = {"loss_rel_max": 1e-4, "windows": [{"episode": 5, "runs_max": 0},
                                             {"episode": 20, "runs_max": 1}]}
    ref = _episodes()
    late = _set(_set(ref, 1, 10, "n_model", 9), 2, 15, "steps", 1)  # two by 20, none by 5
    ok, lines = judge(paired_runs(late, ref), two)
    assert not ok and [ln for ln in lines if ln.startswith("FAIL")] == [
        "FAIL: runs whose moves leave the reference's by episode 20: 2 of 3 (at most 1)"]
    early = _set(ref, 3, 4, "win", 7)  # one by episode 5: only the early window fails
    ok, lines = judge(paired_runs(early, ref), two)
    assert not ok and [ln for ln in lines if ln.startswith("FAIL")] == [
        "FAIL: runs whose moves leave the reference's by episode 5: 1 of 3 (at most 0)"]
    assert judge(paired_runs(_set(ref, 1, 10, "n_model", 9), ref), two)[0]  # one by 20: allowed


def test_calibration_sets_the_latest_episode_its_false_alarm_bound_allows():
    # 300 null runs of 400 episodes, one leaving the reference's moves at each episode from
    # 10 on: every later episode lets one more run in
    n = 300
    null = pd.DataFrame({"case": "c", "exploration": "v", "sync": "v", "seed": range(n),
                         "episodes": 400, "streams": True, "diverge": 10 + np.arange(n),
                         "loss_rel": 1e-8, "epsilon": True})
    lim = calibrate(null, runs=36, episodes=400, runs_max=6, target=0.01)
    (w,) = lim["windows"]
    e = w["episode"]
    assert 10 <= e < 300 and lim["false_alarm_upper"] == w["false_alarm_upper"] <= 0.01
    assert w["null_early"] == e - 9 > 0  # some null runs diverge early, and that is allowed
    k = int((null["diverge"] <= e + 1).sum())
    assert false_alarm_bound(binomial_upper(k, n), 36, 6) > 0.01  # one more would not do
    # allowing fewer early runs per grid moves the limit earlier, never later
    assert calibrate(null, runs=36, episodes=400, runs_max=2)["windows"][0]["episode"] < e
    assert lim["loss_rel_max"] == pytest.approx(1e-6)  # the floor: 100 x 1e-8 is below it
    # two windows share the target: each is set for half of it, so each ends no later than
    # alone, and their bounds add up to at most the target (a union bound)
    two = calibrate(null, runs=36, episodes=400, runs_max=(2, 6), target=0.01)
    w2, w6 = two["windows"]
    assert w6["episode"] < e and w6["false_alarm_upper"] <= 0.005 < w["false_alarm_upper"]
    assert w2["episode"] < w6["episode"] and w2["runs_max"] == 2
    assert two["false_alarm_upper"] == pytest.approx(
        w2["false_alarm_upper"] + w6["false_alarm_upper"]) and two["false_alarm_upper"] <= 0.01
    assert window_bound(null, 36, two["windows"]) == pytest.approx(two["false_alarm_upper"])
    with pytest.raises(ValueError, match="epsilon"):
        calibrate(null.assign(epsilon=False), runs=36, episodes=100)


def test_false_alarm_bound_is_the_binomial_tail():
    assert false_alarm_bound(0.0, 36, 2) == 0.0
    assert false_alarm_bound(1.0, 36, 2) == pytest.approx(1.0)
    p = 0.01
    want = 1 - sum(__import__("math").comb(36, i) * p ** i * (1 - p) ** (36 - i) for i in range(3))
    assert false_alarm_bound(p, 36, 2) == pytest.approx(want)


def _check_files(tmp_path, now, ref):
    runs = pd.DataFrame([{"case": "case1", "exploration": "vanilla", "sync": "vanilla",
                          "seed": s, "episodes": 30, "fingerprint": "elsewhere",
                          **{m: 0.5 for m in ("mean_reward_per_step", "win_rate", "mean_steps",
                                              "frac_random", "frac_converted", "sync_fast",
                                              "sync_slow", "sync_regular")}}
                         for s in (1, 2, 3)])
    from raddqn.study.check import statistical_reference, write_statistical
    summary, stat = tmp_path / "runs.csv", tmp_path / "quick.csv"
    runs.to_csv(summary, index=False)
    write_statistical(stat, statistical_reference(runs), 4.0, 3.0, "test")
    eps, refd = tmp_path / "episodes.csv.gz", tmp_path / "ref"
    now.to_csv(eps, index=False)
    refd.mkdir(exist_ok=True)
    ref.to_csv(refd / "quick-episodes.csv.gz", index=False)
    write_limits(refd / "quick-paired.json", {**LIMITS, "null_runs": 360,
                                              "false_alarm_upper": 0.004,
                                              "episodes_file": "quick-episodes.csv.gz"})
    return ["check", "--summary", str(summary), "--reference", str(stat), "--episodes",
            str(eps), "--paired", str(refd / "quick-paired.json")]


def test_the_command_lets_the_paired_test_decide(tmp_path, capsys):
    ref = _episodes()
    args = _check_files(tmp_path, ref, ref)
    assert main(args) == 0
    out = capsys.readouterr().out
    assert out.startswith("mode: statistical, paired (machine fingerprint elsewhere has no "
                          "exact reference")
    assert "the paired test (it decides):" in out and "unpaired numbers, for information" in out
    assert "--write-exact" in out and "regression check" in out  # how to add one's machine
    args = _check_files(tmp_path, _set(ref, 2, 3, "mean_loss", 9.0), ref)
    assert main(args) == 1
    assert "FAIL: loss while the moves agree" in capsys.readouterr().out


def test_other_random_streams_fall_back_on_the_unpaired_numbers(tmp_path, capsys):
    ref = _episodes()
    args = _check_files(tmp_path, ref.assign(win=1 - ref["win"]), ref)
    assert main(args) == 0  # the unpaired numbers (identical summaries) decide, and pass
    captured = capsys.readouterr()
    assert captured.out.startswith("mode: statistical, unpaired")
    assert "the random streams differ" in captured.err and captured.err.count("\n") == 1


@pytest.mark.parametrize("text, reason", [
    ("{}", "needs the number loss_rel_max"), ("not json", "not a JSON file"),
    ('{"loss_rel_max": 1, "windows": []}', "windows must be a list"),
    ('{"loss_rel_max": 1, "windows": [{"episode": 4.5, "runs_max": 1}]}', "whole numbers"),
    ('{"loss_rel_max": 1, "early_episode": 6, "early_runs_max": 3}', "windows must be"),
])
def test_bad_limits_are_one_line(tmp_path, capsys, text, reason):
    ref = _episodes()
    args = _check_files(tmp_path, ref, ref)
    (tmp_path / "ref" / "quick-paired.json").write_text(text)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and reason in err
    with pytest.raises(ValueError, match="no such file"):
        load_limits(tmp_path / "none.json")
    assert json.loads(json.dumps(LIMITS)) == LIMITS
