"""``--set`` as a user writes it: keys checked against the config's schema, clashes with flags.

A ``--set`` names a key by its dotted path. Before the config is validated, each path is checked
against :class:`harecap.config.RunConfig`'s fields (a typo gets the nearest key), and against
the command's shorthand flags: a ``--set`` of a key a flag also sets (``--limit`` sets
``suite.limit``) is refused, never dropped. ``--model sim`` replaces the whole model section by
the simulated LLM; a ``--set model.<key>`` is then applied to the simulated LLM and validated
as its setting (``model.latency_s=0.5``), or refused when it has no such key.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import BaseModel, ValidationError

from harecap.config import RunConfig
from harecap.errors import ConfigError, validation_summary
from harecap.merge import apply_overrides
from harecap.schema import fields_of, hint, unknown_key

FLAG_KEYS: Mapping[str, str] = {
    "workers": "--workers",
    "executor": "--executor",
    "ray_address": "--ray-address",
    "suite.limit": "--limit",
    "suite.tasks": "--tasks",
    "suite.shard": "--shard",
    "model.cache": "--no-cache",
    "model.base_url": "--base-url",
    "model.model": "--model",
    "model.seed": "--sim-seed",
    "model.profile": "--sim-profile",
    "env.data_dir": "--data-dir",
}
"""The config key each shorthand flag sets, in the order the flags' updates are built
(:class:`harecap.cli.run.Shorthands`, whose field for ``--sim-seed`` is ``sim_seed``)."""


def reconcile(
    overrides: Sequence[str], updates: Mapping[str, Any]
) -> tuple[list[str], dict[str, Any]]:
    """Check every ``--set`` against the schema and the flags; fold ``model.*`` into a sim model.

    Returns the overrides left to apply and the flag updates (with the simulated LLM of
    ``--model sim`` carrying its ``--set model.*`` values).

    Raises:
        ConfigError: naming the ``--set`` as written, with the nearest key or the flag.
    """
    updates = dict(updates)
    sim = updates.get("model")
    left: list[str] = []
    for override in overrides:
        parts = tuple(override.partition("=")[0].strip().split("."))
        if isinstance(sim, BaseModel) and len(parts) > 1 and parts[0] == "model" and all(parts):
            sim = _apply_to_model(sim, override, parts[1:])
            updates["model"] = sim
        else:
            left.append(override)
    flags = {k: v for k, v in updates.items() if not (k == "model" and isinstance(v, BaseModel))}
    check_overrides(left, flags)
    return left, updates


def _apply_to_model(model: BaseModel, override: str, parts: tuple[str, ...]) -> BaseModel:
    """``model`` (the simulated LLM) with one ``--set model.<key>=value`` applied and checked."""
    fields = fields_of(type(model))
    if parts[0] not in fields:
        raise ConfigError(
            f"--set {override!r}: --model sim plays harecap's simulated LLM, which has no "
            f"setting {parts[0]!r}{hint(('model', *parts), 1, fields)} (its settings: "
            f"{', '.join(sorted(fields))})"
        )
    data = apply_overrides({"model": model.model_dump(mode="json")}, [override])["model"]
    try:
        return type(model).model_validate(data)
    except ValidationError as e:
        raise ConfigError(f"--set {override!r}: {validation_summary(e)}") from None


def check_overrides(overrides: Sequence[str], updates: Mapping[str, Any]) -> None:
    """Refuse a ``--set`` whose key the config does not have, or that a flag also sets.

    Raises:
        ConfigError: naming the ``--set`` as written, with the nearest key or the flag.
    """
    flagged = dict(_leaves(updates))
    for override in overrides:
        key = override.partition("=")[0].strip()
        parts = tuple(key.split("."))
        if not all(parts):
            continue  # malformed: apply_overrides says how to write it
        _check_key(override, parts)
        for path, flag in flagged.items():
            if parts[: len(path)] == path or path[: len(parts)] == parts:
                what = (
                    f"{flag} replaces the whole {path[0]} section"
                    if len(path) == 1 and len(parts) > 1
                    else f"{flag} also sets {'.'.join(path)}"
                )
                raise ConfigError(
                    f"--set {override!r}: {what}, so this --set would be lost; give one of them "
                    "(or write the key in the config file)"
                )


def _leaves(updates: Mapping[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[Any, str]]:
    """Each path the flags set, with the flag that sets it (a whole section for --model sim)."""
    found: list[tuple[Any, str]] = []
    for key, value in updates.items():
        path = (*prefix, key)
        if isinstance(value, Mapping):
            found.extend(_leaves(value, path))
        else:
            dotted = ".".join(path)
            flag = FLAG_KEYS.get(dotted, "--model sim" if dotted == "model" else "a flag")
            found.append((path, flag))
    return found


def _check_key(override: str, parts: tuple[str, ...]) -> None:
    unknown = unknown_key(RunConfig, parts)
    if unknown is not None:
        depth, keys = unknown
        where = ".".join(parts[:depth]) or "the config"
        raise ConfigError(
            f"--set {override!r}: {where} has no key {parts[depth]!r}{hint(parts, depth, keys)} "
            f"(its keys: {', '.join(sorted(keys))})"
        )
