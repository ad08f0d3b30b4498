"""Trajectory format v1: one append-only JSONL file per episode, and its reader.

Every line is one event with a version ``v`` and a ``kind`` tag. Lines are flushed as they are
written, so a killed process leaves a readable prefix. Rule learning, reports and the viewer read
these files and nothing else. See ``docs/trajectory.md`` for the field reference.
"""

from __future__ import annotations

import hashlib
import logging
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from harecap.core import ActionSource, Completion, Message, Usage
from harecap.errors import TrajectoryError, validation_summary
from harecap.files import JSONTextError, append_whole, loads_json, open_inside

_log = logging.getLogger(__name__)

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


_E = TypeVar("_E", bound=_Event)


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


class Totals(EpisodeCounts):
    """What an episode's events add up to: the numbers ``episode_end`` and reports carry.

    The counters are :class:`EpisodeCounts`'; the rest are sums of the calls.
    """

    usage: UsageRecord
    """Summed server usage; cached/reasoning tokens are ``None`` if no call reported them."""
    calls_reporting_cache: int
    """How many calls reported ``cached_tokens``."""
    local_prompt_tokens: int | None
    llm_latency_s: float
    """Seconds spent in calls sent to the model (replies from the response cache left out)."""
    n_local_usage_calls: int = 0
    """Calls whose server sent no usage, so ``usage`` holds the local count for them."""
    local_usage_tokens: int = 0
    """The prompt plus completion tokens of those calls."""
    n_unmetered_calls: int = 0
    """Calls with no usage at all (no server usage, no local counter): 0 tokens each."""


def totals(events: Iterable[Event]) -> Totals:
    """Add up the calls and actions of one episode.

    >>> totals([]).n_calls, totals([]).usage.cached_tokens
    (0, None)
    """
    calls: list[LLMCall] = []
    sources: list[str] = []
    failed = plans = 0
    for event in events:
        if isinstance(event, LLMCall):
            calls.append(event)
        elif isinstance(event, FailedCall):
            failed += 1
        elif isinstance(event, PlanReflex):
            plans += 1
        elif isinstance(event, Action):
            sources.append(event.source)
    cached = [c.usage.cached_tokens for c in calls if c.usage.cached_tokens is not None]
    reasoning = [c.usage.reasoning_tokens for c in calls if c.usage.reasoning_tokens is not None]
    local = [c.local_prompt_tokens for c in calls if c.local_prompt_tokens is not None]
    counted = [c for c in calls if c.usage_source == "local"]
    return Totals(
        n_calls=len(calls),
        n_failed_calls=failed,
        n_grounding_calls=sum(c.grounding for c in calls),
        n_rule_fires=sources.count("rule"),
        n_shortcuts=sources.count("exact_shortcut"),
        n_plan_reflexes=plans,
        usage=UsageRecord(
            prompt_tokens=sum(c.usage.prompt_tokens for c in calls),
            completion_tokens=sum(c.usage.completion_tokens for c in calls),
            cached_tokens=sum(cached) if cached else None,
            reasoning_tokens=sum(reasoning) if reasoning else None,
        ),
        calls_reporting_cache=len(cached),
        local_prompt_tokens=sum(local) if local else None,
        llm_latency_s=sum(c.latency_s for c in calls if not c.from_cache),
        n_local_usage_calls=len(counted),
        local_usage_tokens=sum(c.usage.prompt_tokens + c.usage.completion_tokens for c in counted),
        n_unmetered_calls=sum(c.usage_source == "none" for c in calls),
    )


def message_hash(message: Message) -> str:
    """Content hash of a message (role and text), as used in ``llm_call.messages``.

    >>> message_hash(Message("user", "hi"))
    '977de55195f71d5e'
    """
    digest = hashlib.sha256(f"{message.role}\0{message.content}".encode())
    return digest.hexdigest()[:16]


class Recorder:
    """Takes events for one episode. This base keeps them in memory (handy in tests)."""

    def __init__(self) -> None:
        self.events: list[Event] = []
        self._seen: set[str] = set()

    def record(self, event: Event) -> None:
        """Write one event."""
        self.events.append(event)

    def message_refs(self, messages: Sequence[Message]) -> list[str]:
        """Record each message not yet recorded in this episode; return the hashes of all."""
        refs: list[str] = []
        for message in messages:
            ref = message_hash(message)
            if ref not in self._seen:
                self._seen.add(ref)
                self.record(MessageRecord(hash=ref, role=message.role, content=message.content))
            refs.append(ref)
        return refs

    def close(self) -> None:
        """Release the underlying file, if any."""


class JsonlRecorder(Recorder):
    """Append events to one episode file, one whole line each, at once (crash-safe).

    Each line goes to the operating system in one write; a failed write leaves the file as it
    was (:func:`harecap.files.append_whole`). The file is not opened through a link, and with
    ``root`` (the run directory) no folder between ``root`` and it may be a link either.
    """

    def __init__(self, path: Path, *, root: Path | None = None) -> None:
        super().__init__()
        self.path = path
        base = root if root is not None else path.parent
        self._fd: int | None = open_inside(
            base, path.relative_to(base).as_posix(), os.O_WRONLY | os.O_APPEND | os.O_CREAT
        )

    def record(self, event: Event) -> None:
        super().record(event)
        if self._fd is None:
            raise ValueError(f"{self.path}: the recorder is closed")
        try:
            append_whole(self._fd, to_line(event).encode("utf-8"))
        except OSError as e:
            e.filename = str(self.path)
            raise

    def close(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)


def to_line(event: Event) -> str:
    """One event as a JSON line (with the newline)."""
    return event.model_dump_json(exclude_none=False) + "\n"


