"""The keys a settings model has below a dotted path, for the hint on a misspelt key.

A run config and an experiment plan are pydantic models that refuse unknown keys. Where a user
misspells one (``--set grounder.suports=[2]``), :func:`unknown_key` finds the first part of the
path that the schema does not have and :func:`hint` names the nearest key, the way the run
config's ``--set`` and the plan's validation both say it. A free mapping (``extra_body``,
``settings``, a baseline written inline) admits any key below it.
"""

from __future__ import annotations

import difflib
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from pydantic import BaseModel

from harecap.agents.registry import AgentSettings, agent_configs
from harecap.envs import EnvSettings, env_configs

Keys = Mapping[str, Any]
"""A model's keys: each field's name and its annotation."""


def fields_of(model: type[BaseModel]) -> dict[str, Any]:
    """A model's keys."""
    return {name: info.annotation for name, info in model.model_fields.items()}


def unknown_key(model: type[BaseModel], path: Sequence[str | int]) -> tuple[int, Keys] | None:
    """The depth of the first part of ``path`` that ``model`` has no key for, and the keys there.

    A list index (an ``int`` part) steps into the list's items. ``None`` when every part is a
    key, or the path reaches a free mapping first.
    """
    keys: Keys | None = fields_of(model)
    for depth, part in enumerate(path):
        if keys is None:
            return None
        if isinstance(part, int):
            continue  # the items of a list: ``keys`` already holds the item model's keys
        if part not in keys:
            return depth, keys
        keys = _keys_below(keys[part])
    return None


def hint(path: Sequence[str | int], depth: int, keys: Iterable[str]) -> str:
    """``"; did you mean a.b?"`` for the key nearest to ``path[depth]``, or ``""`` for none."""
    near = difflib.get_close_matches(str(path[depth]), list(keys), n=1, cutoff=0.6)
    if not near:
        return ""
    return f"; did you mean {dotted((*path[:depth], near[0]))}?"


def covers(key: str, path: str) -> bool:
    """Whether a ``--set`` of ``key`` gave the value at ``path`` (the key or a key under it)."""
    return path == key or path.startswith(key + ".") or path.startswith(key + "[")


def error_path(data: Any, loc: Sequence[int | str]) -> list[str | int]:
    """The keys of ``data`` a pydantic error location names, without its union tags.

    A tag is a union member's name (``dict[str,any]``, ``function-after[...]``) or the value of
    a ``kind`` discriminator: ``agent.recap.x`` is ``agent.x`` when ``agent.kind`` is ``recap``.

    >>> error_path({"agent": {"kind": "recap", "x": 1}}, ("agent", "recap", "x"))
    ['agent', 'x']
    >>> error_path({"baseline": [1]}, ("baseline", "dict[str,any]"))
    ['baseline']
    >>> error_path({"libraries": [{"size": -1}]}, ("libraries", 0, "size"))
    ['libraries', 0, 'size']
    """
    parts: list[str | int] = []
    current: Any = data
    for index, item in enumerate(loc):
        following = loc[index + 1] if index + 1 < len(loc) else None
        if isinstance(item, str) and "[" in item:
            continue  # a union member's name
        if isinstance(current, Mapping) and item not in current and following in current:
            continue  # a union member's tag (``model.server.max_tokens``): not a key
        if isinstance(current, Mapping) and item == current.get("kind") and item not in current:
            continue  # the discriminator's value
        current = _child(current, item)
        parts.append(item)
    return parts


def _child(value: Any, key: int | str) -> Any:
    """``value[key]`` when ``value`` has it, else ``None`` (the path goes on blind)."""
    if isinstance(value, Mapping):
        return value.get(key)
    if isinstance(value, list) and isinstance(key, int) and key < len(value):
        return value[key]
    return None


def dotted(path: Sequence[str | int]) -> str:
    """``("libraries", 0, "source")`` -> ``libraries[0].source``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text


def _keys_below(annotation: Any) -> Keys | None:
    """The keys below a field: a model's fields (every member's, for a union), or None."""
    models = [t for t in _members(annotation) if isinstance(t, type) and issubclass(t, BaseModel)]
    if not models:
        return None
    merged: dict[str, Any] = {}
    for model in models:
        for name, sub in fields_of(model).items():
            merged.setdefault(name, sub)
    return merged


def _members(annotation: Any) -> list[Any]:
    """The types an annotation admits, through ``Annotated``, unions and a list's items."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _members(typing.get_args(annotation)[0])
    if origin is typing.Union or origin is types.UnionType:
        return [m for arg in typing.get_args(annotation) for m in _members(arg)]
    if origin in (list, tuple, Sequence):
        return [
            m for arg in typing.get_args(annotation) if arg is not Ellipsis for m in _members(arg)
        ]
    if annotation is EnvSettings:  # validated by the config model its kind registers
        return env_configs()
    if annotation is AgentSettings:  # likewise
        return agent_configs()
    return [annotation]
