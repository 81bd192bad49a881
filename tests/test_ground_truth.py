"""Ground truth (paper sections II-B and II-C) and the reconstructed cases III-V (section III)."""

from __future__ import annotations

import json
import math
from itertools import pairwise

import networkx as nx
import numpy as np
import pytest

from raddqn.world.cases import Case, case_from_dict, load_catalogue
from raddqn.world.core import ACTIONS
from raddqn.world.ground_truth import dijkstra, graph, ground_truth, optimum
from raddqn.world.reward import (
    RewardConfig,
    discounted_return,
    exposure_field,
    path_exposure,
    path_rewards,
)

CATALOGUE = load_catalogue()
DIAGONAL = [[i, 9 - i] for i in range(10)]  # the S-E anti-diagonal x + y = 9


@pytest.fixture(scope="module")
def truths() -> dict[str, dict]:
    return {cid: ground_truth(case) for cid, case in CATALOGUE.items()}


def _is_episode(case: Case, path, max_moves: int = 30) -> bool:
    """A path the environment accepts as a win: S to E by 8-neighbour moves, no revisits, no
    source cells, E only at the end, at most max_moves + 1 moves."""
    cells = [tuple(c) for c in path]
    sources = {s.pos for s in case.sources}
    n = case.grid_size
    return (
        cells[0] == case.start
        and cells[-1] == case.exit
        and case.exit not in cells[:-1]
        and len(set(cells)) == len(cells)
        and not sources & set(cells)
        and all(0 <= x < n and 0 <= y < n for x, y in cells)
        and all((b[0] - a[0], b[1] - a[1]) in ACTIONS for a, b in pairwise(cells))
        and 1 <= len(cells) - 1 <= max_moves + 1
    )


def _headings(path) -> list[tuple[int, int]]:
    return [(b[0] - a[0], b[1] - a[1]) for a, b in pairwise(path)]


def _mirror(c) -> list[int]:
    """Reflection about the S-E diagonal x + y = 9: (x, y) -> (9 - y, 9 - x)."""
    return [9 - c[1], 9 - c[0]]


def _brute_force(case: Case, cfg: RewardConfig, gamma: float, max_moves: int):
    """Best discounted return over every simple S-E path of at most max_moves + 1 moves."""
    n, sources = case.grid_size, {s.pos for s in case.sources}
    best, best_path, count = -math.inf, None, 0

    def walk(path: list[tuple[int, int]]) -> None:
        nonlocal best, best_path, count
        if path[-1] == case.exit:
            count += 1
            v = discounted_return(path_rewards(case, path, cfg), gamma)
            if v > best:
                best, best_path = v, list(path)
            return
        if len(path) - 1 == max_moves + 1:
            return
        x, y = path[-1]
        for dx, dy in ACTIONS:
            c = (x + dx, y + dy)
            if 0 <= c[0] < n and 0 <= c[1] < n and c not in sources and c not in path:
                path.append(c)
                walk(path)
                path.pop()

    walk([case.start])
    return best, best_path, count


def _tiny(n: int, sources: list[tuple[tuple[int, int], float]]) -> Case:
    return case_from_dict({
        "title": "tiny", "provenance": "test", "grid_size": n, "start": [0, n - 1],
        "exit": [n - 1, 0],
        "sources": [{"name": f"S{i + 1}", "pos": list(p), "strength": s}
                    for i, (p, s) in enumerate(sources)],
    })


# -- the graph and Dijkstra (paper section II-C) -------------------------------------------------

def test_graph_has_free_cells_and_mean_exposure_edges():
    case = CATALOGUE["case1"]
    g = graph(case)
    f = exposure_field(case)
    assert set(g.nodes) == {(x, y) for x in range(10) for y in range(10)} - {(2, 2), (7, 7)}
    # king graph on 10 x 10 has 2*10*9 + 2*9*9 = 342 edges; each source removes its 8
    assert g.number_of_edges() == 342 - 2 * 8
    assert g.degree((0, 0)) == 3 and g.degree((5, 5)) == 8 and g.degree((2, 3)) == 7
    for u, v, w in g.edges(data="weight"):
        assert max(abs(u[0] - v[0]), abs(u[1] - v[1])) == 1
        assert w == pytest.approx((f[u[1], u[0]] + f[v[1], v[0]]) / 2, rel=1e-15)


