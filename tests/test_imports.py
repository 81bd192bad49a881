"""The package's import graph: layers (a module imports only from its own layer and the layers
below it), no module imports another that imports it back (directly or through others), and no
module hides an import of the package inside a function."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "raddqn"
#: the layers, lowest first: the package's own modules (its data files, atomic writes), the
#: world, the agent, the study, the command line
LAYERS = ("", "world", "agent", "study", "cli")
BASE = ("data", "files")  #: the base layer's modules beside the package's __init__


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


def _graph() -> dict[str, set[str]]:
    return {name: {m for m, _ in _imports(name, p) if m != name} for name, p in MODULES.items()}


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
    assert _layer("data") == 0 and _layer("world") == 1 and _layer("cli.speed") == 4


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
