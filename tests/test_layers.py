"""The package's shape: no import cycle between modules, and each unit imports only from units below it.

The order is the one the package docstring states (``roadside/__init__.py``); the test reads the
imports from the source (module level and inside functions alike), so a late import cannot hide a
cycle or an upward arrow.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import roadside

PACKAGE = Path(roadside.__file__).parent


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _resolve(name: str) -> str | None:
    """The roadside module an imported name belongs to (``roadside.a.b.func`` -> ``roadside.a.b``)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str) -> list[tuple[str, int, bool]]:
    """``(imported module, line, at module level)`` for every ``roadside`` import of ``module``."""
    path = MODULES[module]
    tree = ast.parse(path.read_text())
    top = {id(node) for node in tree.body}
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            target = _resolve(name) if name.startswith("roadside") else None
            if target and target != module:
                found.append((target, node.lineno, id(node) in top))
    return found


def unit_of(module: str) -> str:
    """``roadside.detect3d.pointpillars.ops`` -> ``detect3d``; the root package is ``roadside``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "roadside"


def test_the_stated_order_names_every_unit_once():
    assert len(roadside.LAYERS) == len(set(roadside.LAYERS))
    assert {unit_of(m) for m in MODULES} == set(roadside.LAYERS)


def test_each_unit_imports_only_from_units_below_it():
    rank = {unit: i for i, unit in enumerate(roadside.LAYERS)}
    upward = [f"{MODULES[m].relative_to(PACKAGE.parent)}:{line}: {unit_of(m)} imports {target} ({unit_of(target)})"
              for m in sorted(MODULES) for target, line, _ in imports_of(m)
              if unit_of(target) != unit_of(m) and rank[unit_of(target)] > rank[unit_of(m)]]
    assert upward == []


def test_no_import_cycle_between_modules():
    graph = {m: sorted({t for t, _, _ in imports_of(m)}) for m in MODULES}
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for t in graph[m]:
            if state.get(t) == 1:
                cycles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t, stack + [t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert cycles == []


#: Modules that import parts of ``roadside`` inside functions, on purpose, and why.
DEFERRED = {
    "roadside.cli": "each command loads only its own stack: `--help` or `simulate` need not import torch",
}


def test_roadside_imports_sit_at_module_level():
    late = [f"{MODULES[m].relative_to(PACKAGE.parent)}:{line}: {target}"
            for m in sorted(MODULES) if m not in DEFERRED
            for target, line, top in imports_of(m) if not top]
    assert late == []


@pytest.mark.parametrize("module", sorted(DEFERRED))
def test_deferred_imports_are_listed_for_a_reason(module):
    assert module in MODULES and any(not top for _, _, top in imports_of(module))
