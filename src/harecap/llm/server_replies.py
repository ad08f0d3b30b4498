"""What the test server answers: its script of replies (:class:`Step`) and the reply bodies.

A script can play every failure a client must survive: status codes (429/500 with
``Retry-After``), delays, dropped connections, malformed bodies, replies without ``usage``; and
usage numbers either fixed or counted with an offline tokenizer.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from harecap.core import Completion, Message, Usage
from harecap.errors import ConfigError
from harecap.llm.chat_template import Family
from harecap.llm.tokens import get_counter

ReasoningField = Literal["reasoning", "reasoning_content"]
"""Where the reasoning text goes in the reply message (vLLM: ``reasoning``; SGLang and
llama.cpp: ``reasoning_content``)."""


@dataclass(frozen=True, slots=True)
class Reply:
    """An HTTP reply: status, body bytes and headers."""

    status: int
    body: bytes
    headers: Mapping[str, str]


def json_reply(status: int, obj: Mapping[str, Any]) -> Reply:
    """A JSON reply with ``status``."""
    return Reply(status, json.dumps(obj).encode(), {})


def completion_body(
    completion: Completion, *, index: int = 0, reasoning_field: ReasoningField = "reasoning_content"
) -> dict[str, Any]:
    """The ``chat.completion`` JSON object that reports ``completion``.

    >>> from harecap.core import Usage
    >>> body = completion_body(Completion(text="ok", usage=Usage(prompt_tokens=3), model="m"))
    >>> body["choices"][0]["message"], body["usage"]["total_tokens"]
    ({'role': 'assistant', 'content': 'ok'}, 3)
    """
    message: dict[str, Any] = {"role": "assistant", "content": completion.text}
    if completion.reasoning is not None:
        message[reasoning_field] = completion.reasoning
    body: dict[str, Any] = {
        "id": f"chatcmpl-{index}",
        "object": "chat.completion",
        "created": int(time.time()),
        "model": completion.model,
        "choices": [
            {"index": 0, "message": message, "finish_reason": completion.finish_reason or "stop"}
        ],
    }
    if completion.usage_source != "none":
        u = completion.usage
        usage: dict[str, Any] = {
            "prompt_tokens": u.prompt_tokens,
            "completion_tokens": u.completion_tokens,
            "total_tokens": u.total_tokens,
        }
        if u.cached_tokens is not None:
            usage["prompt_tokens_details"] = {"cached_tokens": u.cached_tokens}
        if u.reasoning_tokens is not None:
            usage["completion_tokens_details"] = {"reasoning_tokens": u.reasoning_tokens}
        body["usage"] = usage
    return body


def scripted_reply(
    step: Step,
    messages: list[Message],
    body: dict[str, Any],
    *,
    index: int,
    model: str,
    echo: Mapping[str, str] | None = None,
) -> Reply | None:
    """The reply a script step plays (``None``: drop the connection)."""
    if step.fault == "drop":
        return None
    headers = dict(step.headers)
    echoed = "".join(f"\n{name}: {value}" for name, value in (echo or {}).items())
    if step.status != 200:
        if step.retry_after_s is not None:
            headers["Retry-After"] = f"{step.retry_after_s:g}"
        message = step.error if step.error is not None else f"scripted error {step.status}"
        return error_reply(step.status, message + echoed, "server_error", headers)
    if step.fault == "malformed":
        return Reply(200, b'{"id": "chatcmpl-broken", "choices": [{"index": 0, "mess', headers)
    if step.fault == "no_choices":
        return Reply(
            200, json.dumps({"id": f"chatcmpl-{index}", "object": "error"}).encode(), headers
        )
    usage = _scripted_usage(step, messages, body)
    completion = Completion(
        text=step.content + echoed,
        usage=usage,
        model=step.model or model,
        usage_source="server" if step.usage else "none",
        reasoning=step.reasoning,
        finish_reason=step.finish_reason,
    )
    reply = completion_body(completion, index=index, reasoning_field=step.reasoning_field)
    return Reply(200, json.dumps(reply).encode(), headers)


def _scripted_usage(step: Step, messages: list[Message], body: Mapping[str, Any]) -> Usage:
    prompt, completion = step.prompt_tokens, step.completion_tokens
    if step.count_with is not None:
        counter = get_counter(step.count_with)
        kwargs = body.get("chat_template_kwargs")
        thinking = kwargs.get("enable_thinking") if isinstance(kwargs, dict) else None
        if prompt is None:
            prompt = counter.count_prompt(
                messages, enable_thinking=thinking if isinstance(thinking, bool) else None
            )
        if completion is None:
            completion = counter.count_text(step.content) + counter.count_text(step.reasoning or "")
    return Usage(
        prompt_tokens=prompt or 0,
        completion_tokens=completion or 0,
        cached_tokens=step.cached_tokens,
        reasoning_tokens=step.reasoning_tokens,
    )


def error_reply(
    status: int, message: str, kind: str, headers: Mapping[str, str] | None = None
) -> Reply:
    """An OpenAI-style error reply: ``{"error": {"message", "type", "code"}}``."""
    body = {"error": {"message": message, "type": kind, "code": status}}
    return Reply(status, json.dumps(body).encode(), dict(headers or {}))


class Step(BaseModel):
    """What the server does for one request of a script."""

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)

    content: str = ""
    """The reply's content."""
    reasoning: str | None = None
    """Reasoning text, sent in ``reasoning_field`` of the message."""
    reasoning_field: ReasoningField = "reasoning_content"
    """The message field that carries ``reasoning``."""
    finish_reason: str = "stop"
    """The choice's ``finish_reason``."""
    prompt_tokens: int | None = None
    """Reported ``usage.prompt_tokens``; ``None``: counted with ``count_with`` (else 0)."""
    completion_tokens: int | None = None
    """Reported ``usage.completion_tokens``; ``None``: counted with ``count_with`` (content plus
    reasoning; else 0)."""
    cached_tokens: int | None = None
    """Reported ``usage.prompt_tokens_details.cached_tokens`` (omitted when ``None``)."""
    reasoning_tokens: int | None = None
    """Reported ``usage.completion_tokens_details.reasoning_tokens`` (omitted when ``None``)."""
    count_with: Family | None = None
    """Count unset usage numbers with this offline tokenizer on the received messages (honouring
    the request's ``chat_template_kwargs.enable_thinking``)."""
    usage: bool = True
    """Send a ``usage`` object at all (``False`` plays a server that reports none)."""
    status: int = Field(default=200, ge=100, le=599)
    """HTTP status; anything but 200 sends an OpenAI-style error body."""
    retry_after_s: float | None = None
    """``Retry-After`` header (seconds, fractions allowed) on an error status."""
    error: str | None = None
    """The error body's message on an error status (default ``scripted error <status>``), e.g.
    a server's own context-length refusal."""
    delay_s: float = Field(default=0.0, ge=0)
    """Answer this long after the request arrived (plays latency; triggers client timeouts)."""
    fault: Literal["drop", "malformed", "no_choices"] | None = None
    """``drop``: close the connection without answering; ``malformed``: a 200 whose body is not
    JSON; ``no_choices``: valid JSON without ``choices``."""
    model: str | None = None
    """Model name in the reply (default: the server's ``model``)."""
    headers: dict[str, str] = Field(default_factory=dict)
    """Extra response headers."""
    echo_headers: bool = False
    """Append the request's headers (``Name: value`` lines, ``Authorization`` included) to the
    error message, or to the reply's content on a 200: a server that echoes what it is sent."""


