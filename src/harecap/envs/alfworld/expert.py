"""The expert: a winning command sequence for any game, from the file or from the planner."""

from __future__ import annotations

from pathlib import Path

from harecap.core import Task
from harecap.envs.alfworld.dialect import Dialect, to_dialect
from harecap.envs.alfworld.engine import Engine
from harecap.envs.alfworld.env import AlfworldEnv
from harecap.envs.alfworld.games import game_path, read_game_file
from harecap.errors import ConfigError


def walkthrough(
    task: Task,
    data_dir: Path | None = None,
    *,
    dialect: Dialect = "put",
    env: AlfworldEnv | None = None,
) -> list[str]:
    """Commands that win ``task`` from its start, written in ``dialect``.

    The game file's stored ``walkthrough`` when it has one (alfworld >= 0.4 data does), else
    fast-downward's plan from the start state, computed by loading the game (about a second
    for a bedroom, a few for a kitchen). The json_2.1.1 data stores none. Empty only when the
    goal holds at the start; a game the planner cannot solve is a ConfigError.

    Planning needs an engine. Pass ``env`` to plan with it (it is reset to ``task``);
    otherwise a temporary one is made, and each engine keeps a copy of fast-downward's library
    loaded until the process ends, so callers that plan many games should pass an env.
    """
    path = game_path(task, data_dir)
    game = read_game_file(path)
    commands = game.walkthrough
    if not commands and env is not None:
        won = bool(env.reset(task).info["won"])
        commands = tuple(env.expert_plan())
    elif not commands:
        engine = Engine(walkthrough=True)
        try:
            engine.load(path, game.data)
            won = bool(engine.reset()["won"])
            commands = tuple(engine.walkthrough())
        finally:
            engine.close()
    else:
        won = False
    if not commands and not won:
        raise ConfigError(f"{path}: the game has no walkthrough and the planner found no plan")
    return [to_dialect(c, dialect) for c in commands]
