"""The contract between harecap's parts: value types and protocols. Imports only the stdlib.

Read this file first. An episode is: ``env.reset(task)`` gives the first :class:`Observation`;
the :class:`Agent` turns observations into :class:`Act` decisions (or :class:`Finish`); the env
answers each action with a :class:`StepResult`. Agents talk to a :class:`ChatModel` and may ask a
:class:`Grounder` to turn a leaf subtask into an action without a model call.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple, Protocol, Self

EnvName = str
"""An environment's kind (``robotouille``, ``alfworld``, or one a plugin registers: see
``harecap.envs.ENVS``)."""

ActionSource = Literal["llm", "exact_shortcut", "rule", "agent"]
"""Who chose an executed action: a model call, ReCAP's exact-name shortcut, a learned rule, or the
agent's own code (e.g. a baseline's fallback)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Task:
    """One goal to achieve in one env, with everything that makes it reproducible."""

    id: str
    """Stable id, unique within a suite, e.g. ``"synchronous/0_cheese_sandwich/42"``."""
    env: EnvName
    """Which environment plays the task."""
    suite: str
    """The suite the task belongs to, e.g. ``"robotouille/synchronous"``."""
    goal: str
    """The instruction the agent receives."""
    seed: int = 0
    """Seed of the instance (Robotouille layout seed; 0 where the env has no randomness)."""
    max_steps: int = 0
    """Step budget of the episode; 0 means the env's default."""
    meta: Mapping[str, str | int | float | bool] = field(default_factory=dict)
    """Facts about the task, e.g. ``task_type`` or ``optimal_steps``; never read by agents."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Observation:
    """What the env shows the agent after reset or a step."""

    text: str
    """The observation text exactly as the env renders it."""
    valid_actions: tuple[str, ...] = ()
    """Admissible action strings in this state, in the env's order."""


class ResetResult(NamedTuple):
    """What ``TextEnv.reset`` returns."""

    observation: Observation
    goal: str
    """The goal as the env states it (may differ from ``Task.goal``)."""
    info: dict[str, Any]


class StepResult(NamedTuple):
    """Gymnasium's 5-tuple, with names.

    ``info["success"]`` (bool) is set on every step; ``info["valid_action"]`` is False when the
    action was rejected, in which case the state did not change.
    """

    observation: Observation
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


class TextEnv(Protocol):
    """A text environment: reset to a task, then step with action strings."""

    def reset(self, task: Task) -> ResetResult: ...
    def step(self, action: str) -> StepResult: ...
    def close(self) -> None: ...


class Closing(ABC):
    """A part that holds something to release: ``with part:`` calls its ``close()`` at the end."""

    @abstractmethod
    def close(self) -> None:
        """Release what the part holds (connections, an engine, a port)."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


Role = Literal["system", "user", "assistant"]


@dataclass(frozen=True, slots=True)
class Message:
    """One chat message sent to or received from a model."""

    role: Role
    content: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Usage:
    """Tokens of one or more model calls as the server reported them; add them with ``+``.

    ``cached_tokens`` and ``reasoning_tokens`` are ``None`` when the server did not report them,
    which is not the same as 0.
    """

    prompt_tokens: int = 0
    completion_tokens: int = 0
    cached_tokens: int | None = None
    reasoning_tokens: int | None = None

    @property
    def total_tokens(self) -> int:
        """Prompt plus completion tokens."""
        return self.prompt_tokens + self.completion_tokens

    def __add__(self, other: Usage) -> Usage:
        return Usage(
            prompt_tokens=self.prompt_tokens + other.prompt_tokens,
            completion_tokens=self.completion_tokens + other.completion_tokens,
            cached_tokens=_add_optional(self.cached_tokens, other.cached_tokens),
            reasoning_tokens=_add_optional(self.reasoning_tokens, other.reasoning_tokens),
        )


def _add_optional(a: int | None, b: int | None) -> int | None:
    if a is None and b is None:
        return None
    return (a or 0) + (b or 0)


UsageSource = Literal["server", "local", "none"]
"""Where the numbers in a :class:`Usage` come from: the server's ``usage`` field, a local exact
tokenizer (the server reported none), or nowhere (all zero)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Completion:
    """A model's reply and what it cost."""

    text: str
    """The reply content (the answer, without reasoning)."""
    usage: Usage
    model: str
    """The model name the server answered with."""
    usage_source: UsageSource = "server"
    reasoning: str | None = None
    """Reasoning text if the server returned it separately (``reasoning``/``reasoning_content``)."""
    local_prompt_tokens: int | None = None
    """Prompt tokens counted locally on the rendered chat template, if a tokenizer is set."""
    local_completion_tokens: int | None = None
    """Completion tokens of ``text`` (plus ``reasoning``) counted locally, if a tokenizer is set."""
    token_counter: str | None = None
    """Name of the local tokenizer that produced the ``local_*`` counts."""
    latency_s: float = 0.0
    """Seconds this call took (a cache hit: the lookup, not the original request)."""
    retries: int = 0
    """Transport retries taken before this reply (failed attempts carry no usage)."""
    from_cache: bool = False
    """True when the reply came from the on-disk response cache and no request was sent."""
    original_latency_s: float | None = None
    """For a reply from the cache: the latency of the request that first produced it."""
    finish_reason: str | None = None
    json_mode_dropped: bool = False
    """True when the server rejected ``response_format`` (JSON mode) and this reply was asked
    without it."""


