"""Walls, rectangular floors and shielding (issue 24 part 2): hand-computed values only."""

import math

import numpy as np
import pytest
import torch

from raddqn.world.cases import Case, Source, get_case, load_catalogue
from raddqn.world.core import ACTIONS, GridBatch, neighbour_table, render_ascii
from raddqn.world.env import RadGridEnv
from raddqn.world.ground_truth import dijkstra, optimum
from raddqn.world.reward import exposure_field
from raddqn.world.shielding import crossed_cells, transmission_factors, wall_count


def floor(walls=(), sources=((0, 0, 1.0),), size=(5, 5), start=(0, 4), exit_=(4, 0), t=None,
          max_moves=None):
    w, h = size
    return Case("f", "test floor", w, start, exit_,
                tuple(Source(f"s{i}", (x, y), s) for i, (x, y, s) in enumerate(sources)),
                walls=frozenset(walls), rows=0 if w == h else h, transmission=t,
                max_moves=max_moves)


# -- the traversal -------------------------------------------------------------------------

def test_a_straight_line_crosses_the_cells_between():
    assert list(crossed_cells((0, 0), (3, 0))) == [(1, 0), (2, 0)]
    assert list(crossed_cells((2, 5), (2, 2))) == [(2, 4), (2, 3)]
    assert list(crossed_cells((0, 0), (1, 0))) == []  # neighbours: nothing between


def test_a_line_through_a_corner_steps_diagonally():
    # (0,0) -> (2,2) passes exactly through the corners (0.5, 0.5) and (1.5, 1.5): only (1, 1)
    # has an interior on the line; (1, 0) and (0, 1) share a single point with it
    assert list(crossed_cells((0, 0), (2, 2))) == [(1, 1)]
    # (0,0) -> (3,1): x = 1.5 at y = 0.5, a corner: from (1, 0) straight to (2, 1)
    assert list(crossed_cells((0, 0), (3, 1))) == [(1, 0), (2, 1)]
    # reversed, the same cells
    assert list(crossed_cells((3, 1), (0, 0))) == [(2, 1), (1, 0)]


def test_a_shallow_line_visits_both_cells_at_a_boundary():
    # (0,0) -> (1,2): y = 0.5 at x = 0.25 (still column 0), x = 0.5 at y = 1, y = 1.5 at x = 0.75
    assert list(crossed_cells((0, 0), (1, 2))) == [(0, 1), (1, 1)]


def test_wall_counts_behind_one_and_two_walls_and_at_a_corner():
    assert wall_count((0, 0), (4, 0), {(2, 0)}) == 1
    assert wall_count((0, 0), (4, 0), {(1, 0), (2, 0)}) == 2
    assert wall_count((0, 0), (4, 0), {(2, 1)}) == 0
    # grazing: the walls (1, 0) and (0, 1) touch the diagonal's corner only
    assert wall_count((0, 0), (2, 2), {(1, 0), (0, 1)}) == 0
    assert wall_count((0, 0), (2, 2), {(1, 1)}) == 1
    # the endpoints never count
    assert wall_count((0, 0), (2, 0), {(2, 0), (0, 0)}) == 0


def test_transmission_factors_by_hand():
    f = transmission_factors((0, 0), (1, 5), {(2, 0), (3, 0)}, 0.1)
    assert f[0].tolist() == pytest.approx([1, 1, 1, 0.1, 0.01])


# -- shielding in the exposure -----------------------------------------------------------------

def test_exposure_behind_one_and_two_wall_cells():
    one = floor(walls=[(2, 0)], sources=[(0, 0, 4.0)], t=0.1, start=(0, 4), exit_=(4, 4))
    two = floor(walls=[(2, 0), (3, 0)], sources=[(0, 0, 4.0)], t=0.1, start=(0, 4),
                exit_=(4, 4))
    # cell (4, 0): distance 4, strength 4 -> 4 / 16 = 0.25 unshielded
    assert exposure_field(one)[0, 4] == pytest.approx(0.25 * 0.1)
    assert exposure_field(two)[0, 4] == pytest.approx(0.25 * 0.01)
    # (4, 1): the line from (0, 0) crosses (1, 0), (2, 0), (2, 1), (3, 1) -> one wall in `one`
    assert exposure_field(one)[1, 4] == pytest.approx(4 / 17 * 0.1)
    assert exposure_field(two)[1, 4] == pytest.approx(4 / 17 * 0.1)
    # (1, 0) is in front of the wall: unshielded
    assert exposure_field(one)[0, 1] == pytest.approx(4.0)


def test_a_grazed_corner_does_not_shield():
    case = floor(walls=[(1, 0), (0, 1)], sources=[(0, 0, 8.0)], t=0.1, start=(0, 4),
                 exit_=(4, 0))
    assert exposure_field(case)[2, 2] == pytest.approx(8.0 / 8)  # d^2 = 8, no wall crossed


def test_without_shielding_walls_do_not_change_the_field():
    plain = floor(sources=[(0, 0, 2.0)])
    walled = floor(walls=[(2, 0), (2, 1)], sources=[(0, 0, 2.0)])
    assert np.array_equal(exposure_field(plain), exposure_field(walled))


