"""Procedural layouts: what a seed does to an environment file, exactly as upstream.

:func:`generate_layout` draws a random layout from one ``random.Random(seed)`` stream with the
upstream call order (only ``randrange`` and ``choice``), retrying with ``seed + 1`` whenever
generation fails, and :func:`name_entities` gives the entities their ids (``table1``...).
The layouts of all evaluation instances are checked against upstream captures in the tests.
"""

from __future__ import annotations

import random
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from harecap.envs.robotouille.problem import FIELDS, ITEM_NAMES, STATION_NAMES, Entity, Problem
from harecap.errors import ConfigError

DIRECTIONS: tuple[tuple[int, int], ...] = ((0, 1), (1, 0), (0, -1), (-1, 0))
"""Player directions in the order the generator draws from."""

MAX_RETRIES = 1000
"""Give up after this many failed seeds in a row (upstream retries forever)."""

_PREDICATES_OF_EXTRA = {
    "patty": ("iscookable",),
    "chicken": ("iscookable",),
    "lettuce": ("iscuttable",),
    "onion": ("iscuttable",),
    "tomato": ("iscuttable",),
}


class GenerationError(Exception):
    """One generation attempt failed; upstream prints the message and retries with seed + 1."""


@dataclass(frozen=True, slots=True)
class Layout:
    """The result of procedural generation (entities still carry base names)."""

    requested_seed: int | None
    effective_seed: int | None
    """The seed that succeeded (``requested_seed`` plus the failed retries)."""
    failed_seeds: tuple[int, ...]
    log: str
    """What upstream prints while generating, line by line."""
    entities: Mapping[str, tuple[Entity, ...]]


def generate_layout(problem: Problem, seed: int | None) -> Layout:
    """Randomise ``problem``'s layout with ``seed``, retrying with ``seed + 1`` on failure.

    ``seed=None`` keeps the file's own layout. Raises ConfigError after :data:`MAX_RETRIES`
    failures in a row.
    """
    if seed is None:
        return Layout(None, None, (), "", dict(problem.entities))
    failed: list[int] = []
    log: list[str] = []
    current = seed
    while True:
        try:
            entities = randomize(problem, current)
        except GenerationError as e:
            failed.append(current)
            log += [f"Encountered error when creating environment with seed {current}.", str(e)]
            if len(failed) >= MAX_RETRIES:
                raise ConfigError(
                    f"{problem.source}: no valid layout for seeds {seed}..{current}"
                ) from None
            current += 1
            continue
        log.append(f"Successfully created environment with seed {current}.")
        return Layout(seed, current, tuple(failed), "".join(f"{m}\n" for m in log), entities)


def randomize(problem: Problem, seed: int) -> dict[str, tuple[Entity, ...]]:
    """One generation attempt with ``seed`` (no retry); raises GenerationError on failure."""
    rng = random.Random(seed)
    width, height = problem.width, problem.height
    # 1. Wildcard extras: stations anywhere, items on random station coordinates.
    n_stations = rng.randrange(0, width * height)
    cells = [(rng.randrange(0, width), rng.randrange(0, height)) for _ in range(n_stations)]
    extra_stations = [Entity("stations", rng.choice(STATION_NAMES), x, y) for x, y in cells]
    n_items = rng.randrange(0, n_stations + 1)
    spots = [(rng.choice(extra_stations).x, rng.choice(extra_stations).y) for _ in range(n_items)]
    extra_items = []
    for x, y in spots:
        name = rng.choice(ITEM_NAMES)
        extra_items.append(
            Entity("items", name, x, y, stack_level=0, predicates=_PREDICATES_OF_EXTRA.get(name))
        )
    # 2. The file's own entities at random tiles, tagged force_add.
    moved: dict[str, list[Entity]] = {}
    for fld in ("stations", "items", "containers"):
        moved[fld] = [
            replace(e, x=rng.randrange(0, width), y=rng.randrange(0, height), force_add=True)
            for e in problem.entities.get(fld, ())
        ]
    players = []
    for e in problem.entities.get("players", ()):
        x, y = rng.randrange(0, width), rng.randrange(0, height)
        players.append(replace(e, x=x, y=y, direction=rng.choice(DIRECTIONS), force_add=True))
    grid = _Grid(width, height)
    stations = _add_stations(rng, grid, extra_stations + moved["stations"], players)
    player = _add_player(grid, stations, players)
    items = _add_items(stations, player, extra_items + moved["items"])
    containers = _add_containers(stations, player, items, moved["containers"])
    out: dict[str, tuple[Entity, ...]] = {
        "stations": tuple(stations),
        "items": tuple(items),
        "players": (player,),
        "containers": tuple(containers),
    }
    if "meals" in problem.entities:
        out["meals"] = problem.entities["meals"]
    return out


def name_entities(entities: Mapping[str, Sequence[Entity]]) -> dict[str, tuple[Entity, ...]]:
    """Sort each field stably by ``(x, y)`` and number base names in that order (``table1``...).

    Fields are returned in state order (stations, items, players, containers, meals).
    """
    named: dict[str, tuple[Entity, ...]] = {}
    for fld in FIELDS:
        if fld not in entities:
            continue
        counts: dict[str, int] = {}
        rows = []
        for e in sorted(entities[fld], key=lambda e: (e.x, e.y)):
            counts[e.name] = counts.get(e.name, 0) + 1
            rows.append(replace(e, name=f"{e.name}{counts[e.name]}"))
        named[fld] = tuple(rows)
    return named


def environment_json(problem: Problem, entities: Mapping[str, Sequence[Entity]]) -> dict[str, Any]:
    """The environment JSON upstream holds after building (file keys + the given entities)."""
    out = dict(problem.raw)
    for fld in FIELDS:
        if fld in entities:
            out[fld] = [e.to_json() for e in entities[fld]]
    return out


