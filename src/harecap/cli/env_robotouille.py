"""`harecap env ... robotouille`: placeholder until the robotouille commands are implemented."""

import typer


def register(*, play: typer.Typer, dump: typer.Typer, list_: typer.Typer) -> None:
    """Add the robotouille commands to the `env` verb groups."""
