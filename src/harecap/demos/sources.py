"""Expert traces of the demo tasks, played on the real envs.

Robotouille: the synchronous train task ``0_cheese_onion_sandwich`` at seed 26 (ReCAP uses its
demo for both splits). ALFWorld: per task type, the first game (by id) of ``valid_train``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from harecap.agents.prompts import root_task
from harecap.core import Task, TextEnv
from harecap.demos.build import ExpertStep, ExpertTrace
from harecap.errors import HarecapError

ROBOTOUILLE_SUITE = "robotouille/synchronous_train"
ROBOTOUILLE_TASK = "synchronous_train/0_cheese_onion_sandwich/26"
ALFWORLD_SUITE = "alfworld/valid_train"

Planner = Callable[[Task], Sequence[str]]
"""Gives the expert's actions for a task."""


def play_trace(env: TextEnv, task: Task, actions: Sequence[str]) -> ExpertTrace:
    """Play ``actions`` from the start of ``task``; they must all be valid and reach the goal."""
    reset = env.reset(task)
    steps: list[ExpertStep] = []
    success = False
    for t, action in enumerate(actions, start=1):
        result = env.step(action)
        if not result.info.get("valid_action", True):
            raise HarecapError(f"{task.id}: expert action {t} ({action!r}) is not valid")
        steps.append(ExpertStep(action=action, observation=result.observation))
        success = bool(result.info.get("success", False))
        if success and t < len(actions):
            raise HarecapError(
                f"{task.id}: the goal is reached after {t} of {len(actions)} actions"
            )
    if not success:
        raise HarecapError(f"{task.id}: the expert's {len(actions)} actions do not reach the goal")
    return ExpertTrace(
        env=task.env,
        task_id=task.id,
        goal=root_task(task.goal, reset.observation, task.env),
        task_type=str(task.meta["task_type"]) if "task_type" in task.meta else None,
        initial=reset.observation,
        steps=tuple(steps),
    )


def robotouille_trace(
    data_dir: Path | None = None, *, planner: Planner | None = None
) -> ExpertTrace:
    """The Robotouille demo task played by the expert (or by ``planner``)."""
    from harecap.envs.robotouille import RobotouilleEnv, expert_plan, load_suite

    task = next(t for t in load_suite(ROBOTOUILLE_SUITE, data_dir) if t.id == ROBOTOUILLE_TASK)
    actions = planner(task) if planner else expert_plan(task, data_dir)
    env = RobotouilleEnv(data_dir, goal_line=False)  # ReCAP's copy shows no goal line
    try:
        return play_trace(env, task, actions)
    finally:
        env.close()


def alfworld_tasks(data_dir: Path | None = None) -> dict[str, Task]:
    """The demo game of each task type: the first ``valid_train`` game of that type."""
    from harecap.envs.alfworld import TASK_TYPES, load_suite

    chosen: dict[str, Task] = {}
    for task in load_suite(ALFWORLD_SUITE, data_dir):
        chosen.setdefault(str(task.meta["task_type"]), task)
    missing = [t for t in TASK_TYPES.values() if t not in chosen]
    if missing:
        raise HarecapError(f"{ALFWORLD_SUITE} has no game of type {', '.join(missing)}")
    return {t: chosen[t] for t in TASK_TYPES.values()}


def alfworld_traces(
    data_dir: Path | None = None, *, planner: Planner | None = None
) -> dict[str, ExpertTrace]:
    """Per task type, its demo game played by the expert walkthrough (or by ``planner``)."""
    from harecap.envs.alfworld import AlfworldEnv, walkthrough

    env = AlfworldEnv(data_dir)
    try:
        traces = {}
        for task_type, task in alfworld_tasks(data_dir).items():
            actions = planner(task) if planner else walkthrough(task, data_dir)
            traces[task_type] = play_trace(env, task, actions)
        return traces
    finally:
        env.close()
