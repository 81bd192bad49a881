# The leaderboard (docs/leaderboard.md): every agent of the leaderboard's configuration
# (config key `leaderboard`, default config/leaderboard/leaderboard.yaml) trained on every split
# of both protocols with the same budget, scored against each floor's references, and the
# report over them. Not part of `all`:
#
#   snakemake --cores 2 leaderboard                        results/leaderboard/leaderboard.md
#   snakemake --cores 2 --profile profiles/quick leaderboard      a small one, in minutes
#
# Jobs: one per split for its references (the optimum, Dijkstra, the random policy's expected
# return), one per (agent, protocol, split) for its runs (every seed; a RadDQN variant's runs
# train in one batch), one for the report.
#
# With the published bundle (profiles/published), nothing is trained: `leaderboard` (and `all`)
# redraws the committed run's report from PUBLISHED/leaderboard/ with the configuration it ran
# with: FIGURES_DIR/tables/leaderboard.md, its tables in FIGURES_DIR/tables/leaderboard/, the
# figures in FIGURES_DIR/ and their source data in FIGURES_DIR/source_data/.

try:
    from raddqn.leaderboard.config import LeaderboardConfigError, load_board
except ImportError as e:
    sys.exit(f"config error: the leaderboard needs the raddqn package importable ({e})")

LB_FIGURES = ["leaderboard_iqm", "leaderboard_profiles", "leaderboard_improvement",
              "leaderboard_floors"]
LB_TABLES = ["aggregates", "profiles", "improvement", "verdicts"]
LB_BUNDLE = f"{PUBLISHED}/leaderboard" if PUBLISHED else None
# the bundle's own configuration where it holds a leaderboard
LB_IN_BUNDLE = bool(PUBLISHED) and os.path.exists(f"{LB_BUNDLE}/scores.csv")
LB_FILE = f"{LB_BUNDLE}/leaderboard.yaml" if LB_IN_BUNDLE else config["leaderboard"]
try:
    BOARD = load_board(LB_FILE, check_agents=False)
except LeaderboardConfigError as e:
    _config_error("leaderboard", "; ".join(e.problems))
LB = f"{ROOT}/leaderboard"
LB_CELLS = [(p, s) for p in BOARD.protocols for s in BOARD.protocols[p].splits]
LB_SCORES = [f"{LB}/runs/{p}/{s}/{a}/scores.csv" for p, s in LB_CELLS for a in BOARD.agents]
LB_OUTPUTS = [f"{LB}/{name}" for name in ("leaderboard.md", "scores.csv", "aggregates.csv",
                                          "verdicts.csv")]
# what `all` redraws from the published bundle: nothing where it holds no leaderboard
LB_PUBLISHED = ([f"{TABLES}/leaderboard.md"]
                + [f"{TABLES}/leaderboard/{t}.csv" for t in LB_TABLES]
                + [f"{FIGURES_DIR}/{f}.png" for f in LB_FIGURES]
                + [f"{FIGURES_DIR}/source_data/{f}.csv" for f in LB_FIGURES]
                if LB_IN_BUNDLE else [])


# Longest jobs first, so that no core idles at the end: a job's cost is its runs' steps at the
# agent's measured speed (environment steps per second on one core of the 2-core AMD EPYC,
# docs/leaderboard.md#the-committed-run); agents that do not train cost nothing.
LB_STEPS_PER_S = {"sb3-dqn": 330, "maskable-ppo": 3100, **{a: 2700 for a in BOARD.agents
                                                          if a.startswith("raddqn-")}}


def _lb_cost(protocol, split, agent):
    p = BOARD.protocols[protocol]
    s = p.splits[split]
    runs = len(BOARD.seeds) * (1 if p.name == "generalise" else len(s.cases) or s.floors)
    speed = LB_STEPS_PER_S.get(agent)
    return int(runs * p.budget / speed / 10) if speed else 0


def lb_priority(wildcards):
    return _lb_cost(wildcards.protocol, wildcards.lb_split, wildcards.agent)


def lb_references_priority(wildcards):
    """A split's references before any of its runs: one above its longest run's priority (a
    priority is not passed on to the jobs a job waits for)."""
    return 1 + max(_lb_cost(wildcards.protocol, wildcards.lb_split, a) for a in BOARD.agents)


wildcard_constraints:
    protocol="single-floor|generalise",
    lb_split="[A-Za-z0-9_.-]+",
    agent="[a-z0-9][a-z0-9_.-]*",


if not PUBLISHED:

    rule lb_references:
        output:
            f"{LB}/references/{{protocol}}/{{lb_split}}.json",
        log:
            f"{LB}/logs/references/{{protocol}}/{{lb_split}}.log",
        benchmark:
            f"{LB}/benchmarks/references/{{protocol}}/{{lb_split}}.tsv"
        priority: lb_references_priority
        threads: 1
        resources:
            cpus=1,
            mem_mb=4000,
            runtime=30,
        conda:
            "../envs/raddqn.yaml"
        params:
            config=LB_FILE,
        shell:
            "raddqn leaderboard references --config {params.config} --protocol {wildcards.protocol} "
            "--split {wildcards.lb_split} --out {output} > {log} 2>&1"


    rule lb_run:
        input:
            refs=f"{LB}/references/{{protocol}}/{{lb_split}}.json",
        output:
            f"{LB}/runs/{{protocol}}/{{lb_split}}/{{agent}}/scores.csv",
        log:
            f"{LB}/logs/runs/{{protocol}}/{{lb_split}}/{{agent}}.log",
        benchmark:
            f"{LB}/benchmarks/runs/{{protocol}}/{{lb_split}}/{{agent}}.tsv"
        priority: lb_priority
        threads: 1
        resources:
            cpus=1,
            mem_mb=4000,
            runtime=120,
        conda:
            "../envs/raddqn.yaml"
        params:
            config=LB_FILE,
            out=lambda w: f"{LB}/runs/{w.protocol}/{w.lb_split}/{w.agent}",
        shell:
            "OMP_NUM_THREADS=1 raddqn leaderboard run --config {params.config} --agent {wildcards.agent} "
            "--protocol {wildcards.protocol} --split {wildcards.lb_split} --references {input.refs} "
            "--out {params.out} --quiet > {log} 2>&1"

    rule leaderboard:
        input:
            LB_SCORES,
        output:
            LB_OUTPUTS,
        log:
            f"{LB}/logs/report.log",
        benchmark:
            f"{LB}/benchmarks/report.tsv"
        threads: 1
        resources:
            cpus=1,
            mem_mb=4000,
            runtime=20,
        conda:
            "../envs/raddqn.yaml"
        params:
            config=LB_FILE,
        shell:
            "raddqn leaderboard report --config {params.config} --scores {input} --out {LB} "
            "> {log} 2>&1"


elif LB_IN_BUNDLE:

    rule leaderboard:
        input:
            f"{LB_BUNDLE}/scores.csv",
        output:
            LB_PUBLISHED,
        log:
            f"{ROOT}/logs/leaderboard_report.log",
        benchmark:
            f"{ROOT}/benchmarks/leaderboard_report.tsv"
        threads: 1
        resources:
            cpus=1,
            mem_mb=4000,
            runtime=20,
        conda:
            "../envs/raddqn.yaml"
        params:
            config=LB_FILE,
        shell:
            "raddqn leaderboard report --config {params.config} --scores {input} "
            "--out {TABLES}/leaderboard --md {TABLES}/leaderboard.md --figures {FIGURES_DIR} "
            "--data {FIGURES_DIR}/source_data --no-scores > {log} 2>&1"
