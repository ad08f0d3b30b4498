"""The ``harecap`` command line: thin commands over library functions.

Each sub-command lives in its own module of this package and only parses options, calls one
library function and prints.
"""

import io
import sys
from collections.abc import Callable
from functools import cache
from typing import Any

import typer

from harecap import __version__
from harecap.cli import (
    certify,  # noqa: F401  (adds `rules calibrate` and `rules risk`)
    data,
    demos,
    env,
    experiment,
    report,
    rules,
    run,
    serve,
    view,
)
from harecap.cli.common import STATE, os_error_line, say_error, show_warnings
from harecap.errors import HarecapError

app = typer.Typer(
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    help="Recursive LLM agents made cheaper: ReCAP, HaReCAP rule grounding, benchmarks, reports.",
    epilog="Example: harecap demo --fetch (the offline demo); harecap run CONFIG --model sim "
    "--limit 5; harecap COMMAND --help for each command's options and examples.",
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"harecap {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    debug: bool = typer.Option(False, "--debug", help="Show full tracebacks instead of one line."),
    version: bool = typer.Option(
        False,
        "--version",
        callback=_print_version,
        is_eager=True,
        help="Print harecap's version and exit.",
    ),
) -> None:
    STATE.debug = debug


app.add_typer(env.app, name="env")
app.add_typer(data.app, name="data")
app.add_typer(rules.app, name="rules")
app.add_typer(demos.app, name="demos")
run.register(app)
report.register(app)
experiment.register(app)
serve.register(app)
view.register(app)


@cache
def command() -> Callable[[], Any]:
    """The command tree, built once per process (typer rebuilds it on every ``app()`` call)."""
    return typer.main.get_command(app)


def printable_output() -> None:
    r"""Let stdout write what its encoding lacks as ``\xb7`` escapes, as stderr already does.

    Under a locale that is not UTF-8 (plain C with Python's UTF-8 mode off, Latin-1), the
    summary's ``·`` or a task's non-ASCII name would otherwise fail the command after its work
    is done.
    """
    if isinstance(sys.stdout, io.TextIOWrapper):
        sys.stdout.reconfigure(errors="backslashreplace")


def main() -> None:
    """Entry point of the ``harecap`` script."""
    printable_output()
    show_warnings()
    try:
        command()()
    except HarecapError as e:
        if STATE.debug:
            raise
        say_error(str(e))  # literal text: "pip install 'harecap[plots]'" is no markup
        sys.exit(e.exit_code)
    except OSError as e:  # a file-system error no command foresaw: still one line
        if STATE.debug:
            raise
        say_error(os_error_line(e) + " (harecap --debug shows the traceback)")
        sys.exit(2)
