"""Id-free leaves bound by type word (the library setting ``type_words``)."""

from __future__ import annotations

import json
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from harecap.cli.rules import app
from harecap.core import IdSyntax
from harecap.rules import (
    LeafEvent,
    Rule,
    RuleGrounder,
    RuleLibrary,
    learn_from_leaves,
    learn_library,
    load_library,
)
from harecap.rules.canonical import IdMatcher
from harecap.rules.library import LibrarySettings
from harecap.rules.settings import LearningSettings
from harecap.trajectory import read_episodes
from tests.rules.conftest import WriteEpisode

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
AW = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")
PICK_CHEESE = "Pick up cheese1 from table3 using robot1"
TO_STOVE = "Move robot1 from table3 to stove1"


def test_type_words_become_the_placeholder_of_their_referent() -> None:
    untyped, typed = IdMatcher(RT, typed=False), IdMatcher(RT)
    action = untyped.scan(PICK_CHEESE)
    referents = untyped.referents(action, unique=True)
    assert referents == {"cheese": "cheese1", "table": "table3", "robot": "robot1"}
    assert untyped.scan_type_words("Grab the cheese.", referents) == ("grab the #", ("cheese1",))
    assert typed.scan_type_words("grab the cheese", referents).key == "grab the cheese#"
    # The key equals that of the same leaf written with its id, so both feed one rule.
    assert (
        typed.scan_type_words("grab the cheese", referents).key
        == typed.scan("grab the cheese1").key
    )
    # Only whole words; a text with an id is scanned as usual.
    assert untyped.scan_type_words("grab the cheeses", referents).occurrences == ()
    assert untyped.scan_type_words("grab cheese2", referents) == untyped.scan("grab cheese2")
    # ALFWorld ids keep their number group as #.
    alf = IdMatcher(AW)
    seen = alf.referents(alf.scan("take apple 1 from countertop 2"), unique=True)
    assert alf.scan_type_words("take the apple", seen) == ("take the apple #", ("apple 1",))


def test_a_type_named_by_two_ids_is_no_unique_referent() -> None:
    matcher = IdMatcher(RT, typed=False)
    action = matcher.scan("Move robot1 from table1 to table2")
    assert matcher.referents(action, unique=True) == {"robot": "robot1"}
    assert matcher.referents(action) == {"robot": "robot1", "table": "table1"}
    assert matcher.type_of("bottombun12") == "bottombun"
    assert matcher.type_of("not an id") is None


def _run(write_episode: WriteEpisode) -> Path:
    for name in ("a", "b"):
        write_episode(
            name,
            episode_id=name,
            success=True,
            leaves=[
                ("grab the cheese", PICK_CHEESE, "llm", [PICK_CHEESE, TO_STOVE]),
                ("move over to the stove", TO_STOVE, "llm", [PICK_CHEESE, TO_STOVE]),
                ("move over to the table", "Move robot1 from table1 to table2", "llm",
                 ["Move robot1 from table1 to table2"]),
            ],
        )  # fmt: skip
    return write_episode("c", episode_id="c", success=True, leaves=[]).parent


def test_learning_binds_type_words_only_with_the_setting(write_episode: WriteEpisode) -> None:
    episodes = read_episodes([_run(write_episode)])
    paper = learn_library(episodes, settings=LearningSettings(typed_ids=False))
    assert len(paper) == 0
    assert paper.stats["rejected_no_ids"] == 6
    library = learn_library(episodes, settings=LearningSettings(typed_ids=False, type_words=True))
    assert library.settings.type_words
    assert {(r.task_key, r.action_key, r.support, r.binding) for r in library} == {
        ("grab the #", "pick up # from # using #", 2, (0,)),
        ("move over to the #", "move # from # to #", 2, (2,)),
    }
    # "the table" names two tables of its action: no referent, still rejected.
    assert library.stats["type_word_events"] == 4
    assert library.stats["rejected_no_ids"] == 2


