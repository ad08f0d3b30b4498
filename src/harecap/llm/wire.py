"""The OpenAI chat format on the wire: the request body a model sends and the reply it reads.

Pure functions of a :class:`~harecap.llm.config.ModelConfig` and bytes; the client
(:mod:`harecap.llm.openai_compat`) sends and retries.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from harecap.core import Message, Usage
from harecap.llm.config import (
    ModelConfig,
)
from harecap.llm.secrets import redact_exact


@dataclass(frozen=True, slots=True, kw_only=True)
class ParsedReply:
    """The parts of a ``chat.completion`` body harecap keeps."""

    text: str
    reasoning: str | None
    usage: Usage | None
    """``None`` when the server sent no usable ``usage``."""
    model: str | None
    finish_reason: str | None
    simulated: bool = False
    """The body says it comes from harecap's simulated LLM (:data:`SIMULATED_FIELD`)."""


SIMULATED_FIELD = "harecap_simulated"
"""The field by which a server says its replies come from harecap's simulated LLM (in each
``/v1/models`` entry and each chat reply; ``harecap serve --sim`` sets it)."""


class MalformedReply(ValueError):
    """A 200 answer whose body is not a chat completion; the message says what is wrong."""


def request_identity(config: ModelConfig) -> dict[str, Any]:
    """The request-shaping settings of ``config``: the parts of a cache key besides messages."""
    return {
        "kind": config.kind,
        "base_url": config.base_url,
        "model": config.model,
        "temperature": config.temperature,
        "top_p": config.top_p,
        "max_tokens": config.max_tokens,
        "seed": config.seed,
        "extra_body": config.extra_body,
        "json_mode": config.json_mode,
    }


def request_body(config: ModelConfig, messages: Sequence[Message]) -> dict[str, Any]:
    """The JSON body of a chat request (pure); ``extra_body`` is merged last, as the SDK does.

    >>> cfg = ModelConfig(model="m", temperature=0.0, json_mode=True, max_tokens=None,
    ...                   extra_body={"chat_template_kwargs": {"enable_thinking": False}})
    >>> request_body(cfg, [Message("user", "hi")])  # doctest: +NORMALIZE_WHITESPACE
    {'model': 'm', 'messages': [{'role': 'user', 'content': 'hi'}], 'temperature': 0.0,
     'response_format': {'type': 'json_object'},
     'chat_template_kwargs': {'enable_thinking': False}}
    """
    body: dict[str, Any] = {
        "model": config.model,
        "messages": [{"role": m.role, "content": m.content} for m in messages],
    }
    optional = {
        "temperature": config.temperature,
        "top_p": config.top_p,
        "max_tokens": config.max_tokens,
        "seed": config.seed,
    }
    body.update({k: v for k, v in optional.items() if v is not None})
    if config.json_mode:
        body["response_format"] = {"type": "json_object"}
    body.update(config.extra_body)
    return body


def parse_reply(raw: bytes) -> ParsedReply:
    """Read a ``chat.completion`` body (pure).

    Reasoning comes from ``message.reasoning`` (vLLM) or ``message.reasoning_content`` (SGLang,
    llama.cpp, older vLLM); usage incl. ``prompt_tokens_details.cached_tokens`` and
    ``completion_tokens_details.reasoning_tokens``.

    Raises:
        MalformedReply: Not JSON, or no ``choices[0].message``.

    >>> body = {"model": "m", "choices": [{"message": {"content": "ok", "reasoning": "hm"},
    ...         "finish_reason": "stop"}], "usage": {"prompt_tokens": 9, "completion_tokens": 2,
    ...         "prompt_tokens_details": {"cached_tokens": 8}}}
    >>> reply = parse_reply(json.dumps(body).encode())
    >>> reply.text, reply.reasoning, reply.usage.prompt_tokens, reply.usage.cached_tokens
    ('ok', 'hm', 9, 8)
    """
    try:
        body = json.loads(raw)
    except ValueError as e:
        raise MalformedReply(f"invalid JSON: {e}") from e
    choices = body.get("choices") if isinstance(body, dict) else None
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
        raise MalformedReply("no choices")
    message = choices[0].get("message")
    if not isinstance(message, dict):
        raise MalformedReply("choices[0] has no message")
    reasoning = next(
        (v for k in ("reasoning", "reasoning_content") if isinstance(v := message.get(k), str)),
        None,
    )
    model = body.get("model")
    finish = choices[0].get("finish_reason")
    return ParsedReply(
        text=_text(message.get("content")),
        reasoning=reasoning,
        usage=_usage(body.get("usage")),
        model=model if isinstance(model, str) else None,
        finish_reason=finish if isinstance(finish, str) else None,
        simulated=body.get(SIMULATED_FIELD) is True,
    )


def without_secrets(parsed: ParsedReply, secrets: Sequence[str]) -> ParsedReply:
    """``parsed`` with the API key removed from its text, should a server echo it there."""
    if not any(secret in parsed.text or secret in (parsed.reasoning or "") for secret in secrets):
        return parsed
    return replace(
        parsed,
        text=redact_exact(parsed.text, secrets),
        reasoning=None if parsed.reasoning is None else redact_exact(parsed.reasoning, secrets),
    )


def _text(content: Any) -> str:
    if isinstance(content, str):
        return content
    if isinstance(content, list):  # content parts
        return "".join(p["text"] for p in content if isinstance(p, dict) and "text" in p)
    return ""


def _usage(raw: Any) -> Usage | None:
    if not isinstance(raw, dict):
        return None
    prompt, completion = raw.get("prompt_tokens"), raw.get("completion_tokens")
    if not isinstance(prompt, int) or not isinstance(completion, int):
        return None
    return Usage(
        prompt_tokens=prompt,
        completion_tokens=completion,
        cached_tokens=_detail(raw, "prompt_tokens_details", "cached_tokens"),
        reasoning_tokens=_detail(raw, "completion_tokens_details", "reasoning_tokens"),
    )


def _detail(usage: Mapping[str, Any], group: str, key: str) -> int | None:
    details = usage.get(group)
    value = details.get(key) if isinstance(details, dict) else None
    return value if isinstance(value, int) else None


def excerpt(raw: bytes, limit: int = 300) -> str:
    """The start of a reply body as text, for an error message."""
    text = raw.decode("utf-8", errors="replace")
    return text if len(text) <= limit else text[:limit] + "..."
