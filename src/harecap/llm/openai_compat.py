"""``OpenAICompatModel``: a chat model on any OpenAI-compatible server, via the ``openai`` SDK.

One object serves every episode of a run from many threads: it holds one sync
``openai.OpenAI`` client (thread-safe, pooled keep-alive connections) and a bounded semaphore of
``max_concurrency`` slots around requests. The SDK retries connection errors, timeouts and
408/409/429/5xx answers with exponential backoff (honouring ``Retry-After``); this class adds
an immediate retry for 200 answers whose body is not a chat completion, and turns every final
failure into an :class:`~harecap.errors.LLMError` that says what to fix.

Two refusals get their own handling. A 400 saying the prompt is longer than the server's
context raises :class:`~harecap.errors.ContextLengthExceeded`, which every agent (ReCAP, ReAct,
CoT) answers by dropping old messages (as the official ReCAP code does). A 400 or 422 answer to
a request that carries ``response_format`` (JSON mode, which not every server supports) is
retried once without the field; when that succeeds, the model stops sending it for the rest
of its life and marks each completion ``json_mode_dropped`` (the agents record a deviation,
the run summary says so).

Requests go through the SDK's raw route, ``client.post("/chat/completions", body=...,
cast_to=httpx2.Response)``, which keeps its retries, timeouts and headers but skips the
per-call conversion of the parameters into the SDK's typed dicts (about 0.3 ms per message,
9 ms for a 30-message conversation). The body is parsed here; the retries taken are read from
the last attempt's ``x-stainless-retry-count`` header.

The ``openai`` package is imported when the first model is built, not when this module is.
"""

from __future__ import annotations

import contextlib
import json
import logging
import re
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from harecap.core import CallContext, Closing, Completion, Message, Usage, UsageSource
from harecap.errors import ConfigError, ContextLengthExceeded, LLMError
from harecap.llm.config import (
    ModelConfig,
    check_consistent,
    key_secrets,
    resolve_api_key,
    thinking_for_count,
)
from harecap.llm.secrets import redact
from harecap.llm.tokens import TokenCounter, get_counter
from harecap.llm.wire import SIMULATED_FIELD as SIMULATED_FIELD
from harecap.llm.wire import (
    MalformedReply,
    ParsedReply,
    excerpt,
    parse_reply,
    without_secrets,
)
from harecap.llm.wire import request_body as request_body
from harecap.llm.wire import request_identity as request_identity

if TYPE_CHECKING:
    import openai

_log = logging.getLogger(__name__)

_RETRIED_STATUSES = frozenset({408, 409, 429})
_FIELD_REJECTIONS = frozenset({400, 422})
"""Statuses with which servers refuse a request field they do not support."""
_CONTEXT_REFUSAL = re.compile(
    r"context_length_exceeded|exceed_context_size|maximum context length|context length"
    r"|context size|context window",
    re.IGNORECASE,
)
"""What a context-length refusal says: OpenAI's and llama.cpp's error codes, vLLM's and
SGLang's messages."""
_HINTS: Mapping[int, str] = {
    400: "the server rejected the request; check model.extra_body and model.json_mode, and that "
    "agent.max_context_tokens (the prompt plus the reply's room, model.max_tokens) is at most "
    "the server's context",
    401: "the API key was refused; export the right key in the variable named by model.api_key_env",
    403: "the API key may not use this model; check the key and model.model",
    404: "check that model.base_url ends with the API prefix (usually /v1) and that model.model "
    "is served (GET {base_url}/models lists the names)",
    408: "the server timed out; lower the load or raise model.max_retries",
    422: "the server could not process the request; check model.extra_body",
    429: "the server is rate limiting; lower model.max_concurrency or raise model.max_retries",
}

_CONTEXT_HINT = (
    "the request is longer than the server's context. Lower agent.max_context_tokens to at most "
    "the server's context (the agent then drops old messages to fit; the budget includes the "
    "reply's room, model.max_tokens), or serve the model with a longer context (llama.cpp: "
    "--n_ctx / -c, vLLM: --max-model-len); docs/llm.md lists what each preset needs"
)
"""The hint of a 400 whose body speaks of the context (llama.cpp, vLLM, SGLang, OpenAI)."""


