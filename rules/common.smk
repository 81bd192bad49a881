# Shared helpers: config checks, the run grid, run directories and the training groups.
#
# The workflow runs in the environment that holds the raddqn package (the README's set-up line
# installs both); every default of the study comes from the package (raddqn.study.defaults), so that no
# value is typed twice.

import json
import os
import re
import sys
from pathlib import Path

import yaml
from snakemake.utils import validate

try:
    from raddqn.study.bundle import BundleError, verify as verify_bundle
    from raddqn.world.cases import get_case
    from raddqn.agent.hyper import Hyper
    from raddqn.agent.run_id import RUN_PATTERN, run_name, variant_name
    from raddqn.study.defaults import extra_seeds, workflow_defaults
    from raddqn.world.grid import MAX_MOVES
    from raddqn.world.families import load_families, split_seeds
    from raddqn.study.scaling import FIGURE as SCALING_FIGURE, TIMINGS as SCALING_TIMINGS
except ImportError as e:
    sys.exit(f"config error: the workflow needs the raddqn package importable ({e}); "
             "install it with `pip install -e .` in the environment that runs snakemake")


def _shown(path):
    rel = os.path.relpath(path)
    return str(path) if rel.startswith("..") else rel


CONFIG_FILES = [_shown(f) for f in workflow.configfiles] or ["config/config.yaml"]  # later wins
CONFIG_ARGS = dict(getattr(workflow.config_settings, "config", None) or {})  # --config KEY=...


def _source(field, reason=""):
    """Where the value of ``field`` came from: --config, the last config file that sets its
    top-level key (a profile's configfile among them), or the package's defaults."""
    keys = [str(field).split("/")[0]]
    if keys[0] == "(top level)":  # e.g. an unknown key: the ones the message quotes
        keys = re.findall(r"'([^']+)'", reason)
    for key in keys:
        if key in CONFIG_ARGS:
            return "--config"
        for f in reversed(CONFIG_FILES):
            try:
                with open(f, encoding="utf-8") as fh:
                    d = yaml.safe_load(fh) or {}
            except (OSError, yaml.YAMLError):
                continue
            if isinstance(d, dict) and key in d:
                return f
        if key in workflow_defaults():
            return "raddqn.study.defaults (the package's default)"
    return CONFIG_FILES[-1]


def _config_error(field, reason):
    # one line, before any job: where the value came from, the field and the reason
    sys.exit(f"config error: {_source(field, reason)}: {field}: {reason}")


