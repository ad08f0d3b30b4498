"""An episode as one JSON-ready record: the conformance output of ``harecap env dump alfworld``."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from harecap.core import Task
from harecap.envs.alfworld.dialect import Dialect
from harecap.envs.alfworld.env import AlfworldEnv
from harecap.envs.alfworld.expert import walkthrough
from harecap.envs.dump import step_record


def dump_episode(
    task: Task,
    actions: Iterable[str] | None = None,
    *,
    data_dir: Path | None = None,
    dialect: Dialect = "put",
    keep_loc_prefix: bool = False,
) -> dict[str, Any]:
    """Play ``actions`` (None: the expert's walkthrough) and record every step.

    The record has the shape of the Robotouille dump: ``{"task", "seed", "effective_seed",
    "steps"}`` where ``steps[0]`` is the reset (``"action": None``) and each step holds
    ``action``, ``observation``, ``valid_actions`` and ``done`` (the engine's ``won``). ALFWorld
    games have no seed, so both seeds are 0. Playing stops at the first ``done``.
    """
    with AlfworldEnv(data_dir, dialect=dialect, keep_loc_prefix=keep_loc_prefix) as env:
        if actions is None:
            actions = walkthrough(task, data_dir, dialect=dialect, env=env)
        reset = env.reset(task)
        steps = [step_record(None, reset.observation, bool(reset.info["won"]))]
        for action in actions:
            if steps[-1]["done"]:
                break
            result = env.step(action)
            steps.append(step_record(action, result.observation, result.terminated))
    return {"task": task.id, "seed": task.seed, "effective_seed": task.seed, "steps": steps}
