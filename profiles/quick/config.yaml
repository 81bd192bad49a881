# The quick profile: a reduced grid (config/quick.yaml) for smoke tests and the CI check,
#   snakemake --cores 2 --profile profiles/quick check
configfile: config/quick.yaml
rerun-incomplete: true
