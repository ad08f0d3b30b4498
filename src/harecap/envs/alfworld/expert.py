"""The expert: a winning command sequence for any game, from the file or from the planner."""

from __future__ import annotations

from pathlib import Path

from harecap.core import Task
from harecap.envs.alfworld.dialect import Dialect, to_dialect
from harecap.envs.alfworld.engine import Engine
from harecap.envs.alfworld.games import game_path, read_game_file
from harecap.errors import ConfigError


def walkthrough(task: Task, data_dir: Path | None = None, *, dialect: Dialect = "put") -> list[str]:
    """Commands that win ``task`` from its start, written in ``dialect``.

    The game file's stored ``walkthrough`` when it has one (alfworld >= 0.4 data does), else
    fast-downward's plan from the start state, computed by loading the game (about a second
    for a bedroom, a few for a kitchen). The json_2.1.1 data stores none.
    """
    path = game_path(task, data_dir)
    game = read_game_file(path)
    commands = game.walkthrough
    if commands is None:
        engine = Engine(walkthrough=True)
        try:
            engine.load(path, game.data)
            engine.reset()
            commands = tuple(engine.walkthrough())
        finally:
            engine.close()
    if not commands:
        raise ConfigError(f"{path}: no walkthrough, and the planner found no plan from the start")
    return [to_dialect(c, dialect) for c in commands]
