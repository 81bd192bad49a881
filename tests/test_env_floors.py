"""``RadGrid-v0`` beyond the catalogue (issue 24 part 5): a floor file, a family's split drawn
at each reset, the observation that does not depend on the number of sources, and the masks
in sb3-contrib's convention."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import raddqn  # noqa: F401  (registers RadGrid-v0)
from raddqn.world.cases import get_case
from raddqn.world.core import PLANES, GridBatch, observation_planes, observation_size
from raddqn.world.env import RadGridEnv
from raddqn.world.families import draw_floor, family_of, floor_info, split_seeds
from raddqn.world.floors import floor_hash, load_floor

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples/floor-walls.yaml"


def _check(**kw):
    wrapped = gym.make("RadGrid-v0", **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env passes without a single warning
        check_env(wrapped.unwrapped)
    wrapped.close()


@pytest.mark.parametrize("kw", [{"floor": str(EXAMPLE)},
                                {"family": "rooms-16", "split": "train"},
                                {"family": "rooms-16", "split": "test"},
                                {"family": "paper-10", "split": "train", "noise": False},
                                {"case": "case1", "observation": "planes"},
                                {"floor": str(EXAMPLE), "observation": "planes"}])
def test_check_env_passes_without_warnings(kw):
    _check(**kw)


def _walk(env, seed, moves=12):
    """Reset with ``seed``, then take ``moves`` actions drawn from the valid ones; the
    observations and the floor's identity."""
    obs, info = env.reset(seed=seed)
    out, rng = [obs], np.random.default_rng(seed)
    for _ in range(moves):
        a = int(rng.choice(np.flatnonzero(env.action_masks())))
        obs, _, term, trunc, info = env.step(a)
        out.append(obs)
        if term or trunc:
            break
    return np.stack(out), info["floor"]


def test_the_same_reset_seed_gives_the_same_floor_and_observations():
    a = RadGridEnv(family="rooms-16", split="train")
    b = RadGridEnv(family="rooms-16", split="train")
    obs_a, floor_a = _walk(a, 11)
    obs_b, floor_b = _walk(b, 11)
    assert floor_a == floor_b and floor_a["family"] == "rooms-16"
    np.testing.assert_array_equal(obs_a, obs_b)  # noise included: the env's np_random
    obs_c, floor_c = _walk(a, 11)  # the same env, reseeded: again the same
    assert floor_c == floor_a
    np.testing.assert_array_equal(obs_c, obs_a)
    floors = {_walk(a, s, 0)[1]["seed"] for s in range(10)}
    assert len(floors) >= 5  # other seeds, other floors


def test_a_reset_without_a_seed_draws_the_next_floor_of_the_stream():
    env = RadGridEnv(family="maze-24")
    env.reset(seed=3)
    first = [env.reset()[1]["floor"]["seed"] for _ in range(6)]
    assert len(set(first)) > 1
    env.reset(seed=3)
    assert [env.reset()[1]["floor"]["seed"] for _ in range(6)] == first


@pytest.mark.parametrize("split", ["train", "test"])
def test_the_floor_is_a_floor_of_the_split_with_its_identity(split):
    fam = family_of("rooms-16")
    seeds = set(split_seeds(fam, split))
    env = RadGridEnv(family="rooms-16", split=split)
    for s in range(4):
        _, info = env.reset(seed=s)
        k = info["floor"]["seed"]
        assert k in seeds
        case = draw_floor(fam, k)[1]
        assert info["floor"] == floor_info(case) == {"family": "rooms-16", "seed": k,
                                                     "hash": floor_hash(case)}
        assert env.unwrapped.case.walls == case.walls
        *_, info = env.step(int(np.flatnonzero(env.action_masks())[0]))
        assert info["floor"]["hash"] == floor_hash(case)  # at a step too
    _, info = env.reset(options={"floor_seed": min(seeds)})
    assert info["floor"]["seed"] == min(seeds)


def test_a_catalogue_case_and_a_floor_file_carry_their_hash():
    _, info = RadGridEnv(case="case1").reset(seed=0)
    assert info["floor"] == {"family": None, "seed": None, "hash": floor_hash(get_case("case1"))}
    _, info = RadGridEnv(floor=str(EXAMPLE)).reset(seed=0)
    assert info["floor"]["hash"] == floor_hash(load_floor(EXAMPLE))


def test_the_planes_observation_does_not_depend_on_the_number_of_sources():
    env = RadGridEnv(family="rooms-16")
    counts, shapes = set(), set()
    for k in split_seeds("rooms-16", "train")[:40]:
        obs, _ = env.reset(seed=0, options={"floor_seed": k})
        counts.add(env.case.n_sources)
        shapes.add(obs.shape)
        assert env.observation_space.contains(obs)
    assert len(counts) >= 2 and shapes == {(len(PLANES) * 16 * 16,)}
    # the catalogue's two- and three-source cases: one input width with planes, two without
    two, three = get_case("case1"), get_case("v1")
    assert observation_size(two, "planes") == observation_size(three, "planes") == 600
    assert (observation_size(two), observation_size(three)) == (400, 500)
    assert GridBatch([two, three], observation="planes").obs_dim == 600
    with pytest.raises(ValueError, match="source count"):
        GridBatch([two, three])


