"""``RobotouilleEnv``: the :class:`~harecap.core.TextEnv` shell over the pure engine."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from harecap.core import Closing, Observation, ResetResult, StepResult, Task
from harecap.envs.robotouille.datafiles import domain_path, task_path
from harecap.envs.robotouille.domain import Domain, load_domain
from harecap.envs.robotouille.instance import Instance, build_instance
from harecap.envs.robotouille.problem import Problem, load_problem
from harecap.envs.robotouille.state import (
    Grounding,
    State,
    apply_grounding,
    groundings,
    is_goal,
)
from harecap.envs.robotouille.text import render
from harecap.envs.robotouille.tiny import data_root
from harecap.errors import ConfigError, HarecapError

_SEEDED_ID = re.compile(r"^(?P<name>.+)/(?P<seed>\d+)$")


def invalid_action_message(action: str) -> str:
    """The observation text answering an action that is not valid (the state is unchanged)."""
    return (
        f"The action {action!r} is not one of the valid actions, so nothing happened. "
        "Choose an action from the list of valid actions, written exactly as listed."
    )


def parse_task_id(task: Task) -> tuple[str, int]:
    """The task name and seed of a task.

    The name is ``task.meta["task_name"]`` or the id without its trailing ``/<seed>``; the seed
    is the id's trailing number, else ``task.seed``.

    Raises:
        ConfigError: the id's seed and a non-zero ``task.seed`` disagree.
    """
    m = _SEEDED_ID.match(task.id)
    name = str(task.meta.get("task_name") or (m.group("name") if m else task.id))
    if m is None:
        return name, task.seed
    seed = int(m.group("seed"))
    if task.seed not in (0, seed):
        raise ConfigError(f"task {task.id!r}: id says seed {seed} but Task.seed is {task.seed}")
    return name, seed


class RobotouilleEnv(Closing):
    """The Robotouille text environment, byte-identical to upstream.

    ``reset(task)`` builds the instance named by the task (``synchronous/0_cheese_sandwich/42``)
    and shows its observation; ``step(action)`` takes an exact valid-action string. An action that
    is not valid is answered with a short message and ``info["valid_action"] = False``; the state
    does not change. ``terminated`` is True once the goal holds; the env never truncates.

    Args:
        data_dir: The Robotouille data folder (default: ``$HARECAP_DATA_DIR`` or the user cache).
        goal_line: End observations with ``Goal: ...`` as upstream does; False drops it, as
            ReCAP's copy of the environment does.
    """

    def __init__(self, data_dir: Path | None = None, *, goal_line: bool = True) -> None:
        self.data_dir = data_dir
        self.goal_line = goal_line
        self._domains: dict[Path, Domain] = {}
        self._problems: dict[str, Problem] = {}
        self._instance: Instance | None = None
        self._state: State | None = None
        self._groundings: list[Grounding] = []
        self._steps = 0

    @property
    def state(self) -> State:
        """The current state (after ``reset``)."""
        if self._state is None:
            raise HarecapError("RobotouilleEnv: call reset(task) before using the state")
        return self._state

    @property
    def instance(self) -> Instance:
        """The instance built by the last ``reset``."""
        if self._instance is None:
            raise HarecapError("RobotouilleEnv: call reset(task) first")
        return self._instance

    def reset(self, task: Task) -> ResetResult:
        name, seed = parse_task_id(task)
        instance = self.build(name, seed)
        self._instance = instance
        self._set_state(instance.state)
        self._steps = 0
        info: dict[str, Any] = {
            "task_name": name,
            "seed": seed,
            "effective_seed": instance.effective_seed,
            "failed_seeds": list(instance.failed_seeds),
        }
        return ResetResult(self._observation(), instance.goal.description, info)

    def build(self, task_name: str, seed: int | None) -> Instance:
        """Build an instance from the data folder (domain and task files are read once).

        The project's own tiny tasks (``tiny/...``) come from their own folder unless
        ``data_dir`` is given (:func:`~harecap.envs.robotouille.tiny.data_root`).
        """
        root = data_root(task_name, self.data_dir)
        domain = self._domains.get(root)
        if domain is None:
            domain = self._domains[root] = load_domain(domain_path(root))
        problem = self._problems.get(task_name)
        if problem is None:
            problem = load_problem(task_path(root, task_name), name=task_name)
            self._problems[task_name] = problem
        return build_instance(domain, problem, seed)

    def step(self, action: str) -> StepResult:
        state = self.state
        for g in self._groundings:
            if g.text == action:
                break
        else:
            done = is_goal(state)
            obs = Observation(
                text=invalid_action_message(action),
                valid_actions=tuple(x.text for x in self._groundings),
            )
            info = {"success": done, "valid_action": False, "steps": self._steps}
            return StepResult(obs, 0.0, done, False, info)
        self._set_state(apply_grounding(state, g))
        self._steps += 1
        done = is_goal(self.state)
        info = {"success": done, "valid_action": True, "steps": self._steps}
        return StepResult(self._observation(), 0.0, done, False, info)

    def close(self) -> None:
        self._state = None
        self._instance = None
        self._groundings = []

    def _set_state(self, state: State) -> None:
        self._state = state
        self._groundings = groundings(state)

    def _observation(self) -> Observation:
        actions = [g.text for g in self._groundings]
        return Observation(
            text=render(self.state, goal_line=self.goal_line, actions=actions),
            valid_actions=tuple(actions),
        )
