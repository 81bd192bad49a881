"""``raddqn ground-truth``: a floor's Dijkstra path and the certified optimum of the agent's
objective (:mod:`raddqn.world.ground_truth`)."""

from __future__ import annotations

import json

from ..agent.hyper import Hyper
from ..world.families import floor_info
from ..world.ground_truth import ground_truth
from ..world.reward import RewardConfig
from .common import UsageError, budgets, case_of, floor_max_moves

__all__ = ["cmd_ground_truth"]


def cmd_ground_truth(args) -> int:
    case = case_of(args, positional=True)
    args.max_moves = floor_max_moves([case], args.max_moves, Hyper.max_moves, "--max-moves")
    try:
        RewardConfig(mode=args.reward_mode, n=args.n)
    except ValueError as e:
        raise UsageError(f"--n {args.n:g}: {e}") from None
    try:
        hyper = Hyper(reward_mode=args.reward_mode, reward_n=args.n, gamma=args.gamma,
                      max_moves=args.max_moves)
    except ValueError as e:
        raise UsageError(f"--gamma {args.gamma:g} / --max-moves {args.max_moves}: {e}") from None
    gt = ground_truth(case, hyper, *budgets(args))
    if args.floor is not None:  # the floor's identity: its family and seed, and its hash
        gt["floor"] = floor_info(case)
    if args.json:
        print(json.dumps(gt, indent=1))
        return 0
    d, o = gt["dijkstra"], gt["optimum"]
    print(f"{case.id}: Dijkstra (minimum exposure, paper II-C)")
    print(f"  path {d['path']}")
    print(f"  exposure {d['exposure']:.4f}, steps {d['steps']}, optimal paths {d['n_optimal']}")
    print(f"  return {d['return']:.4f}, discounted {d['discounted_return']:.4f}, "
          f"per step {d['reward_per_step']:.4f}")
    print(f"optimum of the agent's objective (largest discounted return, gamma {hyper.gamma:g})")
    print(f"  path {o['path']}")
    print(f"  discounted {o['discounted_return']:.4f} (upper bound {o['upper_bound']:.4f}, "
          f"certified {o['certified']})")
    if not o["certified"]:
        print(f"  not certified: stopped by the {o['stopped']}; the optimum lies within "
              f"{o['gap']:.2%} of this path's discounted return (the gap to the upper bound)")
    return 0
