"""``ModelConfig``: which chat model to use and how to talk to it (no secrets inside)."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Literal
from urllib.parse import urlsplit

from pydantic import BaseModel, ConfigDict, Field, field_validator

from harecap.errors import ConfigError
from harecap.llm.secrets import credential_params, looks_like_key, redact

ModelKind = Literal["openai", "scripted", "sim"]
"""``openai``: any OpenAI-compatible HTTP server; ``scripted``: fixed replies (tests, demos);
``sim``: the simulated LLM, which ``harecap.sim`` builds."""

TokenizerName = Literal["qwen3.5", "qwen3", "qwen2.5", "none"]
"""Offline tokenizers for local counts (see :mod:`harecap.llm.tokens`); ``none`` turns them off."""

LOCAL_HOSTS = frozenset({"127.0.0.1", "localhost", "::1", "0.0.0.0"})
"""Hosts for which a missing API key is replaced by :data:`NO_KEY` (they need any string)."""

NO_KEY = "EMPTY"
"""The key sent to a local server when none is set: not a secret."""

_ENV_VAR_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class ModelConfig(BaseModel):
    """Which chat model to use and how to call it.

    The API key itself is never part of the config: ``api_key_env`` names the environment variable
    that holds it, so dumping a config (``model_dump()``) into a run manifest leaks no secret.

    >>> cfg = ModelConfig(base_url="http://127.0.0.1:8000/v1", model="Qwen/Qwen3.5-9B")
    >>> cfg.max_tokens, cfg.cache, cfg.tokenizer
    (2048, False, 'none')
    """

    model_config = ConfigDict(
        frozen=True, extra="forbid", use_attribute_docstrings=True, hide_input_in_errors=True
    )

    kind: ModelKind = "openai"
    """Which implementation: ``openai`` (HTTP), ``scripted`` (``replies`` in order) or ``sim``."""
    base_url: str | None = None
    """Server URL including the API prefix, e.g. ``http://localhost:8000/v1``; required for
    ``openai``."""
    model: str = ""
    """Model name sent in each request (``openai``), or the name a scripted model reports."""
    api_key_env: str = "OPENAI_API_KEY"
    """Name of the environment variable holding the API key. When it is unset and ``base_url``
    is local, the key ``"EMPTY"`` is sent (local servers accept any non-empty string)."""
    temperature: float | None = None
    """Sampling temperature; ``None`` leaves the server's default."""
    top_p: float | None = None
    """Nucleus sampling mass; ``None`` leaves the server's default."""
    max_tokens: int | None = Field(default=2048, gt=0)
    """Upper bound on generated tokens per call, reasoning included; ``None`` sends no limit."""
    seed: int | None = None
    """Sampling seed sent to the server (not every server makes it deterministic)."""
    extra_body: dict[str, Any] = Field(default_factory=dict)
    """Extra JSON fields merged into each request, e.g.
    ``{"chat_template_kwargs": {"enable_thinking": false}}`` (vLLM, SGLang, llama.cpp) or
    ``{"reasoning_effort": "none"}`` (Ollama)."""
    json_mode: bool | None = None
    """Send ``response_format={"type": "json_object"}``, as the official ReCAP code does on every
    call. ``None``: the agent's default, resolved by the run config (on for ReCAP and HaReCAP, off
    for the flat baselines; a model built outside a run reads ``None`` as off). A server that
    rejects the field gets the call again without it (see :mod:`harecap.llm.openai_compat`)."""
    timeout_s: float = Field(default=600.0, gt=0)
    """Seconds to wait for one HTTP response (the read timeout of each attempt)."""
    connect_timeout_s: float = Field(default=5.0, gt=0)
    """Seconds to wait for a TCP connection to the server."""
    max_retries: int = Field(default=2, ge=0)
    """Retries after a failed attempt (connection error, timeout, 408/409/429/5xx, malformed
    body), with exponential backoff that honours ``Retry-After``."""
    max_concurrency: int = Field(default=16, gt=0)
    """Requests in flight at once, shared by every episode using the same model object."""
    cache: bool = False
    """Keep every reply in an on-disk cache so a rerun sends no request (``--no-cache`` sets this
    to false)."""
    cache_dir: Path | None = None
    """Where the cache lives; ``None``: ``$HARECAP_CACHE_DIR``, else the user cache directory
    (``$XDG_CACHE_HOME/harecap/llm`` or ``~/.cache/harecap/llm``)."""
    tokenizer: TokenizerName = "none"
    """Offline tokenizer for exact local token counts of each call (rendered chat template and
    reply); ``none`` for models without one (the server's ``usage`` is then the only count)."""
    enable_thinking: bool | None = None
    """Whether the chat template renders the generation prompt in thinking mode, for the local
    count (Qwen3.5 thinks by default). ``None`` takes ``extra_body``'s
    ``chat_template_kwargs.enable_thinking`` (or ``reasoning_effort: none`` as false), else the
    template's default. It is recorded with the config; it does not change the request."""
    replies: tuple[str, ...] = ()
    """Replies of a ``scripted`` model, in order."""

    @field_validator("api_key_env")
    @classmethod
    def _env_var_name(cls, value: str) -> str:
        if not _ENV_VAR_NAME.match(value) or looks_like_key(value):
            raise ValueError(
                f"api_key_env must name an environment variable (e.g. OPENAI_API_KEY), not hold "
                f"the key itself; got a value of {len(value)} characters that looks like a key "
                "(not stored): export the key in a variable and give that variable's name"
            )
        return value

    @field_validator("base_url")
    @classmethod
    def _plain_url(cls, value: str | None) -> str | None:
        if value is None:
            return None
        parts = urlsplit(value)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(
                "base_url must be an http(s) URL such as http://localhost:8000/v1, got "
                f"{redact(value)!r}"
            )
        if parts.username or parts.password:
            raise ValueError(
                "base_url must not contain credentials; put the key in the "
                "environment variable named by api_key_env"
            )
        if params := credential_params(value):
            raise ValueError(
                f"base_url must not carry a key in its query string (parameter "
                f"{', '.join(sorted(set(params)))}; not stored): put the key in the environment "
                "variable named by api_key_env"
            )
        return value.rstrip("/")


