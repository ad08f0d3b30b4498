"""Test doubles shipped with the library: ``ScriptedModel`` and ``FunctionModel``.

Both satisfy :class:`~harecap.core.ChatModel` and record every call, so tests, docs and
``model: {kind: scripted}`` configs run agents without a server.

>>> model = ScriptedModel(["first", "second"])
>>> model.complete([Message("user", "hi")]).text
'first'
>>> len(model.calls), model.remaining
(1, 1)
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

from harecap.core import CallContext, Completion, Message, Usage
from harecap.llm.tokens import TokenCounter

Reply = str | Completion
"""What a scripted model returns: a text, or a full :class:`Completion` (usage and all)."""


class ScriptedModel:
    """Replies from a fixed script, in order; raises ``AssertionError`` when it runs out.

    Running out is a test failure (the agent asked for more calls than scripted), so it raises
    ``AssertionError`` rather than a harecap error that an episode would absorb.

    Args:
        replies: The replies, in call order; a ``str`` becomes a :class:`Completion` with that
            text.
        name: The model name reported in completions.
        counter: Fill ``usage`` (``usage_source="local"``) and the ``local_*`` counts of text
            replies with this token counter; without one, text replies cost nothing
            (``usage_source="none"``).
    """

    def __init__(
        self,
        replies: Sequence[Reply],
        name: str = "scripted",
        *,
        counter: TokenCounter | None = None,
    ) -> None:
        self.replies: tuple[Reply, ...] = tuple(replies)
        self._name = name
        self.counter = counter
        self.calls: list[tuple[Message, ...]] = []
        """The messages of every call, in order."""
        self.contexts: list[CallContext | None] = []
        """The context passed with every call, in order."""
        self._lock = threading.Lock()

    @property
    def name(self) -> str:
        return self._name

    @property
    def remaining(self) -> int:
        """Replies not used yet."""
        with self._lock:
            return len(self.replies) - len(self.calls)

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        """The next scripted reply.

        Raises:
            AssertionError: Every reply was already used.
        """
        with self._lock:
            if len(self.calls) >= len(self.replies):
                raise AssertionError(
                    f"ScriptedModel {self._name!r}: script exhausted after {len(self.replies)} "
                    f"replies; call {len(self.calls) + 1} had last message "
                    f"{(messages[-1].content if messages else '')[:200]!r}"
                )
            reply = self.replies[len(self.calls)]
            self.calls.append(tuple(messages))
            self.contexts.append(context)
        return to_completion(reply, messages, name=self._name, counter=self.counter)


class FunctionModel:
    """A model whose replies come from ``fn(messages, context)``; records every call.

    ``fn`` returns a text or a :class:`Completion` (``counter`` as in :class:`ScriptedModel`).

    >>> echo = FunctionModel(lambda messages, context: messages[-1].content.upper())
    >>> echo.complete([Message("user", "hi")]).text
    'HI'
    """

    def __init__(
        self,
        fn: Callable[[list[Message], CallContext], Reply],
        name: str = "function",
        *,
        counter: TokenCounter | None = None,
    ) -> None:
        self.fn = fn
        self._name = name
        self.counter = counter
        self.calls: list[tuple[Message, ...]] = []
        """The messages of every call, in order."""
        self._lock = threading.Lock()

    @property
    def name(self) -> str:
        return self._name

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        with self._lock:
            self.calls.append(tuple(messages))
        reply = self.fn(list(messages), context or CallContext())
        return to_completion(reply, messages, name=self._name, counter=self.counter)


def to_completion(
    reply: Reply, messages: Sequence[Message], *, name: str, counter: TokenCounter | None
) -> Completion:
    """``reply`` as a :class:`Completion`; texts get local counts when ``counter`` is set.

    >>> to_completion("ok", [], name="m", counter=None).usage_source
    'none'
    """
    if isinstance(reply, Completion):
        return reply
    if counter is None:
        return Completion(
            text=reply, usage=Usage(), model=name, usage_source="none", finish_reason="stop"
        )
    prompt = counter.count_prompt(messages)
    completion = counter.count_text(reply)
    return Completion(
        text=reply,
        usage=Usage(prompt_tokens=prompt, completion_tokens=completion),
        model=name,
        usage_source="local",
        local_prompt_tokens=prompt,
        local_completion_tokens=completion,
        token_counter=counter.name,
        finish_reason="stop",
    )
