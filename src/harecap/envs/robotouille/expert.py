"""The expert: shortest action sequences by A* over the exact engine.

Search nodes are engine states (atoms, objects and active effects with their counters), so a
plan found here replays exactly on :class:`RobotouilleEnv`. Two facts keep the search small:

* **Move macros.** A move only changes where the robot is, and no special effect reads or writes
  that, so "move, move" equals "wait, move" and "move, wait" equals "wait, move". Every plan can
  therefore be rewritten, at the same length, so that each move is directly followed by an
  action that is neither a move nor a wait. The search steps are "one non-move action" (cost 1)
  and "move, then one such action" (cost 2). The rewrite is checked on the loaded domain; if a
  domain breaks it, plain single actions are used.
* **An admissible heuristic** (:mod:`harecap.envs.robotouille.heuristic`): a lower bound on the
  remaining steps from the work each goal object still needs, and from the timers it waits on.

With an admissible heuristic A* returns a shortest plan (``optimal=True``). If the node budget
runs out, the goal's independent parts (one per dish) are reached one after another, each
stage searched with A*; failing that, a weighted A* (``f = g + w h``) finds a plan at most
``w`` times longer than the shortest. :class:`PlanResult` says which search produced the plan
and carries the lower bound the optimal search proved.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from harecap.core import Task
from harecap.envs.robotouille.domain import ActionDef, Domain
from harecap.envs.robotouille.effects import Effect, split_name
from harecap.envs.robotouille.env import parse_task_id
from harecap.envs.robotouille.goal import Goal, find_assignment, index_atoms, restrict_goal
from harecap.envs.robotouille.heuristic import Heuristic, make_heuristic
from harecap.envs.robotouille.instance import load_instance
from harecap.envs.robotouille.state import (
    Grounding,
    State,
    apply,
    apply_grounding,
    groundings,
    is_goal,
    match_action,
)
from harecap.errors import HarecapError

DEFAULT_MAX_NODES = 100_000
"""Expansions before the optimal search gives way to the weighted fallback."""

FALLBACK_WEIGHTS = (1.25, 1.5, 2.0)
"""Weights tried in turn by the fallback (each bounds the plan at ``w`` x the shortest)."""


class NoPlanError(HarecapError):
    """No plan was found within the search budget (or the goal is unreachable)."""


@dataclass(frozen=True, slots=True)
class PlanResult:
    """A plan and how much it is worth."""

    actions: tuple[str, ...]
    optimal: bool
    """True when no shorter plan exists: A* with the admissible heuristic found it, or a
    fallback plan is as long as the lower bound A* proved."""
    weight: float
    """1.0 for an optimal search; ``w > 1`` for a weighted A* plan (length <= w x shortest);
    0.0 for a staged plan (the goal's parts reached one after another, no length bound)."""
    lower_bound: int
    """A proven lower bound on the shortest plan (equals the length when optimal)."""
    expanded: int


def expert_plan(task: Task, data_dir: Path | None = None) -> list[str]:
    """A shortest action sequence for a suite task (see :func:`plan_from`)."""
    name, seed = parse_task_id(task)
    return plan_from(load_instance(name, seed, data_dir).state)


def plan_from(state: State) -> list[str]:
    """A shortest action sequence from ``state`` to the goal.

    When the optimal search exceeds its budget the plan may be longer (see
    :func:`search_plan`, which says whether it is proven shortest).

    Raises:
        NoPlanError: the goal cannot be reached (or no plan was found at all).
    """
    return list(search_plan(state).actions)


def search_plan(
    state: State,
    *,
    max_nodes: int = DEFAULT_MAX_NODES,
    fallback_weights: Sequence[float] = FALLBACK_WEIGHTS,
) -> PlanResult:
    """Search a plan from ``state``: optimal A* first, then the fallbacks.

    Each search may expand ``max_nodes`` nodes. When A* runs out, a staged plan (the goal's
    parts one after another) and a weighted A* plan (the first of ``fallback_weights`` that
    finishes; only the first weight is tried when a staged plan exists) are searched and the
    shorter one is returned, with the lower bound A* proved.

    Raises:
        NoPlanError: every search ran out of nodes, or the goal is unreachable.
    """
    if is_goal(state):
        return PlanResult((), True, 1.0, 0, 0)
    heuristic = make_heuristic(state)
    successors = _successor_function(state.domain)
    found = _astar(state, successors, heuristic, 1.0, max_nodes)
    if found.actions is not None:
        return PlanResult(found.actions, True, 1.0, len(found.actions), found.expanded)
    bound = found.lower_bound
    expanded = found.expanded
    plans: list[tuple[int, bool, float, tuple[str, ...]]] = []
    staged = _staged_plan(state, successors, max_nodes, fallback_weights)
    if staged is not None:
        actions, used = staged
        expanded += used
        plans.append((len(actions), True, 0.0, actions))
    for weight in fallback_weights[:1] if plans else fallback_weights:
        attempt = _astar(state, successors, heuristic, weight, max_nodes)
        expanded += attempt.expanded
        if attempt.actions is not None:
            plans.append((len(attempt.actions), False, weight, attempt.actions))
            break
    if not plans:
        raise NoPlanError(
            f"no plan found within {max_nodes} expansions (proved lower bound {bound} steps)"
        )
    # The shortest; on a tie the weighted plan, whose length comes with a bound.
    _, _, weight, actions = min(plans, key=lambda p: (p[0], p[1]))
    # A plan as long as the bound A* proved is a shortest one, whichever search found it.
    return PlanResult(actions, len(actions) <= bound, weight, bound, expanded)


def shortest_plan(state: State, *, max_nodes: int) -> tuple[str, ...] | None:
    """A shortest plan by A* alone, or ``None`` when ``max_nodes`` expansions do not find it.

    Raises:
        NoPlanError: the goal is unreachable from ``state``.
    """
    if is_goal(state):
        return ()
    found = _astar(state, _successor_function(state.domain), make_heuristic(state), 1.0, max_nodes)
    return found.actions


def staged_plan(
    state: State, *, max_nodes: int = DEFAULT_MAX_NODES, weights: Sequence[float] = FALLBACK_WEIGHTS
) -> tuple[str, ...] | None:
    """A plan reaching the goal's parts one after another (no length guarantee), or None."""
    found = _staged_plan(state, _successor_function(state.domain), max_nodes, weights)
    return None if found is None else found[0]


def goal_parts(goal: Goal) -> list[list[int]]:
    """The goal's literals split into independent parts (e.g. one per dish).

    Two literals are in one part when they share a variable, directly or through others.
    Parts are listed in the order of their first literal.
    """
    parent = list(range(len(goal.domains)))

    def find(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for lit in goal.literals:
        for v in lit.variables[1:]:
            parent[find(v)] = find(lit.variables[0])
    parts: dict[int, list[int]] = {}
    for i, lit in enumerate(goal.literals):
        root = find(lit.variables[0]) if lit.variables else -1 - i
        parts.setdefault(root, []).append(i)
    return list(parts.values())


def _staged_plan(
    state: State, successors: Successors, max_nodes: int, weights: Sequence[float]
) -> tuple[tuple[str, ...], int] | None:
    """A plan that reaches the goal's parts one after another.

    Each stage is searched with A*, or weighted A* when that runs out. ``None`` if the goal
    has one part or a stage fails.
    """
    goal = state.goal
    parts = goal_parts(goal)
    if len(parts) < 2:
        return None
    actions: list[str] = []
    used = 0
    chosen: list[int] = []
    current = state
    for part in parts:
        chosen = sorted(chosen + part)
        sub = replace(current, goal=restrict_goal(goal, chosen))
        if is_goal(sub):
            continue
        heuristic = make_heuristic(sub)
        stage: tuple[str, ...] | None = None
        for weight in (1.0, *weights):
            found = _astar(sub, successors, heuristic, weight, max_nodes, _tidy_goal)
            used += found.expanded
            if found.actions is not None:
                stage = found.actions
                break
        if stage is None:
            return None
        for action in stage:
            current = apply(current, action)
        actions.extend(stage)
    current = replace(current, goal=goal)
    return (tuple(actions), used) if is_goal(current) else None


# --------------------------------------------------------------------------- A*


@dataclass(frozen=True, slots=True)
class _Outcome:
    actions: tuple[str, ...] | None
    lower_bound: int
    expanded: int


Successors = Callable[[State], list[tuple[int, tuple[str, ...], State]]]


def _astar(
    start: State,
    successors: Successors,
    heuristic: Heuristic,
    weight: float,
    max_nodes: int,
    accept: Callable[[State], bool] = is_goal,
) -> _Outcome:
    """A* (``weight`` 1) or weighted A* with lazy heuristic evaluation and pathmax.

    Children enter the queue with their parent's key and get their own heuristic value only
    when popped; pathmax (``h(child) >= h(parent) - cost``) keeps keys monotone along paths,
    so the first goal popped with ``weight`` 1 is a shortest plan.
    """
    h0 = heuristic(start)
    if h0 is None:
        raise NoPlanError("the goal is unreachable from this state")
    search = _Search(successors, weight)
    search.push(start, 0, float(h0), known=True)
    expanded = 0
    lower = h0
    while search.heap:
        key, neg_g, _, node, inherited = heapq.heappop(search.heap)
        g = -neg_g
        if node in search.closed or search.best_g.get(node, g) < g:
            continue
        h = search.known_h.get(node)
        if h is None:
            value = heuristic(node)
            if value is None:
                search.closed.add(node)
                continue
            h = search.known_h[node] = max(float(value), inherited)
        if g + weight * h > key:
            search.push(node, g, h, known=True)
            continue
        if weight == 1.0:
            lower = max(lower, int(key))
        if accept(node):
            return _Outcome(_path(search.parent, node), lower, expanded)
        search.closed.add(node)
        expanded += 1
        if expanded > max_nodes:
            return _Outcome(None, lower, expanded)
        search.expand(node, g, h)
    return _Outcome(None, lower, expanded)


class _Search:
    """The open list and bookkeeping of one A* run."""

    def __init__(self, successors: Successors, weight: float) -> None:
        self.successors = successors
        self.weight = weight
        self.counter = itertools.count()
        self.best_g: dict[State, int] = {}
        self.parent: dict[State, tuple[State, tuple[str, ...]]] = {}
        self.known_h: dict[State, float] = {}
        self.closed: set[State] = set()
        self.heap: list[tuple[float, int, int, State, float]] = []
        """(key, -g, tie, state, inherited h; -1 once the state's own h is known)."""

    def push(self, node: State, g: int, h: float, *, known: bool) -> None:
        self.best_g[node] = g
        if known:
            self.known_h.setdefault(node, h)
        entry = (g + self.weight * h, -g, next(self.counter), node, -1.0 if known else h)
        heapq.heappush(self.heap, entry)

    def expand(self, node: State, g: int, h: float) -> None:
        for cost, actions, child in self.successors(node):
            g2 = g + cost
            if g2 >= self.best_g.get(child, 1 << 30):
                continue
            self.parent[child] = (node, actions)
            self.closed.discard(child)
            inherited = max(h - cost, 0.0)
            child_h = self.known_h.get(child)
            if child_h is not None:
                self.push(child, g2, max(child_h, inherited), known=True)
            else:
                self.push(child, g2, inherited, known=False)


def _tidy_goal(state: State) -> bool:
    """The state's goal holds and its tables hold nothing else the whole goal could want.

    Used for the stages of a staged plan: a finished dish must not keep a spare object (a
    third bread as filler) that a later dish needs.
    """
    goal = state.goal
    found = find_assignment(goal, state.atoms)
    if found is None:
        return False
    used = set(found.values())
    tables = {
        found[v]
        for lit in goal.literals
        for v in lit.variables
        if state.table.type_of.get(found[v]) == "station"
    }
    wanted = {o for domain in goal.domains for o in domain}
    for atom in state.atoms:
        if atom[0] == "item_at" and atom[2] in tables and atom[1] in wanted and atom[1] not in used:
            return False
    return True


def _interchangeable(state: State) -> dict[str, str]:
    """Empty stations that no running effect mentions, mapped to their kind (``board``...).

    Two such stations of one kind (neither the robot's) can be swapped without changing the
    state, the goal (which ranges over all stations of a kind) or any timer.
    """
    busy: set[str] = set()
    for atom in state.atoms:
        if atom[0] in ("item_at", "container_at", "loc"):
            busy.add(atom[-1])
    for e in state.effects:
        for sub in _walk(e):
            for atom, _ in (*sub.fx, *sub.conditions):
                busy.update(atom[1:])
    return {
        o.name: split_name(o.name)[0]
        for o in state.objects
        if o.type == "station" and o.name not in busy and ("station_empty", o.name) in state.atoms
    }


def _walk(effect: Effect) -> list[Effect]:
    out = [effect]
    for sub in effect.nested:
        out.extend(_walk(sub))
    return out


def _path(parent: dict[State, tuple[State, tuple[str, ...]]], node: State) -> tuple[str, ...]:
    parts: list[tuple[str, ...]] = []
    while node in parent:
        node, actions = parent[node]
        parts.append(actions)
    return tuple(a for actions in reversed(parts) for a in actions)


# --------------------------------------------------------------------------- successors


def _successor_function(domain: Domain) -> Successors:
    move = next((a for a in domain.actions if a.name == "move"), None)
    wait = next((a for a in domain.actions if not a.params), None)
    if move is None or wait is None or not moves_commute(domain):
        return _plain_successors
    relocatable = _relocatable_actions(domain, move)
    goes_to = [lit for lit in move.immediate_fx if lit.predicate == "loc" and lit.is_true]
    if relocatable is None or len(goes_to) != 1:
        return _plain_successors
    return _MacroSuccessors(move, wait, move.params.index(goes_to[0].params[1]), relocatable)


def _plain_successors(state: State) -> list[tuple[int, tuple[str, ...], State]]:
    return [(1, (g.text,), apply_grounding(state, g)) for g in groundings(state)]


def moves_commute(domain: Domain) -> bool:
    """Whether moving commutes with every special effect.

    True when ``move`` has no special effects and no special effect of any action reads or
    writes a predicate that ``move`` changes; then a move can be swapped with a following wait
    (both orders give the same state).
    """
    move = next((a for a in domain.actions if a.name == "move"), None)
    if move is None or move.sfx:
        return False
    written = {lit.predicate for lit in move.immediate_fx}
    for action in domain.actions:
        for spec in action.sfx:
            if any(lit.predicate in written for lit in spec.literals()):
                return False
    return True


@dataclass(frozen=True, slots=True)
class _Relocatable:
    """A non-move action whose only dependence on the robot's place is one ``loc(p, s)``."""

    index: int
    station_param: int


def _relocatable_actions(domain: Domain, move: ActionDef) -> tuple[_Relocatable, ...] | None:
    written = {lit.predicate for lit in move.immediate_fx}
    out = []
    for i, action in enumerate(domain.actions):
        if action is move or not action.params:
            continue
        uses = [lit for lit in action.precons if lit.predicate in written]
        if len(uses) != 1 or uses[0].predicate != "loc" or not uses[0].is_true:
            return None
        out.append(_Relocatable(i, action.params.index(uses[0].params[1])))
    return tuple(out)


class _MacroSuccessors:
    """Successors "act here" (cost 1) and "move to s, then act there" (cost 2)."""

    def __init__(
        self,
        move: ActionDef,
        wait: ActionDef,
        dest_param: int,
        relocatable: tuple[_Relocatable, ...],
    ) -> None:
        self.move = move
        self.wait = wait
        self.dest_param = dest_param
        self.relocatable = relocatable

    def __call__(self, state: State) -> list[tuple[int, tuple[str, ...], State]]:
        out: list[tuple[int, tuple[str, ...], State]] = []
        moves: dict[str, Grounding] = {}
        ticked = state
        spare = _interchangeable(state)
        for g in groundings(state):
            if g.action is self.move:
                moves[g.args[self.dest_param]] = g
                continue
            child = apply_grounding(state, g)
            if g.action is self.wait:
                ticked = child
            out.append((1, (g.text,), child))
        if not moves:
            return out
        seen_kinds: set[tuple[str, str]] = set()
        for move, g2 in self._after_moves(ticked, moves):
            dest = move.args[self.dest_param]
            kind = spare.get(dest)
            if kind is not None:
                # Putting something on one of several interchangeable empty stations: the
                # results are the same state up to renaming them, so try only the first.
                if (kind, g2.action.name) in seen_kinds:
                    continue
                seen_kinds.add((kind, g2.action.name))
            after_move = apply_grounding(state, move)
            out.append((2, (move.text, g2.text), apply_grounding(after_move, g2)))
        return out

    def _after_moves(
        self, ticked: State, moves: dict[str, Grounding]
    ) -> list[tuple[Grounding, Grounding]]:
        """The non-move, non-wait groundings valid right after each move.

        Found in one pass over the state after one tick (a move ticks the effects like a wait
        does, and the two commute) in which the robot stands at every destination at once.
        """
        locs = {a for a in ticked.atoms if a[0] == "loc"}
        player = next(iter(locs))[1]
        atoms = (ticked.atoms - locs) | {("loc", player, dest) for dest in moves}
        index = index_atoms(atoms)
        found: list[tuple[Grounding, Grounding]] = []
        for rel in self.relocatable:
            action = ticked.domain.actions[rel.index]
            # In upstream order: the order decides which of several equally short plans wins.
            for args in match_action(action, atoms, index, ticked.table):
                g2 = Grounding(action, args, action.text_format.format(*args))
                found.append((moves[args[rel.station_param]], g2))
        return found
