"""Size limits that keep the source readable: short modules and functions, a small agent class.

A module over 500 lines, a function over 60 (its decorators and signature included) or a
``RecapAgent`` over 250 lines fails here with its place, so it is split when it grows rather
than later. ``harecap experiment --help`` keeps to 12 options: what else a run needs is a plan
field (docs/running.md).
"""

import ast
from pathlib import Path

from typer.testing import CliRunner

import harecap
from harecap.cli import app

SOURCE = Path(harecap.__file__).parent
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 60
MAX_AGENT_LINES = 250
MAX_EXPERIMENT_OPTIONS = 12


def _modules() -> list[tuple[Path, str]]:
    return [(path, path.read_text(encoding="utf-8")) for path in sorted(SOURCE.rglob("*.py"))]


def _span(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) -> int:
    first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
    assert node.end_lineno is not None
    return node.end_lineno - first + 1


def test_the_source_is_found() -> None:
    names = {path.name for path, _ in _modules()}
    assert {"core.py", "recap.py", "ground.py"} <= names


def test_no_module_is_over_500_lines() -> None:
    long = [
        f"{path.relative_to(SOURCE)}: {len(text.splitlines())} lines"
        for path, text in _modules()
        if len(text.splitlines()) > MAX_MODULE_LINES
    ]
    assert not long, "split these modules: " + "; ".join(long)


def test_no_function_is_over_60_lines() -> None:
    long = [
        f"{path.relative_to(SOURCE)}:{node.lineno} {node.name}: {_span(node)} lines"
        for path, text in _modules()
        for node in ast.walk(ast.parse(text))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and _span(node) > MAX_FUNCTION_LINES
    ]
    assert not long, "split these functions: " + "; ".join(long)


def test_recap_agent_keeps_to_the_control_flow() -> None:
    tree = ast.parse((SOURCE / "agents" / "recap.py").read_text(encoding="utf-8"))
    (agent,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "RecapAgent"]
    assert _span(agent) <= MAX_AGENT_LINES


def test_experiment_has_at_most_12_options() -> None:
    result = CliRunner().invoke(app, ["experiment", "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    options = [line for line in result.output.splitlines() if line.lstrip("│ ").startswith("-")]
    assert "--help" in result.output
    assert 1 <= len(options) <= MAX_EXPERIMENT_OPTIONS + 1, options  # + --help
