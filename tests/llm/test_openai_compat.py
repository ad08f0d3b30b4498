"""OpenAICompatModel against a real local OpenAI-compatible server (no mocks of the SDK)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

from harecap.core import CallContext, Message, Usage
from harecap.errors import ConfigError, ContextLengthExceeded, LLMError
from harecap.llm import ModelConfig, OpenAICompatModel, get_counter
from harecap.llm.serverinfo import served_context
from harecap.llm.testserver import OpenAICompatServer, Step

StartServer = Callable[..., OpenAICompatServer]
MakeClient = Callable[..., OpenAICompatModel]

HI = [Message("system", "You plan."), Message("user", "Make tea.")]
FAST = 0.001
"""Retry-After in seconds for scripted errors, so backoff does not slow the tests."""


# -- retries and failures -----------------------------------------------------------------------


def test_retries_on_500_and_429_then_succeeds(serve: StartServer, client: MakeClient) -> None:
    server = serve(
        [
            Step(status=500, retry_after_s=FAST),
            Step(status=429, retry_after_s=FAST),
            Step(content="done", prompt_tokens=12, completion_tokens=3),
        ]
    )
    completion = client(server, max_retries=2).complete(HI)
    assert completion.text == "done"
    assert completion.retries == 2
    assert completion.usage == Usage(prompt_tokens=12, completion_tokens=3)
    assert [r.headers["x-stainless-retry-count"] for r in server.chat_requests] == ["0", "1", "2"]


def test_gives_up_after_the_retry_budget_with_a_clear_error(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(status=500, retry_after_s=FAST)], repeat_last=True)
    with pytest.raises(LLMError) as raised:
        client(server, max_retries=2).complete(HI)
    message = str(raised.value)
    assert "HTTP 500 after 3 attempt(s)" in message
    assert server.base_url in message
    assert "scripted error 500" in message  # body excerpt
    assert "model.max_retries" in message  # how to fix
    assert len(server.chat_requests) == 3


def test_rate_limit_error_says_how_to_fix(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(status=429, retry_after_s=FAST)], repeat_last=True)
    with pytest.raises(LLMError, match=r"HTTP 429 after 2 attempt.*max_concurrency"):
        client(server, max_retries=1).complete(HI)
    assert len(server.chat_requests) == 2


@pytest.mark.parametrize(("status", "hint"), [(400, "extra_body"), (401, "api_key_env")])
def test_client_errors_are_not_retried(
    serve: StartServer, client: MakeClient, status: int, hint: str
) -> None:
    server = serve([Step(status=status)], repeat_last=True)
    with pytest.raises(LLMError, match=rf"HTTP {status} \(not retried.*{hint}"):
        client(server, max_retries=3).complete(HI)
    assert len(server.chat_requests) == 1


def test_honours_the_timeout(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="late", delay_s=30)])
    started = time.perf_counter()
    with pytest.raises(LLMError, match=r"no answer within model.timeout_s=0.2 s, 1 attempt"):
        client(server, timeout_s=0.2, max_retries=0).complete(HI)
    assert time.perf_counter() - started < 5
    assert len(server.chat_requests) == 1


def test_retries_after_a_timeout(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="late", delay_s=30), Step(content="on time")])
    completion = client(server, timeout_s=0.3, max_retries=1).complete(HI)
    assert (completion.text, completion.retries) == ("on time", 1)


def test_retries_a_dropped_connection(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(fault="drop"), Step(content="after drop")])
    completion = client(server, max_retries=1).complete(HI)
    assert (completion.text, completion.retries) == ("after drop", 1)


def test_gives_up_when_connections_keep_dropping(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(fault="drop")], repeat_last=True)
    with pytest.raises(LLMError, match=r"connection failed 2 time\(s\).*Is the server running"):
        client(server, max_retries=1).complete(HI)
    assert len(server.chat_requests) == 2


def test_connection_refused_names_the_server() -> None:
    config = ModelConfig(base_url="http://127.0.0.1:9/v1", model="m", max_retries=0)
    with (
        OpenAICompatModel(config) as model,
        pytest.raises(LLMError, match=r"127.0.0.1:9/v1: connection failed"),
    ):
        model.complete(HI)


@pytest.mark.parametrize("fault", ["malformed", "no_choices"])
def test_retries_a_malformed_body(serve: StartServer, client: MakeClient, fault: str) -> None:
    server = serve([Step(fault=fault), Step(content="fine")])
    completion = client(server, max_retries=1).complete(HI)
    assert (completion.text, completion.retries) == ("fine", 1)
    assert len(server.chat_requests) == 2


def test_one_retry_budget_covers_server_errors_and_malformed_bodies(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(status=500, retry_after_s=FAST), Step(fault="malformed")] * 5)
    with pytest.raises(LLMError, match=r"HTTP 500 after 3 attempt\(s\)") as raised:
        client(server, max_retries=2).complete(HI)
    assert len(server.chat_requests) == 3  # not (2 + 1) ** 2 = 9
    assert raised.value.retries == 2  # every request after the first is counted


def test_retries_count_every_request_of_a_call(serve: StartServer, client: MakeClient) -> None:
    server = serve(
        [Step(status=500, retry_after_s=FAST), Step(fault="malformed"), Step(content="ok")]
    )
    completion = client(server, max_retries=2).complete(HI)
    assert (completion.text, completion.retries) == ("ok", 2)
    assert len(server.chat_requests) == 3


def test_gives_up_on_malformed_bodies(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(fault="malformed")], repeat_last=True)
    with pytest.raises(LLMError, match=r"not a chat completion \(invalid JSON.*2 time\(s\)"):
        client(server, max_retries=1).complete(HI)
    assert len(server.chat_requests) == 2


# -- what a reply carries -----------------------------------------------------------------------


def test_reads_usage_cached_and_reasoning_tokens(serve: StartServer, client: MakeClient) -> None:
    server = serve(
        [
            Step(
                content="ok",
                prompt_tokens=100,
                completion_tokens=40,
                cached_tokens=64,
                reasoning_tokens=30,
                finish_reason="length",
                model="served-name",
            )
        ]
    )
    completion = client(server).complete(HI)
    assert completion.usage == Usage(
        prompt_tokens=100, completion_tokens=40, cached_tokens=64, reasoning_tokens=30
    )
    assert completion.usage_source == "server"
    assert completion.finish_reason == "length"
    assert completion.model == "served-name"
    assert completion.latency_s > 0
    assert (completion.from_cache, completion.retries) == (False, 0)


def test_cached_tokens_stay_none_when_not_reported(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="ok", prompt_tokens=5, completion_tokens=1)])
    usage = client(server).complete(HI).usage
    assert (usage.cached_tokens, usage.reasoning_tokens) == (None, None)


@pytest.mark.parametrize("field", ["reasoning", "reasoning_content"])
def test_reads_reasoning_under_either_name(
    serve: StartServer, client: MakeClient, field: str
) -> None:
    server = serve([Step(content="answer", reasoning="I think", reasoning_field=field)])
    completion = client(server).complete(HI)
    assert (completion.text, completion.reasoning) == ("answer", "I think")


def test_local_counts_match_a_server_counting_with_the_same_tokenizer(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="cut onion1", reasoning="hmm", count_with="qwen3.5")])
    completion = client(server, tokenizer="qwen3.5").complete(HI)
    assert completion.usage_source == "server"
    assert completion.token_counter == "qwen3.5"
    assert completion.local_prompt_tokens == completion.usage.prompt_tokens
    assert completion.local_completion_tokens == completion.usage.completion_tokens
    assert completion.local_prompt_tokens == get_counter("qwen3.5").count_prompt(HI)


def test_local_count_renders_thinking_off_like_the_server(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="x", count_with="qwen3.5")])
    off = {"chat_template_kwargs": {"enable_thinking": False}}
    completion = client(server, tokenizer="qwen3.5", extra_body=off).complete(HI)
    expected = get_counter("qwen3.5").count_prompt(HI, enable_thinking=False)
    assert completion.local_prompt_tokens == completion.usage.prompt_tokens == expected
    assert expected == get_counter("qwen3.5").count_prompt(HI) + 2


def test_missing_usage_is_filled_from_the_local_counter(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="cut onion1", usage=False)])
    completion = client(server, tokenizer="qwen3").complete(HI)
    counter = get_counter("qwen3")
    assert completion.usage_source == "local"
    assert completion.usage == Usage(
        prompt_tokens=counter.count_prompt(HI), completion_tokens=counter.count_text("cut onion1")
    )
    assert completion.token_counter == "qwen3"


def test_missing_usage_without_counter_is_marked_none(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="x", usage=False)])
    completion = client(server).complete(HI)
    assert (completion.usage_source, completion.usage) == ("none", Usage())
    assert (completion.local_prompt_tokens, completion.token_counter) == (None, None)


# -- what a request carries ---------------------------------------------------------------------


def test_sampling_params_extra_body_and_json_mode_reach_the_server(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="{}")])
    client(
        server,
        model="Qwen/Qwen3.5-9B",
        temperature=0.7,
        top_p=0.9,
        max_tokens=256,
        seed=42,
        json_mode=True,
        extra_body={"chat_template_kwargs": {"enable_thinking": False}, "top_k": 20},
    ).complete(HI)
    body = server.chat_requests[0].body
    assert body["model"] == "Qwen/Qwen3.5-9B"
    assert body["messages"] == [
        {"role": "system", "content": "You plan."},
        {"role": "user", "content": "Make tea."},
    ]
    assert (body["temperature"], body["top_p"], body["max_tokens"], body["seed"]) == (
        0.7,
        0.9,
        256,
        42,
    )
    assert body["response_format"] == {"type": "json_object"}
    assert body["chat_template_kwargs"] == {"enable_thinking": False}
    assert body["top_k"] == 20


def test_unset_sampling_params_are_not_sent(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="x")])
    client(server, max_tokens=None).complete(HI)
    body = server.chat_requests[0].body
    assert set(body) == {"model", "messages"}


def test_sends_the_api_key_from_the_named_variable(
    serve: StartServer, client: MakeClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HARECAP_TEST_API_KEY", "sk-test-123")
    server = serve([Step(content="x")])
    client(server).complete(HI)
    assert server.chat_requests[0].headers["authorization"] == "Bearer sk-test-123"


def test_local_server_without_key_gets_empty(
    serve: StartServer, client: MakeClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("HARECAP_TEST_API_KEY", raising=False)
    server = serve([Step(content="x")])
    client(server).complete(HI)
    assert server.chat_requests[0].headers["authorization"] == "Bearer EMPTY"


def test_remote_server_without_key_is_a_config_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("HARECAP_TEST_API_KEY", raising=False)
    config = ModelConfig(
        base_url="https://api.example.com/v1", model="m", api_key_env="HARECAP_TEST_API_KEY"
    )
    with pytest.raises(ConfigError, match="HARECAP_TEST_API_KEY is not set"):
        OpenAICompatModel(config)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"model": "m"}, "model.base_url is required"),
        ({"base_url": "http://127.0.0.1:1/v1"}, "model.model is required"),
        ({"kind": "scripted", "base_url": "http://127.0.0.1:1/v1", "model": "m"}, "kind 'openai'"),
    ],
)
def test_incomplete_configs_are_rejected(fields: dict[str, str], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        OpenAICompatModel(ModelConfig(**fields))


# -- concurrency ---------------------------------------------------------------------------------


def test_bounded_concurrency_bounds_requests_in_flight(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="x", delay_s=0.05)], repeat_last=True)
    model = client(server, max_concurrency=3)
    results: list[str] = []
    lock = threading.Lock()

    def call(i: int) -> None:
        text = model.complete(HI, context=CallContext(episode_id=f"e{i}")).text
        with lock:
            results.append(text)

    threads = [threading.Thread(target=call, args=(i,)) for i in range(12)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert results == ["x"] * 12
    assert len(server.chat_requests) == 12
    assert 2 <= server.max_in_flight <= 3


def test_many_threads_share_one_client(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="x", delay_s=0.1)], repeat_last=True)
    model = client(server, max_concurrency=32)
    errors: list[BaseException] = []

    def call() -> None:
        try:
            model.complete(HI)
        except LLMError as e:  # collected and asserted below
            errors.append(e)

    threads = [threading.Thread(target=call) for _ in range(48)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert len(server.chat_requests) == 48
    assert server.max_in_flight > 8


# -- what a failed call keeps -------------------------------------------------------------------


def test_a_refusal_carries_its_status_retries_and_time(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(status=400, delay_s=0.05)], repeat_last=True)
    with pytest.raises(LLMError) as raised:
        client(server, max_retries=3).complete(HI)
    assert (raised.value.status, raised.value.retries) == (400, 0)
    assert raised.value.latency_s is not None
    assert raised.value.latency_s >= 0.05


def test_a_spent_retry_budget_carries_the_retries(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(status=500, retry_after_s=FAST)], repeat_last=True)
    with pytest.raises(LLMError) as raised:
        client(server, max_retries=2).complete(HI)
    assert (raised.value.status, raised.value.retries) == (500, 2)


def test_a_timeout_has_no_status(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="late", delay_s=30)], repeat_last=True)
    with pytest.raises(LLMError) as raised:
        client(server, timeout_s=0.2, max_retries=1).complete(HI)
    assert (raised.value.status, raised.value.retries) == (None, 1)


def test_a_context_refusal_names_the_agents_budget(serve: StartServer, client: MakeClient) -> None:
    refusal = "Requested tokens (12012) exceed context window of 8192"  # llama-cpp-python's words
    server = serve([Step(status=400, error=refusal)])
    with pytest.raises(LLMError) as raised:
        client(server).complete(HI)
    message = str(raised.value)
    assert refusal in message
    assert "Lower agent.max_context_tokens" in message
    assert "--n_ctx" in message


# -- JSON mode fallback and context refusals ------------------------------------------------------


def test_a_server_rejecting_json_mode_gets_the_call_again_without_it(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="{}")], repeat_last=True, reject_fields=["response_format"])
    model = client(server, json_mode=True, max_retries=1)
    first, second = model.complete(HI), model.complete(HI)
    sent = [r.body.get("response_format") for r in server.chat_requests]
    assert sent == [{"type": "json_object"}, None, None]  # refused, retried, then never sent
    assert first.text == "{}"
    assert (first.retries, second.retries) == (1, 0)  # the request without it was a retry
    assert first.json_mode_dropped
    assert second.json_mode_dropped


def test_json_mode_fallback_needs_a_retry_left(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="{}")], repeat_last=True, reject_fields=["response_format"])
    with pytest.raises(LLMError, match=r"set model\.json_mode: false or raise model\.max_retries"):
        client(server, json_mode=True, max_retries=0).complete(HI)
    assert len(server.chat_requests) == 1


def test_json_mode_is_kept_when_the_server_accepts_it(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="{}")], repeat_last=True)
    model = client(server, json_mode=True)
    assert not model.complete(HI).json_mode_dropped
    assert server.chat_requests[0].body["response_format"] == {"type": "json_object"}


def test_a_bad_request_without_json_mode_is_not_retried(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(status=400)], repeat_last=True)
    with pytest.raises(LLMError, match="HTTP 400"):
        client(server, json_mode=False).complete(HI)
    assert len(server.chat_requests) == 1


def test_a_context_refusal_raises_context_length_exceeded(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="ok")], repeat_last=True, context_size=10)
    with pytest.raises(ContextLengthExceeded, match="context size"):
        client(server, json_mode=True).complete(HI)
    assert len(server.chat_requests) == 1  # not mistaken for a JSON-mode refusal


def test_the_served_context_size_is_read_from_the_models_list(serve: StartServer) -> None:
    server = serve([Step(content="ok")], model="m", context_size=8192)
    config = ModelConfig(base_url=server.base_url, model="m", api_key_env="HARECAP_TEST_API_KEY")
    assert served_context(config) == 8192
    hidden = serve([Step(content="ok")], model="m", context_size=8192, publish_context=False)
    assert served_context(config.model_copy(update={"base_url": hidden.base_url})) is None
