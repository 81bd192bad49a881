"""The ``raddqn`` command line, run for real (subprocess) and in-process (``main([...])``).

Contract (cli.py's docstring): every bad input ends with one line on stderr naming what is
wrong, exit code 2, no traceback, and nothing written.

The tests at the end ("regressions") pin bugs the CLI once had (a traceback, a multi-line or
unprefixed message, or training on a bad value); the comments say what used to happen.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from raddqn.agent.run_files import EPISODE_COLUMNS
from raddqn.cli import main

IDS = ["case1", "case2", "case3", "case4", "case5", "v1", "v2", "v3", "release"]
ANTI_DIAGONAL = [[x, 9 - x] for x in range(10)]
BASE = ["--case", "case1", "--exploration", "restricted", "--sync", "vanilla", "--seed", "1",
        "--quiet"]
QUICK = [*BASE, "--episodes", "2"]
RUN_FILES = ["episodes.csv", "trajectories.npz", "visits.npz", "model.pt", "greedy.json",
             "run.json"]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "RADDQN_CASES"}
    env["PYTHONUNBUFFERED"] = "1"
    return env


def cli(*args, cwd) -> subprocess.CompletedProcess:
    """``python -m raddqn.cli ARGS`` in ``cwd``; returns the finished process."""
    return subprocess.run([sys.executable, "-m", "raddqn.cli", *map(str, args)], cwd=cwd,
                          env=_env(), capture_output=True, text=True, timeout=120)


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def assert_usage_error(rc: int, out: str, err: str, *needles: str) -> None:
    """Exit 2, nothing on stdout, exactly one line on stderr mentioning every needle."""
    assert "Traceback" not in err, err
    assert rc == 2, (rc, err)
    assert out == "", out
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert err.endswith("\n")
    for n in needles:
        assert n in lines[0], (n, lines[0])


@pytest.fixture(autouse=True)
def _isolate(monkeypatch):
    """No RADDQN_CASES from outside; main() sets torch's thread count, so restore it."""
    monkeypatch.delenv("RADDQN_CASES", raising=False)
    n = torch.get_num_threads()
    yield
    torch.set_num_threads(n)


@pytest.fixture
def run_main(capsys, tmp_path, monkeypatch):
    """In-process ``main(argv)`` run in ``tmp_path``; returns (rc, stdout, stderr)."""
    monkeypatch.chdir(tmp_path)

    def run(*argv):
        rc = main([str(a) for a in argv])
        cap = capsys.readouterr()
        return rc, cap.out, cap.err

    return run


CUSTOM = """\
defaults:
  grid_size: 6
  start: [0, 5]
  exit: [5, 0]
cases:
  alpha:
    title: "Alpha"
    sources:
      - {name: A, pos: [2, 2], strength: 3}
    provenance: test
  beta:
    title: "Beta"
    grid_size: 5
    start: [0, 4]
    exit: [4, 0]
    sources:
      - {name: B1, pos: [1, 1], strength: 2}
      - {name: B2, pos: [3, 3], strength: 7.5}
    provenance: test
"""

BAD_CATALOGUE = """\
cases:
  mine:
    title: "Mine"
    sources:
      - {name: A, pos: [12, 3], strength: 5}
    provenance: test
"""


@pytest.fixture
def custom_cases(tmp_path) -> Path:
    p = tmp_path / "custom.yaml"
    p.write_text(CUSTOM, encoding="utf-8")
    return p


@pytest.fixture
def bad_cases(tmp_path) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(BAD_CATALOGUE, encoding="utf-8")
    return p


