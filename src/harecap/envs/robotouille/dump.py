"""Conformance dumps: an episode as one JSON-ready object, every step exactly as shown."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from harecap.core import Task
from harecap.envs.dump import step_record
from harecap.envs.robotouille.env import RobotouilleEnv
from harecap.errors import ConfigError


def dump_episode(
    task_name: str,
    seed: int,
    actions: Sequence[str],
    data_dir: Path | None = None,
    *,
    goal_line: bool = True,
) -> dict[str, Any]:
    """Play ``actions`` on an instance and record every observation.

    Returns ``{"task", "seed", "effective_seed", "steps": [{"action", "observation",
    "valid_actions", "done"}, ...]}`` where ``steps[0]`` is the reset (``action`` None).

    Raises:
        ConfigError: an action is not valid where it is played (upstream would fail there).
    """
    env = RobotouilleEnv(data_dir, goal_line=goal_line)
    task = Task(id=f"{task_name}/{seed}", env="robotouille", suite="", goal="", seed=seed)
    reset = env.reset(task)
    steps = [step_record(None, reset.observation, False)]
    valid = reset.observation.valid_actions
    for i, action in enumerate(actions, 1):
        result = env.step(action)
        if not result.info["valid_action"]:
            listed = "\n  ".join(valid)
            raise ConfigError(
                f"action {i} ({action!r}) is not valid in that state; valid were:\n  {listed}"
            )
        valid = result.observation.valid_actions
        steps.append(step_record(action, result.observation, result.terminated))
    return {
        "task": task_name,
        "seed": seed,
        "effective_seed": reset.info["effective_seed"],
        "steps": steps,
    }


def read_actions(path: Path) -> list[str]:
    """The actions of an actions file: each non-empty line is one action (kept verbatim).

    Raises:
        ConfigError: the file cannot be read.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: cannot read the actions file ({e})") from None
    return [line for line in text.splitlines() if line.strip()]
