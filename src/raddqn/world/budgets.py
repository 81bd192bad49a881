"""The ground truth's search budgets: how long the certified optimum's branch and bound
(:func:`raddqn.world.ground_truth.optimum`) may search a floor before it stops uncertified.

They are the defaults of ``raddqn ground-truth``, ``raddqn floors solve`` and ``raddqn scaling
measure``, in a module of their own so that the command line shows them without importing
the search (and networkx, its graphs).
"""

from __future__ import annotations

__all__ = ["DEFAULT_NODE_BUDGET", "BATCH_NODE_BUDGET", "DEFAULT_TIME_BUDGET"]

#: Search nodes the branch-and-bound may expand before it gives up (and says so).
DEFAULT_NODE_BUDGET = 2_000_000
#: The node budget per floor where many floors are solved in one go (``raddqn floors solve``:
#: a family's 100 test floors in minutes, not hours)
BATCH_NODE_BUDGET = 250_000
#: Seconds the branch-and-bound may search before it gives up (and says so); None: no limit.
DEFAULT_TIME_BUDGET = 60.0
