# Ground truth (paper section II-C) and the certified optimum of the agent's objective.


rule ground_truth:
    output:
        "results/ground_truth/{case}.json",
    log:
        "results/logs/ground_truth/{case}.log",
    threads: 1
    resources:
        cpus=1,
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    params:
        cases=config.get("cases_file", "config/cases.yaml"),
    shell:
        "raddqn ground-truth {wildcards.case} --json --cases {params.cases} "
        "> {output} 2> {log}"
