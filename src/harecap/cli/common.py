"""What every command module shares: consoles and global options."""

from dataclasses import dataclass

from rich.console import Console

console = Console()
err_console = Console(stderr=True)


@dataclass
class _State:
    debug: bool = False


STATE = _State()
"""Global options set by the top-level callback (``--debug``)."""
