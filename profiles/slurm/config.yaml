# SLURM through the executor plugin (pip install snakemake-executor-plugin-slurm):
#   snakemake --profile profiles/slurm all
# Every rule declares threads, cpus, mem_mb and runtime (minutes), and training jobs gpu when
# config `device` is cuda; the plugin turns them into sbatch requests (a training job asks for
# config `threads` CPUs: `--config threads=2` for two). The account and the partition are the
# cluster's defaults unless you give them:
#   snakemake --profile profiles/slurm all --default-resources slurm_account=ACC slurm_partition=P
# Job states are read with squeue, which works on clusters without accounting (sacct then
# never sees a job finish); where accounting runs, `--slurm-status-command sacct` also works.
# Tested on a one-node SLURM in CI (.ci/slurm).
executor: slurm
jobs: 50
latency-wait: 60
rerun-incomplete: true
retries: 1
slurm-status-command: squeue
