# Figures: every paper figure (and two it lacked) as its own target, FIGURES_DIR/{name}.png,
# with its source data (every plotted value, one tidy table) in FIGURES_DIR/source_data/.
# A figure depends only on the cases it shows, so one target trains only those runs (or, with
# the published bundle, reads only those cases' files).

rule figure:
    input:
        figure_inputs,
    output:
        png=report(f"{FIGURES_DIR}/{{name}}.png", caption="../report/figure.rst",
                   category="Figures", labels={"figure": "{name}"}),
        data=f"{FIGURES_DIR}/source_data/{{name}}.csv.gz",
    log:
        f"{ROOT}/logs/figures/{{name}}.log",
    benchmark:
        f"{ROOT}/benchmarks/figures/{{name}}.tsv"
    wildcard_constraints:
        name="|".join(FIGURES),
    threads: 1
    resources:
        cpus=1,
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/raddqn.yaml"
    params:
        caption=figure_caption,
        cases=config["cases_file"],
        results=DATA,
        window=config["window"],
        variant=config["figure_variant"],
    shell:
        "raddqn figure {wildcards.name} --results {params.results} --out {output.png} "
        "--data {output.data} "
        "--window {params.window} --variant {params.variant} "
        "--cases {params.cases} > {log} 2>&1"


rule scaling_figure:
    # the ground truth's cost against the floor's size (raddqn.study.scaling), drawn from the
    # committed timings; measure them again with `raddqn scaling measure --out TIMINGS`
    input:
        SCALING_TIMINGS,
    output:
        png=report(f"{FIGURES_DIR}/{SCALING_FIGURE}.png", caption="../report/figure.rst",
                   category="Figures", labels={"figure": SCALING_FIGURE}),
        data=f"{FIGURES_DIR}/source_data/{SCALING_FIGURE}.csv.gz",
    log:
        f"{ROOT}/logs/figures/{SCALING_FIGURE}.log",
    benchmark:
        f"{ROOT}/benchmarks/figures/{SCALING_FIGURE}.tsv"
    threads: 1
    resources:
        cpus=1,
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    params:
        caption="The ground truth's wall time against the floor's size: Dijkstra, the tied "
        "paths and the certified optimum on open N x N floors, log-log, with fitted power laws.",
    shell:
        "raddqn scaling figure --timings {input} --out {output.png} --data {output.data} "
        "> {log} 2>&1"
