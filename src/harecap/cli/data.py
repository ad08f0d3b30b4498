"""`harecap data`: placeholder until the command group is implemented."""

import typer

app = typer.Typer(no_args_is_help=True, help="data commands.")
