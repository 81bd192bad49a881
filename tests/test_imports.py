"""The package's import graph: layers (a module imports only from its own layer and the layers
below it), no module imports another that imports it back (directly or through others), and no
module hides an import of the package inside a function.

The one import of the package by name: :func:`raddqn.cli.main.main` imports the module that
implements a command (``raddqn.cli.parser.COMMANDS``) when that command runs, so that a
command loads only what it uses. The graph counts those modules as imports of ``cli.main``, so
they are held to the layers and the cycles like any other; no other module imports by name.
Beside the graph: what the commands load (``raddqn --help`` and the floor commands no torch,
pandas, scipy or matplotlib), checked in the modules' text and by running the commands."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "raddqn"
#: the layers, lowest first: the package's own modules (its data files, atomic writes), the
#: world, the agent, the study, the planner in real units, the command line
LAYERS = ("", "world", "agent", "study", "leaderboard", "planner", "cli")
BASE = ("data", "files")  #: the base layer's modules beside the package's __init__
#: the module that imports the commands' implementations by name, and where they are named
DISPATCHER, TABLE = "cli.main", "cli.parser"
#: the module that imports a user's agent by the name the leaderboard's configuration gives
USER_CODE = "leaderboard.agents"
#: libraries that take a good part of a second (or more) to import
HEAVY = ("torch", "pandas", "scipy", "networkx", "matplotlib", "seaborn", "tqdm")


def _name(path: Path) -> str:
    """A module's dotted name inside the package: "agent.train", "data", "cli" (a package's
    __init__ is the package)."""
    parts = list(path.relative_to(PKG).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_name(p): p for p in PKG.rglob("*.py")}


def _resolve(importer: str, is_pkg: bool, level: int, module: str | None) -> str:
    """The dotted name (inside the package) that a relative or absolute import names."""
    if level == 0:
        return (module or "").partition(".")[2] if (module or "").startswith("raddqn") else ""
    base = importer.split(".") if importer else []
    if not is_pkg:
        base = base[:-1]
    base = base[:len(base) - (level - 1)] if level > 1 else base
    return ".".join([*base, *([module] if module else [])])


def _imports(name: str, path: Path) -> list[tuple[str, bool]]:
    """(imported module of the package, inside a function?) for every import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    local = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            local |= {id(n) for n in ast.walk(node) if isinstance(n, ast.Import | ast.ImportFrom)}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0 and not (node.module or "").startswith("raddqn"):
                continue
            target = _resolve(name, is_pkg, node.level, node.module)
            for a in node.names:  # "from . import x": a submodule x, or a name of the package
                sub = f"{target}.{a.name}" if target else a.name
                out.append((sub if sub in MODULES else target, id(node) in local))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "raddqn":
                    out.append((a.name.partition(".")[2], id(node) in local))
    return out


def _commands() -> dict[str, str]:
    """``COMMANDS`` of cli.parser, read from its text: command path -> "MODULE:FUNCTION"."""
    tree = ast.parse(MODULES[TABLE].read_text(encoding="utf-8"))
    (node,) = [n for n in tree.body if isinstance(n, ast.Assign)
               and any(isinstance(t, ast.Name) and t.id == "COMMANDS" for t in n.targets)]
    return ast.literal_eval(node.value)


def _dispatched() -> set[str]:
    """The modules the dispatcher imports by name: those of the commands' table."""
    return {"cli." + v.partition(":")[0] for v in _commands().values()}


def _graph(dispatch: bool = True) -> dict[str, set[str]]:
    """Module -> the package's modules it imports; with ``dispatch``, the dispatcher's imports
    by name counted as its imports."""
    g = {name: {m for m, _ in _imports(name, p) if m != name} for name, p in MODULES.items()}
    if dispatch:
        g[DISPATCHER] |= _dispatched()
    return g


def _closure(graph: dict[str, set[str]], start: str) -> set[str]:
    """``start`` and every module it imports, directly or through others."""
    seen, todo = set(), [start]
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo += graph.get(n, ())
    return seen


