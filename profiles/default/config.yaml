# Workflow profile that Snakemake applies by default (profiles/default): local execution.
# A job killed mid-training leaves its outputs marked incomplete; rerunning resumes its runs
# from their checkpoints, so reruns are allowed without asking.
rerun-incomplete: true
printshellcmds: false
