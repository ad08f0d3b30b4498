"""Task suites: the evaluation tasks and seeds of both papers, their goals and step budgets.

* ``robotouille/synchronous`` and ``robotouille/asynchronous``: the 10 evaluation tasks of each
  split x seeds 42, 84, ..., 420 (100 tasks each).
* ``robotouille/synchronous_train`` and ``robotouille/asynchronous_train``: the in-context
  example task of each split at seed 26.
* ``robotouille/tiny``: the project's own four small tasks x the evaluation seeds, playable
  without the upstream files (:mod:`harecap.envs.robotouille.tiny`); not benchmark tasks.

Budgets: ``"recap"`` gives ``optimal_steps x 4`` (``x 3`` for synchronous tasks 2, 4 and 6), as
in ReCAP's configs; ``"robotouille"`` gives ``ceil(optimal_steps x 1.5)``, as in the Robotouille
paper (its loop runs while ``steps < optimal x 1.5``). ``optimal_steps`` are the per-task
constants of the upstream configs, not per-instance optima.

Goals: ReCAP states each task's goal from its own table of task descriptions (the
``original_task_description`` table of ``task_description.toml`` in the official ReCAP code),
not from Robotouille's task files. When the data folder holds a copy of that file, its strings
are the goals; otherwise the goal is the task file's ``goal_description`` without its final
period, which equals ReCAP's string for 19 of the 20 evaluation tasks. The one that differs is
asynchronous task 9, whose ReCAP goal says "a whole onion and a whole potato" where the task
file says "a whole onion and potato".
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

from harecap.core import Task
from harecap.envs.robotouille.datafiles import resolve_robotouille_dir, task_path
from harecap.envs.robotouille.domain import read_json
from harecap.envs.robotouille.tiny import OPTIMAL_STEPS as TINY_OPTIMAL_STEPS
from harecap.envs.robotouille.tiny import SPLIT as TINY_SPLIT
from harecap.envs.robotouille.tiny import tiny_data_dir
from harecap.errors import ConfigError

Budget = Literal["recap", "robotouille"]

EVAL_SEEDS = (42, 84, 126, 168, 210, 252, 294, 336, 378, 420)
"""The seeds of every evaluation task."""

TRAIN_SEED = 26
"""The seed of the in-context example instances."""

OPTIMAL_STEPS: Mapping[str, Mapping[str, int]] = {
    "synchronous": {
        "0_cheese_sandwich": 10,
        "1_lettuce_sandwich": 14,
        "2_lettuce_tomato_sandwich": 24,
        "3_burger": 10,
        "4_cheeseburger": 15,
        "5_double_cheeseburger": 23,
        "6_lettuce_tomato_cheeseburger": 36,
        "7_two_lettuce_chicken_sandwich": 44,
        "8_two_lettuce_tomato_burger": 63,
        "9_onion_cheese_burger_and_lettuce_tomato_chicken_sandwich": 57,
    },
    "asynchronous": {
        "0_cheese_chicken_sandwich": 21,
        "1_lettuce_chicken_sandwich": 27,
        "2_lettuce_tomato_fried_chicken_sandwich": 37,
        "3_tomato_burger_and_fries": 42,
        "4_onion_cheese_burger_and_fried_onion": 46,
        "5_potato_soup": 19,
        "6_onion_soup": 42,
        "7_tomato_soup_and_lettuce_chicken_sandwich": 46,
        "8_onion_tomato_soup_and_two_chicken_sandwich": 68,
        "9_onion_potato_soup_and_fried_onion_ring_lettuce_burger_and_onion_cheese_sandwich": 82,
    },
    # No upstream budget exists for the in-context tasks; 22 is the length of their
    # demonstrations (both splits).
    "synchronous_train": {"0_cheese_onion_sandwich": 22},
    "asynchronous_train": {"0_chicken_onion_sandwich": 22},
    # The project's own small tasks (not benchmark tasks; playable without the upstream files):
    # the longest expert plan over the evaluation seeds.
    TINY_SPLIT: TINY_OPTIMAL_STEPS,
}
"""Per split and task, the ``optimal_steps`` constant of the upstream configs."""

RECAP_MULTIPLIER_X3 = frozenset(
    {"2_lettuce_tomato_sandwich", "4_cheeseburger", "6_lettuce_tomato_cheeseburger"}
)
"""Synchronous tasks that ReCAP runs with multiplier 3 instead of 4."""

SUITES = tuple(f"robotouille/{split}" for split in OPTIMAL_STEPS)

RECAP_GOALS_FILE = "task_description.toml"
"""ReCAP's task descriptions, read from the Robotouille data folder when it holds a copy."""

RECAP_GOALS_TABLE = "original_task_description"
"""The table of that file the ReCAP code reads (its other table is unused)."""


