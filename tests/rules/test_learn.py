from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from harecap.core import IdSyntax
from harecap.errors import ConfigError
from harecap.rules import (
    LeafEvent,
    RuleGrounder,
    learn_from_leaf_events,
    learn_from_leaves,
    learn_library,
    load_library,
    read_leaf_events,
)
from harecap.rules.settings import GroundingSettings, LearningSettings
from harecap.trajectory import Action, read_episodes
from tests.conftest import ascii_locale_env

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
AW = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")
WriteEpisode = Callable[..., Path]

VALID = [
    "Pick up bread1 from table2 using robot1",
    "Place bread1 on table3 using robot1",
    "Stack patty1 on top of patty2 using robot1",
    "Stack patty2 on top of patty1 using robot1",
    "Do nothing",
]
PICK = ("pick up bread1", "Pick up bread1 from table2 using robot1", "llm", VALID)
PLACE = ("place bread1 on table3", "Place bread1 on table3 using robot1", "llm", VALID)
PICK_KEYS = ("pick up bread#", "pick up bread# from table# using robot#")
PLACE_KEY = "place bread# on table# using robot#"


def keys(library: object) -> dict[tuple[str, str], int]:
    return {(r.task_key, r.action_key): r.support for r in library}  # type: ignore[attr-defined]


def test_learns_only_from_successful_episodes(write_episode: WriteEpisode, tmp_path: Path) -> None:
    write_episode("a", episode_id="a", success=True, leaves=[PICK])
    write_episode("b", episode_id="b", success=False, leaves=[PICK, PLACE])
    write_episode("c", episode_id="c", success=True, leaves=[PICK], finished=False)
    library = learn_library(read_episodes([tmp_path / "run"]))
    assert keys(library) == {PICK_KEYS: 1}
    (rule,) = library
    assert rule.episodes == ("a",)
    assert library.stats["episodes"] == 3
    assert library.stats["successful_episodes"] == 1
    assert library.stats["skipped_failed_episode"] == 3


def test_support_counts_distinct_episodes(write_episode: WriteEpisode, tmp_path: Path) -> None:
    write_episode("a", episode_id="a", success=True, leaves=[PICK, PICK, PICK, PLACE])
    write_episode("b", episode_id="b", success=True, leaves=[PICK])
    library = learn_library(read_episodes([tmp_path / "run"]))
    support = keys(library)
    assert support[PICK_KEYS] == 2
    assert support[("place bread# on table#", "place bread# on table# using robot#")] == 1
    assert library.stats["kept_events"] == 5
    rule = library.for_task("pick up bread#")[0]
    assert rule.episodes == ("a", "b")
    assert rule.examples == (("pick up bread1", "Pick up bread1 from table2 using robot1"),)


def test_construction_filters(write_episode: WriteEpisode, tmp_path: Path) -> None:
    leaves = [
        ("pick up bread1 from table9", "Pick up bread1 from table2 using robot1", "llm", VALID),
        ("prepare the bread", "Pick up bread1 from table2 using robot1", "llm", VALID),
        ("...", "Do nothing", "llm", VALID),
        ("wait", "Do nothing", "llm", VALID),
        ("pick up bread1 from table2", "Pick up bread1 from table2 using robot1", "llm", VALID),
    ]
    write_episode("a", episode_id="a", success=True, leaves=leaves)
    library = learn_library(read_episodes([tmp_path / "run"]))
    assert keys(library) == {("pick up bread# from table#", PICK_KEYS[1]): 1}
    assert library.stats["rejected_ids_not_covered"] == 1
    assert library.stats["rejected_no_ids"] == 2
    assert library.stats["rejected_empty_key"] == 1


