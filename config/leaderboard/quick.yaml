# The quick leaderboard (profiles/quick: `snakemake --cores 2 --profile profiles/quick
# leaderboard`): every agent and both protocols, small budgets, two floors each, two seeds;
# minutes, not an hour. Numbers from it rank nothing.
title: quick leaderboard (smoke test; small budgets)
seeds: [1, 2]
agents: [raddqn-vanilla-vanilla, raddqn-vanilla-improvised, raddqn-partial-vanilla,
         raddqn-partial-improvised, raddqn-restricted-vanilla, raddqn-restricted-improvised,
         sb3-dqn, maskable-ppo, random, greedy-exposure, oracle]
plugins: {}
protocols:
  single-floor:
    budget: 2048
    episodes: 150
    splits:
      paper: {cases: [case1, case2]}
  generalise:
    budget: 2048
    episodes: 150
    splits:
      paper-10: {family: paper-10, floors: 2}
bootstrap: {reps: 200, seed: 20261218}
