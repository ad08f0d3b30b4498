"""An agent's model calls in one episode: numbered, held to ``max_calls``, each one recorded.

Every agent (ReCAP, ReAct, CoT) sends its requests through one :class:`ModelCalls`, so the call
numbering, the per-episode call cap and its ``call_cap`` deviation are the same for all of them;
each reply becomes an ``llm_call`` event through :meth:`ModelCalls.record_reply`, and each
call that gets no reply (an :class:`~harecap.errors.LLMError`) an ``llm_error`` event. A server's
context-length refusal is answered the same way for all of them too
(:meth:`ModelCalls.complete_within`): the oldest unpinned messages are dropped and the request
sent again.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypedDict, Unpack

from harecap.agents.context import drop_oldest
from harecap.core import CallContext, ChatModel, Completion, Message
from harecap.errors import BudgetExceeded, ContextLengthExceeded, LLMError
from harecap.trajectory import Deviation, FailedCall, LLMCall, Recorder, WindowTrim


class CallPlace(TypedDict, total=False):
    """Where in a plan an ``llm_call`` was made (ReCAP's calls; the flat agents give none)."""

    grounding: bool
    node_id: str | None
    depth: int | None
    down: bool | None


@dataclass(eq=False)
class ModelCalls:
    """Sends an agent's requests to its model and records them.

    Args:
        model: the chat model; each call gets a :class:`~harecap.core.CallContext`.
        recorder: takes the ``llm_error`` events and the ``deviation`` of the call cap.
        max_calls: the agent's per-episode call cap (``None``: no cap).
        episode_id: passed to the model in every call context.
        sample_index: passed to the model in every call context.
    """

    model: ChatModel
    recorder: Recorder
    max_calls: int | None
    episode_id: str = ""
    sample_index: int = 0
    count: int = field(default=0, init=False)
    """Calls sent in this episode; the next call's id."""

    def reset(self) -> None:
        """Start a new episode: ids start again at 0."""
        self.count = 0

    def complete(
        self,
        messages: Sequence[Message],
        kind: str,
        *,
        node_id: str | None = None,
        depth: int | None = None,
    ) -> tuple[Completion, int]:
        """Send one request; return the reply and the call's id.

        Raises:
            BudgetExceeded: the episode already made ``max_calls`` calls (recorded as the
                ``call_cap`` deviation first).
            LLMError: the call got no reply; it is recorded as an ``llm_error`` event and does
                not count as a call (the next call gets its id).
        """
        cap = self.max_calls
        if cap is not None and self.count >= cap:
            self.recorder.record(
                Deviation(name="call_cap", detail=f"the episode reached max_calls={cap}")
            )
            raise BudgetExceeded(f"the agent made {self.count} model calls", limit="max_calls")
        call_id = self.count
        self.count += 1
        context = CallContext(
            episode_id=self.episode_id,
            sample_index=self.sample_index,
            call_index=call_id,
            prompt_kind=kind,
        )
        started = time.perf_counter()
        try:
            return self.model.complete(list(messages), context=context), call_id
        except LLMError as e:
            self.count -= 1
            self.recorder.record(
                FailedCall(
                    call_id=call_id,
                    node_id=node_id,
                    depth=depth,
                    prompt_kind=kind,
                    messages=self.recorder.message_refs(messages),
                    error=str(e),
                    error_type=type(e).__name__,
                    status=e.status,
                    retries=e.retries,
                    latency_s=time.perf_counter() - started if e.latency_s is None else e.latency_s,
                    model=self.model.name,
                )
            )
            raise

    def record_reply(
        self,
        completion: Completion,
        call_id: int,
        kind: str,
        request: Sequence[Message],
        parsed: dict[str, Any] | None,
        parse_error: str | None,
        **place: Unpack[CallPlace],
    ) -> None:
        """Record the reply to call ``call_id`` as an ``llm_call`` event (new messages first)."""
        self.recorder.record(
            LLMCall.of(
                completion,
                call_id=call_id,
                prompt_kind=kind,
                messages=self.recorder.message_refs(request),
                parsed=parsed,
                parse_error=parse_error,
                **place,
            )
        )

    def complete_within(
        self,
        messages: Sequence[Message],
        kind: str,
        *,
        pinned: int,
        drop: int,
        on_trim: Callable[[int], None] | None = None,
        node_id: str | None = None,
        depth: int | None = None,
    ) -> tuple[Completion, int, list[Message]]:
        """Send one request; while the server refuses it as too long, drop old messages.

        Each refusal (an ``llm_error`` event, not counted as a call) drops the ``drop`` oldest
        messages after the first ``pinned``, never the last one (the prompt), records a
        ``window_trim`` event with ``reason="server_context"``, calls ``on_trim`` with the number
        dropped, and sends the shorter request again.

        Returns the reply, the call's id and the messages that were sent.

        Raises:
            ContextLengthExceeded: the server refused the request and ``drop`` is 0.
            BudgetExceeded: (``limit="max_tokens"``) the server refused a request holding only
                the pinned messages and the prompt.
        """
        sent = list(messages)
        while True:
            try:
                completion, call_id = self.complete(sent, kind, node_id=node_id, depth=depth)
            except ContextLengthExceeded as e:
                if not drop:
                    raise
                trimmed = drop_oldest(sent, pinned=pinned, count=drop)
                if not trimmed.dropped:
                    raise BudgetExceeded(
                        f"the server refused the request as longer than its context, even with "
                        f"only the {pinned} pinned message(s) and the prompt ({e}); serve "
                        "the model with a longer context or shorten the demo",
                        limit="max_tokens",
                    ) from e
                sent = trimmed.messages
                self.recorder.record(
                    WindowTrim(
                        reason="server_context", n_dropped=trimmed.dropped, n_messages=len(sent)
                    )
                )
                if on_trim is not None:
                    on_trim(trimmed.dropped)
                continue
            return completion, call_id, sent
