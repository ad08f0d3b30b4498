"""`harecap env play|dump|list robotouille`: play, dump and list Robotouille instances."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from harecap.cli.common import play_at_prompt
from harecap.core import Task
from harecap.envs.robotouille import RobotouilleEnv, load_suite
from harecap.envs.robotouille.dump import dump_episode, read_actions
from harecap.envs.robotouille.suites import OPTIMAL_STEPS

DataDir = Annotated[
    Path | None,
    typer.Option(
        "--data-dir",
        help="Robotouille data folder, laid out like the upstream checkout "
        "(default: $HARECAP_DATA_DIR, then the user cache).",
    ),
]
TaskName = Annotated[
    str,
    typer.Option("--task", help="Task name, e.g. synchronous/0_cheese_sandwich (see `env list`)."),
]
Seed = Annotated[
    int, typer.Option("--seed", help="Layout seed (upstream retries seed+1 on failure).")
]
GoalLine = Annotated[
    bool,
    typer.Option(
        "--goal-line/--no-goal-line",
        help="End observations with 'Goal: ...' as upstream does "
        "(--no-goal-line: as ReCAP's copy).",
    ),
]


def play_robotouille(
    task: TaskName,
    seed: Seed = 42,
    data_dir: DataDir = None,
    goal_line: GoalLine = True,
) -> None:
    """Play a Robotouille instance at a prompt: type an action or its number; 'quit' ends.

    Example: harecap env play robotouille --task synchronous/0_cheese_sandwich --seed 42
    """
    env = RobotouilleEnv(data_dir, goal_line=goal_line)
    reset = env.reset(Task(id=f"{task}/{seed}", env="robotouille", suite="", goal="", seed=seed))
    typer.echo(f"{task} seed {seed} (layout seed {reset.info['effective_seed']})\n")
    typer.echo(reset.observation.text)
    steps, success = play_at_prompt(env, reset.observation)
    if success:
        typer.echo(f"\nGoal reached in {steps} steps.")


def dump_robotouille(
    task: TaskName,
    seed: Seed = 42,
    actions: Annotated[
        Path | None,
        typer.Option("--actions", help="File with one action per non-empty line, played in order."),
    ] = None,
    data_dir: DataDir = None,
    goal_line: GoalLine = True,
) -> None:
    """Print one JSON object with the reset and every step (conformance output).

    Example: harecap env dump robotouille --task synchronous/0_cheese_sandwich --seed 42
    --actions plan.txt
    """
    played = read_actions(actions) if actions is not None else []
    record = dump_episode(task, seed, played, data_dir, goal_line=goal_line)
    typer.echo(json.dumps(record, ensure_ascii=False))


def list_robotouille(
    split: Annotated[
        str,
        typer.Option(
            "--split",
            help=f"One of: {', '.join(OPTIMAL_STEPS)}.",
        ),
    ] = "synchronous",
    data_dir: DataDir = None,
) -> None:
    """Print the task ids of a split, one per line (``<split>/<task>/<seed>``).

    Example: harecap env list robotouille --split asynchronous
    """
    for t in load_suite(f"robotouille/{split}", data_dir):
        typer.echo(t.id)
