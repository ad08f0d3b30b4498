"""Which episodes a run plays: task filters, seeds, ``--limit``, ``--shard i/n`` and repeats.

All pure functions over :class:`harecap.core.Task` values. The order of operations is fixed and
documented, because merging shards relies on it: filters, then seeds, then the seed-round-robin
order, then the limit, then the shard. So the shards ``1/n`` .. ``n/n`` of a ``--limit N`` run
together hold exactly the first N matching tasks, and ``--limit N`` takes N different tasks at
their first seed before any task's second seed.
"""

from __future__ import annotations

import fnmatch
import re
from collections.abc import Sequence
from dataclasses import dataclass

from harecap import envs
from harecap.config import RunConfig
from harecap.core import Task
from harecap.errors import ConfigError

_SHARD = re.compile(r"^\s*(\d+)\s*/\s*(\d+)\s*$")


@dataclass(frozen=True, slots=True)
class Shard:
    """Part ``index`` (from 1) of ``count`` equal parts of a suite."""

    index: int
    count: int

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


def parse_shard(text: str) -> Shard:
    """Parse ``"i/n"`` (1 <= i <= n).

    >>> parse_shard("2/4")
    Shard(index=2, count=4)
    >>> parse_shard("0/4")
    Traceback (most recent call last):
    ...
    harecap.errors.ConfigError: shard '0/4': the index counts from 1, so it must be in 1..4
    """
    match = _SHARD.match(text)
    if match is None:
        raise ConfigError(f"shard {text!r}: write it as i/n, e.g. 1/4 (part 1 of 4)")
    index, count = int(match.group(1)), int(match.group(2))
    if count < 1:
        raise ConfigError(f"shard {text!r}: the number of parts must be at least 1")
    if not 1 <= index <= count:
        raise ConfigError(f"shard {text!r}: the index counts from 1, so it must be in 1..{count}")
    return Shard(index, count)


def suite_tasks(cfg: RunConfig) -> list[Task]:
    """The tasks ``cfg`` selects from its suite, in suite order (loads the suite from disk)."""
    suite = cfg.suite
    tasks = envs.load_suite(
        cfg.env, suite.name, max_steps=suite.max_steps, budget=suite.budget, seeds=suite.seeds
    )
    check_unique_ids(tasks)
    return select_tasks(
        tasks,
        include=suite.tasks,
        exclude=suite.exclude,
        seeds=suite.seeds,
        limit=suite.limit,
        shard=parse_shard(suite.shard) if suite.shard else None,
    )


def matches_any(task_id: str, patterns: Sequence[str]) -> bool:
    """True when ``task_id`` matches one of the shell-style globs (case-sensitive).

    >>> matches_any("synchronous/0_cheese_sandwich/42", ["synchronous/0_*"])
    True
    >>> matches_any("synchronous/10_x/42", ["*/1_*"])
    False
    """
    return any(fnmatch.fnmatchcase(task_id, pattern) for pattern in patterns)


def seed_round_robin(tasks: Sequence[Task]) -> list[Task]:
    """The first seed of every task, then the second seed of every task, and so on.

    Instances of one task share an id up to the seed (``synchronous/0_cheese_sandwich/42``,
    ``.../84``); ids that do not end in their seed are tasks of their own. Within each round the
    suite order is kept, so the order is stable and a larger limit extends a smaller one.

    >>> ts = [Task(id=f"s/{name}/{seed}", env="robotouille", suite="s", goal="g", seed=seed)
    ...       for name in ("a", "b") for seed in (1, 2)]
    >>> [t.id for t in seed_round_robin(ts)]
    ['s/a/1', 's/b/1', 's/a/2', 's/b/2']
    """
    seen: dict[str, int] = {}
    rounds: list[int] = []
    for task in tasks:
        suffix = f"/{task.seed}"
        base = task.id.removesuffix(suffix) if task.id.endswith(suffix) else task.id
        rounds.append(seen.get(base, 0))
        seen[base] = rounds[-1] + 1
    order = sorted(range(len(tasks)), key=lambda i: (rounds[i], i))
    return [tasks[i] for i in order]


