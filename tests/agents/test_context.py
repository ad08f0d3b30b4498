"""The chat context: one trim-and-fit path, kept by asks and read by shadow calls."""

from __future__ import annotations

from collections.abc import Sequence

import pytest

from harecap.agents.context import ChatContext
from harecap.core import Message
from harecap.errors import BudgetExceeded
from harecap.trajectory import Deviation, Recorder, WindowTrim


def chars(messages: Sequence[Message]) -> int:
    return sum(len(m.content) for m in messages)


def context(*, ctx_len: int = 6, budget: int | None = 40) -> tuple[ChatContext, Recorder]:
    recorder = Recorder()
    made = ChatContext(
        ctx_len=ctx_len, max_context_tokens=budget, reserve=10, count=chars, recorder=recorder
    )
    made.reset(Message("user", "demo"))
    made.add(*(Message("user" if i % 2 else "assistant", f"m{i:02d}-" + "x" * 6) for i in range(6)))
    return made, recorder


def test_a_shadow_request_is_the_ask_request_and_leaves_the_history_alone() -> None:
    shadow, quiet = context()
    before = list(shadow.history)
    peeked = shadow.request("prompt", keep=False)
    assert shadow.history == before
    assert quiet.events == []
    asked, recorder = context()
    sent = asked.request("prompt", keep=True)
    assert peeked == sent == asked.history
    assert sent[0].content == "demo"  # pinned
    assert sent[-1] == Message("user", "prompt")
    trims = [e for e in recorder.events if isinstance(e, WindowTrim)]
    assert [(t.reason, t.n_dropped) for t in trims] == [("ctx_len", 2), ("token_budget", 2)]
    assert trims[0].n_messages == 6  # after the window trim, the prompt included
    assert trims[1].n_messages == len(sent)
    assert [e.name for e in recorder.events if isinstance(e, Deviation)] == ["token_budget_trim"]


def test_without_a_budget_only_the_window_applies() -> None:
    made, recorder = context(ctx_len=100, budget=None)
    sent = made.request("prompt", keep=True)
    assert len(sent) == 8
    assert recorder.events == []


def test_a_prompt_that_cannot_fit_is_a_budget_error_after_the_window_trim_is_recorded() -> None:
    made, recorder = context(budget=20)
    with pytest.raises(BudgetExceeded, match="max_context_tokens=20"):
        made.request("a long prompt " * 3, keep=True)
    assert [e.reason for e in recorder.events if isinstance(e, WindowTrim)] == ["ctx_len"]