class _Refused(LLMError):
    """A 400 or 422 answer to a request with ``response_format``: perhaps the server lacks it.

    Never leaves the model: the request is sent again without the field.
    """


class OpenAICompatModel(Closing):
    """A :class:`~harecap.core.ChatModel` on an OpenAI-compatible HTTP server.

    Args:
        config: The model settings (``kind`` must be ``"openai"``).
        counter: Token counter for the local counts; default: the one ``config.tokenizer``
            names (none for ``"none"``).

    Raises:
        ConfigError: ``base_url`` or ``model`` is missing, or no API key is available.
    """

    def __init__(self, config: ModelConfig, *, counter: TokenCounter | None = None) -> None:
        if config.kind != "openai":
            raise ConfigError(f"OpenAICompatModel needs model.kind 'openai', got {config.kind!r}")
        if not config.base_url:
            raise ConfigError(
                "model.base_url is required, e.g. http://localhost:8000/v1 (vLLM), "
                "http://localhost:11434/v1 (Ollama) or https://api.openai.com/v1"
            )
        if not config.model:
            raise ConfigError(
                f"model.model is required: the name {config.base_url} serves "
                f"(GET {config.base_url}/models lists them)"
            )
        check_consistent(config)
        self.config = config
        self.counter = counter if counter is not None else _counter_for(config)
        self._thinking = thinking_for_count(config)
        self._slots = threading.BoundedSemaphore(config.max_concurrency)
        self._json_refused = False
        """Set once the server rejected ``response_format``; later requests go without it."""
        api_key = resolve_api_key(config)
        self._secrets = key_secrets(api_key)
        """Text never kept from a reply (redacted from errors and replies)."""
        self._client = _build_client(config, api_key)
        self._simulated: bool | None = None

    @property
    def name(self) -> str:
        return self.config.model

    @property
    def is_simulated(self) -> bool:
        """Whether the server says its replies come from harecap's simulated LLM.

        ``harecap serve --sim`` marks its model list and replies with ``"harecap_simulated":
        true``. The model list is read once, on first use (runs ask before their first
        episode); a reply so marked also sets it. A server that cannot be asked counts as not
        simulated.
        """
        if self._simulated is None:
            self._simulated = self._lists_simulated()
        return self._simulated

    def _lists_simulated(self) -> bool:
        import httpx2  # both already imported by _build_client
        import openai

        try:
            client = self._client.with_options(
                max_retries=0, timeout=min(self.config.timeout_s, 10)
            )
            response = client.get("/models", cast_to=httpx2.Response)
            entries = json.loads(response.content).get("data") or []
        except (openai.APIError, ValueError, AttributeError):
            return False
        mine = [e for e in entries if isinstance(e, dict) and e.get("id") == self.config.model]
        return any(e.get(SIMULATED_FIELD) is True for e in mine or entries if isinstance(e, dict))

    def cache_identity(self) -> dict[str, Any]:
        """Everything about this model that changes its replies (the response-cache key)."""
        return request_identity(self.config)

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        """Send one chat request and return the reply, its usage and local counts.

        Raises:
            LLMError: The server failed after the retry budget, or answered an error that a
                retry cannot fix; the message names the status, the server and what to do.
        """
        body = request_body(self.config, messages)
        if self._json_refused:
            body.pop("response_format", None)
        budget = _Budget(self.config.max_retries)
        with self._slots, _failure_facts(budget):
            started = time.perf_counter()
            while True:
                raw_body, dropped = self._post_with_fallback(body, budget)
                try:
                    parsed = without_secrets(parse_reply(raw_body), self._secrets)
                    if parsed.simulated:
                        self._simulated = True
                    break
                except MalformedReply as e:
                    if not budget.left:
                        raise LLMError(
                            f"{self.config.base_url}: the server answered 200 with a body that "
                            f"is not a chat completion ({e}) {budget.sent} time(s) "
                            f"(model.max_retries={self.config.max_retries}); body starts "
                            f"{redact(excerpt(raw_body), self._secrets)!r}. Check that "
                            "model.base_url points at an "
                            f"OpenAI-compatible /v1 endpoint"
                        ) from None
                    _log.debug("malformed reply (%s); retrying at once", e)
            latency_s = time.perf_counter() - started
        completion = self._completion(
            messages, parsed, latency_s=latency_s, retries=budget.sent - 1
        )
        if dropped or (self._json_refused and self.config.json_mode):
            completion = replace(completion, json_mode_dropped=True)
        return completion

    def close(self) -> None:
        """Close the HTTP connections."""
        self._client.close()

    def _post_with_fallback(self, body: dict[str, Any], budget: _Budget) -> tuple[bytes, bool]:
        """POST ``body``; if the server refuses it and it asks for JSON mode, once more without.

        The second request is counted in the call's ``retries`` but takes none of its budget:
        it happens once in a model's life, and is a different request, not a repeat. Returns the
        body and whether JSON mode was dropped for this call.
        """
        try:
            return self._post(body, budget), False
        except _Refused:
            del body["response_format"]
            raw = self._post(body, budget, fallback=True)
            if not self._json_refused:
                _log.warning(
                    "%s rejected response_format json_object; sending requests without it",
                    self.config.base_url,
                )
            self._json_refused = True
            return raw, True

    def _post(self, body: Mapping[str, Any], budget: _Budget, *, fallback: bool = False) -> bytes:
        """POST through the SDK, which retries within what is left of ``budget``.

        Every request the SDK sends is charged to ``budget``, so a call sends at most
        ``model.max_retries + 1`` requests whichever layer retries.
        """
        import httpx2  # both already imported by _build_client
        import openai

        budget.start(free=fallback)
        client = self._client
        if budget.left != self.config.max_retries:
            client = client.with_options(max_retries=budget.left)
        try:
            response = client.post("/chat/completions", body=body, cast_to=httpx2.Response)
        except openai.APIStatusError as e:
            # Raised "from None": the SDK's exception holds the raw body, which may echo the key.
            budget.charge(_retries_taken(e.response.request))
            text = redact(e.response.text, self._secrets)
            message = _status_message(self.config, e.status_code, text, budget.sent)
            kind: type[LLMError] = LLMError
            if e.status_code == 400 and _CONTEXT_REFUSAL.search(text):
                kind = ContextLengthExceeded
            elif e.status_code in _FIELD_REJECTIONS and "response_format" in body:
                kind = _Refused
            raise kind(message, status=e.status_code) from None
        except openai.APITimeoutError:
            budget.charge(budget.left)  # the SDK spent every retry left
            raise LLMError(
                f"{self.config.base_url}: no answer within model.timeout_s="
                f"{self.config.timeout_s:g} s, {budget.sent} attempt(s). Raise "
                f"model.timeout_s or model.max_retries, or check the server's load"
            ) from None
        except openai.APIConnectionError as e:
            budget.charge(budget.left)
            raise LLMError(
                f"{self.config.base_url}: connection failed {budget.sent} time(s) "
                f"({redact(str(e.__cause__ or e), self._secrets)}). Is the server running at "
                "model.base_url?"
            ) from None
        except openai.APIError as e:
            budget.charge(0)
            raise LLMError(
                f"{self.config.base_url}: request failed: {redact(str(e), self._secrets)}"
            ) from None
        budget.charge(_retries_taken(response.request))
        return response.content

    def _completion(
        self, messages: Sequence[Message], parsed: ParsedReply, *, latency_s: float, retries: int
    ) -> Completion:
        local_prompt = local_completion = None
        if self.counter is not None:
            local_prompt = self.counter.count_prompt(messages, enable_thinking=self._thinking)
            local_completion = self.counter.count_text(parsed.text)
            if parsed.reasoning:
                local_completion += self.counter.count_text(parsed.reasoning)
        usage = parsed.usage
        source: UsageSource = "server"
        if usage is None and local_prompt is not None and local_completion is not None:
            usage = Usage(prompt_tokens=local_prompt, completion_tokens=local_completion)
            source = "local"
        elif usage is None:
            usage, source = Usage(), "none"
        return Completion(
            text=parsed.text,
            usage=usage,
            model=parsed.model or self.config.model,
            usage_source=source,
            reasoning=parsed.reasoning,
            local_prompt_tokens=local_prompt,
            local_completion_tokens=local_completion,
            token_counter=self.counter.name if self.counter is not None else None,
            latency_s=latency_s,
            retries=retries,
            finish_reason=parsed.finish_reason,
        )


