"""The observation text, byte-identical to upstream, and its inverse.

An observation is one block per object (in object order), each a header such as
``Station table1:`` followed by one sentence per true atom about the object (predicates in
file order, then argument tuples in object order), then ``Valid Actions:`` with one action per
line, then ``Goal: <goal sentence>``. ReCAP's copy of the environment drops the goal line; the
observation then ends with a newline after the last action.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from harecap.envs.robotouille.domain import Domain
from harecap.envs.robotouille.effects import Atom, Entity
from harecap.envs.robotouille.goal import Goal
from harecap.envs.robotouille.state import State, make_state, valid_actions
from harecap.errors import HarecapError

VALID_ACTIONS_HEADER = "\n\nValid Actions:\n"
GOAL_PREFIX = "\n\nGoal: "


def render(
    state: State,
    *,
    goal_line: bool = True,
    actions: Sequence[str] | None = None,
) -> str:
    r"""The observation of ``state`` as upstream prints it.

    Args:
        state: The state to describe.
        goal_line: End with ``"\\n\\nGoal: ..."`` (upstream and the ReCAP baselines) or, when
            false, with a bare newline after the last action (ReCAP's environment copy).
        actions: The valid actions if already computed (default: computed from ``state``).
    """
    if actions is None:
        actions = valid_actions(state)
    text = describe(state) + VALID_ACTIONS_HEADER + "\n".join(actions)
    if goal_line:
        return text + GOAL_PREFIX + state.goal.description
    return text + "\n"


def describe(state: State) -> str:
    """The object blocks of the observation (everything before ``Valid Actions:``)."""
    predicates = state.domain.predicate_by_name
    position = state.table.position
    lines: dict[str, list[tuple[tuple[int, ...], str]]] = {o.name: [] for o in state.objects}
    for atom in state.atoms:
        pdef = predicates.get(atom[0])
        if pdef is None:
            continue
        args = atom[1:]
        key = (pdef.index, *[position.get(a, -1) for a in args])
        for name, sentence in zip(args, pdef.descriptors, strict=True):
            if sentence is not None:
                bucket = lines.get(name)
                if bucket is not None:
                    bucket.append((key, sentence.format(*args)))
    blocks = []
    for o in state.objects:
        bucket = lines[o.name]
        bucket.sort()
        blocks.append(f"{o.type.capitalize()} {o.name}:\n" + "\n".join([s for _, s in bucket]))
    return "\n\n".join(blocks)


# --------------------------------------------------------------------------- parsing


class ObservationParseError(HarecapError):
    """The text is not a Robotouille observation of this domain."""


@dataclass(frozen=True, slots=True)
class ParsedObservation:
    """What an observation string states: objects, true atoms, valid actions, goal sentence.

    Active special effects (timers, cut counts) are not part of the text and cannot be
    recovered: a state rebuilt from an observation has an empty effect list.
    """

    objects: tuple[Entity, ...]
    atoms: frozenset[Atom]
    valid_actions: tuple[str, ...]
    goal_description: str | None
    """``None`` when the observation has no goal line."""

    def to_state(self, domain: Domain, goal: Goal) -> State:
        """A state with these objects and atoms, ``goal``, and no active effects."""
        return make_state(domain, goal, self.objects, self.atoms)


_HEADER = re.compile(r"^([A-Z][a-z]*) (\S+):$")


def parse_observation(text: str, domain: Domain) -> ParsedObservation:
    """Read the objects and true atoms back from an observation (the inverse of :func:`render`).

    Raises:
        ObservationParseError: a block header or a sentence does not fit the domain.
    """
    head, sep, tail = text.partition(VALID_ACTIONS_HEADER)
    if not sep:
        raise ObservationParseError("no 'Valid Actions:' section in the observation")
    goal_description: str | None = None
    if GOAL_PREFIX in tail:
        tail, _, goal_description = tail.partition(GOAL_PREFIX)
    elif tail.endswith("\n"):
        tail = tail[:-1]
    actions = tuple(tail.split("\n")) if tail else ()
    blocks = [b.split("\n") for b in head.split("\n\n")]
    objects: list[Entity] = []
    for block in blocks:
        m = _HEADER.match(block[0])
        if m is None or m.group(1).lower() not in domain.object_types:
            raise ObservationParseError(f"not an object header: {block[0]!r}")
        objects.append(Entity(m.group(2), m.group(1).lower()))
    type_of = {o.name: o.type for o in objects}
    patterns = _sentence_patterns(domain)
    atoms: set[Atom] = set()
    for obj, block in zip(objects, blocks, strict=True):
        for line in block[1:]:
            atoms.add(_parse_sentence(line, obj, type_of, patterns))
    return ParsedObservation(tuple(objects), frozenset(atoms), actions, goal_description)


_Pattern = tuple[re.Pattern[str], str, int, tuple[str, ...], tuple[int, ...]]


def _sentence_patterns(domain: Domain) -> list[_Pattern]:
    """(regex, predicate, described position, param types, group -> argument position)."""
    out: list[_Pattern] = []
    for pdef in domain.predicates:
        for pos, sentence in enumerate(pdef.descriptors):
            if sentence is None:
                continue
            order: list[int] = []
            regex = ""
            for part in re.split(r"(\{\d+\})", sentence):
                m = re.fullmatch(r"\{(\d+)\}", part)
                if m:
                    order.append(int(m.group(1)))
                    regex += r"(\S+?)"
                else:
                    regex += re.escape(part)
            out.append((re.compile(f"^{regex}$"), pdef.name, pos, pdef.param_types, tuple(order)))
    return out


def _parse_sentence(
    line: str, obj: Entity, type_of: dict[str, str], patterns: list[_Pattern]
) -> Atom:
    for regex, predicate, pos, types, order in patterns:
        if types[pos] != obj.type:
            continue
        m = regex.match(line)
        if m is None:
            continue
        args: list[str | None] = [None] * len(types)
        for group, arg_pos in enumerate(order, start=1):
            args[arg_pos] = m.group(group)
        if args[pos] != obj.name:
            continue
        if all(a is not None and type_of.get(a) == t for a, t in zip(args, types, strict=True)):
            return (predicate, *(a for a in args if a is not None))
    raise ObservationParseError(f"no predicate of the domain reads {line!r} (in {obj.name})")
