"""Rules that transfer: untyped id placeholders (the library setting ``typed_ids: false``)."""

from __future__ import annotations

from pathlib import Path

from harecap.core import IdSyntax
from harecap.rules import RuleGrounder, learn_library, load_library
from harecap.rules.canonical import IdMatcher
from harecap.rules.settings import LearningSettings
from harecap.trajectory import read_episodes
from tests.rules.conftest import WriteEpisode

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
AW = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")
VALID = [
    "Stack patty1 on top of bottombun1 using robot1",
    "Move robot1 from table1 to stove1",
    "Pick up patty1 from table1 using robot1",
]


def test_untyped_keys_drop_the_type_names() -> None:
    typed, untyped = IdMatcher(RT), IdMatcher(RT, typed=False)
    text = "Stack lettuce1 on top of bread2 using robot1"
    assert typed.scan(text).key == "stack lettuce# on top of bread# using robot#"
    assert untyped.scan(text) == (
        "stack # on top of # using #",
        ("lettuce1", "bread2", "robot1"),
    )
    assert IdMatcher(AW, typed=False).scan("put apple 1 in/on countertop 2").key == "put # in/on #"


def _run(write_episode: WriteEpisode) -> Path:
    for name in ("a", "b"):
        write_episode(
            name,
            episode_id=name,
            success=True,
            leaves=[
                ("stack lettuce1 on bread1", "Stack lettuce1 on top of bread1 using robot1", "llm",
                 ["Stack lettuce1 on top of bread1 using robot1"]),
                ("go to table2", "Move robot1 from board1 to table2", "llm",
                 ["Move robot1 from board1 to table2", "Move robot1 from board1 to stove1"]),
            ],
        )  # fmt: skip
    return write_episode("c", episode_id="c", success=True, leaves=[]).parent


def test_an_untyped_library_fires_on_object_types_it_never_saw(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    episodes = read_episodes([_run(write_episode)])
    typed = learn_library(episodes)
    untyped = learn_library(episodes, settings=LearningSettings(typed_ids=False))
    assert not untyped.settings.typed_ids
    assert {r.task_key for r in untyped} == {"stack # on #", "go to #"}
    path = tmp_path / "lib.json"
    untyped.save(path)
    assert '"typed_ids": false' in path.read_text()
    loaded = load_library(path)
    assert not loaded.settings.typed_ids
    paper, transfer = RuleGrounder(typed, RT), RuleGrounder(loaded, RT)
    assert paper.ground("stack patty1 on bottombun1", VALID).reason == "no_rule"
    assert transfer.ground("stack patty1 on bottombun1", VALID).action == VALID[0]
    # Another location type and another robot position: still the one covering move.
    assert paper.ground("go to stove1", VALID).reason == "no_rule"
    assert transfer.ground("go to stove1", VALID).action == VALID[1]
    # UniqueMatch still guards it: the task's ids must be covered by exactly one action.
    assert transfer.ground("stack patty2 on bottombun1", VALID).reason == "no_unique_match"