Upgrade = Callable[[dict[str, Any]], dict[str, Any]]
UPGRADES: dict[int, Upgrade] = {}
"""``UPGRADES[n]`` turns an event of version ``n`` into version ``n + 1``. Version 1 is the first
published format, so the table is empty; a format change adds an entry here."""


def parse_line(line: str, *, where: str = "<line>") -> Event:
    """Validate one JSON line, upgrading older versions to the current one."""
    try:
        data = loads_json(line)
    except JSONTextError as e:
        raise TrajectoryError(f"{where}: not valid JSON ({e.msg})") from None
    if not isinstance(data, dict) or not isinstance(data.get("v"), int):
        raise TrajectoryError(f"{where}: an event must be an object with an integer 'v'")
    version: int = data["v"]
    while version < VERSION and version in UPGRADES:
        data = UPGRADES[version](data)
        version = data["v"]
    if version != VERSION:
        raise TrajectoryError(
            f"{where}: trajectory version {version} is not supported (this harecap reads "
            f"{VERSION}); upgrade harecap or convert the file"
        )
    try:
        return EVENT.validate_python(data)
    except ValidationError as e:
        kind = data.get("kind")
        what = f"{kind!r} event" if isinstance(kind, str) and len(kind) <= 40 else "event"
        raise TrajectoryError(f"{where}: invalid {what}: {validation_summary(e)}") from None


def iter_events(path: Path) -> Iterator[Event]:
    """Read the events of one file. A torn last line (the writer was killed) is skipped."""
    *lines, tail = read_text(path, what="trajectory").split("\n")
    for number, line in enumerate(lines, start=1):
        if line.strip():
            yield parse_line(line, where=f"{path}:{number}")
    if tail.strip():
        try:
            yield parse_line(tail, where=f"{path}:{len(lines) + 1}")
        except TrajectoryError:
            return


@dataclass
class Episode:
    """The events of one episode file, with lookups."""

    path: Path
    start: EpisodeStart
    events: list[Event]
    end: EpisodeEnd | None
    """``None`` when the episode did not finish (the process was killed)."""
    messages: dict[str, MessageRecord] = field(default_factory=dict)

    @property
    def finished(self) -> bool:
        """True when the file ends with ``episode_end``."""
        return self.end is not None

    @property
    def success(self) -> bool:
        """The env's verdict (False for unfinished episodes)."""
        return self.end is not None and self.end.success

    def of_kind(self, kind: type[_E]) -> list[_E]:
        """The events of one class, in order."""
        return [e for e in self.events if isinstance(e, kind)]

    def request(self, call: LLMCall | FailedCall) -> list[Message]:
        """The full request messages of a call (answered or failed), from the message store."""
        try:
            return [Message(self.messages[h].role, self.messages[h].content) for h in call.messages]
        except KeyError as e:
            raise TrajectoryError(
                f"{self.path}: call {call.call_id} refers to unknown message {e}"
            ) from None


def read_episode(path: Path) -> Episode:
    """Read and validate one episode file."""
    events = list(iter_events(path))
    if not events or not isinstance(events[0], EpisodeStart):
        raise TrajectoryError(f"{path}: the first event must be 'episode_start'")
    starts = [i for i, e in enumerate(events) if isinstance(e, EpisodeStart)]
    if len(starts) > 1:
        raise TrajectoryError(
            f"{path}: event {starts[1] + 1} is a second 'episode_start': two episodes were "
            "written to one file; move the file aside and rerun the episode"
        )
    end = events[-1] if isinstance(events[-1], EpisodeEnd) else None
    messages = {e.hash: e for e in events if isinstance(e, MessageRecord)}
    return Episode(path=path, start=events[0], events=events, end=end, messages=messages)


def episode_files(paths: Iterable[Path]) -> list[Path]:
    """Expand run directories and files into episode files, sorted, each once.

    A folder is searched for ``episodes/`` folders at any depth (a run directory, or a folder of
    runs such as an experiment); their ``*.jsonl`` files are the episodes, while moved-aside
    files (``interrupted/``, ``replaced/``) and ``results.jsonl`` are not. A folder without any
    ``episodes/`` is read as a plain folder of trajectory files.
    """
    found: set[Path] = set()
    for path in paths:
        if path.is_dir():
            folders = [path] if path.name == "episodes" else sorted(path.rglob("episodes"))
            folders = [f for f in folders if f.is_dir()]
            if folders:
                for folder in folders:
                    found.update(f for f in folder.glob("*.jsonl") if f.is_file())
            else:
                found.update(f for f in path.glob("*.jsonl") if f.name != "results.jsonl")
        elif path.is_file():
            found.add(path)
        else:
            raise TrajectoryError(f"{path}: no such file or directory")
    return sorted(found)


def read_episodes(paths: Iterable[Path]) -> list[Episode]:
    """Read every episode under the given run directories or files.

    A file found inside a folder that cannot be read as an episode (empty, torn, not UTF-8) is
    skipped with a warning naming it, so one bad file does not block a whole run directory;
    a file named directly must be readable.

    Raises:
        TrajectoryError: A file named in ``paths`` is not a readable episode.
    """
    given = list(paths)
    named = {p for p in given if not p.is_dir()}
    episodes: list[Episode] = []
    for path in episode_files(given):
        try:
            episodes.append(read_episode(path))
        except TrajectoryError as e:
            if path in named:
                raise
            _log.warning("skipping %s", e)
    return episodes


def read_text(path: Path, *, what: str) -> str:
    """The UTF-8 text of ``path``.

    Raises:
        TrajectoryError: The file is not UTF-8 text (names the file, the offset and the way out).
    """
    data = path.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise TrajectoryError(
            f"{path}: not a UTF-8 {what} (byte {e.start} is {data[e.start : e.start + 1]!r}); "
            "move the file aside, or replay it (a run resumes without it)"
        ) from None
