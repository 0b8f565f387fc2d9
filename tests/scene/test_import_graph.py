"""The packages import each other one way only: scene/ below the programs, the coupling layer above them.

Read from the source (every ``import`` statement, at module level or inside a function), not from
``sys.modules``, so a lazy import counts as much as a top-level one.  A program's ``__main__`` is an entry
point, not imported by anything, and may start the coupling layer; it is left out.  The parts reach
scene/ through the entry points of ``pyproject.toml`` (``scene.parts``), which this test also checks.
"""
from __future__ import annotations

import ast
import tomllib
from pathlib import Path

from scene.parts import all_parts

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("scene", "particle_code", "fem_code", "coupling")


def imports_between_packages() -> dict[tuple[str, str], list[str]]:
    """(importer package, imported package) -> the "file:line" of each such import."""
    edges: dict[tuple[str, str], list[str]] = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name == "__main__.py":
                continue
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    target = name.split(".")[0]
                    if target in PACKAGES and target != package:
                        edges.setdefault((package, target), []).append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return edges


def test_scene_imports_no_program():
    edges = imports_between_packages()
    wrong = {target: where for (source, target), where in edges.items() if source == "scene"}
    assert not wrong, f"scene/ imports the parts that use it: {wrong}"


def test_no_two_packages_import_each_other():
    edges = imports_between_packages()
    graph = {p: {t for (s, t) in edges if s == p} for p in PACKAGES}
    done, path = set(), []

    def visit(p):  # depth-first search for a cycle
        if p in path:
            cycle = path[path.index(p):] + [p]
            raise AssertionError("import cycle " + " -> ".join(cycle) + ": "
                                 + "; ".join(f"{a}->{b} at {edges[(a, b)][0]}" for a, b in zip(cycle, cycle[1:])))
        if p in done:
            return
        path.append(p)
        for q in sorted(graph[p]):
            visit(q)
        path.pop()
        done.add(p)

    for p in PACKAGES:
        visit(p)


def test_the_composition_root_lists_every_part():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]["slamsim.parts"]
    assert {p.name for p in all_parts()} == set(declared) == {"particle", "fem", "coupling"}
    assert [p.name for p in all_parts()] == ["particle", "fem", "coupling"]   # the order of checks and launch
    assert {p.name: p.program for p in all_parts()} == {"particle": "particle_code", "fem": "fem_code",
                                                        "coupling": None}
