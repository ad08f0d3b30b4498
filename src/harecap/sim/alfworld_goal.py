"""An ALFWorld task sentence read into a goal, and where a person looks for each object."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

TaskKind = Literal["put", "clean", "heat", "cool", "two", "look"]

APPLIANCE = {"clean": "sinkbasin", "heat": "microwave", "cool": "fridge"}
LAMPS = ("desklamp", "floorlamp")

_FOOD = ("fridge", "countertop", "diningtable", "sinkbasin", "garbagecan", "microwave", "cabinet")
_DISH = ("cabinet", "countertop", "diningtable", "sinkbasin", "fridge", "microwave", "shelf")
_CUP = ("coffeemachine", "countertop", "cabinet", "diningtable", "sinkbasin", "fridge", "shelf")
_COOKWARE = ("stoveburner", "countertop", "cabinet", "diningtable", "sinkbasin", "fridge")
_CUTLERY = ("drawer", "countertop", "diningtable", "sinkbasin", "cabinet")
_SPICE = ("countertop", "cabinet", "diningtable", "shelf", "drawer")
_CLEANING = ("sinkbasin", "countertop", "cabinet", "bathtubbasin", "toilet", "shelf", "drawer")
_PAPER = ("toiletpaperhanger", "cabinet", "toilet", "countertop", "drawer", "shelf", "garbagecan")
_BOTTLE = ("fridge", "countertop", "cabinet", "diningtable", "shelf", "garbagecan")
SMALL = (
    "desk",
    "sidetable",
    "dresser",
    "shelf",
    "drawer",
    "bed",
    "coffeetable",
    "diningtable",
    "countertop",
    "armchair",
    "sofa",
    "cabinet",
    "tvstand",
    "safe",
    "ottoman",
)
_LAMP_PLACES = ("sidetable", "desk", "dresser", "shelf", "nightstand", "coffeetable", "cabinet")

PRIORS: Mapping[str, tuple[str, ...]] = {
    **dict.fromkeys(("apple", "tomato", "potato", "lettuce", "bread", "egg"), _FOOD),
    **dict.fromkeys(("bowl", "plate"), _DISH),
    **dict.fromkeys(("mug", "cup"), _CUP),
    **dict.fromkeys(("pan", "pot", "kettle"), _COOKWARE),
    **dict.fromkeys(("fork", "spoon", "knife", "butterknife", "spatula", "ladle"), _CUTLERY),
    **dict.fromkeys(("saltshaker", "peppershaker"), _SPICE),
    **dict.fromkeys(("dishsponge", "soapbar", "soapbottle", "spraybottle", "cloth"), _CLEANING),
    **dict.fromkeys(("toiletpaper", "papertowelroll", "tissuebox"), _PAPER),
    **dict.fromkeys(("winebottle", "glassbottle"), _BOTTLE),
    "pillow": ("bed", "sofa", "armchair", "ottoman"),
    **dict.fromkeys(LAMPS, _LAMP_PLACES),
}
"""Per object class, the receptacle classes where a person looks first (common sense)."""


@dataclass(frozen=True, slots=True)
class GoalSpec:
    """An ALFWorld task sentence, read."""

    kind: TaskKind
    obj: str
    """The object class (``apple``)."""
    target: str
    """The receptacle class to put it in, or the lamp class for ``look``."""


_GOALS: tuple[tuple[re.Pattern[str], TaskKind | None], ...] = (
    (
        re.compile(r"^put (?:a|an|some) (clean|hot|cool) (\w+) (?:in|on|in/on) (?:the )?(\w+)$"),
        None,
    ),
    (
        re.compile(
            r"^(clean|heat|cool) (?:a|an|some|the) (\w+) and put it (?:in|on) (?:the )?(\w+)$"
        ),
        None,
    ),
    (re.compile(r"^(?:put two|find two) (\w+) (?:and put them )?(?:in|on) (?:the )?(\w+)$"), "two"),
    (re.compile(r"^examine (?:a|an|the) (\w+) with (?:a|an|the) (\w+)$"), "look"),
    (re.compile(r"^look at (?:a|an|the )?(\w+) under (?:a|an|the) (\w+)$"), "look"),
    (re.compile(r"^put (?:a|an|some|the) (\w+) (?:in|on|in/on) (?:the )?(\w+)$"), "put"),
)
_ADJECTIVE: Mapping[str, TaskKind] = {
    "clean": "clean",
    "hot": "heat",
    "cool": "cool",
    "heat": "heat",
}


def read_goal(text: str) -> GoalSpec | None:
    """Read an ALFWorld task sentence.

    >>> read_goal("put a hot cup in cabinet")
    GoalSpec(kind='heat', obj='cup', target='cabinet')
    >>> read_goal("find two pillow and put them in sofa.")
    GoalSpec(kind='two', obj='pillow', target='sofa')
    >>> read_goal("look at bowl under the desklamp")
    GoalSpec(kind='look', obj='bowl', target='desklamp')
    """
    sentence = " ".join(text.lower().strip().rstrip(".").split())
    for pattern, kind in _GOALS:
        m = pattern.match(sentence)
        if m is None:
            continue
        groups = m.groups()
        if kind is None:
            return GoalSpec(_ADJECTIVE[groups[0]], groups[1], groups[2])
        return GoalSpec(kind, groups[0], groups[1])
    return None