def _typed(v):
    """`--config seeds=[1,2]` or `'hyper={lr: 0.002}'` hands nested values over as strings:
    read them as YAML scalars (numbers, booleans), recursively; typed values pass unchanged."""
    if isinstance(v, dict):
        return {k: _typed(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_typed(x) for x in v]
    if not isinstance(v, str):
        return v
    try:
        t = yaml.safe_load(v)
    except yaml.YAMLError:
        return v
    if isinstance(t, str):
        try:
            return float(t)  # YAML 1.1 reads 1e-3 as a string
        except ValueError:
            return t
    return t if t is None or isinstance(t, (int, float, bool)) else v


for _k in ("seeds", "hyper", "case_hyper", "dnc", "intervals", "stability", "extra_seeds"):
    if isinstance(config.get(_k), (list, dict)):
        config[_k] = _typed(config[_k])
# the study's keys that the config file leaves out take the package's defaults (a mapping such
# as dnc may also be given in part)
for _k, _v in workflow_defaults().items():
    if _k not in config:
        config[_k] = _v
    elif isinstance(_v, dict) and isinstance(config[_k], dict):
        config[_k] = {**_v, **config[_k]}
try:
    validate(config, "../config/schema.yaml")
except Exception as e:  # snakemake.exceptions.WorkflowError wrapping a jsonschema error
    cause = e.__cause__ or e.__context__ or e
    where = ""
    for part in getattr(cause, "absolute_path", []):  # e.g. explorations/1
        where = f"{where}/{part}" if where else str(part)
    where = where or "(top level)"
    _config_error(where, str(getattr(cause, "message", cause)).splitlines()[0])

ROOT = config["results"].rstrip("/")
CASES = list(config["cases"])
EXPLORATIONS = list(config["explorations"])
SYNCS = list(config["syncs"])
SEEDS = list(config["seeds"])
VARIANTS = [variant_name(e, s) for e in EXPLORATIONS for s in SYNCS]
TABLE_CASES = list(config["table2_cases"])
RUN_FILES = ["run.json", "episodes.csv", "trajectories.npz", "visits.npz", "greedy.json",
             "model.pt"]

try:
    with open(config["cases_file"], encoding="utf-8") as f:
        _catalogue = (yaml.safe_load(f) or {}).get("cases") or {}
except OSError as e:
    _config_error("cases_file", f"cannot read {config['cases_file']} ({e.strerror})")
for _field, _ids in (("cases", CASES), ("table2_cases", TABLE_CASES),
                     ("case_hyper", list(config.get("case_hyper", {})))):
    for _c in _ids:
        if _c not in _catalogue:
            _config_error(_field, f"unknown case {_c!r} (not in {config['cases_file']})")
for _c in TABLE_CASES:
    if _c not in CASES:
        _config_error("table2_cases", f"case {_c!r} is not in cases, so it is not trained")
# extra_seeds (not in the default study): `count` more seeds for the cells of `cases`, the
# seeds from raddqn.study.defaults.extra_seeds (never one of `seeds`)
EXTRA_CASES = list(config["extra_seeds"]["cases"]) if config["extra_seeds"]["count"] else []
EXTRA_SEEDS = extra_seeds(config["extra_seeds"]["count"], SEEDS) if EXTRA_CASES else []
for _c in config["extra_seeds"]["cases"]:
    if _c not in CASES:
        _config_error("extra_seeds/cases", f"case {_c!r} is not in cases, so it is not trained")


def case_seeds(case):
    """The seeds of each of a case's cells: `seeds`, and the extra seeds where it has them."""
    return SEEDS + (EXTRA_SEEDS if case in EXTRA_CASES else [])


def case_hyper(case):
    """Hyperparameters of a case's runs: `hyper`, then `case_hyper[case]`, then episodes."""
    h = dict(config.get("hyper") or {})
    h.update((config.get("case_hyper") or {}).get(case, {}))
    h["episodes"] = config["episodes"]
    return h


def case_hyperparameters(case):
    """The case's runs' raddqn.agent.hyper.Hyper (checked below, before any job)."""
    return Hyper.from_dict(case_hyper(case))


for _c in CASES:  # the trainer's own rules
    try:
        case_hyperparameters(_c)
    except (TypeError, ValueError) as e:
        _config_error("hyper" if _c not in config.get("case_hyper", {}) else
                      f"case_hyper/{_c}", str(e))


# runs already under ROOT must have been trained on the catalogue's layout: the catalogue is
# not a rule input (that would retrain every case at any edit), so an edited case is caught
# here, before any job, instead of being summarised with stale runs
def _layout(d):
    return (d.get("grid_size"), list(d.get("start") or []), list(d.get("exit") or []),
            [(list(s["pos"]), float(s["strength"])) for s in d.get("sources") or []])


for _c in CASES:
    try:
        _want = _layout(get_case(_c, config["cases_file"]).to_dict())
    except ValueError as e:  # raddqn.world.cases.CaseError: already "file: case 'id': field: why"
        sys.exit(f"config error: {e}")
    for _p in sorted(Path(ROOT, "runs", _c).glob("*/seed*/run.json")):
        try:
            _got = _layout(json.loads(_p.read_text()).get("case") or {})
        except (OSError, ValueError, KeyError, TypeError):
            continue  # an unreadable run.json is the trainer's to rewrite
        if _got != _want:
            _config_error("cases_file", f"case {_c!r} in {config['cases_file']} is not the "
                          f"layout {_p} was trained on: move or delete {ROOT}/runs/{_c} "
                          "to train the new layout")


# -- the published bundle (config `published`, profiles/published) ------------------------
# When set, the figures, tables, paper comparison and report read the committed results from
# the bundle (raddqn.study.bundle), checked against its manifest here, and nothing is trained.
PUBLISHED = (config.get("published") or "").rstrip("/") or None
FIGURES_DIR = config["figures_dir"].rstrip("/")
if PUBLISHED:
    if EXTRA_CASES:
        _config_error("extra_seeds", f"the bundle {PUBLISHED} holds no extra seeds (draw from "
                      "it with extra_seeds {cases: [], count: 0}; train extra seeds without "
                      "`published`)")
    try:
        _prov = verify_bundle(PUBLISHED)["provenance"]
    except BundleError as e:
        _config_error("published", str(e))
    for _c in CASES:
        if _c not in _prov["cases"]:
            _config_error("cases", f"case {_c!r} is not in the bundle {PUBLISHED} (it holds "
                          f"{', '.join(_prov['cases'])})")
    for _key, _want in (("seeds", sorted(SEEDS)), ("episodes", [config["episodes"]])):
        if sorted(_prov[_key]) != _want:
            _config_error(_key, f"{_want} is not what the bundle {PUBLISHED} was trained with "
                          f"({sorted(_prov[_key])})")
#: where the figures and tables read the study's results: the bundle, or this workflow's runs
DATA = PUBLISHED or ROOT
#: where Table II and the paper comparison go: beside the figures when drawn from the bundle
TABLES = f"{FIGURES_DIR}/tables" if PUBLISHED else ROOT


def case_summary(case):
    """A case's per-run summary (runs.csv) that the tables and figures read."""
    return f"{DATA}/summary/{case}/runs.csv"


def case_episodes(case):
    """A case's per-episode summary: the bundle's .csv.xz or the workflow's .csv.gz."""
    return f"{DATA}/summary/{case}/episodes.csv.{'xz' if PUBLISHED else 'gz'}"


def case_ground_truth(case):
    return f"{DATA}/ground_truth/{case}.json"


def case_visits(case):
    return [f"{DATA}/runs/{run_name(case, v, s)}/visits.npz" for v in VARIANTS
            for s in case_seeds(case)]


def run_dir(case, variant, seed):
    return f"{ROOT}/runs/{run_name(case, variant, seed)}"


def run_files(case, variant, seed, files=RUN_FILES):
    return [f"{run_dir(case, variant, seed)}/{f}" for f in files]


def case_runs(case, files=RUN_FILES):
    return [p for v in VARIANTS for s in case_seeds(case) for p in run_files(case, v, s, files)]


def set_flags(case):
    """`--set KEY=VALUE` flags of a case's hyperparameters (values as JSON, which is YAML)."""
    h = case_hyper(case)
    # the episode count goes to the shell's --episodes; repeated here when it is not Table I's,
    # so that changing it reruns the training jobs (Snakemake's params trigger) while the
    # default's jobs, shell and params stay as they were
    if h["episodes"] == Hyper.episodes:
        h.pop("episodes")
    return " ".join(f"--set {k}={json.dumps(v, separators=(',', ':'))!r}"
                    for k, v in sorted(h.items()))


# the generated families' test floors (rules/floors.smk): the shipped table and manifest
FAMILIES = list(load_families())
TEST_FLOORS = {f: split_seeds(f, "test") for f in FAMILIES}

ALL_TARGETS = [
    *([] if PUBLISHED else [p for c in CASES for p in case_runs(c, ["run.json"])]),
    f"{ROOT}/summary/runs.csv",
    f"{TABLES}/table2.md",
    f"{TABLES}/paper_comparison.md",
    f"{ROOT}/report/fidelity.csv",
    f"{ROOT}/report/config.yaml",
    # the ground truth's cost against the floor's size, from the committed timings
    f"{FIGURES_DIR}/{SCALING_FIGURE}.png",
    f"{FIGURES_DIR}/source_data/{SCALING_FIGURE}.csv.gz",
]


# -- training jobs (rules/train.smk) ------------------------------------------------------
GROUPING = config["grouping"]
# the runs' names with Snakemake's wildcards for the parts a job's grouping leaves open
_W = {"case": "{case}", "variant": "{case}/{variant}", "run": RUN_PATTERN}
_OUT = {
    "case": [f"{ROOT}/runs/{run_name('{case}', v, s)}/{f}" for v in VARIANTS for s in SEEDS
             for f in RUN_FILES],
    "variant": [f"{ROOT}/runs/{run_name('{case}', '{variant}', s)}/{f}" for s in SEEDS
                for f in RUN_FILES],
    "run": [f"{ROOT}/runs/{RUN_PATTERN}/{f}" for f in RUN_FILES],
}


def group_runs(wc):
    """Names CASE/VARIANT/seedSEED of the runs one training job trains."""
    variants = [wc.variant] if GROUPING != "case" else VARIANTS
    seeds = [wc.seed] if GROUPING == "run" else SEEDS
    return [run_name(wc.case, v, s) for v in variants for s in seeds]


def extra_runs(wc):
    """Names CASE/VARIANT/seedSEED of a case's extra-seed runs (rule train_extra)."""
    return [run_name(wc.case, v, s) for v in VARIANTS for s in EXTRA_SEEDS]


def train_minutes(wc, attempt, runs=None):
    # generous wall-time estimate for a cluster: about 1.2 ms per run and move on one core,
    # at most MAX_MOVES + 1 moves per episode (the default move limit: an episode fails after
    # move MAX_MOVES + 1)
    n = len(runs or group_runs(wc))
    minutes = n * config["episodes"] * (MAX_MOVES + 1) * 1.2e-3 / 60 / config["threads"]
    return max(10, int(minutes) * attempt)


# -- figures (rules/figures.smk) -----------------------------------------------------------
from raddqn.study.figures import FIGURES as _FIGURE_TABLE, caption as _caption

# figure -> the cases it shows
FIGURE_CASES = {name: cases for name, (cases, _draw) in _FIGURE_TABLE.items()}
# the figures the configured grid can draw (all of them with the default config)
FIGURES = [n for n, cs in FIGURE_CASES.items() if all(c in CASES for c in cs)]


def figure_inputs(wc):
    cs = FIGURE_CASES[wc.name]
    return ([case_summary(c) for c in cs] + [case_episodes(c) for c in cs]
            + [case_ground_truth(c) for c in cs] + [p for c in cs for p in case_visits(c)])


def figure_caption(wc):
    return _caption(wc.name, config["window"], config["figure_variant"])
