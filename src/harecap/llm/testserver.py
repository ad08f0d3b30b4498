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
from typing import Any, cast

from harecap.core import Closing, Completion, Message, Role
from harecap.errors import ConfigError
from harecap.llm.chat_template import Family
from harecap.llm.server_replies import ReasoningField as ReasoningField
from harecap.llm.server_replies import (
    Reply,
    error_reply,
    json_reply,
    scripted_reply,
)
from harecap.llm.server_replies import ServerScript as ServerScript
from harecap.llm.server_replies import Step as Step
from harecap.llm.server_replies import completion_body as completion_body
from harecap.llm.server_replies import load_script as load_script
from harecap.llm.tokens import get_counter
from harecap.llm.wire import SIMULATED_FIELD

Responder = Callable[[list[Message], dict[str, Any]], Completion]
"""``responder(messages, body) -> Completion``: answers one chat request."""

STATS_PATH = "/harecap/stats"
"""``GET`` this path (on the server root, not under ``/v1``) for :meth:`OpenAICompatServer.stats`,
e.g. from another process when the server runs under ``harecap serve``."""

_log = logging.getLogger(__name__)
_POLL_S = 0.02
MAX_BODY_BYTES = 64 * 2**20
"""The largest request body read; a longer ``Content-Length`` is answered with a 413."""
"""How often the serving loop checks for shutdown (``close()`` waits at most this long)."""
_ROLES: frozenset[str] = frozenset({"system", "user", "assistant"})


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


class OpenAICompatServer(Closing):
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

    def handleerror_reply(self, request: Any, client_address: Any) -> None:
        """Log a failing handler (e.g. a responder that raised); the client sees a drop."""
        _log.exception("test server: request from %s failed", client_address)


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
            self._send(json_reply(200, self.app.stats()))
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
            self._send(json_reply(200, {"object": "list", "data": cards}))
        else:
            self._send(error_reply(404, f"no route GET {self.path}", "not_found_error"))

    def do_POST(self) -> None:
        started = self._started or time.perf_counter()
        try:
            length = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            length = -1
        if not 0 <= length <= MAX_BODY_BYTES:
            self.close_connection = True
            self._send(error_reply(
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
            self._send(error_reply(404, f"no route POST {self.path}", "not_found_error"))
            return
        try:
            reply = self._answer(request, body)
            if reply is None:
                self.close_connection = True  # drop: no response at all
            else:
                self._send(reply)
        finally:
            self.app._done(time.perf_counter() - started)

    def _answer(self, request: RecordedRequest, body: dict[str, Any] | None) -> Reply | None:
        if body is None:
            return error_reply(400, "request body is not a JSON object", "invalid_request_error")
        messages = _messages(body)
        if isinstance(messages, str):
            return error_reply(400, messages, "invalid_request_error")
        if body.get("stream"):
            return error_reply(
                400, "the test server does not stream; send stream=false", "invalid_request_error"
            )
        known = self.app.known_models
        if known is not None and body.get("model") not in known:
            return error_reply(
                404, f"The model `{body.get('model')}` does not exist.", "NotFoundError"
            )
        refusal = self._refusal(messages, body)
        if refusal is not None:
            return refusal
        if self.app.responder is not None:
            try:
                completion = self.app.responder(messages, body)
            except Exception as e:  # the reason goes to the client and the log, not a drop
                _log.exception("the responder failed on chat request %d", request.index)
                reason = " ".join(f"{type(e).__name__}: {e}".split())[:2000]
                return error_reply(500, f"the reply could not be made: {reason}", "server_error")
            reply = completion_body(completion, index=request.index)
            if self.app.simulated:
                reply[SIMULATED_FIELD] = True
            return json_reply(200, reply)
        step = self.app._step(request.index)
        if step is None:
            return error_reply(
                400,
                f"test server script exhausted after {len(self.app.script)} replies",
                "invalid_request_error",
            )
        self.app._wait(step.delay_s - (time.perf_counter() - self._started))  # from arrival
        return scripted_reply(
            step, messages, body, index=request.index, model=self.app.model,
            echo=request.headers if step.echo_headers else None,
        )  # fmt: skip

    def _refusal(self, messages: list[Message], body: dict[str, Any]) -> Reply | None:
        """The 400 a server with the configured limits answers, if any."""
        app = self.app
        rejected = [name for name in app.reject_fields if name in body]
        if rejected:
            return error_reply(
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
        return error_reply(
            400,
            f"the request ({tokens} tokens) exceeds the available context size "
            f"({app.context_size} tokens), try increasing it",
            "exceed_context_size_error",
        )

    def _send(self, reply: Reply) -> None:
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
