# Training (paper Algorithms 1 and 2): each job trains a group of runs as one batch.
#
# config `grouping` picks the jobs: one per case (default), per case x variant, or per run.
# Grouping changes no run's numbers; a killed job resumes its runs from their checkpoints.

GROUPING = config["grouping"]
_W = {"case": "{case}", "variant": "{case}/{variant}", "run": "{case}/{variant}/seed{seed}"}
_OUT = {
    "case": [f"{ROOT}/runs/{{case}}/{v}/seed{s}/{f}" for v in VARIANTS for s in SEEDS
             for f in RUN_FILES],
    "variant": [f"{ROOT}/runs/{{case}}/{{variant}}/seed{s}/{f}" for s in SEEDS
                for f in RUN_FILES],
    "run": [f"{ROOT}/runs/{{case}}/{{variant}}/seed{{seed}}/{f}" for f in RUN_FILES],
}


def group_runs(wc):
    """Names CASE/VARIANT/seedSEED of the runs one training job trains."""
    variants = [wc.variant] if GROUPING != "case" else VARIANTS
    seeds = [wc.seed] if GROUPING == "run" else SEEDS
    return [f"{wc.case}/{v}/seed{s}" for v in variants for s in seeds]


def train_minutes(wc, attempt):
    # generous wall-time estimate for a cluster: about 1.2 ms per run and move on one core,
    # at most 31 moves per episode
    n = len(group_runs(wc))
    return max(10, int(n * config["episodes"] * 31 * 1.2e-3 / 60 / config["threads"]) * attempt)


rule train:
    output:
        _OUT[GROUPING],
    log:
        f"{ROOT}/logs/train/{_W[GROUPING]}.log",
    wildcard_constraints:
        case="|".join(CASES),
        variant="|".join(VARIANTS),
        seed="|".join(str(s) for s in SEEDS),
    threads: config["threads"]
    resources:
        cpus=config["threads"],
        mem_mb=lambda wc: 1000 + 40 * len(group_runs(wc)),
        runtime=train_minutes,
        gpu=1 if config["device"] == "cuda" else 0,
    conda:
        "../envs/raddqn.yaml"
    params:
        runs=lambda wc: " ".join(group_runs(wc)),
        sets=lambda wc: set_flags(wc.case),
        root=f"{ROOT}/runs",
        cases=config["cases_file"],
    shell:
        "raddqn train-batch --run {params.runs} --out {params.root} "
        "--episodes {config[episodes]} {params.sets} --cases {params.cases} "
        "--device {config[device]} --threads {threads} "
        "--checkpoint-every {config[checkpoint_every]} --quiet > {log} 2>&1"
