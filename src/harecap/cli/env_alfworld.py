"""`harecap env play|dump|list alfworld`: play, dump and list ALFWorld games."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from harecap.cli.common import play_at_prompt
from harecap.envs.alfworld import AlfworldEnv, find_task, load_suite
from harecap.envs.alfworld.dialect import Dialect
from harecap.envs.alfworld.dump import dump_episode
from harecap.errors import ConfigError, DataNotFoundError

DataDir = Annotated[
    Path | None,
    typer.Option(
        "--data-dir",
        help="Folder holding json_2.1.1/ (default: $ALFWORLD_DATA, $HARECAP_DATA_DIR, "
        "the user cache).",
    ),
]
Game = Annotated[
    str,
    typer.Option(
        "--game",
        help="Game id '<task folder>/<trial folder>' (see `env list alfworld`), "
        "or a path to a game.tw-pddl file.",
    ),
]
DialectOption = Annotated[
    str, typer.Option("--dialect", help="Put commands as 'put X in/on Y' (put) or 'move X to Y'.")
]
KeepLoc = Annotated[
    bool,
    typer.Option(
        "--keep-loc-prefix/--strip-loc-prefix",
        help="Keep the 'You arrive at loc N.' of json_2.1.1 feedback (default: strip, as ReAct).",
    ),
]


def play_alfworld(
    game: Game,
    data_dir: DataDir = None,
    dialect: DialectOption = "put",
    keep_loc_prefix: KeepLoc = False,
) -> None:
    """Play an ALFWorld game at a prompt: type an action or its number; 'quit' ends.

    Example: harecap env play alfworld --game pick_two_obj_and_place-Apple-None-Fridge-0/trial_tiny
    """
    task = find_task(game, data_dir)
    with AlfworldEnv(data_dir, dialect=_dialect(dialect), keep_loc_prefix=keep_loc_prefix) as env:
        reset = env.reset(task)
        typer.echo(f"{task.id} (native dialect: {reset.info['native_dialect']})\n")
        typer.echo(reset.observation.text)
        steps, won = play_at_prompt(env, reset.observation)
    typer.echo(f"\nWon in {steps} steps." if won else f"\nStopped after {steps} steps, not won.")


def dump_alfworld(
    game: Game,
    actions: Annotated[
        Path | None,
        typer.Option("--actions", help="Text file with one action per line ('#' lines skipped)."),
    ] = None,
    expert: Annotated[
        bool, typer.Option("--expert", help="Play the expert's walkthrough.")
    ] = False,
    data_dir: DataDir = None,
    dialect: DialectOption = "put",
    keep_loc_prefix: KeepLoc = False,
) -> None:
    """Print an episode as one JSON object: the reset, then one step per action until done.

    Without --actions or --expert only the reset is printed.

    Example: harecap env dump alfworld --game pick_two_obj_and_place-Apple-None-Fridge-0/trial_tiny
    --expert
    """
    if actions is not None and expert:
        raise ConfigError("give either --actions FILE or --expert, not both")
    task = find_task(game, data_dir)
    commands: list[str] | None = [] if not expert else None
    if actions is not None:
        if not actions.is_file():
            raise DataNotFoundError(f"--actions {actions}: no such file")
        lines = actions.read_text(encoding="utf-8").splitlines()
        commands = [line.strip() for line in lines if line.strip() and not line.startswith("#")]
    record = dump_episode(
        task,
        commands,
        data_dir=data_dir,
        dialect=_dialect(dialect),
        keep_loc_prefix=keep_loc_prefix,
    )
    typer.echo(json.dumps(record, indent=1, ensure_ascii=False))


def list_alfworld(
    split: Annotated[
        str,
        typer.Option(
            "--split",
            help="eval_out_of_distribution (134 games), eval_in_distribution, train, "
            "valid_train or tiny.",
        ),
    ] = "eval_out_of_distribution",
    data_dir: DataDir = None,
) -> None:
    """Print the game ids of a split, one per line, sorted.

    Example: harecap env list alfworld --split eval_out_of_distribution --data-dir data/alfworld
    """
    for task in load_suite(split, data_dir):
        typer.echo(task.id)


def _dialect(value: str) -> Dialect:
    if value == "put":
        return "put"
    if value == "move":
        return "move"
    raise ConfigError(f"--dialect must be 'put' or 'move', not {value!r}")
