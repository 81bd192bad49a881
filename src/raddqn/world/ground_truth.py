"""Ground truth for a case: the paper's Dijkstra path and the exact optimum of the agent's objective.

Two different notions of "the best path" are computed here, and they may disagree (that is a
finding about the paper's set-up, not a bug):

``dijkstra`` (paper section II-C, "Finding ground-truth")
    The floor is turned into a graph: free cells are vertices, the 8 neighbours of a cell are
    joined by edges, and an edge weighs the mean of its two cells' exposures (inverse-square
    law, paper eq. 2 without the exit term). The minimum-exposure path from S to E is found
    with networkx's Dijkstra. Every tied optimal path is enumerated too (paper section III,
    Case V: "two possible solution exists regarding the optimal path").
``optimum`` (paper sections II-B-1, II-B-2 and II-B-3)
    The largest discounted return sum_t gamma^t r_{t+1} the agent can actually collect under the
    environment's rules (no revisits, no source cells, at most ``max_moves + 1`` moves, the
    episode ends on entering E) with the environment's reward (:mod:`raddqn.world.reward`). This is
    what a Q-learner with discount gamma maximises.

All exposure and reward numbers come from :mod:`raddqn.world.reward`; nothing is re-derived here.
Cells are paper-frame ``(x, y)`` tuples in the graph and ``[x, y]`` lists in the results, which
are plain JSON-serialisable Python objects. ``docs/fidelity.md``, row "ground truth".
"""

from __future__ import annotations

import math
import time
from typing import Any

import networkx as nx
import numpy as np

from .budgets import DEFAULT_NODE_BUDGET, DEFAULT_TIME_BUDGET
from .cases import Case
from .grid import ACTIONS, MAX_MOVES, neighbour_table
from .reward import (
    GAMMA,
    RewardConfig,
    discounted_return,
    exposure_field,
    objective,
    path_exposure,
    path_rewards,
    reward_field,
)

__all__ = ["graph", "dijkstra", "optimum", "ground_truth"]

#: Relative tolerance under which two path exposures count as tied.
TIE_RTOL = 1e-9
#: Most entries (history states x moves left) of one relaxation table of the branch and bound:
#: a longer history is used only while its table fits (memory and build time on big floors)
HISTORY_ENTRIES_MAX = 10_000_000
#: Most tied optimal Dijkstra paths listed (``n_optimal`` still counts all of them).
MAX_LISTED_PATHS = 1000

Cell = tuple[int, int]


def _cells(path) -> list[list[int]]:
    return [[int(x), int(y)] for x, y in path]


def _summary(case: Case, path, cfg: RewardConfig, gamma: float) -> dict[str, Any]:
    """Return, discounted return and reward per step of a cell path under the env reward."""
    r = path_rewards(case, path, cfg)
    steps = len(path) - 1
    total = float(np.sum(r))
    return {
        "steps": steps,
        "return": total,
        "discounted_return": discounted_return(r, gamma),
        "reward_per_step": total / steps if steps else 0.0,
    }


# -- paper section II-C: the Dijkstra ground truth ---------------------------------------------

def graph(case: Case, gamma_const: float = 1.0) -> nx.Graph:
    """The floor as a weighted graph (paper section II-C, "Finding ground-truth").

    Nodes are the free cells ``(x, y)`` (every cell but the sources and walls), each with its
    ``exposure``; edges join 8-neighbours and weigh the mean of the two cells' exposures
    (attribute ``weight``).
    """
    field = exposure_field(case, gamma_const)
    passable = case.passable()
    g = nx.Graph()
    for y in range(case.height):
        for x in range(case.width):
            if passable[y, x]:
                g.add_node((x, y), exposure=float(field[y, x]))
    for (x, y) in list(g.nodes):
        for dx, dy in ACTIONS:
            v = (x + dx, y + dy)
            if v in g and (x, y) < v:
                g.add_edge((x, y), v, weight=(field[y, x] + field[v[1], v[0]]) / 2.0)
    return g


