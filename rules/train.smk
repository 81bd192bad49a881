# Training (paper Algorithms 1 and 2): each job trains a group of runs as one batch.
#
# config `grouping` picks the jobs: one per case, per case x variant (default), or per run.
# Grouping changes no run's numbers; a killed job resumes its runs from their checkpoints.
# The extra seeds of config `extra_seeds` (not in the default study) train as one job per case.

rule train:
    output:
        _OUT[GROUPING],
    log:
        f"{ROOT}/logs/train/{_W[GROUPING]}.log",
    benchmark:
        f"{ROOT}/benchmarks/train/{_W[GROUPING]}.tsv"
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
        # the runs' root: ROOT/runs, read off the first output ROOT/runs/CASE/VARIANT/seedS/...
        root=lambda wc, output: str(Path(output[0]).parents[3]),
        cases=config["cases_file"],
        episodes=config["episodes"],
        device=config["device"],
        step=config["step"],
        checkpoint_every=config["checkpoint_every"],
    shell:
        "raddqn train-batch --run {params.runs} --out {params.root} "
        "--episodes {params.episodes} {params.sets} --cases {params.cases} "
        "--device {params.device} --step {params.step} --threads {threads} "
        "--checkpoint-every {params.checkpoint_every} --quiet > {log} 2>&1"


# extra_seeds (not in the default study): one job per case trains its cells' extra seeds
if EXTRA_CASES:

    rule train_extra:
        output:
            [f"{ROOT}/runs/{run_name('{case}', v, s)}/{f}" for v in VARIANTS for s in EXTRA_SEEDS
             for f in RUN_FILES],
        log:
            f"{ROOT}/logs/train/{{case}}-extra.log",
        benchmark:
            f"{ROOT}/benchmarks/train/{{case}}-extra.tsv"
        wildcard_constraints:
            case="|".join(EXTRA_CASES),
        threads: config["threads"]
        resources:
            cpus=config["threads"],
            mem_mb=lambda wc: 1000 + 40 * len(extra_runs(wc)),
            runtime=lambda wc, attempt: train_minutes(wc, attempt, extra_runs(wc)),
            gpu=1 if config["device"] == "cuda" else 0,
        conda:
            "../envs/raddqn.yaml"
        params:
            runs=lambda wc: " ".join(extra_runs(wc)),
            sets=lambda wc: set_flags(wc.case),
            root=lambda wc, output: str(Path(output[0]).parents[3]),
            cases=config["cases_file"],
            episodes=config["episodes"],
            device=config["device"],
            step=config["step"],
            checkpoint_every=config["checkpoint_every"],
        shell:
            "raddqn train-batch --run {params.runs} --out {params.root} "
            "--episodes {params.episodes} {params.sets} --cases {params.cases} "
            "--device {params.device} --step {params.step} --threads {threads} "
            "--checkpoint-every {params.checkpoint_every} --quiet > {log} 2>&1"
