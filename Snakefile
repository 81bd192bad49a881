# Snakemake workflow of the RadDQN replication suite.
#
#   snakemake --cores 2 all                        the whole study (config/config.yaml)
#   snakemake --cores 2 --profile profiles/quick check    the CI tolerance check (small grid)
#   snakemake --cores 2 paper_check                Table II against the paper's, after `all`
#   snakemake --cores 2 results/table2.md          one target and only what it needs
#   snakemake --report results/report.html         the report, after `all`
#
# Stages, one file each under rules/: ground_truth, train, aggregate, tables, check.
# Every option lives in config/config.yaml, validated by config/schema.yaml before any job.

from snakemake.utils import min_version

min_version("8.0")


configfile: "config/config.yaml"


include: "rules/common.smk"
include: "rules/ground_truth.smk"
include: "rules/train.smk"
include: "rules/aggregate.smk"
include: "rules/tables.smk"
include: "rules/check.smk"


report: "report/workflow.rst"


rule all:
    input:
        ALL_TARGETS,
    default_target: True
