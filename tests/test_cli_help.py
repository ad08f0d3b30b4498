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
    for command in ("run", "experiment"):
        shown = RUNNER.invoke(app, [command, "--help"], terminal_width=100).output
        for panel in ("Task selection", "Model", "Method", "Execution", "Output"):
            assert f"─ {panel} " in shown, (command, panel)


def test_version() -> None:
    result = RUNNER.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output == f"harecap {__version__}\n"
