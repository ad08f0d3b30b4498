"""The test doubles shipped in the library."""

from __future__ import annotations

import pytest

from harecap.core import CallContext, Completion, Message, Usage
from harecap.llm import FunctionModel, ScriptedModel, get_counter

HI = [Message("user", "hi")]


def test_scripted_replies_in_order_and_records_calls() -> None:
    model = ScriptedModel(["a", "b"], name="planner")
    context = CallContext(episode_id="e1", call_index=3)
    first = model.complete(HI, context=context)
    second = model.complete([*HI, Message("assistant", "a"), Message("user", "next")])
    assert (first.text, second.text) == ("a", "b")
    assert first.model == "planner"
    assert model.calls[0] == tuple(HI)
    assert len(model.calls[1]) == 3
    assert model.contexts == [context, None]
    assert model.remaining == 0


def test_scripted_raises_assertion_error_when_exhausted() -> None:
    model = ScriptedModel(["only"])
    model.complete(HI)
    with pytest.raises(AssertionError, match=r"script exhausted after 1 replies.*'hi'"):
        model.complete(HI)


def test_text_replies_cost_nothing_without_a_counter() -> None:
    completion = ScriptedModel(["a"]).complete(HI)
    assert (completion.usage, completion.usage_source) == (Usage(), "none")


def test_counter_fills_local_usage() -> None:
    counter = get_counter("qwen3")
    completion = ScriptedModel(["cut onion1"], counter=counter).complete(HI)
    expected = Usage(prompt_tokens=counter.count_prompt(HI), completion_tokens=3)
    assert completion.usage == expected
    assert completion.usage_source == "local"
    assert completion.local_prompt_tokens == expected.prompt_tokens
    assert completion.token_counter == "qwen3"


def test_completion_replies_are_returned_as_given() -> None:
    reply = Completion(text="x", usage=Usage(prompt_tokens=7), model="m", reasoning="r")
    assert ScriptedModel([reply]).complete(HI) is reply


def test_function_model_sees_messages_and_context() -> None:
    seen: list[CallContext] = []

    def fn(messages: list[Message], context: CallContext) -> str:
        seen.append(context)
        return f"{len(messages)}:{context.sample_index}"

    model = FunctionModel(fn, name="f")
    assert model.complete(HI, context=CallContext(sample_index=2)).text == "1:2"
    assert model.complete(HI).text == "1:0"
    assert model.name == "f"
    assert len(model.calls) == 2
    assert [c.sample_index for c in seen] == [2, 0]
