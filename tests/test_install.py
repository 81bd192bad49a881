"""The package works from a wheel, installed into a fresh virtual environment outside the
repository: the catalogue and the paper's tables travel as package data (raddqn.data).

Builds and installs for real (about a minute): marked ``install``, run by ``.ci/run``."""

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.install


def _run(args, cwd, timeout=900, env_extra=None):
    env = {**os.environ, **(env_extra or {})}
    p = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert p.returncode == 0, (args, p.stdout[-2000:], p.stderr[-2000:])
    return p.stdout


def test_the_wheel_works_outside_the_repository(tmp_path):
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "-w", str(dist), "-q"],
         tmp_path)
    (wheel,) = dist.glob("raddqn-*.whl")
    env = tmp_path / "venv"
    venv.create(env, with_pip=True)
    py, bin_ = env / "bin" / "python", env / "bin"
    _run([str(py), "-m", "pip", "install", "-q", "-c", str(REPO / "constraints.txt"),
          str(wheel)], tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run([str(py), "-c", "import raddqn; print(raddqn.__file__)"], work)
    assert where.strip().startswith(str(env)) and str(REPO) not in where
    cases = _run([str(bin_ / "raddqn"), "cases"], work).split()
    assert cases[:5] == ["case1", "case2", "case3", "case4", "case5"]
    gt = json.loads(_run([str(bin_ / "raddqn"), "ground-truth", "case1", "--json"], work))
    assert gt["case"] == "case1" and gt["dijkstra"]["steps"] == 9
    out = _run([str(py), "-c", "import gymnasium, raddqn; e = gymnasium.make('RadGrid-v0', "
                "case='case1'); o, i = e.reset(seed=0); print(o.shape, int(i['action_mask'].sum()))"],
               work)
    assert out.split() == ["(400,)", "3"]
    assert "exploration peek" in _run([str(bin_ / "raddqn"), "fidelity"], work)
    # the fused step's source travels in the wheel and builds from there (a fresh cache)
    built = _run([str(py), "-c", "from raddqn.agent import fused; print(fused.resolve_step('fused'))"],
                 work, env_extra={"RADDQN_BUILD_DIR": str(tmp_path / "build")})
    assert built.strip() == "fused" and list((tmp_path / "build").glob("fused_step-*.so"))
