"""`harecap demos`: placeholder until the demo commands are implemented."""

import typer

app = typer.Typer(no_args_is_help=True, help="Build and show the agents' one-shot demos.")
