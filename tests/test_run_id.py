"""A run's name CASE/VARIANT/seedSEED (raddqn.agent.run_id): built, parsed back, checked."""

from pathlib import Path

import pytest

from raddqn.agent.hyper import VARIANTS, RunSpec
from raddqn.agent.run_id import RUN_PATTERN, RunId, run_name, variant_name


@pytest.mark.parametrize("variant", VARIANTS)
def test_a_raddqn_run_round_trips(variant):
    rid = RunId.of("case2", *variant, 3007)
    assert rid.name == f"case2/{variant[0]}-{variant[1]}/seed3007"
    assert RunId.parse(rid.name) == rid
    assert RunId.parse(f"/{rid.name}/") == rid
    assert rid.raddqn_variant == variant
    assert rid.directory("results/runs") == Path("results/runs/case2") / rid.variant / "seed3007"
    assert RunSpec("case2", *variant, 3007).name == rid.name


def test_another_agent_is_named_too():
    rid = RunId.parse("case1/ppo/seed3")
    assert (rid.case, rid.variant, rid.seed) == ("case1", "ppo", 3)
    assert rid.raddqn_variant is None and rid.name == "case1/ppo/seed3"
    assert RunId("v2", "random_walk", 0).name == "v2/random_walk/seed0"


def test_a_seed_read_from_a_table_is_an_int():
    import numpy as np

    rid = RunId.of("case1", "partial", "vanilla", np.int64(2111))
    assert type(rid.seed) is int and rid.name == "case1/partial-vanilla/seed2111"


def test_snakemake_wildcards_pass_through():
    assert run_name("{case}", variant_name("partial", "vanilla"), 5) == \
        "{case}/partial-vanilla/seed5"
    assert RUN_PATTERN == run_name("{case}", "{variant}", "{seed}")


@pytest.mark.parametrize("name", [
    "case1/restricted-vanilla", "case1/restricted-vanilla/3007", "case1/ppo/seedX",
    "case1/ppo/seed-1", "case1/ppo/seed", "a/b/c/seed1", "case1/PPO/seed1",
    "case1/a-b-c/seed1", "case1//seed1", "/ppo/seed1", "case 1/ppo/seed1", "case1/ppo/seed٣",
])
def test_a_bad_name_is_a_one_line_value_error(name):
    with pytest.raises(ValueError) as e:
        RunId.parse(name)
    assert "\n" not in str(e.value) and str(e.value)


@pytest.mark.parametrize("args", [("", "ppo", 1), ("case1", "ppo", -1), ("case1", "ppo", True), ("case1", "ppo", 1.0),
                                  ("case1", "-vanilla", 1), ("case1", 3, 1)])
def test_bad_parts_are_refused(args):
    with pytest.raises(ValueError):
        RunId(*args)
