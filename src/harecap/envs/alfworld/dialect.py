"""ALFWorld's two command dialects and the text clean-ups the adapter applies: pure functions.

Games built for the original ``json_2.1.1`` release (the data ReAct and ReCAP prompts were
written for) say ``put X in/on Y``; games built with alfworld >= 0.4 say ``move X to Y`` for the
same PDDL action. The adapter shows one form to agents and translates at the boundary.
"""

from __future__ import annotations

import re
from typing import Literal, get_args

from harecap.core import IdSyntax

Dialect = Literal["put", "move"]
"""``"put"``: ``put X in/on Y`` (json_2.1.1 data, ReAct/ReCAP prompts); ``"move"``:
``move X to Y`` (alfworld >= 0.4 data)."""

DIALECTS: tuple[Dialect, ...] = get_args(Dialect)

ALFWORLD_IDS = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b", type_group=1)
"""Object and receptacle ids in ALFWorld text: a lower-case class name, a space, a number
(``apple 1``, ``sinkbasin 1``, ``desklamp 2``)."""

NOTHING_HAPPENS = "Nothing happens."
"""The engine's answer to any command that is not admissible."""

_PUT = re.compile(r"put (?P<o>.+?) in/on (?P<r>.+)")
_MOVE = re.compile(r"move (?P<o>.+?) to (?P<r>.+)")
_PUT_FEEDBACK = re.compile(r"You put the (?P<o>.+?) in/on the (?P<r>.+?)\.")
_MOVE_FEEDBACK = re.compile(r"You move the (?P<o>.+?) to the (?P<r>.+?)\.")
_LOC_PREFIX = re.compile(r"You arrive at loc \d+\. ")
_PUT_TEMPLATE = re.compile(r'template :: "(put \{o\} in/on \{r\}|move \{o\} to \{r\})"')

COMMAND_FORMS: tuple[str, ...] = (
    "go to {r}",
    "open {r}",
    "close {r}",
    "take {o} from {r}",
    "put {o} in/on {r}",
    "move {o} to {r}",
    "put {o} into {r}",
    "put {o} in {r}",
    "heat {o} with {r}",
    "cool {o} with {r}",
    "clean {o} with {r}",
    "slice {o} with {r}",
    "use {o}",
    "examine {o}",
    "inventory",
    "look",
    "help",
)
"""Every command form the ALFWorld grammars produce; ``{o}``/``{r}`` hold one object id each."""

_FORM_PATTERNS = tuple(
    re.compile(re.escape(form).replace(r"\{o\}", "(.+?)").replace(r"\{r\}", "(.+?)"))
    for form in COMMAND_FORMS
)


def to_dialect(command: str, dialect: Dialect) -> str:
    """Write ``command`` in ``dialect``; commands other than put/move are returned unchanged.

    >>> to_dialect("move apple 2 to fridge 1", "put")
    'put apple 2 in/on fridge 1'
    >>> to_dialect("put mug 1 in/on desk 2", "move")
    'move mug 1 to desk 2'
    >>> to_dialect("put mug 1 in/on desk 2", "put")
    'put mug 1 in/on desk 2'
    >>> to_dialect("go to desk 2", "move")
    'go to desk 2'
    """
    source, template = (
        (_MOVE, "put {o} in/on {r}") if dialect == "put" else (_PUT, "move {o} to {r}")
    )
    match = source.fullmatch(command)
    if match is None:
        return command
    return template.format(o=match["o"], r=match["r"])


def feedback_to_dialect(text: str, dialect: Dialect) -> str:
    """Rewrite the engine's put/move feedback sentence in ``dialect``; other text is unchanged.

    >>> feedback_to_dialect("You move the apple 2 to the fridge 1.", "put")
    'You put the apple 2 in/on the fridge 1.'
    >>> feedback_to_dialect("You put the mug 1 in/on the desk 2.", "move")
    'You move the mug 1 to the desk 2.'
    >>> feedback_to_dialect("You pick up the mug 1 from the desk 2.", "move")
    'You pick up the mug 1 from the desk 2.'
    """
    if dialect == "put":
        return _MOVE_FEEDBACK.sub(r"You put the \g<o> in/on the \g<r>.", text)
    return _PUT_FEEDBACK.sub(r"You move the \g<o> to the \g<r>.", text)


def detect_dialect(grammar: str) -> Dialect | None:
    r"""The dialect of a game's grammar (its ``PutObject`` template), or None if it has neither.

    >>> detect_dialect('action PutObject {\n    template :: "move {o} to {r}";')
    'move'
    >>> detect_dialect('template :: "put {o} in/on {r}";')
    'put'
    """
    match = _PUT_TEMPLATE.search(grammar)
    if match is None:
        return None
    return "put" if match.group(1).startswith("put") else "move"


def drop_banner(text: str) -> str:
    r"""Drop the welcome banner of the first observation, as the ReAct and ReCAP harnesses do.

    The paragraphs after the banner are joined with a single newline (their expression is
    ``'\n'.join(obs.split('\n\n')[1:])``).

    >>> drop_banner("-= Welcome to TextWorld, ALFRED! =-\n\nIn a room.\n\nYour task is to: x.")
    'In a room.\nYour task is to: x.'
    """
    return "\n".join(text.split("\n\n")[1:])


def strip_loc_prefix(text: str) -> str:
    """Drop the leading ``You arrive at loc N.`` of json_2.1.1 feedback, as ReAct does.

    >>> strip_loc_prefix("You arrive at loc 24. On the desk 2, you see a alarmclock 1.")
    'On the desk 2, you see a alarmclock 1.'
    >>> strip_loc_prefix("You arrive at desk 2. On the desk 2, you see nothing.")
    'You arrive at desk 2. On the desk 2, you see nothing.'
    """
    match = _LOC_PREFIX.match(text)
    return text[match.end() :] if match else text


def goal_of(intro: str) -> str:
    r"""The task sentence of an intro text (after ``Your task is to: ``), or ``""``.

    >>> goal_of("You are in the middle of a room.\nYour task is to: put a mug in desk.")
    'put a mug in desk.'
    """
    _, marker, rest = intro.rpartition("Your task is to: ")
    return rest.strip() if marker else ""


def command_ids(command: str) -> tuple[str, ...] | None:
    """The object ids in the slots of ``command``, or None if it has none of the known forms.

    >>> command_ids("take apple 1 from countertop 2")
    ('apple 1', 'countertop 2')
    >>> command_ids("inventory")
    ()
    >>> command_ids("think: where is the apple?") is None
    True
    """
    for pattern in _FORM_PATTERNS:
        match = pattern.fullmatch(command)
        if match is not None:
            return match.groups()
    return None