def key_secrets(key: str) -> tuple[str, ...]:
    """The secrets to redact for ``key``: none for :data:`NO_KEY`.

    >>> key_secrets("EMPTY"), key_secrets("sk-123456")
    ((), ('sk-123456',))
    """
    return (key,) if key != NO_KEY else ()


def resolve_api_key(config: ModelConfig) -> str:
    """The API key for ``config``: from ``$api_key_env``, or :data:`NO_KEY` for a local server.

    Raises:
        ConfigError: The variable is unset or empty and ``base_url`` is not local.
    """
    key = os.environ.get(config.api_key_env, "")
    if key:
        return key
    host = urlsplit(config.base_url or "").hostname or ""
    if host in LOCAL_HOSTS:
        return NO_KEY
    raise ConfigError(
        f"model.api_key_env: environment variable {config.api_key_env} is not set; export the API "
        f"key for {config.base_url} in it (or name another variable in model.api_key_env)"
    )


def thinking_for_count(config: ModelConfig) -> bool | None:
    """How the local counter should render the generation prompt for ``config``.

    The explicit ``enable_thinking`` wins; otherwise the request's own switch in ``extra_body``.

    >>> off = {"chat_template_kwargs": {"enable_thinking": False}}
    >>> thinking_for_count(ModelConfig(extra_body=off))
    False
    >>> thinking_for_count(ModelConfig(extra_body={"reasoning_effort": "none"}))
    False
    >>> thinking_for_count(ModelConfig()) is None
    True
    """
    if config.enable_thinking is not None:
        return config.enable_thinking
    kwargs = config.extra_body.get("chat_template_kwargs")
    if isinstance(kwargs, dict) and isinstance(kwargs.get("enable_thinking"), bool):
        return bool(kwargs["enable_thinking"])
    if config.extra_body.get("reasoning_effort") == "none":
        return False
    return None


def check_consistent(config: ModelConfig) -> None:
    """Reject configs whose local count would render a different prompt than the server.

    Raises:
        ConfigError: ``enable_thinking`` contradicts ``extra_body.chat_template_kwargs``.
    """
    kwargs = config.extra_body.get("chat_template_kwargs")
    requested = kwargs.get("enable_thinking") if isinstance(kwargs, dict) else None
    if (
        config.enable_thinking is not None
        and isinstance(requested, bool)
        and requested != config.enable_thinking
    ):
        raise ConfigError(
            f"model.enable_thinking={config.enable_thinking} contradicts "
            f"model.extra_body.chat_template_kwargs.enable_thinking={requested}; set one of them"
        )