def check_patterns_match(tasks: Sequence[Task], include: Sequence[str]) -> None:
    """Refuse a ``--tasks`` glob that matches no task id of the suite, showing what ids look like.

    Raises:
        ConfigError: One glob matches nothing; the message shows a few of the suite's ids.
    """
    for pattern in include:
        if not any(fnmatch.fnmatchcase(task.id, pattern) for task in tasks):
            examples = ", ".join(repr(t.id) for t in seed_round_robin(tasks)[:3]) or "(none)"
            raise ConfigError(
                f"--tasks {pattern!r} matches no task of the suite; ids look like {examples} "
                "(globs match the whole id: add a prefix or a trailing *)"
            )


def select_tasks(
    tasks: Sequence[Task],
    *,
    include: Sequence[str] = (),
    exclude: Sequence[str] = (),
    seeds: Sequence[int] = (),
    limit: int | None = None,
    shard: Shard | None = None,
) -> list[Task]:
    """The tasks of a run: the first seed of each task in suite order, then the second...

    Args:
        tasks: The whole suite, in its own order.
        include: Globs on task ids; a task must match one (empty: every task).
        exclude: Globs on task ids; a task matching one is dropped.
        seeds: Keep only tasks with one of these seeds (empty: every seed).
        limit: Keep the first ``limit`` tasks left after the filters, in seed-round-robin order
            (:func:`seed_round_robin`).
        shard: Keep every ``count``-th task starting at ``index`` (round robin, so each shard
            gets a mix of task types).

    >>> suite = [Task(id=f"t{i}", env="robotouille", suite="s", goal="g", seed=i % 2)
    ...          for i in range(6)]
    >>> [t.id for t in select_tasks(suite, seeds=[0], limit=2)]
    ['t0', 't2']
    >>> [t.id for t in select_tasks(suite, shard=Shard(2, 3))]
    ['t1', 't4']
    """
    if limit is not None and limit < 0:
        raise ConfigError(f"suite.limit must be >= 0, got {limit}")
    check_patterns_match(tasks, include)
    chosen = [
        task
        for task in tasks
        if (not include or matches_any(task.id, include))
        and not matches_any(task.id, exclude)
        and (not seeds or task.seed in seeds)
    ]
    if tasks and not chosen and (include or exclude or seeds):
        raise ConfigError(
            f"the task filters (tasks {list(include)}, exclude {list(exclude)}, seeds "
            f"{list(seeds)}) leave no task of the suite; ids look like {tasks[0].id!r}"
        )
    chosen = seed_round_robin(chosen)
    if limit is not None:
        chosen = chosen[:limit]
    if shard is not None:
        chosen = chosen[shard.index - 1 :: shard.count]
    return chosen


def episode_keys(
    tasks: Sequence[Task], *, first_sample: int, repeats: int
) -> list[tuple[Task, int]]:
    """Every (task, sample index) pair of a run: each task ``repeats`` times, task-major.

    >>> t = Task(id="t", env="alfworld", suite="s", goal="g")
    >>> [(task.id, k) for task, k in episode_keys([t], first_sample=0, repeats=2)]
    [('t', 0), ('t', 1)]
    """
    if repeats < 1:
        raise ConfigError(f"repeats must be >= 1, got {repeats}")
    if first_sample < 0:
        raise ConfigError(f"sample_index must be >= 0, got {first_sample}")
    return [(task, first_sample + k) for task in tasks for k in range(repeats)]


def check_unique_ids(tasks: Sequence[Task]) -> None:
    """Refuse a suite in which two tasks share an id (results are keyed by id)."""
    seen: set[str] = set()
    for task in tasks:
        if task.id in seen:
            raise ConfigError(f"suite has two tasks with id {task.id!r}; task ids must be unique")
        seen.add(task.id)
