"""Robotouille environment files (``environments/env_generator/examples/**.json``).

An environment file gives the grid size, the stations, items, player(s), containers and meals
with their base names (``table``, ``bread``) and tile positions, the goal sentence and the goal
literals. Loading validates the shape (unknown keys are errors) and the names, and returns a
:class:`Problem` whose entity lists are already stably sorted by ``(x, y)`` as upstream does on
load.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from harecap.envs.robotouille.domain import format_validation_error, read_json
from harecap.errors import ConfigError

FIELDS = ("stations", "items", "players", "containers", "meals")
"""Entity fields of an environment file, in state order (each is an object type + ``s``)."""

FIELD_TYPE = {"stations": "station", "items": "item", "players": "player",
              "containers": "container", "meals": "meal"}  # fmt: skip
"""The object type of each field."""

STATION_NAMES = ("board", "stove", "table", "fryer", "sink")
"""Station base names, in the order the procedural generator draws from."""

ITEM_NAMES = ("bottombun", "lettuce", "patty", "topbun", "bread", "cheese", "tomato", "onion",
              "chicken", "potato")  # fmt: skip
"""Item base names, in the order the procedural generator draws from."""

BASE_NAMES: Mapping[str, tuple[str, ...]] = {
    "stations": STATION_NAMES,
    "items": ITEM_NAMES,
    "players": ("robot",),
    "containers": ("pot", "bowl"),
    "meals": ("water", "boiling_water", "soup"),
}
"""Known base names per field (upstream ``object_enums``)."""

TYPE_OF_BASE: Mapping[str, str] = {
    name: FIELD_TYPE[fld] for fld, names in BASE_NAMES.items() for name in names
}
"""Object type of each known base name, e.g. ``bread -> item``."""


class _Json(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", populate_by_name=True)


class StationJson(_Json):
    """A station (or container or meal): base name and tile."""

    name: str
    x: int
    y: int
    id: str | int | None = None


class ItemJson(_Json):
    """An item: base name, tile, stack level and extra unary predicates."""

    name: str
    x: int
    y: int
    stack_level: int = Field(alias="stack-level")
    predicates: list[str] | None = None
    id: str | int | None = None


class PlayerJson(_Json):
    """A player: base name, tile and facing direction ``[dx, dy]``."""

    name: str
    x: int
    y: int
    direction: tuple[int, int]
    id: str | int | None = None


class GoalLiteralJson(_Json):
    """A goal literal over base names and ids."""

    predicate: str
    args: list[str]
    ids: list[int | str]


class EnvironmentJson(_Json):
    """A whole environment file."""

    version: str
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    config: dict[str, Any] | None = None
    stations: list[StationJson]
    items: list[ItemJson]
    players: list[PlayerJson]
    containers: list[StationJson] | None = None
    meals: list[StationJson] | None = None
    goal_description: str
    goal: list[GoalLiteralJson]


@dataclass(frozen=True, slots=True)
class Entity:
    """One entity of an environment file or layout; ``name`` is a base name until naming."""

    field: str
    name: str
    x: int
    y: int
    stack_level: int | None = None
    """Items only."""
    predicates: tuple[str, ...] | None = None
    """Items only; ``None`` when the file has no ``predicates`` key."""
    direction: tuple[int, int] | None = None
    """Players only."""
    id: str | int | None = None
    force_add: bool = False
    """Set by the procedural generator on entities that come from the file."""

    def to_json(self) -> dict[str, Any]:
        """The entity as upstream writes it into the environment JSON."""
        out: dict[str, Any] = {"name": self.name, "x": self.x, "y": self.y}
        if self.stack_level is not None:
            out["stack-level"] = self.stack_level
        if self.predicates is not None:
            out["predicates"] = list(self.predicates)
        if self.direction is not None:
            out["direction"] = list(self.direction)
        if self.id is not None:
            out["id"] = self.id
        if self.force_add:
            out["force_add"] = True
        return out


@dataclass(frozen=True, slots=True)
class GoalLiteral:
    """A goal literal of the file: predicate, argument base names and integer ids."""

    predicate: str
    args: tuple[str, ...]
    ids: tuple[int, ...]


@dataclass(frozen=True)
class Problem:
    """A loaded environment file, entity lists sorted by ``(x, y)`` per field."""

    name: str
    """Task name relative to the examples folder, e.g. ``synchronous/0_cheese_sandwich``."""
    width: int
    height: int
    entities: Mapping[str, tuple[Entity, ...]]
    """Per field present in the file (``containers``/``meals`` may be absent)."""
    goal_description: str
    goal: tuple[GoalLiteral, ...]
    source: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    """The file's JSON as read (used to write the built environment JSON)."""


