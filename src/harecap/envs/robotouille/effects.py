"""Special effects (delayed, repetitive, conditional, creation, deletion) as explicit data.

An action's special effects are *bound* to its arguments (:func:`bind`) and kept in the state's
active-effect list as :class:`Effect` values with their progress counters. Upstream looks an
effect up in that list by structural equality that ignores counters and the completed flag
(:attr:`Effect.key`), so re-issuing an action that is still in progress continues the running
effect instead of starting a new one. :func:`update` is the one step of an effect; it works on a
:class:`Scratch` (the atoms and objects of the state being built).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import NamedTuple

from harecap.envs.robotouille.domain import (
    DELAYED_TICKS,
    REPETITIONS,
    CreatedObject,
    EffectKind,
    EffectSpec,
    Lit,
)

Atom = tuple[str, ...]
"""A ground atom: ``(predicate, arg0, arg1, ...)``, e.g. ``("loc", "robot1", "table1")``."""


class Entity(NamedTuple):
    """An object of the state: its id-name and type."""

    name: str
    type: str


BoundLit = tuple[Atom, bool]
"""A ground literal: an atom and the truth value it requires or sets."""


@dataclass(frozen=True, slots=True)
class Effect:
    """A bound special effect with its progress, as kept in the active-effect list."""

    kind: EffectKind
    param: str
    """The parameter the effect is about (``i1``)."""
    arg: str
    """The object bound to ``param`` (``chicken1``)."""
    fx: tuple[BoundLit, ...]
    conditions: tuple[BoundLit, ...] = ()
    nested: tuple[Effect, ...] = ()
    created: CreatedObject | None = None
    """Creation only: what to create; its param is bound to the placeholder ``created.name``."""
    duration: int = 0
    """Delayed: ticks to fire; repetitive: activations to fire; 0 for the other kinds."""
    progress: int = 0
    """Delayed: ticks so far; repetitive: activations so far."""
    completed: bool = False

    @property
    def key(self) -> tuple[object, ...]:
        """What upstream compares to find an effect in the active list (no counters, no flag)."""
        return (
            self.kind,
            self.param,
            self.arg,
            self.fx,
            self.conditions,
            tuple(n.key for n in self.nested),
            self.created,
            self.duration,
        )

    def header(self) -> str:
        """Upstream's repr, e.g. ``DelayedEffect(i1, False, 1, chicken1)``.

        The fields are param, completed, the counter (delayed/repetitive only) and argument.
        """
        name = f"{self.kind.capitalize()}Effect"
        if self.kind in ("delayed", "repetitive"):
            return f"{name}({self.param}, {self.completed}, {self.progress}, {self.arg})"
        return f"{name}({self.param}, {self.completed}, {self.arg})"

    def describe(self) -> str:
        """The header followed by the nested effects' headers in braces, as in the goldens.

        E.g. ``ConditionalEffect(i1, False, chicken1){DelayedEffect(i1, False, 1, chicken1)}``.
        """
        return self.header() + "{" + ", ".join(n.header() for n in self.nested) + "}"


def bind(spec: EffectSpec, binding: Mapping[str, str]) -> Effect:
    """Bind an effect of the domain to an action's arguments (nested effects included)."""
    names = dict(binding)
    _bind_created(spec, names)
    return _bind(spec, names)


def _bind_created(spec: EffectSpec, names: dict[str, str]) -> None:
    if spec.created is not None:
        names.setdefault(spec.created.param, spec.created.name)
    for sub in spec.nested:
        _bind_created(sub, names)


def _bind(spec: EffectSpec, names: Mapping[str, str]) -> Effect:
    duration = {"delayed": DELAYED_TICKS, "repetitive": REPETITIONS}.get(spec.kind, 0)
    return Effect(
        kind=spec.kind,
        param=spec.param,
        arg=names[spec.param],
        fx=tuple(_bind_lit(lit, names) for lit in spec.fx),
        conditions=tuple(_bind_lit(lit, names) for lit in spec.conditions),
        nested=tuple(_bind(sub, names) for sub in spec.nested),
        created=spec.created,
        duration=duration,
    )


def _bind_lit(lit: Lit, names: Mapping[str, str]) -> BoundLit:
    return (lit.predicate, *(names[p] for p in lit.params)), lit.is_true


