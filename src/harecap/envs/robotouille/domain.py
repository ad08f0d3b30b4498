"""The Robotouille domain file (``domain/robotouille.json``): validated and compiled.

The file lists object types, predicates (with the sentences used to render them) and actions
(preconditions, immediate effects, special effects, and the action's text template). Loading
checks the JSON shape with pydantic (unknown keys are errors) and then the cross references
(predicates, parameter types, templates); every error names the file and the field.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, ValidationError

from harecap.errors import ConfigError

EffectKind = Literal["delayed", "repetitive", "conditional", "creation", "deletion"]
"""The special-effect types of the domain format."""

DELAYED_TICKS = 4
"""Ticks until a delayed effect fires, counting the tick of the step that starts it.

The domain file has no duration field; upstream uses this code default, so a cook started at
step t shows "is cooked" in the observation of step t + 3.
"""

REPETITIONS = 3
"""Activations until a repetitive effect fires (three ``Cut`` actions); a code default upstream."""

_PLACEHOLDER = re.compile(r"\{(\w+)\}")


# --------------------------------------------------------------------------- JSON shape


class _Json(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class LiteralJson(_Json):
    """A literal of the domain file: ``{"predicate", "params", "is_true"}``."""

    predicate: str
    params: list[str]
    is_true: bool


class CreatedObjectJson(_Json):
    """The object a creation effect makes: ``{"name", "type", "param"}``."""

    name: str
    type: str
    param: str


class SpecialEffectJson(_Json):
    """A special effect of an action, possibly with nested effects."""

    type: EffectKind
    param: str
    fx: list[LiteralJson] = []
    sfx: list[SpecialEffectJson] = []
    conditions: list[LiteralJson] | None = None
    created_obj: CreatedObjectJson | None = None


class PredicateJson(_Json):
    """A predicate definition with its per-argument sentences."""

    name: str
    param_types: list[str]
    language_descriptors: dict[str, str]


class ActionJson(_Json):
    """An action definition."""

    name: str
    precons: list[LiteralJson]
    immediate_fx: list[LiteralJson]
    sfx: list[SpecialEffectJson]
    language_description: str


class DomainJson(_Json):
    """The whole domain file."""

    version: str
    name: str
    input_json: str | None = None
    object_types: list[str]
    predicate_defs: list[PredicateJson]
    action_defs: list[ActionJson]


# --------------------------------------------------------------------------- compiled form


@dataclass(frozen=True, slots=True)
class Lit:
    """A literal over parameter names, e.g. ``loc(p1, s1)`` required true."""

    predicate: str
    params: tuple[str, ...]
    is_true: bool


@dataclass(frozen=True, slots=True)
class CreatedObject:
    """What a creation effect makes: base name (``water``), type (``meal``), parameter (``m1``)."""

    name: str
    type: str
    param: str


@dataclass(frozen=True, slots=True)
class EffectSpec:
    """A special effect as the domain declares it (unbound)."""

    kind: EffectKind
    param: str
    fx: tuple[Lit, ...]
    conditions: tuple[Lit, ...] = ()
    nested: tuple[EffectSpec, ...] = ()
    created: CreatedObject | None = None

    def literals(self) -> Iterator[Lit]:
        """Every literal of this effect and its nested effects (conditions included)."""
        yield from self.conditions
        yield from self.fx
        for sub in self.nested:
            yield from sub.literals()


@dataclass(frozen=True, slots=True)
class PredicateDef:
    """A predicate, its position in the file (which orders rendering) and its sentences."""

    name: str
    index: int
    param_types: tuple[str, ...]
    descriptors: tuple[str | None, ...]
    """Sentence for the object at each argument position, ``None`` where the file has none."""


@dataclass(frozen=True, slots=True)
class JoinStep:
    """One precondition in a grounding plan.

    ``slots`` are ``(argument position, parameter index, binds)``: ``binds`` is True where the
    literal is the first to mention the parameter. A step that binds nothing is a membership
    test (``check``).
    """

    predicate: str
    slots: tuple[tuple[int, int, bool], ...]
    check: bool


@dataclass(frozen=True, slots=True)
class JoinPlan:
    """How to enumerate an action's groundings.

    Join the positive preconditions in ``steps`` order, enumerate the ``free`` parameters by
    type, then test the ``negatives``.
    """

    steps: tuple[JoinStep, ...]
    free: tuple[int, ...]
    negatives: tuple[tuple[str, tuple[int, ...]], ...]


@dataclass(frozen=True, slots=True)
class ActionDef:
    """An action: parameters (with types), preconditions, effects and its text template."""

    name: str
    index: int
    template: str
    params: tuple[str, ...]
    """Grounded parameters in order of first appearance (preconditions, effects, sfx params)."""
    text_format: str
    """``template`` as a ``str.format`` pattern over argument positions (``Move {0} ...``)."""
    param_types: tuple[str, ...]
    precons: tuple[Lit, ...]
    immediate_fx: tuple[Lit, ...]
    sfx: tuple[EffectSpec, ...]
    plan: JoinPlan


@dataclass(frozen=True, eq=False)
class Domain:
    """A loaded domain; compared by identity."""

    name: str
    version: str
    object_types: tuple[str, ...]
    predicates: tuple[PredicateDef, ...]
    actions: tuple[ActionDef, ...]
    source: str = ""
    """Where it was loaded from (for messages)."""
    predicate_by_name: Mapping[str, PredicateDef] = field(default_factory=dict)

    def predicate(self, name: str) -> PredicateDef:
        """The predicate called ``name``; raises ConfigError naming the domain if unknown."""
        try:
            return self.predicate_by_name[name]
        except KeyError:
            raise ConfigError(f"{self.source}: unknown predicate {name!r}") from None


def load_domain(path: Path) -> Domain:
    """Read and validate a domain file such as ``domain/robotouille.json``.

    Raises:
        ConfigError: the file is missing, not JSON, or breaks the format; the message names the
            file and the field.
    """
    return parse_domain(read_json(path), source=str(path))


def parse_domain(data: Any, *, source: str = "<domain>") -> Domain:
    """Validate and compile a domain given as parsed JSON; ``source`` names it in errors."""
    try:
        raw = DomainJson.model_validate(data)
    except ValidationError as e:
        raise ConfigError(format_validation_error(source, e)) from None
    return _compile(raw, source)


def format_validation_error(source: str, error: ValidationError) -> str:
    """One readable message listing each bad field as ``file: a.b[2].c: problem``."""
    lines = []
    for item in error.errors():
        where = "".join(
            f"[{part}]" if isinstance(part, int) else f".{part}" for part in item["loc"]
        ).lstrip(".")
        lines.append(f"{source}: {where or '<top>'}: {item['msg']}")
    return "\n".join(lines)


def read_json(path: Path) -> Any:
    """Parse a JSON file; ConfigError naming the file if it is missing or malformed."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"{path}: not valid JSON ({e})") from None


