"""A tiny text env and an episode driver for the agent tests (the runner's part, in 20 lines)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import pytest

from harecap.core import Act, Agent, Finish, Observation, ResetResult, StepResult, Task


class TinyEnv:
    """A fixed set of valid actions; the goal is reached once every goal action was done.

    ``style="robotouille"`` renders the valid actions inside the observation text, as
    Robotouille does; ``style="alfworld"`` gives feedback text only, the first observation
    stating "Your task is to: ...".
    """

    def __init__(
        self,
        actions: Sequence[str],
        goal_actions: Sequence[str] = (),
        *,
        style: Literal["robotouille", "alfworld"] = "robotouille",
    ) -> None:
        self.actions = tuple(actions)
        self.goal_actions = tuple(goal_actions)
        self.style = style
        self.done: list[str] = []
        self.goal = ""

    def _observation(self, feedback: str) -> Observation:
        if self.style == "robotouille":
            text = f"{feedback}\n\nValid Actions:\n" + "\n".join(self.actions) + "\n"
        else:
            text = feedback
        return Observation(text=text, valid_actions=self.actions)

    def reset(self, task: Task) -> ResetResult:
        self.done = []
        self.goal = task.goal
        if self.style == "alfworld":
            first = f"You are in the middle of a room.\n\nYour task is to: {task.goal}."
        else:
            first = "robot1 is at table1"
        return ResetResult(self._observation(first), task.goal, {})

    @property
    def success(self) -> bool:
        return bool(self.goal_actions) and all(a in self.done for a in self.goal_actions)

    def step(self, action: str) -> StepResult:
        valid = action in self.actions
        if valid:
            self.done.append(action)
            feedback = f"You did: {action} (step {len(self.done)})"
        else:
            feedback = "Nothing happens."
        return StepResult(
            self._observation(feedback),
            0.0,
            self.success,
            False,
            {"success": self.success, "valid_action": valid},
        )

    def close(self) -> None:
        pass


@dataclass
class Played:
    """What an episode produced."""

    acts: list[Act] = field(default_factory=list)
    finish: Finish | None = None
    success: bool = False
    observations: list[Observation] = field(default_factory=list)


def play(agent: Agent, env: TinyEnv | Any, task: Task, *, max_steps: int = 40) -> Played:
    """Reset, then act and step until the env terminates, the agent finishes or steps run out."""
    reset = env.reset(task)
    observation = reset.observation
    agent.reset(task, observation)
    played = Played(observations=[observation])
    for _ in range(max_steps):
        decision = agent.act(observation)
        if isinstance(decision, Finish):
            played.finish = decision
            break
        played.acts.append(decision)
        result = env.step(decision.action)
        observation = result.observation
        played.observations.append(observation)
        if result.terminated:
            played.success = True
            break
    return played


TASK = Task(id="tiny/0", env="robotouille", suite="tiny", goal="make a snack")


@pytest.fixture
def tiny() -> type[TinyEnv]:
    """The tiny env class: ``tiny(actions, goal_actions, style=...)``."""
    return TinyEnv


@pytest.fixture
def drive() -> Callable[..., Played]:
    """``drive(agent, env, task=TASK, max_steps=40) -> Played``."""

    def run(agent: Agent, env: TinyEnv, task: Task = TASK, *, max_steps: int = 40) -> Played:
        return play(agent, env, task, max_steps=max_steps)

    return run