class ServerScript(BaseModel):
    """A script file for ``harecap serve --script``: steps plus server options.

    A file may also hold just the list of steps.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)

    steps: tuple[Step, ...] = Field(min_length=1)
    """One step per request, in order."""
    model: str = "scripted-model"
    """The model the server lists and answers with."""
    repeat_last: bool = False
    """Answer requests past the end with the last step (otherwise with a 400 error)."""
    reject_fields: tuple[str, ...] = ()
    """Request body fields answered with a 400, e.g. ``[response_format]``."""
    context_size: int | None = Field(default=None, ge=1)
    """Refuse prompts of more tokens than this (counted with ``context_counter``)."""
    context_counter: Family = "qwen3.5"
    """The tokenizer that counts prompts against ``context_size``."""
    publish_context: bool = True
    """List ``context_size`` as ``max_model_len`` in ``GET /v1/models``."""


def load_script(path: Path) -> ServerScript:
    """Read a JSON or YAML script file (a list of steps, or a :class:`ServerScript` mapping).

    Raises:
        ConfigError: The file is missing or invalid; the message names the file and the key.
    """
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise ConfigError(f"{path}: cannot read the server script: {e}") from e
    if isinstance(data, list):
        data = {"steps": data}
    try:
        return ServerScript.model_validate(data)
    except ValidationError as e:
        problems = "; ".join(
            f"{'.'.join(str(part) for part in error['loc'])}: {error['msg']}"
            for error in e.errors()
        )
        raise ConfigError(f"{path}: invalid server script: {problems}") from e
