"""`harecap env ... alfworld`: placeholder until the alfworld commands are implemented."""

import typer


def register(*, play: typer.Typer, dump: typer.Typer, list_: typer.Typer) -> None:
    """Add the alfworld commands to the `env` verb groups."""
