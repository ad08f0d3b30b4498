"""Every command and group of `harecap` explains itself: an example, flags shown as flags."""

from __future__ import annotations

from typing import Any

import pytest
import typer.main
from typer.testing import CliRunner

from harecap import __version__
from harecap.cli import app

RUNNER = CliRunner()


def _commands(group: Any, path: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    found = [path]
    if hasattr(group, "commands"):  # a group (typer bundles its own click)
        for name, command in sorted(group.commands.items()):
            found.extend(_commands(command, (*path, name)))
    return found


COMMANDS = _commands(typer.main.get_command(app))


def test_the_walk_finds_every_group_and_command() -> None:
    assert len(COMMANDS) > 25
    assert {(), ("rules",), ("env", "play"), ("run",), ("rules", "learn")} <= set(COMMANDS)


@pytest.mark.parametrize("path", COMMANDS, ids=lambda p: " ".join(p) or "harecap")
def test_every_command_and_group_has_an_example_and_shows_flags_as_flags(
    path: tuple[str, ...],
) -> None:
    result = RUNNER.invoke(app, [*path, "--help"], terminal_width=100)
    assert result.exit_code == 0, result.output
    assert "Example" in result.output
    assert "<bool>" not in result.output


def test_run_and_experiment_group_their_options_into_panels() -> None:
    for command, panels in (
        ("run", ("Task selection", "Model", "Method", "Execution", "Output")),
        ("experiment", ("Task selection", "Model", "Execution", "Output")),
    ):
        shown = RUNNER.invoke(app, [command, "--help"], terminal_width=100).output
        for panel in panels:
            assert f"─ {panel} " in shown, (command, panel)


def test_experiment_keeps_a_dozen_options_that_apply_to_every_plan() -> None:
    shown = RUNNER.invoke(app, ["experiment", "--help"], terminal_width=100).output
    options = [line for line in shown.splitlines() if line.startswith("│ -")]
    assert 8 <= len(options) <= 12, options  # --help included
    assert "--dry-run" in shown
    assert "--support" not in shown  # a plan field now (grounder.supports)


def test_version() -> None:
    result = RUNNER.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output == f"harecap {__version__}\n"
