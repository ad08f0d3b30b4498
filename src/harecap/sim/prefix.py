"""The simulated LLM's prefix cache: ``cached_tokens`` as a prefix-caching server reports them.

A server with prefix caching (vLLM's automatic prefix caching, SGLang's radix cache) reuses the
key-value state of the longest token prefix a new prompt shares with a prompt it has seen, and
reports that length as ``usage.prompt_tokens_details.cached_tokens``. The simulated LLM models the
simplest such cache: each request is compared with the *previous request of the same episode*,
and the cached tokens are their common prefix in tokens (at most ``prompt_tokens - 1``: a server
always computes the last prompt token). This is accounting only: no reply depends on it.

Requests served over HTTP (``harecap serve --sim``) name no episode, so :class:`RecentPrefixes`
plays a server's shared cache instead: the longest common prefix with any of the last ``size``
prompts it served, whichever episode or client sent them.
"""

from __future__ import annotations

import threading
from array import array
from collections import deque
from collections.abc import Sequence

from harecap.sim.memo import Memo


def common_prefix(a: Sequence[int], b: Sequence[int]) -> int:
    """The length of the longest common prefix of two token id sequences.

    >>> common_prefix([1, 2, 3, 4], [1, 2, 9]), common_prefix([], [1]), common_prefix([5], [5])
    (2, 0, 1)
    """
    n = min(len(a), len(b))
    lo, hi = 0, n  # invariant: a[:lo] == b[:lo]; the answer is <= hi
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if a[lo:mid] == b[lo:mid]:
            lo = mid
        else:
            hi = mid - 1
    return lo


class PrefixCache:
    """The previous prompt's token ids per episode, and the cached tokens of the next prompt.

    Thread-safe; remembers the last ``size`` episodes (least recently used ones are forgotten,
    so a forgotten episode's next request reports 0 cached tokens, as after a cache eviction).

    >>> cache = PrefixCache()
    >>> cache.cached_tokens("ep", [1, 2, 3]), cache.cached_tokens("ep", [1, 2, 3, 4, 5])
    (0, 3)
    >>> cache.cached_tokens("ep", [1, 2, 3, 4, 5]), cache.cached_tokens("other", [1, 2])
    (4, 0)
    """

    def __init__(self, size: int = 256) -> None:
        self._last: Memo[str, array[int]] = Memo(size)

    def cached_tokens(self, episode: str, prompt_ids: Sequence[int]) -> int:
        """Tokens of ``prompt_ids`` shared with the episode's previous prompt; then remember it."""
        ids = array("I", prompt_ids)
        previous = self._last.get(episode)
        self._last.put(episode, ids)
        if previous is None or not ids:
            return 0
        return min(common_prefix(previous, ids), len(ids) - 1)


class RecentPrefixes:
    """A server-wide prefix cache: the last ``size`` prompts served, whoever sent them.

    The cached tokens of a prompt are its longest common prefix with any remembered prompt (at
    most ``len(prompt) - 1``), as a prefix-caching server shared by every client reports them.
    Thread-safe; the oldest prompt is forgotten first.

    >>> cache = RecentPrefixes(size=2)
    >>> cache.cached_tokens([1, 2, 3]), cache.cached_tokens([7, 8]), cache.cached_tokens([1, 2, 9])
    (0, 0, 2)
    >>> cache.cached_tokens([1, 2, 3])  # [1, 2, 3] was forgotten; [1, 2, 9] is still held
    2
    """

    def __init__(self, size: int = 64) -> None:
        if size < 1:
            raise ValueError(f"size must be >= 1, got {size}")
        self._recent: deque[array[int]] = deque(maxlen=size)
        self._lock = threading.Lock()

    def cached_tokens(self, prompt_ids: Sequence[int]) -> int:
        """Tokens of ``prompt_ids`` held by the cache; then remember the prompt."""
        ids = array("I", prompt_ids)
        with self._lock:
            recent = list(self._recent)
            self._recent.append(ids)
        if not ids:
            return 0
        best = 0
        for previous in reversed(recent):
            if previous[best : best + 1] == ids[best : best + 1]:  # can beat the best so far
                best = max(best, common_prefix(previous, ids))
        return min(best, len(ids) - 1)
