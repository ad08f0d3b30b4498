"""The report package reads trajectories only: it imports no agent, model, env or runner code."""

from __future__ import annotations

import ast
from pathlib import Path

import harecap.report

ALLOWED = (
    "harecap.report",
    "harecap.trajectory",
    "harecap.core",
    "harecap.errors",
    "harecap.files",
    "harecap.escape",
    "harecap.stats",
)


def test_report_imports_only_trajectory_and_the_bottom_layer() -> None:
    package = Path(harecap.report.__file__).parent
    found: list[tuple[str, str]] = []
    for path in sorted(package.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            found.extend((path.name, n) for n in names if n.split(".")[0] == "harecap")
    assert found, "the scan found no harecap import at all"
    bad = [(f, n) for f, n in found if not n.startswith(ALLOWED)]
    assert bad == []
