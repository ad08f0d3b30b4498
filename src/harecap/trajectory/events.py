"""The events of trajectory format v1: one pydantic model per line kind, and their union."""

from __future__ import annotations

import time
from typing import Annotated, Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from harecap.core import ActionSource, Completion, Usage

VERSION = 1
"""The version this module writes."""

Termination = Literal[
    "goal",
    "max_steps",
    "agent_done",
    "max_calls",
    "max_tokens",
    "run_budget",
    "parse_error",
    "invalid_action",
    "error",
]
"""Why an episode ended. ``goal``: the env reports success. ``max_steps``: the step budget ran out.
``agent_done``: the agent stopped on its own without success. ``max_calls``/``max_tokens``: a
per-episode cap; ``run_budget``: a cap on the whole run. ``parse_error``: the JSON retry cap was
hit. ``invalid_action``: the agent produced an action the env rejected and cannot go on.
``error``: an unexpected exception (recorded with its traceback)."""

NodePopReason = Literal["executed", "declared_done", "failed_grounding", "root_done"]


class _Event(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    v: Literal[1] = 1
    ts: float = Field(default_factory=time.time)
    """Wall-clock time the event was written (seconds since the epoch)."""


EventT = TypeVar("EventT", bound=_Event)
"""Any one event class (for a reader that filters by kind)."""


class EpisodeStart(_Event):
    """The first line of every episode file."""

    kind: Literal["episode_start"] = "episode_start"
    episode_id: str
    task_id: str
    env: str
    suite: str
    split: str = ""
    seed: int = 0
    sample_index: int = 0
    goal: str
    max_steps: int
    method: str
    """``recap``, ``harecap``, ``react``, ``cot`` or a preset name."""
    model: str
    simulated_model: bool = False
    """True when the model is harecap's simulated LLM: such numbers are not a model's results."""
    config_hash: str = ""
    id_pattern: str = ""
    """The env's object-id regex (:class:`harecap.core.IdSyntax`), for rule learning."""
    id_type_group: int = 1
    meta: dict[str, str | int | float | bool] = Field(default_factory=dict)
    env_info: dict[str, str | int | float | bool] = Field(default_factory=dict)
    """Facts the env reported at reset, e.g. Robotouille's ``effective_seed`` or ALFWorld's
    ``native_dialect`` and ``dialect`` (the command form the agent was shown)."""
    settings: dict[str, Any] = Field(default_factory=dict)
    """The agent, grounder and model settings that shaped this episode."""
    harecap_version: str = ""


class MessageRecord(_Event):
    """A chat message, written once per episode; ``llm_call.messages`` refers to it by hash."""

    kind: Literal["message"] = "message"
    hash: str
    role: Literal["system", "user", "assistant"]
    content: str


class UsageRecord(BaseModel):
    """Token counts as the server reported them (``None``: not reported)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    prompt_tokens: int = 0
    completion_tokens: int = 0
    cached_tokens: int | None = None
    reasoning_tokens: int | None = None

    @classmethod
    def of(cls, usage: Usage) -> UsageRecord:
        """Copy a :class:`harecap.core.Usage`."""
        return cls(
            prompt_tokens=usage.prompt_tokens,
            completion_tokens=usage.completion_tokens,
            cached_tokens=usage.cached_tokens,
            reasoning_tokens=usage.reasoning_tokens,
        )

    @property
    def total_tokens(self) -> int:
        """Prompt plus completion tokens."""
        return self.prompt_tokens + self.completion_tokens


class LLMCall(_Event):
    """One model call (one successful completion; transport retries are counted in ``retries``)."""

    kind: Literal["llm_call"] = "llm_call"
    call_id: int
    node_id: str | None = None
    depth: int | None = None
    prompt_kind: str
    """``init``, ``down``, ``leaf_up``, ``leaf_judge_done``, ``nonleaf_up``,
    ``nonleaf_judge_done``, ``fail``, ``retry`` (ReCAP), or ``step`` (flat baselines)."""
    down: bool | None = None
    """ReCAP's descending flag at the time of the call."""
    messages: list[str]
    """Hashes of the request messages, in order (see ``message`` events)."""
    raw: str
    reasoning: str | None = None
    parsed: dict[str, Any] | None = None
    parse_error: str | None = None
    grounding: bool = False
    """A strict leaf grounding call: a ``down``/``init`` call whose parsed reply is a single valid
    action (paper Figure 1)."""
    usage: UsageRecord
    usage_source: Literal["server", "local", "none"] = "server"
    local_prompt_tokens: int | None = None
    local_completion_tokens: int | None = None
    token_counter: str | None = None
    latency_s: float = 0.0
    """Seconds the call took; for a reply from the response cache, the lookup."""
    retries: int = 0
    from_cache: bool = False
    original_latency_s: float | None = None
    """For a reply from the response cache: the latency of the request that first produced it
    (``None`` otherwise)."""
    model: str = ""
    finish_reason: str | None = None

    @classmethod
    def of(
        cls,
        completion: Completion,
        *,
        call_id: int,
        prompt_kind: str,
        messages: list[str],
        parsed: dict[str, Any] | None = None,
        parse_error: str | None = None,
        grounding: bool = False,
        node_id: str | None = None,
        depth: int | None = None,
        down: bool | None = None,
    ) -> LLMCall:
        """The event of one reply: what the agent asked and parsed, and what ``completion`` holds.

        >>> from harecap.core import Usage
        >>> done = Completion(text="ok", usage=Usage(prompt_tokens=3), model="m", latency_s=0.5)
        >>> call = LLMCall.of(done, call_id=0, prompt_kind="step", messages=[])
        >>> call.raw, call.usage.prompt_tokens, call.latency_s, call.model
        ('ok', 3, 0.5, 'm')
        """
        return cls(
            call_id=call_id,
            node_id=node_id,
            depth=depth,
            prompt_kind=prompt_kind,
            down=down,
            messages=messages,
            raw=completion.text,
            reasoning=completion.reasoning,
            parsed=parsed,
            parse_error=parse_error,
            grounding=grounding,
            usage=UsageRecord.of(completion.usage),
            usage_source=completion.usage_source,
            local_prompt_tokens=completion.local_prompt_tokens,
            local_completion_tokens=completion.local_completion_tokens,
            token_counter=completion.token_counter,
            latency_s=completion.latency_s,
            retries=completion.retries,
            from_cache=completion.from_cache,
            original_latency_s=completion.original_latency_s,
            model=completion.model,
            finish_reason=completion.finish_reason,
        )


class FailedCall(_Event):
    """A model call that got no reply: the server refused it, timed out or failed after retries.

    No ``llm_call`` is written for it and it carries no usage. ``call_id`` is the id the call
    would have had; when the agent asks again (e.g. after trimming its history), that attempt
    reuses the id.
    """

    kind: Literal["llm_error"] = "llm_error"
    call_id: int
    node_id: str | None = None
    depth: int | None = None
    prompt_kind: str
    messages: list[str]
    """Hashes of the request messages, in order (see ``message`` events)."""
    error: str
    """The error's message: what failed and what to fix."""
    error_type: str = "LLMError"
    """The exception class, e.g. ``LLMError`` or ``ContextLengthExceeded``."""
    status: int | None = None
    """The HTTP status of the final answer; ``None`` for a timeout, a dropped connection or a
    body that is not a chat completion."""
    retries: int = 0
    """Attempts after the first, all failed."""
    latency_s: float = 0.0
    """Seconds from sending the request to giving up (all attempts)."""
    model: str = ""
    """The model name asked."""


class NodePush(_Event):
    """A plan node was created and became the current node."""

    kind: Literal["node_push"] = "node_push"
    node_id: str
    parent_id: str | None
    depth: int
    task: str
    call_id: int | None = None
    """The call whose reply created it (``None`` for the root)."""


class NodePop(_Event):
    """Control left a node for its parent (or the episode, for the root)."""

    kind: Literal["node_pop"] = "node_pop"
    node_id: str
    reason: NodePopReason


class GroundFire(_Event):
    """A grounder chose the action of a leaf without a model call."""

    kind: Literal["ground_fire"] = "ground_fire"
    node_id: str | None = None
    task: str
    grounder: str
    action: str
    rule_id: str | None = None
    score: float | None = None
    details: dict[str, Any] = Field(default_factory=dict)


class GroundAbstain(_Event):
    """A grounder declined a leaf; ``reason`` names the check that failed."""

    kind: Literal["ground_abstain"] = "ground_abstain"
    node_id: str | None = None
    task: str
    grounder: str
    reason: str
    details: dict[str, Any] = Field(default_factory=dict)


class PlanReflex(_Event):
    """A planner reused a learned decomposition for a new non-leaf node instead of a DOWN call."""

    kind: Literal["plan_reflex"] = "plan_reflex"
    node_id: str | None = None
    task: str
    planner: str
    subtasks: list[str]
    rule_id: str | None = None
    support: int | None = None
    details: dict[str, Any] = Field(default_factory=dict)


class PlanAbstain(_Event):
    """A planner declined a new non-leaf node; ``reason`` names the check that failed."""

    kind: Literal["plan_abstain"] = "plan_abstain"
    node_id: str | None = None
    task: str
    planner: str
    reason: str
    details: dict[str, Any] = Field(default_factory=dict)


class ShadowCheck(_Event):
    """Shadow mode: a rule fired and the model was also asked; did they agree?"""

    kind: Literal["shadow_check"] = "shadow_check"
    node_id: str | None = None
    task: str
    rule_id: str | None = None
    rule_action: str
    model_action: str | None
    """The model's single-action answer, or ``None`` if it answered anything else."""
    agree: bool
    call_id: int


class Action(_Event):
    """One env step: the action, where it came from, and what the env answered."""

    kind: Literal["action"] = "action"
    t: int
    """Step index, from 1."""
    action: str
    source: ActionSource
    node_id: str | None = None
    node_task: str | None = None
    depth: int | None = None
    call_id: int | None = None
    rule_id: str | None = None
    valid_actions: list[str]
    """The valid actions at decision time."""
    observation: str
    """The observation after the step."""
    reward: float = 0.0
    terminated: bool = False
    truncated: bool = False
    success: bool = False
    valid: bool = True


class WindowTrim(_Event):
    """Messages were dropped from the model's context before a call."""

    kind: Literal["window_trim"] = "window_trim"
    reason: Literal["ctx_len", "token_budget", "server_context"]
    """``ctx_len``: the message window; ``token_budget``: the run's token budget;
    ``server_context``: the server refused the request as longer than its context."""
    n_dropped: int
    n_messages: int
    """Messages left after the trim."""


class Deviation(_Event):
    """The agent did something the original implementation does not (a logged, configured fix)."""

    kind: Literal["deviation"] = "deviation"
    name: str
    detail: str = ""


class EpisodeCounts(BaseModel):
    """The episode counters, declared once.

    ``episode_end`` (:class:`EpisodeEnd`), the results row
    (:class:`harecap.runs.layout.EpisodeResult`) and :class:`Totals` derive from this class, so
    they carry the same counters, in this order, under these names.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    n_calls: int = 0
    """Model calls that got a reply (``llm_call`` events, shadow calls included)."""
    n_failed_calls: int = 0
    """``llm_error`` events: calls that got no reply (not counted in ``n_calls``)."""
    n_grounding_calls: int = 0
    """Strict leaf grounding calls (paper Figure 1): a DOWN or INIT reply of one valid action."""
    n_rule_fires: int = 0
    """Executed actions a learned rule chose."""
    n_shortcuts: int = 0
    """Executed actions the exact-name shortcut chose."""
    n_plan_reflexes: int = 0
    """``plan_reflex`` events: DOWN calls replaced by a reused decomposition."""

    def counts(self) -> dict[str, Any]:
        """The counters alone, by name, to build another holder of them.

        >>> EpisodeCounts(n_calls=2).counts()["n_calls"]
        2
        """
        return {name: getattr(self, name) for name in EpisodeCounts.model_fields}


class _EndHead(_Event):
    """The fields of ``episode_end`` that come before its counters in the file."""

    kind: Literal["episode_end"] = "episode_end"
    success: bool
    steps: int
    termination: Termination


class EpisodeEnd(EpisodeCounts, _EndHead):
    """The last line of a finished episode, with its totals (counters: :class:`EpisodeCounts`)."""

    usage: UsageRecord = Field(default_factory=UsageRecord)
    local_prompt_tokens: int | None = None
    n_local_usage_calls: int = 0
    """Calls whose server sent no ``usage``: their tokens in ``usage`` are the local count."""
    local_usage_tokens: int = 0
    """The tokens of those calls (prompt plus completion), part of ``usage``."""
    n_unmetered_calls: int = 0
    """Calls with neither server usage nor a local count: they add 0 tokens to ``usage``."""
    llm_latency_s: float = 0.0
    """Seconds spent in calls sent to the model; replies from the response cache are left out
    (older files counted their original latency)."""
    wall_s: float = 0.0
    error: str | None = None
    """Why the episode ended, in words, for every ending but ``goal`` and ``max_steps``: the
    exception for ``error``, the cap for ``max_calls``/``max_tokens``, the agent's finish
    reason for ``agent_done``, what the agent tried for ``invalid_action``."""
    traceback: str | None = None


Event = Annotated[
    EpisodeStart
    | MessageRecord
    | LLMCall
    | FailedCall
    | NodePush
    | NodePop
    | GroundFire
    | GroundAbstain
    | PlanReflex
    | PlanAbstain
    | ShadowCheck
    | Action
    | WindowTrim
    | Deviation
    | EpisodeEnd,
    Field(discriminator="kind"),
]
EVENT: TypeAdapter[Event] = TypeAdapter(Event)
