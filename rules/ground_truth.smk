# Ground truth (paper section II-C) and the certified optimum of the agent's objective,
# under the same reward as the case's training runs.


rule ground_truth:
    output:
        f"{ROOT}/ground_truth/{{case}}.json",
    log:
        f"{ROOT}/logs/ground_truth/{{case}}.log",
    benchmark:
        f"{ROOT}/benchmarks/ground_truth/{{case}}.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    params:
        cases=config["cases_file"],
        # every field of the runs' objective (raddqn.world.reward.OBJECTIVE_FIELDS)
        objective=lambda wc: ("--reward-mode {0.reward_mode} --n {0.reward_n} --gamma {0.gamma} "
                              "--max-moves {0.max_moves}").format(case_hyperparameters(wc.case)),
    shell:
        "raddqn ground-truth {wildcards.case} --json --cases {params.cases} {params.objective} "
        "> {output} 2> {log}"