def test_two_sources_are_shielded_each_by_its_own_walls():
    case = floor(walls=[(2, 0)], sources=[(0, 0, 1.0), (4, 4, 1.0)], t=0.5, start=(0, 4),
                 exit_=(1, 4))
    # cell (4, 0): source 0 through the wall (2, 0): 1/16 * 0.5; source 1 straight down: 1/16
    assert exposure_field(case)[0, 4] == pytest.approx(1 / 32 + 1 / 16)


# -- walls are impassable ---------------------------------------------------------------------

def test_the_catalogue_has_no_walls_and_the_same_dicts():
    for c in load_catalogue().values():
        assert c.walls == frozenset() and c.transmission is None and c.max_moves is None
        assert (c.width, c.height) == (10, 10)
        assert set(c.to_dict()) <= {"id", "title", "grid_size", "start", "exit", "sources",
                                     "provenance", "screened"}


def test_the_mask_refuses_walls():
    # S at (0, 4): its moves lead to (1, 4) right, (0, 3) "up" (dy = -1), (1, 3)
    case = floor(walls=[(1, 4), (1, 3)])
    g = GridBatch([case])
    valid = {ACTIONS[a] for a in range(8) if g.mask[0, a]}
    assert valid == {(0, -1)}
    # the next-valid-move rule of the environment skips the walls too
    env = RadGridEnv(case, noise=False)
    env.reset()
    _, _, _, _, info = env.step(3)  # "right" into the wall (1, 4)
    assert info["invalid_action"] and info["position"] == (0, 3)


def test_a_rectangle_has_its_own_neighbours():
    t = neighbour_table(3, 2)
    assert t.shape == (6, 8)
    # cell (2, 1) = 5: right and up (dy = +1, "down" in the release's names) leave the grid
    assert t[5, 3] == -1 and t[5, 1] == -1 and t[5, 2] == 4 and t[5, 0] == 2
    case = floor(size=(6, 3), start=(0, 2), exit_=(5, 0), walls=[(2, 0), (2, 1)])
    assert case.passable().shape == (3, 6) and exposure_field(case).shape == (3, 6)
    assert render_ascii(case).splitlines()[0] == " 2 S . . . . ."
    assert render_ascii(case).splitlines()[2] == " 0 1 . X . . E"


def test_dijkstra_and_the_optimum_go_around_a_wall():
    # a wall x = 2 from y = 0 to y = 3 of a 5 x 5 floor: every path passes (2, 4)
    walls = [(2, y) for y in range(4)]
    case = floor(walls=walls, sources=[(4, 4, 1.0)], start=(0, 0), exit_=(4, 0))
    d, o = dijkstra(case), optimum(case)
    for p in (d["path"], o["path"]):
        assert [2, 4] in p and not any(tuple(c) in case.walls for c in p)
        assert all(max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1 for a, b in zip(p[:-1], p[1:], strict=True))


def test_a_shielded_floor_moves_the_dijkstra_path_behind_the_wall():
    # source at (2, 0); S (0, 1), E (4, 1); a wall row y = 1 at x = 1..3 blocks both the walk
    # and, with shielding, the radiation towards y = 2: the path goes over the wall
    walls = [(1, 1), (2, 1), (3, 1)]
    kw = dict(walls=walls, sources=[(2, 0, 5.0)], size=(5, 4), start=(0, 1), exit_=(4, 1))
    open_ = dijkstra(floor(**kw))
    shielded = dijkstra(floor(t=0.0, **kw))
    assert all(c[1] >= 1 for c in shielded["path"])
    assert shielded["exposure"] < open_["exposure"]


def test_an_unreachable_floor_is_refused_by_the_ground_truth():
    case = floor(walls=[(1, 0), (1, 1), (0, 1)], start=(0, 0), exit_=(4, 4), sources=[])
    with pytest.raises(ValueError, match="no path"):
        dijkstra(case)


def test_get_case_still_returns_a_catalogue_case():
    assert get_case("case1").walls == frozenset()
    assert math.isclose(exposure_field(get_case("case1"))[0, 0],
                        sum(s.strength / ((s.pos[0]) ** 2 + (s.pos[1]) ** 2)
                            for s in get_case("case1").sources))


def test_no_walk_enters_a_wall_under_random_valid_moves():
    walls = [(3, y) for y in range(1, 6)] + [(5, y) for y in range(0, 5)]
    case = floor(walls=walls, sources=[(1, 1, 1.0)], size=(7, 6), start=(0, 5), exit_=(6, 0))
    g = GridBatch([case] * 16)
    gen = torch.Generator().manual_seed(1)
    for _ in range(200):
        v = torch.rand(16, generator=gen)
        n_valid = g.mask.sum(1)
        pick = (v * n_valid).long().clamp(max=n_valid - 1)
        a = (g.mask.cumsum(1) <= pick[:, None]).sum(1)
        cell, _, won, fail = g.step(a)
        for c in cell.tolist():
            y, x = divmod(c, 7)
            assert (x, y) not in case.walls
        g.reset(won | (fail != 0))