def test_sources_setting(write_episode: WriteEpisode, tmp_path: Path) -> None:
    shortcut = ("Place bread1 on table3 using robot1",) * 2 + ("exact_shortcut", VALID)
    fired = ("pick up bread1", "Pick up bread1 from table2 using robot1", "rule", VALID)
    write_episode("a", episode_id="a", success=True, leaves=[shortcut, fired])
    episodes = read_episodes([tmp_path / "run"])
    default = learn_library(episodes)
    assert keys(default) == {("place bread# on table# using robot#",) * 2: 1}
    assert default.settings.sources == ("llm", "exact_shortcut")
    assert default.stats["skipped_source"] == 1
    assert len(learn_library(episodes, settings=LearningSettings(sources=("llm",)))) == 0
    everything = learn_library(
        episodes, settings=LearningSettings(sources=("llm", "exact_shortcut", "rule"))
    )
    assert len(everything) == 2
    assert everything.settings.sources == ("llm", "exact_shortcut", "rule")


def test_min_episodes_and_settings(write_episode: WriteEpisode, tmp_path: Path) -> None:
    write_episode("a", episode_id="a", success=True, leaves=[PICK, PLACE])
    write_episode("b", episode_id="b", success=True, leaves=[PICK])
    library = learn_library(
        read_episodes([tmp_path / "run"]),
        source_runs=["runs/x"],
        settings=LearningSettings(min_episodes=2),
    )
    assert keys(library) == {PICK_KEYS: 2}
    assert library.stats["rules_below_min_episodes"] == 1
    settings = library.settings
    assert (settings.env, settings.id_pattern, settings.min_episodes) == (
        "robotouille",
        RT.pattern,
        2,
    )
    assert settings.source_runs == ("runs/x",)
    assert settings.harecap_version


