"""How the simulated LLM words subtasks, and how it reads such words back: a finite vocabulary.

A leaf is written either as the exact action string, or with one of a few templates per action
type that keep the object ids (``"grab the onion1 on board1"``), or with a template without ids
(``"move to the stove"``). Mid-level subtasks have their own templates (``"cut lettuce1 and
stack it on bread1"``). The vocabulary is small and fixed on purpose: the same wording comes back
across episodes, so rules keyed on canonical text (ids replaced by type placeholders) can learn
it, and the id-free wordings give the rule grounder something to abstain on.

:func:`clauses` is the inverse: it splits a subtask into clauses and reads each one's verb class,
subject and other objects, with the ids or the nouns of the Robotouille objects.
"""

from __future__ import annotations

import random
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from harecap.envs.robotouille import ROBOTOUILLE_IDS

# -- nouns ---------------------------------------------------------------------------------

NOUNS: Mapping[str, str] = {
    "topbun": "top bun",
    "bottombun": "bottom bun",
    "bread": "bread slice",
    "lettuce": "lettuce",
    "onion": "onion",
    "tomato": "tomato",
    "patty": "patty",
    "chicken": "chicken",
    "cheese": "cheese",
    "potato": "potato",
    "pot": "pot",
    "bowl": "bowl",
    "water": "water",
    "soup": "soup",
    "table": "table",
    "stove": "stove",
    "board": "cutting board",
    "fryer": "fryer",
    "sink": "sink",
}
"""Robotouille base names and the words a person uses for them."""

_NOUN_WORDS: tuple[tuple[str, str], ...] = tuple(
    sorted(
        [(word, base) for base, word in NOUNS.items()]
        + [("bun", "topbun"), ("bread", "bread"), ("board", "board"), ("burger patty", "patty")],
        key=lambda pair: -len(pair[0]),
    )
)

# -- leaf templates (Robotouille) ----------------------------------------------------------

LEAF_TEMPLATES: Mapping[str, tuple[str, ...]] = {
    "move": ("go to {s2}", "move to {s2}", "head to {s2}", "walk over to {s2}"),
    "pick-up-item": (
        "pick up {i1} from {s1}",
        "grab the {i1} on {s1}",
        "take {i1} from {s1}",
        "pick up {i1}",
    ),
    "place-item": ("place {i1} on {s1}", "put {i1} down on {s1}", "put the {i1} on {s1}"),
    "pick-up-container": ("pick up {c1} from {s1}", "grab the {c1}", "take {c1} from {s1}"),
    "place-container": ("place {c1} on {s1}", "put {c1} down on {s1}"),
    "cook": ("cook {i1} on {s1}", "start cooking {i1}", "cook the {i1}"),
    "cut": ("cut {i1} on {s1}", "cut {i1}", "chop the {i1}", "slice {i1} on {s1}"),
    "fry": ("fry {i1} in {s1}", "fry the {i1}", "fry {i1} on {s1}"),
    "fill-pot": ("fill {c1} with water", "fill {c1} with water from {s1}", "fill {c1} at {s1}"),
    "boil-water": ("boil the water in {c1}", "boil {c1}", "boil {c1} on {s1}"),
    "add-to": ("add {i1} into {c1}", "add {i1} to {c1}", "put {i1} into {c1}"),
    "fill-bowl": (
        "fill {c1} with the soup from {c2}",
        "fill {c1} with {c2}'s contents",
        "serve the soup into {c1}",
    ),
    "stack": (
        "stack {i1} on {i2}",
        "put {i1} on top of {i2}",
        "stack {i1} onto {i2}",
        "place {i1} on top of {i2}",
    ),
    "unstack": ("unstack {i1} from {i2}", "take {i1} off {i2}", "lift {i1} off {i2}"),
    "wait": ("wait", "wait one step", "wait a moment", "do nothing for now"),
}
"""Per action type, wordings that keep the ids (``wait`` has no ids to keep)."""

IDFREE_TEMPLATES: Mapping[str, tuple[str, ...]] = {
    "move": ("go to the {s2_}", "move over to the {s2_}"),
    "pick-up-item": ("pick up the {i1_}", "grab the {i1_}"),
    "place-item": ("put the {i1_} down on the {s1_}", "set the {i1_} down"),
    "pick-up-container": ("pick up the {c1_}",),
    "place-container": ("put the {c1_} down on the {s1_}",),
    "cook": ("cook the {i1_}",),
    "cut": ("cut the {i1_}", "chop the {i1_} once more"),
    "fry": ("fry the {i1_}",),
    "fill-pot": ("fill the pot with water",),
    "boil-water": ("boil the water",),
    "add-to": ("add the {i1_} to the pot",),
    "fill-bowl": ("serve the soup into the bowl",),
    "stack": ("stack the {i1_} on the {i2_}", "put the {i1_} on top"),
    "unstack": ("take the {i1_} off the {i2_}",),
    "wait": ("wait", "wait a moment"),
}
"""Per action type, wordings without ids (a rule library cannot ground them)."""