def _tied_dag(g: nx.Graph, s: Cell, e: Cell) -> nx.DiGraph:
    """The edges that lie on some minimum-exposure S-E path, directed from S towards E.

    An edge u-v is tight when d_S(u) + w(u, v) + d_E(v) equals the minimum within
    :data:`TIE_RTOL` (mirrored paths add the same numbers in another order). Exposure is
    positive wherever there is a source, so tight edges strictly increase d_S and form a DAG;
    with no source at all every weight is zero, and ties are then broken by fewest moves.
    """
    d_s = nx.single_source_dijkstra_path_length(g, s)
    d_e = nx.single_source_dijkstra_path_length(g, e)
    best = d_s[e]
    tol = TIE_RTOL * max(abs(best), 1e-300)
    hops = nx.single_source_shortest_path_length(g, s)
    dag = nx.DiGraph()
    dag.add_node(s)
    for u, v, w in g.edges(data="weight"):
        for a, b in ((u, v), (v, u)):
            if a not in d_s or b not in d_e:
                continue
            if abs(d_s[a] + w + d_e[b] - best) > tol:
                continue
            if w <= tol and hops[b] != hops[a] + 1:  # zero-weight edges (no sources)
                continue
            dag.add_edge(a, b)
    return dag


def _count_paths(dag: nx.DiGraph, s: Cell, e: Cell) -> int:
    count = {s: 1}
    for u in nx.topological_sort(dag):
        if u == s:
            continue
        count[u] = sum(count.get(p, 0) for p in dag.predecessors(u))
    return count.get(e, 0)


def dijkstra(
    case: Case, reward: RewardConfig | None = None, gamma: float = GAMMA,
    max_moves: int = MAX_MOVES,
) -> dict[str, Any]:
    """The paper's ground truth (paper section II-C): the minimum-exposure path by Dijkstra.

    Returns a dict with ``path`` (networkx's Dijkstra path, ``[x, y]`` cells), ``exposure`` (sum
    of its edge weights), ``steps``, ``n_optimal`` (how many distinct paths reach the same
    minimum exposure, within a relative 1e-9), ``paths`` (those paths, sorted, at most
    :data:`MAX_LISTED_PATHS`), and, under the environment's reward ``reward`` (default
    :class:`RewardConfig`), ``return``, ``discounted_return`` (discount ``gamma``) and
    ``reward_per_step`` (return / steps, the paper's convergence metric, section II-B-3).
    ``within_move_limit`` says whether an agent could walk it (at most ``max_moves + 1``
    moves).
    """
    cfg = reward or RewardConfig()
    g = graph(case, cfg.gamma_const)
    s, e = case.start, case.exit
    if s not in g or e not in g or not nx.has_path(g, s, e):
        raise ValueError(f"case '{case.id}': no path from S {list(s)} to E {list(e)}")
    path = nx.dijkstra_path(g, s, e, weight="weight")
    dag = _tied_dag(g, s, e)
    n_opt = _count_paths(dag, s, e)
    tied = []
    for p in nx.all_simple_paths(dag, s, e):
        tied.append(p)
        if len(tied) >= MAX_LISTED_PATHS:
            break
    tied.sort()
    out: dict[str, Any] = {
        "path": _cells(path),
        "exposure": path_exposure(case, path, cfg.gamma_const),
        "n_optimal": int(n_opt),
        "paths": [_cells(p) for p in tied],
    }
    out.update(_summary(case, path, cfg, gamma))
    out["within_move_limit"] = out["steps"] <= max_moves + 1
    return out


# -- paper sections II-B-1 to II-B-3: the exact optimum of the agent's objective -----------

def _dp_bounds(case: Case, rew: np.ndarray, gamma: float, horizon: int) -> np.ndarray:
    """``V[k, c]``: best discounted return from cell c reaching E within k moves, revisits
    allowed except S (a relaxation: an upper bound on every simple path). ``-inf`` where E is
    out of reach; ``V[k, E] = 0`` (the episode has ended)."""
    c = case.n_cells
    nbr = neighbour_table(case.width, case.height)
    s, e = case.cell(case.start), case.cell(case.exit)
    ok = (nbr >= 0)
    tgt = np.where(ok, nbr, 0)
    ok &= case.passable().ravel()[tgt] & (tgt != s)
    r_t = np.where(ok, rew[tgt], -np.inf)
    v = np.full((horizon + 1, c), -np.inf)
    v[:, e] = 0.0
    for k in range(1, horizon + 1):
        q = r_t + gamma * v[k - 1][tgt]
        q[~ok] = -np.inf
        v[k] = q.max(axis=1)
        v[k, e] = 0.0
    return v