def _top_level_libraries(path: Path) -> set[str]:
    """The third-party (and standard) libraries a module imports when it is imported: every
    import outside a function and outside ``if TYPE_CHECKING:``, by its top-level name."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) or (
                isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)):
            skip |= {id(n) for n in ast.walk(node) if n is not node or isinstance(node, ast.If)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            out.add((node.module or "").split(".")[0])
    return out - {"raddqn", "__future__"}


def _layer(name: str) -> int:
    top = name.split(".")[0] if "." in name or name in LAYERS else ""
    return LAYERS.index(top)


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(n):
        state[n] = 1
        path.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return path[path.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        path.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def _upward(graph: dict[str, set[str]]) -> list[str]:
    """Imports from a lower layer into a higher one (the package's own __init__ exempt: it
    registers the environment by name only)."""
    return sorted(f"{a} imports {b}" for a, bs in graph.items() for b in bs
                  if a and _layer(b) > _layer(a))


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_layer_rule_flags_an_upward_import():
    assert _upward({"world.env": {"agent.hyper"}, "agent.train": {"world.core"}}) == [
        "world.env imports agent.hyper"]
    assert _upward({"cli.main": {"study.tables", "data"}, "data": set()}) == []
    assert _layer("data") == 0 and _layer("world") == 1 and _layer("cli.speed") == 6


def test_the_walk_resolves_relative_and_absolute_imports():
    graph = _graph()
    assert {"agent.train", "agent.runner", "agent.hyper", "world.core", "cli.main",
            "study.tables"} <= set(graph)
    assert "agent.hyper" in graph["agent.train"] and "agent.train" in graph["agent.runner"]
    assert "world.core" in graph["agent.train"] and "agent.hyper" in graph["study.tables"]
    assert "cli.main" in graph["cli"]


@pytest.mark.parametrize("layer", LAYERS[1:])
def test_every_module_lives_in_a_layer(layer):
    assert any(n.startswith(layer + ".") for n in MODULES), layer
    assert all(n in LAYERS or "." in n or n in BASE for n in MODULES if n)


def test_no_module_imports_from_a_higher_layer():
    bad = _upward(_graph())
    assert not bad, bad


def test_no_import_cycle_in_the_package():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_module_imports_the_package_inside_a_function():
    hidden = [f"{name}: raddqn.{m}" for name, p in MODULES.items() for m, local in
              _imports(name, p) if local]
    assert not hidden, hidden


def _imports_by_name(path: Path) -> int:
    """Calls in ``path`` that import a module by name (``importlib.import_module``,
    ``__import__``), which the graph would not see."""
    return sum(isinstance(n, ast.Call) and (
        isinstance(n.func, ast.Name) and n.func.id in ("import_module", "__import__")
        or isinstance(n.func, ast.Attribute) and n.func.attr == "import_module")
        for n in ast.walk(ast.parse(path.read_text(encoding="utf-8"))))


def test_only_the_dispatcher_imports_by_name():
    """An import by name would hide an import from the graph: only cli.main makes one, of the
    modules of the commands' table (counted in the graph as its imports), and the leaderboard's
    one of a user's agent (user code the configuration names, never a module of the
    package)."""
    users = sorted(n for n, p in MODULES.items() if _imports_by_name(p))
    assert users == sorted([DISPATCHER, USER_CODE]), users
    assert _imports_by_name(MODULES[DISPATCHER]) == 1
    assert _imports_by_name(MODULES[USER_CODE]) == 1


def test_the_commands_table_names_functions_of_the_command_line():
    table = _commands()
    assert {"cases", "show", "ground-truth", "train", "check", "bench", "floors list",
            "scaling figure"} <= set(table)
    for command, target in table.items():
        module, _, function = target.partition(":")
        name = f"cli.{module}"
        assert name in MODULES, (command, target)
        tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
        assert function in {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}, target
    assert _dispatched() <= _graph()[DISPATCHER]
    assert TABLE not in _dispatched() and DISPATCHER not in _dispatched()


def test_every_command_of_the_parser_is_in_the_table_and_back():
    """Each leaf parser names its implementation by a key of COMMANDS (``command_path``), and
    every key belongs to a leaf."""
    import argparse

    from raddqn.cli.parser import COMMANDS, build_parser

    def leaves(parser):
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            yield parser
        for a in subs:
            for p in a.choices.values():
                yield from leaves(p)

    paths = [p.get_default("command_path") for p in leaves(build_parser())]
    assert None not in paths
    assert sorted(paths) == sorted(COMMANDS)


def test_the_parser_loads_no_heavy_library():
    """raddqn --help (and a bad flag) loads cli.main and what it imports, not the commands'
    implementations: none of those modules imports torch, pandas, scipy, networkx or
    matplotlib when it is imported."""
    parsing = _closure(_graph(dispatch=False), DISPATCHER)
    assert {"cli.parser", "cli.common", "agent.hyper", "study.defaults", "world.cases"} <= parsing
    assert not parsing & _dispatched()
    heavy = {n: sorted(_top_level_libraries(MODULES[n]) & set(HEAVY)) for n in parsing}
    assert not {n: v for n, v in heavy.items() if v}, heavy


def test_the_library_finder_skips_functions_and_type_checking(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import numpy as np\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                 "    import torch\nfrom .x import y\n\ndef f():\n    import pandas\n")
    assert _top_level_libraries(f) == {"numpy", "typing"}


def _loaded(*args: str) -> set[str]:
    """The top-level names of every module ``python -m raddqn.cli ARGS`` imported (Python's
    -X importtime lists each on stderr), the command having exited with 0."""
    env = {**os.environ, "PYTHONPATH": str(PKG.parent)}
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "raddqn.cli", *args],
                       capture_output=True, text=True, env=env, cwd=PKG.parents[1])
    assert r.returncode == 0, r.stderr[-2000:]
    names = [ln.rpartition("|")[2].strip() for ln in r.stderr.splitlines()
             if ln.startswith("import time:")]
    assert "raddqn.cli.parser" in names
    return {n.split(".")[0] for n in names}


def test_raddqn_help_imports_no_torch():
    loaded = _loaded("--help")
    assert "numpy" in loaded  # the finder sees the imports: Gymnasium's registration needs it
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


#: commands that answer at once, and the heavy libraries each may load
LIGHT_COMMANDS = [
    (("train", "--help"), ()),
    (("cases",), ()),
    (("show", "case1"), ()),
    (("floors", "list"), ()),
    (("floors", "split", "paper-10", "test"), ()),
    (("floors", "show", "paper-10", "0"), ("networkx",)),  # --png's Dijkstra path
    (("ground-truth", "case1"), ("networkx",)),  # Dijkstra
    (("fidelity",), ()),
    (("plan", "examples/plan-lab.yaml", "--no-map", "--json"), ("scipy",)),  # its Dijkstra
]


@pytest.mark.parametrize("args, allowed", LIGHT_COMMANDS,
                         ids=[" ".join(a) for a, _ in LIGHT_COMMANDS])
def test_the_light_commands_load_no_torch_pandas_scipy_or_matplotlib(args, allowed):
    loaded = _loaded(*args)
    assert loaded & set(HEAVY) <= set(allowed), sorted(loaded & set(HEAVY))


def test_training_loads_no_study_libraries(tmp_path):
    """raddqn train loads torch and pandas (a run's files), not scipy, networkx or
    matplotlib."""
    loaded = _loaded("train", "--case", "case1", "--exploration", "restricted", "--sync",
                     "vanilla", "--seed", "1", "--episodes", "1", "--quiet", "--step",
                     "reference", "--out", str(tmp_path / "run"))
    assert {"torch", "pandas"} <= loaded
    assert not loaded & {"scipy", "networkx", "matplotlib", "seaborn"}, loaded & set(HEAVY)


def test_the_run_files_module_depends_on_the_run_types_only():
    assert _graph()["agent.run_files"] <= {"agent.hyper", "files", ""}


def test_the_fingerprint_reads_the_compiler_without_the_trainer():
    """raddqn.agent.fingerprint names the compiler through raddqn.agent.compiler, which needs
    neither the fused step nor the trainer (nor torch), so importing it loads none of them."""
    code = ("import sys, raddqn.agent.compiler; torch = 'torch' in sys.modules; "
            "import raddqn.agent.fingerprint; "
            "print(torch, *(m in sys.modules for m in ('raddqn.agent.fused', "
            "'raddqn.agent.train')))")
    env = {**os.environ, "PYTHONPATH": str(PKG.parent)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True).stdout.split()
    assert out == ["False", "False", "False"]
