"""What an ALFWorld conversation shows of the room: receptacles, contents, hands, location."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from harecap.envs.alfworld.dialect import ALFWORLD_IDS
from harecap.sim.reading import SeenObservation

_ID = re.compile(ALFWORLD_IDS.pattern)
"""An ALFWorld id (``countertop 2``): the env's own id syntax."""


def class_of(name: str) -> str:
    """The class of an id (``countertop`` for ``countertop 2``)."""
    return name.rsplit(" ", 1)[0]


_SEE_LIST = re.compile(r"you see (.*?)\.(?:\s|$)")
_ARRIVE = re.compile(r"You arrive at ([a-z]+ \d+)\.")
_ON = re.compile(r"On the ([a-z]+ \d+), you see (.*?)\.(?:\s|$)")
_CLOSED = re.compile(r"The ([a-z]+ \d+) is closed\.")
_OPEN = re.compile(r"The ([a-z]+ \d+) is open\. In it, you see (.*?)\.(?:\s|$)")
_PICK = re.compile(r"You pick up the ([a-z]+ \d+) from the ([a-z]+ \d+)\.")
_PUT = re.compile(r"You (?:put|move) the ([a-z]+ \d+) (?:in/on|to) the ([a-z]+ \d+)\.")
_PROCESS = re.compile(r"You (heat|cool|clean) the ([a-z]+ \d+) using the ([a-z]+ \d+)\.")
_TOGGLE = re.compile(r"You turn on the ([a-z]+ \d+)\.")
_CLOSE = re.compile(r"You close the ([a-z]+ \d+)\.")
_CARRY = re.compile(r"You are carrying: (.*?)\.")


def ids_in(text: str) -> list[str]:
    """The ids a text names, in order (``countertop 2``)."""
    return [f"{m.group(1)} {m.group(2)}" for m in _ID.finditer(text)]


@dataclass
class Room:
    """What is known of the room after the observations so far (built by :func:`room_of`)."""

    receptacles: list[str] = field(default_factory=list)
    contents: dict[str, list[str]] = field(default_factory=dict)
    """Receptacle -> objects seen in it at the last look (only receptacles looked into)."""
    closed: set[str] = field(default_factory=set)
    opened: set[str] = field(default_factory=set)
    """Receptacles seen open and not closed since."""
    at: str | None = None
    holding: str | None = None
    processed: dict[str, set[str]] = field(default_factory=dict)
    """``heat``/``cool``/``clean`` -> objects done."""
    placed: list[tuple[str, str]] = field(default_factory=list)
    """(object, receptacle) for every put, in order."""
    lamp_on: set[str] = field(default_factory=set)
    visited: set[str] = field(default_factory=set)
    dialect: Literal["put", "move"] = "put"


def room_of(observations: Sequence[SeenObservation], latest_valid: Sequence[str]) -> Room:
    """Fold the observations (oldest first) into what is known of the room."""
    room = Room()
    for seen in observations:
        _learn(room, seen.text)
        for action in seen.valid_actions:
            if action.startswith("go to "):
                name = action[len("go to ") :]
                if name not in room.receptacles:
                    room.receptacles.append(name)
            if action.startswith("move ") and " to " in action:
                room.dialect = "move"
    _locate(room, latest_valid)
    return room


def _learn(room: Room, text: str) -> None:
    _learn_places(room, text)
    _learn_hands(room, text)


def _learn_places(room: Room, text: str) -> None:
    if "Looking quickly around you" in text:
        found = _SEE_LIST.search(text)
        if found is not None:
            for name in ids_in(found.group(1)):
                if name not in room.receptacles:
                    room.receptacles.append(name)
    for m in _ARRIVE.finditer(text):
        room.at = m.group(1)
        room.visited.add(m.group(1))
    for m in _ON.finditer(text):
        room.at = m.group(1)
        room.visited.add(m.group(1))
        room.contents[m.group(1)] = ids_in(m.group(2))
    for m in _CLOSED.finditer(text):
        room.at = m.group(1)
        room.visited.add(m.group(1))
        room.closed.add(m.group(1))
    for m in _OPEN.finditer(text):
        room.at = m.group(1)
        room.visited.add(m.group(1))
        room.closed.discard(m.group(1))
        room.opened.add(m.group(1))
        room.contents[m.group(1)] = ids_in(m.group(2))
    for m in _CLOSE.finditer(text):
        room.closed.add(m.group(1))
        room.opened.discard(m.group(1))


def _learn_hands(room: Room, text: str) -> None:
    for m in _PICK.finditer(text):
        room.holding = m.group(1)
        room.contents[m.group(2)] = [
            o for o in room.contents.get(m.group(2), []) if o != m.group(1)
        ]
    for m in _PUT.finditer(text):
        room.holding = None
        room.placed.append((m.group(1), m.group(2)))
        room.contents.setdefault(m.group(2), []).append(m.group(1))
    for m in _PROCESS.finditer(text):
        room.processed.setdefault(m.group(1), set()).add(m.group(2))
    for m in _TOGGLE.finditer(text):
        room.lamp_on.add(m.group(1))
    if "You are not carrying anything." in text:
        room.holding = None
    for m in _CARRY.finditer(text):
        held = ids_in(m.group(1))
        room.holding = held[0] if held else None


def _locate(room: Room, valid: Sequence[str]) -> None:
    """Correct place and hands with the valid actions, which never lie."""
    if not valid:
        return
    go = {a[len("go to ") :] for a in valid if a.startswith("go to ")}
    here = [r for r in room.receptacles if r not in go]
    if room.at not in here:
        examined = [
            a.split(" ", 1)[1] for a in valid if a.startswith(("examine ", "open ", "close "))
        ]
        here_named = [r for r in here if r in examined]
        room.at = here_named[0] if here_named else (here[0] if len(here) == 1 else room.at)
    held = None
    for action in valid:
        ids = ids_in(action)
        if action.startswith(("put ", "move ", "heat ", "cool ", "clean ")) and ids:
            held = ids[0]
            break
        if action.startswith("slice ") and len(ids) == 2:
            held = ids[1]
    if held is not None:
        room.holding = held
    elif room.holding is not None and not any(room.holding in a for a in valid):
        room.holding = None
