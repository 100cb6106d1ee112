"""Layers that point down: the model never imports the app, and its modules form no circle.

The imports are read from the source (every ``import`` and ``from … import``, also those
inside functions, which still make a dependency; only ``if TYPE_CHECKING:`` blocks are
left out, as they never run).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MODEL = REPO / "recs_model"


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imported_modules(path: Path, package: str) -> set[str]:
    """Absolute names of every module ``path`` (in ``package``) imports, run-time only."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from . import x / from .mod import y
                base = package if node.level == 1 else package.rsplit(".", node.level - 1)[0]
                module = f"{base}.{node.module}" if node.module else base
                found.add(module)
                if not node.module:  # from . import a, b: each is a module
                    found.update(f"{base}.{alias.name}" for alias in node.names)
            else:
                found.add(node.module or "")
                found.update(f"{node.module}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def model_graph() -> dict[str, set[str]]:
    """recs_model module -> the recs_model modules it imports."""
    modules = {f"recs_model.{p.stem}": p for p in MODEL.glob("*.py") if p.stem != "__init__"}
    graph = {}
    for name, path in modules.items():
        graph[name] = {m for m in imported_modules(path, "recs_model") if m in modules}
    return graph


def test_the_model_never_imports_the_app():
    for path in MODEL.glob("*.py"):
        for module in imported_modules(path, "recs_model"):
            top = module.split(".")[0]
            assert top not in ("app", "viser", "benchmarks", "assets"), (path.name, module)


def test_no_import_circle_inside_the_model():
    graph = model_graph()
    assert "recs_model.cases" in graph["recs_model.calibrate"]  # the parser sees imports
    state: dict[str, str] = {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycle = [*trail[trail.index(nxt):], nxt] if nxt in trail else [node, nxt]
                raise AssertionError("import circle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def test_the_circle_check_finds_a_circle(tmp_path):
    # the check above must be able to fail: a two-module package importing each other
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .a import x\n")
    assert "pkg.b" in imported_modules(pkg / "a.py", "pkg")
    assert "pkg.a" in imported_modules(pkg / "b.py", "pkg")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from .a import x\n")
    assert "pkg.a" not in imported_modules(pkg / "c.py", "pkg")


def test_importing_the_model_loads_neither_viser_nor_plotly():
    code = ("import sys, recs_model; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & "
            "{'viser', 'plotly', 'app', 'trimesh'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout.strip()
    assert out == "[]"


def _edits_sys_path(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if (isinstance(node, ast.Attribute) and node.attr in ("insert", "append", "extend")
                and isinstance(node.value, ast.Attribute) and node.value.attr == "path"
                and isinstance(node.value.value, ast.Name) and node.value.value.id == "sys"):
            return True
    return False


def test_tests_do_not_reach_into_benchmarks():
    for path in (REPO / "tests").glob("*.py"):
        assert not _edits_sys_path(path), path.name
        assert not any(m.split(".")[0] == "benchmarks"
                       for m in imported_modules(path, "tests")), path.name


# -- the app: public model names only, no circle, no other module's private names ----------

APP = REPO / "app"


def _module_of(path: Path, root: Path) -> tuple[str, str]:
    """(module, package) of ``path`` below ``root`` (``app/panels/cycle.py``:
    ``app.panels.cycle``, ``app.panels``)."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
        return ".".join(parts), ".".join(parts)
    return ".".join(parts), ".".join(parts[:-1])


def every_import(path: Path, root: Path) -> list[tuple[str, str | None, int]]:
    """``(module, name, line)`` of every import in ``path``, also those inside functions
    and ``if TYPE_CHECKING:`` blocks; ``name`` is None for ``import module``, and for
    ``from package import name`` the entry is there twice: with ``name``, and as the
    module ``package.name`` (it may be one). Attribute reads ``alias._name`` of an
    imported module count as imports of ``_name``."""
    _, package = _module_of(path, root)
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: list[tuple[str, str | None, int]] = []
    aliases: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append((alias.name, None, node.lineno))
                if alias.asname:
                    aliases[alias.asname] = alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            for alias in node.names:
                found.append((module, alias.name, node.lineno))
                found.append((f"{module}.{alias.name}", None, node.lineno))
                aliases[alias.asname or alias.name] = f"{module}.{alias.name}"
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and node.attr.startswith("_")):
            found.append((aliases[node.value.id], node.attr, node.lineno))
    return found


def _app_modules() -> dict[str, Path]:
    return {_module_of(p, APP)[0]: p for p in APP.rglob("*.py")}


def test_the_app_uses_only_public_names_of_the_model():
    bad = []
    for name, path in sorted(_app_modules().items()):
        for module, imported, line in every_import(path, APP):
            parts = module.split(".")
            if parts[0] != "recs_model":
                continue
            private = [p for p in [*parts[1:], imported or ""] if p.startswith("_")]
            if private or (len(parts) > 1 and parts[1] == "engine"):
                bad.append(f"{name}:{line}: {module} {imported or ''}".strip())
    assert bad == []


def app_graph() -> dict[str, set[str]]:
    """app module -> the app modules it imports (function-level and TYPE_CHECKING too)."""
    modules = _app_modules()
    return {name: {m for m, _, _ in every_import(path, APP) if m in modules and m != name}
            for name, path in modules.items()}


def test_no_import_circle_inside_the_app_counting_every_import():
    import graphlib

    import pytest

    graph = app_graph()
    assert "app.panels.controls" in graph["app.wording"]  # a function-level import
    assert "app.scene.stage" in graph["app.scene.cycle"]  # under TYPE_CHECKING
    try:
        graphlib.TopologicalSorter(graph).prepare()
    except graphlib.CycleError as err:
        raise AssertionError("import circle: " + " <- ".join(err.args[1])) from None
    with pytest.raises(graphlib.CycleError):  # (the check can fail)
        graphlib.TopologicalSorter({"a": {"b"}, "b": {"a"}}).prepare()


def test_no_app_module_imports_another_ones_private_names():
    modules = _app_modules()
    bad = []
    for name, path in sorted(modules.items()):
        for module, imported, line in every_import(path, APP):
            if module in modules and module != name and imported and imported.startswith("_") \
                    and not imported.startswith("__"):
                bad.append(f"{name}:{line}: {module}.{imported}")
    assert bad == []
