# More seeds for the verdicts that are inconclusive with the study's five (merged over
# config/config.yaml; not in the default study):
#   snakemake --cores 2 --profile profiles/decide all
# extra_seeds adds `count` seeds (10001, 10002, ...: raddqn.study.defaults.extra_seeds) to every cell
# of `cases`, trained into the same results/ as the default study, whose runs are reused.
#
# The one inconclusive claim of the committed comparison is the early rise of improvised sync
# (paper_figures/tables/paper_comparison.md). From the bundle's spread, about 10 seeds per
# cell of Case II would decide it (raddqn.study.compare.seeds_to_decide). Those 30 runs, trained on
# the 2-core AMD EPYC of 2026-12-17 (docs/results.md), left it inconclusive with Case II's
# effect gone and Case III's now the one that moves it: from their spread, 10 seeds per cell
# of Case III. Both: 60 runs, about 35 min of one core (18 min on 2 cores).
extra_seeds: {cases: [case2, case3], count: 5}