def test_dijkstra_numbers_are_consistent(truths):
    for cid, case in CATALOGUE.items():
        d = truths[cid]["dijkstra"]
        path = [tuple(c) for c in d["path"]]
        g = graph(case)
        assert d["exposure"] == pytest.approx(
            nx.dijkstra_path_length(g, case.start, case.exit), rel=1e-12)
        assert d["exposure"] == pytest.approx(path_exposure(case, path), rel=1e-12)
        assert d["steps"] == len(path) - 1
        r = path_rewards(case, path)
        assert d["return"] == pytest.approx(r.sum(), rel=1e-12)
        assert d["discounted_return"] == pytest.approx(discounted_return(r, 0.9), rel=1e-12)
        assert d["reward_per_step"] == pytest.approx(d["return"] / d["steps"], rel=1e-12)
        assert d["n_optimal"] >= 1 and d["path"] in d["paths"]
        for p in d["paths"]:  # every tied path is a minimum-exposure path
            assert path_exposure(case, p) == pytest.approx(d["exposure"], rel=1e-9)


def test_ground_truth_is_json_serialisable(truths):
    assert json.loads(json.dumps(truths)) == truths
    assert truths["case1"]["case"] == "case1"


def test_no_source_floor_has_one_fewest_move_path():
    case = _tiny(10, [])
    d = dijkstra(case)
    assert d["exposure"] == 0.0 and d["n_optimal"] == 1 and d["path"] == DIAGONAL


def test_case1_dijkstra_is_the_diagonal(truths):
    d = truths["case1"]["dijkstra"]
    assert d["path"] == DIAGONAL and d["n_optimal"] == 1


def test_case2_dijkstra_leaves_the_diagonal_round_the_right_side(truths):
    case, d = CATALOGUE["case2"], truths["case2"]["dijkstra"]
    assert d["path"] != DIAGONAL
    sums = [x + y for x, y in d["path"]]
    # the sources (2, 2), (4, 4) lie below the diagonal (x + y < 9): the path keeps to the
    # other side, via the top and right walls, and really leaves the diagonal
    assert all(s >= 9 for s in sums) and max(sums) > 9
    assert all(s.pos[0] + s.pos[1] < 9 for s in case.sources)
    assert d["exposure"] < path_exposure(case, DIAGONAL)


# -- the reconstructed cases (paper section III-B-1) ---------------------------------------------

def test_case3_strong_source_near_S_and_the_route_moves_away_from_it(truths):
    case, d = CATALOGUE["case3"], truths["case3"]["dijkstra"]
    strong = max(case.sources, key=lambda s: s.strength)
    assert all(strong.strength > s.strength for s in case.sources if s is not strong)
    sx, sy = case.start
    assert max(abs(strong.pos[0] - sx), abs(strong.pos[1] - sy)) <= 3
    assert len(case.sources) == 3 and case.grid_size == 10
    dist = [math.dist(c, strong.pos) for c in d["path"]]
    # first move: to the neighbour of S farthest from the strong source ...
    free = [(sx + dx, sy + dy) for dx, dy in ACTIONS
            if 0 <= sx + dx < 10 and 0 <= sy + dy < 10
            and (sx + dx, sy + dy) not in {s.pos for s in case.sources}]
    assert dist[1] == pytest.approx(max(math.dist(c, strong.pos) for c in free))
    # ... then steadily away from it, never next to it
    assert all(b >= a for a, b in pairwise(dist[1:]))
    assert min(dist) > math.sqrt(2)


def test_case4_hot_near_E_cold_near_S_and_needs_diversions(truths):
    case, d = CATALOGUE["case4"], truths["case4"]["dijkstra"]
    f = exposure_field(case)

    def mean_near(p):
        return np.mean([f[y, x] for x in range(10) for y in range(10)
                        if max(abs(x - p[0]), abs(y - p[1])) <= 2 and np.isfinite(f[y, x])])

    assert len(case.sources) == 3
    assert mean_near(case.exit) > 5 * mean_near(case.start)
    h = _headings(d["path"])
    changes = sum(a != b for a, b in pairwise(h))
    assert changes >= 2 or d["path"] != DIAGONAL
    assert changes >= 2 and d["path"] != DIAGONAL  # it does both


#: Sources clustered tight round E (this project's earlier Case IV reconstruction): under the
#: discounted objective, staying near S pays more than exiting.
LINGER = case_from_dict({
    "title": "sources tight round E", "provenance": "test layout", "grid_size": 10,
    "start": [0, 9], "exit": [9, 0],
    "sources": [{"name": "S1", "pos": [6, 1], "strength": 5},
                {"name": "S2", "pos": [8, 3], "strength": 5},
                {"name": "S3", "pos": [4, 3], "strength": 5}]}, "linger")


