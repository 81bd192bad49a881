# Checks: the CI check (reduced grid vs committed references: exact on a machine with an
# exact reference, statistical elsewhere; raddqn.study.check) and the
# paper check (the full grid's Table II vs the paper's). Both print their table; neither has
# an output file, so each runs every time it is asked for.


rule check:
    input:
        runs=f"{ROOT}/summary/runs.csv",
        episodes=f"{ROOT}/summary/episodes.csv.gz",
        reference=config["reference"],
        exact=config["reference_exact"],
        paired=config["reference_paired"],
    log:
        f"{ROOT}/logs/check/check.log",
    benchmark:
        f"{ROOT}/benchmarks/check/check.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=1000,
        runtime=2,
    conda:
        "../envs/raddqn.yaml"
    params:
        mode=config["check_mode"],
    shell:
        "raddqn check --summary {input.runs} --reference {input.reference} "
        "--exact {input.exact} --episodes {input.episodes} --paired {input.paired} "
        "--mode {params.mode} 2>&1 | tee {log}"


rule paper_check:
    input:
        table=f"{TABLES}/table2.csv",
        paper="config/paper/table2.csv",
    log:
        f"{ROOT}/logs/check/paper_check.log",
    benchmark:
        f"{ROOT}/benchmarks/check/paper_check.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=1000,
        runtime=2,
    conda:
        "../envs/raddqn.yaml"
    params:
        tolerance=config["paper_tolerance"],
    shell:
        "raddqn paper-check --table {input.table} --paper {input.paper} "
        "--tolerance {params.tolerance} 2>&1 | tee {log}"
