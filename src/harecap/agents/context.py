"""The model's context: the message window and the token budget, as pure functions.

The agents keep one history, whose first ``pinned`` messages (ReCAP: the demo and the initial
prompt) are never dropped. Two limits apply before each call:

* the original's message window: if the history holds more than ``ctx_len`` messages, the two
  oldest unpinned ones are deleted, once per call (:func:`trim_window`);
* the token budget of the HaReCAP paper: the request plus the tokens reserved for the reply must
  fit ``max_context_tokens``; the oldest unpinned messages are dropped until they do
  (:func:`fit_tokens`).

:class:`ChatContext` holds such a history and applies both limits in one place, for the requests
that keep their result (ReCAP's asks) and for those that read a copy (its shadow calls).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

from harecap.core import Message
from harecap.errors import BudgetExceeded
from harecap.trajectory import Deviation, Recorder, WindowTrim

TokenCounter = Callable[[Sequence[Message]], int]
"""Counts the prompt tokens of a request, e.g. by rendering the model's chat template."""


class Trim(NamedTuple):
    """Messages after a trim, and how many were dropped."""

    messages: list[Message]
    dropped: int


def trim_window(messages: Sequence[Message], *, ctx_len: int, pinned: int) -> Trim:
    """The original window rule: over ``ctx_len`` messages, delete the two oldest unpinned.

    >>> m = [Message("user", str(i)) for i in range(6)]
    >>> [x.content for x in trim_window(m, ctx_len=5, pinned=2).messages]
    ['0', '1', '4', '5']
    >>> trim_window(m, ctx_len=6, pinned=2).dropped
    0
    """
    if len(messages) <= ctx_len:
        return Trim(list(messages), 0)
    kept = [*messages[:pinned], *messages[pinned + 2 :]]
    return Trim(kept, len(messages) - len(kept))


def fit_tokens(
    messages: Sequence[Message],
    *,
    pinned: int,
    max_context_tokens: int,
    reserve: int,
    count: TokenCounter,
) -> Trim:
    """Drop the oldest unpinned messages until ``count(messages) + reserve`` fits.

    The last message (the prompt being sent) is never dropped, nor are the first ``pinned``.
    Raises :class:`harecap.errors.BudgetExceeded` (``limit="max_tokens"``) when even the pinned
    messages and the prompt do not fit.

    >>> m = [Message("user", "x" * 30) for _ in range(5)]
    >>> fit_tokens(m, pinned=1, max_context_tokens=100, reserve=10,
    ...            count=lambda ms: sum(len(x.content) for x in ms)).dropped
    2
    """
    kept = list(messages)
    dropped = 0
    while count(kept) + reserve > max_context_tokens:
        if len(kept) <= pinned + 1:
            raise BudgetExceeded(
                f"the request does not fit the token budget: {count(kept)} prompt tokens + "
                f"{reserve} reserved for the reply > max_context_tokens={max_context_tokens}, "
                f"even with only the {pinned} pinned message(s) and the prompt; raise "
                "max_context_tokens or shorten the demo",
                limit="max_tokens",
            )
        del kept[pinned]
        dropped += 1
    return Trim(kept, dropped)


def drop_oldest(messages: Sequence[Message], *, pinned: int, count: int) -> Trim:
    """Drop up to ``count`` of the oldest unpinned messages, never the last one (the prompt).

    >>> m = [Message("user", str(i)) for i in range(6)]
    >>> [x.content for x in drop_oldest(m, pinned=2, count=3).messages]
    ['0', '1', '5']
    >>> drop_oldest(m[:3], pinned=2, count=3).dropped
    0
    """
    n = max(0, min(count, len(messages) - pinned - 1))
    return Trim([*messages[:pinned], *messages[pinned + n :]], n)


def approx_tokens(messages: Sequence[Message]) -> int:
    """A conservative token estimate for when no tokenizer is given.

    One token per 3 characters, plus 4 per message for the chat template.

    >>> approx_tokens([Message("user", "abcdef")])
    6
    """
    return sum(math.ceil(len(m.content) / 3) + 4 for m in messages)


@dataclass(eq=False, kw_only=True)
class ChatContext:
    """A chat history held to the message window and the token budget.

    The history starts with the demo (if any) and the initial prompt, which stay pinned.

    Args:
        ctx_len: the message window (:func:`trim_window`).
        max_context_tokens: the token budget (:func:`fit_tokens`); ``None`` turns it off.
        reserve: tokens kept free for the reply.
        count: counts a request's prompt tokens.
        recorder: takes the ``window_trim`` events and the ``token_budget_trim`` deviation.
    """

    ctx_len: int
    max_context_tokens: int | None
    reserve: int
    count: TokenCounter
    recorder: Recorder
    history: list[Message] = field(default_factory=list, init=False)
    """The shared chat history (the original's ``history``)."""
    pinned: int = field(default=1, init=False)
    """Messages at the start of the history that are never dropped."""

    def reset(self, demo: Message | None) -> None:
        """Start an episode: the demo (if any), then room for the pinned initial prompt."""
        self.history = [demo] if demo else []
        self.pinned = len(self.history) + 1

    def add(self, *messages: Message) -> None:
        """Append messages to the history (replies, error feedback, synthetic turns)."""
        self.history += messages

    def request(self, prompt: str, *, keep: bool) -> list[Message]:
        """The messages to send with ``prompt``: the window trimmed, then fitted to the budget.

        With ``keep`` the history becomes the request and each trim is recorded; without, the
        history is left as it is (a shadow call's copy).

        Raises:
            BudgetExceeded: even the pinned messages and the prompt do not fit the budget.
        """
        trimmed = trim_window(self.history, ctx_len=self.ctx_len, pinned=self.pinned)
        if keep and trimmed.dropped:
            n_messages = len(trimmed.messages) + 1
            self._trimmed("ctx_len", trimmed.dropped, n_messages)
        request = [*trimmed.messages, Message("user", prompt)]
        if keep:
            self.history = request
        if self.max_context_tokens is None:
            return request
        fitted = fit_tokens(
            request,
            pinned=self.pinned,
            max_context_tokens=self.max_context_tokens,
            reserve=self.reserve,
            count=self.count,
        )
        if keep and fitted.dropped:
            self.history = fitted.messages
            self._trimmed("token_budget", fitted.dropped, len(fitted.messages))
            self.recorder.record(
                Deviation(
                    name="token_budget_trim",
                    detail=f"dropped {fitted.dropped} oldest unpinned messages to fit "
                    f"max_context_tokens={self.max_context_tokens}",
                )
            )
        return fitted.messages

    def _trimmed(self, reason: Literal["ctx_len", "token_budget"], dropped: int, n: int) -> None:
        self.recorder.record(WindowTrim(reason=reason, n_dropped=dropped, n_messages=n))