def test_the_grounder_binds_a_type_word_at_the_rules_position(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    episodes = read_episodes([_run(write_episode)])
    path = tmp_path / "lib.json"
    learn_library(episodes, settings=LearningSettings(typed_ids=False, type_words=True)).save(path)
    assert '"type_words": true' in path.read_text()
    grounder = RuleGrounder(load_library(path), RT)
    paper = RuleGrounder(learn_library(episodes, settings=LearningSettings(typed_ids=False)), RT)
    valid = [
        "Pick up lettuce1 from board1 using robot1",
        "Move robot1 from board1 to stove2",
        "Move robot1 from board1 to table1",
    ]
    assert paper.ground("grab the lettuce", valid).reason == "no_ids"
    fired = grounder.ground("grab the lettuce", valid)
    assert (fired.action, fired.details["type_words"]) == (valid[0], ["lettuce"])
    assert grounder.ground("move over to the stove", valid).action == valid[1]
    # Two stoves to go to: no unique match. No such type among the valid actions: no ids.
    two_stoves = [*valid, "Move robot1 from board1 to stove3"]
    assert grounder.ground("move over to the stove", two_stoves).reason == "no_unique_match"
    assert grounder.ground("grab the tomato", valid).reason == "no_ids"
    # The robot stands at a board: "the board" is the move's source, never its destination.
    assert grounder.ground("move over to the board", valid).reason == "no_unique_match"


def test_a_decision_by_type_word_records_the_key_it_looked_up() -> None:
    settings = LibrarySettings(id_pattern=RT.pattern, typed_ids=False, type_words=True)
    bound = Rule(task_key="grab the #", action_key="pick up # from # using #", support=5,
                 binding=(0,))  # fmt: skip
    grounder = RuleGrounder(RuleLibrary([bound], settings=settings), RT)
    decision = grounder.ground("grab the cheese", [PICK_CHEESE])
    assert decision.action == PICK_CHEESE
    assert decision.details["task_key"] == "grab the #"
    assert decision.details["type_words"] == ["cheese"]


def test_a_rule_without_binding_never_fires_by_type_word() -> None:
    settings = LibrarySettings(id_pattern=RT.pattern, typed_ids=False, type_words=True)
    rule = Rule(task_key="grab the #", action_key="pick up # from # using #", support=5)
    bound = Rule(task_key="grab the #", action_key="pick up # from # using #", support=5,
                 binding=(0,))  # fmt: skip
    valid = ["Pick up cheese1 from table3 using robot1"]
    assert RuleGrounder(RuleLibrary([rule], settings=settings), RT).ground(
        "grab the cheese", valid
    ).reason == ("no_unique_match")
    assert (
        RuleGrounder(RuleLibrary([bound], settings=settings), RT)
        .ground("grab the cheese", valid)
        .action
        == (valid[0])
    )
    # Old files have no such setting: it reads as off.
    data = json.loads(
        RuleLibrary([bound], settings=settings.model_copy(update={"type_words": False}))
        .settings.model_dump_json()
    )  # fmt: skip
    data.pop("type_words")
    assert not LibrarySettings.model_validate(data).type_words


def test_rules_learn_type_words_flag(write_episode: WriteEpisode, tmp_path: Path) -> None:
    run = _run(write_episode)
    out = tmp_path / "lib.json"
    result = CliRunner().invoke(
        app, ["learn", str(run), "-o", str(out), "--untyped-ids", "--type-words"]
    )
    assert result.exit_code == 0, result.output
    library = load_library(out)
    assert library.settings.type_words
    assert len(library) == 2


ITEMS = ("cheese", "lettuce", "patty")
STATIONS = ("table", "board", "stove")
_N = st.integers(1, 2)
_ACTION = st.one_of(
    st.tuples(st.sampled_from(ITEMS), _N, st.sampled_from(STATIONS), _N).map(
        lambda t: f"Pick up {t[0]}{t[1]} from {t[2]}{t[3]} using robot1"
    ),
    st.tuples(st.sampled_from(STATIONS), _N, st.sampled_from(STATIONS), _N).map(
        lambda t: f"Move robot1 from {t[0]}{t[1]} to {t[2]}{t[3]}"
    ),
)
_TASK = st.one_of(
    st.sampled_from(ITEMS).map(lambda w: f"grab the {w}"),
    st.sampled_from(STATIONS).map(lambda w: f"move over to the {w}"),
    st.tuples(st.sampled_from(STATIONS), st.integers(1, 2)).map(lambda t: f"go to {t[0]}{t[1]}"),
    st.just("wait a moment"),
)
_LIBRARY = [
    Rule(task_key="grab the #", action_key="pick up # from # using #", support=3, binding=(0,)),
    Rule(task_key="move over to the #", action_key="move # from # to #", support=3, binding=(2,)),
    Rule(task_key="go to #", action_key="move # from # to #", support=3, binding=(2,)),
]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task=_TASK, valid=st.lists(_ACTION, max_size=8).map(lambda v: [*dict.fromkeys(v)]))
def test_type_words_only_add_firings_on_id_free_tasks(task: str, valid: list[str]) -> None:
    base = LibrarySettings(id_pattern=RT.pattern, typed_ids=False)
    paper = RuleGrounder(RuleLibrary(_LIBRARY, settings=base), RT).ground(task, valid)
    words = RuleGrounder(
        RuleLibrary(_LIBRARY, settings=base.model_copy(update={"type_words": True})), RT
    ).ground(task, valid)
    if paper.reason != "no_ids":
        assert (words.action, words.reason) == (paper.action, paper.reason)
        return
    if words.action is None:
        return
    # A firing is a valid action with an object of the named type at the bound position,
    # and it is the only valid action of the rule's shape that has one.
    assert words.action in valid
    matcher = IdMatcher(RT, typed=False)
    word = task.rsplit(" ", 1)[1]
    position = 0 if task.startswith("grab") else 2
    fitting = [
        a
        for a in valid
        if matcher.scan(a).key == matcher.scan(words.action).key
        and matcher.type_of(matcher.scan(a).occurrences[position]) == word
    ]
    assert fitting == [words.action]


def test_leaf_events_learn_type_words_too() -> None:
    leaves = [
        LeafEvent(episode_id=e, success=True, task="grab the cheese", action=PICK_CHEESE,
                  env="robotouille", id_pattern=RT.pattern)
        for e in ("a", "b")
    ]  # fmt: skip
    assert len(learn_from_leaves(leaves)) == 0
    (rule,) = learn_from_leaves(leaves, settings=LearningSettings(type_words=True)).rules
    assert (rule.task_key, rule.support, rule.binding) == ("grab the cheese#", 2, (0,))
