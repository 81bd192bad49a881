# Configuration of the RadDQN study workflow (validated against config/schema.yaml before any
# job runs). `snakemake --cores 2 all` trains every case x exploration x sync x seed and builds
# Table II, the paper comparison and the figures from them. config/README.md lists every key.
#
# The study's design has one home, the raddqn package (raddqn.study.defaults, raddqn.agent.hyper), and this
# file sets only what is the workflow's own. Every key below may also be set here or with
# --config (e.g. `--config episodes=300 'seeds=[1, 2]'`); when left out it is the paper's:
#   cases            the paper's eight: case1-case5 (Cases I-V) and v1-v3 (V1-V3)
#   explorations     vanilla, restricted, partial (Algorithm 1)
#   syncs            vanilla, improvised (Algorithm 2)
#   seeds            the release's five seeds
#   episodes         Table I's "number of epoch"
#   checkpoint_every episodes between checkpoints (a killed job resumes from the last)
#   window           moving-average window (episodes) of every curve and convergence test
#   table2_cases     Table II's rows, Cases I-V
#   dnc              {last_episodes, min_win_rate}: a run "did not converge" when its win rate
#                    over its last episodes is below the rate or its greedy path misses E
#   intervals        {method, confidence, resamples, seed} of every confidence interval
#                    (Student t, chosen by measured coverage: raddqn coverage)
#   stability        {level, resamples, seed}: the comparison's verdicts judged again on seed
#                    resamples; below level, "inconclusive with N seeds"
#   extra_seeds      {cases, count}: more seeds for some cases (not in the default study;
#                    config/decide.yaml)
#   paper_tolerance  paper_check: |ours - paper| allowed per Table II cell
#   figure_variant   the variant that single-variant figures show

cases_file: config/cases.yaml   # the scenario catalogue
results: results                # root of everything the workflow writes

# Hyperparameters: fields of raddqn.agent.hyper.Hyper; anything not given keeps its default, which
# is the paper's Table I and the release's behaviour (lr 0.001, gamma 0.9, minibatch 30,
# replay 2000, S_f 600, ...). Example of the paper's readings:
#   hyper: {peek_test: paper, compound_sf: true, reward_mode: paper}
hyper: {}
# Per-case overrides on top of `hyper`. The paper (section III-B) took "the parameter m that
# delays the update frequency" as 1 instead of 2 in Case V: the release's only such factor is
# Algorithm 2's slow-update factor uf (`slowness`, 2). `case_hyper: {}` is the release's 2.
case_hyper: {case5: {slowness: 1.0}}

# Training jobs: how runs are grouped into one batched process. Grouping changes no run's
# numbers (the trainer guarantees it), only how the work is scheduled.
#   case     one job per case (30 runs with the default grid)
#   variant  one job per case x exploration x sync (the seeds): 48 jobs of 5 runs, small
#            enough that no core idles long at the end (docs/workflow.md#the-job-layout)
#   run      one job per run
grouping: variant
device: auto          # auto (CUDA when present), cpu or cuda
step: auto            # training step: auto (fused where it builds, on a CPU), fused or reference
threads: 1            # torch threads per training job; --cores 2 then runs two jobs at once

# Figures: where they go.
figures_dir: paper_figures
# The leaderboard's own configuration (agents, protocols, budgets, seeds; docs/leaderboard.md):
# `snakemake --cores 2 leaderboard` writes under RESULTS/leaderboard/
leaderboard: config/leaderboard/leaderboard.yaml

# The published bundle (profiles/published sets paper_figures/data): when set, the figures,
# both Table II tables, the paper comparison and the report read the study's committed results
# from it instead of results/runs/, so that nothing is trained; tables then go to
# FIGURES_DIR/tables/. null: train (the main job).
published: null

# The CI check against committed references (see profiles/quick, docs/workflow.md): exact
# where the runs' machine fingerprint has an exact reference, statistical elsewhere.
reference: config/reference/quick.csv              # statistical (raddqn check-power)
reference_exact: config/reference/quick-exact.json  # exact, per machine fingerprint
reference_paired: config/reference/quick-paired.json  # the statistical mode's paired test
check_mode: auto      # auto, exact or statistical
