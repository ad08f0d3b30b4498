"""A constructive planner: a valid plan for a Robotouille goal without search, in milliseconds.

The expert's A* (:mod:`.expert`) finds shortest plans but can spend minutes on crowded
layouts (one free table, a board under a bun, the robot holding a bun it cannot put down). This
planner cooks the recipe the way a kitchen hand would, one object at a time, on the exact
engine, so every step it writes is valid:

1. choose the goal's objects and tables (an item that is already processed or already on its
   table first; a table that already holds the dish's bottom item, else the emptiest);
2. soups: fill a pot at a sink, boil it on a stove (timers run while the robot works on);
3. process every item: cook and fry first (their timers run meanwhile), then cut;
4. add each soup's items, pour it into its bowl and carry the bowl to its table;
5. build each dish on its table: bottom item, the middle items (``atop`` order kept), top item.

Whatever is in the way is lifted and parked on a free station that no dish, processing or timer
needs, stacked on a spare item when no station is free. Waiting for a timer is ``Do nothing``.
The plan is valid but not short; :func:`recipe_plan` returns ``None`` when the goal is not met
at the end (an unusual domain or goal), and callers fall back to search.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from harecap.envs.robotouille.effects import Atom
from harecap.envs.robotouille.goal import Goal
from harecap.envs.robotouille.heuristic.needs import GoalNeeds, ItemNeed, goal_needs
from harecap.envs.robotouille.problem import TYPE_OF_BASE
from harecap.envs.robotouille.state import State, apply_grounding, groundings, is_goal

MAX_STEPS = 600
"""A plan longer than this is abandoned (a loop in an unusual layout)."""
_WAITS = 12
"""Waits for one timer before giving up (upstream timers finish in 3 steps)."""
_STATION = {"cut": "isboard", "cook": "isstove", "fry": "isfryer"}
_DONE = {"cut": "iscut", "cook": "iscooked", "fry": "isfried"}
_ABLE = {"cut": ("iscuttable",), "cook": ("iscookable",), "fry": ("isfryable", "isfryableifcut")}
"""The predicates that say an item can go through a process."""


class _Stuck(Exception):
    """The planner met a state it has no move for."""


def recipe_plan(state: State) -> tuple[str, ...] | None:
    """A valid plan from ``state`` to its goal, or ``None`` when this planner cannot make one."""
    if is_goal(state):
        return ()
    try:
        kitchen = _Kitchen(state)
        kitchen.cook()
    except _Stuck:
        return None
    return tuple(kitchen.steps) if is_goal(kitchen.state) else None


@dataclass
class _Kitchen:
    state: State
    steps: list[str] = field(default_factory=list)
    pending: dict[str, Callable[[], bool]] = field(default_factory=dict)
    """Object -> whether its timer has finished (a cooking patty, a filling pot)."""
    reserved: set[str] = field(default_factory=set)
    """Stations nothing may be parked on (the dishes' and bowls' tables)."""

    # -- reading the state ---------------------------------------------------------------

    def has(self, *atom: str) -> bool:
        return atom in self.state.atoms

    def find(self, predicate: str, *known: str) -> list[Atom]:
        n = len(known)
        return sorted(a for a in self.state.atoms if a[0] == predicate and a[1 : 1 + n] == known)

    @property
    def robot(self) -> str:
        return self.state.table.by_type["player"][0]

    def loc(self) -> str:
        return self.find("loc", self.robot)[0][2]

    def held(self) -> str | None:
        for predicate in ("has_item", "has_container"):
            found = self.find(predicate, self.robot)
            if found:
                return found[0][2]
        return None

    def station_of(self, obj: str) -> str | None:
        found = self.find("item_at", obj) or self.find("container_at", obj)
        return found[0][2] if found else None

    def located(self, obj: str, name: str) -> str:
        """The station of ``obj``; the plan is stuck (``{name} is nowhere``) without one."""
        where = self.station_of(obj)
        if where is None:
            raise _Stuck(f"{name} is nowhere")
        return where

    def stations(self, kind: str) -> list[str]:
        return [s for s in self.state.table.by_type["station"] if self.has(kind, s)]

    def top_at(self, station: str) -> str | None:
        for atom in self.find("item_at"):
            if atom[2] == station and self.has("clear", atom[1]):
                return atom[1]
        return None

    def busy(self) -> set[str]:
        """Stations holding something whose timer still runs."""
        return {s for obj in self.pending if (s := self.station_of(obj)) is not None}

    # -- acting ----------------------------------------------------------------------------

    def do(self, name: str, **params: str) -> None:
        for g in groundings(self.state):
            if g.action.name == name and all(g.binding.get(k) == v for k, v in params.items()):
                self.state = apply_grounding(self.state, g)
                self.steps.append(g.text)
                if len(self.steps) > MAX_STEPS:
                    raise _Stuck("too long")
                return
        raise _Stuck(f"no {name} {params}")

    def goto(self, station: str) -> None:
        here = self.loc()
        if here != station:
            self.do("move", s1=here, s2=station)

    def wait_for(self, obj: str) -> None:
        done = self.pending.get(obj)
        if done is None:
            return
        for _ in range(_WAITS):
            if done():
                break
            self.do("wait")
        else:
            raise _Stuck(f"{obj} never finished")
        del self.pending[obj]

    def park(self, avoid: Iterable[str] = ()) -> None:
        """Put down what the robot holds where no one needs the station."""
        held = self.held()
        if held is None:
            return
        in_use = self.busy() | set(avoid)
        blocked = self.reserved | in_use
        sinks = set(self.stations("issink"))
        free = [s for s in self.state.table.by_type["station"]
                if self.has("station_empty", s) and s not in in_use]  # fmt: skip
        free.sort(key=lambda s: (s in self.reserved, not self.has("istable", s), s in sinks))
        if free and (free[0] not in self.reserved or self.has("has_container", self.robot, held)):
            self.put(free[0])
            return
        if self.has("has_item", self.robot, held):
            for atom in self.find("item_at"):
                if atom[2] not in blocked and self.has("clear", atom[1]):
                    self.put(atom[2])
                    return
        raise _Stuck(f"nowhere to put {held}")

    def take(self, obj: str, avoid: Iterable[str] = ()) -> None:
        """Get ``obj`` into the robot's hand, lifting whatever is stacked on it."""
        if self.held() == obj:
            return
        self.wait_for(obj)
        where = self.located(obj, obj)
        keep_off = {where, *avoid}
        self.park(keep_off)
        if self.has("container_at", obj, where):
            self.goto(where)
            self.do("pick-up-container", c1=obj)
            return
        while not self.has("clear", obj):
            top = self.top_at(where)
            if top is None:
                raise _Stuck(f"cannot reach {obj}")
            self.wait_for(top)
            self.goto(where)
            self.do("unstack", i1=top)
            self.park(keep_off)
        self.goto(where)
        if self.has("item_on", obj, where):
            self.do("pick-up-item", i1=obj)
            return
        self.do("unstack", i1=obj)

    def put(self, station: str) -> None:
        """Put what the robot holds on ``station`` (on top of its stack if it has one)."""
        held = self.held()
        self.goto(station)
        if self.has("has_container", self.robot, held or ""):
            self.do("place-container", s1=station)
            return
        if self.has("station_empty", station):
            self.do("place-item", s1=station)
            return
        top = self.top_at(station)
        if top is None:
            raise _Stuck(f"cannot put anything on {station}")
        self.do("stack", i2=top)

    def clear_station(self, station: str, keep: str | None = None) -> None:
        """Lift everything off ``station`` (down to ``keep``, its bottom item, if given)."""
        for _ in range(MAX_STEPS):
            top = self.top_at(station)
            container = self.find("container_at")
            pot = next((a[1] for a in container if a[2] == station), None)
            target = pot or top
            if target is None or target == keep:
                return
            self.take(target, avoid={station})
            self.park({station})
        raise _Stuck(f"cannot clear {station}")

    def free_station(self, kind: str) -> str:
        """A station of ``kind`` with nothing on it (cleared if need be)."""
        options = [s for s in self.stations(kind) if s not in self.reserved]
        if not options:
            raise _Stuck(f"no {kind}")
        for s in options:
            if self.has("station_empty", s):
                return s
        idle = [s for s in options if s not in self.busy()] or options
        station = idle[0]
        for obj in list(self.pending):
            if self.station_of(obj) == station:
                self.wait_for(obj)
        self.clear_station(station)
        return station

    # -- the recipe -------------------------------------------------------------------------

    def cook(self) -> None:
        goal = self.state.goal
        needs = goal_needs(goal)
        chosen = _choose(self, goal, needs)
        self.reserved = {chosen[v] for v in _table_vars(needs) if v in chosen}
        pots = [self.start_soup() for _ in sorted(needs.meals)]
        items = sorted(needs.items.values(), key=lambda n: (not (n.cook or n.fry), n.var))
        for need in items:
            item = chosen.get(need.var)
            if item is not None:
                for how in _order(need, fryable=self.has("isfryable", item)):
                    self.process(item, how)
        for meal, pot in zip(sorted(needs.meals), pots, strict=True):
            self.finish_soup(chosen, needs, meal, pot)
        for table in sorted({n.table for n in needs.items.values() if n.table is not None}):
            if table in chosen:
                self.build(chosen, needs, table)
        self.park()

    def process(self, item: str, how: str) -> None:
        done = (_DONE[how], item)
        if self.has(*done) or item in self.pending:
            return
        kind = _STATION[how]
        where = self.station_of(item)
        ready = (where is not None and self.has(kind, where) and self.has("item_on", item, where)
                 and self.has("clear", item))  # fmt: skip
        if ready and where is not None:
            station = where
        else:
            station = self.free_station(kind)
            self.take(item, avoid={station})
            self.put(station)
        self.park()
        self.goto(station)
        if how == "cut":
            for _ in range(_WAITS):
                if self.has(*done):
                    return
                self.do("cut", i1=item)
            raise _Stuck(f"{item} never cut")
        self.do(how, i1=item)
        self.pending[item] = lambda: self.has(*done)

    def start_soup(self) -> str:
        """Fill a pot and put it on to boil (a pot with water already in it is used first)."""
        pots = [c for c in self.state.table.by_type.get("container", ()) if self.has("ispot", c)]
        if not pots:
            raise _Stuck("no pot")
        pot = next((p for p in pots if self._water(p)), pots[0])
        if self.has("container_empty", pot):
            sink = self.free_station("issink")
            self.take(pot, avoid={sink})
            self.put(sink)
            self.do("fill-pot", c1=pot)
            self.pending[pot] = lambda: self._water(pot) is not None
        self.wait_for(pot)
        stove = self.free_station("isstove")
        self.take(pot, avoid={stove})
        self.put(stove)
        water = self._water(pot)
        if water is None:
            raise _Stuck("no water")
        self.do("boil-water", c1=pot)
        self.pending[pot] = lambda: self.has("isboiling", water)
        return pot

    def finish_soup(self, chosen: dict[int, str], needs: GoalNeeds, meal: int, pot: str) -> None:
        water = self._water(pot) or ""
        for need in sorted(needs.items.values(), key=lambda n: n.var):
            item = chosen.get(need.var)
            if need.final == "added" and need.meal == meal and item:
                self.add(item, pot, water)
        self.wait_for(pot)
        bowl_var = needs.meals[meal].bowl
        bowl = chosen.get(bowl_var) if bowl_var is not None else None
        if bowl is None:
            return
        self.take(pot)
        self.goto(self.located(bowl, "the bowl"))
        self.do("fill-bowl", c1=bowl, c2=pot)
        self.park()
        table_var = needs.bowls[bowl_var].table if bowl_var in needs.bowls else None
        table = chosen.get(table_var) if table_var is not None else None
        if table is not None and self.station_of(bowl) != table:
            self.clear_station(table)
            self.take(bowl, avoid={table})
            self.put(table)

    def add(self, item: str, pot: str, water: str) -> None:
        if self.has("addedto", item, water):
            return
        self.take(item)
        self.goto(self.located(pot, "the pot"))
        self.do("add-to", i1=item, c1=pot)

    def build(self, chosen: dict[int, str], needs: GoalNeeds, table_var: int) -> None:
        table = chosen[table_var]
        layers = _layers([n for n in needs.items.values() if n.table == table_var])
        items = [chosen[n.var] for n in layers if n.var in chosen]
        bottom = items[0] if layers and layers[0].final == "on" and items else None
        keep = bottom if bottom is not None and self.has("item_on", bottom, table) else None
        self.park({table})
        self.clear_station(table, keep=keep)
        for item in items:
            if item == keep:
                continue
            self.take(item, avoid={table})
            self.put(table)

    def _water(self, pot: str) -> str | None:
        found = [a[1] for a in self.find("in") if a[2] == pot]
        return found[0] if found else None


