"""The chat context: one trim-and-fit path, kept by asks and read by shadow calls."""

from __future__ import annotations

from collections.abc import Sequence

import pytest

from harecap.agents.context import (
    ChatContext,
    approx_tokens,
    drop_oldest,
    fit_tokens,
    trim_window,
)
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
    deviations = [e for e in recorder.events if isinstance(e, Deviation)]
    assert [(e.name, e.detail) for e in deviations] == [
        ("token_budget_trim", "dropped 2 oldest unpinned messages to fit max_context_tokens=40")
    ]


def test_without_a_budget_only_the_window_applies() -> None:
    made, recorder = context(ctx_len=100, budget=None)
    sent = made.request("prompt", keep=True)
    assert len(sent) == 8
    assert recorder.events == []


def test_a_prompt_that_cannot_fit_is_a_budget_error_after_the_window_trim_is_recorded() -> None:
    made, recorder = context(budget=20)
    with pytest.raises(BudgetExceeded, match="max_context_tokens=20") as raised:
        made.request("a long prompt " * 3, keep=True)
    assert "; raise max_context_tokens or shorten the demo" in str(raised.value)
    assert [e.reason for e in recorder.events if isinstance(e, WindowTrim)] == ["ctx_len"]


def test_a_kept_request_that_fits_becomes_the_history() -> None:
    made, recorder = context(ctx_len=100, budget=1000)
    sent = made.request("prompt", keep=True)
    assert made.history == sent
    assert len(sent) == 8
    assert recorder.events == []


def test_a_new_context_is_one_reset_without_a_demo() -> None:
    def run(made: ChatContext) -> list[list[Message]]:
        sent = [made.request("first", keep=True)]
        for i in range(4):
            made.add(Message("assistant", f"reply {i}"))
            sent.append(made.request(f"prompt {i}", keep=True))
        return sent

    fresh = ChatContext(
        ctx_len=3, max_context_tokens=None, reserve=0, count=chars, recorder=Recorder()
    )
    assert fresh.history == []
    reset = ChatContext(
        ctx_len=3, max_context_tokens=None, reserve=0, count=chars, recorder=Recorder()
    )
    reset.reset(None)
    sent = run(fresh)
    assert sent == run(reset)
    assert [m.content for m in sent[-1]] == ["first", "reply 3", "prompt 3"]


def test_the_window_trims_only_past_ctx_len() -> None:
    m = [Message("user", str(i)) for i in range(5)]
    assert trim_window(m, ctx_len=5, pinned=1) == (m, 0)
    assert trim_window(m, ctx_len=4, pinned=1) == ([m[0], *m[3:]], 2)


def test_the_budget_drops_down_to_the_pinned_messages_and_the_prompt_but_not_the_prompt() -> None:
    m = [Message("user", "p" * 10), Message("user", "a" * 10), Message("user", "b" * 10)]
    prompt = Message("user", "q" * 10)
    fitted = fit_tokens([*m, prompt], pinned=1, max_context_tokens=25, reserve=5, count=chars)
    assert fitted == ([m[0], prompt], 2)
    # without the prompt, the pinned message alone would fit
    with pytest.raises(BudgetExceeded, match="20 prompt tokens"):
        fit_tokens([m[0], prompt], pinned=1, max_context_tokens=15, reserve=5, count=chars)


def test_the_token_estimate_is_a_third_of_the_characters_rounded_up_and_four_a_message() -> None:
    assert approx_tokens([Message("user", "abcdefg"), Message("assistant", "")]) == 3 + 4 + 4


def test_a_server_refusal_drops_the_oldest_unpinned_messages_but_never_the_prompt() -> None:
    m = [Message("user", str(i)) for i in range(6)]
    assert drop_oldest(m, pinned=2, count=1) == ([*m[:2], *m[3:]], 1)
    assert drop_oldest(m, pinned=2, count=3) == ([*m[:2], m[5]], 3)
    assert drop_oldest(m, pinned=2, count=5) == ([*m[:2], m[5]], 3)
    assert drop_oldest(m[:3], pinned=2, count=2) == (m[:3], 0)
