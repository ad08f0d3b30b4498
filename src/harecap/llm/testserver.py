"""A real OpenAI-compatible HTTP server on 127.0.0.1 for tests, demos and benchmarks.

It answers ``POST /v1/chat/completions`` either from a *script* (a list of :class:`Step`, one per
request, in order) or from a *responder*, a function from the request to a
:class:`~harecap.core.Completion`. It also answers ``GET /v1/models``, records every request,
and reports counts and handling times at ``GET /harecap/stats``.

A script can play every failure a client must survive: status codes (429/500 with
``Retry-After``), delays (to trigger client timeouts), dropped connections, malformed bodies,
replies without ``usage``; and usage numbers either fixed or counted with an offline tokenizer.

Two server limits can be played on top of either source of replies: ``reject_fields`` refuses
requests carrying given body fields with a 400 (a server without JSON mode rejects
``response_format``), and ``context_size`` refuses prompts longer than that many tokens with
llama.cpp's context-size error (a 400), and publishes the size as ``max_model_len`` in
``GET /v1/models``, as vLLM does (unless ``publish_context=False``).

>>> from harecap.llm.testserver import OpenAICompatServer, Step
>>> import json, urllib.request
>>> with OpenAICompatServer([Step(content="hello", prompt_tokens=7)]) as server:
...     body = json.dumps({"model": "m", "messages": [{"role": "user", "content": "hi"}]})
...     request = urllib.request.Request(server.base_url + "/chat/completions", body.encode(),
...                                      {"Content-Type": "application/json"})
...     reply = json.load(urllib.request.urlopen(request))
>>> reply["choices"][0]["message"]["content"], reply["usage"]["prompt_tokens"]
('hello', 7)
>>> server.requests[0].body["messages"]
[{'role': 'user', 'content': 'hi'}]

**Serving a simulated model.** Pass ``responder=fn`` instead of a script, where
``fn(messages, body) -> Completion`` gets the request's messages (as :class:`Message`) and its
whole JSON body (``model``, ``temperature``, ``extra_body`` fields, ...). The completion's text,
reasoning, usage (omitted when ``usage_source == "none"``), model and finish reason become the
response. ``harecap serve`` builds its server through :func:`harecap.cli.serve.run_server`, so a
responder-backed command (``--sim``) only has to construct the responder.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from types import TracebackType
from typing import Any, Literal, cast

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from harecap.core import Completion, Message, Role, Usage
from harecap.errors import ConfigError
from harecap.llm.chat_template import Family
from harecap.llm.openai_compat import SIMULATED_FIELD
from harecap.llm.tokens import get_counter

Responder = Callable[[list[Message], dict[str, Any]], Completion]
"""``responder(messages, body) -> Completion``: answers one chat request."""

ReasoningField = Literal["reasoning", "reasoning_content"]
"""Where the reasoning text goes in the reply message (vLLM: ``reasoning``; SGLang and
llama.cpp: ``reasoning_content``)."""

STATS_PATH = "/harecap/stats"
"""``GET`` this path (on the server root, not under ``/v1``) for :meth:`OpenAICompatServer.stats`,
e.g. from another process when the server runs under ``harecap serve``."""

_log = logging.getLogger(__name__)
_POLL_S = 0.02
MAX_BODY_BYTES = 64 * 2**20
"""The largest request body read; a longer ``Content-Length`` is answered with a 413."""
"""How often the serving loop checks for shutdown (``close()`` waits at most this long)."""
_ROLES: frozenset[str] = frozenset({"system", "user", "assistant"})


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


@dataclass(frozen=True, slots=True, kw_only=True)
class RecordedRequest:
    """One request the server received."""

    method: str
    path: str
    headers: Mapping[str, str]
    """Request headers, names lower-cased."""
    body: dict[str, Any]
    """The parsed JSON body (empty for GET or an unparsable body)."""
    index: int
    """Position among all chat requests (0-based), i.e. which script step answered it."""


class OpenAICompatServer:
    """An OpenAI-compatible server on a real socket; use it as a context manager.

    Args:
        script: Steps answering chat requests in order (exclusive with ``responder``).
        responder: A function answering every chat request (see the module docstring).
        host: Interface to bind; keep the default outside tests.
        port: TCP port; 0 picks a free one (read it from ``base_url``).
        model: Model name for ``/v1/models`` and replies.
        repeat_last: Answer requests past the script's end with its last step.
        simulated: The replies come from harecap's simulated LLM: ``/v1/models`` and every
            chat reply carry ``"harecap_simulated": true``, so clients record them as
            simulated (:data:`SIMULATED_FIELD`).
        reject_fields: Body fields answered with a 400 (the request is recorded, not answered).
        context_size: Refuse prompts of more tokens than this with a context-length 400.
        context_counter: The tokenizer counting prompts against ``context_size``.
        publish_context: List ``context_size`` as ``max_model_len`` in ``GET /v1/models``.
        known_models: When given, ``/v1/models`` lists these and a chat request for any other
            model gets 404, as vLLM answers an unknown model.
        keep_requests: Keep only the last this many requests (and handling times) in memory;
            ``None`` keeps all (tests read them). A long-lived server (``harecap serve``)
            passes a bound; :attr:`chat_count` still counts every chat request.
    """

    __test__ = False  # not a pytest test class

    def __init__(
        self,
        script: Sequence[Step] | None = None,
        *,
        responder: Responder | None = None,
        host: str = "127.0.0.1",
        port: int = 0,
        model: str = "scripted-model",
        repeat_last: bool = False,
        simulated: bool = False,
        reject_fields: Sequence[str] = (),
        context_size: int | None = None,
        context_counter: Family = "qwen3.5",
        publish_context: bool = True,
        known_models: Sequence[str] | None = None,
        keep_requests: int | None = None,
    ) -> None:
        if (script is None) == (responder is None):
            raise ConfigError("OpenAICompatServer needs exactly one of script= or responder=")
        self.script: tuple[Step, ...] = tuple(script or ())
        self.responder = responder
        self.model = model
        self.repeat_last = repeat_last
        self.simulated = simulated
        self.reject_fields = tuple(reject_fields)
        self.context_size = context_size
        self.context_counter: Family = context_counter
        self.publish_context = publish_context
        self.known_models = tuple(known_models) if known_models is not None else None
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._requests: deque[RecordedRequest] = deque(maxlen=keep_requests)
        self._handle_s: deque[float] = deque(maxlen=keep_requests)
        self._chat_count = 0
        self._in_flight = 0
        self._max_in_flight = 0
        self._httpd = _Httpd((host, port), _Handler, app=self)
        self._thread: threading.Thread | None = None

    @property
    def base_url(self) -> str:
        """``http://HOST:PORT/v1``: what a client's ``base_url`` should be."""
        host, port = self._httpd.server_address[:2]
        return f"http://{host!s}:{port}/v1"

    @property
    def requests(self) -> tuple[RecordedRequest, ...]:
        """Every request received so far, in arrival order."""
        with self._lock:
            return tuple(self._requests)

    @property
    def chat_requests(self) -> tuple[RecordedRequest, ...]:
        """The ``POST .../chat/completions`` requests received so far."""
        return tuple(r for r in self.requests if r.path.endswith("/chat/completions"))

    @property
    def chat_count(self) -> int:
        """How many chat requests arrived, kept in :attr:`requests` or not."""
        with self._lock:
            return self._chat_count

    @property
    def max_in_flight(self) -> int:
        """The most chat requests that were being handled at the same time."""
        with self._lock:
            return self._max_in_flight

    @property
    def handle_times_s(self) -> tuple[float, ...]:
        """Seconds spent on each chat request from its request line to the reply (with delays)."""
        with self._lock:
            return tuple(self._handle_s)

    def stats(self) -> dict[str, Any]:
        """What ``GET /harecap/stats`` returns: request count, peak concurrency, handling times."""
        with self._lock:
            return {
                "chat_requests": self._chat_count,
                "max_in_flight": self._max_in_flight,
                "handle_times_s": list(self._handle_s),
            }

    def start(self) -> OpenAICompatServer:
        """Serve in a background thread; returns ``self``."""
        if self._thread is None:
            self._thread = threading.Thread(
                target=self._httpd.serve_forever,
                kwargs={"poll_interval": _POLL_S},
                name="harecap-testserver",
                daemon=True,
            )
            self._thread.start()
        return self

    def serve_forever(self) -> None:
        """Serve in the calling thread until :meth:`close` is called from another one."""
        self._httpd.serve_forever(poll_interval=_POLL_S)

    def close(self) -> None:
        """Stop serving, wake delayed handlers and release the port."""
        self._closing.set()
        if self._thread is not None:
            self._httpd.shutdown()
            self._thread.join()
            self._thread = None
        self._httpd.server_close()

    def __enter__(self) -> OpenAICompatServer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- called by the handler -------------------------------------------------------------

    def _record(
        self,
        method: str,
        path: str,
        headers: Mapping[str, str],
        body: dict[str, Any],
        *,
        chat: bool,
    ) -> RecordedRequest:
        with self._lock:
            index = self._chat_count
            if chat:
                self._chat_count += 1
                self._in_flight += 1
                self._max_in_flight = max(self._max_in_flight, self._in_flight)
            request = RecordedRequest(
                method=method, path=path, headers=dict(headers), body=body, index=index
            )
            self._requests.append(request)
        return request

    def _done(self, handle_s: float) -> None:
        with self._lock:
            self._in_flight -= 1
            self._handle_s.append(handle_s)

    def _step(self, index: int) -> Step | None:
        if index < len(self.script):
            return self.script[index]
        if self.repeat_last and self.script:
            return self.script[-1]
        return None

    def _wait(self, seconds: float) -> None:
        if seconds > 0:
            self._closing.wait(seconds)