# --------------------------------------------------------------------------- placement steps


class _Grid:
    """Reachability tests on a ``width x height`` grid where station tiles are walls."""

    def __init__(self, width: int, height: int) -> None:
        self.width = width
        self.height = height

    def inside(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def reachable(self, stations: Sequence[Entity], start: tuple[int, int] | None) -> bool:
        """Whether every station touches one connected patch of free tiles.

        With ``start`` (a player's tile) only the patch around it counts; a start on a station
        counts as reaching just that station. Without it, any patch will do.
        """
        blocked = {(s.x, s.y) for s in stations}
        total = len(stations)
        if start is not None:
            if not self.inside(*start):
                return total == 0
            if start in blocked:
                return total == 1
            return self._flood_count(start, blocked, set()) == total
        seen: set[tuple[int, int]] = set()
        for y in range(self.height - 1, -1, -1):
            for x in range(self.width):
                if (x, y) in blocked or (x, y) in seen:
                    continue
                if self._flood_count((x, y), blocked, seen) == total:
                    return True
        return False

    def _flood_count(
        self, start: tuple[int, int], blocked: set[tuple[int, int]], seen: set[tuple[int, int]]
    ) -> int:
        touched: set[tuple[int, int]] = set()
        stack = [start]
        seen.add(start)
        while stack:
            x, y = stack.pop()
            for nx, ny in _neighbours(x, y):
                if not self.inside(nx, ny):
                    continue
                if (nx, ny) in blocked:
                    touched.add((nx, ny))
                elif (nx, ny) not in seen:
                    seen.add((nx, ny))
                    stack.append((nx, ny))
        return len(touched)


def _neighbours(x: int, y: int) -> Iterator[tuple[int, int]]:
    yield x, y + 1
    yield x, y - 1
    yield x + 1, y
    yield x - 1, y


def _at(rows: Sequence[Entity], x: int, y: int) -> int | None:
    for i, e in enumerate(rows):
        if e.x == x and e.y == y:
            return i
    return None


def _add_stations(
    rng: random.Random, grid: _Grid, candidates: Sequence[Entity], players: Sequence[Entity]
) -> list[Entity]:
    start = (players[0].x, players[0].y) if players else None
    placed: list[Entity] = []
    for st in candidates:
        here = _at(placed, st.x, st.y)
        if not st.force_add:
            if here is None and grid.reachable([*placed, st], start):
                placed.append(st)
            continue
        if here is not None and not placed[here].force_add:
            placed[here] = st
        elif here is None and grid.reachable([*placed, st], None):
            placed.append(st)
        else:
            victims = [i for i, s in enumerate(placed) if not s.force_add]
            if not victims:
                raise GenerationError("No replaceable stations found")
            i = rng.choice(victims)
            placed[i] = replace(st, x=placed[i].x, y=placed[i].y)
    return placed


def _add_player(grid: _Grid, stations: Sequence[Entity], players: Sequence[Entity]) -> Entity:
    if not players:
        raise GenerationError("The environment has no player")
    blocked = {(s.x, s.y) for s in stations}
    for st in stations:
        for nx, ny in _neighbours(st.x, st.y):
            if (
                grid.inside(nx, ny)
                and (nx, ny) not in blocked
                and grid.reachable(stations, (nx, ny))
            ):
                return replace(players[0], x=nx, y=ny, direction=(st.x - nx, st.y - ny))
    raise GenerationError("No position found for the player")


def _add_items(
    stations: Sequence[Entity], player: Entity, candidates: Sequence[Entity]
) -> list[Entity]:
    cells = [(s.x, s.y) for s in stations] + [(player.x, player.y)]
    placed: list[Entity] = []
    for it in candidates:
        cell = (it.x, it.y)
        here = _at(placed, *cell) if cell in cells else None
        if cell in cells and here is None:
            placed.append(it)
        elif it.force_add:
            if here is not None and not placed[here].force_add:
                placed[here] = it
                continue
            for x, y in cells:
                j = _at(placed, x, y)
                if j is None:
                    placed.append(replace(it, x=x, y=y))
                    break
                if not placed[j].force_add:
                    placed[j] = replace(it, x=x, y=y)
                    break
            else:
                raise GenerationError("Item force add failed")
    return [replace(it, stack_level=0) for it in placed]


def _add_containers(
    stations: Sequence[Entity],
    player: Entity,
    items: list[Entity],
    candidates: Sequence[Entity],
) -> list[Entity]:
    cells = [(s.x, s.y) for s in stations] + [(player.x, player.y)]
    placed: list[Entity] = []
    for c in candidates:
        cell = (c.x, c.y)
        item_here = _at(items, *cell)
        cont_here = _at(placed, *cell)
        on_candidate = cell in cells
        if on_candidate and item_here is None and cont_here is None:
            placed.append(c)
            continue
        if (
            c.force_add
            and on_candidate
            and item_here is not None
            and not items[item_here].force_add
        ):
            # Upstream indexes a dict with [0] here; the KeyError prints as "0" and the
            # whole generation is retried with the next seed.
            raise GenerationError("0")
        if (
            c.force_add
            and on_candidate
            and cont_here is not None
            and not placed[cont_here].force_add
        ):
            placed[cont_here] = c
            continue
        for x, y in cells:
            i = _at(items, x, y)
            j = _at(placed, x, y)
            if i is None and j is None:
                placed.append(replace(c, x=x, y=y))
                break
            if j is not None and not placed[j].force_add:
                placed[j] = replace(c, x=x, y=y)
                break
            if i is not None and not items[i].force_add:
                del items[i]
                placed.append(replace(c, x=x, y=y))
                break
        else:
            raise GenerationError("Container force add failed")
    return placed