class _Budget:
    """The requests one call may still send: ``max_retries + 1`` in all, over every layer.

    >>> budget = _Budget(2)
    >>> budget.start(); budget.charge(1)  # the SDK retried once
    >>> budget.start(); budget.charge(0)  # a retry of ours (a malformed body)
    >>> budget.sent, budget.left
    (3, 0)
    """

    def __init__(self, max_retries: int) -> None:
        self.left = max_retries
        """Retries still allowed."""
        self.sent = 0
        """Requests sent so far."""

    def start(self, *, free: bool = False) -> None:
        """Before a request: every request after the first is a retry and takes one.

        ``free``: the request without ``response_format`` after a refusal of JSON mode, which
        is counted but takes no retry.
        """
        if self.sent and not free:
            self.left -= 1

    def charge(self, retries_taken: int) -> None:
        """After a request: count it and the ``retries_taken`` the SDK made for it."""
        taken = min(max(retries_taken, 0), self.left)
        self.sent += 1 + taken
        self.left -= taken


def _retries_taken(request: Any) -> int:
    """The SDK's retry count for the request it sent last (its ``x-stainless-retry-count``)."""
    try:
        return int(request.headers.get("x-stainless-retry-count", 0))
    except (TypeError, ValueError):
        return 0


@contextlib.contextmanager
def _failure_facts(budget: _Budget) -> Iterator[None]:
    """On an :class:`LLMError` raised inside, note its HTTP status, retries and the time spent."""
    started = time.perf_counter()
    try:
        yield
    except LLMError as e:
        e.latency_s = time.perf_counter() - started
        e.retries = max(budget.sent - 1, 0)
        raise


