"""The agent kinds: harecap's (``recap``, ``react``, ``cot``) and those of other packages.

An :class:`AgentEntry` gives an agent's config model and its factory; harecap registers its own
in ``harecap.agents``, another distribution adds one through the ``harecap.agents`` entry point
group. The run config's ``agent`` section is validated by the model its ``kind`` registers
(:func:`agent_config`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol, Self, cast

from pydantic import BaseModel

from harecap.agents.context import TokenCounter
from harecap.core import Agent, ChatModel, Grounder, Message, Planner
from harecap.registry import Registry
from harecap.trajectory import Recorder


class AgentSettings(Protocol):
    """What a run reads from any agent's config (a frozen pydantic model with these fields)."""

    @property
    def kind(self) -> str: ...
    @property
    def prompt_pack(self) -> str: ...
    @property
    def max_context_tokens(self) -> int | None: ...
    @property
    def max_generation_tokens(self) -> int: ...
    def model_copy(
        self, *, update: Mapping[str, Any] | None = None, deep: bool = False
    ) -> Self: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class EpisodeParts:
    """What one episode's agent is built with, besides its config (:func:`make_agent`)."""

    model: ChatModel
    grounder: Grounder
    recorder: Recorder
    demo: Sequence[Message] | None
    """The one-shot conversation in the agent's own format (``None``: no demo)."""
    count_tokens: TokenCounter | None = None
    episode_id: str = ""
    sample_index: int = 0
    planner: Planner | None = None
    """Plan reflexes at non-leaf nodes (ReCAP only)."""


AgentMaker = Callable[[Any, EpisodeParts], Agent]
"""Builds one episode's agent from its config and the episode's parts."""


@dataclass(frozen=True, slots=True, kw_only=True)
class AgentEntry:
    """One agent kind of :data:`AGENTS`."""

    config: type[BaseModel]
    """Its config model: ``kind: Literal["<kind>"]``, ``prompt_pack`` and the token budget
    fields of :class:`AgentSettings`."""
    make: AgentMaker
    """The agent of one episode."""
    demo: Literal["recap", "react"] = "react"
    """Which conversation of the prompt pack's demo it is shown: ReCAP's, or the flat
    transcript of the baselines."""
    json_mode: bool = False
    """Its requests ask for JSON mode unless ``model.json_mode`` says otherwise."""


AGENTS: Registry[AgentEntry] = Registry("agent", "harecap.agents", AgentEntry)
"""Every agent kind: harecap's own and those of the ``harecap.agents`` entry points."""


def agent_configs() -> list[type[BaseModel]]:
    """The config model of every known agent (a plugin that fails to load is left out)."""
    return [entry.config for entry in AGENTS.loadable()]


def agent_config(value: Any) -> AgentSettings:
    """Validate an ``agent`` section by the config model its ``kind`` registers."""
    kind = value.get("kind") if isinstance(value, Mapping) else getattr(value, "kind", None)
    if not isinstance(kind, str) or kind not in AGENTS:
        given = "no kind" if kind is None else f"unknown agent {kind!r}"
        raise ValueError(f"{given}; known: {', '.join(AGENTS.names())}")
    model = AGENTS.get(kind).config
    return cast(AgentSettings, value if isinstance(value, model) else model.model_validate(value))
