"""`harecap demos`: build and show the agents' one-shot demos.

Each command parses its options, calls one function of :mod:`harecap.demos` and prints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harecap.agents.prompts import PromptPack
from harecap.cli.common import Only
from harecap.core import Message
from harecap.demos import DEMO_NAMES, data_dir, read_record
from harecap.errors import ConfigError

app = typer.Typer(
    no_args_is_help=True,
    help="Build and show the agents' one-shot demos.",
    epilog="Example: harecap demos show robotouille_cheese_onion_sandwich",
)


def _env_dir(data: Path | None, env: str, explicit: Path | None) -> Path | None:
    if explicit is not None:
        return explicit
    if data is not None and (data / env).is_dir():
        return data / env
    return data


@app.command("build")
def build(
    data: Annotated[
        Path | None,
        typer.Option(
            "--data-dir",
            help="Folder holding robotouille/ and alfworld/ (default: as the envs find it).",
        ),
    ] = None,
    robotouille_dir: Annotated[
        Path | None, typer.Option("--robotouille-dir", help="The Robotouille data folder.")
    ] = None,
    alfworld_dir: Annotated[
        Path | None, typer.Option("--alfworld-dir", help="The ALFWorld data folder.")
    ] = None,
    only: Only = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Folder to write to (default: the package's demos)."),
    ] = None,
    replay: Annotated[
        bool,
        typer.Option(
            "--replay",
            help="Replay the expert actions stored in the current files instead of planning "
            "(regenerates the messages after a prompt change).",
        ),
    ] = False,
) -> None:
    """Run the experts on the demo tasks and write the demo files.

    Example: harecap demos build --data-dir ../shared/data
    """
    from harecap.demos.files import build_files, stored_planner, write_files

    planner = stored_planner if replay else None
    files = build_files(
        robotouille_dir=_env_dir(data, "robotouille", robotouille_dir),
        alfworld_dir=_env_dir(data, "alfworld", alfworld_dir),
        only=only or ("robotouille", "alfworld"),
        robotouille_planner=planner,
        alfworld_planner=planner,
    )
    for path in write_files(files, out or data_dir()):
        typer.echo(f"wrote {path}")


@app.command("show")
def show(
    name: Annotated[str, typer.Argument(help=f"One of: {', '.join(DEMO_NAMES)}.")],
    agent: Annotated[
        str, typer.Option("--agent", help="recap (the ReCAP conversation) or react.")
    ] = "recap",
    flat: Annotated[
        bool, typer.Option("--flat", help="Print the single message the ReCAP agent sends.")
    ] = False,
) -> None:
    """Print a demo: its source, its mid-level subtasks and its messages.

    Example: harecap demos show alfworld_pick_and_place_simple --agent react
    """
    if agent not in ("recap", "react"):
        raise ConfigError(f"--agent {agent!r}: use recap or react")
    record = read_record(name)
    messages = [Message(m["role"], m["content"]) for m in record[agent]]
    if flat:
        typer.echo(PromptPack(record["pack"]).demo(messages))
        return
    source = record["source"]
    typer.echo(f"demo {name}: {source['task_id']} ({source['env']}), goal: {source['goal']}")
    typer.echo(f"{len(source['expert_actions'])} expert actions in {len(record['groups'])} parts:")
    for group in record["groups"]:
        typer.echo(f"  - {group['name']} ({len(group['steps'])} actions)")
    typer.echo(f"{len(messages)} messages ({agent}):")
    for message in messages:
        typer.echo(f"--- {message.role}\n{message.content}")
