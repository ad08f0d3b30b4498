"""An admissible lower bound on the steps from a state to the goal (for the expert's A*).

It reads the goal literals of the upstream domain (``item_on``, ``item_at``, ``atop``,
``clear``, ``addedto``, ``iscut``, ``iscooked``, ``isfried``, ``container_at``, ``in``,
``isboiling``; others are ignored, which only weakens it) and counts work that every plan must
still do:

* **Actions on each goal object.** One robot holds one thing, so moving an object from one
  station to another is a *leg*: pick up, at least one move while holding it, put down (3
  steps; 1 or 2 if it is already held). Cutting needs a cutting board and ``3 - cuts so far``
  Cut actions; cooking a stove, frying a fryer (each 1 action, 0 if its timer already runs);
  a soup needs a pot filled at a sink, boiled on a stove and poured into the bowl.
* **Moves between objects.** After the robot finishes with one object, the next object is on
  another station (a station holds one thing or one stack), so each further object costs one
  more move; the exception, adding an item into the pot and then handling the pot, is not
  counted. If the robot holds nothing and its station is empty, it must move first.
* **Stacks.** A dish is one column on its table: its bottom item directly on the table, its
  top item (the one that must be clear) last. Of what stands at a table now, only a bottom
  part can stay; items above it must be lifted and put back (2 steps), and if even the bottom
  must go, everything there leaves and comes back (6 steps).
* **Blockers.** Something no goal variable wants that the robot holds must be put down; if
  every board (stove, fryer, sink) that work needs holds such things, one must be cleared.
* **Timers.** Cooking, frying, filling and boiling finish 3 steps after the action step; the
  steps before a timer can start, the wait and the steps after it bound the plan from below.
  While an object waits on a timer it has yet to start, the robot either idles (3 steps) or
  works elsewhere and must come back to it (one more move between objects): 1 step at least.

The goal's variables are chosen to minimise the count, in two relaxations whose larger value
is used: per dish (tables distinct, objects distinct within a dish) and per argument name
(objects distinct across the goal, each variable on a table its dish could use). The bound is
the larger of that count and the longest timer chain. ``None`` means the goal is unreachable
(e.g. an item that must be cut was already added to the soup).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

from harecap.envs.robotouille.effects import Effect, split_name
from harecap.envs.robotouille.goal import Goal
from harecap.envs.robotouille.problem import TYPE_OF_BASE
from harecap.envs.robotouille.state import State

Heuristic = Callable[[State], int | None]
"""Maps a state to a lower bound on the steps to the goal, or ``None`` if unreachable."""

INF = 1 << 20
TICKS_AFTER_START = 3
"""Steps after a timed action until its result shows (the action's own step ticks once)."""
CUTS = 3

_PROCESS_STATION = {"cut": "board", "cook": "stove", "fry": "fryer"}
_PRODUCT = {"cook": "iscooked", "fry": "isfried"}
_REQUIRED_ACTIONS = {"move", "pick-up-item", "place-item", "cut", "cook", "fry", "fill-pot",
                     "boil-water", "add-to", "fill-bowl", "stack", "unstack"}  # fmt: skip


def make_heuristic(state: State) -> Heuristic:
    """The lower bound for ``state``'s goal, or the zero heuristic for an unknown domain."""
    names = {a.name for a in state.domain.actions}
    if not names >= _REQUIRED_ACTIONS:
        return lambda s: 0
    return GoalBound(state.goal)


# --------------------------------------------------------------------------- goal structure


@dataclass(slots=True)
class _ItemNeed:
    var: int
    cut: bool = False
    cook: bool = False
    fry: bool = False
    final: str = "none"
    """``none``, ``on`` (directly on the table), ``at`` (at the table), ``atop``, ``added``."""
    table: int | None = None
    """The table variable it ends at (through ``atop`` chains)."""
    below: int | None = None
    meal: int | None = None
    clear: bool = False
    """The goal wants nothing on top of it (the top of a sandwich)."""


@dataclass(slots=True)
class _MealNeed:
    var: int
    boiling: bool = False
    bowl: int | None = None


@dataclass(slots=True)
class _BowlNeed:
    var: int
    table: int | None = None


@dataclass(slots=True)
class _Structure:
    items: dict[int, _ItemNeed] = field(default_factory=dict)
    meals: dict[int, _MealNeed] = field(default_factory=dict)
    bowls: dict[int, _BowlNeed] = field(default_factory=dict)

    def item(self, v: int) -> _ItemNeed:
        return self.items.setdefault(v, _ItemNeed(v))

    def meal(self, v: int) -> _MealNeed:
        return self.meals.setdefault(v, _MealNeed(v))

    def final(self, v: int, how: str, **links: int) -> None:
        need = self.item(v)
        if _STRENGTH[how] >= _STRENGTH[need.final]:
            need.final = how
            for k, value in links.items():
                setattr(need, k, value)


_STRENGTH = {"none": 0, "at": 1, "atop": 2, "on": 3, "added": 4}
_FLAG = {"iscut": "cut", "iscooked": "cook", "isfried": "fry", "clear": "clear"}


def _read_literal(st: _Structure, predicate: str, vs: tuple[int, ...], kind: str) -> None:
    if kind == "item":
        if predicate in ("item_on", "item_at"):
            st.final(vs[0], "on" if predicate == "item_on" else "at", table=vs[1])
        elif predicate == "atop":
            st.final(vs[0], "atop", below=vs[1])
        elif predicate == "addedto":
            st.final(vs[0], "added", meal=vs[1])
        elif predicate in _FLAG:
            setattr(st.item(vs[0]), _FLAG[predicate], True)
    elif kind == "container" and predicate == "container_at":
        st.bowls.setdefault(vs[0], _BowlNeed(vs[0])).table = vs[1]
    elif kind == "meal" and predicate == "in":
        st.meal(vs[0]).bowl = vs[1]
    elif kind == "meal" and predicate == "isboiling":
        st.meal(vs[0]).boiling = True


def _structure(goal: Goal) -> _Structure:
    kind = [TYPE_OF_BASE.get(goal.group_names[g], "") for g in goal.groups]
    st = _Structure()
    for lit in goal.literals:
        if lit.variables:
            _read_literal(st, lit.predicate, lit.variables, kind[lit.variables[0]])
    for need in st.items.values():
        if need.final == "atop":
            need.table = _table_of(st, need.below, set())
    return st


def _table_of(st: _Structure, v: int | None, seen: set[int]) -> int | None:
    if v is None or v in seen or v not in st.items:
        return None
    seen.add(v)
    need = st.items[v]
    if need.final in ("on", "at"):
        return need.table
    if need.final == "atop":
        return _table_of(st, need.below, seen)
    return None


# --------------------------------------------------------------------------- state view


@dataclass(frozen=True, slots=True)
class _Timer:
    progress: int
    station: str
    running: bool


class _View:
    """What the bound needs to know about a state, read once."""

    def __init__(self, state: State, bases: dict[str, str]) -> None:
        self.bases = bases
        """Name -> base name (``table3`` -> ``table``), shared between states."""
        self.prepaid: dict[str, int] = {}
        """Steps already charged for moving an object off a needed station."""
        self.robot_at = ""
        self.held = ""
        self.station_of: dict[str, str] = {}
        self.direct: set[str] = set()
        self.below: dict[str, str] = {}
        self.added: dict[str, str] = {}
        self.container_of_meal: dict[str, str] = {}
        self.flags: set[tuple[str, str]] = set()
        self.bottom: dict[str, str] = {}
        """Station -> the item directly on it, or the container on it."""
        for atom in state.atoms:
            self._read_atom(atom)
        self.occupied = set(self.station_of.values())
        self.exists = set(state.table.position)
        self.stations = [o.name for o in state.objects if o.type == "station"]
        self.on_station: dict[str, list[str]] = {}
        for o, station in self.station_of.items():
            self.on_station.setdefault(station, []).append(o)
        above = {low: up for up, low in self.below.items()}
        self.columns: dict[str, list[str]] = {}
        """Station -> its items from bottom to top."""
        for station, bottom in self.bottom.items():
            if bottom in self.direct:
                column = [bottom]
                while column[-1] in above:
                    column.append(above[column[-1]])
                self.columns[station] = column
        self.cuts: dict[str, int] = {}
        self.timers: dict[tuple[str, str], _Timer] = {}
        for e in state.effects:
            self._read_effect(e, state)

    def _read_atom(self, atom: tuple[str, ...]) -> None:
        p = atom[0]
        if p == "loc":
            self.robot_at = atom[2]
        elif p in ("has_item", "has_container"):
            self.held = atom[2]
        elif p == "item_at":
            self.station_of[atom[1]] = atom[2]
        elif p == "container_at":
            self.station_of[atom[1]] = atom[2]
            self.bottom[atom[2]] = atom[1]
        elif p == "item_on":
            self.direct.add(atom[1])
            self.bottom[atom[2]] = atom[1]
        elif p == "atop":
            self.below[atom[1]] = atom[2]
        elif p == "addedto":
            self.added[atom[1]] = atom[2]
        elif p == "in":
            self.container_of_meal[atom[1]] = atom[2]
        elif len(atom) == 2:
            self.flags.add((p, atom[1]))

    def _read_effect(self, e: Effect, state: State) -> None:
        if e.completed:
            return
        if e.kind == "repetitive" and any(a[0] == "iscut" for a, _ in e.fx):
            self.cuts[e.arg] = max(self.cuts.get(e.arg, 0), e.progress)
            return
        if e.kind != "conditional" or not e.nested or e.nested[0].kind != "delayed":
            return
        delayed = e.nested[0]
        products = [a[0] for a, value in delayed.fx if value]
        if any(n.kind == "creation" for n in delayed.nested):
            products.append("create")
        running = all((a in state.atoms) == want for a, want in e.conditions)
        station = e.conditions[0][0][-1] if e.conditions else ""
        for product in products:
            key = (e.arg, product)
            old = self.timers.get(key)
            new = _Timer(delayed.progress, station, running)
            if old is None or (new.running, new.progress) > (old.running, old.progress):
                self.timers[key] = new

    def flag(self, predicate: str, name: str) -> bool:
        return (predicate, name) in self.flags

    def kind(self, station: str) -> str:
        base = self.bases.get(station)
        if base is None:
            base = self.bases[station] = split_name(station)[0]
        return base

    def on_kind(self, o: str, kind: str) -> bool:
        """Whether ``o`` stands directly on a station of ``kind``."""
        at = self.station_of.get(o)
        return at is not None and o in self.direct and self.kind(at) == kind

    def accepts(self, kind: str) -> Callable[[str], bool]:
        return lambda s: self.kind(s) == kind

    def stations_holding(self, kind: str) -> set[str]:
        """Stations where an object of base name ``kind`` (``pot``, ``bowl``) stands."""
        return {s for o, s in self.station_of.items() if self.kind(o) == kind}

    def pots(self) -> list[str]:
        return sorted(o for o in self.exists if self.kind(o) == "pot")


# --------------------------------------------------------------------------- the bound


@dataclass(slots=True)
class _Blockers:
    extra: int = 0
    """Steps to clear needed stations, charged once."""
    prepaid: dict[str, int] = field(default_factory=dict)
    """Goal object -> steps already charged in ``extra`` and taken off its costs."""
    stuck_tops: set[tuple[int, str]] = field(default_factory=set)
    """(top variable, object) pairs that need a second leg."""


ItemCost = Callable[..., int]
"""``(variable, object, table, placement="auto") -> steps`` (+1 per object that needs any)."""


class GoalBound:
    """The admissible lower bound of this module for one goal."""

    def __init__(self, goal: Goal) -> None:
        self.goal = goal
        self.bases: dict[str, str] = {}
        self.structure = st = _structure(goal)
        tables = {n.table for n in st.items.values()} | {b.table for b in st.bowls.values()}
        self.dishes = sorted(t for t in tables if t is not None)
        self.members = {
            key: _by_group(goal, (n.var for n in st.items.values() if n.table == key))
            for key in [*self.dishes, None]
        }
        """Per dish (``None``: no table), the item variables grouped by argument name."""
        self.groups = _by_group(goal, st.items)
        """Item variables grouped by argument name, over the whole goal."""
        self.keepers = {d: self._keepers(d) for d in self.dishes}
        """Per dish, the objects that may stay at the bottom of its table."""
        self.has_on = {
            d: any(n.table == d and n.final == "on" for n in st.items.values()) for d in self.dishes
        }
        self.goal_objects = frozenset(o for v in [*st.items, *st.bowls] for o in goal.domains[v])
        self.soup_items = frozenset(
            o for n in st.items.values() if n.final == "added" for o in goal.domains[n.var]
        )
        self.tops = {
            d: [v for vs in self.members[d] for v in vs if st.items[v].clear] for d in self.dishes
        }

    def _keepers(self, dish: int) -> frozenset[str]:
        st = self.structure
        ons = [n.var for n in st.items.values() if n.table == dish and n.final == "on"]
        bowls = [b.var for b in st.bowls.values() if b.table == dish]
        return frozenset(o for v in [*ons, *bowls] for o in self.goal.domains[v])

    def __call__(self, state: State) -> int | None:
        view = _View(state, self.bases)
        longest = self._longest_timer_chain(view)
        blockers = self._blockers(view)
        view.prepaid = blockers.prepaid
        shared = self._shared(view, blockers)
        if longest is None or shared is None:
            return None
        item_cost = self._item_cost_function(view, blockers)
        by_dish = self._by_dish(view, item_cost)
        if by_dish is None:
            return None
        total = shared + max(by_dish, self._by_argument(view, item_cost))
        if total >= INF:
            return None
        if total:
            total -= 1  # N objects need N - 1 moves between them
            if not view.held and view.robot_at not in view.occupied:
                total += 1  # the robot must move before it can touch anything
        return max(total, longest)

    def _item_cost_function(self, view: _View, blockers: _Blockers) -> ItemCost:
        items = self.structure.items
        memo: dict[tuple[int, str, str | None, str], int] = {}
        prepaid = blockers.prepaid

        def item_cost(v: int, o: str, table: str | None, placement: str = "auto") -> int:
            # Only a table the item stands at (or the robot holding it stands at) matters.
            if table is not None and view.station_of.get(o) != table:
                placement = "auto"
                if view.held != o or view.robot_at != table:
                    table = None
            key = (v, o, table, placement)
            found = memo.get(key)
            if found is None:
                need = items[v]
                cost = _item_bounds(view, o, need, table, *self._links(need), placement)[0]
                if cost and need.clear and (v, o) in blockers.stuck_tops:
                    cost += 3  # a second leg: it must rest elsewhere until the dish is ready
                found = cost + (1 if cost and need.final != "added" else 0)
                if o in prepaid and found < INF:
                    found = max(found - prepaid[o], 0)
                memo[key] = found
            return found

        return item_cost

    def _links(self, need: _ItemNeed) -> tuple[Sequence[str], Sequence[str]]:
        """Candidates of the item the need sits on (``atop``) and of its meal (``addedto``)."""
        below = self.goal.domains[need.below] if need.below is not None else ()
        meals = self.goal.domains[need.meal] if need.meal is not None else ()
        return below, meals

    def _longest_timer_chain(self, view: _View) -> int | None:
        longest = 0
        for need in self.structure.items.values():
            below, meals = self._links(need)
            path = min(
                _item_bounds(view, o, need, None, below, meals)[1]
                for o in self.goal.domains[need.var]
            )
            if path >= INF:
                return None
            longest = max(longest, path)
        for meal in self.structure.meals.values():
            soup = _soup(view, self.goal.domains[meal.var], meal)
            if soup is None:
                return None
            longest = max(longest, soup[1])
        return longest

    def _shared(self, view: _View, blockers: _Blockers) -> int | None:
        """Work outside dishes: bowls without a table, soups, blockers."""
        goal = self.goal
        st = self.structure
        shared = 0
        for bowl in st.bowls.values():
            if bowl.table is None:
                shared += min(_bowl_charge(view, b, None) for b in goal.domains[bowl.var])
        for meal in st.meals.values():
            soup = _soup(view, goal.domains[meal.var], meal)
            if soup is None:
                return None
            shared += _charged(soup[0])
        shared += blockers.extra
        held = view.held
        if held and held not in self.goal_objects and not (st.meals and _is_pot(held)):
            shared += 2  # put down what no goal wants (1), then move on to the next object (1)
        return shared

    def _needed_kinds(self, view: _View) -> dict[str, set[int | None]]:
        """Station kinds some variable needs whatever object it takes.

        Each kind maps to the dishes (table variables; ``None`` for soups and loose items)
        that need it.
        """
        goal = self.goal
        needed: dict[str, set[int | None]] = {}
        for need in self.structure.items.values():
            for kind in ("board", "stove", "fryer"):
                if all(_needs_station(view, o, need, kind) for o in goal.domains[need.var]):
                    needed.setdefault(kind, set()).add(need.table)
        for meal in self.structure.meals.values():
            for kind in _soup_stations(view, goal.domains[meal.var], meal):
                needed.setdefault(kind, set()).add(None)
        return needed

    def _blockers(self, view: _View) -> _Blockers:
        """What stands in the way on stations that work needs.

        A kind is needed when some variable needs it whatever object it takes (cutting needs
        a board, cooking or boiling a stove, frying a fryer, filling a sink) and the object is
        not on such a station already. If every station of the kind is occupied:

        * with one such station, everything on it that does not itself need it must leave
          first. For an object no goal variable wants that is a leg (3) and one more object
          to visit (1); for a goal object the same steps are paid now and taken off its
          costs, which include that leg. A dish's top item standing there cannot go to its
          final place before the dish's processed item: it needs a second leg (3).
        * with several, if none holds a goal object, one thing must be carried away (4).
        """
        found = _Blockers()
        for kind, dishes in self._needed_kinds(view).items():
            stations = [s for s in view.stations if view.kind(s) == kind]
            if not stations or any(t not in view.occupied for t in stations):
                continue
            if len(stations) > 1:
                if not any(
                    o in self.goal_objects or _is_pot(o)
                    for t in stations
                    for o in view.on_station.get(t, ())
                ):
                    found.extra += 4
                continue
            for o in view.on_station.get(stations[0], ()):
                if _is_pot(o) or self._wants_station(view, o, kind):
                    continue
                if o not in self.goal_objects:
                    found.extra += 4
                    continue
                # An item that goes into the soup may not cost a move to the next object.
                leg = 3 if o in self.soup_items else 4
                found.extra += leg
                found.prepaid[o] = found.prepaid.get(o, 0) + leg
                for d in dishes:
                    if d is not None:
                        found.stuck_tops.update((v, o) for v in self.tops[d])
        return found

    def _wants_station(self, view: _View, o: str, kind: str) -> bool:
        """Whether goal object ``o`` itself may still need processing on ``kind``."""
        return any(
            o in self.goal.domains[need.var] and _needs_processing(view, o, need, kind)
            for need in self.structure.items.values()
        )

    def _by_dish(self, view: _View, item_cost: ItemCost) -> int | None:
        """Item and bowl work with each dish's table chosen jointly.

        Objects are distinct within a dish, tables distinct between dishes.
        """
        goal = self.goal
        total = sum(
            _match_min(vs, goal.domains[vs[0]], lambda v, o: item_cost(v, o, None))
            for vs in self.members[None]
        )
        if not self.dishes:
            return total
        options = [self._dish_options(view, d, item_cost) for d in self.dishes]
        best = _assign(goal, self.dishes, options)
        return None if best is None else total + best

    def _by_argument(self, view: _View, item_cost: ItemCost) -> int:
        """Item and bowl work with objects distinct across the whole goal.

        Each variable picks its own table among those its dish could use (a table whose
        bottom can stay, the robot's, or an empty one).
        """
        goal = self.goal
        st = self.structure
        anchors = {
            d: {t for t, o in view.bottom.items() if o in self.keepers[d]} | {view.robot_at}
            for d in self.dishes
        }

        def cost(v: int, o: str) -> int:
            need = st.items[v]
            best = item_cost(v, o, None)
            if need.table is None:
                return best
            for table in (view.station_of.get(o), view.robot_at):
                if table not in anchors[need.table] or table not in goal.domains[need.table]:
                    continue
                # An item that holds the bottom place of a table cannot be the dish's top.
                bottom = need.final != "on" and self.has_on[need.table]
                placement = "displaced" if bottom and view.bottom.get(table) == o else "auto"
                best = min(best, item_cost(v, o, table, placement))
            return best

        total = sum(_match_min(vs, goal.domains[vs[0]], cost) for vs in self.groups)
        for bowl in st.bowls.values():
            if bowl.table is not None:
                total += min(
                    _bowl_charge(view, b, t)
                    for b in goal.domains[bowl.var]
                    for t in (None, view.station_of.get(b), view.robot_at)
                    if t is None or t in goal.domains[bowl.table]
                )
        return total

    def _dish_options(
        self, view: _View, dish: int, item_cost: ItemCost
    ) -> list[tuple[int, str | None]]:
        """(cost, table) per table the dish can use (lower bounds).

        Only a table whose bottom can stay, or where the robot stands holding something, can
        be cheaper than an empty table; any other table costs at least as much as an empty
        one (what stands there must go), so the empty-table cost bounds it from below.
        """
        goal = self.goal
        bowls = [b for b in self.structure.bowls.values() if b.table == dish]
        spots = {t for t, o in view.bottom.items() if o in self.keepers[dish]}
        if view.held:
            spots.add(view.robot_at)
        out: list[tuple[int, str | None]] = []
        empty: int | None = None
        for table in goal.domains[dish]:
            if table in spots:
                cost = self._dish_at(view, dish, table, item_cost)
            else:
                if empty is None:
                    empty = self._dish_at(view, dish, None, item_cost)
                cost = empty
            cost += sum(
                min(_bowl_charge(view, o, table) for o in goal.domains[b.var]) for b in bowls
            )
            out.append((cost, table))
        return out

    def _dish_at(self, view: _View, dish: int, table: str | None, item_cost: ItemCost) -> int:
        """The dish's item work if it is built at ``table`` (``None``: an empty table).

        The items standing at the table form a column. Some bottom part of it may stay (its
        bottom must be able to stay); everything above must be lifted and put back (2 steps
        each), or, if even the bottom must go, taken away and brought back (6 steps). The top
        of the dish (the item that must be clear) can stay only as the last item of a
        complete dish.
        """
        column = view.columns.get(table, []) if table is not None else []
        best = INF
        for keep in range(len(column) + 1):
            if keep and (not self.has_on[dish] or column[0] not in self.keepers[dish]):
                break
            best = min(best, self._dish_keeping(dish, table, column, keep, item_cost))
            if keep:
                best = min(best, self._complete(dish, column[:keep], table, item_cost))
        if table is not None and not column and self._blocked(view, dish, table):
            occupant = view.bottom[table]
            if occupant not in self.goal_objects and not _is_pot(occupant):
                best += 4  # a container no goal wants must be carried away
        return best

    def _dish_keeping(
        self,
        dish: int,
        table: str | None,
        column: Sequence[str],
        keep: int,
        item_cost: ItemCost,
    ) -> int:
        """The dish's item work at ``table`` if the bottom ``keep`` items of its column stay."""
        kept = set(column[:keep])
        lifted = set(column[keep:])
        placement = "displaced" if keep == 0 else "lifted"
        base = column[0] if keep else None
        items = self.structure.items

        def cost(v: int, o: str) -> int:
            need = items[v]
            if base is not None and need.final == "on":
                # The item directly on the table stays: it is the dish's bottom.
                return 0 if o == base and item_cost(v, o, table) == 0 else INF
            if o in kept:
                if need.clear or o == base:
                    return INF
                return 0 if item_cost(v, o, table) == 0 else INF
            if o in lifted:
                return item_cost(v, o, table, placement)
            return item_cost(v, o, table)

        total = sum(_match_min(vs, self.goal.domains[vs[0]], cost) for vs in self.members[dish])
        # Lifted objects no goal variable wants: put aside (2), or taken away when even the
        # bottom goes (a leg and one more object to visit: 4).
        return total + sum(4 if keep == 0 else 2 for o in lifted if o not in self.goal_objects)

    def _complete(
        self, dish: int, kept: Sequence[str], table: str | None, item_cost: ItemCost
    ) -> int:
        """0 if the kept column already is the whole dish with its top last, else INF."""
        goal = self.goal
        top = kept[-1]
        tops = self.tops[dish]
        if len(tops) != 1 or top not in goal.domains[tops[0]] or item_cost(tops[0], top, table):
            return INF
        rest = set(kept[:-1])
        items = self.structure.items

        def cost(v: int, o: str) -> int:
            if v == tops[0]:
                return 0 if o == top else INF
            if items[v].final == "on":
                return 0 if o == kept[0] and item_cost(v, o, table) == 0 else INF
            return 0 if o in rest and item_cost(v, o, table) == 0 else INF

        total = sum(_match_min(vs, goal.domains[vs[0]], cost) for vs in self.members[dish])
        return 0 if total == 0 else INF

    def _blocked(self, view: _View, dish: int, table: str) -> bool:
        """Whether what stands at the bottom of ``table`` cannot stay there for ``dish``."""
        occupant = view.bottom.get(table)
        if occupant is None:
            return False
        return occupant not in self.keepers[dish] and (self.has_on[dish] or not _is_pot(occupant))


def _is_pot(name: str) -> bool:
    return split_name(name)[0] == "pot"


def _by_group(goal: Goal, variables: Iterable[int]) -> list[list[int]]:
    groups: dict[int, list[int]] = {}
    for v in variables:
        groups.setdefault(goal.groups[v], []).append(v)
    return list(groups.values())


def _charged(cost: int) -> int:
    """An object's cost plus the move that reaching it takes (counted once per object)."""
    return cost + 1 if cost else 0


def _match_min(vars_: Sequence[int], cands: Sequence[str], cost: Callable[[int, str], int]) -> int:
    """Minimum summed cost over assignments of distinct candidates to ``vars_``."""
    if len(vars_) == 1:
        v = vars_[0]
        return min([cost(v, o) for o in cands], default=INF)
    if len(vars_) == 2:
        v, w = vars_
        first = [(cost(v, o), o) for o in cands]
        second = [(cost(w, o), o) for o in cands]
        return min([a + b for a, o in first if a < INF for b, p in second if p != o], default=INF)
    costs = {(v, o): cost(v, o) for v in vars_ for o in cands}
    return min(
        (
            sum(costs[v, o] for v, o in zip(vars_, chosen, strict=True))
            for chosen in itertools.permutations(cands, len(vars_))
        ),
        default=INF,
    )


def _assign(
    goal: Goal, dishes: Sequence[int], options: Sequence[list[tuple[int, str | None]]]
) -> int | None:
    """Minimum over table choices (distinct within a group) of the dishes' summed costs.

    Only each dish's ``k`` cheapest tables can matter for ``k`` dishes.
    """
    k = len(dishes)
    pruned = [sorted(opts, key=lambda ct: ct[0])[:k] for opts in options]
    best: int | None = None
    for combo in itertools.product(*pruned):
        chosen = [(goal.groups[d], t) for d, (_, t) in zip(dishes, combo, strict=True)]
        if len(set(chosen)) < len(chosen):
            continue
        value = sum(c for c, _ in combo)
        if best is None or value < best:
            best = value
    return best


# --------------------------------------------------------------------------- per object


def _move_to(view: _View, o: str, accept: Callable[[str], bool], ok_now: bool) -> int:
    """Steps to bring ``o`` onto a station that ``accept``s it (the put-down included).

    Already there: 0. Held: put down (1), after a move if the robot's station does not accept.
    At an accepting station but in the wrong spot: pick up and put down (2). Elsewhere: a leg
    of pick up, move, put down (3).
    """
    if view.held == o:
        return 1 if accept(view.robot_at) else 2
    if ok_now:
        return 0
    at = view.station_of.get(o)
    if at is None:
        return INF
    return 2 if accept(at) else 3


def _remaining_ticks(timer: _Timer | None, resumed: bool) -> int:
    """Steps after the step that starts (or resumes) a timer until its result shows.

    A new timer ticks once in its action's step; a paused one in the step that puts its object
    back; a running one has already ticked ``progress`` times.
    """
    if timer is None:
        return TICKS_AFTER_START
    if resumed:
        return TICKS_AFTER_START - timer.progress
    return TICKS_AFTER_START + 1 - timer.progress


def _stages(view: _View, o: str, need: _ItemNeed) -> tuple[bool, list[str]] | None:
    """Whether ``o`` still needs cutting, and its timed processes; None if it never can."""
    cut = need.cut and not view.flag("iscut", o)
    timed: list[str] = []
    for process in ("cook", "fry"):
        if not getattr(need, process) or view.flag(_PRODUCT[process], o):
            continue
        if process == "cook" and not view.flag("iscookable", o):
            return None
        if process == "fry" and not view.flag("isfryable", o):
            if not view.flag("isfryableifcut", o) or view.flag("iscut", o):
                return None
            cut = True
        timed.append(process)
    if cut and not view.flag("iscuttable", o):
        return None
    return cut, timed


def _item_bounds(
    view: _View,
    o: str,
    need: _ItemNeed,
    table: str | None,
    below: Sequence[str],
    meals: Sequence[str],
    placement: str = "auto",
) -> tuple[int, int]:
    """(actions with leg moves, longest timer chain) still needed on item ``o``.

    ``table`` is the station it must end at; ``None`` stands for a table where it is not.
    ``placement`` for an item standing at ``table``: ``auto`` (its own literals decide),
    ``lifted`` (it must be lifted and put back: 2 steps), ``displaced`` (it must leave the
    table and come back: 6 steps).
    """
    stages = _stages(view, o, need)
    if stages is None:
        return INF, INF
    cut, timed = stages
    if o in view.added:
        done = need.final == "added" and view.added[o] in meals
        return (0, 0) if done and not cut and not timed else (INF, INF)
    actions = 0
    path = 0
    moved = False  # has the item left its current spot in this plan?
    first_acts = view.held != o and view.station_of.get(o) != view.robot_at
    if cut:
        actions += _move_to(view, o, view.accepts("board"), view.on_kind(o, "board"))
        actions += CUTS - view.cuts.get(o, 0)
        moved = True
    for i, process in enumerate(timed):
        kind = _PROCESS_STATION[process]
        timer = view.timers.get((o, _PRODUCT[process]))
        if not moved and timer is not None and timer.running:
            first_acts = False  # nothing to do on it until the timer ends
            path = _remaining_ticks(timer, resumed=False)
        else:
            step = 3 if moved else _move_to(view, o, view.accepts(kind), view.on_kind(o, kind))
            start = 0 if timer is not None else 1
            actions += step + start
            path = actions + _remaining_ticks(timer, resumed=timer is not None and start == 0)
            if need.final != "none" or i + 1 < len(timed):
                actions += 1  # the wait: 3 idle steps, or the robot leaves and comes back
        moved = True
    if timed and first_acts:
        path += 1
    if need.final == "none":
        return actions, path
    last = _last_leg(view, o, need, table, below, placement, moved)
    return actions + last, (path + 3 if timed else 0)


def _last_leg(
    view: _View,
    o: str,
    need: _ItemNeed,
    table: str | None,
    below: Sequence[str],
    placement: str,
    moved: bool,
) -> int:
    """Steps to bring ``o`` to its final place (a table, or into the soup)."""
    if moved:
        return 3
    if need.final == "added":
        if view.held == o:
            return 1 + (0 if view.robot_at in view.stations_holding("pot") else 1)
        return 3
    if table is None:
        return 2 if view.held == o else 3
    at_table = view.station_of.get(o) == table
    if placement == "displaced" and at_table:
        return 6
    if placement == "lifted" and at_table:
        return 2
    return _move_to(view, o, lambda s: s == table, _final_ok(view, o, need, table, below))


def _final_ok(view: _View, o: str, need: _ItemNeed, table: str, below: Sequence[str]) -> bool:
    if view.station_of.get(o) != table:
        return False
    if need.final == "on":
        return o in view.direct
    if need.final == "atop":
        return view.below.get(o) in below
    return True


def _bowl_charge(view: _View, b: str, table: str | None) -> int:
    """The bowl's steps plus its move between objects, less what was already paid for it."""
    return max(_charged(_bowl_cost(view, b, table)) - view.prepaid.get(b, 0), 0)


def _bowl_cost(view: _View, b: str, table: str | None) -> int:
    if table is None:
        return 2 if view.held == b else 3
    return _move_to(view, b, lambda s: s == table, view.station_of.get(b) == table)


def _needs_station(view: _View, o: str, need: _ItemNeed, kind: str) -> bool:
    """Whether item ``o`` must still be processed on a station of ``kind`` it is not on."""
    if not _needs_processing(view, o, need, kind):
        return False
    at = view.station_of.get(o)
    return not (at is not None and view.kind(at) == kind)


def _needs_processing(view: _View, o: str, need: _ItemNeed, kind: str) -> bool:
    """Whether item ``o`` must still be processed on a station of ``kind`` for ``need``."""
    if kind == "board":
        wanted = need.cut or (need.fry and not view.flag("isfryable", o))
        done = view.flag("iscut", o)
    elif kind == "stove":
        wanted, done = need.cook, view.flag("iscooked", o) or (o, "iscooked") in view.timers
    elif kind == "fryer":
        wanted, done = need.fry, view.flag("isfried", o) or (o, "isfried") in view.timers
    else:
        return False
    return wanted and not done


def _soup_stations(view: _View, meals: Sequence[str], need: _MealNeed) -> set[str]:
    """Station kinds a soup surely still needs (a sink to fill, a stove to boil)."""
    if not meals:
        return set()
    kinds: set[str] = set()
    pots = view.pots()
    if all(m not in view.exists for m in meals) and not any(
        (p, "create") in view.timers for p in pots
    ):
        if not any(_pot_on(view, p, "sink") for p in pots):
            kinds.add("sink")
        if need.boiling:
            kinds.add("stove")
    elif (
        need.boiling
        and all(not view.flag("isboiling", m) for m in meals)
        and not any((m, "isboiling") in view.timers for m in meals)
        and not any(_pot_on(view, p, "stove") for p in pots)
    ):
        kinds.add("stove")
    return kinds


def _soup(view: _View, meals: Sequence[str], need: _MealNeed) -> tuple[int, int] | None:
    """(actions, longest timer chain) still needed for a meal variable, or None if impossible."""
    found = [b for m in meals if (b := _soup_for(view, m, need)) is not None]
    return min(found) if found else None


def _soup_for(view: _View, m: str, need: _MealNeed) -> tuple[int, int] | None:
    container = view.container_of_meal.get(m)
    in_bowl = container is not None and split_name(container)[0] == "bowl"
    need_bowl = need.bowl is not None and not in_bowl
    need_boil = need.boiling and not view.flag("isboiling", m)
    exists = m in view.exists
    if exists and not need_bowl and not need_boil:
        return 0, 0
    if need_boil and in_bowl and (m, "isboiling") not in view.timers:
        return None  # water in a bowl can only boil through a timer already started
    options = [
        _soup_in_pot(view, m, pot, need_boil, need_bowl)
        for pot in view.pots()
        if not exists or container == pot or in_bowl
    ]
    return min(options) if options else None


def _soup_in_pot(
    view: _View, m: str, pot: str, need_boil: bool, need_bowl: bool
) -> tuple[int, int]:
    """(actions, timer chain) to make, boil and serve meal ``m`` with ``pot``."""
    actions = 0
    path = 0
    moved = False  # has the pot left its current spot in this plan?
    first_acts = view.held != pot and view.station_of.get(pot) != view.robot_at
    if m not in view.exists:
        timer = view.timers.get((pot, "create"))
        if timer is not None and timer.running:
            first_acts = False
            path = _remaining_ticks(timer, resumed=False)
        else:
            step = _move_to(view, pot, view.accepts("sink"), _pot_on(view, pot, "sink"))
            start = 0 if timer is not None else 1
            actions += step + start
            path = actions + _remaining_ticks(timer, resumed=timer is not None)
            if need_boil or need_bowl:
                actions += 1  # the wait: 3 idle steps, or the robot leaves and comes back
        moved = True
    if need_boil:
        timer = view.timers.get((m, "isboiling"))
        if not moved and timer is not None and timer.running:
            first_acts = first_acts and bool(path or actions)
            path += _remaining_ticks(timer, resumed=False)
        else:
            on_stove = _pot_on(view, pot, "stove")
            step = 3 if moved else _move_to(view, pot, view.accepts("stove"), on_stove)
            start = 0 if timer is not None else 1
            actions += step + start
            path += step + start + _remaining_ticks(timer, resumed=start == 0)
            if need_bowl:
                actions += 1  # the wait: 3 idle steps, or the robot leaves and comes back
        moved = True
    if need_bowl:
        if not moved and view.held == pot:
            fill = 1 + (0 if view.robot_at in view.stations_holding("bowl") else 1)
        else:
            fill = 3
        actions += fill
        path += fill
    if first_acts and (actions or path):
        path += 1
    return actions, path


def _pot_on(view: _View, pot: str, kind: str) -> bool:
    at = view.station_of.get(pot)
    return at is not None and view.kind(at) == kind
