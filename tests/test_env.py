"""``RadGrid-v0``: registration, API conformance, moves, rewards, episode end, noise, render.

Expected rewards and exposures are computed by hand in this file (inverse-square law written
out), not read from :mod:`raddqn.world.reward`.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import raddqn  # noqa: F401  (registers RadGrid-v0)
from raddqn.world.core import ACTION_NAMES, ACTIONS
from raddqn.world.env import RadGridEnv

# case1 of config/cases.yaml, written out: N = 10, S = (0, 9), E = (9, 0), two sources of 5.
N = 10
START, EXIT = (0, 9), (9, 0)
CASE1_SOURCES = [((2, 2), 5.0), ((7, 7), 5.0)]


def hand_exposure(p, sources=CASE1_SOURCES, gamma=1.0):
    return sum(gamma * s / ((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2) for q, s in sources)


def hand_reward(p, mode="release", n=1.0, gamma=1.0, sources=CASE1_SOURCES, exit_=EXIT):
    expo = hand_exposure(p, sources, gamma)
    if p == exit_:
        return n / 0.1 - expo
    d2 = (p[0] - exit_[0]) ** 2 + (p[1] - exit_[1]) ** 2
    return (n / d2 if mode == "release" else n / math.sqrt(d2)) - expo


def action(a, b):
    """Index of the move from cell ``a`` to the neighbouring cell ``b`` (paper frame)."""
    return ACTIONS.index((b[0] - a[0], b[1] - a[1]))


def walk(env, cells):
    """Step along ``cells`` (cells[0] is where the agent stands); list of step results."""
    out = []
    for a, b in zip(cells[:-1], cells[1:], strict=True):
        out.append(env.step(action(a, b)))
    return out


def one_hot(player, sources=CASE1_SOURCES, goal=EXIT, n=N):
    planes = np.zeros((2 + len(sources), n * n), dtype=np.float32)
    planes[0, player[1] * n + player[0]] = 1
    planes[1, goal[1] * n + goal[0]] = 1
    for i, (q, _) in enumerate(sources):
        planes[2 + i, q[1] * n + q[0]] = 1
    return planes.ravel()


def make(**kw):
    kw.setdefault("case", "case1")
    env = RadGridEnv(**kw)
    env.reset(seed=0)
    return env


# The anti-diagonal S -> E avoids case1's sources: 9 moves up-right, then the exit.
DIAGONAL = [(i, 9 - i) for i in range(10)]

# A 31-move snake on case1 that never reaches E and never gets stuck: row 9 to the right, row 8
# to the left, row 7 to the right as far as (6, 7) (the source S2 sits on (7, 7)), round S2
# and on.
SNAKE = (
    [(x, 9) for x in range(10)]
    + [(x, 8) for x in range(9, -1, -1)]
    + [(x, 7) for x in range(7)]
    + [(7, 6), (8, 6), (9, 6), (9, 5), (8, 5)]
)


# -- registration and API ---------------------------------------------------------------------
def test_make_after_import():
    env = gym.make("RadGrid-v0", case="case1")
    try:
        assert isinstance(env.unwrapped, RadGridEnv)
        assert env.observation_space.shape == (4 * N * N,)
        assert env.observation_space.dtype == np.float32
        assert env.action_space == gym.spaces.Discrete(8)
        obs, info = env.reset(seed=1)
        assert obs.shape == (400,) and info["position"] == START
        obs, r, term, trunc, info = env.step(0)
        assert env.observation_space.contains(obs)
    finally:
        env.close()
    env = gym.make("RadGrid-v0", case="v1")
    assert env.observation_space.shape == (500,)
    env.close()


def test_make_accepts_a_case_mapping():
    d = {"title": "t", "provenance": "p", "grid_size": 4, "start": [0, 0], "exit": [3, 3],
         "sources": [{"name": "a", "pos": [2, 1], "strength": 1}]}
    env = gym.make("RadGrid-v0", case=d)
    assert env.unwrapped.case.grid_size == 4
    assert env.observation_space.shape == (3 * 16,)
    env.close()


@pytest.mark.parametrize("kw", [{}, {"reward_mode": "paper", "n": 2.0, "gamma_const": 3.0},
                                {"case": "v3", "noise": False}])
def test_check_env(kw):
    wrapped = gym.make("RadGrid-v0", **{"case": "case1", **kw})
    env = wrapped.unwrapped
    assert isinstance(env, RadGridEnv)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*render.*")
        check_env(env)
    wrapped.close()


def test_bad_arguments():
    with pytest.raises(ValueError):
        RadGridEnv(render_mode="human")
    with pytest.raises(ValueError):
        RadGridEnv(reward_mode="eq2")
    with pytest.raises(ValueError):
        RadGridEnv(case="nope")


def test_actions_are_the_release_order_in_the_paper_frame():
    assert ACTIONS == ((0, -1), (0, 1), (-1, 0), (1, 0), (1, -1), (-1, -1), (1, 1), (-1, 1))
    assert ACTION_NAMES == ("up", "down", "left", "right", "up-right", "up-left",
                            "down-right", "down-left")
    # release (row, col) deltas, with row = y and col = x
    release = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, 1), (-1, -1), (1, 1), (1, -1)]
    assert ACTIONS == tuple((dc, dr) for dr, dc in release)


def test_each_action_moves_the_agent():
    # Reach (4, 5) along the diagonal; its neighbours are all free except (3, 6), where the
    # agent came from (down-left, now visited and masked).
    for a, (dx, dy) in enumerate(ACTIONS):
        env = make(noise=False)
        *_, info = walk(env, DIAGONAL[:5])[-1]
        assert info["position"] == (4, 5)
        assert info["action_mask"][a] == (ACTION_NAMES[a] != "down-left")
        if ACTION_NAMES[a] == "down-left":
            continue
        *_, info = env.step(a)
        assert info["position"] == (4 + dx, 5 + dy)
        assert info["action"] == a and info["invalid_action"] is False


# -- rewards ----------------------------------------------------------------------------------
def test_release_reward_hand_values():
    env = make()
    _, r, *_, info = env.step(action(START, (0, 8)))
    # (0, 8): d^2 to E = 81 + 64 = 145; to (2, 2): 4 + 36 = 40; to (7, 7): 49 + 1 = 50.
    assert r == pytest.approx(1 / 145 - (5 / 40 + 5 / 50), rel=1e-6)
    assert r == pytest.approx(-0.21810344827586, rel=1e-6)
    assert info["exposure"] == pytest.approx(0.225, rel=1e-6)
    _, r, *_, info = env.step(action((0, 8), (1, 7)))
    # (1, 7): d^2 to E = 64 + 49 = 113; to (2, 2): 1 + 25; to (7, 7): 36 + 0.
    assert r == pytest.approx(1 / 113 - 5 / 26 - 5 / 36, rel=1e-6)
    assert info["exposure"] == pytest.approx(5 / 26 + 5 / 36, rel=1e-6)


def test_release_reward_along_the_diagonal_and_exit():
    env = make()
    results = walk(env, DIAGONAL)
    for cell, (_, r, _, _, info) in zip(DIAGONAL[1:], results, strict=True):
        assert info["position"] == cell
        assert r == pytest.approx(hand_reward(cell), rel=1e-5, abs=1e-6)
        assert info["exposure"] == pytest.approx(hand_exposure(cell), rel=1e-6)
    # (1, 8): 1/128 - 10/37. Exit (9, 0): both sources at d^2 = 53: 10 - 10/53.
    assert results[0][1] == pytest.approx(1 / 128 - 10 / 37, rel=1e-6)
    _, r, term, trunc, info = results[-1]
    assert r == pytest.approx(10 - 10 / 53, rel=1e-6)
    assert r == pytest.approx(9.8113207547, rel=1e-6)
    assert info["exposure"] == pytest.approx(10 / 53, rel=1e-6)
    assert (term, trunc, info["won"], info["failure"], info["moves"]) == (True, False, True, "", 9)


def test_paper_reward_hand_values_n2_gamma3():
    env = make(reward_mode="paper", n=2.0, gamma_const=3.0)
    results = walk(env, DIAGONAL)
    _, r, *_ = results[0]
    # (1, 8): 2 / sqrt(128) - 3 * 10/37
    assert r == pytest.approx(2 / math.sqrt(128) - 30 / 37, rel=1e-6)
    for cell, (_, r, _, _, info) in zip(DIAGONAL[1:], results, strict=True):
        assert r == pytest.approx(hand_reward(cell, "paper", 2.0, 3.0), rel=1e-5, abs=1e-6)
        assert info["exposure"] == pytest.approx(hand_exposure(cell, gamma=3.0), rel=1e-6)
    _, r, term, _, info = results[-1]
    assert r == pytest.approx(2 / 0.1 - 30 / 53, rel=1e-6)
    assert info["exposure"] == pytest.approx(30 / 53, rel=1e-6)
    assert term and info["won"]


def test_paper_reward_default_n_and_gamma():
    env = make(reward_mode="paper")
    _, r, *_ = env.step(action(START, (0, 8)))
    assert r == pytest.approx(1 / math.sqrt(145) - 0.225, rel=1e-6)


def test_release_reward_with_n_and_gamma():
    env = make(n=2.0, gamma_const=3.0)
    _, r, *_ = env.step(action(START, (0, 8)))
    assert r == pytest.approx(2 / 145 - 3 * 0.225, rel=1e-6)


# -- masks ------------------------------------------------------------------------------------
def mask(*names):
    return np.array([n in names for n in ACTION_NAMES])


def test_mask_walls_visited_and_sources():
    env = RadGridEnv(case="case1")
    _, info = env.reset(seed=0)
    # S = (0, 9) is the top-left corner: only (0, 8), (1, 9) and (1, 8) are inside.
    np.testing.assert_array_equal(info["action_mask"], mask("up", "right", "up-right"))
    assert info["action_mask"].dtype == np.int8
    for _ in range(20):  # Gymnasium's own masked sampling takes the mask as it is
        assert info["action_mask"][env.action_space.sample(mask=info["action_mask"])] == 1
    *_, info = env.step(action(START, (1, 9)))
    # (1, 9): (0, 9) is the start (visited); y = 10 is off the grid.
    np.testing.assert_array_equal(info["action_mask"], mask("up", "right", "up-right", "up-left"))
    env.reset()
    res = walk(env, [(0, 9), (1, 8), (2, 7), (3, 6), (3, 5), (3, 4), (3, 3)])
    info = res[-1][-1]
    # (3, 3): (3, 4) visited, (2, 2) is source S1; the other six are open.
    np.testing.assert_array_equal(info["action_mask"], ~mask("down", "up-left"))
    *_, info = env.step(action((3, 3), (2, 3)))
    # (2, 3): (3, 3), (3, 4) visited; (2, 2) source; (1, 2), (1, 3), (1, 4), (2, 4), (3, 2) open.
    np.testing.assert_array_equal(info["action_mask"],
                                  mask("down", "left", "up-left", "down-left", "up-right"))


def test_mask_is_reset_with_the_episode():
    env = make()
    walk(env, [(0, 9), (0, 8), (1, 8)])
    _, info = env.reset()
    np.testing.assert_array_equal(info["action_mask"], mask("up", "right", "up-right"))
    assert info["moves"] == 0 and info["position"] == START


def test_invalid_action_takes_the_next_valid_one_in_index_order():
    env = make()
    # At S the valid moves are 0 (up), 3 (right), 4 (up-right).
    *_, info = env.step(1)  # down: off the grid -> 2 left invalid -> 3 right
    assert info["invalid_action"] is True and info["action"] == 3 and info["position"] == (1, 9)
    env.reset()
    *_, info = env.step(5)  # up-left -> 6, 7 invalid -> wraps round to 0 (up)
    assert info["invalid_action"] is True and info["action"] == 0 and info["position"] == (0, 8)
    env.reset()
    *_, info = env.step(4)
    assert info["invalid_action"] is False and info["action"] == 4 and info["position"] == (1, 8)
    # Onto a visited cell: from (2, 8), left is (1, 8), already visited -> 3 (right), (3, 8).
    env.step(action((1, 8), (2, 8)))
    _, r, *_, info = env.step(2)
    assert info["invalid_action"] is True and info["action"] == 3 and info["position"] == (3, 8)
    assert r == pytest.approx(hand_reward((3, 8)), rel=1e-6)


def test_invalid_action_onto_a_source_is_replaced():
    env = make()
    walk(env, [(0, 9), (1, 8), (2, 7), (3, 6), (3, 5), (3, 4), (3, 3)])
    *_, info = env.step(5)  # up-left of (3, 3) is the source (2, 2) -> 6 down-right (4, 4)
    assert info["invalid_action"] is True and info["action"] == 6 and info["position"] == (4, 4)


# -- episode end ------------------------------------------------------------------------------
def test_snake_is_a_valid_31_move_walk():
    assert len(SNAKE) == 32 and len(set(SNAKE)) == 32 and EXIT not in SNAKE
    assert all(q not in SNAKE for q, _ in CASE1_SOURCES)
    for a, b in zip(SNAKE[:-1], SNAKE[1:], strict=True):
        assert max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1


def test_move_limit_on_the_31st_move_not_the_30th():
    env = make()
    results = walk(env, SNAKE)
    for k, (_, r, term, trunc, info) in enumerate(results[:30], start=1):
        assert (term, trunc, info["failure"], info["moves"]) == (False, False, "", k), k
        assert info["position"] == SNAKE[k]
        assert r == pytest.approx(hand_reward(SNAKE[k]), rel=1e-5, abs=1e-6)
        assert info["action_mask"].any()
    _, r, term, trunc, info = results[30]
    assert (term, trunc) == (False, True)
    assert info["failure"] == "move_limit" and info["won"] is False and info["moves"] == 31
    assert info["position"] == (8, 5)
    assert r == pytest.approx(hand_reward((8, 5)), rel=1e-6)
    assert info["action_mask"].any()  # not a dead end: the move limit ended it
    with pytest.raises(RuntimeError):
        env.step(0)


def test_move_limit_follows_max_moves():
    env = make(max_moves=5)
    results = walk(env, SNAKE[:7])
    assert [tr for *_, tr, _ in results] == [False] * 5 + [True]
    assert results[-1][-1]["failure"] == "move_limit"


LONG_ROOM = {
    "title": "a corridor-like room: E is 31 moves from S",
    "provenance": "test fixture",
    "grid_size": 32,
    "start": [0, 0],
    "exit": [31, 0],
    "sources": [{"name": "far", "pos": [0, 31], "strength": 1.0}],
}


def test_win_on_exactly_the_31st_move_is_a_win():
    env = RadGridEnv(case=LONG_ROOM)
    env.reset(seed=3)
    path = [(x, 0) for x in range(32)]
    results = walk(env, path)
    for _, _, term, trunc, _info in results[:30]:
        assert not term and not trunc
    _, r, term, trunc, info = results[30]
    assert (term, trunc, info["won"], info["failure"], info["moves"]) == (True, False, True, "", 31)
    assert info["position"] == (31, 0)
    # exit: 1/0.1 - 1 / (31^2 + 31^2)
    assert r == pytest.approx(10 - 1 / (2 * 31**2), rel=1e-6)
    with pytest.raises(RuntimeError):
        env.step(3)


def test_walk_of_32_moves_in_the_long_room_fails_on_31():
    env = RadGridEnv(case=LONG_ROOM)
    env.reset(seed=3)
    path = [(x, 1 if x else 0) for x in range(32)]  # (0, 0) -> (1, 1) -> ... along y = 1
    results = walk(env, path)
    assert len(results) == 31
    _, _, term, trunc, info = results[30]
    assert (term, trunc, info["failure"], info["position"]) == (False, True, "move_limit", (31, 1))


def test_dead_end_all_neighbours_visited():
    env = make()
    path = [(0, y) for y in range(9, 0, -1)] + [(1, 1), (1, 0), (0, 0)]
    results = walk(env, path)
    for _, _, term, trunc, _ in results[:-1]:
        assert not term and not trunc
    _, r, term, trunc, info = results[-1]
    assert (term, trunc, info["failure"], info["won"]) == (False, True, "dead_end", False)
    assert info["position"] == (0, 0) and info["moves"] == 11
    assert not info["action_mask"].any()
    # (0, 0): d^2 to E = 81; to (2, 2): 8; to (7, 7): 98.
    assert r == pytest.approx(1 / 81 - 5 / 8 - 5 / 98, rel=1e-6)
    with pytest.raises(RuntimeError):
        env.step(0)


def test_dead_end_with_a_source_neighbour():
    corner = {"title": "source by the corner", "provenance": "test fixture",
              "sources": [{"name": "S1", "pos": [1, 1], "strength": 5},
                          {"name": "S2", "pos": [7, 7], "strength": 5}]}
    env = RadGridEnv(case=corner)
    env.reset(seed=0)
    path = [(0, y) for y in range(9, 0, -1)] + [(1, 0), (0, 0)]
    results = walk(env, path)
    assert results[-2][-1]["action_mask"][ACTION_NAMES.index("left")]
    assert not results[-2][3]
    _, r, term, trunc, info = results[-1]
    assert (term, trunc, info["failure"], info["moves"]) == (False, True, "dead_end", 10)
    sources = [((1, 1), 5.0), ((7, 7), 5.0)]
    assert r == pytest.approx(hand_reward((0, 0), sources=sources), rel=1e-6)
    assert r == pytest.approx(1 / 81 - 5 / 2 - 5 / 98, rel=1e-6)


def test_step_before_reset_raises():
    env = RadGridEnv(case="case1")
    with pytest.raises(RuntimeError):
        env.step(0)


# -- observations and noise -------------------------------------------------------------------
def test_reset_observation_is_exact_one_hot():
    env = RadGridEnv(case="case1")
    obs, _ = env.reset(seed=11)
    assert obs.dtype == np.float32 and obs.shape == (400,)
    assert set(np.unique(obs)) == {0.0, 1.0}
    np.testing.assert_array_equal(obs, one_hot(START))
    # player plane index y*N + x = 90; goal 100 + 9; sources 200 + 22 and 300 + 77
    assert np.flatnonzero(obs).tolist() == [90, 109, 222, 377]


def test_reset_observation_three_sources():
    env = RadGridEnv(case="v2")
    obs, _ = env.reset(seed=0)
    # v2: sources (0, 6), (9, 6), (6, 0)
    assert np.flatnonzero(obs).tolist() == [90, 109, 200 + 60, 300 + 69, 400 + 6]


def test_step_observation_noise_in_range():
    env = make()
    cells = [START, (1, 8), (2, 8), (3, 7)]
    for a, b in zip(cells[:-1], cells[1:], strict=True):
        obs, *_ = env.step(action(a, b))
        diff = obs.astype(np.float64) - one_hot(b)
        assert diff.min() >= 0.0 and diff.max() < 1 / N
        assert np.count_nonzero(diff) > 0.99 * diff.size
        # uniform over the whole of [0, 1/N): 400 draws, P(max < 0.09) = 0.9^400
        assert diff.max() > 0.9 / N and abs(diff.mean() - 0.5 / N) < 0.1 / N
        assert env.observation_space.contains(obs)
        assert np.argmax(obs[:100]) == b[1] * N + b[0]
    # the noise is fresh after every move
    obs2, *_ = env.step(action((3, 7), (4, 6)))
    assert not np.allclose(obs2 - one_hot((4, 6)), obs - one_hot((3, 7)))
    # a new episode starts clean
    obs, _ = env.reset()
    np.testing.assert_array_equal(obs, one_hot(START))


def test_noise_off_gives_exact_one_hot():
    env = make(noise=False)
    for a, b in zip(DIAGONAL[:-1], DIAGONAL[1:], strict=True):
        obs, *_ = env.step(action(a, b))
        np.testing.assert_array_equal(obs, one_hot(b))


def _noisy_run(seed, steps=4, reseed_each=False):
    env = RadGridEnv(case="case1")
    out = []
    env.reset(seed=seed)
    for _ in range(2):
        for a, b in zip(DIAGONAL[:steps], DIAGONAL[1:steps + 1], strict=True):
            out.append(env.step(action(a, b))[0])
        env.reset(seed=seed if reseed_each else None)
    return np.stack(out)


def test_same_seed_same_noise():
    a, b = _noisy_run(5), _noisy_run(5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, _noisy_run(6))
    # the episodes of one run draw different noise; reseeding repeats it
    assert not np.array_equal(a[:4], a[4:])
    c = _noisy_run(5, reseed_each=True)
    np.testing.assert_array_equal(c[:4], c[4:])
    np.testing.assert_array_equal(c[:4], a[:4])


def test_info_keys():
    env = RadGridEnv(case="case1")
    _, info = env.reset(seed=0)
    assert {"position", "action_mask", "exposure", "won", "failure", "moves"} <= set(info)
    assert info["position"] == (0, 9) and info["won"] is False and info["moves"] == 0
    *_, info = env.step(action(START, (1, 8)))
    assert {"position", "action_mask", "exposure", "won", "failure", "moves", "action",
            "invalid_action"} <= set(info)
    assert info["position"] == (1, 8)
    assert isinstance(info["position"][0], int) and isinstance(info["exposure"], float)
    assert info["action_mask"].shape == (8,)
    assert info["exposure"] == pytest.approx(10 / 37, rel=1e-6)
    # the mask in info is a copy, not a view of the state
    info["action_mask"][:] = False
    *_, info2 = env.step(action((1, 8), (2, 7)))
    assert info2["position"] == (2, 7)


# -- render -----------------------------------------------------------------------------------
def test_render_ansi():
    env = RadGridEnv(case="case1", render_mode="ansi")
    env.reset(seed=0)
    walk(env, [START, (1, 8), (2, 8)])
    text = env.render()
    assert isinstance(text, str)
    for ch in ("S", "E", "1", "2", "A", "o"):
        assert ch in text
    lines = text.splitlines()
    assert len(lines) == N + 1
    assert lines[0] == " 9 S . . . . . . . . ."
    assert lines[1] == " 8 . o A . . . . . . ."
    assert lines[2] == " 7 . . . . . . . 2 . ."
    assert lines[7] == " 2 . . 1 . . . . . . ."
    assert lines[9] == " 0 . . . . . . . . . E"
    assert lines[10] == "   0 1 2 3 4 5 6 7 8 9"
    assert text.count("A") == 1 and text.count("o") == 1


def test_render_none_without_mode():
    env = make()
    assert env.render() is None
