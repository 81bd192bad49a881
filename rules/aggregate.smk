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
    benchmark:
        f"{ROOT}/benchmarks/summary/{{case}}.tsv"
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
        # the run directories: the folders of the runs' run.json inputs, in grid order
        dirs=lambda wc, input: " ".join(str(Path(p).parent) for p in input.runs
                                        if Path(p).name == "run.json"),
        out=lambda wc, output: str(Path(output.runs).parent),
        cases=config["cases_file"],
        window=config["window"],
        dnc=config["dnc"],
    shell:
        "raddqn summarize --run-dir {params.dirs} --ground-truth {input.ground_truth} "
        "--window {params.window} --dnc-last {params.dnc[last_episodes]} "
        "--dnc-win {params.dnc[min_win_rate]} --cases {params.cases} --out {params.out} "
        "> {log} 2>&1"


rule summarize:
    input:
        runs=[case_summary(c) for c in CASES],
        episodes=[case_episodes(c) for c in CASES],
    output:
        runs=report(f"{ROOT}/summary/runs.csv", caption="../report/runs.rst",
                    category="Tables"),
        episodes=f"{ROOT}/summary/episodes.csv.gz",
    log:
        f"{ROOT}/logs/summary/all.log",
    benchmark:
        f"{ROOT}/benchmarks/summary/all.tsv"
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
