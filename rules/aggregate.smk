# Aggregation: tidy tables of every run (pandas), per case and for the whole grid.


rule summarize_case:
    input:
        runs=lambda wc: case_runs(wc.case),
        ground_truth=f"{ROOT}/ground_truth/{{case}}.json",
    output:
        runs=f"{ROOT}/summary/{{case}}/runs.csv",
        episodes=f"{ROOT}/summary/{{case}}/episodes.csv.gz",
    log:
        f"{ROOT}/logs/summary/{{case}}.log",
    wildcard_constraints:
        case="|".join(CASES),
    threads: 1
    resources:
        cpus=1,
        mem_mb=4000,
        runtime=15,
    conda:
        "../envs/raddqn.yaml"
    params:
        dirs=lambda wc: " ".join(run_dir(wc.case, v, s) for v in VARIANTS for s in SEEDS),
        out=f"{ROOT}/summary/{{case}}",
        cases=config["cases_file"],
    shell:
        "raddqn summarize --run-dir {params.dirs} --ground-truth {input.ground_truth} "
        "--window {config[window]} --dnc-last {config[dnc][last_episodes]} "
        "--dnc-win {config[dnc][min_win_rate]} --cases {params.cases} --out {params.out} "
        "> {log} 2>&1"


rule summarize:
    input:
        runs=expand(f"{ROOT}/summary/{{case}}/runs.csv", case=CASES),
        episodes=expand(f"{ROOT}/summary/{{case}}/episodes.csv.gz", case=CASES),
    output:
        runs=report(f"{ROOT}/summary/runs.csv", caption="../report/runs.rst",
                    category="Tables"),
        episodes=f"{ROOT}/summary/episodes.csv.gz",
    log:
        f"{ROOT}/logs/summary/all.log",
    threads: 1
    resources:
        cpus=1,
        mem_mb=8000,
        runtime=15,
    conda:
        "../envs/raddqn.yaml"
    shell:
        "(raddqn concat --out {output.runs} {input.runs} && "
        "raddqn concat --out {output.episodes} {input.episodes}) > {log} 2>&1"
