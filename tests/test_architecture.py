"""The import order of DESIGN section 1 and of host/'s rooms, read from the source.

Every ``import`` and ``from ... import`` of every module (top level and inside
functions alike) is resolved to the module it names; the test fails on an import that
runs against the order, and on any import cycle between modules.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("protocol", "firmware_model", "sim", "host")
#: What each top-level package may import (DESIGN section 1).
MAY_IMPORT = {
    "protocol": set(),
    "firmware_model": {"protocol"},
    "sim": set(),
    "host": {"protocol", "sim", "firmware_model"},
}
#: host/'s rooms, in order: a module imports from its own room and those before it.
ROOMS = (("host.errors", "host.outputs", "host.doc_blocks"), ("host.runtime",), ("host.logs",), ("host.ui",),
         ("host.lab",), ("host.commands",), ("host.cli",))


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def imports_of(name: str, path: Path) -> Iterator[str]:
    """Every module ``path`` imports (names inside a package resolved to modules where they are ones)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    known = modules()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for alias in node.names:
                sub = f"{mod}.{alias.name}"
                yield sub if sub in known else mod


def ours(mod: str) -> bool:
    return mod.split(".")[0] in PACKAGES


def room_of(mod: str) -> int:
    for rank, names in enumerate(ROOMS):
        if any(mod == n or mod.startswith(n + ".") for n in names):
            return rank
    raise AssertionError(f"{mod} is in no room of host/: add it to ROOMS and to host/__init__'s table")


GRAPH = {name: sorted({m for m in imports_of(name, path) if ours(m) and m != name})
         for name, path in modules().items()}


@pytest.mark.parametrize("package", PACKAGES)
def test_a_package_imports_only_what_design_section_1_allows(package: str) -> None:
    wrong = [(name, m) for name, deps in GRAPH.items() if name.split(".")[0] == package for m in deps
             if m.split(".")[0] != package and m.split(".")[0] not in MAY_IMPORT[package]]
    assert not wrong, f"{package} may import {sorted(MAY_IMPORT[package]) or 'none of the others'}: {wrong}"


def test_the_host_reaches_the_firmware_by_its_one_entry_point_only() -> None:
    wrong = [(name, m) for name, deps in GRAPH.items() if name.startswith("host") for m in deps
             if m.startswith("firmware_model.")]
    assert not wrong, f"host imports firmware_model's modules: {wrong}"


def test_every_host_module_is_in_a_room_and_imports_run_one_way() -> None:
    against = [f"{name} ({room_of(name)}) imports {m} ({room_of(m)})" for name, deps in GRAPH.items()
               if name.startswith("host.") for m in deps if m.startswith("host.") and room_of(m) > room_of(name)]
    assert not against, "imports against the order of host/'s rooms:\n" + "\n".join(against)


def test_no_import_cycle_anywhere() -> None:
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(name: str) -> None:
        state[name] = 1
        stack.append(name)
        for dep in GRAPH.get(name, ()):
            # A package imports its submodules and they import from it: not a cycle of modules.
            if dep not in GRAPH or name.startswith(dep + ".") or dep.startswith(name + "."):
                continue
            if state.get(dep) == 1:
                cycles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep)
        stack.pop()
        state[name] = 2

    for name in GRAPH:
        if name not in state:
            visit(name)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_checks_see_an_import_against_the_order() -> None:
    """The reader of imports is what the other tests stand on: it must see a real one."""
    assert "host.runtime.link" in GRAPH["host.lab.experiment"]
    assert room_of("host.lab.experiment") > room_of("host.runtime.link")
    assert "host.logs.reader" in GRAPH["host.logs.mcap"]