def _compile(raw: DomainJson, source: str) -> Domain:
    types = tuple(raw.object_types)
    predicates: list[PredicateDef] = []
    by_name: dict[str, PredicateDef] = {}
    for i, p in enumerate(raw.predicate_defs):
        where = f"{source}: predicate_defs[{i}] ({p.name})"
        if p.name in by_name:
            raise ConfigError(f"{where}: duplicate predicate name")
        for t in p.param_types:
            if t not in types:
                raise ConfigError(f"{where}.param_types: unknown object type {t!r}")
        descriptors: list[str | None] = [None] * len(p.param_types)
        for key, text in p.language_descriptors.items():
            if not key.isdigit() or int(key) >= len(p.param_types):
                raise ConfigError(
                    f"{where}.language_descriptors: key {key!r} is not an argument position"
                )
            if re.findall(r"\{(\d+)\}", text) and max(
                int(d) for d in re.findall(r"\{(\d+)\}", text)
            ) >= len(p.param_types):
                raise ConfigError(f"{where}.language_descriptors[{key}]: argument out of range")
            _check_braces(re.sub(r"\{\d+\}", "", text), f"{where}.language_descriptors[{key}]")
            descriptors[int(key)] = text
        pdef = PredicateDef(p.name, i, tuple(p.param_types), tuple(descriptors))
        predicates.append(pdef)
        by_name[p.name] = pdef
    # Upstream keeps ONE parameter-type table for the whole file: a parameter name keeps the type
    # of its first use in any action.
    param_table: dict[str, str] = {}
    actions = [
        _compile_action(i, a, by_name, types, param_table, f"{source}: action_defs[{i}] ({a.name})")
        for i, a in enumerate(raw.action_defs)
    ]
    return Domain(
        name=raw.name,
        version=raw.version,
        object_types=types,
        predicates=tuple(predicates),
        actions=tuple(actions),
        source=source,
        predicate_by_name=by_name,
    )


def _compile_action(
    index: int,
    a: ActionJson,
    predicates: Mapping[str, PredicateDef],
    types: Sequence[str],
    param_table: dict[str, str],
    where: str,
) -> ActionDef:
    precons = tuple(
        _lit(lit, predicates, param_table, f"{where}.precons[{j}]")
        for j, lit in enumerate(a.precons)
    )
    immediate = tuple(
        _lit(lit, predicates, param_table, f"{where}.immediate_fx[{j}]")
        for j, lit in enumerate(a.immediate_fx)
    )
    sfx = tuple(
        _effect(e, predicates, types, param_table, f"{where}.sfx[{j}]") for j, e in enumerate(a.sfx)
    )
    params: list[str] = []
    for lit in (*precons, *immediate):
        params.extend(p for p in lit.params if p not in params)
    params.extend(e.param for e in sfx if e.param not in params)
    for name in params:
        if name not in param_table:
            raise ConfigError(f"{where}: parameter {name!r} is never used in a literal")
    created = {c.param for e in sfx for c in _created(e)}
    for j, spec in enumerate(sfx):
        for lit in spec.literals():
            for p in lit.params:
                if p not in params and p not in created:
                    raise ConfigError(
                        f"{where}.sfx[{j}]: parameter {p!r} of {lit.predicate} is not bound "
                        "by the action's preconditions or effects"
                    )
    for name in _PLACEHOLDER.findall(a.language_description):
        if name not in params:
            raise ConfigError(
                f"{where}.language_description: {{{name}}} is not a parameter of the action"
            )
    _check_braces(_PLACEHOLDER.sub("", a.language_description), f"{where}.language_description")
    text_format = _PLACEHOLDER.sub(
        lambda m: "{" + str(params.index(m.group(1))) + "}", a.language_description
    )
    return ActionDef(
        name=a.name,
        index=index,
        template=a.language_description,
        params=tuple(params),
        text_format=text_format,
        param_types=tuple(param_table[p] for p in params),
        precons=precons,
        immediate_fx=immediate,
        sfx=sfx,
        plan=join_plan(precons, params),
    )


