# Figures: every paper figure (and two it lacked) as its own target, FIGURES_DIR/{name}.png.
# A figure depends only on the cases it shows, so one target trains only those runs.

from raddqn.figures import FIGURES as _FIGURE_TABLE, caption as _caption

FIGURES_DIR = config["figures_dir"].rstrip("/")
# figure -> the cases it shows
FIGURE_CASES = {name: cases for name, (cases, _draw) in _FIGURE_TABLE.items()}
# the figures the configured grid can draw (all of them with the default config)
FIGURES = [n for n, cs in FIGURE_CASES.items() if all(c in CASES for c in cs)]


def figure_inputs(wc):
    cs = FIGURE_CASES[wc.name]
    return ([f"{ROOT}/summary/{c}/runs.csv" for c in cs]
            + [f"{ROOT}/summary/{c}/episodes.csv.gz" for c in cs]
            + [f"{ROOT}/ground_truth/{c}.json" for c in cs]
            + [p for c in cs for p in case_runs(c, ["visits.npz"])])


def figure_caption(wc):
    return _caption(wc.name, config["window"], config["figure_variant"])


rule figure:
    input:
        figure_inputs,
    output:
        report(f"{FIGURES_DIR}/{{name}}.png", caption="../report/figure.rst",
               category="Figures", labels={"figure": "{name}"}),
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
    shell:
        "raddqn figure {wildcards.name} --results {ROOT} --out {output} "
        "--window {config[window]} --variant {config[figure_variant]} "
        "--cases {params.cases} > {log} 2>&1"
