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
