# Generated floor families (docs/floors.md): the ground truth of every test floor of every
# family (Dijkstra and the optimum, under the optimum's default budgets: stopped uncertified
# with its gap where the search runs out), one job per family (one process: no start-up per
# floor; its JSONs are the cache), and one table over them all. Not part of `all`:
#
#   snakemake --cores 2 floors_ground_truth      results/floors/ground_truth.csv

for _family in FAMILIES:

    rule:
        name:
            f"family_ground_truths_{_family.replace('-', '_')}"
        output:
            [f"{ROOT}/floors/{_family}/ground_truth/{s}.json" for s in TEST_FLOORS[_family]],
        log:
            f"{ROOT}/logs/floors/{_family}.log",
        benchmark:
            f"{ROOT}/benchmarks/floors/{_family}.tsv"
        threads: 1
        resources:
            cpus=1,
            mem_mb=4000,
            # the optimum's time budget on each of a family's test floors, at most
            runtime=len(TEST_FLOORS[_family]) * 2 + 10,
        conda:
            "../envs/raddqn.yaml"
        params:
            family=_family,
            root=f"{ROOT}/floors",
        shell:
            "raddqn floors solve --family {params.family} --split test --dir {params.root} "
            "--quiet > {log} 2>&1"


rule floors_ground_truth:
    input:
        [f"{ROOT}/floors/{f}/ground_truth/{s}.json" for f in FAMILIES for s in TEST_FLOORS[f]],
    output:
        f"{ROOT}/floors/ground_truth.csv",
    log:
        f"{ROOT}/logs/floors/ground_truth.log",
    benchmark:
        f"{ROOT}/benchmarks/floors/ground_truth.tsv"
    params:
        root=f"{ROOT}/floors",
    threads: 1
    resources:
        cpus=1,
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/raddqn.yaml"
    shell:
        "raddqn floors ground-truths --dir {params.root} --split test --out {output} "
        "> {log} 2>&1"
