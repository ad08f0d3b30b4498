"""Merging config data: ``--set key.path=value`` overrides and nested updates (pure functions)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from harecap.errors import ConfigError


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    r"""Merge ``a.b=value`` overrides into ``data`` (recursively; values parsed as JSON, else text).

    >>> apply_overrides({"agent": {"kind": "recap", "ctx_len": 8}}, ["agent.ctx_len=16"])
    {'agent': {'kind': 'recap', 'ctx_len': 16}}
    >>> apply_overrides({}, ["model.model=Qwen/Qwen3.5-9B", "suite.tasks=[\"a*\"]"])
    {'model': {'model': 'Qwen/Qwen3.5-9B'}, 'suite': {'tasks': ['a*']}}
    """
    merged: dict[str, Any] = dict(data)
    for override in overrides:
        key, sep, raw = override.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts):
            raise ConfigError(
                f"--set {override!r}: write overrides as key.path=value, e.g. agent.ctx_len=16"
            )
        try:
            value: Any = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        for part in reversed(parts):
            value = {part: value}
        merged = recursive_merge(merged, value)
    return merged


def recursive_merge(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``update`` merged in: mappings merge key by key, anything else replaces.

    >>> recursive_merge({"a": {"b": 1, "c": 2}}, {"a": {"c": 3}, "d": 4})
    {'a': {'b': 1, 'c': 3}, 'd': 4}
    """
    out = dict(base)
    for key, value in update.items():
        old = out.get(key)
        if isinstance(old, Mapping) and isinstance(value, Mapping):
            out[key] = recursive_merge(old, value)
        else:
            out[key] = value
    return out