UNIT_TEMPLATES: Mapping[str, tuple[str, ...]] = {
    "place-item": ("bring {X} to {s1}", "carry {X} over to {s1}", "get {X} onto {s1}"),
    "place-container": ("bring {X} to {s1}", "carry {X} over to {s1}"),
    "stack": ("stack {X} on {i2}", "put {X} on top of {i2}", "bring {X} over and stack it on {i2}"),
    "cut": ("cut {X} on {s1}", "cut up {X} on {s1}", "chop {X} on {s1}"),
    "cook": ("cook {X} on {s1}", "get {X} cooking on {s1}"),
    "fry": ("fry {X} in {s1}",),
    "fill-pot": ("fill {X} with water", "fill {X} with water at {s1}"),
    "boil-water": ("boil the water in {X}",),
    "add-to": ("add {X} to {c1}", "put {X} into {c1}"),
    "fill-bowl": ("serve the soup into {X}", "fill {X} with soup from {c2}"),
    "wait": ("wait for {X} to be ready", "wait for {X}"),
}
"""Mid-level wordings of a unit (several steps ending with one effect); ``{X}`` is its subject."""

PROCESS_VERB = {"cut": "cut", "cook": "cook", "fry": "fry"}


def fill(template: str, args: Mapping[str, str], base: Mapping[str, str]) -> str:
    """Fill a template: ``{i1}`` with the id, ``{i1_}`` with the noun of its type.

    >>> fill("grab the {i1} on {s1}", {"i1": "onion1", "s1": "board1"}, {})
    'grab the onion1 on board1'
    >>> fill("move to the {s2_}", {"s2": "stove1"}, {"stove1": "stove"})
    'move to the stove'
    """
    values = dict(args)
    for param, value in args.items():
        values[f"{param}_"] = NOUNS.get(base.get(value, ""), base.get(value, value))
    return template.format(**values)


def choose(options: Sequence[str], draw: random.Random) -> str:
    """One of the options, uniformly."""
    return options[draw.randrange(len(options))]


FAVOURITE = 0.5
"""How strongly wording prefers its first templates: template ``k`` has weight ``FAVOURITE**k``.
A model has favourite phrasings, so the same rule keys come back often."""


def favourite(options: Sequence[str], draw: random.Random) -> str:
    """One of the options, the first ones most often (weights ``1, 1/2, 1/4, ...``).

    >>> favourite(["a", "b", "c"], random.Random(0)) in ("a", "b", "c")
    True
    """
    weights = [FAVOURITE**k for k in range(len(options))]
    return draw.choices(list(options), weights=weights)[0]


# -- reading subtasks back -----------------------------------------------------------------


class Verbs:
    r"""Verb classes tried in order: a text's verb is the first whose pattern it matches.

    >>> Verbs(("wait", r"\bwait\b"), ("go", r"\bgo\b|\bwait\b")).of("wait here")
    'wait'
    """

    def __init__(self, *patterns: tuple[str, str]) -> None:
        self._patterns = tuple((name, re.compile(pattern)) for name, pattern in patterns)

    def of(self, text: str) -> str | None:
        """The first verb whose pattern matches somewhere in ``text``; ``None``: none does."""
        return next((name for name, pattern in self._patterns if pattern.search(text)), None)


_SPLIT = re.compile(r",\s*then\s+|\s+and then\s+|\s+then\s+|,\s*and\s+|\s+and\s+|;\s*|,\s+")
_VERBS = Verbs(
    ("wait", r"\bwait\b|\bdo nothing\b"),
    ("unstack", r"\bunstack\b|\boff\b"),
    ("fill-bowl", r"\bserve\b|\bfill\b.*(\bsoup\b|\bcontents\b)"),
    ("fill-pot", r"\bfill\b"),
    ("boil-water", r"\bboil"),
    ("add-to", r"\badd\b|\binto\b"),
    ("stack", r"\bstack|\bon top\b|\bonto\b"),
    ("cut", r"\bcut\b|\bchop|\bslic"),
    ("fry", r"\bfry\b|\bfried\b|\bfrying\b"),
    ("cook", r"\bcook"),
    ("pick", r"\bpick\b|\bgrab|\btake\b|\bfetch|\blift\b"),
    ("put", r"\bplace\b|\bput\b|\bset\b|\bbring\b|\bcarry\b|\bdrop\b|\bget\b"),
    ("move", r"\bgo\b|\bmove\b|\bhead\b|\bwalk"),
    ("prepare", r"\bprepar|\bready\b|\bmake\b|\bassemble|\bhandle|\bfinish"),
)
_ID = re.compile(ROBOTOUILLE_IDS.pattern)
"""A Robotouille id (``bread12``): the env's own id syntax."""