# -- cases ---------------------------------------------------------------------------------
def test_cases_lists_the_catalogue(tmp_path):
    r = cli("cases", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == IDS
    assert r.stderr == ""
    assert _tree(tmp_path) == set()


def test_cases_custom_catalogue(run_main, custom_cases):
    rc, out, err = run_main("cases", "--cases", custom_cases)
    assert (rc, err) == (0, "")
    assert out.splitlines() == ["alpha", "beta"]


# -- show ----------------------------------------------------------------------------------
def test_show_case1(tmp_path):
    r = cli("show", "case1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert out.startswith("case1: ")
    head, sep, table = out.partition("exposure")
    assert sep, out
    # the map: row y lists x = 0..9; S at (0, 9), E at (9, 0), sources 1 (2, 2) and 2 (7, 7)
    rows = {int(t[0]): t[1:] for t in map(str.split, head.splitlines())
            if len(t) == 11 and t[0].isdigit()}
    assert sorted(rows) == list(range(10))
    assert rows[9][0] == "S"
    assert rows[0][9] == "E"
    assert rows[2][2] == "1"
    assert rows[7][7] == "2"
    assert sum(c not in "." for r in rows.values() for c in r) == 4
    # the exposure table: rows y = 9 .. 0, 'src' on the sources, sum_i S_i / d^2 elsewhere
    exp = [t for t in map(str.split, table.splitlines()[1:]) if len(t) == 11]
    assert [t[0] for t in exp[:10]] == [str(y) for y in range(9, -1, -1)]
    by_y = {int(t[0]): t[1:] for t in exp[:10]}
    assert by_y[2][2] == "src" and by_y[7][7] == "src"
    assert float(by_y[9][0]) == pytest.approx(10 / 53, abs=0.006)
    assert float(by_y[0][9]) == pytest.approx(10 / 53, abs=0.006)
    assert r.stderr == ""
    assert _tree(tmp_path) == set()


def test_show_custom_case(run_main, custom_cases):
    rc, out, err = run_main("show", "beta", "--cases", custom_cases)
    assert (rc, err) == (0, "")
    assert "grid 5 x 5" in out
    assert "B2" in out and "7.5" in out


# -- ground-truth --------------------------------------------------------------------------
def test_ground_truth_json(tmp_path):
    pytest.importorskip("raddqn.world.ground_truth")
    r = cli("ground-truth", "case1", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    gt = json.loads(r.stdout)
    assert gt["case"] == "case1"
    d, o = gt["dijkstra"], gt["optimum"]
    assert {"path", "exposure", "steps", "n_optimal", "paths", "return", "discounted_return",
            "reward_per_step"} <= set(d)
    assert {"path", "discounted_return", "certified", "upper_bound"} <= set(o)
    assert d["path"] == ANTI_DIAGONAL
    assert d["steps"] == 9
    assert d["n_optimal"] >= 1 and ANTI_DIAGONAL in d["paths"]
    assert d["exposure"] > 0
    assert o["upper_bound"] >= o["discounted_return"] - 1e-9
    assert isinstance(o["certified"], bool)
    assert _tree(tmp_path) == set()


def test_ground_truth_text(run_main):
    pytest.importorskip("raddqn.world.ground_truth")
    rc, out, err = run_main("ground-truth", "case1")
    assert (rc, err) == (0, "")
    assert "Dijkstra" in out and str(ANTI_DIAGONAL) in out
    assert "largest discounted return, gamma 0.9)" in out


def test_ground_truth_text_names_the_gamma_it_solved_for(run_main):
    pytest.importorskip("raddqn.world.ground_truth")
    rc, out, err = run_main("ground-truth", "case1", "--gamma", "0.75")
    assert (rc, err) == (0, "")
    assert "largest discounted return, gamma 0.75)" in out and "gamma 0.9" not in out


# -- bad input: one line, exit 2, nothing written -----------------------------------------
def test_unknown_case_subprocess(tmp_path):
    r = cli("train", "--case", "nope", "--exploration", "vanilla", "--sync", "vanilla",
            "--seed", "1", "--out", tmp_path / "run", "--quiet", cwd=tmp_path)
    assert_usage_error(r.returncode, r.stdout, r.stderr, "nope", "unknown case")
    assert not (tmp_path / "run").exists()
    assert _tree(tmp_path) == set()


def test_unknown_case_ground_truth(run_main):
    pytest.importorskip("raddqn.world.ground_truth")
    assert_usage_error(*run_main("ground-truth", "nope"), "nope", "unknown case")


@pytest.mark.parametrize("cmd", ["show", "train", "train-batch"])
def test_unknown_case(run_main, tmp_path, cmd):
    argv = {"show": ["show", "nope"],
            "train": ["train", "--case", "nope", "--exploration", "vanilla", "--sync",
                      "vanilla", "--seed", "1", "--out", tmp_path / "run", "--quiet"],
            "train-batch": ["train-batch", "--case", "case1", "nope", "--exploration",
                            "vanilla", "--sync", "vanilla", "--seed", "1", "--out",
                            tmp_path / "run", "--quiet"]}[cmd]
    assert_usage_error(*run_main(*argv), "nope")
    assert not (tmp_path / "run").exists()
    assert _tree(tmp_path) == set()


def test_bad_catalogue_subprocess(tmp_path, bad_cases):
    r = cli("cases", "--cases", bad_cases, cwd=tmp_path)
    assert_usage_error(r.returncode, r.stdout, r.stderr, str(bad_cases), "mine",
                       "sources[0].pos", "outside")


@pytest.mark.parametrize("cmd", ["cases", "show", "ground-truth", "train", "train-batch"])
def test_bad_catalogue(run_main, tmp_path, bad_cases, cmd):
    if cmd == "ground-truth":
        pytest.importorskip("raddqn.world.ground_truth")
    run = tmp_path / "run"
    argv = {"cases": ["cases"], "show": ["show", "mine"], "ground-truth": ["ground-truth", "mine"],
            "train": ["train", "--case", "mine", "--exploration", "vanilla", "--sync",
                      "vanilla", "--seed", "1", "--out", run, "--quiet"],
            "train-batch": ["train-batch", "--case", "mine", "--out", run, "--quiet"]}[cmd]
    assert_usage_error(*run_main(*argv, "--cases", bad_cases), str(bad_cases), "'mine'",
                       "sources[0].pos")
    assert not run.exists()
    assert _tree(tmp_path) == {"bad.yaml"}


def test_missing_catalogue(run_main, tmp_path):
    assert_usage_error(*run_main("cases", "--cases", tmp_path / "none.yaml"), "none.yaml")


def test_bad_flags_subprocess(tmp_path):
    run = tmp_path / "run"
    for args, needle in [
        (["cases", "--bogus"], "--bogus"),
        (["train", *QUICK, "--exploration", "foo", "--out", run, "--set", "x=1"], "foo"),
    ]:
        r = cli(*args, cwd=tmp_path)
        assert_usage_error(r.returncode, r.stdout, r.stderr, needle)
    assert not run.exists()
    assert _tree(tmp_path) == set()


@pytest.mark.parametrize("extra, needles", [
    (["--bogus"], ["--bogus"]),
    (["--exploration", "foo"], ["--exploration", "foo"]),
    (["--sync", "foo"], ["--sync", "foo"]),
    (["--seed", "x"], ["--seed"]),
    (["--episodes", "x"], ["--episodes"]),
    (["--set", "nosuchparam=3"], ["nosuchparam"]),
    (["--set", "episodes=-1"], ["episodes"]),
    (["--set", "episodes=0"], ["episodes"]),
    (["--episodes", "-1"], ["episodes"]),
    (["--set", "batch_size=5000"], ["replay_size"]),
    (["--set", "peek_test=nope"], ["peek_test"]),
    (["--set", "reward_mode=nope"], ["nope"]),
    (["--set", "noequals"], ["--set", "noequals"]),
    (["--hyper", "missing.yaml"], ["missing.yaml"]),
])
def test_train_bad_input(run_main, tmp_path, extra, needles):
    run = tmp_path / "run"
    assert_usage_error(*run_main("train", *BASE, "--out", run, *extra), *needles)
    assert not run.exists()
    assert _tree(tmp_path) == set()


def test_train_missing_out(run_main, tmp_path):
    assert_usage_error(*run_main("train", *QUICK), "--out")
    assert _tree(tmp_path) == set()


@pytest.mark.parametrize("missing", ["--case", "--exploration", "--sync", "--seed"])
def test_train_missing_required(run_main, tmp_path, missing):
    argv = list(QUICK)
    i = argv.index(missing)
    del argv[i:i + 2]
    assert_usage_error(*run_main("train", *argv, "--out", tmp_path / "run"), missing)
    assert not (tmp_path / "run").exists()


def test_hyper_file_not_a_mapping(run_main, tmp_path):
    (tmp_path / "h.yaml").write_text("- 1\n- 2\n", encoding="utf-8")
    run = tmp_path / "run"
    assert_usage_error(*run_main("train", *QUICK, "--out", run, "--hyper", "h.yaml"), "h.yaml")
    assert not run.exists()


def test_hyper_file_unknown_key(run_main, tmp_path):
    (tmp_path / "h.yaml").write_text("nosuch: 1\n", encoding="utf-8")
    run = tmp_path / "run"
    assert_usage_error(*run_main("train", *QUICK, "--out", run, "--hyper", "h.yaml"), "nosuch")
    assert not run.exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_device_cuda_without_cuda(tmp_path):
    run = tmp_path / "run"
    r = cli("train", *QUICK, "--out", run, "--device", "cuda", cwd=tmp_path)
    assert_usage_error(r.returncode, r.stdout, r.stderr, "cuda")
    assert not run.exists()
    assert _tree(tmp_path) == set()


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_device_cuda_without_cuda_batch(run_main, tmp_path):
    assert_usage_error(*run_main("train-batch", "--case", "case1", "--exploration", "vanilla",
                                 "--sync", "vanilla", "--seed", "1", "--episodes", "2",
                                 "--out", tmp_path / "root", "--device", "cuda", "--quiet"),
                       "cuda")
    assert _tree(tmp_path) == set()


def test_no_command(run_main):
    assert_usage_error(*run_main())


# -- train ---------------------------------------------------------------------------------
def test_train_writes_a_run(tmp_path):
    run = tmp_path / "run"
    r = cli("train", "--case", "case1", "--exploration", "restricted", "--sync", "vanilla",
            "--seed", "1", "--episodes", "3", "--out", run, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and "Traceback" not in r.stderr
    names = sorted(p.name for p in run.iterdir())
    assert names == sorted(RUN_FILES), names  # no checkpoint.pt, no .tmp leftovers
    assert not any(n.startswith(".") for n in _tree(tmp_path)), _tree(tmp_path)
    assert _tree(tmp_path) == {"run", *(f"run/{n}" for n in RUN_FILES)}

    lines = (run / "episodes.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 4
    assert tuple(lines[0].split(",")) == EPISODE_COLUMNS
    assert [int(x.split(",")[0]) for x in lines[1:]] == [1, 2, 3]
    assert all(len(x.split(",")) == len(EPISODE_COLUMNS) for x in lines[1:])

    with np.load(run / "trajectories.npz") as t:
        assert {"cells", "types", "offsets", "start", "grid_size"} <= set(t.files)
        assert len(t["offsets"]) == 4 and t["offsets"][-1] == len(t["cells"])
        assert int(t["grid_size"]) == 10
    with np.load(run / "visits.npz") as v:
        assert v["all"].shape == (10, 10) and v["last10"].shape == (10, 10)
        assert v["action_types"].shape == (3, 10, 10)

    net = torch.nn.Sequential(torch.nn.Linear(400, 200), torch.nn.LeakyReLU(),
                              torch.nn.Linear(200, 100), torch.nn.LeakyReLU(),
                              torch.nn.Linear(100, 8))
    net.load_state_dict(torch.load(run / "model.pt", weights_only=True))

    greedy = json.loads((run / "greedy.json").read_text(encoding="utf-8"))
    assert greedy["path"][0] == [0, 9]
    assert isinstance(greedy["won"], bool)
    info = json.loads((run / "run.json").read_text(encoding="utf-8"))
    assert info["status"] == "complete"
    assert info["episodes"] == 3 and info["hyper"]["episodes"] == 3
    assert (info["case"]["id"], info["exploration"], info["sync"], info["seed"]) == (
        "case1", "restricted", "vanilla", 1)


def test_train_summary_without_quiet(tmp_path):
    run = tmp_path / "run"
    r = cli("train", "--case", "case1", "--exploration", "vanilla", "--sync", "improvised",
            "--seed", "2", "--episodes", "2", "--out", run, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "case1/vanilla-improvised/seed2" in r.stdout and str(run) in r.stdout
    assert json.loads((run / "run.json").read_text())["status"] == "complete"


# -- train-batch ---------------------------------------------------------------------------
def _expected_runs(root: Path) -> set[Path]:
    return {root / "case1" / f"{e}-vanilla" / f"seed{s}" for e in ("vanilla", "restricted")
            for s in (1, 2)}


def _check_batch(root: Path) -> None:
    found = {p.parent for p in root.rglob("run.json")}
    assert found == _expected_runs(root)
    for d in found:
        info = json.loads((d / "run.json").read_text(encoding="utf-8"))
        assert info["status"] == "complete"
        assert info["episodes"] == 2
        assert d.name == f"seed{info['seed']}"
        assert d.parent.name == f"{info['exploration']}-{info['sync']}"
        assert sorted(p.name for p in d.iterdir()) == sorted(RUN_FILES)


def test_train_batch_grid(tmp_path):
    root = tmp_path / "root"
    r = cli("train-batch", "--case", "case1", "--exploration", "vanilla", "restricted",
            "--sync", "vanilla", "--seed", "1", "2", "--episodes", "2", "--out", root,
            "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    _check_batch(root)


def test_train_batch_runs_file(tmp_path):
    runs = [{"case": "case1", "exploration": e, "sync": "vanilla", "seed": s}
            for e in ("vanilla", "restricted") for s in (1, 2)]
    (tmp_path / "runs.yaml").write_text(json.dumps({"runs": runs}), encoding="utf-8")
    root = tmp_path / "root"
    r = cli("train-batch", "--runs-file", "runs.yaml", "--episodes", "2", "--out", root,
            "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    _check_batch(root)


def test_train_batch_malformed_runs_file_subprocess(tmp_path):
    (tmp_path / "runs.yaml").write_text("runs:\n  - {case: case1, seed: 1}\n", encoding="utf-8")
    root = tmp_path / "root"
    r = cli("train-batch", "--runs-file", "runs.yaml", "--episodes", "2", "--out", root,
            "--quiet", cwd=tmp_path)
    assert_usage_error(r.returncode, r.stdout, r.stderr, "runs.yaml", "runs[0]")
    assert not root.exists()


@pytest.mark.parametrize("text, needles", [
    ("runs: []\n", ["runs.yaml", "runs"]),
    ("runs: 3\n", ["runs.yaml", "runs"]),
    ("- 1\n", ["runs.yaml", "runs"]),
    ("", ["runs.yaml"]),
    ("runs:\n  - {case: case1, exploration: vanilla, sync: vanilla}\n", ["runs[0]"]),
    ("runs:\n  - {case: case1, exploration: vanilla, sync: vanilla, seed: 1, x: 2}\n",
     ["runs[0]"]),
    ("runs:\n  - {case: case1, exploration: vanilla, sync: vanilla, seed: 1}\n  - 7\n",
     ["runs[1]"]),
    ("runs:\n  - {case: case1, exploration: bogus, sync: vanilla, seed: 1}\n", ["bogus"]),
    ("runs:\n  - {case: nope, exploration: vanilla, sync: vanilla, seed: 1}\n", ["nope"]),
])
def test_train_batch_malformed_runs_file(run_main, tmp_path, text, needles):
    (tmp_path / "runs.yaml").write_text(text, encoding="utf-8")
    root = tmp_path / "root"
    assert_usage_error(*run_main("train-batch", "--runs-file", "runs.yaml", "--episodes", "2",
                                 "--out", root, "--quiet"), *needles)
    assert not root.exists()
    assert _tree(tmp_path) == {"runs.yaml"}


def test_train_batch_missing_runs_file(run_main, tmp_path):
    assert_usage_error(*run_main("train-batch", "--runs-file", "none.yaml", "--out",
                                 tmp_path / "root", "--quiet"), "none.yaml")
    assert _tree(tmp_path) == set()


def test_train_batch_bad_choice(run_main, tmp_path):
    assert_usage_error(*run_main("train-batch", "--exploration", "vanilla", "foo", "--out",
                                 tmp_path / "root"), "foo")
    assert _tree(tmp_path) == set()


# -- help ----------------------------------------------------------------------------------
def test_help(tmp_path):
    r = cli("--help", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for word in ("cases", "show", "ground-truth", "train", "train-batch", "bench"):
        assert word in r.stdout
    r = cli("train", "--help", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for opt in ("--case", "--exploration", "--sync", "--seed", "--out", "--episodes", "--set",
                "--hyper", "--device", "--threads", "--checkpoint-every", "--quiet", "--cases"):
        assert opt in r.stdout
    assert _tree(tmp_path) == set()


def test_version(capsys):
    from raddqn import __version__

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out == f"raddqn {__version__}\n"


@pytest.mark.parametrize("cmd, opts", [
    ("train-batch", ["--case", "--exploration", "--sync", "--seed", "--runs-file", "--out"]),
    ("ground-truth", ["--json", "--reward-mode", "--n", "--cases"]),
    ("show", ["--cases"]),
    ("cases", ["--cases"]),
])
def test_subcommand_help(capsys, cmd, opts):
    with pytest.raises(SystemExit) as e:
        main([cmd, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for opt in opts:
        assert opt in out


# -- regressions (see the module docstring) ------------------------------------------------
@pytest.mark.parametrize("n", ["-1", "0", "nan", "inf"])
def test_ground_truth_bad_n(run_main, n):
    """RewardConfig's ValueError used to escape cmd_ground_truth as a traceback (exit 1)."""
    pytest.importorskip("raddqn.world.ground_truth")
    assert_usage_error(*run_main("ground-truth", "case1", f"--n={n}"), "--n")


@pytest.mark.parametrize("extra, needle", [
    (["--threads", "0"], "--threads"),  # was: torch.set_num_threads RuntimeError
    (["--threads", "-2"], "--threads"),
    (["--checkpoint-every", "0"], "--checkpoint-every"),  # was: ZeroDivisionError
    (["--checkpoint-every", "-5"], "--checkpoint-every"),
    (["--set", "episodes=[1"], "episodes"),  # was: yaml ParserError from --set parsing
    (["--set", "episodes=[1\n2"], "episodes"),  # a line break in the value
    (["--set", "gamma=abc"], "gamma"),  # was: accepted, TypeError inside training
    (["--set", "hidden=[a, b]"], "hidden"),  # was: accepted, TypeError in FlatMLP
    (["--set", "lr=abc"], "lr"),  # was: accepted, trained with lr "abc", exit 0
    (["--seed", "-1"], "--seed"),  # torch would alias it to 2**64 - 1
    (["--seed", str(2 ** 64)], "--seed"),  # was: overflow traceback in manual_seed
])
def test_train_bad_value(run_main, tmp_path, extra, needle):
    run = tmp_path / "run"
    try:
        result = run_main("train", *QUICK, "--out", run, *extra)
    finally:
        written = run.exists()
    assert not written
    assert_usage_error(*result, needle)
    assert _tree(tmp_path) == set()


@pytest.mark.parametrize("run, field", [
    ("{case: case1, exploration: vanilla, sync: vanilla, seed: abc}", "seed"),  # was: int()
    ("{case: case1, exploration: vanilla, sync: vanilla, seed: [1]}", "seed"),  # TypeError
    ("{case: [case1], exploration: vanilla, sync: vanilla, seed: 1}", "case"),  # unhashable
    ("{case: case1, exploration: vanilla, sync: vanilla, seed: 1.7}", "seed"),  # ran seed1
    ("{case: case1, exploration: vanilla, sync: vanilla, seed: true}", "seed"),  # ran seed1
    ("{case: case1, exploration: vanilla, sync: vanilla, seed: -3}", "seed"),
    ("{case: case1, exploration: [vanilla], sync: vanilla, seed: 1}", "exploration"),
    ("{case: case1, exploration: vanilla, sync: 3, seed: 1}", "sync"),
])
def test_runs_file_bad_field(run_main, tmp_path, run, field):
    (tmp_path / "runs.yaml").write_text(f"runs:\n  - {run}\n", encoding="utf-8")
    root = tmp_path / "root"
    try:
        result = run_main("train-batch", "--runs-file", "runs.yaml", "--episodes", "2",
                          "--out", root, "--quiet")
    finally:
        written = root.exists()
    assert not written
    assert_usage_error(*result, "runs.yaml", f"runs[0].{field}")


@pytest.mark.parametrize("flag", ["--runs-file", "--hyper"])
def test_invalid_yaml_one_line(run_main, tmp_path, flag):
    """PyYAML's error text (several lines) used to be pasted into the message."""
    (tmp_path / "f.yaml").write_text("runs: [\n", encoding="utf-8")
    argv = (["train-batch", "--runs-file", "f.yaml"] if flag == "--runs-file"
            else ["train", *QUICK, "--hyper", "f.yaml"])
    assert_usage_error(*run_main(*argv, "--out", tmp_path / "root"), "f.yaml",
                       "not valid YAML at line 2")
    assert not (tmp_path / "root").exists()


def test_out_is_a_file(run_main, tmp_path):
    """--out naming an existing file used to train, then fail with a FileExistsError."""
    (tmp_path / "afile").write_text("", encoding="utf-8")
    assert_usage_error(*run_main("train", *QUICK, "--out", tmp_path / "afile"), "afile")
    assert _tree(tmp_path) == {"afile"}


def test_out_below_a_file(run_main, tmp_path):
    (tmp_path / "afile").write_text("", encoding="utf-8")
    assert_usage_error(*run_main("train", *QUICK, "--out", tmp_path / "afile" / "run"),
                       "afile")
    assert_usage_error(*run_main("train-batch", "--case", "case1", "--exploration", "vanilla",
                                 "--sync", "vanilla", "--seed", "1", "--episodes", "2",
                                 "--out", tmp_path / "afile", "--quiet"), "afile")
    assert _tree(tmp_path) == {"afile"}


def test_batch_run_dir_is_a_file(run_main, tmp_path):
    """One run's directory exists as a file: nothing at all is trained."""
    root = tmp_path / "root"
    (root / "case1" / "vanilla-vanilla").mkdir(parents=True)
    (root / "case1" / "vanilla-vanilla" / "seed2").write_text("", encoding="utf-8")
    assert_usage_error(*run_main("train-batch", "--case", "case1", "--exploration", "vanilla",
                                 "--sync", "vanilla", "--seed", "1", "2", "--episodes", "2",
                                 "--out", root, "--quiet"), "seed2")
    assert _tree(tmp_path) == {"root", "root/case1", "root/case1/vanilla-vanilla",
                               "root/case1/vanilla-vanilla/seed2"}


@pytest.mark.parametrize("extra, needle", [
    (["--episodes", "0"], "episodes"),  # was: Hyper's ValueError as a traceback
    (["--threads", "0"], "--threads"),
    (["--threads", "-1"], "--threads"),
    (["--case", "nope"], "nope"),  # must fail before the table's header is printed
])
def test_bench_bad_input(run_main, tmp_path, extra, needle):
    assert_usage_error(*run_main("bench", "--which", "a", "--episodes", "2", *extra), needle)
    assert _tree(tmp_path) == set()


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_bench_cuda_without_cuda_subprocess(tmp_path):
    """Under ``python -m raddqn.cli`` bench's UsageError used to escape as a traceback."""
    r = cli("bench", "--which", "a", "--episodes", "2", "--device", "cuda", cwd=tmp_path)
    assert_usage_error(r.returncode, r.stdout, r.stderr, "cuda")
    assert _tree(tmp_path) == set()


def test_prefix_kept_for_paths_starting_with_raddqn(run_main, tmp_path):
    """main() used to omit 'raddqn: ' whenever the message started with 'raddqn' (meant for
    the parser's 'raddqn train: ...'), so a catalogue named raddqn-*.yaml lost the prefix."""
    (tmp_path / "raddqn-cases.yaml").write_text(CUSTOM, encoding="utf-8")
    rc, out, err = run_main("show", "nope", "--cases", "raddqn-cases.yaml")
    assert_usage_error(rc, out, err, "nope")
    assert err.startswith("raddqn: ")


@pytest.mark.parametrize("argv, start", [
    (["cases", "--bogus"], "raddqn: unrecognized arguments: --bogus"),
    ([], "raddqn: the following arguments are required: command"),
    (["train", *QUICK, "--out", "run", "--threads", "x"], "raddqn: train: argument --threads"),
    (["show"], "raddqn: show: give CASE or --floor FILE"),
])
def test_parser_messages_prefixed_once(run_main, tmp_path, argv, start):
    rc, out, err = run_main(*argv)
    assert_usage_error(rc, out, err)
    assert err.startswith(start), err
    assert "raddqn: raddqn" not in err
    assert _tree(tmp_path) == set()


def test_newline_in_case_id(run_main):
    """The unknown-case message did not escape line breaks (cases.get_case)."""
    assert_usage_error(*run_main("show", "a\nb"), "unknown case", "a\\nb")


def test_newline_in_parser_message(run_main):
    assert_usage_error(*run_main("cases", "--bo\ngus"), "--bo\\ngus")


def test_batch_duplicate_runs_in_grid(run_main, tmp_path):
    """The same run twice used to train twice into one directory."""
    assert_usage_error(*run_main("train-batch", "--case", "case1", "--exploration", "vanilla",
                                 "--sync", "vanilla", "--seed", "1", "2", "1", "--episodes",
                                 "2", "--out", tmp_path / "root", "--quiet"),
                       "case1/vanilla-vanilla/seed1", "twice")
    assert _tree(tmp_path) == set()


def test_batch_duplicate_runs_in_runs_file(run_main, tmp_path):
    run = "{case: case1, exploration: vanilla, sync: vanilla, seed: %d}"
    (tmp_path / "runs.yaml").write_text(
        f"runs:\n  - {run % 1}\n  - {run % 2}\n  - {run % 1}\n", encoding="utf-8")
    assert_usage_error(*run_main("train-batch", "--runs-file", "runs.yaml", "--episodes", "2",
                                 "--out", tmp_path / "root", "--quiet"),
                       "runs.yaml", "runs[2]", "runs[0]", "case1/vanilla-vanilla/seed1")
    assert _tree(tmp_path) == {"runs.yaml"}


def test_episodes_wins_over_set_and_hyper(run_main, tmp_path):
    """--episodes wins over --set episodes= and --hyper's episodes (as --help says)."""
    (tmp_path / "h.yaml").write_text("episodes: 7\n", encoding="utf-8")
    run = tmp_path / "run"
    rc, out, err = run_main("train", *BASE, "--out", run, "--hyper", "h.yaml",
                            "--set", "episodes=5", "--episodes", "2")
    assert (rc, err) == (0, "")
    info = json.loads((run / "run.json").read_text(encoding="utf-8"))
    assert info["episodes"] == 2 and info["hyper"]["episodes"] == 2


def test_episodes_precedence_in_help(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "wins over episodes from --hyper and --set episodes=" in out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs a Linux pseudo-terminal")
def test_progress_bar_on_a_terminal_ends_full(tmp_path):
    """On a terminal (a pseudo-terminal 120 columns wide) train-batch shows a tqdm bar with
    episodes done, the recent win rate and moves per second, and it ends at its total."""
    import fcntl
    import pty
    import struct
    import termios

    pid, fd = pty.fork()
    if pid == 0:  # the child: a terminal of 40 x 120 (a new pty has no size: tqdm draws nothing)
        try:
            fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
            os.chdir(tmp_path)
            os.execve(sys.executable, [sys.executable, "-m", "raddqn.cli", "train-batch",
                                       "--case", "case1", "--exploration", "vanilla",
                                       "restricted", "--sync", "vanilla", "--seed", "1",
                                       "--episodes", "20", "--out", "runs"], _env())
        finally:
            os._exit(99)
    out = b""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:  # the child has closed the terminal
            break
        if not chunk:
            break
        out += chunk
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0, out.decode(errors="replace")
    frames = [f for f in out.decode().split("\r") if f.startswith("training:")]
    assert frames and "40/40" in frames[-1]
    assert re.search(r"moves_s=\d+", frames[-1]) and re.search(r"win=[\d.]+", frames[-1])
