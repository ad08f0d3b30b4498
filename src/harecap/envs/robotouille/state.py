"""States and transitions: pure functions over immutable values.

A :class:`State` is the set of true atoms, the objects (in observation order) and the active
special effects with their counters. :func:`groundings` lists the valid actions in upstream
order (actions in file order; ``move`` by destination station), :func:`apply` makes one step:
immediate effects, then the action's special effects are activated, then one tick pass over the
active-effect list with upstream's skip-after-removal quirk (see :func:`effects.tick`).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field

from harecap.envs.robotouille.domain import ActionDef, Domain
from harecap.envs.robotouille.effects import (
    Atom,
    Effect,
    Entity,
    Scratch,
    activate,
    bind,
    split_name,
    tick,
)
from harecap.envs.robotouille.goal import Goal, index_atoms, is_satisfied
from harecap.envs.robotouille.problem import FIELD_TYPE
from harecap.envs.robotouille.problem import Entity as Placement
from harecap.errors import ConfigError, HarecapError


class InvalidActionError(HarecapError, ValueError):
    """The action string is not one of the state's valid actions."""


@dataclass(frozen=True, slots=True)
class ObjectTable:
    """Lookups over a state's objects (shared by states with the same objects)."""

    position: Mapping[str, int]
    """Object name -> its index in the object list."""
    type_of: Mapping[str, str]
    by_type: Mapping[str, tuple[str, ...]]


def make_table(objects: Sequence[Entity]) -> ObjectTable:
    """Index a list of objects."""
    by_type: dict[str, list[str]] = {}
    for o in objects:
        by_type.setdefault(o.type, []).append(o.name)
    return ObjectTable(
        position={o.name: i for i, o in enumerate(objects)},
        type_of={o.name: o.type for o in objects},
        by_type={t: tuple(names) for t, names in by_type.items()},
    )


@dataclass(frozen=True, slots=True)
class State:
    """One state of an instance. Equality and hashing use atoms, objects and effects only."""

    atoms: frozenset[Atom]
    objects: tuple[Entity, ...]
    """In observation order: stations, items, players, containers, meals, then created ones."""
    effects: tuple[Effect, ...]
    """The active special effects, in upstream list order, with their counters."""
    domain: Domain = field(compare=False, repr=False)
    goal: Goal = field(compare=False, repr=False)
    table: ObjectTable = field(compare=False, repr=False)


def make_state(
    domain: Domain,
    goal: Goal,
    objects: Sequence[Entity],
    atoms: frozenset[Atom],
    effects: Sequence[Effect] = (),
) -> State:
    """Build a state (computes the object table)."""
    objs = tuple(objects)
    return State(frozenset(atoms), objs, tuple(effects), domain, goal, make_table(objs))


@dataclass(frozen=True, slots=True)
class Grounding:
    """A valid action: its definition, its arguments (in ``action.params`` order) and text."""

    action: ActionDef
    args: tuple[str, ...]
    text: str

    @property
    def binding(self) -> dict[str, str]:
        """Parameter name -> object name."""
        return dict(zip(self.action.params, self.args, strict=True))


def initial_objects(named: Mapping[str, Sequence[Placement]]) -> tuple[Entity, ...]:
    """The objects of a named layout, in state order."""
    return tuple(Entity(e.name, FIELD_TYPE[fld]) for fld, rows in named.items() for e in rows)


def initial_atoms(named: Mapping[str, Sequence[Placement]]) -> frozenset[Atom]:
    """The true atoms of a named layout (identity, positions, holdings, stacks)."""
    atoms: set[Atom] = set()
    for rows in named.values():
        for e in rows:
            atoms.add((f"is{split_name(e.name)[0]}", e.name))
            atoms.update((p, e.name) for p in e.predicates or ())
    stations = named.get("stations", ())
    items = named.get("items", ())
    players = named.get("players", ())
    containers = named.get("containers", ())
    meals = named.get("meals", ())
    for c in containers:
        inside = [m for m in meals if (m.x, m.y) == (c.x, c.y)]
        atoms.update(("in", m.name, c.name) for m in inside)
        if not inside:
            atoms.add(("container_empty", c.name))
    for s in stations:
        facing = [p for p in players if _faces(p, s)]
        atoms.update(("loc", p.name, s.name) for p in facing)
        if not facing:
            atoms.add(("vacant", s.name))
        here = [i for i in items if (i.x, i.y) == (s.x, s.y)]
        atoms.update(("item_at", i.name, s.name) for i in here)
        conts = [c for c in containers if (c.x, c.y) == (s.x, s.y)]
        atoms.update(("container_at", c.name, s.name) for c in conts)
        if not here and not conts:
            atoms.add(("station_empty", s.name))
        stack = sorted(here, key=lambda i: i.stack_level or 0)
        if stack:
            atoms.add(("item_on", stack[0].name, s.name))
            atoms.update(("atop", up.name, low.name) for low, up in itertools.pairwise(stack))
            atoms.add(("clear", stack[-1].name))
    for p in players:
        held = [i for i in items if (i.x, i.y) == (p.x, p.y)]
        held_c = [c for c in containers if (c.x, c.y) == (p.x, p.y)]
        if held:
            atoms.add(("has_item", p.name, held[0].name))
        elif held_c:
            atoms.add(("has_container", p.name, held_c[0].name))
        else:
            atoms.add(("nothing", p.name))
    return frozenset(atoms)


def _faces(player: Placement, station: Placement) -> bool:
    dx, dy = player.direction or (0, 0)
    return (player.x + dx, player.y + dy) == (station.x, station.y)


