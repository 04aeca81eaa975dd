"""The package's layering: no subpackage imports one that imports it back; the detector is pure."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[1] / "zsd_replay"


def _unit(path: Path) -> str:
    """The layer a module belongs to: its subpackage, or its own name at the top level."""
    rel = path.relative_to(PACKAGE).with_suffix("")
    return rel.parts[0]


def _imports(path: Path) -> set[str]:
    """The zsd_replay layers a module imports, at any depth of the file (lazy imports too)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            if node.module == "zsd_replay":
                names = [f"zsd_replay.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "zsd_replay" and len(parts) > 1:
                found.add(parts[1])
    return found


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        if "_generated" in path.parts:
            continue
        unit = _unit(path)
        graph.setdefault(unit, set()).update(_imports(path) - {unit, "__init__"})
    return graph


def test_no_layer_imports_one_that_imports_it_back() -> None:
    graph = _graph()

    def reaches(start: str, goal: str) -> bool:
        seen, todo = set(), [start]
        while todo:
            node = todo.pop()
            for nxt in graph.get(node, ()):
                if nxt == goal:
                    return True
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return False

    cycles = sorted((a, b) for a, deps in graph.items() for b in deps if reaches(b, a))
    assert not cycles, f"import cycles between layers: {cycles}"


@pytest.mark.parametrize(
    ("layer", "forbidden"),
    [
        ("detector", {"recording", "vehicle", "recorder", "replay", "gate", "viewer", "cli"}),
        ("recording", {"replay", "gate", "viewer", "evaluation", "cli", "recorder"}),
        ("gate", {"replay", "viewer", "evaluation", "cli"}),
        ("replay", {"evaluation", "viewer", "cli"}),
    ],
)
def test_lower_layers_never_import_higher_ones(layer: str, forbidden: set[str]) -> None:
    assert not (_graph()[layer] & forbidden)


def test_rerun_is_imported_by_the_viewer_only() -> None:
    users = set()
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            mods = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            if any(m == "rerun" or m.startswith("rerun.") for m in mods):
                users.add(path.relative_to(PACKAGE).as_posix())
    assert users <= {"viewer.py"}, users