def _order(need: ItemNeed, *, fryable: bool) -> list[str]:
    """The processes an item goes through, timed ones first.

    What only cutting makes fryable (potatoes into fries) is cut before it is fried.
    """
    if need.fry and not fryable:
        return ["cut", "fry"] + (["cook"] if need.cook else [])
    return [how for how in ("cook", "fry", "cut") if getattr(need, how)]


def _table_vars(needs: GoalNeeds) -> set[int]:
    tables = {n.table for n in needs.items.values() if n.table is not None}
    return tables | {b.table for b in needs.bowls.values() if b.table is not None}


def _layers(dish: list[ItemNeed]) -> list[ItemNeed]:
    """A dish's items bottom to top: the one on the table, the middle in ``atop`` order, the top."""
    order: list[ItemNeed] = [n for n in dish if n.final == "on"]
    rest = [n for n in dish if n.final != "on"]
    while rest:
        placed = {n.var for n in order}
        ready = [n for n in rest if n.final != "atop" or n.below in placed or n.below is None]
        ready = ready or rest
        pick = min(ready, key=lambda n: (n.clear, n.var))
        order.append(pick)
        rest.remove(pick)
    return order


def _choose(kitchen: _Kitchen, goal: Goal, needs: GoalNeeds) -> dict[int, str]:
    """Objects for the goal's item, container and table variables (distinct per argument)."""
    kind = [TYPE_OF_BASE.get(goal.group_names[g], "") for g in goal.groups]
    used: dict[int, set[str]] = {}
    chosen: dict[int, str] = {}

    def pick(v: int, score: Callable[[str], tuple[int, ...]]) -> None:
        taken = used.setdefault(goal.groups[v], set())
        options = [o for o in goal.domains[v] if o not in taken]
        if options:
            chosen[v] = min(options, key=lambda o: (*score(o), goal.domains[v].index(o)))
            taken.add(chosen[v])

    def item_score(need: ItemNeed) -> Callable[[str], tuple[int, ...]]:
        def score(o: str) -> tuple[int, ...]:
            wanted = [h for h in _DONE if getattr(need, h) and not kitchen.has(_DONE[h], o)]
            unable = sum(not any(kitchen.has(p, o) for p in _ABLE[h]) for h in wanted)
            return (unable, len(wanted), not kitchen.has("clear", o))

        return score

    for need in sorted(needs.items.values(), key=lambda n: n.var):
        if kind[need.var] == "item":
            pick(need.var, item_score(need))
    for v in sorted(needs.bowls):
        if kind[v] == "container":
            pick(v, lambda o: ())
    bottoms = {n.table: chosen.get(n.var) for n in needs.items.values() if n.final == "on"}
    for t in sorted(_table_vars(needs)):
        bottom = bottoms.get(t)

        def table_score(s: str, bottom: str | None = bottom) -> tuple[int, ...]:
            holds = bottom is not None and kitchen.has("item_on", bottom, s)
            crowd = sum(1 for a in kitchen.find("item_at") if a[2] == s)
            crowd += sum(1 for a in kitchen.find("container_at") if a[2] == s)
            return (not holds, crowd)

        pick(t, table_score)
    return chosen
