"""docs/running.md lists every option of `harecap run` and `harecap experiment`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import typer.main

from harecap.cli import app

DOC = (Path(__file__).resolve().parents[1] / "docs" / "running.md").read_text(encoding="utf-8")
COMMANDS: Any = typer.main.get_command(app)  # a group of typer's own bundled click


def _table(command: str) -> str:
    """The rows of the page's option table of ``command``."""
    lines = DOC.splitlines()
    header = f"| option (`harecap {command}`) |"
    starts = [i for i, line in enumerate(lines) if line.startswith(header)]
    assert len(starts) == 1, f"docs/running.md needs one table headed {header!r}"
    rows: list[str] = []
    for line in lines[starts[0] :]:
        if not line.startswith("|"):
            break
        rows.append(line)
    return "\n".join(rows)


def _options(command: str) -> list[str]:
    """Every option string of ``command`` as ``--help`` shows it (``--help`` itself left out)."""
    found: list[str] = []
    for param in COMMANDS.commands[command].params:
        if param.param_type_name == "option":
            found.extend(o for o in (*param.opts, *param.secondary_opts) if o != "--help")
    return found


@pytest.mark.parametrize("command", ["run", "experiment"])
def test_every_option_has_a_row(command: str) -> None:
    options = _options(command)
    assert {"--set", "--workers", "-w", "--tasks"} <= set(options)
    table = _table(command)
    missing = [o for o in options if f"`{o}`" not in table and f"`{o} " not in table]
    assert not missing, f"the `harecap {command}` table of docs/running.md lacks {missing}"


def test_the_tables_name_no_option_the_commands_lack() -> None:
    for command in ("run", "experiment"):
        table = _table(command)
        named = {word.strip("`,") for word in table.split() if word.startswith("`-")}
        assert named <= set(_options(command)), (command, named - set(_options(command)))
