# The quick grid of profiles/quick (smoke tests and the CI check): merged over
# config/config.yaml. All six variants on two cases, three seeds, 300 episodes (epsilon still
# decays over the whole run: by 1/episodes per episode). Writes under results/quick/.
results: results/quick
cases: [case1, case2]
table2_cases: [case1, case2]
seeds: [3007, 2111, 2010]
episodes: 300
grouping: case
checkpoint_every: 100
window: 20
dnc:
  last_episodes: 50
  min_win_rate: 0.5
reference: config/reference/quick.csv
figures_dir: results/quick/figures
leaderboard: config/leaderboard/quick.yaml
