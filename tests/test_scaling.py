"""The ground truth's cost against the floor's size (raddqn.study.scaling), the figure drawn
from timings, and the introduction's claim of an exponential cost: its rule flips."""

import numpy as np
import pandas as pd
import pytest

from raddqn.cli import main
from raddqn.study.scaling import (
    CLAIM,
    MIN_SECONDS,
    exponential_claim,
    fit,
    measure,
    open_floor,
)


def _times(seconds_of, sides=(10, 16, 24, 32, 48, 64, 128), part="dijkstra"):
    return pd.DataFrame([{"part": part, "n": n, "grid_points": n * n,
                          "seconds": seconds_of(n * n), "machine": "test"} for n in sides])


def test_fit_recovers_a_power_law_and_an_exponential():
    f = fit(_times(lambda p: 2e-6 * p ** 1.3)).iloc[0]
    assert f["exponent"] == pytest.approx(1.3) and f["power_rss"] == pytest.approx(0, abs=1e-18)
    assert f["exponential_rss"] > 1
    g = fit(_times(lambda p: 1e-3 * np.exp(p / 4000))).iloc[0]
    assert g["rate"] == pytest.approx(1 / 4000) and g["exponential_rss"] < 1e-18 < g["power_rss"]


def test_the_claim_flips_with_the_shape_of_the_curve():
    assert exponential_claim(_times(lambda p: 2e-6 * p ** 1.3))[0] == "does not hold"
    assert exponential_claim(_times(lambda p: 1e-3 * np.exp(p / 4000)))[0] == "holds"
    # sizes faster than MIN_SECONDS do not count: too few left to judge
    fast = _times(lambda p: MIN_SECONDS / 10, sides=(10, 16, 24, 32))
    assert exponential_claim(fast)[0] == "not testable"
    # the other parts do not decide it
    other = _times(lambda p: 1e-3 * np.exp(p / 4000), part="optimum")
    assert exponential_claim(pd.concat([_times(lambda p: 2e-6 * p ** 1.3), other]))[0] \
        == "does not hold"


def test_open_floors_and_their_timings():
    c = open_floor(16)
    assert (c.width, c.height, c.max_moves, len(c.sources), len(c.walls)) == (16, 16, 48, 2, 0)
    assert c.start == (0, 15) and c.exit == (15, 0)
    t = measure(sizes=(6, 8), limit=0.0, say=lambda *a: None)  # every part stops after one size
    assert sorted(t["part"]) == ["dijkstra", "optimum", "tied paths"] and set(t["n"]) == {6}
    opt = t[t["part"] == "optimum"].iloc[0]
    assert opt["certified"] and (t["seconds"] > 0).all()
    t = measure(sizes=(6, 8), say=lambda *a: None)
    assert len(t) == 6 and set(t["grid_points"]) == {36, 64}


def test_the_commands_measure_draw_and_judge(tmp_path, capsys):
    timings = tmp_path / "t.csv"
    assert main(["scaling", "measure", "--sizes", "6", "8", "10", "--out", str(timings)]) == 0
    assert f'"{CLAIM}"' in capsys.readouterr().out
    png, data = tmp_path / "f.png", tmp_path / "f.csv.gz"
    assert main(["scaling", "figure", "--timings", str(timings), "--out", str(png),
                 "--data", str(data)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    d = pd.read_csv(data)
    assert set(d.loc[d["element"] == "x label", "text"]) == {"grid points P = N² (open N x N "
                                                             "floor)"}
    assert len(d[(d["element"] == "line") & d["label"].str.startswith("Dijkstra")]) >= 3
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    assert main(["scaling", "figure", "--timings", str(tmp_path / "bad.csv"), "--out",
                 str(png)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing columns part, n, grid_points, seconds" in err
