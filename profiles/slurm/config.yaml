# SLURM through the executor plugin (pip install snakemake-executor-plugin-slurm):
#   snakemake --profile profiles/slurm all
# Every rule declares cpus, mem_mb and runtime (minutes); training jobs also gpu when
# config device is cuda. Adjust the account and partition to your site.
executor: slurm
jobs: 50
latency-wait: 60
rerun-incomplete: true
retries: 1
default-resources:
  slurm_account: "your_account"
  slurm_partition: "cpu"
  mem_mb: 2000
  runtime: 30
set-resources:
  train:
    slurm_partition: "cpu"
    cpus_per_task: 2
set-threads:
  train: 2
