"""app/'s modules import one another without cycles (top-level and function-level imports alike)."""

from __future__ import annotations

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"


def _app_imports(path: Path) -> set[str]:
    """The stickslip.app modules that ``path`` imports anywhere (a function's imports included)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("stickslip.app"):
            parts = node.module.split(".")
            out.update([parts[2]] if len(parts) > 2 else [a.name for a in node.names])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[2] for a in node.names if a.name.startswith("stickslip.app."))
    return out


def test_app_modules_import_no_cycle() -> None:
    graph = {p.stem: _app_imports(p) for p in APP.glob("*.py")}
    done: set[str] = set()

    def visit(name: str, path: list[str]) -> None:
        for dep in sorted(graph.get(name, ())):
            assert dep not in path, "import cycle: " + " -> ".join([*path[path.index(dep) :], dep])
            if dep not in done:
                visit(dep, [*path, dep])
        done.add(name)

    for name in sorted(graph):
        visit(name, [name])
    assert {"live", "snapshot", "panel", "geometry"} <= graph.keys()
