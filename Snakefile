# Snakemake workflow of the RadDQN replication suite: a stub for now.
#
# The real workflow (training runs, ground truth, metrics and the paper's figures) comes with
# the workflow issue. Until then `rule all` asks for nothing, so `snakemake -n` and `snakemake`
# do nothing and write nothing.


rule all:
    input:
        [],
