"""The CI check (raddqn.study.check): exact and statistical modes, and its power pipeline
(raddqn.study.power) on a tiny grid."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from raddqn.agent.fingerprint import FIELDS, fingerprint_id, machine_fingerprint
from raddqn.cli import main
from raddqn.study import power
from raddqn.study.check import (
    METRICS,
    check_exact,
    check_statistical,
    exact_entry,
    format_check,
    load_exact,
    load_statistical,
    numbers,
    statistical_reference,
    summary_fingerprint,
    write_exact,
    write_statistical,
)
from raddqn.study.paired import binomial_upper, load_limits

FP = {"cpu_vendor": "V", "cpu_model": "M", "isa": "avx2", "torch": "2", "threads": 1,
      "step": "fused", "compiler": "c++ 12"}


def _runs(seeds=(1, 2, 3), shift=0.0, metric="mean_reward_per_step", fingerprint="abc"):
    rows = []
    for i, seed in enumerate(seeds):
        row = {"case": "case1", "exploration": "restricted", "sync": "vanilla", "seed": seed,
               "episodes": 300, "fingerprint": fingerprint}
        for k, m in enumerate(METRICS):
            row[m] = 0.1 * k + 0.01 * (i % 5) + (shift if m == metric else 0.0)
        row["sync_fast"] = 0.0  # no spread: must stay exact
        rows.append(row)
    return pd.DataFrame(rows)


def test_numbers_are_seed_means_per_variant_and_metric():
    t = numbers(_runs())
    assert len(t) == len(METRICS) and set(t["metric"]) == set(METRICS)
    r = t[t["metric"] == "win_rate"].iloc[0]
    assert r["value"] == pytest.approx(0.1 * METRICS.index("win_rate") + 0.01)
    assert r["seeds"] == "1 2 3" and r["n"] == 3


def test_exact_mode_is_equality_to_the_last_bit(tmp_path):
    runs = _runs()
    entry = exact_entry(runs, FP, "test")
    assert check_exact(runs, entry)["pass"].all()
    bumped = runs.copy()
    v = bumped.loc[0, "win_rate"]
    bumped.loc[0, "win_rate"] = v * (1 + 1e-13)  # far below any tolerance
    t = check_exact(bumped, entry)
    assert t.loc[~t["pass"], "metric"].tolist() == ["win_rate"]
    assert not check_exact(_runs(seeds=(1, 2, 4)), entry)["pass"].any()
    path = tmp_path / "exact.json"
    write_exact(path, "abc", entry)
    write_exact(path, "def", {**entry, "seeds": "9"})
    d = load_exact(path)
    assert set(d["machines"]) == {"abc", "def"}
    assert d["machines"]["abc"]["values"] == entry["values"]  # floats survive JSON exactly
    text = format_check(t, "mode: exact (test)")
    assert text.startswith("mode: exact") and " exact  NO" in text


def _reference(n=24):
    pool = _runs(seeds=range(100, 100 + n))
    rng = np.random.default_rng(0)
    pool["mean_reward_per_step"] = rng.normal(0.3, 0.1, n)
    pool["win_rate"] = rng.normal(0.5, 0.1, n)
    return statistical_reference(pool)


def test_statistical_tolerance_flips_at_z_standard_errors():
    ref = _reference()
    r = ref[ref["metric"] == "mean_reward_per_step"].iloc[0]
    z = 4.0
    tol = z * r["sd"] * math.sqrt(1 / 3 + 1 / 24)
    base = _runs(seeds=(1, 2, 3))
    base["mean_reward_per_step"] = r["reference"]
    base["win_rate"] = ref.loc[ref["metric"] == "win_rate", "reference"].iloc[0]
    for m in METRICS:  # every other number at its reference
        if m not in ("mean_reward_per_step", "win_rate"):
            base[m] = ref.loc[ref["metric"] == m, "reference"].iloc[0]
    inside = base.assign(mean_reward_per_step=r["reference"] + 0.99 * tol)
    outside = base.assign(mean_reward_per_step=r["reference"] + 1.01 * tol)
    t, q = check_statistical(inside, ref, z, q_max=100)
    assert t["pass"].all()
    got = t.loc[t["metric"] == "mean_reward_per_step", "tolerance"].iloc[0]
    assert got == pytest.approx(tol)
    t, q = check_statistical(outside, ref, z, q_max=100)
    assert t.loc[~t["pass"], "metric"].tolist() == ["mean_reward_per_step"]
    # a number the reference seeds never moved must stay put
    t, _ = check_statistical(base.assign(sync_fast=1.0), ref, z, q_max=100)
    assert t.loc[~t["pass"], "metric"].tolist() == ["sync_fast"]


def test_the_omnibus_sees_shifts_that_no_single_number_shows(tmp_path):
    ref = _reference()
    scale = {m: ref.loc[ref["metric"] == m, "sd"].iloc[0] * math.sqrt(1 / 3 + 1 / 24)
             for m in ("mean_reward_per_step", "win_rate")}
    runs = _runs(seeds=(1, 2, 3))
    for m in METRICS:
        runs[m] = ref.loc[ref["metric"] == m, "reference"].iloc[0]
    shifted = runs.assign(**{m: runs[m] + 3.0 * s for m, s in scale.items()})
    t, q = check_statistical(shifted, ref, z=4.0, q_max=2.0)
    k = int((ref["sd"] > 0).sum())  # numbers with a spread: two of them 3 standard errors off
    assert t["pass"].all() and q == pytest.approx(2 * 9.0 / k)
    assert q > 2.0 and "omnibus" in format_check(t, "mode: statistical", q, q - 0.01)
    assert "FAIL" in format_check(t, "mode: statistical", q, q - 0.01)
    assert "FAIL" not in format_check(t, "mode: statistical", q, q + 0.01)
    path = tmp_path / "quick.csv"
    write_statistical(path, ref, 4.0, 5.0, "a header\nof two lines")
    back, z, q_max = load_statistical(path)
    assert (z, q_max) == (4.0, 5.0) and len(back) == len(ref)
    assert path.read_text().startswith("# a header\n# of two lines\n")


def test_a_summary_names_one_machine_or_none():
    assert summary_fingerprint(_runs()) == "abc"
    mixed = pd.concat([_runs(), _runs(seeds=(4,), fingerprint="xyz")])
    assert summary_fingerprint(mixed) is None
    assert summary_fingerprint(_runs(fingerprint="")) is None


def test_fingerprint_names_the_machine_and_its_id_is_stable():
    fp = machine_fingerprint(1, "fused")
    assert set(fp) == set(FIELDS) and fp["threads"] == 1
    assert machine_fingerprint(1, "reference")["compiler"] is None
    assert fingerprint_id(fp) == fingerprint_id(dict(fp))
    ref = machine_fingerprint(1, "reference")
    # the reference step's bits depend on the CPU and the thread count (PyTorch's kernels)
    for k, v in (("threads", 2), ("isa", "avx512f"), ("cpu_model", "other")):
        assert fingerprint_id(ref) != fingerprint_id({**ref, k: v}), k
    # the fused step's do not (every rounding is in its source, tests/test_fused.py): one
    # exact reference holds for an AVX2 and an AVX-512 machine; FMA, torch and compiler count
    for k, v in (("threads", 2), ("isa", "avx512f"), ("cpu_model", "other"),
                 ("cpu_vendor", "GenuineIntel")):
        assert fingerprint_id(fp) == fingerprint_id({**fp, k: v}), k
    for k, v in (("fma", not fp["fma"]), ("torch", "0.0"), ("compiler", "other"),
                 ("step", "reference")):
        assert fingerprint_id(fp) != fingerprint_id({**fp, k: v}), k


def _cli_files(tmp_path, runs, fid):
    s = tmp_path / "runs.csv"
    runs.to_csv(s, index=False)
    exact = tmp_path / "exact.json"
    write_exact(exact, fid, exact_entry(runs, FP, "test"))
    stat = tmp_path / "quick.csv"
    write_statistical(stat, statistical_reference(runs), 4.0, 3.0, "test")
    return s, exact, stat


def test_the_command_picks_the_mode_by_fingerprint(tmp_path, capsys):
    runs = _runs()
    s, exact, stat = _cli_files(tmp_path, runs, "abc")
    assert main(["check", "--summary", str(s), "--reference", str(stat), "--exact",
                 str(exact)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("mode: exact (machine fingerprint abc") and "exact  yes" in out
    other = tmp_path / "other.csv"
    _runs(fingerprint="zzz").to_csv(other, index=False)
    assert main(["check", "--summary", str(other), "--reference", str(stat), "--exact",
                 str(exact)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("mode: statistical, unpaired (machine fingerprint zzz has no exact "
                          "reference")
    assert main(["check", "--summary", str(other), "--exact", str(exact), "--mode",
                 "exact"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no exact reference" in err[0]
    drifted = tmp_path / "drift.csv"
    _runs(shift=1e-9).to_csv(drifted, index=False)
    assert main(["check", "--summary", str(drifted), "--reference", str(stat), "--exact",
                 str(exact)]) == 1
    assert "drifted" in capsys.readouterr().out


def test_upper_bound_of_a_rate():
    assert binomial_upper(0, 6) == pytest.approx(1 - 0.05 ** (1 / 6), abs=1e-6)
    assert binomial_upper(0, 300) == pytest.approx(0.00994, abs=1e-4)
    assert binomial_upper(3, 3) == 1.0 and binomial_upper(0, 0) == 1.0


def test_check_power_on_a_tiny_grid(tmp_path, monkeypatch):
    grid = tmp_path / "grid.yaml"
    grid.write_text("cases: [case1]\nseeds: [3007, 2111, 2010]\nepisodes: 6\nwindow: 3\n"
                    "dnc: {last_episodes: 3, min_win_rate: 0.5}\n")
    monkeypatch.setattr(power, "PANEL", [("peek_test: paper", {"peek_test": "paper"}, "auto")])
    monkeypatch.setattr(power, "NULL_POOL_SEEDS", 3)
    s = power.check_power(tmp_path / "work", tmp_path / "out", machine_fingerprint(1, "fused"),
                          pool_size=10, grid_file=grid, say=lambda *a: None)
    table = pd.read_csv(tmp_path / "out/power.csv")
    assert table["perturbation"].tolist() == ["none (the default configuration)",
                                              "peek_test: paper"]
    assert table.loc[0, "exact: numbers differing"] == 0  # a rerun is bit for bit
    assert s["false_alarm_triples"] == 1 and len(s["seeds"]["reference"]) == 4
    entry = json.loads((tmp_path / "out/quick-exact.json").read_text())["machines"]
    assert list(entry) == [s["fingerprint_id"]]
    _, z, q_max = load_statistical(tmp_path / "out/quick.csv")
    assert z == pytest.approx(s["z"]) and q_max == pytest.approx(s["q_max"])
    assert "| peek_test: paper |" in (tmp_path / "out/power.md").read_text()
    # the paired test: the reference episodes and the limits set on null runs (the reference
    # step on the check's 3 seeds and 3 of the pool's, 6 variants each: 36 runs), the
    # unperturbed grid passing
    limits = load_limits(tmp_path / "out/quick-paired.json")
    assert limits["null_runs"] == 36 and limits["episodes_file"] == "quick-episodes.csv.gz"
    assert len(pd.read_csv(tmp_path / "out/quick-episodes.csv.gz")) == 6 * 6 * 3
    assert not table.loc[0, "paired: caught"] and s["paired"]["null_seeds"][:3] == [3007, 2111, 2010]
    # the cached grids are reused: a second call trains nothing
    before = sorted(p.stat().st_mtime for p in (tmp_path / "work").rglob("runs.csv"))
    power.check_power(tmp_path / "work", tmp_path / "out", machine_fingerprint(1, "fused"),
                      pool_size=10, grid_file=grid, say=lambda *a: None)
    assert sorted(p.stat().st_mtime for p in (tmp_path / "work").rglob("runs.csv")) == before


def test_each_run_records_its_machine_and_its_summary_the_fingerprint(tmp_path):
    import io
    from contextlib import redirect_stdout

    out = tmp_path / "run"
    assert main(["train", "--case", "case1", "--exploration", "restricted", "--sync", "vanilla",
                 "--seed", "1", "--episodes", "3", "--out", str(out), "--quiet"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["machine"] == machine_fingerprint(info["threads"], info["step"])
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["ground-truth", "case1", "--json"]) == 0
    (tmp_path / "gt.json").write_text(buf.getvalue())
    assert main(["summarize", "--run-dir", str(out), "--ground-truth", str(tmp_path / "gt.json"),
                 "--out", str(tmp_path / "s")]) == 0
    runs = pd.read_csv(tmp_path / "s/runs.csv")
    assert runs["fingerprint"].tolist() == [fingerprint_id(info["machine"])]


def test_a_count_that_never_moved_gets_half_a_count_of_spread_unless_it_is_zero():
    pool = _runs(seeds=range(100, 110))
    pool["sync_regular"] = 10.0  # by chance the same in every reference seed
    ref = statistical_reference(pool)
    sd = dict(zip(ref["metric"], ref["sd"], strict=True))
    assert sd["sync_regular"] == 0.5 and sd["sync_fast"] == 0.0  # 0: structural, exact
    now = _runs(seeds=(1, 2, 3)).assign(sync_regular=11.0)
    for m in METRICS:
        if m != "sync_regular":
            now[m] = ref.loc[ref["metric"] == m, "reference"].iloc[0]
    t, _ = check_statistical(now, ref, z=4.0, q_max=100)
    assert t["pass"].all()  # one count off: 1 / (0.5 sqrt(1/3 + 1/10)) = 3.0 standard errors
    t, _ = check_statistical(now.assign(sync_regular=13.0), ref, z=4.0, q_max=100)
    assert t.loc[~t["pass"], "metric"].tolist() == ["sync_regular"]


def test_a_foreign_summary_writes_no_exact_reference(tmp_path, capsys):
    s = tmp_path / "runs.csv"
    _runs(fingerprint="not-this-machine").to_csv(s, index=False)
    out = tmp_path / "exact.json"
    assert main(["check", "--summary", str(s), "--write-exact", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not all trained on this machine" in err[0]
    assert not out.exists()
