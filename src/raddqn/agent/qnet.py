"""The Q network of paper section II-B-4, for many runs at once.

Each run has its own MLP ``(K + 2) N^2 -> 200 -> LeakyReLU -> 100 -> LeakyReLU -> 8`` (Xavier-
normal weights, zero biases), trained with Adam on the mean squared error between Q(s, a) and
eq. 1's target (:mod:`raddqn.agent.replay`). The runs' parameters are stacked along a leading run axis,
so a forward pass is three batched matrix products (``baddbmm``) over all runs, the backward pass
is written out by hand (no autograd graph per move) and Adam is PyTorch's fused kernel over every
run at once. Every operation is per run (batched products, elementwise updates), so runs cannot
affect each other's numbers. The input plane layout and its noise are the release's
(``docs/fidelity.md``, row "observation").
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import torch

from ..world.core import ACTIONS
from .hyper import Hyper

__all__ = ["MLP", "forward", "mse_grad", "adam_step", "PRIVATE_OPS", "STATE_DICT_NAMES",
           "state_dict_problem"]

#: the private torch kernels the fast path uses; without them (another torch) the public
#: equivalents below run instead, after one warning line (same maths, other rounding)
PRIVATE_OPS = {
    "fused_adam": getattr(torch, "_fused_adam_", None),
    "leaky_relu_backward": getattr(getattr(torch.ops, "aten", None), "leaky_relu_backward", None),
}
_warned: set[str] = set()


def _private(name: str):
    """The private op ``name``, or None (with one warning line the first time) when this torch
    lacks it."""
    op = PRIVATE_OPS.get(name)
    if op is None and name not in _warned:
        _warned.add(name)
        warnings.warn(f"raddqn: torch {torch.__version__} has no {name} kernel; using public "
                      "operations instead (slower, and the last bits of a run may differ)",
                      RuntimeWarning, stacklevel=3)
    return op


class MLP:
    """The network D -> H1 -> LeakyReLU -> H2 -> LeakyReLU -> 8 (section II-B-4) for R runs.

    Parameters are six tensors with a leading run axis, [W1 (R, D, H1), b1, W2 (R, H1, H2), b2,
    W3 (R, H2, 8), b3], weights stored (in, out). Bias rows are padded to a multiple of 64
    (padding stays zero) so that every run's block has the same alignment in elementwise
    kernels whatever the number of runs."""

    def __init__(self, d_in: int, hidden: tuple[int, int], n_out: int = len(ACTIONS)):
        h1, h2 = hidden
        self.widths = (h1, h2, n_out)
        pad = lambda n: -(-n // 64) * 64  # noqa: E731
        self.shapes = [(d_in, h1), (pad(h1),), (h1, h2), (pad(h2),), (h2, n_out), (pad(n_out),)]

    def zeros(self, R: int, device, dtype) -> list[torch.Tensor]:
        return [torch.zeros(R, *s, device=device, dtype=dtype) for s in self.shapes]

    def init(self, gen: torch.Generator, device, dtype) -> list[torch.Tensor]:
        """One run's Xavier-normal weights and zero biases (drawn in nn.Linear's (out, in))."""
        out = []
        for s in self.shapes:
            if len(s) == 2:
                std = math.sqrt(2.0 / (s[0] + s[1]))
                w = torch.randn(s[1], s[0], generator=gen, device=device, dtype=dtype) * std
                out.append(w.t().contiguous())
            else:
                out.append(torch.zeros(s, device=device, dtype=dtype))
        return out

    @staticmethod
    def stack(runs: Sequence[list[torch.Tensor]]) -> list[torch.Tensor]:
        return [torch.stack(ts) for ts in zip(*runs, strict=True)]

    def views(self, params: list[torch.Tensor]) -> list[torch.Tensor]:
        """[W1, b1, W2, b2, W3, b3] with the bias padding cut off."""
        w = self.widths
        return [params[0], params[1][:, :w[0]], params[2], params[3][:, :w[1]], params[4],
                params[5][:, :w[2]]]

    def state_dict(self, params: list[torch.Tensor], lane: int) -> dict[str, torch.Tensor]:
        """One run's parameters with ``nn.Sequential(Linear, LeakyReLU, Linear, LeakyReLU,
        Linear)`` names, loadable with ``torch.load(..., weights_only=True)``."""
        return {n: (t[lane].t() if t.dim() == 3 else t[lane]).contiguous().cpu().clone()
                for n, t in zip(STATE_DICT_NAMES, self.views(params), strict=True)}


#: the parameter names of ``nn.Sequential(Linear, LeakyReLU, Linear, LeakyReLU, Linear)``
STATE_DICT_NAMES = ("0.weight", "0.bias", "2.weight", "2.bias", "4.weight", "4.bias")


def state_dict_problem(params, d_in: int, hidden: tuple[int, int],
                       n_out: int = len(ACTIONS)) -> str | None:
    """Why ``params`` is not one run's network D -> H1 -> H2 -> 8 (``nn.Sequential`` names,
    (out, in) weights), or None."""
    if not isinstance(params, dict):
        return f"expected a state dict, got {type(params).__name__}"
    h1, h2 = hidden
    want = dict(zip(STATE_DICT_NAMES, [(h1, d_in), (h1,), (h2, h1), (h2,), (n_out, h2),
                                        (n_out,)], strict=True))
    if set(params) != set(want):
        return f"expected the parameters {', '.join(want)}, got {', '.join(map(str, params))}"
    for name, shape in want.items():
        t = params[name]
        if not isinstance(t, torch.Tensor) or tuple(t.shape) != shape:
            got = tuple(t.shape) if isinstance(t, torch.Tensor) else type(t).__name__
            return f"{name} should have shape {shape}, has {got}"
    return None


def adam_step(params, grads, exp_avg, exp_avg_sq, step: torch.Tensor, h: Hyper) -> None:
    """One Adam step (PyTorch's update, no weight decay) of every run at once; ``step`` is
    the step count after this update. Elementwise, so runs cannot affect each other."""
    fused = _private("fused_adam")
    b1, b2 = h.adam_betas
    if fused is not None:
        fused(params, grads, exp_avg, exp_avg_sq, [], [step] * len(params), lr=h.lr, beta1=b1,
              beta2=b2, weight_decay=0.0, eps=h.adam_eps, amsgrad=False, maximize=False)
        return
    t = float(step)
    c1, c2 = 1 - b1 ** t, 1 - b2 ** t
    for p, g, m, v in zip(params, grads, exp_avg, exp_avg_sq, strict=True):
        m.lerp_(g, 1 - b1)
        v.mul_(b2).addcmul_(g, g, value=1 - b2)
        p.addcdiv_(m, v.sqrt().div_(math.sqrt(c2)).add_(h.adam_eps), value=-h.lr / c1)


def _leaky_relu_backward(grad, z, slope: float):
    """dL/dz of LeakyReLU(z) given dL/d(output): ``grad`` where z > 0, ``slope * grad``
    elsewhere."""
    op = _private("leaky_relu_backward")
    if op is not None:
        return op(grad, z, slope, False)
    return torch.where(z > 0, grad, grad * slope)


def forward(views, x: torch.Tensor, slope: float, keep: bool = False):
    """Q values (R, M, 8) of inputs x (R, M, D); with ``keep`` also the pre-activations."""
    W1, b1, W2, b2, W3, b3 = views
    z1 = torch.baddbmm(b1[:, None], x, W1)
    h1 = torch.nn.functional.leaky_relu(z1, slope)
    z2 = torch.baddbmm(b2[:, None], h1, W2)
    h2 = torch.nn.functional.leaky_relu(z2, slope)
    q = torch.baddbmm(b3[:, None], h2, W3)
    return (q, z1, h1, z2, h2) if keep else q


def mse_grad(views, grads, x, a, y, slope: float) -> torch.Tensor:
    """Gradient of L = mean_j (Q(x_j, a_j) - y_j)^2 over the M minibatch rows into ``grads``
    (views of the flat gradient); returns the per-run loss (R,).

    The chain rule by hand, per run (rows j, layer l with z_l = h_{l-1} W_l + b_l):
    dL/dQ(x_j, .) is 2 (Q(x_j, a_j) - y_j) / M at a_j and 0 elsewhere (``dq``); then for each
    layer from the top dW_l = h_{l-1}^T dz_l, db_l = sum_j dz_l, and the gradient flowing down
    is dz_l W_l^T times LeakyReLU'(z_{l-1}) (1 where z > 0, the slope elsewhere). The input x
    needs no gradient."""
    W1, b1, W2, b2, W3, b3 = views
    gW1, gb1, gW2, gb2, gW3, gb3 = grads
    q, z1, h1, z2, h2 = forward(views, x, slope, keep=True)
    qa = q.gather(2, a[..., None])[..., 0]
    diff = qa - y
    loss = (diff * diff).mean(1)
    dq = torch.zeros_like(q).scatter_(2, a[..., None], (2.0 / x.shape[1]) * diff[..., None])
    torch.bmm(h2.transpose(1, 2), dq, out=gW3)  # weight gradients: contiguous outputs
    gb3.copy_(dq.sum(1))
    dz2 = torch.bmm(dq, W3.transpose(1, 2))
    dz2 = _leaky_relu_backward(dz2, z2, slope)
    torch.bmm(h1.transpose(1, 2), dz2, out=gW2)
    gb2.copy_(dz2.sum(1))
    dz1 = torch.bmm(dz2, W2.transpose(1, 2))
    dz1 = _leaky_relu_backward(dz1, z1, slope)
    torch.bmm(x.transpose(1, 2), dz1, out=gW1)
    gb1.copy_(dz1.sum(1))
    return loss
