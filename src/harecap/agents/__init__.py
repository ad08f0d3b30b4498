"""Agents: the ReCAP recursive planner and the ReAct and CoT baselines.

Build one from its config with :func:`make_agent`; all three follow :class:`harecap.core.Agent`.
Each is an entry of :data:`AGENTS` (``harecap.agents.registry``), which other distributions
extend through the ``harecap.agents`` entry point group.
"""

from __future__ import annotations

from collections.abc import Sequence

from harecap.agents.config import AgentConfig, CotConfig, ReactConfig, RecapConfig
from harecap.agents.context import TokenCounter
from harecap.agents.cot import CotAgent
from harecap.agents.react import ReactAgent
from harecap.agents.recap import RecapAgent
from harecap.agents.registry import AGENTS, AgentEntry, EpisodeParts
from harecap.core import Agent, ChatModel, Grounder, Message, Planner
from harecap.trajectory import Recorder

__all__ = [
    "AGENTS",
    "AgentConfig",
    "AgentEntry",
    "CotAgent",
    "CotConfig",
    "EpisodeParts",
    "ReactAgent",
    "ReactConfig",
    "RecapAgent",
    "RecapConfig",
    "make_agent",
]


def make_agent(
    config: AgentConfig,
    model: ChatModel,
    grounder: Grounder,
    *,
    recorder: Recorder,
    demo: Sequence[Message] | None,
    count_tokens: TokenCounter | None = None,
    episode_id: str = "",
    sample_index: int = 0,
    planner: Planner | None = None,
) -> Agent:
    """The agent ``config`` describes; the flat baselines ignore ``grounder`` and ``planner``.

    ``demo`` is the one-shot conversation in the agent's own format: see
    :func:`harecap.demos.load_demo` (``agent="recap"`` for ReCAP, ``"react"`` for the others).
    """
    parts = EpisodeParts(model=model, grounder=grounder, recorder=recorder, demo=demo,
                         count_tokens=count_tokens, episode_id=episode_id,
                         sample_index=sample_index, planner=planner)  # fmt: skip
    return AGENTS.get(config.kind).make(config, parts)


AGENTS.add("recap", AgentEntry(config=RecapConfig, make=RecapAgent, demo="recap", json_mode=True))
AGENTS.add("react", AgentEntry(config=ReactConfig, make=ReactAgent))
AGENTS.add("cot", AgentEntry(config=CotConfig, make=CotAgent))