def _status_message(config: ModelConfig, status: int, body: str, sent: int) -> str:
    retried = status in _RETRIED_STATUSES or status >= 500
    attempts = (
        f"after {sent} attempt(s) (model.max_retries={config.max_retries})"
        if retried
        else "(not retried: a retry cannot fix it)"
    )
    hint = _HINTS.get(status)
    if status == 400 and "context" in body.lower():
        hint = _CONTEXT_HINT
    if hint is None:
        hint = (
            "the server failed; check its log, or raise model.max_retries"
            if status >= 500
            else "check the request settings in the model config"
        )
    hint = hint.replace("{base_url}", str(config.base_url))
    return (
        f"{config.base_url}: HTTP {status} {attempts} for model {config.model!r}; body "
        f"{excerpt(body.encode())!r}. Fix: {hint}"
    )


def _counter_for(config: ModelConfig) -> TokenCounter | None:
    return None if config.tokenizer == "none" else get_counter(config.tokenizer)


def _build_client(config: ModelConfig, api_key: str) -> openai.OpenAI:
    import openai

    http_client = None
    if config.max_concurrency > 100:  # the SDK keeps 100 idle connections by default
        import httpx2

        http_client = openai.DefaultHttpxClient(
            limits=httpx2.Limits(
                max_connections=max(1000, config.max_concurrency),
                max_keepalive_connections=config.max_concurrency,
            )
        )
    return openai.OpenAI(
        base_url=config.base_url,
        api_key=api_key,
        max_retries=config.max_retries,
        timeout=openai.Timeout(config.timeout_s, connect=config.connect_timeout_s),
        http_client=http_client,
    )