def _moves(case: Case) -> list[list[int]]:
    """Passable targets of each cell (never S, which counts as visited from the start)."""
    nbr = neighbour_table(case.width, case.height)
    s = case.cell(case.start)
    ok = case.passable().ravel()
    out: list[list[int]] = []
    for c in range(nbr.shape[0]):
        out.append([int(t) for t in nbr[c] if t >= 0 and t != s and ok[t]])
    return out


def _history_bounds(
    moves: list[list[int]], rew: np.ndarray, passable: np.ndarray, e: int, gamma: float,
    horizon: int, m: int, max_entries: float = math.inf
) -> tuple[dict[tuple[int, ...], int], list[list[float]]] | None:
    """A tighter relaxation for the branch and bound: the DP of :func:`_dp_bounds` over states
    made of the last ``m`` cells of the walk, so that a walk never re-enters any of its last
    ``m`` cells (no cycles of length <= m; the no-revisit rule forbids all cycles).

    Returns ``(index, V)``: ``index`` maps a history (a tuple of ``m`` distinct successive
    cells) to its row and ``V[k][row]`` bounds the discounted return still to come from that
    state with k moves left; None where the table would hold more than ``max_entries``
    numbers. ``passable`` is :meth:`Case.passable`, flattened.
    """
    states: list[tuple[int, ...]] = [(c,) for c in range(len(moves)) if passable[c]]
    for _ in range(m - 1):
        states = [h + (d,) for h in states if h[-1] != e for d in moves[h[-1]] if d not in h]
    if len(states) * (horizon + 1) > max_entries:
        return None
    index = {h: i for i, h in enumerate(states)}
    n_states = len(states)
    succ = np.zeros((n_states, 8), dtype=np.int64)
    gain = np.full((n_states, 8), -np.inf)
    for i, h in enumerate(states):
        if h[-1] == e:
            continue
        for j, d in enumerate(moves[h[-1]]):
            if d not in h:
                succ[i, j] = index[(h + (d,))[1:] if m > 1 else (d,)]
                gain[i, j] = rew[d]
    at_exit = np.array([h[-1] == e for h in states])
    v = np.full((horizon + 1, n_states), -np.inf)
    v[:, at_exit] = 0.0
    for k in range(1, horizon + 1):
        v[k] = (gain + gamma * v[k - 1][succ]).max(axis=1)
        v[k, at_exit] = 0.0
    return index, v.tolist()


#: Length of the walk history in the branch and bound's relaxation (no cycles up to this).
HISTORY = 4