class Scratch:
    """The atoms and objects of a state under construction (mutable, local to one step)."""

    def __init__(self, atoms: frozenset[Atom], objects: tuple[Entity, ...]) -> None:
        self.atoms = set(atoms)
        self.objects = list(objects)
        self.objects_changed = False

    def set(self, atom: Atom, value: bool) -> None:
        """Make ``atom`` true or false."""
        if value:
            self.atoms.add(atom)
        else:
            self.atoms.discard(atom)

    def apply(self, fx: tuple[BoundLit, ...]) -> None:
        """Apply literals in order."""
        for atom, value in fx:
            self.set(atom, value)

    def create(self, base: str, type_: str) -> str:
        """Add a new object named ``base`` + (1 + the highest id in use for ``base``)."""
        highest = 0
        for obj in self.objects:
            b, digits = split_name(obj.name)
            if b == base and digits:
                highest = max(highest, int(digits))
        name = f"{base}{highest + 1}"
        self.objects.append(Entity(name, type_))
        self.objects_changed = True
        return name

    def delete(self, name: str) -> None:
        """Remove an object and every atom about it."""
        self.objects = [o for o in self.objects if o.name != name]
        self.atoms = {a for a in self.atoms if name not in a[1:]}
        self.objects_changed = True


def split_name(name: str) -> tuple[str, str]:
    """Split an id-name at its first digit: ``"water12" -> ("water", "12")``.

    >>> split_name("table10")
    ('table', '10')
    """
    for i, ch in enumerate(name):
        if ch.isdigit():
            return name[:i], name[i:]
    return name, ""


def update(effect: Effect, w: Scratch, active: bool) -> Effect:
    """One update of ``effect`` (``active`` when its action was just issued); returns it updated.

    Completed effects never change. Delayed effects count inactive updates and fire on the
    :data:`~harecap.envs.robotouille.domain.DELAYED_TICKS`-th; repetitive effects count active
    updates; a conditional whose conditions fail sets its fx to their negation and leaves its
    nested effects untouched (timers pause, they do not reset).
    """
    if effect.completed:
        return effect
    kind = effect.kind
    if kind == "delayed":
        if active:
            return effect
        return _count(effect, w, nested_active=False)
    if kind == "repetitive":
        if not active:
            return effect
        return _count(effect, w, nested_active=True)
    if kind == "conditional":
        for atom, want in effect.conditions:
            if (atom in w.atoms) != want:
                for fx_atom, value in effect.fx:
                    w.set(fx_atom, not value)
                return effect
        w.apply(effect.fx)
        return _finish_nested(effect, w, active)
    if kind == "creation":
        assert effect.created is not None
        placeholder = effect.created.name
        name = w.create(placeholder, effect.created.type)
        w.apply(
            tuple(
                ((atom[0], *(name if a == placeholder else a for a in atom[1:])), value)
                for atom, value in effect.fx
            )
        )
        return _finish_nested(effect, w, active)
    # deletion
    w.delete(effect.arg)
    w.apply(effect.fx)
    return _finish_nested(effect, w, active)


def _count(effect: Effect, w: Scratch, *, nested_active: bool) -> Effect:
    progress = effect.progress + 1
    if progress != effect.duration:
        return replace(effect, progress=progress)
    w.apply(effect.fx)
    nested = tuple(update(n, w, nested_active) for n in effect.nested)
    return replace(effect, progress=progress, nested=nested, completed=True)


def _finish_nested(effect: Effect, w: Scratch, active: bool) -> Effect:
    nested = tuple(update(n, w, active) for n in effect.nested)
    return replace(effect, nested=nested, completed=all(n.completed for n in nested))


def activate(effects: list[Effect], new: Effect, w: Scratch) -> None:
    """Activate a newly issued effect.

    Add ``new`` to the active list unless an equal one (ignoring counters) is there, then
    update the list's instance with ``active=True``.
    """
    key = new.key
    index = next((i for i, e in enumerate(effects) if e.key == key), None)
    if index is None:
        effects.append(new)
        index = len(effects) - 1
    effects[index] = update(effects[index], w, True)


def tick(effects: list[Effect], w: Scratch) -> None:
    """The end-of-step pass: update each effect inactively and drop completed ones.

    Upstream removes from the list it is iterating over, so the effect right after a removed
    one is not updated in that step (and may linger, completed, until the next step).
    """
    i = 0
    while i < len(effects):
        e = update(effects[i], w, False)
        effects[i] = e
        if e.completed:
            del effects[i]
        i += 1
