"""Goals: compiled from the environment file's goal literals, checked by search.

Upstream expands a goal into every conjunction it admits (up to 253,440 for one asynchronous
instance) and succeeds when one holds. The same meaning, checked without enumerating:

* each goal id is a variable; it ranges over the candidates of the argument name where it
  first occurs (in the order: argument names by first appearance, each with its ids);
* the candidates of an argument name are the objects of its type whose id-name *contains* the
  name, in object order, or, when there are none, the placeholders ``name1 .. namek``
  (``water1`` before any water exists; it is the name the first creation gets);
* variables first seen under the same argument name take distinct objects, and an argument
  name with ``k`` ids needs at least ``k`` candidates;
* the goal holds when some assignment makes every literal true.

A literal that uses an id first seen under a *different* argument name refers to that earlier
object: ``synchronous/1_lettuce_sandwich`` asks for ``atop(bread, cheese)`` with the lettuce's
id, so it needs the bread on top of the lettuce (and there is no cheese).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

from harecap.envs.robotouille.domain import Domain, checked_predicate
from harecap.envs.robotouille.effects import Atom, Entity
from harecap.envs.robotouille.problem import TYPE_OF_BASE, GoalLiteral


@dataclass(frozen=True, slots=True)
class GoalAtom:
    """A goal literal over variables (indices into :attr:`Goal.domains`)."""

    predicate: str
    variables: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Goal:
    """A compiled goal: literals over variables, the variables' domains and groups."""

    description: str
    literals: tuple[GoalAtom, ...]
    domains: tuple[tuple[str, ...], ...]
    """Candidate objects per variable, in object order."""
    groups: tuple[int, ...]
    """Per variable, the argument name (index into ``group_names``) it must be distinct within."""
    group_names: tuple[str, ...]
    labels: tuple[str, ...]
    """Per variable, ``<argument name>#<id>`` (for messages)."""
    feasible: bool
    """False when some argument name has fewer candidates than ids (upstream: no conjunction)."""
    n_conjunctions: int
    """How many conjunctions upstream would enumerate."""


def compile_goal(
    literals: Sequence[GoalLiteral], objects: Sequence[Entity], domain: Domain, description: str
) -> Goal:
    """Compile the goal literals of an environment file against the initial objects.

    Raises:
        ConfigError: a literal names an unknown predicate or has the wrong arity.
    """
    for i, lit in enumerate(literals):
        checked_predicate(
            domain.predicate_by_name, lit.predicate, len(lit.args), f"goal[{i}]", "arguments"
        )
    ids_of: dict[str, list[int]] = {}
    for lit in literals:
        for arg, ident in zip(lit.args, lit.ids, strict=True):
            seen = ids_of.setdefault(arg, [])
            if ident not in seen:
                seen.append(ident)
    group_names = tuple(ids_of)
    candidates = {arg: _candidates(arg, len(ids), objects) for arg, ids in ids_of.items()}
    var_of_id: dict[int, int] = {}
    domains: list[tuple[str, ...]] = []
    groups: list[int] = []
    labels: list[str] = []
    for g, arg in enumerate(group_names):
        for ident in ids_of[arg]:
            if ident in var_of_id:
                continue
            var_of_id[ident] = len(domains)
            domains.append(candidates[arg])
            groups.append(g)
            labels.append(f"{arg}#{ident}")
    compiled = tuple(
        GoalAtom(lit.predicate, tuple(var_of_id[i] for i in lit.ids)) for lit in literals
    )
    counts = [_permutations(len(candidates[a]), len(ids_of[a])) for a in group_names]
    return Goal(
        description=description,
        literals=compiled,
        domains=tuple(domains),
        groups=tuple(groups),
        group_names=group_names,
        labels=tuple(labels),
        feasible=all(c > 0 for c in counts),
        n_conjunctions=math.prod(counts),
    )


def restrict_goal(goal: Goal, literals: Sequence[int]) -> Goal:
    """The goal made of some of its literals (same variables and domains)."""
    return replace(goal, literals=tuple(goal.literals[i] for i in literals))


def _candidates(arg: str, k: int, objects: Sequence[Entity]) -> tuple[str, ...]:
    type_ = TYPE_OF_BASE[arg]
    found = tuple(o.name for o in objects if o.type == type_ and arg in o.name)
    return found or tuple(f"{arg}{i}" for i in range(1, k + 1))


def _permutations(n: int, k: int) -> int:
    return math.perm(n, k) if n >= k else 0


def index_atoms(atoms: Iterable[Atom]) -> dict[str, list[tuple[str, ...]]]:
    """Group true atoms by predicate: ``{"loc": [("robot1", "table1")], ...}``."""
    index: dict[str, list[tuple[str, ...]]] = {}
    for atom in atoms:
        index.setdefault(atom[0], []).append(atom[1:])
    return index


def find_assignment(goal: Goal, atoms: frozenset[Atom]) -> dict[int, str] | None:
    """A variable assignment that makes every goal literal true in ``atoms``, or ``None``."""
    if not goal.feasible:
        return None
    index = index_atoms(atoms)
    return _search(goal, atoms, index, {}, set(range(len(goal.literals))))


def is_satisfied(goal: Goal, atoms: frozenset[Atom]) -> bool:
    """Whether ``atoms`` satisfy ``goal`` (some upstream conjunction holds)."""
    return find_assignment(goal, atoms) is not None


def _search(
    goal: Goal,
    atoms: frozenset[Atom],
    index: Mapping[str, list[tuple[str, ...]]],
    bound: dict[int, str],
    todo: set[int],
) -> dict[int, str] | None:
    if not todo:
        return dict(bound)
    # Next: the literal with the most bound variables, then the fewest true atoms.
    best = min(
        todo,
        key=lambda j: (
            -sum(v in bound for v in goal.literals[j].variables),
            len(index.get(goal.literals[j].predicate, ())),
            j,
        ),
    )
    lit = goal.literals[best]
    rest = todo - {best}
    if all(v in bound for v in lit.variables):
        if (lit.predicate, *(bound[v] for v in lit.variables)) not in atoms:
            return None
        return _search(goal, atoms, index, bound, rest)
    for args in index.get(lit.predicate, ()):
        new = _extend(goal, bound, lit.variables, args)
        if new is None:
            continue
        found = _search(goal, atoms, index, new, rest)
        if found is not None:
            return found
    return None


def _extend(
    goal: Goal, bound: Mapping[int, str], variables: tuple[int, ...], args: tuple[str, ...]
) -> dict[int, str] | None:
    new = dict(bound)
    for v, value in zip(variables, args, strict=True):
        if v in new:
            if new[v] != value:
                return None
            continue
        if value not in goal.domains[v]:
            return None
        group = goal.groups[v]
        if any(goal.groups[u] == group and new[u] == value for u in new):
            return None
        new[v] = value
    return new
