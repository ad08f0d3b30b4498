"""`harecap report`: placeholder until the command is implemented."""

import typer


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
