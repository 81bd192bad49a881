# Figures: every paper figure (and two it lacked) as its own target, FIGURES_DIR/{name}.png.
# A figure depends only on the cases it shows, so one target trains only those runs.

FIGURES_DIR = config["figures_dir"].rstrip("/")
# figure -> the cases it shows (tests/test_figures.py checks this against raddqn.figures)
FIGURE_CASES = {
    "fig2_reward_function": [],
    "fig3_two_sources": ["case1", "case2"],
    "fig4_three_sources": ["case3", "case4", "case5"],
    "fig5_three_sources_reward": ["case3", "case4", "case5"],
    "fig6_strength_variation": ["v1", "v2", "v3"],
    "fig7_training_compare": ["case3", "case4", "case5"],
    "figS2_two_sources_winmoves": ["case1", "case2"],
    "figS3_two_sources_training_compare": ["case1", "case2"],
    "figS4_two_sources_training_compare_winmoves": ["case1", "case2"],
    "figS5_three_sources_training_compare_winmoves": ["case3", "case4", "case5"],
    **{f"figS{6 + i}_frechet_case{i + 1}": [f"case{i + 1}"] for i in range(5)},
    **{f"figS{11 + i}_action_types_case{i + 1}": [f"case{i + 1}"] for i in range(5)},
    "figS16_seed_sensitivity": ["case1"],
    "fig_optimality_gap": ["case1", "case2", "case3", "case4", "case5", "v1", "v2", "v3"],
    "fig_paths_overview": ["case1", "case2", "case3", "case4", "case5", "v1", "v2", "v3"],
}
# the figures the configured grid can draw (all of them with the default config)
FIGURES = [n for n, cs in FIGURE_CASES.items() if all(c in CASES for c in cs)]


def figure_inputs(wc):
    cs = FIGURE_CASES[wc.name]
    return ([f"{ROOT}/summary/{c}/runs.csv" for c in cs]
            + [f"{ROOT}/summary/{c}/episodes.csv.gz" for c in cs]
            + [f"{ROOT}/ground_truth/{c}.json" for c in cs]
            + [p for c in cs for p in case_runs(c, ["visits.npz"])])


def figure_caption(wc):
    try:
        from raddqn.figures import caption

        return caption(wc.name, config["window"], config["figure_variant"])
    except ImportError:
        return f"Figure {wc.name} (captions need the raddqn package importable)."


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
