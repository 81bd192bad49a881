# Snakemake workflow of the RadDQN replication suite.
#
#   snakemake --cores 2 all
#
# Today the workflow computes the ground truth of every case (rules/ground_truth.smk). The
# training grid, Table II, the paper comparison, the CI tolerance check and the figures come
# with the workflow and figures issues, as rules/{train,aggregate,tables,figures,check}.smk.

configfile: "config/config.yaml"


include: "rules/ground_truth.smk"


rule all:
    input:
        expand("results/ground_truth/{case}.json", case=config["cases"]),
