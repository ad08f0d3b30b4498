"""Text environments: the Robotouille engine and the ALFWorld adapter, behind one registry.

Each env is an :class:`EnvEntry` in :data:`ENVS`, under the ``kind`` its config writes.
:func:`make_env`, :func:`load_suite` and :func:`id_syntax` look the kind up and import the env's
package only when it is used, so importing ``harecap.envs`` stays cheap and the ALFWorld extra is
needed only by ALFWorld runs. Other distributions add envs through the ``harecap.envs`` entry
point group (``docs/design.md``, "Adding a benchmark").

>>> type(make_env(RobotouilleEnvConfig())).__name__
'RobotouilleEnv'
>>> id_syntax("alfworld").type_group
1
>>> ENVS.get("robotouille").packs
('robotouille_sync', 'robotouille_async')
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal, Protocol

from pydantic import BaseModel, ConfigDict, PlainValidator, SerializeAsAny

from harecap.core import IdSyntax, Task, TextEnv
from harecap.envs.alfworld.dialect import Dialect
from harecap.errors import ConfigError
from harecap.registry import Registry

Budget = Literal["recap", "robotouille"]
"""Robotouille's step-budget conventions (see ``harecap.envs.robotouille.suites``); spelled out
here so that importing the registry does not load the Robotouille engine."""


class EnvSettings(BaseModel):
    """What every env config is: a frozen pydantic model whose ``kind`` names its registry entry.

    An env's own config subclasses it with ``kind: Literal["<kind>"] = "<kind>"`` and its
    settings; unknown keys are errors.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: str
    """The env's kind in :data:`ENVS`."""


class RobotouilleEnvConfig(EnvSettings):
    """The Robotouille engine (reads the upstream JSON data)."""

    kind: Literal["robotouille"] = "robotouille"
    """The env's kind in :data:`ENVS`."""
    data_dir: Path | None = None
    """Folder of the upstream Robotouille data; ``None``: ``$HARECAP_DATA_DIR``, else the user
    cache (``harecap data fetch robotouille`` puts it there)."""
    goal_line: bool = True
    """End observations with ``Goal: ...`` as upstream does; false drops it, as ReCAP's copy of
    the environment does."""


class AlfworldEnvConfig(EnvSettings):
    """The ALFWorld adapter (needs the ``alfworld`` extra and ALFWorld game files)."""

    kind: Literal["alfworld"] = "alfworld"
    """The env's kind in :data:`ENVS`."""
    data_dir: Path | None = None
    """Folder holding ``json_2.1.1/``; ``None``: ``$ALFWORLD_DATA``, ``$HARECAP_DATA_DIR``, else
    the user cache. The ``alfworld/tiny`` suite needs none."""
    dialect: Dialect = "put"
    """Command dialect shown to agents: ``put`` (``put X in/on Y``, the ReAct/ReCAP prompts) or
    ``move`` (``move X to Y``, alfworld >= 0.4 games)."""
    keep_loc_prefix: bool = False
    """Keep the ``You arrive at loc N.`` that starts json_2.1.1 arrival feedback (ReCAP kept
    it; ReAct drops it)."""


class SuiteLoader(Protocol):
    """Reads suite ``name`` of an env (see :func:`load_suite` for the arguments)."""

    def __call__(
        self,
        config: Any,
        name: str,
        *,
        max_steps: int | None,
        budget: Budget | None,
        seeds: Sequence[int],
    ) -> list[Task]: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class EnvEntry:
    """One environment of the registry: everything a run needs to know about it."""

    config: type[EnvSettings]
    """Its config model (the run config's ``env`` section)."""
    make: Callable[[Any], TextEnv]
    """A fresh env from its config (one per worker: envs need not be thread-safe)."""
    load_suite: SuiteLoader
    """Its suites: ``suite.name`` is ``<kind>/<suite>``."""
    id_syntax: Callable[[], IdSyntax]
    """How its observations and actions write object ids (rules are learned over them)."""
    packs: tuple[str, ...]
    """The prompt packs written for it (``agent.prompt_pack``; see ``harecap.agents.prompts``)."""
    simulated: bool = False
    """``--model sim`` knows this env (harecap's own envs only)."""
    budgets: bool = False
    """Its suites take ``suite.budget`` (Robotouille's step-budget conventions)."""


