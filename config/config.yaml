# Configuration of the RadDQN study workflow (validated against config/schema.yaml before any
# job runs). `snakemake --cores 2 all` trains every case x exploration x sync x seed below and
# builds Table II, the paper comparison and the figures from them.

cases_file: config/cases.yaml   # the scenario catalogue
results: results                # root of everything the workflow writes

# The study grid: every combination is one run, results/runs/{case}/{exploration}-{sync}/seed{seed}.
cases: [case1, case2, case3, case4, case5, v1, v2, v3]
explorations: [vanilla, restricted, partial]
syncs: [vanilla, improvised]
seeds: [3007, 2111, 2010, 412, 1802]   # the release's five seeds
episodes: 5000                          # Table I "number of epoch"

# Hyperparameters: fields of raddqn.train.Hyper; anything not given keeps its default, which
# is the paper's Table I and the release's behaviour (lr 0.001, gamma 0.9, minibatch 30,
# replay 2000, S_f 600, ...). Example of the paper's readings:
#   hyper: {peek_test: paper, compound_sf: true, reward_mode: paper}
hyper: {}
# Per-case overrides on top of `hyper`; the paper used slowness 1 in Case V:
#   case_hyper: {case5: {slowness: 1.0}}
case_hyper: {}

# Training jobs: how runs are grouped into one batched process. Grouping changes no run's
# numbers (the trainer guarantees it), only how the work is scheduled.
#   case     one job per case (30 runs with the default grid)
#   variant  one job per case x exploration x sync (the seeds)
#   run      one job per run
grouping: case
device: auto          # auto (CUDA when present), cpu or cuda
threads: 1            # torch threads per training job; --cores 2 then runs two jobs at once
checkpoint_every: 500 # episodes between checkpoints (a killed job resumes from the last)

# Statistics and tables.
window: 100               # moving-average window (episodes) of every curve and convergence test
table2_cases: [case1, case2, case3, case4, case5]
dnc:                      # a run "did not converge" when ...
  last_episodes: 500      # ... its win rate over its last this-many episodes
  min_win_rate: 0.5       # ... is below this, or its final greedy path misses the exit;
                          # a cell is DNC when more than half of its seeds did not converge
bootstrap:
  resamples: 10000
  confidence: 0.95
  seed: 0

# Figures: where they go, and the variant that single-variant figures show.
figures_dir: paper_figures
figure_variant: restricted-vanilla

# The tolerance check against committed reference values (see profiles/quick).
reference: config/reference/quick.csv
# paper_check: our Table II against the paper's, |ours - paper| <= this (reward per step).
paper_tolerance: 0.15