def test_case4_optimum_exits_so_lingering_is_a_learning_failure(truths):
    """Paper Case IV asks whether the agent "opts to avoid exiting to remain in the
    low-radiation zone around the entrance". For case4 the exact optimum of the agent's own
    objective exits about as fast as the Dijkstra path, so a policy that stays near S has
    not learned the objective."""
    o, d = truths["case4"]["optimum"], truths["case4"]["dijkstra"]
    assert o["certified"]
    assert o["steps"] <= d["steps"] + 2
    assert o["discounted_return"] >= d["discounted_return"]


def test_an_optimum_can_linger_near_S():
    """With sources tight round E it does pay to avoid exiting: the certified optimum uses every
    allowed move (the win on move max_moves + 1 = 31 counts), unlike the Dijkstra path."""
    o, d = optimum(LINGER), dijkstra(LINGER)
    assert o["certified"] and o["method"] == "branch-and-bound"
    assert o["steps"] == 31 > d["steps"]
    assert o["discounted_return"] > d["discounted_return"]
    shorter = optimum(LINGER, max_moves=15)
    assert shorter["certified"] and shorter["steps"] <= 16
    assert shorter["discounted_return"] <= o["discounted_return"]


def test_case5_is_symmetric_about_the_SE_diagonal():
    case = CATALOGUE["case5"]
    assert _mirror(case.start) == list(case.start) and _mirror(case.exit) == list(case.exit)
    layout = sorted((tuple(s.pos), s.strength) for s in case.sources)
    assert sorted((tuple(_mirror(p)), st) for p, st in layout) == layout
    assert any(x + y == 9 for (x, y), _ in layout)  # one source blocks the diagonal
    assert len(case.sources) == 3
    f = exposure_field(case)
    assert np.allclose(f, f.T[::-1, ::-1], equal_nan=True)  # f[y, x] == f[9 - x, 9 - y]


def test_case5_has_two_optimal_paths_of_equal_exposure_and_length(truths):
    case, d = CATALOGUE["case5"], truths["case5"]["dijkstra"]
    assert d["n_optimal"] >= 2 and len(d["paths"]) == d["n_optimal"]
    assert len({len(p) for p in d["paths"]}) == 1
    assert {tuple(map(tuple, p)) for p in d["paths"]} == {
        tuple(tuple(_mirror(c)) for c in p) for p in d["paths"]}
    e = [path_exposure(case, p) for p in d["paths"]]
    assert max(e) - min(e) <= 1e-9 * max(e)


# -- the exact optimum of the agent's objective (paper sections II-B-1 to II-B-3) ---------------

def test_optimum_is_a_valid_certified_episode_no_worse_than_dijkstra(truths):
    for cid, case in CATALOGUE.items():
        d, o = truths[cid]["dijkstra"], truths[cid]["optimum"]
        assert _is_episode(case, o["path"]), cid
        assert o["certified"], cid
        r = path_rewards(case, o["path"])
        assert o["discounted_return"] == pytest.approx(discounted_return(r, 0.9), rel=1e-12)
        assert o["return"] == pytest.approx(r.sum(), rel=1e-12)
        assert o["steps"] == len(o["path"]) - 1
        assert o["reward_per_step"] == pytest.approx(o["return"] / o["steps"], rel=1e-12)
        assert d["within_move_limit"]
        assert o["discounted_return"] >= d["discounted_return"] - 1e-12, cid
        assert o["discounted_return"] <= o["upper_bound"] + 1e-9
        if o["method"] == "dp":  # the same arithmetic: equal to the last bit on every machine
            assert o["discounted_return"] == o["upper_bound"], cid


def test_discounted_return_is_horners_form_in_python_floats():
    """Bit for bit r_1 + g (r_2 + g (...)) with one multiply and one add per reward: no NumPy
    power or pairwise sum, whose rounding depends on the CPU's vector width."""
    rng = np.random.default_rng(5)
    for n in (0, 1, 7, 8, 9, 16, 31, 200):
        r = rng.normal(size=n) * 10.0
        for g in (0.9, 0.99, 1.0):
            want = 0.0
            for x in r[::-1]:
                want = float(x) + g * want
            assert discounted_return(r, g) == want
    assert discounted_return([1.0, 2.0, 3.0], 0.5) == 1.0 + 0.5 * (2.0 + 0.5 * 3.0)


