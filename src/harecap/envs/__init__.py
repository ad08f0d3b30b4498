"""Text environments: the Robotouille engine and the ALFWorld adapter, behind one registry.

:func:`make_env`, :func:`load_suite` and :func:`id_syntax` dispatch on the env's ``kind`` and
import the env's package only when it is used, so importing ``harecap.envs`` stays cheap and the
ALFWorld extra is needed only by ALFWorld runs.

>>> type(make_env(RobotouilleEnvConfig())).__name__
'RobotouilleEnv'
>>> id_syntax("alfworld").type_group
1
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from harecap.core import IdSyntax, Task, TextEnv
from harecap.envs.alfworld.dialect import Dialect
from harecap.errors import ConfigError

Budget = Literal["recap", "robotouille"]
"""Robotouille's step-budget conventions (see ``harecap.envs.robotouille.suites``); spelled out
here so that importing the registry does not load the Robotouille engine."""


class RobotouilleEnvConfig(BaseModel):
    """The Robotouille engine (reads the upstream JSON data)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["robotouille"] = "robotouille"
    """Discriminator of :data:`EnvConfig`."""
    data_dir: Path | None = None
    """Folder of the upstream Robotouille data; ``None``: ``$HARECAP_DATA_DIR``, else the user
    cache (``harecap data fetch robotouille`` puts it there)."""
    goal_line: bool = True
    """End observations with ``Goal: ...`` as upstream does; false drops it, as ReCAP's copy of
    the environment does."""


class AlfworldEnvConfig(BaseModel):
    """The ALFWorld adapter (needs the ``alfworld`` extra and ALFWorld game files)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["alfworld"] = "alfworld"
    """Discriminator of :data:`EnvConfig`."""
    data_dir: Path | None = None
    """Folder holding ``json_2.1.1/``; ``None``: ``$ALFWORLD_DATA``, ``$HARECAP_DATA_DIR``, else
    the user cache. The ``alfworld/tiny`` suite needs none."""
    dialect: Dialect = "put"
    """Command dialect shown to agents: ``put`` (``put X in/on Y``, the ReAct/ReCAP prompts) or
    ``move`` (``move X to Y``, alfworld >= 0.4 games)."""
    keep_loc_prefix: bool = False
    """Keep the ``You arrive at loc N.`` that starts json_2.1.1 arrival feedback (ReCAP kept
    it; ReAct drops it)."""


EnvConfig = Annotated[RobotouilleEnvConfig | AlfworldEnvConfig, Field(discriminator="kind")]
"""Any environment's config, told apart by ``kind``."""

EnvKind = Literal["robotouille", "alfworld"]


def make_env(config: RobotouilleEnvConfig | AlfworldEnvConfig) -> TextEnv:
    """A fresh env for ``config`` (one per worker thread: envs are not thread-safe)."""
    if isinstance(config, RobotouilleEnvConfig):
        from harecap.envs.robotouille import RobotouilleEnv

        return RobotouilleEnv(config.data_dir, goal_line=config.goal_line)
    from harecap.envs.alfworld import AlfworldEnv

    return AlfworldEnv(
        config.data_dir, dialect=config.dialect, keep_loc_prefix=config.keep_loc_prefix
    )


def load_suite(
    config: RobotouilleEnvConfig | AlfworldEnvConfig,
    name: str,
    *,
    max_steps: int | None = None,
    budget: Budget | None = None,
    seeds: Sequence[int] = (),
) -> list[Task]:
    """The tasks of suite ``name`` of ``config``'s env, in the suite's order.

    Args:
        config: The env (its ``data_dir`` locates the data).
        name: e.g. ``robotouille/synchronous`` or ``alfworld/eval_out_of_distribution``.
        max_steps: Every task's step budget (default: the suite's own).
        budget: Robotouille's budget convention, ``recap`` (default) or ``robotouille``.
        seeds: Robotouille: instance the tasks at these seeds instead of the suite's own
            (any seed gives a kitchen layout). ALFWorld games have no seeds; ignored.

    Raises:
        ConfigError: The suite is unknown to the env, or ``budget`` is given for ALFWorld.
        DataNotFoundError: The env's data is missing.
    """
    if isinstance(config, RobotouilleEnvConfig):
        from harecap.envs import robotouille

        tasks = robotouille.load_suite(name, config.data_dir, budget=budget or "recap", seeds=seeds)
        if max_steps is not None:
            tasks = [replace(task, max_steps=max_steps) for task in tasks]
        return tasks
    if budget is not None:
        raise ConfigError(
            f"suite.budget {budget!r} is a Robotouille setting; for ALFWorld set suite.max_steps"
        )
    from harecap.envs import alfworld

    if max_steps is None:
        return alfworld.load_suite(name, config.data_dir)
    return alfworld.load_suite(name, config.data_dir, max_steps=max_steps)


def id_syntax(env_name: str) -> IdSyntax:
    """How ``env_name`` writes object ids (recorded in every ``episode_start``).

    Raises:
        ConfigError: ``env_name`` is not an env harecap knows.
    """
    if env_name == "robotouille":
        from harecap.envs.robotouille import ROBOTOUILLE_IDS

        return ROBOTOUILLE_IDS
    if env_name == "alfworld":
        from harecap.envs.alfworld import ALFWORLD_IDS

        return ALFWORLD_IDS
    raise ConfigError(f"unknown env {env_name!r}; harecap knows robotouille and alfworld")
