# Snakemake workflow of the RadDQN replication suite.
#
#   snakemake --cores 2 all                        the whole study (config/config.yaml)
#   snakemake --cores 2 --profile profiles/quick check    the CI check (small grid: exact on a known machine, else statistical)
#   snakemake --cores 2 paper_check                Table II against the paper's, after `all`
#   snakemake --cores 2 results/table2.md          one target and only what it needs
#   snakemake --cores 2 leaderboard                the leaderboard (results/leaderboard/)
#   snakemake --cores 2 paper_figures/fig3_two_sources.png   one figure, only its cases
#   snakemake --report results/report.html         the report, after `all`
#   snakemake --cores 2 --profile profiles/published all   every figure and table from the
#                                                  committed bundle paper_figures/data, no training
#
# Stages, one file each under rules/: ground_truth, train, aggregate, tables, figures, check,
# floors (the generated families' test floors and their ground truths: floors_ground_truth),
# leaderboard (every agent on both protocols, scored against the optimum: leaderboard).
# Every option lives in config/config.yaml, validated by config/schema.yaml before any job.
# Every rule writes a log under ROOT/logs/ and its job's times (Snakemake's benchmark file)
# under ROOT/benchmarks/, the same path: `raddqn study-times` reads how the wall time split.

from snakemake.utils import min_version

min_version("8.0")


configfile: "config/config.yaml"


include: "rules/common.smk"
include: "rules/ground_truth.smk"
include: "rules/train.smk"
include: "rules/aggregate.smk"
include: "rules/tables.smk"
include: "rules/check.smk"
include: "rules/figures.smk"
include: "rules/floors.smk"
include: "rules/leaderboard.smk"


report: "report/workflow.rst"


rule all:
    input:
        ALL_TARGETS,
        expand(f"{FIGURES_DIR}/{{name}}.png", name=FIGURES),
        expand(f"{FIGURES_DIR}/source_data/{{name}}.csv.gz", name=FIGURES),
        LB_PUBLISHED,  # the committed leaderboard, redrawn (only with the published bundle)
    default_target: True