@pytest.mark.parametrize(
    ("sources", "mode", "gamma", "max_moves", "method"),
    [
        ([((1, 2), 5.0)], "release", 0.9, 10, "dp"),
        ([((2, 0), 25.0)], "release", 0.9, 8, "branch-and-bound"),  # hot exit: lingers
        ([((3, 1), 100.0)], "paper", 0.9, 9, "branch-and-bound"),
        ([((1, 1), 5.0), ((2, 0), 1.0)], "release", 0.99, 9, None),
    ],
)
def test_optimum_equals_exhaustive_enumeration_on_4x4(sources, mode, gamma, max_moves, method):
    case, cfg = _tiny(4, sources), RewardConfig(mode=mode)
    o = optimum(case, cfg, gamma, max_moves)
    best, best_path, count = _brute_force(case, cfg, gamma, max_moves)
    assert count > 1000
    assert o["certified"] and _is_episode(case, o["path"], max_moves)
    assert o["discounted_return"] == pytest.approx(best, rel=1e-12, abs=1e-12)
    assert o["discounted_return"] <= o["upper_bound"] + 1e-12
    if method is not None:
        assert o["method"] == method


def test_optimum_equals_exhaustive_enumeration_on_random_tiny_floors():
    rng = np.random.default_rng(7)
    for _ in range(25):
        n = int(rng.integers(3, 5))
        cells = [(x, y) for x in range(n) for y in range(n) if (x, y) not in ((0, n - 1), (n - 1, 0))]
        picked = rng.choice(len(cells), int(rng.integers(1, 3)), replace=False)
        case = _tiny(n, [(cells[i], float(rng.choice([1, 5, 25, 100]))) for i in picked])
        cfg = RewardConfig(mode=str(rng.choice(["release", "paper"])))
        gamma, max_moves = float(rng.choice([0.5, 0.9, 1.0])), int(rng.integers(2, 8))
        best, _, count = _brute_force(case, cfg, gamma, max_moves)
        if count == 0:
            with pytest.raises(ValueError):
                optimum(case, cfg, gamma, max_moves)
            continue
        o = optimum(case, cfg, gamma, max_moves)
        assert o["certified"] and _is_episode(case, o["path"], max_moves)
        assert o["discounted_return"] == pytest.approx(best, rel=1e-12, abs=1e-12)


def test_optimum_out_of_budget_is_reported_honestly():
    case, full = LINGER, optimum(LINGER)
    o = optimum(case, node_budget=50)
    assert o["method"] == "branch-and-bound" and not o["certified"] and o["nodes"] > 50
    assert _is_episode(case, o["path"])
    assert o["discounted_return"] <= full["discounted_return"] + 1e-12
    assert full["discounted_return"] <= o["upper_bound"]


@pytest.mark.parametrize("budget", [2, 5, 20, 60, 200])
def test_a_stopped_search_brackets_the_optimum(budget):
    # on the hot-exit floor (branch and bound needed), each node budget stops the search
    # with a best path, an upper bound from the prefixes left open (never above the DP's) and
    # a gap; the certified optimum lies within
    full = optimum(LINGER)
    o = optimum(LINGER, node_budget=budget)
    assert full["certified"] and full["nodes"] > 200 and "gap" not in full
    assert not o["certified"] and o["stopped"] == f"node budget {budget}"
    assert o["discounted_return"] - 1e-12 <= full["discounted_return"] <= o["upper_bound"] + 1e-12
    assert o["upper_bound"] <= full["upper_bound"] + 1e-12  # the open bound, at most the DP's
    assert o["gap"] == pytest.approx((o["upper_bound"] - o["discounted_return"])
                                     / abs(o["discounted_return"]))


def test_the_time_budget_stops_the_search_and_says_so():
    from raddqn.world.families import draw_floor, family_of

    case = draw_floor(family_of("rooms-16"), 1000)[1]  # needs millions of nodes to certify
    o = optimum(case, max_moves=case.max_moves, node_budget=10 ** 9, time_budget=1e-9)
    assert not o["certified"] and o["stopped"] == "time budget 1e-09 s"
    assert 1024 <= o["nodes"] <= 2048  # the clock is read every 1024 nodes
    assert o["upper_bound"] >= o["discounted_return"] and o["gap"] >= 0


def test_a_shorter_history_loosens_the_bound_not_the_optimum(monkeypatch):
    import raddqn.world.ground_truth as gt

    full = optimum(LINGER)
    monkeypatch.setattr(gt, "HISTORY_ENTRIES_MAX", 1)  # only the one-cell DP fits
    short = optimum(LINGER)
    assert short["certified"] and short["path"] == full["path"]
    assert short["discounted_return"] == full["discounted_return"]
    assert short["nodes"] > full["nodes"]  # a looser bound cuts less


def test_optimum_rejects_an_unreachable_exit():
    with pytest.raises(ValueError, match="cannot be reached"):
        optimum(CATALOGUE["case1"], max_moves=7)  # E is 9 moves from S: 8 are not enough
