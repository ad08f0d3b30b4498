"""Boxworld: take a box's key from its shelf, then open the box with it.

A deterministic text env of three tasks, registered with harecap through the ``harecap.envs``
and ``harecap.packs`` entry points of this distribution (see its ``pyproject.toml``). Object ids
are a word and a number (``box1``, ``key2``, ``shelf3``). The distribution also adds a grounder
(``shelf``: ``get keyN`` is the valid action that takes keyN) and an agent (``walker``: takes
the first valid action other than ``look``, without asking its model).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from harecap.agents import AgentEntry, EpisodeParts
from harecap.agents.prompts import PackInfo
from harecap.core import (
    Act,
    Agent,
    Finish,
    GroundDecision,
    IdSyntax,
    Observation,
    ResetResult,
    StepResult,
    Task,
)
from harecap.envs import Budget, EnvEntry, EnvSettings
from harecap.errors import ConfigError
from harecap.rules.factory import GrounderEntry

IDS = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b", type_group=1)
"""``box1``: the type ``box`` and its number."""

LAYOUTS = ((1, 1, 2), (2, 2, 3), (3, 3, 1))
"""Each task's box, key and shelf numbers."""


class BoxworldConfig(EnvSettings):
    """The env section of a run config: ``env: {kind: boxworld}``."""

    kind: Literal["boxworld"] = "boxworld"
    shelves: int = Field(default=3, ge=3)
    """Shelves in the storeroom (every task's key lies on one of the first three)."""


class BoxworldEnv:
    """The storeroom: one closed box, its key on a shelf."""

    def __init__(self, shelves: int) -> None:
        self.shelves = shelves
        self.box = self.key = self.shelf = 0
        self.held = self.opened = False

    def reset(self, task: Task) -> ResetResult:
        self.box, self.key, self.shelf = (int(task.meta[k]) for k in ("box", "key", "shelf"))
        self.held = self.opened = False
        return ResetResult(self._observation(), task.goal, {})

    def step(self, action: str) -> StepResult:
        valid = action in self._valid()
        if valid and action.startswith("take "):
            self.held = True
        elif valid and action.startswith("open "):
            self.opened = True
        info: dict[str, Any] = {"success": self.opened, "valid_action": valid}
        return StepResult(self._observation(), float(self.opened), self.opened, False, info)

    def close(self) -> None:
        pass

    def _valid(self) -> tuple[str, ...]:
        if not self.held:
            return ("look", f"take key{self.key} from shelf{self.shelf}")
        if not self.opened:
            return ("look", f"open box{self.box} with key{self.key}")
        return ("look",)

    def _observation(self) -> Observation:
        shelves = ", ".join(f"shelf{i}" for i in range(1, self.shelves + 1))
        where = (
            f"You hold key{self.key}." if self.held else f"key{self.key} is on shelf{self.shelf}."
        )
        box = "is open: you found the gem" if self.opened else "is closed"
        text = f"You are in a storeroom with {shelves}. {where} box{self.box} {box}."
        return Observation(text=text, valid_actions=self._valid())


def load_suite(
    config: BoxworldConfig,
    name: str,
    *,
    max_steps: int | None,
    budget: Budget | None,
    seeds: Sequence[int],
) -> list[Task]:
    """The one suite, ``boxworld/all``: its three tasks."""
    if name != "boxworld/all":
        raise ConfigError(f"boxworld has one suite, boxworld/all; got {name!r}")
    if budget is not None:
        raise ConfigError("boxworld has no step-budget conventions; set suite.max_steps")
    del config, seeds  # one layout per task
    tasks = [
        Task(
            id=f"all/box{box}",
            env="boxworld",
            suite=name,
            goal=f"open box{box}",
            max_steps=8,
            meta={"box": box, "key": key, "shelf": shelf},
        )
        for box, key, shelf in LAYOUTS
    ]
    return tasks if max_steps is None else [replace(t, max_steps=max_steps) for t in tasks]


def _make(config: BoxworldConfig) -> BoxworldEnv:
    return BoxworldEnv(config.shelves)


ENV = EnvEntry(
    config=BoxworldConfig,
    make=_make,
    load_suite=load_suite,
    id_syntax=lambda: IDS,
    packs=("boxworld",),
)
"""The env's registry entry (entry point ``harecap.envs``: ``boxworld``)."""

PACK = PackInfo(
    name="boxworld",
    env="boxworld",
    directory="boxworld",
    templates="harecap_boxworld",
    demo="harecap_boxworld:demo.json",
)
"""The prompt pack's registry entry (entry point ``harecap.packs``: ``boxworld``)."""


class ShelfGrounder:
    """Grounds ``get keyN`` to the valid action that takes keyN; abstains on anything else."""

    name = "shelf"

    def ground(self, subtask: str, valid_actions: Sequence[str]) -> GroundDecision:
        words = subtask.split()
        if len(words) == 2 and words[0] == "get":
            for action in valid_actions:
                if action.startswith(f"take {words[1]} from "):
                    return GroundDecision(action=action, grounder=self.name, reason="fired")
        return GroundDecision(action=None, grounder=self.name, reason="no_take")


GROUNDER = GrounderEntry(build=lambda config, ids, library: ShelfGrounder())
"""The grounder's registry entry (entry point ``harecap.grounders``: ``shelf``)."""


class WalkerConfig(BaseModel):
    """``agent: {kind: walker}``: the fields every agent config has, nothing more."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["walker"] = "walker"
    prompt_pack: str = "boxworld"
    max_context_tokens: int | None = None
    max_generation_tokens: int = 0


class WalkerAgent:
    """Takes the first valid action other than ``look``; finishes when none is left."""

    def reset(self, task: Task, observation: Observation) -> None:
        del task, observation

    def act(self, observation: Observation) -> Act | Finish:
        moves = [a for a in observation.valid_actions if a != "look"]
        return Act(action=moves[0], source="agent") if moves else Finish(reason="nothing to do")


def _walker(config: WalkerConfig, parts: EpisodeParts) -> Agent:
    del config, parts  # walks without asking
    return WalkerAgent()


AGENT = AgentEntry(config=WalkerConfig, make=_walker)
"""The agent's registry entry (entry point ``harecap.agents``: ``walker``)."""
