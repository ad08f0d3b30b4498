"""What every command module shares: consoles, global options, the interactive play loop."""

from dataclasses import dataclass

import typer
from rich.console import Console

from harecap.core import Observation, TextEnv

console = Console()
err_console = Console(stderr=True)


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
