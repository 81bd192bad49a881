"""A user's agent, plugged into the leaderboard by its dotted path in tests/test_leaderboard.py
(``plugins: {lowest-index: "lb_plugin_agent:make"}``): the valid move of the lowest index.
Deliberately simple, so that its greedy path on a floor is known without training."""

import numpy as np


class LowestIndex:
    privileged = False

    def __init__(self, name):
        self.name = name

    def train(self, task, budget, seed, out_dir):
        # it does learn nothing, but it does use the environment: one episode of budget steps
        env = task.make_env()
        env.reset(seed=seed)
        used, curve, ret = 0, [], 0.0
        while used < budget:
            _, r, term, trunc, info = env.step(int(np.argmax(info_mask(env))))
            used += 1
            ret += r
            if term or trunc:
                curve.append({"env_steps": used, "return": ret, "won": bool(term)})
                env.reset()
                ret = 0.0
        return {"curve": curve, "env_steps": used}

    def act(self, obs, mask, env):
        return int(np.argmax(mask))


def info_mask(env):
    return env.unwrapped.action_masks()


def make(name, **options):
    return LowestIndex(name)
