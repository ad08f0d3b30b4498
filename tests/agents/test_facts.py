"""The Robotouille packs state every fact of the official prompts, and add none unless asked.

Each official fact is held here as key phrases of our own wording (regular expressions, all
of which must occur in the pack's INIT text). The side-by-side table of the facts is in
docs/agents.md.
"""

from __future__ import annotations

import re

import pytest

from harecap.agents.prompts import Prompt, PromptPack
from harecap.core import Observation

BOTH = ("robotouille_sync", "robotouille_async")

OFFICIAL: dict[str, tuple[str, ...]] = {
    "follow the rules carefully": (r"Follow the rules carefully", r"real world does not"),
    "decompose or give one action": (r"break it down into subtasks or give one action",),
    "previous thought and remaining subtasks are shown": (r"previous thought", r"remain"),
    "error feedback checks syntax only": (r"error feedback", r"neither push you"),
    "reply schema": (r'"think"', r'"subtasks"', r"only that action", r"the list is empty"),
    "kinds of objects": (r"station:", r"item:", r"player:", r"container:", r"meal:"),
    "one item held at a time": (r"holds one item at a time",),
    "an item is acted on only on a station holding it alone": (
        r"only while it lies on a station",
        r"holds this single item",
    ),
    "items stack only on top": (r"stack only upwards", r"never slide one underneath"),
    "a container must contain a meal": (r"only when it already holds a meal",),
    "a meal can move between containers": (r"meal can be moved from one container",),
    "cut three times": (r"Cut action 3 times",),
    "an occupied station means stacking": (r"is occupied", r"stacked on top"),
    "processes take 3 timesteps": (r"finished 3 timesteps", r"not at once"),
    "wait with n Do nothing": (r'output "Do nothing" n times',),
    "the goal is underspecified": (r"leaves details out on purpose", r"common sense"),
    "use the minimal ingredients": (r"minimal ingredients",),
    "prepare the ingredients": (r"preparation each ingredient needs",),
    "the episode ends at the goal or the time limit": (r"goal is reached or when the time",),
    "ingredients are cut unless the goal says otherwise": (
        r"must be cut .*unless the goal says otherwise",
        r"a whole tomato",
        r"tomato, onion, lettuce",
    ),
    "a stacked item cannot be cut or cooked": (r"stacked on another item cannot be cut or cooked",),
    "two cheeses or two patties are not stacked directly": (
        r"Two cheese slices cannot be stacked directly",
        r"neither can two patties",
    ),
    "completed items go only on tables": (r"finished dish is placed on a table and on nothing",),
    "sandwich recipe": (r"Sandwich: on an empty table", r"bottom slice touches the table"),
    "hamburger recipe": (r"Hamburger: on an empty table", r"bottom bun touches the table"),
    "soup recipe": (r"Soup: fill a pot with water", r"bowl"),
}
OFFICIAL_ASYNC: dict[str, tuple[str, ...]] = {
    "the four timed actions": (r'"Cook <item>', r'"Fry <item>', r'"Fill <pot>', r'"Boil <pot>'),
    "the starting timestep does not count": (r"start one does NOT count",),
    "other work while waiting": (r"While a process runs you can do other things",),
    "a hamburger has every named ingredient": (r"Every ingredient in the burger's name goes in",),
    "a patty is stacked on the bottom bun": (r"patty is stacked directly on the bottom bun",),
    "soup is filled at the sink and boiled on a stove": (r"water at the sink", r"on a stove"),
}
ADDED: dict[str, str] = {
    "meat must be cooked": r"Meat \(patties, chicken\) must be cooked",
    "the robot acts where it stands": r"acts only at the station where it stands",
    "stacked items cannot be picked up": r"cannot pick up an item that has something on top",
}
ADDED_ASYNC: dict[str, str] = {
    "processes pause when the item is moved": r"the process pauses",
    "fries and onion rings need cutting": r"fried only after they are cut",
}


def _init(pack: str, *, extra_rules: bool = False) -> str:
    prompt = Prompt(kind="init", task="make a burger", observation=Observation(text="state"))
    return PromptPack(pack, extra_rules=extra_rules).render(prompt)


def _facts(pack: str) -> dict[str, tuple[str, ...]]:
    return {**OFFICIAL, **(OFFICIAL_ASYNC if pack == "robotouille_async" else {})}


@pytest.mark.parametrize("pack", BOTH)
def test_the_pack_states_every_official_fact(pack: str) -> None:
    text = _init(pack)
    missing = [
        fact
        for fact, phrases in _facts(pack).items()
        if not all(re.search(p, text, re.IGNORECASE) for p in phrases)
    ]
    assert missing == []


@pytest.mark.parametrize("pack", BOTH)
def test_the_rule_reminder_restates_the_facts(pack: str) -> None:
    text = PromptPack(pack).rule_reminder()
    for fact, phrases in _facts(pack).items():
        if fact != "follow the rules carefully":  # the system text, stated once in INIT
            assert all(re.search(p, text, re.IGNORECASE) for p in phrases), fact


@pytest.mark.parametrize("pack", BOTH)
def test_additions_are_off_by_default_and_a_setting(pack: str) -> None:
    added = {**ADDED, **(ADDED_ASYNC if pack == "robotouille_async" else {})}
    plain, extended = _init(pack), _init(pack, extra_rules=True)
    assert [f for f, p in added.items() if re.search(p, plain)] == []
    assert [f for f, p in added.items() if not re.search(p, extended)] == []
