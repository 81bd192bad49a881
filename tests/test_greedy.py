"""The trained policy's greedy walk and greedy.json (raddqn.agent.greedy)."""

from __future__ import annotations

import json

import pytest
import torch

from raddqn.agent.greedy import greedy_path, greedy_summary, regreedy
from raddqn.agent.hyper import Hyper, RunSpec
from raddqn.agent.runner import train_runs
from raddqn.world.cases import get_case


def _sum_sensing_net(d_in: int) -> dict[str, torch.Tensor]:
    """A hand-set network: Q(right) = sum of the inputs, Q(diagonal to E) = 10, others -100."""
    sd = {"0.weight": torch.zeros(200, d_in), "0.bias": torch.zeros(200),
          "2.weight": torch.zeros(100, 200), "2.bias": torch.zeros(100),
          "4.weight": torch.zeros(8, 100), "4.bias": torch.full((8,), -100.0)}
    sd["0.weight"][0] = 1.0
    sd["2.weight"][0, 0] = 1.0
    sd["4.weight"][3, 0] = 1.0  # ACTIONS[3] = (1, 0), right
    sd["4.bias"][3] = 0.0
    sd["4.bias"][4] = 10.0  # ACTIONS[4] = (1, -1), the diagonal towards E
    return sd


def test_greedy_walk_sees_the_training_observation():
    """Case I's planes sum to 4; the training noise adds 400 x 0.05 = 20 on average. The first
    observation is noise-free in every mode (as in training): the diagonal (10 > 4). After it,
    ``mean`` and ``noisy`` see about 24 and go right; ``clean`` sees 4 and keeps the diagonal."""
    case = get_case("case1")
    sd = _sum_sensing_net(400)
    clean, _, _ = greedy_path(sd, case, observation="clean")
    mean, _, _ = greedy_path(sd, case)
    noisy, _, _ = greedy_path(sd, case, observation="noisy",
                              generator=torch.Generator().manual_seed(1))
    assert clean[:3] == [(0, 9), (1, 8), (2, 7)]
    assert mean[:3] == noisy[:3] == [(0, 9), (1, 8), (2, 8)]
    with pytest.raises(ValueError, match="observation must be one of"):
        greedy_path(sd, case, observation="blurred")


def test_greedy_summary_and_regreedy_from_the_saved_model(tmp_path):
    spec = RunSpec("case1", "restricted", "vanilla", 3)
    res = train_runs([spec], Hyper(episodes=30), out_dirs=[tmp_path])[0]
    g = json.loads((tmp_path / "greedy.json").read_text())
    assert g["observation"] == "mean" and g["noisy_walks"] == 20
    assert 0.0 <= g["noisy_win_rate"] <= 1.0
    assert g == json.loads(json.dumps(greedy_summary(res.params, res.case, Hyper(episodes=30),
                                                     seed=3)))
    (tmp_path / "greedy.json").write_text("{}")
    assert regreedy(tmp_path) == g
    assert json.loads((tmp_path / "greedy.json").read_text()) == g
