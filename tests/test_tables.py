import pandas as pd
import pytest

from raddqn.agent.hyper import VARIANTS, variant_label
from raddqn.study.compare import paper_check
from raddqn.study.tables import read_paper_table, table2, to_latex, to_markdown


def _runs(values, dnc=None):
    """Synthetic per-run summary: values[(exploration, sync)] = list over seeds."""
    rows = []
    for (e, s), vals in values.items():
        for i, v in enumerate(vals):
            rows.append({"case": "case1", "exploration": e, "sync": s, "seed": i,
                         "mean_reward_per_step": v, "greedy_discounted_return": 2 * v,
                         "dnc": bool(dnc and (e, s) in dnc and i < dnc[(e, s)])})
    return pd.DataFrame(rows)


VALUES = {v: [0.1 * k, 0.1 * k + 0.02, 0.1 * k + 0.04] for k, v in enumerate(VARIANTS)}


def test_table2_cells_are_seed_statistics_and_dnc_needs_a_majority():
    runs = _runs(VALUES, dnc={("restricted", "vanilla"): 2, ("restricted", "improvised"): 1})
    t = table2(runs, "mean_reward_per_step", ["case1"], 0.95, 2000, 0)
    assert list(zip(t["exploration"], t["sync"], strict=True)) == list(VARIANTS)
    r = t.iloc[1]
    assert r["mean"] == pytest.approx(0.12) and r["n_seeds"] == 3
    assert r["ci_low"] <= r["mean"] <= r["ci_high"]
    assert r["iqm"] == pytest.approx(0.12)
    dnc = dict(zip(zip(t["exploration"], t["sync"], strict=True), t["dnc"], strict=True))
    assert dnc[("restricted", "vanilla")] and not dnc[("restricted", "improvised")]
    g = table2(runs, "greedy_discounted_return", ["case1"])
    assert g.iloc[1]["mean"] == pytest.approx(0.24)


def test_markdown_bolds_the_best_non_dnc_variant():
    runs = _runs(VALUES, dnc={("restricted", "improvised"): 3})
    t = table2(runs, "mean_reward_per_step", ["case1"], 0.95, 2000, 0)
    md = to_markdown(t, "Table II", "a metric", 0.95, "DNC: rule.")
    row = next(ln for ln in md.splitlines() if ln.startswith("| Case I"))
    cells = [c.strip() for c in row.strip("|").split("|")][1:]
    assert cells[-1].startswith("DNC (0.52")  # best mean, but DNC: not bold
    assert cells[-2].startswith("**0.42") and sum(c.startswith("**") for c in cells) == 1
    tex = to_latex(t, "caption")
    assert r"\textbf{0.42" in tex and tex.count(r"\\") >= 2


def test_paper_table_and_paper_check(tmp_path):
    p = tmp_path / "paper.csv"
    p.write_text("case,exploration,sync,value\n"
                 + "".join(f"case1,{e},{s},{0.1 * k + 0.02:.2f}\n" for k, (e, s)
                           in enumerate(VARIANTS[:-1]))
                 + "case1,restricted,improvised,DNC\n")
    paper = read_paper_table(p)
    assert paper["paper_dnc"].tolist() == [False] * 5 + [True]
    runs = _runs(VALUES, dnc={("restricted", "improvised"): 3})
    t = table2(runs, "mean_reward_per_step", ["case1"], 0.95, 2000, 0)
    text, bad = paper_check(t, paper, 0.05)
    assert bad == 0 and "6 of 6 cells agree" in text
    t.loc[0, "mean"] = 0.5
    _, bad = paper_check(t, paper, 0.05)
    assert bad == 1


def test_comparison_has_no_best_variant_when_all_dnc_and_uses_only_paths_reaching_e():
    import json

    from raddqn.study.compare import paper_comparison

    runs = _runs(VALUES, dnc={v: 3 for v in VARIANTS})  # every cell DNC
    diag = json.dumps([[i, 9 - i] for i in range(10)])
    runs = runs.assign(greedy_won=runs["seed"] == 0, greedy_path=diag, greedy_frechet=0.0,
                       convergence_episode=100.0, moving_sd_late=0.1)
    # a walk that never reaches E may earn more than any exiting path: it must not count
    runs.loc[~runs["greedy_won"], "greedy_discounted_return"] = 99.0
    t = table2(runs, "mean_reward_per_step", ["case1"], 0.95, 200, 0)
    paper = pd.DataFrame({"case": "case1", "exploration": [e for e, _ in VARIANTS],
                          "sync": [s for _, s in VARIANTS], "value": "0.1", "paper": 0.1,
                          "paper_dnc": False})
    gt = {"case1": {"dijkstra": {"steps": 9, "exposure": 4.2, "discounted_return": 0.0,
                                 "path": [[i, 9 - i] for i in range(10)], "paths": []},
                    "optimum": {"steps": 9, "discounted_return": 2.0, "certified": True},
                    "grid_size": 10}}
    text = paper_comparison(runs, t, paper, gt, 0.95)
    assert "ours none (all DNC) (differ)" in text
    # tied best variants (the paper's six equal values) are listed in Table II's order, so the
    # text does not change with Python's string hashing from one process to the next
    tied = ", ".join(variant_label(v) for v in VARIANTS)
    assert f"best variant: paper {tied}, ours none" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| Case I | 9 |"))
    # best variant over the seed-0 paths only: restricted-improvised, 2 x 0.5 = 1.0 -> 0.50
    assert "1.000 (exp_r & S_improv; 1 of 3 reach E) | 0.50 |" in row
