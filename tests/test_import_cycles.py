"""No import cycle between the packages of colmas_app (imports executed at import time; imports inside
functions and under ``TYPE_CHECKING`` are deliberate late bindings and do not count)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "colmas_app"


def _top_level_imports(tree: ast.Module) -> list[str]:
    out: list[str] = []

    def walk(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                walk(node.orelse)
                continue
            if isinstance(node, ast.Import):
                out.extend(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.append(node.module)
            elif isinstance(node, (ast.If, ast.Try, ast.With)):
                walk(node.body)
                walk(getattr(node, "orelse", []))
                for h in getattr(node, "handlers", []):
                    walk(h.body)
                walk(getattr(node, "finalbody", []))

    walk(tree.body)
    return out


def _package(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "colmas_app" or len(parts) < 2:
        return None
    return parts[1]


def package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT).parts
        # colmas_app/cli.py, errors.py, __init__.py are modules of the top package, each its own node
        src = rel[0].removesuffix(".py") if len(rel) == 1 else rel[0]
        deps = graph.setdefault(src, set())
        for mod in _top_level_imports(ast.parse(path.read_text())):
            pkg = _package(mod)
            if pkg is not None and pkg != src:
                deps.add(pkg)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (found := visit(m)) is not None:
                return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (found := visit(n)) is not None:
            return found
    return None


def test_no_import_cycle_between_packages() -> None:
    cycle = find_cycle(package_graph())
    assert cycle is None, "package import cycle: " + " → ".join(cycle or [])


def test_the_cycle_finder_finds_cycles() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_engine_imports_neither_experiments_nor_env() -> None:
    graph = package_graph()
    assert not graph["engine"] & {"experiments", "env", "viewer"}
    assert not graph["evaluation"] & {"engine", "experiments", "env"}