def join_plan(precons: Sequence[Lit], params: Sequence[str]) -> JoinPlan:
    """Order the positive preconditions for joining.

    Each next literal is the one with the most already-bound parameters (file order breaks
    ties); parameters that no positive literal binds are enumerated by type.
    """
    pindex = {p: i for i, p in enumerate(params)}
    todo = [lit for lit in precons if lit.is_true]
    bound: set[str] = set()
    steps = []
    while todo:
        lit = max(todo, key=lambda lt: (sum(p in bound for p in lt.params), -todo.index(lt)))
        todo.remove(lit)
        slots = []
        for pos, p in enumerate(lit.params):
            slots.append((pos, pindex[p], p not in bound))
            bound.add(p)
        steps.append(JoinStep(lit.predicate, tuple(slots), not any(b for _, _, b in slots)))
    free = tuple(pindex[p] for p in params if p not in bound)
    negatives = tuple(
        (lit.predicate, tuple(pindex[p] for p in lit.params)) for lit in precons if not lit.is_true
    )
    return JoinPlan(tuple(steps), free, negatives)


def _check_braces(rest: str, where: str) -> None:
    if "{" in rest or "}" in rest:
        raise ConfigError(f"{where}: stray brace (only {{name}} placeholders are allowed)")


def _created(spec: EffectSpec) -> Iterator[CreatedObject]:
    if spec.created is not None:
        yield spec.created
    for sub in spec.nested:
        yield from _created(sub)


def checked_predicate(
    predicates: Mapping[str, PredicateDef],
    name: str,
    n_args: int,
    where: str,
    args: str = "parameters",
) -> PredicateDef:
    """The predicate ``name``, which a literal at ``where`` gives ``n_args`` ``args``.

    Raises:
        ConfigError: No such predicate, or it takes another number of arguments.
    """
    pdef = predicates.get(name)
    if pdef is None:
        raise ConfigError(f"{where}: unknown predicate {name!r}")
    if len(pdef.param_types) != n_args:
        raise ConfigError(f"{where}: {name} takes {len(pdef.param_types)} {args}, got {n_args}")
    return pdef


def _lit(
    lit: LiteralJson,
    predicates: Mapping[str, PredicateDef],
    param_table: dict[str, str],
    where: str,
) -> Lit:
    pdef = checked_predicate(predicates, lit.predicate, len(lit.params), where)
    for name, t in zip(lit.params, pdef.param_types, strict=True):
        param_table.setdefault(name, t)
    return Lit(lit.predicate, tuple(lit.params), lit.is_true)


def _effect(
    e: SpecialEffectJson,
    predicates: Mapping[str, PredicateDef],
    types: Sequence[str],
    param_table: dict[str, str],
    where: str,
) -> EffectSpec:
    if e.type == "conditional" and e.conditions is None:
        raise ConfigError(f"{where}: a conditional effect needs 'conditions'")
    if e.type != "conditional" and e.conditions is not None:
        raise ConfigError(f"{where}: only conditional effects take 'conditions'")
    if (e.type == "creation") != (e.created_obj is not None):
        raise ConfigError(f"{where}: 'created_obj' belongs to creation effects, and only to them")
    created = None
    if e.created_obj is not None:
        if e.created_obj.type not in types:
            raise ConfigError(
                f"{where}.created_obj.type: unknown object type {e.created_obj.type!r}"
            )
        created = CreatedObject(e.created_obj.name, e.created_obj.type, e.created_obj.param)
        param_table.setdefault(created.param, created.type)
    if e.type == "deletion" and e.fx:
        raise ConfigError(
            f"{where}: deletion effects with 'fx' are not supported (the upstream engine fails "
            "on them)"
        )
    conditions = tuple(
        _lit(lit, predicates, param_table, f"{where}.conditions[{j}]")
        for j, lit in enumerate(e.conditions or [])
    )
    fx = tuple(_lit(lit, predicates, param_table, f"{where}.fx[{j}]") for j, lit in enumerate(e.fx))
    nested = tuple(
        _effect(sub, predicates, types, param_table, f"{where}.sfx[{j}]")
        for j, sub in enumerate(e.sfx)
    )
    return EffectSpec(e.type, e.param, fx, conditions, nested, created)