ENVS: Registry[EnvEntry] = Registry("env", "harecap.envs", EnvEntry)
"""Every environment, by kind: harecap's own and those of the ``harecap.envs`` entry points."""


def env_config(value: Any) -> EnvSettings:
    """Validate an ``env`` section by the config model its ``kind`` registers.

    >>> env_config({"kind": "alfworld"}).dialect
    'put'
    """
    kind = value.get("kind") if isinstance(value, Mapping) else getattr(value, "kind", None)
    if not isinstance(kind, str) or kind not in ENVS:
        given = "no kind" if kind is None else f"unknown env {kind!r}"
        raise ValueError(f"{given}; known: {', '.join(ENVS.names())}")
    model = ENVS.get(kind).config
    return value if isinstance(value, model) else model.model_validate(value)


def env_configs() -> list[type[EnvSettings]]:
    """The config model of every known env.

    A plugin that fails to load is left out here; it says what failed when a run uses it.
    """
    return [entry.config for entry in ENVS.loadable()]


EnvConfig = SerializeAsAny[Annotated[EnvSettings, PlainValidator(env_config)]]
"""Any environment's config, validated by the model its ``kind`` registers."""

EnvKind = str
"""An env's kind: a name in :data:`ENVS`."""


def make_env(config: EnvSettings) -> TextEnv:
    """A fresh env for ``config`` (one per worker thread: envs are not thread-safe)."""
    return ENVS.get(config.kind).make(config)


def load_suite(
    config: EnvSettings,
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
    entry = ENVS.get(config.kind)
    return entry.load_suite(config, name, max_steps=max_steps, budget=budget, seeds=seeds)


def id_syntax(env_name: str) -> IdSyntax:
    """How ``env_name`` writes object ids (recorded in every ``episode_start``).

    Raises:
        ConfigError: ``env_name`` is not a known env.
    """
    return ENVS.get(env_name).id_syntax()


# -- harecap's own envs ------------------------------------------------------------------------


def _robotouille(config: RobotouilleEnvConfig) -> TextEnv:
    from harecap.envs.robotouille import RobotouilleEnv

    return RobotouilleEnv(config.data_dir, goal_line=config.goal_line)


def _robotouille_suite(
    config: RobotouilleEnvConfig,
    name: str,
    *,
    max_steps: int | None,
    budget: Budget | None,
    seeds: Sequence[int],
) -> list[Task]:
    from harecap.envs import robotouille

    tasks = robotouille.load_suite(name, config.data_dir, budget=budget or "recap", seeds=seeds)
    if max_steps is not None:
        tasks = [replace(task, max_steps=max_steps) for task in tasks]
    return tasks


def _robotouille_ids() -> IdSyntax:
    from harecap.envs.robotouille import ROBOTOUILLE_IDS

    return ROBOTOUILLE_IDS


def _alfworld(config: AlfworldEnvConfig) -> TextEnv:
    from harecap.envs.alfworld import AlfworldEnv

    return AlfworldEnv(
        config.data_dir, dialect=config.dialect, keep_loc_prefix=config.keep_loc_prefix
    )


def _alfworld_suite(
    config: AlfworldEnvConfig,
    name: str,
    *,
    max_steps: int | None,
    budget: Budget | None,
    seeds: Sequence[int],
) -> list[Task]:
    del seeds  # ALFWorld games have no seeds
    if budget is not None:
        raise ConfigError(
            f"suite.budget {budget!r} is a Robotouille setting; for ALFWorld set suite.max_steps"
        )
    from harecap.envs import alfworld

    if max_steps is None:
        return alfworld.load_suite(name, config.data_dir)
    return alfworld.load_suite(name, config.data_dir, max_steps=max_steps)


def _alfworld_ids() -> IdSyntax:
    from harecap.envs.alfworld import ALFWORLD_IDS

    return ALFWORLD_IDS


ENVS.add(
    "robotouille",
    EnvEntry(
        config=RobotouilleEnvConfig,
        make=_robotouille,
        load_suite=_robotouille_suite,
        id_syntax=_robotouille_ids,
        packs=("robotouille_sync", "robotouille_async"),
        simulated=True,
        budgets=True,
    ),
)
ENVS.add(
    "alfworld",
    EnvEntry(
        config=AlfworldEnvConfig,
        make=_alfworld,
        load_suite=_alfworld_suite,
        id_syntax=_alfworld_ids,
        packs=("alfworld",),
        simulated=True,
    ),
)
