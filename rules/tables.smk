# Tables: Table II with statistics over seeds, the paper comparison, and the fidelity table.


rule table2:
    input:
        runs=expand(f"{ROOT}/summary/{{case}}/runs.csv", case=TABLE_CASES),
    output:
        md=report(f"{ROOT}/table2.md", caption="../report/table2.rst", category="Tables"),
        csv=f"{ROOT}/table2.csv",
        tex=f"{ROOT}/table2.tex",
        greedy_md=report(f"{ROOT}/table2_greedy.md", caption="../report/table2_greedy.rst",
                         category="Tables"),
        greedy_csv=f"{ROOT}/table2_greedy.csv",
        greedy_tex=f"{ROOT}/table2_greedy.tex",
    log:
        f"{ROOT}/logs/tables/table2.log",
    threads: 1
    resources:
        cpus=1,
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    params:
        prefix=f"{ROOT}/table2",
        cases=" ".join(TABLE_CASES),
        b=config["bootstrap"],
    shell:
        "raddqn table2 --runs {input.runs} --cases {params.cases} --out-prefix {params.prefix} "
        "--confidence {params.b[confidence]} --resamples {params.b[resamples]} "
        "--seed {params.b[seed]} --dnc-last {config[dnc][last_episodes]} "
        "--dnc-win {config[dnc][min_win_rate]} > {log} 2>&1"


rule paper_comparison:
    input:
        runs=f"{ROOT}/summary/runs.csv",
        table=f"{ROOT}/table2.csv",
        paper="config/paper/table2.csv",
        ground_truth=expand(f"{ROOT}/ground_truth/{{case}}.json", case=CASES),
    output:
        report(f"{ROOT}/paper_comparison.md", caption="../report/paper_comparison.rst",
               category="Paper comparison"),
    log:
        f"{ROOT}/logs/tables/paper_comparison.log",
    threads: 1
    resources:
        cpus=1,
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    params:
        cases=config["cases_file"],
    shell:
        "raddqn compare --runs {input.runs} --table {input.table} --paper {input.paper} "
        "--ground-truth {input.ground_truth} --confidence {config[bootstrap][confidence]} "
        "--cases {params.cases} --out {output} > {log} 2>&1"


rule fidelity_table:
    input:
        "README.md",
    output:
        report(f"{ROOT}/report/fidelity.csv", caption="../report/fidelity.rst",
               category="Configuration"),
        config=report(f"{ROOT}/report/config.yaml", caption="../report/config.rst",
                      category="Configuration"),
    log:
        f"{ROOT}/logs/tables/fidelity.log",
    threads: 1
    resources:
        cpus=1,
        mem_mb=500,
        runtime=2,
    localrule: True
    run:
        import csv

        lines = open(input[0], encoding="utf-8").read().split("## Fidelity", 1)[1].splitlines()
        rows = [[c.strip() for c in ln.strip().strip("|").split("|")]
                for ln in lines if ln.startswith("|") and not ln.startswith("|---")]
        with open(output[0], "w", newline="", encoding="utf-8") as f:
            csv.writer(f).writerows(rows)
        with open(output.config, "w", encoding="utf-8") as f:
            yaml.safe_dump(dict(config), f, sort_keys=False)
        with open(log[0], "w") as f:
            f.write(f"{len(rows) - 1} fidelity rows\n")
