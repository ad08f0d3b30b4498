"""Before a run and during it: is the model server there, and has it gone away?

:func:`check_server` asks an OpenAI-compatible server for its models and sends one tiny chat
request, so that nothing listening, a refused key, an unknown model or a rejected request
setting stops the run with one line before the first episode, instead of recording every
episode as an error. :class:`ErrorStreak` watches finished episodes and says when so many in a
row failed with the same server error that the run should stop.
"""

from __future__ import annotations

import json
import logging
import re
import urllib.error
import urllib.request
from typing import Any

from harecap.core import Message
from harecap.errors import ConfigError
from harecap.llm.config import ModelConfig, key_secrets, resolve_api_key
from harecap.llm.secrets import redact
from harecap.llm.wire import request_body
from harecap.runs.results import EpisodeResult

_log = logging.getLogger(__name__)

STOP_AFTER = 5
"""Episodes in a row that fail with the same server error before a run stops."""

_PROBE = [Message("user", "Reply with the word OK.")]
_LIST_TIMEOUT_S = 10.0


class ServerCheckError(ConfigError):
    """The model server cannot serve the run; the message names what failed, the URL, the fix."""


def check_server(config: ModelConfig) -> None:
    """List the server's models, then send one chat request of at most one token.

    Passes with a warning when the server is only overloaded (429, 5xx, a timeout): the run's
    own retries handle that. With ``model.cache`` on, the replies may all come from the cache
    (a rerun sends no request), so only the model list is read and a failure is a warning.

    Raises:
        ServerCheckError: Nothing answers at ``base_url``, the key is refused, the model is not
            served, or the server rejects the run's request settings.
    """
    if config.cache:
        try:
            _check_models(config)
        except ServerCheckError as e:
            _log.warning("%s; going on, since model.cache may hold every reply", e)
        return
    url, key, listed = _check_models(config)
    probe = request_body(config.model_copy(update={"max_tokens": 1}), _PROBE)
    probe.pop("response_format", None)  # the client falls back when a server refuses JSON mode
    status, text = _request(
        f"{url}/chat/completions", key, probe, timeout_s=config.timeout_s, config=config
    )
    if status == 200:
        if listed and config.model not in listed:
            _log.warning(
                "%s does not list the model %r (it lists %s) but answered it",
                url, config.model, ", ".join(listed),
            )  # fmt: skip
        return
    if status in (401, 403):
        raise _refused_key(url, status, config)
    if status == 404 or (listed and config.model not in listed and status in (400, 422)):
        if listed and config.model not in listed:
            raise ServerCheckError(
                f"{url} does not serve the model {config.model!r} (HTTP {status}); it serves "
                f"{', '.join(map(repr, listed))}: fix --model (model.model)"
            )
        raise ServerCheckError(
            f"{url}/chat/completions answered HTTP 404 for model {config.model!r}: check that "
            "--base-url ends with the API prefix (usually /v1) and that --model is served"
        )
    if status in (429, 408) or status >= 500:
        _log.warning("%s answered HTTP %d to a test request; starting anyway", url, status)
        return
    body = _excerpt(redact(text, key_secrets(key)))
    raise ServerCheckError(
        f"{url} rejected a one-token test request for model {config.model!r} (HTTP {status}: "
        f"{body}); check model.extra_body, model.json_mode and the other request "
        "settings of the config"
    )


def _check_models(config: ModelConfig) -> tuple[str, str, list[str]]:
    """The URL, the key and the models the server lists; a refused key raises."""
    url = str(config.base_url).rstrip("/")
    key = resolve_api_key(config)
    status, listed = _models(url, key, config)
    if status in (401, 403):
        raise _refused_key(url, status, config)
    return url, key, listed


def _refused_key(url: str, status: int, config: ModelConfig) -> ServerCheckError:
    return ServerCheckError(
        f"{url} refused the API key (HTTP {status}); export the right key in the environment "
        f"variable {config.api_key_env} (or name another one in model.api_key_env)"
    )


def _models(url: str, key: str, config: ModelConfig) -> tuple[int, list[str]]:
    """The status of ``GET /models`` and the model ids it lists."""
    status, text = _request(f"{url}/models", key, None, timeout_s=_LIST_TIMEOUT_S, config=config)
    if status != 200:
        return status, []
    try:
        data = json.loads(text)
        return status, [str(m["id"]) for m in data["data"] if isinstance(m, dict) and "id" in m]
    except (ValueError, KeyError, TypeError):
        return status, []


def _request(
    url: str, key: str, body: dict[str, Any] | None, *, timeout_s: float, config: ModelConfig
) -> tuple[int, str]:
    """One HTTP request; returns the status and body, or raises when nothing answers."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url, data=data, method="GET" if body is None else "POST")
    request.add_header("Authorization", f"Bearer {key}")
    request.add_header("Content-Type", "application/json")
    try:
        with urllib.request.urlopen(request, timeout=timeout_s) as response:
            return int(response.status), response.read().decode("utf-8", "replace")
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode("utf-8", "replace")
    except TimeoutError:
        return 408, ""
    except (urllib.error.URLError, OSError) as e:
        reason = getattr(e, "reason", e)
        raise ServerCheckError(
            f"cannot reach the model server at {config.base_url} ({reason}); start the server, "
            "or fix --base-url (model.base_url)"
        ) from None


def _excerpt(text: str, limit: int = 160) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


_NUMBERS = re.compile(r"\d+")


class ErrorStreak:
    """Counts finished episodes that failed in a row with the same server error.

    >>> streak = ErrorStreak(stop_after=2)
    >>> row = EpisodeResult(task_id="t", status="error", termination="error",
    ...                     error="LLMError: http://h/v1: connection failed 3 time(s)")
    >>> streak.add(row) is None, streak.add(row) is not None
    (True, True)
    """

    def __init__(self, stop_after: int = STOP_AFTER) -> None:
        self.stop_after = stop_after
        self._key: str | None = None
        self._count = 0
        self.last_error = ""

    def add(self, result: EpisodeResult) -> str | None:
        """Count ``result``; return the shared error once ``stop_after`` in a row share it."""
        key = _server_error_key(result)
        if key is None:
            self._key, self._count = None, 0
            return None
        if key == self._key:
            self._count += 1
        else:
            self._key, self._count = key, 1
        self.last_error = result.error or ""
        return self.last_error if self._count >= self.stop_after else None


def _server_error_key(result: EpisodeResult) -> str | None:
    """What identifies the server error of an errored episode (numbers left out), or ``None``."""
    if result.status != "error" or not (result.error or "").startswith("LLMError:"):
        return None
    return _NUMBERS.sub("#", result.error or "")[:120]
