from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from harecap.core import IdSyntax
from harecap.errors import ConfigError
from harecap.rules import IdMatcher, canonical_leaf_text, ids

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
AW = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("Pick up bread12 from table2 using robot1", "pick up bread# from table# using robot#"),
        ("pick up BREAD12 from Table2.", "pick up bread# from table#"),
        ("Do nothing", "do nothing"),
        (
            "Boil pot1's contents on stove1 using robot1",
            "boil pot#'s contents on stove# using robot#",
        ),
        ("Fill bowl1 with pot1\u2019s contents", "fill bowl# with pot#'s contents"),
        ("Stack   patty1\ton patty2", "stack patty# on patty#"),
        ("cut onion1, then stack it!", "cut onion# then stack it"),
        ('"Move robot1 from stove1 to board1"', "move robot# from stove# to board#"),
        ("", ""),
        ("  ?! ", ""),
    ],
)
def test_canonical_robotouille(text: str, key: str) -> None:
    assert canonical_leaf_text(text, RT) == key


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("put apple 1 in/on countertop 1", "put apple # in/on countertop #"),
        ("Take Apple 12 from fridge 1.", "take apple # from fridge #"),
        ("go to  cabinet 3", "go to cabinet #"),
        ("look", "look"),
        ("put it in / on the desk", "put it in on the desk"),
    ],
)
def test_canonical_alfworld(text: str, key: str) -> None:
    assert canonical_leaf_text(text, AW) == key


def test_ids_are_distinct_in_order_of_first_mention() -> None:
    assert ids("stack patty2 on patty1 then patty2", RT) == ("patty2", "patty1")
    assert ids("put Apple 1 in/on countertop 2", AW) == ("apple 1", "countertop 2")
    assert ids("Do nothing", RT) == ()


def test_scan_keeps_every_occurrence() -> None:
    scanned = IdMatcher(RT).scan("stack patty2 on patty1 then patty2")
    assert scanned.occurrences == ("patty2", "patty1", "patty2")
    assert scanned.key == "stack patty# on patty# then patty#"


def test_placeholder_without_a_number_group() -> None:
    syntax = IdSyntax(pattern=r"\b([a-z]+)_[a-z]\b")
    assert canonical_leaf_text("take cup_a", syntax) == "take cup#"


def test_bad_id_syntax_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="not a valid regex"):
        IdMatcher(IdSyntax(pattern=r"([a-z"))
    with pytest.raises(ConfigError, match="type_group 2"):
        IdMatcher(IdSyntax(pattern=r"\b([a-z]+)\d+\b", type_group=2))


_WORDS = st.sampled_from(["pick", "up", "Place", "on", "the", ",", ".", "'s", "in/on", "nothing"])
_RT_IDS = st.builds(
    lambda t, n: f"{t}{n}", st.sampled_from(["bread", "Patty", "table"]), st.integers(1, 99)
)
_TEXT = st.lists(st.one_of(_WORDS, _RT_IDS), max_size=8).map(" ".join)


@given(_TEXT)
def test_canonical_is_idempotent(text: str) -> None:
    key = canonical_leaf_text(text, RT)
    assert canonical_leaf_text(key, RT) == key


@given(_TEXT, st.integers(1, 50))
def test_renumbering_ids_keeps_the_key(text: str, shift: int) -> None:
    renumbered = IdMatcher(RT).regex.sub(
        lambda m: f"{m.group(1)}{int(m.group(2)) + shift}", text.lower()
    )
    assert canonical_leaf_text(renumbered, RT) == canonical_leaf_text(text, RT)


@given(_TEXT)
def test_case_and_spacing_do_not_matter(text: str) -> None:
    assert canonical_leaf_text(f"  {text.upper()}  ", RT) == canonical_leaf_text(text, RT)


@pytest.mark.parametrize(
    ("action", "key"),
    [
        ("Move robot1 from stove1 to board1", "move robot# from stove# to board#"),
        ("Pick up lettuce1 from board1 using robot1", "pick up lettuce# from board# using robot#"),
        (
            "Stack cheese1 on top of bread1 using robot1",
            "stack cheese# on top of bread# using robot#",
        ),
        (
            "Fill pot1 with water from sink2 using robot1",
            "fill pot# with water from sink# using robot#",
        ),
        (
            "Boil pot1's contents on stove1 using robot1",
            "boil pot#'s contents on stove# using robot#",
        ),
        (
            "Fill bowl1 with pot1's contents using robot1",
            "fill bowl# with pot#'s contents using robot#",
        ),
        ("Place lettuce1 on table10 using robot1", "place lettuce# on table# using robot#"),
        ("Do nothing", "do nothing"),
    ],
)
def test_robotouille_action_templates_with_the_env_syntax(action: str, key: str) -> None:
    from harecap.envs.robotouille import ROBOTOUILLE_IDS

    assert canonical_leaf_text(action, ROBOTOUILLE_IDS) == key


@pytest.mark.parametrize(
    ("action", "key"),
    [
        ("take spraybottle 2 from cabinet 2", "take spraybottle # from cabinet #"),
        ("put mug 1 in/on desk 2", "put mug # in/on desk #"),
        ("move apple 2 to fridge 1", "move apple # to fridge #"),
        ("heat potato 1 with microwave 1", "heat potato # with microwave #"),
        ("use desklamp 1", "use desklamp #"),
        ("inventory", "inventory"),
    ],
)
def test_alfworld_commands_with_the_env_syntax(action: str, key: str) -> None:
    from harecap.envs.alfworld import ALFWORLD_IDS

    assert canonical_leaf_text(action, ALFWORLD_IDS) == key


@pytest.mark.parametrize(
    ("pattern", "type_group", "text", "key"),
    [
        # the type name after the number, an id at the very start of the text
        (r"\b(\d+)([a-z]+)\b", 2, "3apple on 12table", "#apple on #table"),
        # a group inside another: the outer one is the placeholder
        (r"\b([a-z]+)((\d)\d*)\b", 1, "take bread12", "take bread#"),
        # a group that took no part in the match is skipped
        (r"\b([a-z]+)(x)?(\d+)\b", 1, "take bread12", "take bread#"),
        # two number groups after the type
        (r"\b([a-z]+) (\d+) (\d+)\b", 1, "look at shelf 1 2", "look at shelf # #"),
    ],
)
def test_every_group_but_the_type_becomes_a_placeholder(
    pattern: str, type_group: int, text: str, key: str
) -> None:
    assert IdMatcher(IdSyntax(pattern=pattern, type_group=type_group)).scan(text).key == key


def test_a_pattern_that_can_match_nothing_finds_the_ids_after_its_empty_matches() -> None:
    loose = IdMatcher(IdSyntax(pattern=r"(?:([a-z]+)(\d+))?"))
    assert loose.scan("pick up bread1") == ("pick up bread#", ("bread1",))
    assert loose.scan_type_words("grab the cheese", {"cheese": "cheese1"}) == (
        "grab the cheese#",
        ("cheese1",),
    )


def test_a_type_word_whose_referent_is_no_id_stays_a_word() -> None:
    matcher = IdMatcher(RT, typed=False)
    found = matcher.scan_type_words(
        "grab the cheese and the pan", {"cheese": "brie", "pan": "pan1"}
    )
    assert found == ("grab the cheese and the #", ("pan1",))