def step_multiplier(split: str, task: str, budget: Budget) -> float:
    """The multiplier of ``optimal_steps`` for a task under a budget convention."""
    if budget == "robotouille":
        return 1.5
    if budget == "recap":
        return 3.0 if split == "synchronous" and task in RECAP_MULTIPLIER_X3 else 4.0
    raise ConfigError(f"unknown budget {budget!r}: use 'recap' or 'robotouille'")


def step_budget(optimal_steps: int, multiplier: float) -> int:
    """Steps an upstream loop ``while steps < optimal * multiplier`` allows.

    >>> step_budget(23, 1.5), step_budget(10, 4.0)
    (35, 40)
    """
    return math.ceil(Fraction(optimal_steps) * Fraction(multiplier))


def instruction(goal_description: str) -> str:
    """The instruction given to the agent: the goal sentence without a trailing period.

    Used when the data folder has no copy of ReCAP's task descriptions
    (:data:`RECAP_GOALS_FILE`); it equals ReCAP's string for 19 of the 20 evaluation tasks.

    >>> instruction("Make potato soup with a whole potato and serve into a bowl on a table.")
    'Make potato soup with a whole potato and serve into a bowl on a table'
    """
    return goal_description.strip().removesuffix(".")


def load_suite(
    name: str,
    data_dir: Path | None = None,
    *,
    budget: Budget = "recap",
    seeds: Sequence[int] = (),
) -> list[Task]:
    """The tasks of a suite, in task order then seed order.

    Args:
        name: ``robotouille/synchronous``, ``robotouille/asynchronous``,
            ``robotouille/synchronous_train`` or ``robotouille/asynchronous_train``.
        data_dir: The Robotouille data folder (default: ``$HARECAP_DATA_DIR`` or the cache);
            the goal sentences are read from the task files.
        budget: ``"recap"`` (x4, x3 for synchronous 2, 4, 6) or ``"robotouille"`` (x1.5).
        seeds: Instance every task at these seeds instead of the suite's own (evaluation seeds
            42, ..., 420; 26 for a ``_train`` split): other seeds give other kitchen layouts of
            the same recipes, e.g. a calibration set that shares no episode with the evaluation.

    Raises:
        ConfigError: unknown suite or budget.
        DataNotFoundError: the data folder is missing.
    """
    split = name.removeprefix("robotouille/")
    if not name.startswith("robotouille/") or split not in OPTIMAL_STEPS:
        raise ConfigError(f"unknown suite {name!r}; known: {', '.join(SUITES)}")
    root = (
        tiny_data_dir()
        if split == TINY_SPLIT and data_dir is None
        else resolve_robotouille_dir(data_dir)
    )
    recap = recap_goals(root)
    if not seeds:
        seeds = (TRAIN_SEED,) if split.endswith("_train") else EVAL_SEEDS
    tasks: list[Task] = []
    for task, optimal in OPTIMAL_STEPS[split].items():
        task_name = f"{split}/{task}"
        description = _goal_description(task_path(root, task_name))
        goal = recap.get(task_name) if recap is not None else None
        multiplier = step_multiplier(split, task, budget)
        meta: dict[str, str | int | float | bool] = {
            "task_name": task_name,
            "split": split,
            "optimal_steps": optimal,
            "step_multiplier": multiplier,
            "budget": budget,
            "goal_description": description,
            "goal_source": "recap_table" if goal is not None else "task_file",
        }
        text = goal if goal is not None else instruction(description)
        steps = step_budget(optimal, multiplier)
        tasks += [_task(name, task_name, seed, text, steps, dict(meta)) for seed in seeds]
    return tasks


def _task(
    suite: str, task_name: str, seed: int, goal: str, max_steps: int, meta: dict[str, Any]
) -> Task:
    return Task(id=f"{task_name}/{seed}", env="robotouille", suite=suite, goal=goal, seed=seed,
                max_steps=max_steps, meta=meta)  # fmt: skip


def recap_goals(root: Path) -> dict[str, str] | None:
    """ReCAP's goal strings by task name (``synchronous/0_cheese_sandwich``), if ``root`` has them.

    Raises:
        ConfigError: The file exists but is not TOML or lacks the table.
    """
    path = root / RECAP_GOALS_FILE
    if not path.is_file():
        return None
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ConfigError(f"{path}: cannot read ReCAP's task descriptions: {e}") from None
    table = data.get(RECAP_GOALS_TABLE)
    if not isinstance(table, dict) or not all(isinstance(v, str) for v in table.values()):
        raise ConfigError(
            f"{path}: [{RECAP_GOALS_TABLE}] must map task names to goal strings; remove the "
            "file to use the task files' goal sentences"
        )
    return {str(k): v for k, v in table.items()}


def _goal_description(path: Path) -> str:
    data = read_json(path)
    value = data.get("goal_description") if isinstance(data, dict) else None
    if not isinstance(value, str):
        raise ConfigError(f"{path}: goal_description: missing or not a string")
    return value
