"""Experience replay (paper section II-A) and eq. 1's target.

Every move's transition (s, a, r, s', won) goes into a run's replay memory of ``replay_size``
(2000, Table I) slots; once it holds more than ``batch_size`` (30) transitions, each move learns
from 30 of them drawn uniformly without replacement. The target of eq. 1 (the Bellman update,
with the target network) is r + gamma (1 - done) max_a' Q_target(s', a'); a failed episode's
last transition is stored with done = False, as the release does (``docs/fidelity.md``, rows
"failed episode", "minibatch", "target values").
"""

from __future__ import annotations

import torch

__all__ = ["SLOT_FIELDS", "SLOT", "KEY_BITS", "key_dtype", "random_keys", "distinct_keys",
           "sample_minibatch", "td_target"]

#: what a replay slot holds beside s and s' (one float each), in its column order; the
#: discount is gamma (1 - done) and q_next_max the cached max_a' Q_target(s', a')
SLOT_FIELDS = ("action", "reward", "discount", "q_next_max")
SLOT = {name: i for i, name in enumerate(SLOT_FIELDS)}  #: field -> column of a slot


KEY_BITS = 20  #: a slot's random key is a uniform integer below 2**KEY_BITS ...


def key_dtype(M: int) -> torch.dtype:
    """... made distinct as key * M + slot: int32 while that fits (M <= 2048), else int64."""
    return torch.int32 if (2 ** KEY_BITS) * M <= 2 ** 31 else torch.int64


def random_keys(gen: torch.Generator, T: int, M: int, device) -> torch.Tensor:
    """One run's raw keys for T minibatches of a memory of M slots, from its own stream."""
    return torch.randint(0, 2 ** KEY_BITS, (T, M), generator=gen, device=device,
                         dtype=key_dtype(M))


def distinct_keys(raw: torch.Tensor, M: int) -> torch.Tensor:
    """``raw * M + slot`` in place: keys distinct within a minibatch draw, in the same order."""
    return raw.mul_(M).add_(torch.arange(M, device=raw.device, dtype=raw.dtype))


def sample_minibatch(keys: torch.Tensor, count: int, batch: int) -> torch.Tensor:
    """``batch`` distinct slots of the ``count`` filled ones per run, uniformly without
    replacement: the slots with the largest random keys (keys are distinct per run)."""
    if count < keys.shape[1]:
        keys = keys.masked_fill(torch.arange(keys.shape[1], device=keys.device) >= count, -1)
    return keys.topk(batch, 1).indices


def td_target(r: torch.Tensor, discount: torch.Tensor, q_next_max: torch.Tensor) -> torch.Tensor:
    """Eq. 1's target r + gamma (1 - done) max_a' Q_target(s', a'), from a transition's reward
    ``r``, its ``discount`` gamma (1 - done) and ``q_next_max`` = max_a' Q_target(s', a') (no
    mask on a'; the trainer caches it per stored transition and recomputes it at every target
    update)."""
    return r + discount * q_next_max
