"""What every command module shares: consoles, global options, the interactive play loop."""

import errno
import logging
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from harecap.core import Observation, TextEnv
from harecap.escape import terminal_text
from harecap.report.document import Report
from harecap.report.summary import summary_lines

console = Console()
err_console = Console(stderr=True)

Markdown = Annotated[
    bool,
    typer.Option(
        "--markdown",
        help="Print the whole report as Markdown (default: a summary of at most 30 lines and "
        "the paths of the full report).",
        rich_help_panel="Output",
    ),
]
Only = Annotated[
    list[str] | None,
    typer.Option("--only", help="robotouille or alfworld (repeatable; default: both)."),
]


def listed(heading: str, items: Iterable[str]) -> list[str]:
    """``heading`` followed by ``items``, each indented two spaces; nothing when there are none.

    >>> listed("rules:", ["a", "b"])
    ['rules:', '  a', '  b']
    >>> listed("rules:", [])
    []
    """
    indented = [f"  {item}" for item in items]
    return [heading, *indented] if indented else []


def say_error(message: str, *, label: str = "error") -> None:
    """Print ``label: message`` on stderr, the message literally.

    Brackets in it are kept and control characters replaced: a message may quote a file name
    or a server's reply.
    """
    err_console.print(
        f"[red]{label}:[/] {escape(terminal_text(message))}",
        markup=True,
        highlight=False,
        soft_wrap=True,
    )


def echo_text(text: str) -> None:
    """Print text that came from files or a server on stdout, control characters replaced."""
    typer.echo(terminal_text(text))


def print_report(
    report: Report,
    folder: Path,
    files: Sequence[Path],
    *,
    markdown: bool,
    extra: Sequence[tuple[str, str]] = (),
) -> None:
    """Print a report on stdout: its summary and file paths, or with ``markdown`` all of it.

    ``extra`` holds more Markdown documents written beside it, as (path, text) pairs: printed
    whole with ``markdown``, else named by their path.
    """
    if markdown:
        typer.echo(report.to_markdown(), nl=False)
        for _, text in extra:
            typer.echo("\n" + text, nl=False)
        return
    for line in summary_lines(report, folder=folder, files=files):
        typer.echo(terminal_text(line))
    for path, _ in extra:
        typer.echo(terminal_text(f"also: {path}"))


def os_error_line(error: OSError) -> str:
    """One line for a file-system error: the file, what went wrong, what to do.

    >>> os_error_line(PermissionError(13, "Permission denied", "/data/out"))
    '/data/out: permission denied; fix its permissions or choose another path'
    """
    where = error.filename if error.filename is not None else "a file"
    if error.filename2 is not None:
        where = f"{where} -> {error.filename2}"
    reason = (error.strerror or str(error)).lower()
    hints = {
        errno.EACCES: "fix its permissions or choose another path",
        errno.EPERM: "fix its permissions or choose another path",
        errno.ENOSPC: "free some disk space; then rerun the same command",
        errno.EROFS: "choose a path on a writable file system",
        errno.EEXIST: "a file is in the way of a folder; choose another path",
        errno.ENOTDIR: "a file is in the way of a folder; choose another path",
        errno.EISDIR: "a folder is in the way of a file; choose another path",
    }
    return f"{where}: {reason}; " + hints.get(error.errno or 0, "check the path")


class _StderrLines(logging.Handler):
    """Writes each record as ``level: message`` to the current ``sys.stderr``."""

    def emit(self, record: logging.LogRecord) -> None:
        sys.stderr.write(f"{record.levelname.lower()}: {record.getMessage()}\n")


_WARNINGS = _StderrLines(logging.WARNING)


def show_warnings() -> None:
    """Print harecap's warnings (files skipped, entries ignored) on stderr, one line each."""
    logger = logging.getLogger("harecap")
    if _WARNINGS not in logger.handlers:
        logger.addHandler(_WARNINGS)


@dataclass
class _State:
    debug: bool = False


STATE = _State()
"""Global options set by the top-level callback (``--debug``)."""


def play_at_prompt(env: TextEnv, observation: Observation) -> tuple[int, bool]:
    """Let a person play from ``observation``: an action or its number per line, 'quit' ends.

    Prints the numbered valid actions before each prompt and the observation after each step.
    Returns the valid steps taken and whether the episode ended in success.
    """
    steps = 0
    while True:
        typer.echo("\nValid actions:")
        for i, action in enumerate(observation.valid_actions, 1):
            typer.echo(f"  {i:2}. {action}")
        try:
            line = input("> ").strip()
        except EOFError:
            return steps, False
        if line in ("quit", "exit"):
            return steps, False
        if line.isdigit() and 1 <= int(line) <= len(observation.valid_actions):
            line = observation.valid_actions[int(line) - 1]
        result = env.step(line)
        observation = result.observation
        if result.info.get("valid_action", True):
            steps += 1
        typer.echo(f"\n[step {steps}]\n{observation.text}")
        if result.terminated:
            return steps, bool(result.info.get("success", False))
