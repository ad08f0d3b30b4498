"""Agent configs: ReCAP and the two flat baselines, as one discriminated union.

Every setting that differs from the official ReCAP code is a field here, and the agent logs a
``deviation`` event each time such a setting changes what the original would have done.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, PlainValidator, SerializeAsAny, model_validator

from harecap.agents.registry import AgentSettings, agent_config

PackName = str
"""A prompt pack's name in ``harecap.agents.prompts.PACKS``: harecap's are ``robotouille_sync``,
``robotouille_async`` and ``alfworld``; plugins add their own."""

RootFail = Literal["target_root", "finish"]
"""What a failed grounding at the root does: address the FAIL prompt to the root itself (the
Robotouille code), or end the agent (the outcome of the ALFWorld code, which crashes there)."""

ActionMatch = Literal["exact", "first_substring"]
"""How the chosen string becomes an env action: the string itself, or (the original Robotouille
driver) the first valid action that occurs inside it."""


class _Config(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class RecapConfig(_Config):
    """ReCAP, as in the official code, with every robustness fix as a setting.

    >>> RecapConfig(prompt_pack="alfworld").ctx_len
    128
    """

    kind: Literal["recap"] = "recap"
    """Discriminator of :data:`AgentConfig`."""
    prompt_pack: PackName
    """Which prompt pack (environment) the agent talks in."""
    ctx_len: int = Field(default=128, ge=4)
    """Message window: before each call, if the history holds more than this many messages, the
    two oldest unpinned ones are deleted (once per call, as the original)."""
    max_context_tokens: int | None = Field(default=30000, ge=1)
    """Token budget of one request: the rendered messages plus ``max_generation_tokens`` must fit,
    else the oldest unpinned messages are dropped (never the demo or the initial prompt).
    ``None`` disables the check (the original has none)."""
    max_generation_tokens: int = Field(default=2048, ge=0)
    """Tokens reserved for the reply in the token budget."""
    server_context_drop: int = Field(default=32, ge=0)
    """When the server refuses a request as longer than its context, drop this many of the
    oldest unpinned messages and ask again, as the official code does (it deletes 32); repeated
    until the request fits or only the pinned messages and the prompt are left. 0 ends the
    episode with the server's error instead."""
    rule_reminder_every: int = Field(default=10, ge=0)
    """Prefix the rule reminder to the prompt on every n-th loop iteration (Robotouille packs
    only, counted as the original counts: replies, shortcut replies and parse failures). 0
    disables it."""
    max_json_retries: int | None = Field(default=5, ge=0)
    """Re-asks allowed for one prompt after unparsable replies; past it the episode ends with a
    parse error. ``None`` = unlimited, as the original."""
    max_calls: int | None = Field(default=1000, ge=1)
    """Model calls allowed in one episode (shadow calls included); past it the episode ends.
    The default stays above what the longest step budget needs (Robotouille: 328 steps at two
    to three calls each), so it only stops a model that keeps calling without acting.
    ``None`` = unlimited, as the original."""
    root_fail: RootFail = "target_root"
    """A failed grounding at the root: ``target_root`` sends the FAIL prompt to the root itself
    (Robotouille behaviour); ``finish`` ends the agent (where ALFWorld's code crashes)."""
    synthetic_turn: bool = True
    """When a grounder fires, add the DOWN prompt and a synthetic assistant reply to the history,
    as the Robotouille shortcut does."""
    max_depth: int | None = Field(default=None, ge=1)
    """Deepest node depth (the root is 0). A node at this depth gets the max-depth DOWN prompt and
    its first subtask is executed or fails. ``None`` = unlimited, as the original."""
    action_match: ActionMatch = "exact"
    """``exact`` executes the chosen valid action; ``first_substring`` reproduces the original
    Robotouille driver, which executes the first valid action contained in it."""
    extra_rules: bool = False
    """Add the Robotouille rules the official prompts do not state (meat is cooked, a process
    pauses when its item is moved, fries and onion rings need cutting, ...); off, the rules
    state the official facts only."""


class _FlatConfig(_Config):
    prompt_pack: PackName
    """Which prompt pack (environment) the agent talks in."""
    max_tries_per_step: int = Field(default=5, ge=1)
    """Replies allowed per step before it counts as a strike (invalid or malformed replies are
    answered with error feedback)."""
    max_strikes: int = Field(default=3, ge=1)
    """Strikes (steps that ran out of tries) before the agent gives up."""
    max_calls: int | None = Field(default=1000, ge=1)
    """Model calls allowed in one episode; ``None`` = unlimited."""
    max_context_tokens: int | None = Field(default=30000, ge=1)
    """Token budget of one request (messages plus ``max_generation_tokens``); ``None`` disables."""
    max_generation_tokens: int = Field(default=2048, ge=0)
    """Tokens reserved for the reply in the token budget."""
    server_context_drop: int = Field(default=32, ge=0)
    """When the server refuses a request as longer than its context, drop this many of the
    oldest messages after the system message and ask again (see :class:`RecapConfig`); 0 ends
    the episode with the server's error instead."""
    extra_rules: bool = False
    """Add the Robotouille rules the official prompts do not state (see :class:`RecapConfig`)."""


class ReactConfig(_FlatConfig):
    """ReAct: one reasoning and one action per call, with the interaction history.

    >>> ReactConfig(prompt_pack="alfworld").history
    'full'
    """

    kind: Literal["react"] = "react"
    """Discriminator of :data:`AgentConfig`."""
    history: Literal["full", "last"] | None = None
    """``full``: every previous observation, reasoning and action; ``last``: only the previous
    reasoning and action, the observation omitted (the Robotouille paper's setting). ``None``
    picks the pack's convention: ``last`` for Robotouille, ``full`` for ALFWorld."""

    @model_validator(mode="after")
    def _pack_default(self) -> ReactConfig:
        if self.history is None:
            history = "full" if self.prompt_pack == "alfworld" else "last"
            object.__setattr__(self, "history", history)
        return self


class CotConfig(_FlatConfig):
    """Chain of thought: each step, reason about the goal and the state, then act.

    No memory of earlier reasoning, no recursion.
    """

    kind: Literal["cot"] = "cot"
    """Discriminator of :data:`AgentConfig`."""


AgentConfig = SerializeAsAny[Annotated[AgentSettings, PlainValidator(agent_config)]]
"""Any agent's config, validated by the model its ``kind`` registers in
:data:`harecap.agents.registry.AGENTS`."""