def load_problem(path: Path, *, name: str | None = None) -> Problem:
    """Read and validate an environment file.

    Args:
        path: The JSON file.
        name: Task name to record (default: the file stem).

    Raises:
        ConfigError: the file is missing or invalid; the message names the file and the field.
    """
    return parse_problem(read_json(path), source=str(path), name=name or path.stem)


def parse_problem(data: Any, *, source: str = "<environment>", name: str = "") -> Problem:
    """Validate an environment given as parsed JSON; ``source`` names it in errors."""
    try:
        raw = EnvironmentJson.model_validate(data)
    except ValidationError as e:
        raise ConfigError(format_validation_error(source, e)) from None
    entities: dict[str, tuple[Entity, ...]] = {}
    for fld in FIELDS:
        rows = getattr(raw, fld)
        if rows is None:
            continue
        converted = [_entity(fld, i, row, source) for i, row in enumerate(rows)]
        entities[fld] = tuple(sorted(converted, key=lambda e: (e.x, e.y)))
    goal = tuple(_goal_literal(i, g, source) for i, g in enumerate(raw.goal))
    return Problem(
        name=name,
        width=raw.width,
        height=raw.height,
        entities=entities,
        goal_description=raw.goal_description,
        goal=goal,
        source=source,
        raw=copy.deepcopy(data),
    )


def _entity(fld: str, i: int, row: StationJson | ItemJson | PlayerJson, source: str) -> Entity:
    name = row.name
    where = f"{source}: {fld}[{i}].name"
    if name in ("item", "station"):
        raise ConfigError(
            f"{where}: wildcard name {name!r} is not supported (upstream resolves it with an "
            "unseeded random draw, so it is not reproducible); use a concrete base name"
        )
    if name not in BASE_NAMES[fld]:
        known = ", ".join(BASE_NAMES[fld])
        raise ConfigError(f"{where}: unknown {FIELD_TYPE[fld]} {name!r} (known: {known})")
    if isinstance(row, ItemJson):
        preds = tuple(row.predicates) if row.predicates is not None else None
        return Entity(fld, name, row.x, row.y, stack_level=row.stack_level, predicates=preds,
                      id=row.id)  # fmt: skip
    if isinstance(row, PlayerJson):
        return Entity(fld, name, row.x, row.y, direction=row.direction, id=row.id)
    return Entity(fld, name, row.x, row.y, id=row.id)


def _goal_literal(i: int, g: GoalLiteralJson, source: str) -> GoalLiteral:
    where = f"{source}: goal[{i}]"
    if len(g.args) != len(g.ids):
        raise ConfigError(f"{where}: 'args' and 'ids' must have the same length")
    ids: list[int] = []
    for j, value in enumerate(g.ids):
        text = str(value)
        if not text.isdigit():
            raise ConfigError(
                f"{where}.ids[{j}]: non-numeric id {value!r} is not supported (only numeric "
                "ids occur in the benchmark files)"
            )
        ids.append(int(text))
    for j, arg in enumerate(g.args):
        if arg not in TYPE_OF_BASE:
            raise ConfigError(f"{where}.args[{j}]: unknown base name {arg!r}")
    return GoalLiteral(g.predicate, tuple(g.args), tuple(ids))