def optimum(
    case: Case,
    reward: RewardConfig | None = None,
    gamma: float = GAMMA,
    max_moves: int = MAX_MOVES,
    node_budget: int = DEFAULT_NODE_BUDGET,
    time_budget: float | None = DEFAULT_TIME_BUDGET,
) -> dict[str, Any]:
    """The exact optimum of the agent's objective (paper sections II-B-1 to II-B-3).

    Maximises the discounted return sum_t gamma^t r_{t+1} (env reward ``reward``, default
    :class:`RewardConfig`) over episodes that reach E with no revisits, no source cells and at
    most ``max_moves + 1`` moves (a win on the last move counts).

    Method: a dynamic programme over (cell, moves left) that ignores the no-revisit rule gives
    an upper bound ``upper_bound`` and a best walk; when that walk is a simple path it is the
    optimum (``method`` "dp"). Otherwise an exact depth-first branch and bound runs over simple
    paths (``method`` "branch-and-bound"): a prefix is cut when its value so far plus
    gamma^t times a bound on the rest cannot beat the best episode found, the bound being the
    same DP over states made of the last :data:`HISTORY` cells (so it cannot oscillate), and a
    prefix is also cut when another prefix ending in the same cell with the same set of visited
    cells (hence the same number of moves and the same possible futures) scored at least as
    much. The relaxation's history is shortened where its table would exceed
    :data:`HISTORY_ENTRIES_MAX` numbers (big floors; a looser bound, the same optimum).

    If the search would expand more than ``node_budget`` nodes, or run longer than
    ``time_budget`` seconds (None: no limit; the relaxation tables are built first and count
    towards it), it stops and returns the best episode found with ``certified`` False, never a
    silent approximation: then ``upper_bound`` is the largest bound of the prefixes it left
    unexplored (at most the DP's), the optimum lies between ``discounted_return`` and
    ``upper_bound``, ``gap`` is their difference relative to ``|discounted_return|`` and
    ``stopped`` says which budget ended it ("node budget N" or "time budget S s").

    Returns ``path``, ``discounted_return``, ``return``, ``steps``, ``reward_per_step``,
    ``certified``, ``upper_bound``, ``method`` and ``nodes`` (search nodes expanded), and
    ``gap`` and ``stopped`` where not certified.
    """
    start = time.perf_counter()
    cfg = reward or RewardConfig()
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma}")
    if max_moves < 0:
        raise ValueError(f"max_moves must be >= 0, got {max_moves}")
    horizon = max_moves + 1
    n = case.grid_size
    rew = reward_field(case, cfg).ravel()
    s, e = case.cell(case.start), case.cell(case.exit)
    v = _dp_bounds(case, rew, gamma, horizon)
    ub = float(v[horizon, s])
    if not math.isfinite(ub):
        raise ValueError(f"case '{case.id}': E cannot be reached from S within {horizon} moves")
    moves = _moves(case)

    # Greedy walk on the DP values: exact when it visits no cell twice.
    walk, k, c = [s], horizon, s
    while c != e:
        c = max(moves[c], key=lambda t, k=k: rew[t] + gamma * v[k - 1, t])
        walk.append(c)
        k -= 1
    nodes, stopped = 0, None
    if len(set(walk)) == len(walk):
        best_path, certified, method = walk, True, "dp"
    else:
        method = "branch-and-bound"
        deadline = None if time_budget is None else start + time_budget
        best_path, open_bound, nodes, stopped = _branch_and_bound(
            case, moves, rew, gamma, horizon, node_budget, cfg.gamma_const, deadline)
        certified = stopped is None
        if not certified:
            stopped = (f"node budget {node_budget}" if stopped == "nodes"
                       else f"time budget {time_budget:g} s")
    cells = [(c % n, c // n) for c in best_path]
    out: dict[str, Any] = {"path": _cells(cells)}
    out.update(_summary(case, cells, cfg, gamma))
    if not certified:
        best = out["discounted_return"]
        ub = max(best, min(ub, open_bound))
    out.update({"certified": bool(certified), "upper_bound": ub, "method": method,
                "nodes": int(nodes)})
    if not certified:
        out.update({"gap": (ub - best) / max(abs(best), 1e-12), "stopped": stopped})
    return out


def _branch_and_bound(
    case: Case,
    moves: list[list[int]],
    rew: np.ndarray,
    gamma: float,
    horizon: int,
    node_budget: int,
    gamma_const: float = 1.0,
    deadline: float | None = None,
) -> tuple[list[int], float, int, str | None]:
    """Exact depth-first branch and bound over simple S-E paths of at most ``horizon`` moves
    (see :func:`optimum`). Returns (best path as flat cells, the largest bound of the prefixes
    left unexplored (-inf when none), nodes expanded, None when the search finished or
    "nodes"/"time" for the budget that stopped it)."""
    s, e = case.cell(case.start), case.cell(case.exit)
    ok = case.passable().ravel()
    tables = []
    for m in range(1, HISTORY + 1):
        t = _history_bounds(moves, rew, ok, e, gamma, horizon, m,
                            HISTORY_ENTRIES_MAX if m > 1 else math.inf)
        if t is None:
            break
        tables.append(t)
    depth = len(tables)
    rl = rew.tolist()
    gp = [gamma**t for t in range(horizon + 2)]
    best_value, best_path = -math.inf, None
    # Incumbent: the Dijkstra path when it fits the move limit (a feasible episode).
    g = graph(case, gamma_const)
    seed = [case.cell(p) for p in nx.dijkstra_path(g, case.start, case.exit)]
    if len(seed) - 1 <= horizon:
        best_value, best_path = discounted_return(rew[seed[1:]], gamma), seed
    eps = 1e-12 * max(1.0, abs(tables[0][1][horizon][tables[0][0][(s,)]]))
    seen: dict[int, float] = {}  # (cell, visited set) -> best value so far
    width = len(moves)
    path = [s]
    nodes = 0
    stopped: str | None = None
    open_bound = -math.inf  # the largest bound of a prefix the search did not explore

    def dfs(t: int, value: float, visited: int, own_bound: float) -> None:
        # ``path`` holds t + 1 cells; ``value`` is the discounted return of its t moves.
        nonlocal best_value, best_path, nodes, stopped, open_bound
        nodes += 1
        if nodes > node_budget:
            stopped = "nodes"
        elif deadline is not None and not nodes & 1023 and time.perf_counter() > deadline:
            stopped = "time"
        if stopped:
            open_bound = max(open_bound, own_bound)
            return
        left = horizon - t - 1  # moves still allowed after the next one
        disc, disc_next = gp[t], gp[t + 1]
        m = min(depth, t + 2)
        index, table = tables[m - 1]
        row = table[left] if left >= 0 else None
        tail = tuple(path[-(m - 1):]) if m > 1 else ()
        kids = []
        for d in moves[path[-1]]:
            if visited >> d & 1:
                continue
            val = value + disc * rl[d]
            if d == e:
                if val > best_value + eps:
                    best_value, best_path = val, path + [e]
                continue
            if left <= 0:
                continue
            bound = val + disc_next * row[index[tail + (d,)]]
            if bound > best_value + eps:
                kids.append((bound, d, val))
        kids.sort(reverse=True)
        for bound, d, val in kids:
            if stopped:  # kids are sorted: this one has the largest bound of those left
                open_bound = max(open_bound, bound)
                return
            if bound <= best_value + eps:
                return
            nv = visited | (1 << d)
            key = nv * width + d
            old = seen.get(key)
            if old is not None and old >= val:
                continue
            seen[key] = val
            path.append(d)
            dfs(t + 1, val, nv, bound)
            path.pop()

    dfs(0, 0.0, 1 << s, math.inf)
    if best_path is None:
        raise ValueError(f"case '{case.id}': no episode reaching E within {horizon} moves was "
                         f"found (node budget {node_budget})")
    return best_path, open_bound, nodes, stopped


def ground_truth(case: Case, hyper=None, node_budget: int = DEFAULT_NODE_BUDGET,
                 time_budget: float | None = DEFAULT_TIME_BUDGET) -> dict[str, Any]:
    """Both ground truths of a case (paper sections II-B and II-C) for the objective of runs
    trained with ``hyper`` (any object with ``reward_config()``, ``gamma`` and ``max_moves``,
    such as :class:`raddqn.agent.hyper.Hyper`; None: the defaults, the release's reward,
    :data:`~raddqn.world.reward.GAMMA` and :data:`~raddqn.world.grid.MAX_MOVES`),
    JSON-serialisable: ``{"case": id, "objective": the fields of
    :data:`~raddqn.world.reward.OBJECTIVE_FIELDS`, "dijkstra": dijkstra(...), "optimum":
    optimum(...)}``; ``node_budget`` and ``time_budget`` bound the optimum's search
    (:func:`optimum`; their defaults: :mod:`raddqn.world.budgets`)."""
    reward = hyper.reward_config() if hyper is not None else RewardConfig()
    gamma = hyper.gamma if hyper is not None else GAMMA
    max_moves = hyper.max_moves if hyper is not None else MAX_MOVES
    return {
        "case": case.id,
        "objective": objective(reward, gamma, max_moves),
        "dijkstra": dijkstra(case, reward, gamma, max_moves),
        "optimum": optimum(case, reward, gamma, max_moves, node_budget, time_budget),
    }