def test_the_planes_by_hand_on_case1():
    env = RadGridEnv(case="case1", observation="planes", noise=False)
    obs, _ = env.reset(seed=0)
    planes = obs.reshape(len(PLANES), 10, 10)  # [plane, y, x]
    at = {p: planes[i] for i, p in enumerate(PLANES)}
    one = lambda *cells: sum(np.eye(1, 100, y * 10 + x).reshape(10, 10)  # noqa: E731
                             for x, y in cells)
    np.testing.assert_array_equal(at["agent"], one((0, 9)))
    np.testing.assert_array_equal(at["exit"], one((9, 0)))
    np.testing.assert_array_equal(at["walls"], np.zeros((10, 10)))
    np.testing.assert_array_equal(at["sources"], one((2, 2), (7, 7)))
    np.testing.assert_array_equal(at["visited"], one((0, 9)))
    # the exposure field 5 / d^2 + 5 / d^2, divided by its largest value off the sources
    # (5 + 5 / 41, a straight step from a source towards the other, at (3, 2) and (6, 7));
    # 1 on the sources
    y, x = np.mgrid[0:10, 0:10]
    with np.errstate(divide="ignore"):
        field = 5 / ((x - 2) ** 2 + (y - 2) ** 2) + 5 / ((x - 7) ** 2 + (y - 7) ** 2)
    field[np.isinf(field)] = 0
    expected = field / (5 + 5 / 41)
    expected[2, 2] = expected[7, 7] = 1
    np.testing.assert_allclose(at["exposure"], expected, rtol=1e-6)
    assert at["exposure"].max() == 1
    obs, *_ = env.step(4)  # (dx, dy) = (1, -1): to (1, 8)
    planes = obs.reshape(len(PLANES), 10, 10)
    np.testing.assert_array_equal(planes[PLANES.index("agent")], one((1, 8)))
    np.testing.assert_array_equal(planes[PLANES.index("visited")], one((0, 9), (1, 8)))


def test_the_planes_show_walls_and_a_shielded_field():
    case = load_floor(EXAMPLE)
    planes = observation_planes(case).reshape(len(PLANES), case.height, case.width)
    walls = planes[PLANES.index("walls")]
    assert {(int(x), int(y)) for y, x in zip(*np.nonzero(walls), strict=True)} == set(case.walls)
    expo = planes[PLANES.index("exposure")]
    assert expo.min() >= 0 and expo.max() == 1
    assert all(expo[y, x] == 0 for x, y in case.walls)


def test_noise_is_added_to_the_planes_after_each_move_only():
    clean = RadGridEnv(case="case1", observation="planes", noise=False)
    noisy = RadGridEnv(case="case1", observation="planes")
    a, _ = clean.reset(seed=4)
    b, _ = noisy.reset(seed=4)
    np.testing.assert_array_equal(a, b)  # none after reset
    for act in (4, 4, 3):
        a, *_ = clean.step(act)
        b, *_ = noisy.step(act)
        d = b - a
        assert d.min() >= 0 and d.max() < 1 / 10 and d.std() > 0.01


def test_the_default_observation_is_the_papers():
    a, b = RadGridEnv(case="v1"), RadGridEnv(case="v1", observation="sources")
    assert a.observation == "sources" and a.observation_space.shape == (500,)
    for env in (a, b):
        env.reset(seed=9)
    for act in (4, 4, 3, 0):
        np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])
    assert RadGridEnv(family="rooms-16").observation == "planes"


def test_action_masks_are_booleans_equal_to_the_info_mask():
    wrapped = gym.make("RadGrid-v0", family="rooms-16")
    env = wrapped.unwrapped
    _, info = wrapped.reset(seed=2)
    for _ in range(40):
        m = wrapped.get_wrapper_attr("action_masks")()
        assert m.dtype == np.bool_ and m.shape == (8,)
        np.testing.assert_array_equal(m, info["action_mask"].astype(bool))
        np.testing.assert_array_equal(m, env.action_masks())
        m[:] = False  # a copy, not the state
        assert env.action_masks().any()
        _, _, term, trunc, info = wrapped.step(int(np.flatnonzero(env.action_masks())[-1]))
        if term or trunc:
            _, info = wrapped.reset()
    wrapped.close()


@pytest.mark.parametrize("kw, names", [
    ({"family": "rooms-99"}, "family='rooms-99'"),
    ({"family": "rooms-16", "split": "validation"}, "split='validation'"),
    ({"split": "train"}, "split='train' needs family="),
    ({"case": "case1", "family": "rooms-16"}, "case= and family="),
    ({"floor": str(EXAMPLE), "case": "case2"}, "case= and floor="),
    ({"observation": "pixels"}, "observation='pixels'"),
    ({"family": "rooms-16", "observation": "sources"}, "observation='sources'"),
])
def test_bad_arguments_name_the_argument(kw, names):
    with pytest.raises(ValueError, match=names.replace("(", r"\(")):
        RadGridEnv(**kw)


def test_a_floor_seed_outside_the_split_is_refused():
    env = RadGridEnv(family="rooms-16", split="test")
    with pytest.raises(ValueError, match="floor_seed=3 is not a seed of rooms-16's test split"):
        env.reset(options={"floor_seed": 3})
