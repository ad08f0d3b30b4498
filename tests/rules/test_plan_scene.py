"""The scene of an observation: its ids by type, its facts, and what binders pick from them."""

from __future__ import annotations

from harecap.core import IdSyntax, Observation
from harecap.envs.robotouille import ROBOTOUILLE_IDS
from harecap.rules.canonical import IdMatcher
from harecap.rules.plan_scene import Scene

TEXT = "robot1 is at sink1\nYou hold nothing.\ntomato1 is on sink1"


def scene(text: str = TEXT, syntax: IdSyntax = ROBOTOUILLE_IDS) -> Scene:
    return Scene(Observation(text=text, valid_actions=("look",)), IdMatcher(syntax, typed=False))


def test_a_line_without_ids_is_no_fact_of_the_scene() -> None:
    made = scene()
    assert made.facts == {"# is at #": [("robot1", "sink1")], "# is on #": [("tomato1", "sink1")]}
    assert not made.holds("you hold nothing", {})
    assert made.holds("{P0} is at {F0}", {"P0": "robot1", "F0": "sink1"})


def test_the_conditions_are_the_facts_over_bound_ids_only() -> None:
    made = scene()
    assert made.conditions({"P0": "robot1", "F0": "sink1"}) == {"{P0} is at {F0}"}
    everything = {"P0": "robot1", "F0": "sink1", "F1": "tomato1"}
    assert made.conditions(everything) == {"{P0} is at {F0}", "{F1} is on {F0}"}


def test_only_picks_the_ids_of_a_type_and_none_of_a_type_not_seen() -> None:
    made = scene()
    assert made.resolve("only:robot", "F0", {}) == {"robot1"}
    assert made.resolve("only:mug", "F0", {}) == set()


def test_a_type_name_may_hold_a_colon() -> None:
    syntax = IdSyntax(pattern=r"\b([a-z]+:[a-z]+)(\d+)\b")
    made = scene("ns:mug1 is on ns:table2", syntax)
    assert made.by_type == {"ns:mug": {"ns:mug1"}, "ns:table": {"ns:table2"}}
    assert made.resolve("only:ns:mug", "F0", {}) == {"ns:mug1"}


def test_an_id_pattern_that_matches_empty_text_finds_no_empty_id() -> None:
    made = scene(syntax=IdSyntax(pattern=r"(?:\b([a-z]+)(\d+)\b)?"))
    assert made.by_type == {"robot": {"robot1"}, "sink": {"sink1"}, "tomato": {"tomato1"}}
    assert made.seen == {"robot1", "sink1", "tomato1"}
