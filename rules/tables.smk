# Tables: Table II with statistics over seeds, the paper comparison, the fidelity table and the
# effective configuration (both for the report). Table II and the comparison go to TABLES: the
# results root, or FIGURES_DIR/tables when drawn from the published bundle.


rule table2:
    input:
        runs=[case_summary(c) for c in TABLE_CASES],
    output:
        md=report(f"{TABLES}/table2.md", caption="../report/table2.rst", category="Tables"),
        csv=f"{TABLES}/table2.csv",
        tex=f"{TABLES}/table2.tex",
        greedy_md=report(f"{TABLES}/table2_greedy.md", caption="../report/table2_greedy.rst",
                         category="Tables"),
        greedy_csv=f"{TABLES}/table2_greedy.csv",
        greedy_tex=f"{TABLES}/table2_greedy.tex",
    log:
        f"{ROOT}/logs/tables/table2.log",
    benchmark:
        f"{ROOT}/benchmarks/tables/table2.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    params:
        prefix=lambda wc, output: output.csv[:-len(".csv")],
        cases=" ".join(TABLE_CASES),
        i=config["intervals"],
        dnc=config["dnc"],
    shell:
        "raddqn table2 --runs {input.runs} --cases {params.cases} --out-prefix {params.prefix} "
        "--interval {params.i[method]} --greedy-interval {params.i[greedy_method]} "
        "--confidence {params.i[confidence]} --resamples {params.i[resamples]} "
        "--seed {params.i[seed]} --dnc-last {params.dnc[last_episodes]} "
        "--dnc-win {params.dnc[min_win_rate]} > {log} 2>&1"


rule paper_comparison:
    input:
        runs=f"{ROOT}/summary/runs.csv",
        episodes=f"{ROOT}/summary/episodes.csv.gz",
        table=f"{TABLES}/table2.csv",
        paper="config/paper/table2.csv",
        ground_truth=[case_ground_truth(c) for c in CASES],
        scaling=SCALING_TIMINGS,
    output:
        report(f"{TABLES}/paper_comparison.md", caption="../report/paper_comparison.rst",
               category="Paper comparison"),
    log:
        f"{ROOT}/logs/tables/paper_comparison.log",
    benchmark:
        f"{ROOT}/benchmarks/tables/paper_comparison.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    params:
        cases=config["cases_file"],
        window=config["window"],
        i=config["intervals"],
        st=config["stability"],
    shell:
        "raddqn compare --runs {input.runs} --episodes {input.episodes} --table {input.table} "
        "--paper {input.paper} --ground-truth {input.ground_truth} --window {params.window} "
        "--interval {params.i[method]} --greedy-interval {params.i[greedy_method]} "
        "--effect-interval {params.i[effect_method]} --confidence {params.i[confidence]} "
        "--resamples {params.i[resamples]} --seed {params.i[seed]} "
        "--stability-level {params.st[level]} --stability-resamples {params.st[resamples]} "
        "--stability-seed {params.st[seed]} --scaling {input.scaling} --cases {params.cases} "
        "--out {output} > {log} 2>&1"


rule fidelity_table:
    input:
        "config/paper/fidelity.csv",
    output:
        report(f"{ROOT}/report/fidelity.csv", caption="../report/fidelity.rst",
               category="Configuration"),
    log:
        f"{ROOT}/logs/tables/fidelity.log",
    benchmark:
        f"{ROOT}/benchmarks/tables/fidelity.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/raddqn.yaml"
    shell:
        "raddqn fidelity --table {input} --format csv --out {output} > {log} 2>&1"


rule effective_config:
    output:
        report(f"{ROOT}/report/config.yaml", caption="../report/config.rst",
               category="Configuration"),
    log:
        f"{ROOT}/logs/tables/config.log",
    benchmark:
        f"{ROOT}/benchmarks/tables/config.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/raddqn.yaml"
    params:
        # the configuration with the package's defaults filled in (rules/common.smk)
        text=yaml.safe_dump(dict(config), sort_keys=False),
    shell:
        "printf '%s' {params.text:q} > {output} 2> {log}"
