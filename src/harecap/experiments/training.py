"""Libraries learned away from the evaluation: the tasks a library-source run plays.

An experiment plan's ``{source: train}`` library plays ReCAP on tasks disjoint from the
evaluation suite and learns the library there, so no evaluated task ever contributed a rule:

* ``train``: the benchmark's training tasks. Robotouille: the in-context example task of the
  split (``robotouille/<split>_train``) at ``size`` seeds (26, 27, ... skipping the evaluation
  seeds). ALFWorld: ``size`` games of ``alfworld/train`` (``json_2.1.1/train``, else
  ``valid_train``), spread over the task types; without ALFWorld's data, the project's tiny games.
* ``seeds`` (Robotouille only): the *evaluation* tasks of the selection, at ``size`` seeds that
  are not evaluation seeds (other kitchen layouts of the same recipes).

The tasks keep their env and budget; their suite is renamed (``..._train``, ``...@seeds``) so a
report never mixes them with the evaluation episodes.

:func:`calibration_tasks` chooses the tasks of a plan's ``calibration`` run the same way: the
evaluated recipes (suite ``...@calibration``) at seeds that are neither evaluation seeds nor the
library source's.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import replace
from typing import Literal

from harecap import envs
from harecap.config import RunConfig
from harecap.core import Task
from harecap.errors import ConfigError, DataNotFoundError

LibrarySource = Literal["eval", "train", "seeds"]
"""Where an experiment's rules come from: the evaluation episodes (the paper), training tasks,
or the evaluation recipes at other seeds."""

LIBRARY_SOURCES: tuple[LibrarySource, ...] = ("eval", "train", "seeds")


def other_seeds(count: int, *, start: int, avoid: Sequence[int]) -> list[int]:
    """``count`` seeds from ``start`` upwards, skipping ``avoid``.

    >>> other_seeds(4, start=40, avoid=(42, 84))
    [40, 41, 43, 44]
    """
    return list(itertools.islice((s for s in itertools.count(start) if s not in avoid), count))


def source_tasks(
    cfg: RunConfig, source: LibrarySource, size: int, *, evaluation: Sequence[Task]
) -> list[Task]:
    """The tasks a library-source run of ``cfg`` plays (see the module docstring).

    Args:
        cfg: The evaluation's ReCAP config (its env and suite).
        source: ``train`` or ``seeds``.
        size: Seeds per task (Robotouille) or games (ALFWorld).
        evaluation: The evaluated tasks; none of them may be a source task.

    Raises:
        ConfigError: ``size`` < 1, an unknown source, ``seeds`` on ALFWorld, or a source task that
            is also evaluated (e.g. the tiny ALFWorld games on both sides).
    """
    if size < 1:
        raise ConfigError(f"libraries: size must be >= 1, got {size}")
    if isinstance(cfg.env, envs.RobotouilleEnvConfig):
        tasks = _robotouille(cfg, source, size, evaluation)
    elif source == "train":
        tasks = _alfworld_train(cfg, size)
    else:
        raise ConfigError(f"libraries: source {source}: ALFWorld has no seeds; use train")
    clash = _clash(tasks, evaluation)
    if clash is not None:
        raise ConfigError(
            f"library source task {clash.id} is also evaluated; the library would see the "
            "test tasks (for ALFWorld's tiny games, give ALFWorld's data for the train games)"
        )
    return tasks


def calibration_tasks(
    cfg: RunConfig,
    size: int,
    *,
    evaluation: Sequence[Task],
    source: Sequence[Task] = (),
) -> list[Task]:
    """The calibration run of ``cfg``: the evaluated recipes at ``size`` other seeds each.

    The seeds count up from the in-context example's seed, skipping every evaluation seed and
    every seed of ``source`` (the library-source run's tasks), so the calibration shares no
    episode with the evaluation and none with the episodes the library was learned from.

    Raises:
        ConfigError: ``size`` < 1, an ALFWorld config (its games have no seeds), or a
            calibration task that is evaluated or a library-source task.
    """
    if size < 1:
        raise ConfigError(f"calibration.size must be >= 1, got {size}")
    if not isinstance(cfg.env, envs.RobotouilleEnvConfig):
        raise ConfigError(
            "calibration calibrates on the evaluated recipes at other seeds, and ALFWorld games "
            "have none: calibrate by hand on other games (harecap rules calibrate LIB RUN_DIR)"
        )
    from harecap.envs.robotouille.suites import EVAL_SEEDS, TRAIN_SEED

    avoid = {*EVAL_SEEDS, *(t.seed for t in (*evaluation, *source))}
    seeds = other_seeds(size, start=TRAIN_SEED, avoid=sorted(avoid))
    tasks = _at_seeds(_recipes(evaluation), seeds, suite=f"{cfg.suite.name}@calibration")
    clash = _clash(tasks, evaluation) or _clash(tasks, source)
    if clash is not None:
        raise ConfigError(
            f"no calibration seeds disjoint from the evaluation and the library source: "
            f"{clash.id} is played by both; give other suite seeds"
        )
    return tasks


def _clash(tasks: Sequence[Task], others: Sequence[Task]) -> Task | None:
    """The first of ``tasks`` that is also one of ``others`` (the same game), if any."""
    seen = {_instance(t) for t in others}
    return next((t for t in tasks if _instance(t) in seen), None)


def _instance(task: Task) -> tuple[str, str, int]:
    """What makes two tasks the same game: env, id without its suite's naming, and seed."""
    return (task.env, task.id, task.seed)


def _robotouille(
    cfg: RunConfig, source: LibrarySource, size: int, evaluation: Sequence[Task]
) -> list[Task]:
    from harecap.envs.robotouille.suites import EVAL_SEEDS, TRAIN_SEED

    name = cfg.suite.name
    seeds = other_seeds(size, start=TRAIN_SEED, avoid=EVAL_SEEDS)
    if source == "train":
        base = envs.load_suite(
            cfg.env, name.removesuffix("_train") + "_train", budget=cfg.suite.budget
        )
        suite = base[0].suite if base else name
    elif source == "seeds":
        base = _recipes(evaluation)
        suite = f"{name}@seeds"
    else:
        raise ConfigError(f"unknown library source {source!r}; choose train or seeds")
    return _at_seeds(base, seeds, suite=suite)


def _task_name(task: Task) -> str:
    return str(task.meta.get("task_name", task.id.rsplit("/", 1)[0]))


def _recipes(evaluation: Sequence[Task]) -> list[Task]:
    """One task per evaluated recipe, in suite order."""
    names: dict[str, Task] = {}
    for task in evaluation:
        names.setdefault(_task_name(task), task)
    return list(names.values())


def _at_seeds(base: Sequence[Task], seeds: Sequence[int], *, suite: str) -> list[Task]:
    """Every task of ``base`` at every seed, renamed into ``suite``."""
    return [
        replace(task, id=f"{_task_name(task)}/{seed}", seed=seed, suite=suite)
        for task in base
        for seed in seeds
    ]


def _alfworld_train(cfg: RunConfig, size: int) -> list[Task]:
    try:
        games = envs.load_suite(cfg.env, "alfworld/train", max_steps=cfg.suite.max_steps)
    except DataNotFoundError:
        games = envs.load_suite(cfg.env, "alfworld/tiny", max_steps=cfg.suite.max_steps)
    by_type: dict[str, list[Task]] = {}
    for game in games:
        by_type.setdefault(str(game.meta.get("task_type", "")), []).append(game)
    spread = [g for group in itertools.zip_longest(*by_type.values()) for g in group if g]
    return spread[:size]
