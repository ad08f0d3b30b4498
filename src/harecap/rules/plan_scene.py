"""An observation indexed for plan reflexes: its facts, ids by type, and slot templates.

A *fact* is a non-empty line of the observation (prose split into sentences). A *slot template*
writes ids as slots (``{F0} is at {P1}``); a *binder* is a template or ``only:<type>`` that picks
ids for a slot in a :class:`Scene` (:mod:`harecap.rules.plans`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

from harecap.core import Observation
from harecap.rules.canonical import IdMatcher

SLOT = re.compile(r"\{([PF])(\d+)\}")
"""A slot of a template: ``{P0}`` (a parent id) or ``{F1}`` (a free id)."""
_SENTENCE = re.compile(r"\n+|(?<=[.!?;])\s+")


def facts(text: str) -> tuple[str, ...]:
    r"""The facts of an observation: its non-empty lines, prose split into sentences.

    >>> facts("robot1 is at sink1\n\nOn the desk 1, you see a mug 1. You hold nothing.")
    ('robot1 is at sink1', 'On the desk 1, you see a mug 1.', 'You hold nothing.')
    """
    return tuple(part.strip() for part in _SENTENCE.split(text) if part.strip())


class Scene:
    """One observation, indexed for binding: ids by type, facts by key, every id seen."""

    def __init__(self, observation: Observation, untyped: IdMatcher) -> None:
        regex, group = untyped.regex, untyped.syntax.type_group
        self.by_type: dict[str, set[str]] = {}
        for source in (observation.text, *observation.valid_actions):
            for match in regex.finditer(source.lower()):
                if match.end() > match.start():
                    self.by_type.setdefault(match.group(group), set()).add(match.group(0))
        self.seen: set[str] = {i for ids in self.by_type.values() for i in ids}
        self.facts: dict[str, list[tuple[str, ...]]] = {}
        for line in facts(observation.text):
            scanned = untyped.scan(line)
            if scanned.occurrences and scanned.key.count("#") == len(scanned.occurrences):
                self.facts.setdefault(scanned.key, []).append(scanned.occurrences)

    def resolve(self, binder: str, slot: str, bound: Mapping[str, str]) -> set[str]:
        """The ids ``binder`` picks for ``slot`` given the slots already bound."""
        kind, _, body = binder.partition(":")
        if kind == "only":
            return set(self.by_type.get(body, ()))
        if kind != "fact":
            return set()
        slots = slot_names(body)
        found: set[str] = set()
        for ids in self.facts.get(SLOT.sub("#", body), ()):
            if all(s == slot or bound.get(s) == i for s, i in zip(slots, ids, strict=True)):
                candidates = {i for s, i in zip(slots, ids, strict=True) if s == slot}
                if len(candidates) == 1:
                    found |= candidates
        return found

    def holds(self, condition: str, bound: Mapping[str, str]) -> bool:
        """True when a fact of the observation reads ``condition`` with the bound ids."""
        wanted = tuple(bound.get(s) for s in slot_names(condition))
        return wanted in self.facts.get(SLOT.sub("#", condition), ())

    def conditions(self, bound: Mapping[str, str]) -> set[str]:
        """Every fact of the observation whose ids are all bound, as a slot template."""
        names = {i: s for s, i in bound.items()}
        return {
            fill_slots(key, [names[i] for i in ids])
            for key, occurrences in self.facts.items()
            for ids in occurrences
            if set(ids) <= names.keys()
        }


def slot_names(template: str) -> list[str]:
    """The slot names of ``template``, left to right: ``{F0} is at {P1}`` gives ``F0, P1``."""
    return [f"{m.group(1)}{m.group(2)}" for m in SLOT.finditer(template)]


def fill_slots(key: str, slots: Sequence[str]) -> str:
    """``key`` with its ``#`` placeholders replaced by ``{slot}``, left to right."""
    names = iter(slots)
    return re.sub("#", lambda _: "{" + next(names) + "}", key)