def test_binding_is_learned_for_order_aware_grounding(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    stack12 = ("stack patty1 on patty2", VALID[2], "llm", VALID)
    stack21 = ("stack patty2 on patty1", VALID[3], "llm", VALID)
    write_episode("a", episode_id="a", success=True, leaves=[stack12])
    write_episode("b", episode_id="b", success=True, leaves=[stack21])
    library = learn_library(read_episodes([tmp_path / "run"]))
    (rule,) = library
    assert rule.binding == (0, 1)
    assert rule.support == 2
    g = RuleGrounder(library, RT, GroundingSettings(min_support=2, order_aware=True))
    assert g.ground("Stack patty2 on patty1", VALID).action == VALID[3]
    assert RuleGrounder(library, RT, GroundingSettings(min_support=2)).ground(
        "Stack patty2 on patty1", VALID
    ).reason == ("no_unique_match")


def test_inconsistent_examples_give_no_binding() -> None:
    leaves = [
        LeafEvent(episode_id="a", success=True, task="stack patty1 on patty2", action=VALID[2]),
        LeafEvent(episode_id="b", success=True, task="stack patty1 on patty2", action=VALID[3]),
    ]
    (rule,) = learn_from_leaves(leaves, ids=RT)
    assert rule.binding is None


def test_id_syntax_comes_from_the_episodes_or_the_caller(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    write_episode("a", episode_id="a", success=True, leaves=[PICK], syntax=None)
    episodes = read_episodes([tmp_path / "run"])
    with pytest.raises(ConfigError, match="records no id_pattern"):
        learn_library(episodes)
    assert len(learn_library(episodes, ids=RT)) == 1
    write_episode("b", episode_id="b", success=True, leaves=[PICK], syntax=AW)
    with pytest.raises(ConfigError, match="learn one library per env"):
        learn_library(read_episodes([tmp_path / "run"]), ids=RT)


def test_one_env_per_library() -> None:
    leaves = [
        LeafEvent(episode_id="a", success=True, task=PICK[0], action=PICK[1], env="robotouille"),
        LeafEvent(episode_id="b", success=True, task=PICK[0], action=PICK[1], env="other"),
    ]
    with pytest.raises(ConfigError, match="one env"):
        learn_from_leaves(leaves, ids=RT)


def test_same_episode_id_in_two_runs_counts_twice(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    write_episode("a", episode_id="t0", success=True, leaves=[PICK])
    write_episode("b", episode_id="t0", success=True, leaves=[PICK])
    (rule,) = learn_library(read_episodes([tmp_path / "run"]))
    assert rule.episodes == ("t0", "t0@2")


def test_leaf_events_file(tmp_path: Path) -> None:
    path = tmp_path / "leaves.jsonl"
    lines = [
        {
            "episode_id": "e1",
            "success": True,
            "task": "check cabinet 1",
            "action": "go to cabinet 1",
            "env": "alfworld",
            "id_pattern": AW.pattern,
        },
        {
            "episode_id": "e2",
            "success": True,
            "task": "Check cabinet 3",
            "action": "go to cabinet 3",
            "env": "alfworld",
        },
        {
            "episode_id": "e3",
            "success": False,
            "task": "check cabinet 2",
            "action": "go to cabinet 2",
            "env": "alfworld",
        },
    ]
    path.write_text("\n".join(json.dumps(line) for line in lines) + "\n\n", encoding="utf-8")
    library = learn_from_leaf_events(path)
    (rule,) = library
    assert (rule.task_key, rule.action_key, rule.support) == (
        "check cabinet #",
        "go to cabinet #",
        2,
    )
    assert library.settings.env == "alfworld"
    assert library.settings.source_runs == (str(path),)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("{not json", "leaves.jsonl:2: not valid JSON"),
        (
            '{"episode_id": "e", "task": "t", "action": "a"}',
            "leaves.jsonl:2: invalid leaf event: success",
        ),
        ('{"episode_id": "e", "success": true, "task": "t", "action": "a", "tsk": 1}', "tsk"),
    ],
)
def test_leaf_events_file_errors_name_the_line(tmp_path: Path, line: str, message: str) -> None:
    path = tmp_path / "leaves.jsonl"
    good = '{"episode_id": "e", "success": true, "task": "t", "action": "a"}'
    path.write_text(f"{good}\n{line}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=message):
        learn_from_leaf_events(path, ids=RT)
    with pytest.raises(ConfigError, match="no such leaf-events file"):
        learn_from_leaf_events(tmp_path / "missing.jsonl", ids=RT)


def _leaf(episode_id: str, task: str = PICK[0], action: str = PICK[1], **kw: object) -> LeafEvent:
    return LeafEvent(episode_id=episode_id, success=True, task=task, action=action, **kw)


def test_the_stats_count_every_event_and_episode() -> None:
    leaves = [
        _leaf("a", source="rule"),
        _leaf("a", source="agent"),
        _leaf("a"),
        _leaf("b", task=PLACE[0], action=PLACE[1]),
        LeafEvent(episode_id="c", success=False, task=PICK[0], action=PICK[1]),
    ]
    library = learn_from_leaves(leaves, LearningSettings(max_examples=1), ids=RT)
    assert keys(library) == {PICK_KEYS: 1, ("place bread# on table#", PLACE_KEY): 1}
    assert {k: library.stats[k] for k in ("leaf_events", "skipped_source", "rules")} == {
        "leaf_events": 5,
        "skipped_source": 2,
        "rules": 2,
    }
    assert (library.stats["episodes"], library.stats["successful_episodes"]) == (3, 2)
    assert library.settings.max_examples == 1


def test_at_most_max_examples_are_kept_per_rule() -> None:
    leaves = [_leaf("a"), _leaf("b", task="Pick up bread1")]
    (rule,) = learn_from_leaves(leaves, LearningSettings(max_examples=1), ids=RT)
    assert rule.support == 2
    assert len(rule.examples) == 1


def test_episodes_without_leaves_still_count(write_episode: WriteEpisode, tmp_path: Path) -> None:
    write_episode("a", episode_id="a", success=True, leaves=[PICK])
    write_episode("b", episode_id="b", success=True, leaves=[])
    library = learn_library(read_episodes([tmp_path / "run"]))
    assert (library.stats["episodes"], library.stats["successful_episodes"]) == (2, 2)


def test_an_empty_stream_records_no_env_and_no_syntax() -> None:
    settings = learn_from_leaves([]).settings
    assert (settings.env, settings.id_pattern, settings.id_type_group) == ("", "", 1)


def test_the_type_group_of_the_syntax_is_recorded(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    nested = IdSyntax(pattern=r"\b(([a-z]+)(\d+))\b", type_group=2)
    assert learn_from_leaves([_leaf("a")], ids=nested).settings.id_type_group == 2
    recorded = [_leaf("a", id_pattern=nested.pattern, id_type_group=2)]
    assert learn_from_leaves(recorded).settings.id_type_group == 2
    write_episode("a", episode_id="a", success=True, leaves=[PICK], syntax=nested)
    library = learn_library(read_episodes([tmp_path / "run"]), LearningSettings(plans=False))
    assert library.settings.id_type_group == 2
    assert "plans" not in library.stats


def test_untyped_keys_with_a_given_syntax() -> None:
    library = learn_from_leaves([_leaf("a")], LearningSettings(typed_ids=False), ids=RT)
    assert keys(library) == {("pick up #", "pick up # from # using #"): 1}


def test_a_missing_syntax_says_how_to_give_it() -> None:
    with pytest.raises(ConfigError, match=r"give the id syntax \(ids=\.\.\., or --env on the"):
        learn_from_leaves([_leaf("a")])


def test_a_rejected_step_does_not_end_the_episode(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    write_episode("a", episode_id="a", success=True, leaves=[PICK, PLACE])
    (episode,) = read_episodes([tmp_path / "run"])
    first = next(i for i, e in enumerate(episode.events) if isinstance(e, Action))
    episode.events[first] = episode.events[first].model_copy(update={"valid": False})
    assert keys(learn_library([episode])) == {("place bread# on table#", PLACE_KEY): 1}


def test_leaf_events_file_with_blank_lines_settings_and_a_syntax(tmp_path: Path) -> None:
    path = tmp_path / "leaves.jsonl"
    line = (
        '{{"episode_id": "{}", "success": true, "task": "check cabinet 1", '
        '"action": "go to cabinet 1"}}'
    )
    path.write_text(f"{line.format('e1')}\n\n{line.format('e2')}\n", encoding="utf-8")
    (rule,) = learn_from_leaf_events(path, ids=AW)
    assert rule.support == 2
    assert len(learn_from_leaf_events(path, LearningSettings(min_episodes=3), ids=AW)) == 0
    path.write_bytes(b'{"episode_id": "\xff"}\n')
    with pytest.raises(ConfigError, match="not UTF-8 text"):
        learn_from_leaf_events(path, ids=AW)


def test_a_step_without_a_node_task_has_an_empty_key(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    write_episode("a", episode_id="a", success=True, leaves=[PICK])
    (episode,) = read_episodes([tmp_path / "run"])
    step = next(i for i, e in enumerate(episode.events) if isinstance(e, Action))
    episode.events[step] = episode.events[step].model_copy(update={"node_task": None})
    library = learn_library([episode])
    assert len(library) == 0
    assert library.stats["rejected_empty_key"] == 1


def test_a_leaf_events_file_is_read_as_utf8_under_an_ascii_locale(tmp_path: Path) -> None:
    """``harecap rules learn --leaf-events`` on a machine whose locale is plain C (ASCII, with
    Python's UTF-8 mode off): a non-ASCII subtask is read as written, not refused."""
    path = tmp_path / "leaves.jsonl"
    event = {"episode_id": "e1", "success": True, "task": "check the café cabinet 1",
             "action": "go to cabinet 1", "env": "alfworld"}  # fmt: skip
    path.write_text(json.dumps(event, ensure_ascii=False) + "\n", encoding="utf-8")
    (read,) = read_leaf_events(path)  # here, whatever this process's locale
    assert read.task == event["task"]
    env = ascii_locale_env()
    out = tmp_path / "lib.json"
    done = subprocess.run(
        [sys.executable, "-m", "harecap", "rules", "learn", "--leaf-events", str(path),
         "-o", str(out)],
        env=env, capture_output=True, text=True, encoding="utf-8", check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    (rule,) = load_library(out)
    assert "café" in rule.task_key
