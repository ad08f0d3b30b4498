from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from harecap.core import IdSyntax
from harecap.rules import LibrarySettings, Rule, RuleLibrary, audit_library, wilson_interval
from harecap.rules.settings import GroundingSettings
from harecap.trajectory import (
    EpisodeEnd,
    EpisodeStart,
    GroundFire,
    JsonlRecorder,
    LLMCall,
    ShadowCheck,
    UsageRecord,
    read_episodes,
)

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
WriteEpisode = Callable[..., Path]

PICK = "pick up bread# from table# using robot#"
LIBRARY = RuleLibrary(
    [
        Rule(task_key="pick up bread#", action_key=PICK, support=3, episodes=("t1", "t2", "t3")),
        Rule(
            task_key="place bread# on table#",
            action_key="place bread# on table# using robot#",
            support=2,
            episodes=("t1", "t2"),
        ),
        Rule(
            task_key="cut onion#",
            action_key="cut onion# on board# using robot#",
            support=1,
            episodes=("t3",),
        ),
    ],
    settings=LibrarySettings(env="robotouille", id_pattern=RT.pattern),
)
VALID = [
    "Move robot1 from table2 to table1",
    "Pick up bread1 from table2 using robot1",
    "Pick up bread2 from table1 using robot1",
    "Place bread1 on table3 using robot1",
    "Cut onion1 on board1 using robot1",
    "Do nothing",
]


@pytest.fixture
def run_dir(write_episode: WriteEpisode, tmp_path: Path) -> Path:
    write_episode(
        "h1",
        episode_id="h1",
        success=True,
        leaves=[
            ("pick up bread1", VALID[1], "llm", VALID),  # fires, agrees
            ("place bread1 on table3", VALID[3], "llm", VALID),  # fires, agrees
            ("cut onion1", VALID[4], "llm", VALID),  # below_support
        ],
    )
    write_episode(
        "h2",
        episode_id="h2",
        success=False,
        leaves=[
            ("pick up bread2", VALID[0], "llm", VALID),  # fires VALID[2]: disagrees
            ("wait", VALID[5], "llm", VALID),  # no_ids
            ("Do nothing", VALID[5], "exact_shortcut", VALID),  # not a model call
        ],
    )
    write_episode(
        "t1", episode_id="t1", success=True, leaves=[("pick up bread1", VALID[1], "llm", VALID)]
    )
    # a grounding call whose action was never written, and events of a HaReCAP run
    recorder = JsonlRecorder(tmp_path / "run" / "episodes" / "h3.jsonl")
    recorder.record(
        EpisodeStart(
            episode_id="h3",
            task_id="h3",
            env="robotouille",
            suite="s",
            goal="g",
            max_steps=5,
            method="harecap",
            model="m",
            id_pattern=RT.pattern,
        )
    )
    recorder.record(
        LLMCall(
            call_id=1, prompt_kind="down", messages=[], raw="", grounding=True, usage=UsageRecord()
        )
    )
    recorder.record(GroundFire(task="pick up bread1", grounder="rules", action=VALID[1]))
    recorder.record(
        ShadowCheck(
            task="pick up bread1",
            rule_action=VALID[1],
            model_action=VALID[1],
            agree=True,
            call_id=2,
        )
    )
    recorder.record(
        ShadowCheck(
            task="pick up bread1", rule_action=VALID[1], model_action=None, agree=False, call_id=3
        )
    )
    recorder.record(EpisodeEnd(success=False, steps=0, termination="max_steps"))
    recorder.close()
    return tmp_path / "run"


def test_audit_figures(run_dir: Path) -> None:
    report = audit_library(LIBRARY, read_episodes([run_dir]), held_out_only=True)
    assert report.library_size == 3
    assert (report.n_episodes, report.n_overlap_episodes) == (3, 1)
    assert report.n_leaf_calls == 5
    assert report.n_unmatched_calls == 1
    assert (report.n_fired, report.n_agree) == (3, 2)
    assert report.firing_rate == pytest.approx(0.6)
    assert report.precision == pytest.approx(2 / 3)
    ci = report.precision_ci
    assert ci is not None
    assert ci == pytest.approx((0.2077, 0.9385), abs=1e-4)
    assert dict(report.abstentions) == {"below_support": 1, "no_ids": 1}
    (case,) = report.disagreements
    assert (case.episode_id, case.task, case.model_action, case.rule_action) == (
        "h2",
        "pick up bread2",
        VALID[0],
        VALID[2],
    )
    assert not case.agree
    rows = [(r.task_key, r.fired, r.agreed) for r in report.per_rule]
    assert rows == [("pick up bread#", 2, 1), ("place bread# on table#", 1, 1)]
    assert (report.n_observed_rule_fires, report.n_shadow_checks, report.n_shadow_agree) == (
        1,
        2,
        1,
    )


def test_audit_includes_training_episodes_unless_held_out_only(run_dir: Path) -> None:
    report = audit_library(LIBRARY, read_episodes([run_dir]))
    assert (report.n_episodes, report.n_overlap_episodes) == (4, 1)
    assert (report.n_leaf_calls, report.n_fired, report.n_agree) == (6, 4, 3)


def test_audit_settings_change_the_replay(run_dir: Path) -> None:
    report = audit_library(
        LIBRARY,
        read_episodes([run_dir]),
        held_out_only=True,
        settings=GroundingSettings(min_support=1),
    )
    assert (report.n_fired, report.n_agree) == (4, 3)
    assert report.to_dict()["precision"] == pytest.approx(0.75)
    assert report.to_dict()["min_support"] == 1


def test_audit_with_nothing_to_audit() -> None:
    report = audit_library(LIBRARY, [])
    assert report.firing_rate is None
    assert report.precision is None
    assert report.to_dict()["precision_ci"] is None


def test_wilson_interval() -> None:
    assert wilson_interval(0, 0) is None
    low, high = wilson_interval(10, 10) or (0.0, 0.0)
    assert high == 1.0
    assert low == pytest.approx(0.7225, abs=1e-4)
    low, high = wilson_interval(0, 5) or (1.0, 1.0)
    assert low == 0.0
    assert high == pytest.approx(0.4345, abs=1e-4)
