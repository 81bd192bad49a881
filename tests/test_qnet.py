"""The batched Q network of section II-B-4 (raddqn.agent.qnet): hand-written backward, Adam, init."""

from __future__ import annotations

import math

import pytest
import torch

from raddqn.agent import qnet
from raddqn.agent.hyper import Hyper, RunSpec
from raddqn.agent.qnet import MLP, adam_step, mse_grad
from raddqn.agent.runner import train_runs


@pytest.mark.filterwarnings("ignore:raddqn. torch")
def test_manual_gradient_matches_autograd_on_a_tiny_network(ops):
    torch.manual_seed(0)
    D, hidden, M, R = 6, (5, 4), 7, 3
    mlp = MLP(D, hidden)
    P = mlp.stack([mlp.init(torch.Generator().manual_seed(i), "cpu", torch.float64)
                   for i in range(R)])
    for t in mlp.views(P):
        t += 0.1 * torch.randn_like(t)  # non-zero biases
    x = torch.randn(R, M, D, dtype=torch.float64)
    a = torch.randint(0, 8, (R, M))
    y = torch.randn(R, M, dtype=torch.float64)
    G = mlp.zeros(R, "cpu", torch.float64)
    loss = mse_grad(mlp.views(P), mlp.views(G), x, a, y, 0.01)
    for r in range(R):
        net = torch.nn.Sequential(torch.nn.Linear(D, 5), torch.nn.LeakyReLU(),
                                  torch.nn.Linear(5, 4), torch.nn.LeakyReLU(),
                                  torch.nn.Linear(4, 8)).double()
        net.load_state_dict(mlp.state_dict(P, r))
        ref = torch.nn.functional.mse_loss(net(x[r]).gather(1, a[r][:, None])[:, 0], y[r])
        ref.backward()
        assert float(loss[r]) == pytest.approx(float(ref.detach()), rel=1e-12)
        got = mlp.state_dict(G, r)
        for name, p in net.named_parameters():
            assert torch.allclose(got[name], p.grad, atol=1e-12), name


@pytest.fixture(params=["private", "public"])
def ops(request, monkeypatch):
    """Each test below runs with torch's private kernels and with the public fallback (as on a
    torch without them)."""
    if request.param == "public":
        for name in qnet.PRIVATE_OPS:
            monkeypatch.setitem(qnet.PRIVATE_OPS, name, None)
        monkeypatch.setattr(qnet, "_warned", set())
    return request.param


def test_adam_steps_match_torch_adam(ops, recwarn):
    D, hidden = 4, (3, 2)
    mlp = MLP(D, hidden)
    P = mlp.stack([mlp.init(torch.Generator().manual_seed(3), "cpu", torch.float32)])
    x, a, y = torch.rand(1, 5, D), torch.randint(0, 8, (1, 5)), torch.randn(1, 5)
    net = torch.nn.Sequential(torch.nn.Linear(D, 3), torch.nn.LeakyReLU(), torch.nn.Linear(3, 2),
                              torch.nn.LeakyReLU(), torch.nn.Linear(2, 8))
    net.load_state_dict(mlp.state_dict(P, 0))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    m, v, step = mlp.zeros(1, "cpu", torch.float32), mlp.zeros(1, "cpu", torch.float32), torch.zeros(())
    for _ in range(3):
        G = mlp.zeros(1, "cpu", torch.float32)
        mse_grad(mlp.views(P), mlp.views(G), x, a, y, 0.01)
        step += 1
        adam_step(P, G, m, v, step, Hyper())
        opt.zero_grad()
        torch.nn.functional.mse_loss(net(x[0]).gather(1, a[0][:, None])[:, 0], y[0]).backward()
        opt.step()
    got = mlp.state_dict(P, 0)
    for name, p in net.named_parameters():
        assert torch.allclose(got[name], p.detach(), atol=1e-6), name
    assert all(float(t[:, 8:].abs().max()) == 0 for t in P[5:])  # bias padding stays zero
    warned = [str(w.message) for w in recwarn if "kernel; using public" in str(w.message)]
    assert len(warned) == (2 if ops == "public" else 0)  # one line per missing kernel, once


def test_the_public_fallback_trains_as_the_private_kernels(monkeypatch):
    spec, h = RunSpec("case1", "restricted", "improvised", 5), Hyper(episodes=8)
    fast = train_runs([spec], h, step="reference")[0]  # the reference step uses them
    for name in qnet.PRIVATE_OPS:
        monkeypatch.setitem(qnet.PRIVATE_OPS, name, None)
    monkeypatch.setattr(qnet, "_warned", set())
    with pytest.warns(RuntimeWarning, match="using public operations"):
        slow = train_runs([spec], h, step="reference")[0]
    assert slow.moves == fast.moves and fast.moves > h.batch_size  # it learned, the same walk
    for k in fast.params:
        assert torch.allclose(slow.params[k], fast.params[k], atol=1e-5), k


def test_network_init_is_xavier_normal_with_zero_biases():
    mlp = MLP(500, (200, 100))
    sd = mlp.state_dict(mlp.stack([mlp.init(torch.Generator().manual_seed(0), "cpu",
                                            torch.float32)]), 0)
    assert sd["0.weight"].shape == (200, 500) and sd["4.weight"].shape == (8, 100)
    assert float(sd["0.weight"].std()) == pytest.approx(math.sqrt(2 / 700), rel=0.02)
    assert all(float(sd[b].abs().max()) == 0 for b in ("0.bias", "2.bias", "4.bias"))