class _Httpd(ThreadingHTTPServer):
    daemon_threads = True
    request_queue_size = 256  # socketserver's default backlog of 5 resets bursts of connections

    def __init__(
        self,
        address: tuple[str, int],
        handler: type[BaseHTTPRequestHandler],
        *,
        app: OpenAICompatServer,
    ) -> None:
        self.app = app
        super().__init__(address, handler)

    def handle_error(self, request: Any, client_address: Any) -> None:
        """Log a failing handler (e.g. a responder that raised); the client sees a drop."""
        _log.exception("test server: request from %s failed", client_address)


@dataclass(frozen=True, slots=True)
class _Reply:
    status: int
    body: bytes
    headers: Mapping[str, str]


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = "harecap-testserver"
    disable_nagle_algorithm = True  # else a small reply can wait ~40 ms for a delayed ACK
    _started = 0.0

    def parse_request(self) -> bool:
        """Parse the headers, noting when the request line arrived (for ``handle_times_s``)."""
        self._started = time.perf_counter()
        return super().parse_request()

    def log_message(self, format: str, *args: Any) -> None:  # stdlib's name
        """Silence the default per-request log on stderr."""

    @property
    def app(self) -> OpenAICompatServer:
        return cast(_Httpd, self.server).app

    def do_GET(self) -> None:
        if self.path.rstrip("/") == STATS_PATH:  # not recorded: it reads the records
            self._send(_json_reply(200, self.app.stats()))
            return
        self.app._record("GET", self.path, _lower(self.headers.items()), {}, chat=False)
        if self.path.rstrip("/").endswith("/models"):
            cards: list[dict[str, Any]] = [
                {"id": name, "object": "model", "created": 0, "owned_by": "harecap"}
                for name in self.app.known_models or (self.app.model,)
            ]  # fmt: skip
            for card in cards:
                if self.app.simulated:
                    card[SIMULATED_FIELD] = True
                if self.app.context_size is not None and self.app.publish_context:
                    card["max_model_len"] = self.app.context_size
            self._send(_json_reply(200, {"object": "list", "data": cards}))
        else:
            self._send(_error(404, f"no route GET {self.path}", "not_found_error"))

    def do_POST(self) -> None:
        started = self._started or time.perf_counter()
        try:
            length = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            length = -1
        if not 0 <= length <= MAX_BODY_BYTES:
            self.close_connection = True
            self._send(_error(
                413 if length > 0 else 400,
                f"Content-Length must be a number of bytes up to {MAX_BODY_BYTES}",
                "invalid_request_error",
            ))  # fmt: skip
            return
        raw = self.rfile.read(length)
        body = _parse_body(raw)
        chat = self.path.rstrip("/").endswith("/chat/completions")
        request = self.app._record(
            "POST",
            self.path,
            _lower(self.headers.items()),
            body if body is not None else {},
            chat=chat,
        )
        if not chat:
            self._send(_error(404, f"no route POST {self.path}", "not_found_error"))
            return
        try:
            reply = self._answer(request, body)
            if reply is None:
                self.close_connection = True  # drop: no response at all
            else:
                self._send(reply)
        finally:
            self.app._done(time.perf_counter() - started)

    def _answer(self, request: RecordedRequest, body: dict[str, Any] | None) -> _Reply | None:
        if body is None:
            return _error(400, "request body is not a JSON object", "invalid_request_error")
        messages = _messages(body)
        if isinstance(messages, str):
            return _error(400, messages, "invalid_request_error")
        if body.get("stream"):
            return _error(
                400, "the test server does not stream; send stream=false", "invalid_request_error"
            )
        known = self.app.known_models
        if known is not None and body.get("model") not in known:
            return _error(404, f"The model `{body.get('model')}` does not exist.", "NotFoundError")
        refusal = self._refusal(messages, body)
        if refusal is not None:
            return refusal
        if self.app.responder is not None:
            try:
                completion = self.app.responder(messages, body)
            except Exception as e:  # the reason goes to the client and the log, not a drop
                _log.exception("the responder failed on chat request %d", request.index)
                reason = " ".join(f"{type(e).__name__}: {e}".split())[:2000]
                return _error(500, f"the reply could not be made: {reason}", "server_error")
            reply = completion_body(completion, index=request.index)
            if self.app.simulated:
                reply[SIMULATED_FIELD] = True
            return _json_reply(200, reply)
        step = self.app._step(request.index)
        if step is None:
            return _error(
                400,
                f"test server script exhausted after {len(self.app.script)} replies",
                "invalid_request_error",
            )
        self.app._wait(step.delay_s - (time.perf_counter() - self._started))  # from arrival
        return _scripted_reply(
            step, messages, body, index=request.index, model=self.app.model,
            echo=request.headers if step.echo_headers else None,
        )  # fmt: skip

    def _refusal(self, messages: list[Message], body: dict[str, Any]) -> _Reply | None:
        """The 400 a server with the configured limits answers, if any."""
        app = self.app
        rejected = [name for name in app.reject_fields if name in body]
        if rejected:
            return _error(
                400, f"unsupported request field(s): {', '.join(rejected)}", "invalid_request_error"
            )
        if app.context_size is None:
            return None
        kwargs = body.get("chat_template_kwargs")
        thinking = kwargs.get("enable_thinking") if isinstance(kwargs, dict) else None
        counter = get_counter(app.context_counter)
        tokens = counter.count_prompt(
            messages, enable_thinking=thinking if isinstance(thinking, bool) else None
        )
        if tokens <= app.context_size:
            return None
        return _error(
            400,
            f"the request ({tokens} tokens) exceeds the available context size "
            f"({app.context_size} tokens), try increasing it",
            "exceed_context_size_error",
        )

    def _send(self, reply: _Reply) -> None:
        try:
            self.send_response(reply.status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(reply.body)))
            for name, value in reply.headers.items():
                self.send_header(name, value)
            self.end_headers()
            self.wfile.write(reply.body)
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True  # the client gave up (e.g. its timeout fired)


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


