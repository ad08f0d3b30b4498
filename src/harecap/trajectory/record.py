"""Writing an episode's events: the recorders, one JSON line per event, and the totals."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from harecap.core import Message
from harecap.files import append_whole, open_inside
from harecap.trajectory.events import (
    Action,
    EpisodeCounts,
    EpisodeEnd,
    Event,
    FailedCall,
    LLMCall,
    MessageRecord,
    PlanReflex,
    UsageRecord,
)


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


def local_usage(source: Totals | EpisodeEnd) -> dict[str, int]:
    """The counters of the calls without server usage, by name, to build another holder of them.

    >>> local_usage(totals([]))
    {'n_local_usage_calls': 0, 'local_usage_tokens': 0, 'n_unmetered_calls': 0}
    """
    return {
        "n_local_usage_calls": source.n_local_usage_calls,
        "local_usage_tokens": source.local_usage_tokens,
        "n_unmetered_calls": source.n_unmetered_calls,
    }


class _UsageCounted(Protocol):
    @property
    def n_calls(self) -> int: ...
    @property
    def total_tokens(self) -> int: ...
    @property
    def n_local_usage_calls(self) -> int: ...
    @property
    def local_usage_tokens(self) -> int: ...
    @property
    def n_unmetered_calls(self) -> int: ...


@dataclass(frozen=True, slots=True)
class UsageSources:
    """How many of some episodes' calls and tokens are not the server's own count."""

    calls: int
    tokens: int
    local_calls: int
    local_tokens: int
    unmetered: int

    @classmethod
    def of(cls, rows: Sequence[_UsageCounted]) -> UsageSources:
        """The sums over ``rows`` (results rows or report rows)."""
        return cls(
            calls=sum(r.n_calls for r in rows),
            tokens=sum(r.total_tokens for r in rows),
            local_calls=sum(r.n_local_usage_calls for r in rows),
            local_tokens=sum(r.local_usage_tokens for r in rows),
            unmetered=sum(r.n_unmetered_calls for r in rows),
        )

    def local_clause(self, share: str) -> str:
        """What the locally counted calls are; ``share`` says what part of the tokens they are.

        >>> print(UsageSources(4, 1000, 1, 250, 0).local_clause("25%"))
        1 of 4 calls had no usage from the server; their 250 tokens (25%) are the local
        tokenizer's count
        """
        return (
            f"{self.local_calls:,} of {self.calls:,} calls had no usage from the server; their "
            f"{self.local_tokens:,} tokens ({share}) are the local tokenizer's count"
        )

    def unmetered_clause(self) -> str:
        """What the unmetered calls are (the caller says what follows for the totals).

        >>> UsageSources(4, 1000, 0, 0, 2).unmetered_clause()
        '2 of 4 calls had no usage from the server'
        """
        return f"{self.unmetered:,} of {self.calls:,} calls had no usage from the server"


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
