# The decide profile: the default study with the extra seeds of config/decide.yaml (the seeds
# that would decide the verdicts inconclusive with five; docs/workflow.md), into results/,
#   snakemake --cores 2 --profile profiles/decide all
configfile: config/decide.yaml
rerun-incomplete: true
