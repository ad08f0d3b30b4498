"""Bounded memo tables and seeded randomness: the only state the simulated LLM keeps.

Memo tables hold results of pure functions (parsed observations, plans, token counts), so they
make the simulator faster without changing a reply. Randomness is derived from a hash of the
seed and the decision's inputs, never from a global generator.
"""

from __future__ import annotations

import hashlib
import random
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class Memo(Generic[K, V]):
    """A thread-safe LRU table for the results of a pure function.

    >>> memo: Memo[int, int] = Memo(2)
    >>> memo.get_or(1, lambda: 10), memo.get_or(1, lambda: 99), len(memo)
    (10, 10, 1)
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self._data: OrderedDict[K, V] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._data)

    def get(self, key: K) -> V | None:
        """The stored value, or ``None``."""
        with self._lock:
            value = self._data.get(key)
            if value is not None:
                self._data.move_to_end(key)
            return value

    def put(self, key: K, value: V) -> None:
        """Store a value, evicting the least recently used entry when full."""
        with self._lock:
            self._data[key] = value
            self._data.move_to_end(key)
            while len(self._data) > self.size:
                self._data.popitem(last=False)

    def get_or(self, key: K, compute: Callable[[], V]) -> V:
        """The stored value, or ``compute()`` stored and returned (computed outside the lock)."""
        value = self.get(key)
        if value is None:
            value = compute()
            self.put(key, value)
        return value


def digest(*parts: object) -> str:
    """A stable hex digest of the parts' text (the same in every process).

    >>> digest("a", 1) == digest("a", 1) != digest("a", 2)
    True
    """
    h = hashlib.sha256()
    for part in parts:
        data = str(part).encode("utf-8")
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


def rng(*parts: object) -> random.Random:
    """A generator seeded from the parts: the same parts give the same draws.

    >>> rng("x", 1).random() == rng("x", 1).random()
    True
    """
    return random.Random(int(digest(*parts)[:16], 16))


def unit(*parts: object) -> float:
    """One uniform draw in ``[0, 1)`` keyed by the parts."""
    return int(digest(*parts)[:13], 16) / float(16**13)