@dataclass(frozen=True, slots=True, kw_only=True)
class CallContext:
    """Who is asking: passed with every model call for caching and bookkeeping."""

    episode_id: str = ""
    sample_index: int = 0
    """Which repetition of an episode this is; part of the response-cache key."""
    call_index: int = 0
    prompt_kind: str = ""


class ChatModel(Protocol):
    """Anything that turns chat messages into a completion."""

    @property
    def name(self) -> str: ...
    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class GroundDecision:
    """A grounder's answer for one leaf subtask: an action to execute, or an abstention."""

    action: str | None
    """A member of the valid actions, or ``None`` to abstain (the agent then calls the model)."""
    grounder: str
    """Which grounder decided, e.g. ``"exact_shortcut"`` or ``"rules"``."""
    reason: str
    """``"fired"`` when ``action`` is set; otherwise a short code saying which check failed."""
    rule_id: str | None = None
    score: float | None = None
    details: Mapping[str, Any] = field(default_factory=dict)
    """Audit data: candidates, scores, the canonical keys that were compared. Written to the
    trajectory as is; the agent reads none of it."""
    source: ActionSource = "rule"
    """Where a fired action comes from, as the executed action records it."""
    shadow: bool = False
    """A fired action the agent also asks the model about (a ``shadow_check``)."""
    silent: bool = False
    """An abstention of a grounder that never grounds (ReCAP without one): no event records it."""

    @property
    def fired(self) -> bool:
        """True when the grounder chose an action."""
        return self.action is not None


class Grounder(Protocol):
    """Maps a leaf subtask to one valid action without a model call, or abstains."""

    @property
    def name(self) -> str: ...
    def ground(self, subtask: str, valid_actions: Sequence[str]) -> GroundDecision: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanDecision:
    """A planner's answer for a new non-leaf subtask: a reused decomposition, or an abstention."""

    subtasks: tuple[str, ...]
    """The ordered subtask list to use instead of the DOWN call; ``()`` to abstain."""
    planner: str
    """Which planner decided, e.g. ``"plans"``."""
    reason: str
    """``"fired"`` when ``subtasks`` is set; otherwise a short code saying which check failed."""
    rule_id: str | None = None
    support: int | None = None
    details: Mapping[str, Any] = field(default_factory=dict)
    """Audit data: the matched keys, the id bindings and where each bound id was found."""

    @property
    def fired(self) -> bool:
        """True when the planner chose a decomposition."""
        return bool(self.subtasks)


class Planner(Protocol):
    """Maps a new non-leaf subtask to a reused decomposition without a model call, or abstains.

    A plan reflex: asked before a node's DOWN call, after every grounder abstained. It may only
    use object ids that occur in the current observation or its valid actions.
    """

    @property
    def name(self) -> str: ...
    def plan(self, subtask: str, observation: Observation) -> PlanDecision: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class Act:
    """The agent's decision to execute one action, with where it came from."""

    action: str
    source: ActionSource = "llm"
    node_id: str | None = None
    """The plan node that executes it (ReCAP); ``None`` for flat agents."""
    node_task: str | None = None
    """The text of that node's subtask."""
    depth: int | None = None
    call_id: int | None = None
    """The model call that produced it, if any."""
    rule_id: str | None = None


@dataclass(frozen=True, slots=True)
class Finish:
    """The agent's decision that the episode is over (its own judgement, not the env's)."""

    reason: str


class Agent(Protocol):
    """Chooses the next action from the latest observation."""

    def reset(self, task: Task, observation: Observation) -> None: ...
    def act(self, observation: Observation) -> Act | Finish: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class IdSyntax:
    """How an environment writes object ids, so text can be canonicalised without per-action rules.

    Each match of ``pattern`` (searched in lower-cased text) is one object id; group ``type_group``
    of the match is its type name. Envs publish theirs; trajectories record it in
    ``episode_start`` so rule learning needs no env code.
    """

    pattern: str
    """A regex, e.g. ``r"\\b([a-z]+)(\\d+)\\b"`` (``bread12``) or ``r"\\b([a-z]+) (\\d+)\\b"``
    (``apple 1``)."""
    type_group: int = 1
    """The group holding the type name (``bread`` in ``bread12``)."""