def _scripted_reply(
    step: Step,
    messages: list[Message],
    body: dict[str, Any],
    *,
    index: int,
    model: str,
    echo: Mapping[str, str] | None = None,
) -> _Reply | None:
    if step.fault == "drop":
        return None
    headers = dict(step.headers)
    echoed = "".join(f"\n{name}: {value}" for name, value in (echo or {}).items())
    if step.status != 200:
        if step.retry_after_s is not None:
            headers["Retry-After"] = f"{step.retry_after_s:g}"
        message = step.error if step.error is not None else f"scripted error {step.status}"
        return _error(step.status, message + echoed, "server_error", headers)
    if step.fault == "malformed":
        return _Reply(200, b'{"id": "chatcmpl-broken", "choices": [{"index": 0, "mess', headers)
    if step.fault == "no_choices":
        return _Reply(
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
    return _Reply(200, json.dumps(reply).encode(), headers)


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


def _error(
    status: int, message: str, kind: str, headers: Mapping[str, str] | None = None
) -> _Reply:
    body = {"error": {"message": message, "type": kind, "code": status}}
    return _Reply(status, json.dumps(body).encode(), dict(headers or {}))


def _json_reply(status: int, obj: Mapping[str, Any]) -> _Reply:
    return _Reply(status, json.dumps(obj).encode(), {})


def _parse_body(raw: bytes) -> dict[str, Any] | None:
    try:
        body = json.loads(raw or b"{}")
    except ValueError:
        return None
    return body if isinstance(body, dict) else None


def _messages(body: Mapping[str, Any]) -> list[Message] | str:
    """The request's messages, or an error text saying what is wrong with them."""
    raw = body.get("messages")
    if not isinstance(raw, list) or not raw:
        return "messages must be a non-empty list"
    messages: list[Message] = []
    for i, item in enumerate(raw):
        if not isinstance(item, dict) or item.get("role") not in _ROLES:
            return f"messages[{i}] needs a role among {sorted(_ROLES)}"
        content = item.get("content")
        if isinstance(content, list):  # content parts: keep the text ones
            content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
        if not isinstance(content, str):
            return f"messages[{i}].content must be a string"
        messages.append(Message(cast(Role, item["role"]), content))
    return messages


def _lower(items: Any) -> dict[str, str]:
    return {str(k).lower(): str(v) for k, v in items}