# --------------------------------------------------------------------------- valid actions


def groundings(state: State) -> list[Grounding]:
    """The valid actions of ``state`` in upstream order."""
    index = index_atoms(state.atoms)
    out: list[Grounding] = []
    for action in state.domain.actions:
        found = match_action(action, state.atoms, index, state.table)
        out.extend(Grounding(action, args, render_action(action, args)) for args in found)
    return out


def valid_actions(state: State) -> list[str]:
    """The valid action strings of ``state``, in upstream order (the last is ``Do nothing``)."""
    return [g.text for g in groundings(state)]


def render_action(action: ActionDef, args: Sequence[str]) -> str:
    """Fill an action's template: ``Move {p1} from {s1} to {s2}`` -> ``Move robot1 ...``."""
    return action.text_format.format(*args)


def match_action(
    action: ActionDef,
    atoms: AbstractSet[Atom],
    index: Mapping[str, list[tuple[str, ...]]],
    table: ObjectTable,
) -> list[tuple[str, ...]]:
    """All argument tuples (in ``action.params`` order) meeting the preconditions in ``atoms``.

    ``index`` is ``atoms`` grouped by predicate (see :func:`~goal.index_atoms`). Arguments are
    distinct objects of the parameters' types, as upstream's groundings are. The tuples come in
    upstream order (by the objects' positions): the matcher walks sets, whose order changes with
    the string hash seed, and callers such as the expert's tie-breaking need a fixed order.
    """
    if any(step.predicate not in index for step in action.plan.steps):
        return []
    matcher = _Matcher(action, atoms, index, table)
    matcher.join(0)
    found = matcher.found
    if len(found) > 1:
        position = table.position
        found.sort(key=lambda args: [position[a] for a in args])
    return found


class _Matcher:
    """Backtracking over an action's join plan (see :class:`~domain.JoinPlan`)."""

    def __init__(
        self,
        action: ActionDef,
        atoms: AbstractSet[Atom],
        index: Mapping[str, list[tuple[str, ...]]],
        table: ObjectTable,
    ) -> None:
        self.plan = action.plan
        self.types = action.param_types
        self.atoms = atoms
        self.index = index
        self.table = table
        self.vals: list[str] = [""] * len(action.params)
        self.found: list[tuple[str, ...]] = []

    def join(self, k: int) -> None:
        if k == len(self.plan.steps):
            self.finish(0)
            return
        step = self.plan.steps[k]
        vals = self.vals
        if step.check:
            if (step.predicate, *[vals[pi] for _, pi, _ in step.slots]) in self.atoms:
                self.join(k + 1)
            return
        for args in self.index[step.predicate]:
            bound = self.bind(step.slots, args)
            if bound is not None:
                self.join(k + 1)
                for pi in bound:
                    vals[pi] = ""

    def bind(
        self, slots: tuple[tuple[int, int, bool], ...], args: tuple[str, ...]
    ) -> list[int] | None:
        """Bind the slots to ``args``; the newly bound parameters, or None (nothing bound)."""
        vals = self.vals
        bound: list[int] = []
        for pos, pi, binds in slots:
            value = args[pos]
            if not binds:
                if vals[pi] == value:
                    continue
            elif self.table.type_of.get(value) == self.types[pi] and value not in vals:
                vals[pi] = value
                bound.append(pi)
                continue
            for b in bound:
                vals[b] = ""
            return None
        return bound

    def finish(self, k: int) -> None:
        plan = self.plan
        vals = self.vals
        if k < len(plan.free):
            pi = plan.free[k]
            for value in self.table.by_type.get(self.types[pi], ()):
                if value not in vals:
                    vals[pi] = value
                    self.finish(k + 1)
            vals[pi] = ""
            return
        for predicate, pis in plan.negatives:
            if (predicate, *[vals[i] for i in pis]) in self.atoms:
                return
        self.found.append(tuple(vals))


# --------------------------------------------------------------------------- transitions


def apply(state: State, action: str) -> State:
    """The state after executing the valid action string ``action`` (pure).

    Raises:
        InvalidActionError: ``action`` is not exactly one of the valid action strings.
    """
    for g in groundings(state):
        if g.text == action:
            return apply_grounding(state, g)
    raise InvalidActionError(f"{action!r} is not a valid action in this state")


def apply_grounding(state: State, grounding: Grounding) -> State:
    """The state after executing a grounding of :func:`groundings` (pure, no validity check)."""
    w = Scratch(state.atoms, state.objects)
    binding = grounding.binding
    for lit in grounding.action.immediate_fx:
        w.set((lit.predicate, *(binding[p] for p in lit.params)), lit.is_true)
    effects = list(state.effects)
    for spec in grounding.action.sfx:
        activate(effects, bind(spec, binding), w)
    tick(effects, w)
    table = make_table(w.objects) if w.objects_changed else state.table
    return State(
        frozenset(w.atoms), tuple(w.objects), tuple(effects), state.domain, state.goal, table
    )


def is_goal(state: State) -> bool:
    """Whether the goal of ``state`` holds (the episode's ``done``)."""
    return is_satisfied(state.goal, state.atoms)


def check_single_player(objects: Sequence[Entity], source: str) -> None:
    """Upstream's valid-action order is hash dependent with several players; refuse them."""
    n = sum(o.type == "player" for o in objects)
    if n != 1:
        raise ConfigError(f"{source}: exactly one player is supported, found {n}")
