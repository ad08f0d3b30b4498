"""Opt-in response cache on disk: a rerun of the same calls sends no request.

The key is the SHA-256 of the model's identity (server, model name, sampling settings incl.
temperature, top_p, max_tokens, seed, extra_body and JSON mode), the messages, and the
episode's ``CallContext.sample_index``, so repeated samples of one episode stay distinct. Each
entry is one JSON file, ``<cache_dir>/<key[:2]>/<key>.json``, written to a temporary name and
renamed into place, so concurrent threads and processes never see a partial entry. A file
holds the request it answers, for inspection, and the completion.

>>> import tempfile
>>> from harecap.llm.scripted import ScriptedModel
>>> inner = ScriptedModel(["a reply"])
>>> with tempfile.TemporaryDirectory() as tmp:
...     model = CachedModel(inner, Path(tmp))
...     first = model.complete([Message("user", "hi")])
...     again = model.complete([Message("user", "hi")])
>>> again.text, again.from_cache, len(inner.calls)
('a reply', True, 1)
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import logging
import os
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from harecap.core import CallContext, ChatModel, Completion, Message
from harecap.files import write_atomic
from harecap.llm.wrappers import ModelWrapper, identity_of

CACHE_FORMAT = 1
"""Version of the key scheme and entry layout; bumping it invalidates every entry."""

_COMPLETION: TypeAdapter[Completion] = TypeAdapter(Completion)
_log = logging.getLogger(__name__)


def default_cache_dir() -> Path:
    """``$HARECAP_CACHE_DIR``, else ``$XDG_CACHE_HOME/harecap/llm``, else ``~/.cache/...``."""
    explicit = os.environ.get("HARECAP_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "harecap" / "llm"


def cache_request(
    identity: Mapping[str, Any], messages: Sequence[Message], sample_index: int
) -> dict[str, Any]:
    """The JSON object a cache key hashes (pure)."""
    return {
        "v": CACHE_FORMAT,
        "model": dict(identity),
        "messages": [[m.role, m.content] for m in messages],
        "sample_index": sample_index,
    }


def cache_key(request: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of ``request`` (pure).

    >>> key = cache_key(cache_request({"model": "m"}, [Message("user", "hi")], 0))
    >>> len(key), key == cache_key(cache_request({"model": "m"}, [Message("user", "hi")], 1))
    (64, False)
    """
    return hashlib.sha256(_canonical(request).encode("utf-8")).hexdigest()


class ResponseCache:
    """A directory of cached completions, safe to share between threads and processes."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory

    def path(self, key: str) -> Path:
        """Where the entry for ``key`` lives."""
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str, request: Mapping[str, Any]) -> Completion | None:
        """The stored completion for ``key``, or ``None`` if missing, unreadable or foreign."""
        path = self.path(key)
        try:
            entry = json.loads(path.read_bytes())
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as e:
            _log.warning("ignoring unreadable cache entry %s: %s", path, e)
            return None
        if not isinstance(entry, dict) or entry.get("v") != CACHE_FORMAT:
            return None
        if _canonical(entry.get("request")) != _canonical(request):
            _log.warning("cache entry %s answers another request; ignoring it", path)
            return None
        try:
            return _COMPLETION.validate_python(entry.get("completion"))
        except ValidationError as e:
            _log.warning("ignoring invalid cache entry %s: %s", path, e)
            return None

    def put(self, key: str, request: Mapping[str, Any], completion: Completion) -> Path:
        """Store ``completion`` for ``key`` atomically (temporary file, then rename)."""
        path = self.path(key)
        entry = {
            "v": CACHE_FORMAT,
            "key": key,
            "request": request,
            "completion": _COMPLETION.dump_python(completion, mode="json"),
        }
        # atomic: readers see the old entry or the new one
        write_atomic(path, json.dumps(entry, ensure_ascii=False, default=str))
        return path


class CachedModel(ModelWrapper):
    """Answer from the on-disk cache when possible; otherwise call ``inner`` and store its reply.

    A hit returns the stored completion (text, usage, local counts, retries as first recorded)
    with ``from_cache=True`` and sends no request; its ``latency_s`` is the time the lookup took
    and ``original_latency_s`` the latency of the request that first produced it. Concurrent
    calls with the same key in one process send one request; across processes the last writer
    wins (same content).

    Args:
        inner: The model to call on a miss.
        cache_dir: The cache directory (default :func:`default_cache_dir`).
        identity: What distinguishes ``inner``'s replies; default :func:`identity_of` it.
    """

    def __init__(
        self,
        inner: ChatModel,
        cache_dir: Path | None = None,
        *,
        identity: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__(inner)
        self.store = ResponseCache(cache_dir if cache_dir is not None else default_cache_dir())
        self.identity: dict[str, Any] = (
            dict(identity) if identity is not None else identity_of(inner)
        )
        self._guard = threading.Lock()
        self._key_locks: dict[str, tuple[threading.Lock, int]] = {}
        self.hits = 0
        """Calls answered from the cache by this object."""
        self.misses = 0
        """Calls this object sent to ``inner``."""

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        started = time.perf_counter()
        request = cache_request(self.identity, messages, context.sample_index if context else 0)
        key = cache_key(request)
        with self._lock_for(key):
            stored = self.store.get(key, request)
            if stored is not None:
                with self._guard:
                    self.hits += 1
                original = stored.latency_s
                if stored.original_latency_s is not None:
                    original = stored.original_latency_s
                return dataclasses.replace(
                    stored,
                    from_cache=True,
                    latency_s=time.perf_counter() - started,
                    original_latency_s=original,
                )
            completion = self.inner.complete(messages, context=context)
            self.store.put(key, request, completion)
            with self._guard:
                self.misses += 1
            return completion

    @contextlib.contextmanager
    def _lock_for(self, key: str) -> Iterator[None]:
        """Hold a per-key lock (created on demand, dropped when unused)."""
        with self._guard:
            lock, users = self._key_locks.get(key, (threading.Lock(), 0))
            self._key_locks[key] = (lock, users + 1)
        try:
            with lock:
                yield
        finally:
            with self._guard:
                lock, users = self._key_locks[key]
                if users == 1:
                    del self._key_locks[key]
                else:
                    self._key_locks[key] = (lock, users - 1)


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str)