@dataclass(frozen=True, slots=True)
class Clause:
    """One clause of a subtask: its verb class, the object it is about, and the others."""

    verb: str | None
    """``move``, ``pick``, ``put`` (place or stack), ``stack``, ``cut``, ``cook``, ``fry``,
    ``fill-pot``, ``boil-water``, ``add-to``, ``fill-bowl``, ``unstack``, ``wait``,
    ``prepare``, or ``None``."""
    subject: str | None
    """An object id (``onion1``), or ``~base`` for a noun without id (``~onion``)."""
    others: tuple[str, ...]
    """The other objects, ids or ``~base`` nouns, in order."""
    ids: tuple[str, ...]
    """Every id the clause names."""


def clauses(text: str, type_of: Mapping[str, str]) -> tuple[Clause, ...]:
    """Split a subtask into clauses and read each one.

    ``type_of`` maps the state's object ids to their types (``item``, ``container``,
    ``station``, ``player``); the subject is the first item or container.

    >>> types = {"lettuce1": "item", "bread1": "item", "board1": "station", "robot1": "player"}
    >>> [c.verb for c in clauses("cut lettuce1 and stack it on bread1", types)]
    ['cut', 'stack']
    >>> clauses("cut lettuce1 and stack it on bread1", types)[1].subject
    'lettuce1'
    >>> clauses("move to the cutting board", types)[0]
    Clause(verb='move', subject=None, others=('~board',), ids=())
    """
    out: list[Clause] = []
    previous: str | None = None
    for part in _SPLIT.split(text.lower()):
        part = part.strip(" .")
        if not part:
            continue
        bare = _ID.sub("X", part)
        verb = _VERBS.of(bare)
        objects = _objects(part, type_of)
        ids = tuple(o for o in objects if not o.startswith("~") and type_of.get(o) != "player")
        things = [o for o in objects if _kind(o, type_of) in ("item", "container")]
        subject = things[0] if things else None
        pronoun = re.search(r"\b(it|them)\b", part)
        if pronoun is not None and previous is not None:
            first = _first_position(part, things[0]) if things else len(part)
            if pronoun.start() < first:
                subject = previous
        others = tuple(o for o in objects if o != subject and type_of.get(o) != "player")
        if verb == "move" and subject is not None:
            verb = "put"
        out.append(Clause(verb, subject, others, ids))
        previous = subject or previous
    return tuple(out)


def _first_position(part: str, name: str) -> int:
    """Where ``name`` (an id or a ``~base`` noun) first appears in ``part``."""
    if not name.startswith("~"):
        return part.find(name)
    words = [w for w, b in _NOUN_WORDS if b == name[1:]]
    found = [m.start() for w in words for m in re.finditer(rf"\b{re.escape(w)}", part)]
    return min(found, default=len(part))


def _objects(part: str, type_of: Mapping[str, str]) -> list[str]:
    """Ids and id-free nouns of a clause, in order of appearance."""
    found: list[tuple[int, str]] = [(m.start(), m.group(0)) for m in _ID.finditer(part)]
    taken = [(m.start(), m.end()) for m in _ID.finditer(part)]
    for word, base in _NOUN_WORDS:
        for m in re.finditer(rf"\b{re.escape(word)}s?\b", part):
            if any(a <= m.start() < b or m.start() <= a < m.end() for a, b in taken):
                continue
            taken.append((m.start(), m.end()))
            found.append((m.start(), f"~{base}"))
    return [name for _, name in sorted(found)]


_BASE_KIND = {
    **dict.fromkeys(("topbun", "bottombun", "bread", "lettuce", "onion", "tomato"), "item"),
    **dict.fromkeys(("patty", "chicken", "cheese", "potato"), "item"),
    "pot": "container",
    "bowl": "container",
    "water": "meal",
    "soup": "meal",
    **dict.fromkeys(("table", "stove", "board", "fryer", "sink"), "station"),
}


def _kind(name: str, type_of: Mapping[str, str]) -> str:
    if name.startswith("~"):
        return _BASE_KIND.get(name[1:], "")
    if name in type_of:
        return type_of[name]
    base = _ID.match(name)
    return _BASE_KIND.get(base.group(1), "") if base else ""


def kind_of(name: str, type_of: Mapping[str, str]) -> str:
    """The object type of an id or a ``~base`` noun (``""`` when unknown)."""
    return _kind(name, type_of)
