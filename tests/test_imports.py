"""The package's import graph: no module imports another that imports it back (directly or
through others), and no module hides an import of the package inside a function."""

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "src" / "raddqn"
MODULES = {p.stem: p for p in PKG.glob("*.py") if p.stem != "__init__"}


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(imported raddqn module, inside a function?) for every import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    local = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            local |= {id(n) for n in ast.walk(node) if isinstance(n, ast.Import | ast.ImportFrom)}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 or (node.module or "").split(".")[0] == "raddqn":
                base = node.module if node.level == 1 else (node.module or "").partition(".")[2]
                if base:
                    out.append((base.split(".")[0], id(node) in local))
                else:  # from . import x, y: submodules, or names of the package itself
                    for a in node.names:
                        out.append((a.name if a.name in MODULES else "__init__", id(node) in local))
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "raddqn":
                    out.append((parts[1] if len(parts) > 1 else "__init__", id(node) in local))
    return out


def _graph() -> dict[str, set[str]]:
    files = {**MODULES, "__init__": PKG / "__init__.py"}
    return {name: {m for m, _ in _imports(p) if m != name} for name, p in files.items()}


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


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle_in_the_package():
    graph = _graph()
    assert {"train", "runner", "hyper", "sync", "exploration", "qnet", "cli"} <= set(graph)
    assert "hyper" in graph["train"] and "train" in graph["runner"]  # the walk sees imports
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_module_imports_the_package_inside_a_function():
    hidden = [f"{name}: raddqn.{m}" for name, p in MODULES.items() for m, local in _imports(p)
              if local]
    assert not hidden, hidden


def test_the_results_module_depends_on_the_run_types_only():
    assert _graph()["results"] <= {"hyper", "__init__"}
