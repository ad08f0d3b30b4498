"""Plan reflexes (rules side): learning decompositions from DOWN calls, binding ids, the file."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harecap.core import IdSyntax, Message, Observation, Planner
from harecap.envs.robotouille import ROBOTOUILLE_IDS
from harecap.errors import ConfigError
from harecap.rules import learn_library, load_library
from harecap.rules.canonical import IdMatcher
from harecap.rules.learn import with_plans
from harecap.rules.library import LibrarySettings, Rule, RuleLibrary, from_data, to_json
from harecap.rules.plan_audit import audit_plans
from harecap.rules.plan_rule import PlanRule
from harecap.rules.plans import (
    DownExample,
    PlanGrounder,
    down_examples,
    episode_down_examples,
    first_observation,
    learn_plans,
)
from harecap.rules.settings import LearningSettings
from harecap.trajectory import (
    Action,
    EpisodeEnd,
    EpisodeStart,
    JsonlRecorder,
    LLMCall,
    NodePush,
    UsageRecord,
    read_episode,
    read_episodes,
)
from tests.conftest import HarecapCommand
from tests.rules.conftest import RT

START = "robot1 is at fryer1\nrobot1 is holding tomato1\nsink1 is a sink\nfryer2 is a fryer"
PROMPT = f"You are robot1.\nHere is the current observation:\n{START}\n\nGoal: lunch"
BRING = ("Move robot1 from fryer1 to sink1", "place tomato1 on sink1")


def _example(episode_id: str, **kw: object) -> DownExample:
    values: dict[str, object] = {
        "episode_id": episode_id,
        "success": True,
        "task": "bring tomato1 to sink1",
        "subtasks": BRING,
        "observation": Observation(text=START),
    }
    values.update(kw)
    return DownExample(**values)  # type: ignore[arg-type]


def _call(call_id: int, node: str, depth: int, kind: str, subtasks: Sequence[str]) -> LLMCall:
    return LLMCall(
        call_id=call_id,
        node_id=node,
        depth=depth,
        prompt_kind=kind,
        messages=[],
        raw="{}",
        parsed={"think": "", "subtasks": list(subtasks)},
        usage=UsageRecord(prompt_tokens=10, completion_tokens=5),
    )


def _write_episode(path: Path, episode_id: str, *, success: bool = True) -> Path:
    """Root INIT, a DOWN at depth 1 before any step, a step, then a second depth-1 DOWN."""
    recorder = JsonlRecorder(path)
    recorder.record(
        EpisodeStart(
            episode_id=episode_id,
            task_id=episode_id,
            env="robotouille",
            suite="robotouille/test",
            goal="make lunch",
            max_steps=20,
            method="recap",
            model="scripted",
            id_pattern=RT.pattern,
        )
    )
    init_messages = recorder.message_refs([Message("user", PROMPT)])
    recorder.record(NodePush(node_id="n0", parent_id=None, depth=0, task="make lunch"))
    init = _call(0, "n0", 0, "init", ["bring tomato1 to sink1", "cut onion1"])
    recorder.record(init.model_copy(update={"messages": init_messages}))
    recorder.record(NodePush(node_id="n1", parent_id="n0", depth=1, task="bring tomato1 to sink1"))
    recorder.record(_call(1, "n1", 1, "down", BRING))
    recorder.record(NodePush(node_id="n2", parent_id="n1", depth=2, task=BRING[0], call_id=1))
    recorder.record(
        Action(
            t=1,
            action=BRING[0],
            source="exact_shortcut",
            node_id="n2",
            valid_actions=[BRING[0], "Move robot1 from fryer1 to board1"],
            observation="robot1 is at board1",
        )
    )
    recorder.record(NodePush(node_id="n3", parent_id="n0", depth=1, task="cut onion1"))
    recorder.record(_call(2, "n3", 1, "down", ["Cut onion1 on board1 using robot1"]))
    recorder.record(NodePush(node_id="n4", parent_id="n0", depth=1, task="serve onion1"))
    recorder.record(_call(3, "n4", 1, "down", ["go to table1", "place onion1 on table1"]))
    recorder.record(
        Action(
            t=2,
            action="Do nothing",
            source="llm",
            node_id="n4",
            valid_actions=["Do nothing", "Move robot1 from board1 to table1"],
            observation="later",
        )
    )
    recorder.record(EpisodeEnd(success=success, steps=2, termination="goal"))
    recorder.close()
    return path


def test_down_examples_are_non_root_multi_step_down_calls_with_their_observation(
    tmp_path: Path,
) -> None:
    episode = read_episode(_write_episode(tmp_path / "e1.jsonl", "e1"))
    found = list(down_examples(episode))
    assert [(e.task, e.call_id) for e in found] == [
        ("bring tomato1 to sink1", 1),  # the root's INIT and the one-action DOWN are not
        ("serve onion1", 3),
    ]
    first, second = found
    assert first.observation.text == START  # the first prompt's observation, without its rules
    assert first.observation.valid_actions == (BRING[0], "Move robot1 from fryer1 to board1")
    assert second.observation.text == "robot1 is at board1"  # the last step's observation
    assert second.observation.valid_actions == ("Do nothing", "Move robot1 from board1 to table1")


def test_learn_library_learns_plans_with_episode_level_support(tmp_path: Path) -> None:
    for name, success in (("a", True), ("b", True), ("c", False)):
        _write_episode(tmp_path / "run" / "episodes" / f"{name}.jsonl", name, success=success)
    library = learn_library(read_episodes([tmp_path / "run"]))
    by_task = {p.task_key: p for p in library.plans}
    assert set(by_task) == {"bring tomato# to sink#", "serve onion#"}
    bring = by_task["bring tomato# to sink#"]
    assert bring.support == 2
    assert bring.episodes == ("a", "b")
    assert bring.subtasks == ("Move {F0} from {F1} to {P1}", "place {P0} on {P1}")
    assert bring.keys == ("move {F0} from {F1} to {P1}", "place {P0} on {P1}")
    assert bring.binders[0] == ("fact:{F0} is holding {P0}", "only:robot")
    assert library.stats["plan_skipped_failed_episode"] == 2
    assert library.stats["plans"] == 2
    assert not learn_library(
        read_episodes([tmp_path / "run"]), settings=LearningSettings(plans=False)
    ).plans


def test_support_counts_episodes_not_calls() -> None:
    library = learn_plans([_example("e1"), _example("e1"), _example("e2")], RT)
    (plan,) = library.plans
    assert plan.support == 2
    assert len(plan.examples) == 3


def test_a_free_slot_without_a_common_binder_is_not_kept() -> None:
    two_robots = Observation(text=START + "\nrobot2 is at sink1")
    other = _example("e2", observation=Observation(text="robot1 is holding tomato1"))
    kept = learn_plans([_example("e1"), _example("e3", observation=two_robots)], RT)
    assert kept.plans
    assert kept.plans[0].binders[0] == ("fact:{F0} is holding {P0}",)
    library = learn_plans([_example("e1"), other], RT)  # no fact places the robot at F1
    assert library.plans == ()
    assert library.stats["plans_unbindable"] == 1


def _planner(*examples: DownExample, min_support: int = 2) -> PlanGrounder:
    return PlanGrounder(learn_plans(examples, RT), RT, min_support=min_support)


def test_the_grounder_is_a_planner_and_fires_with_bindings() -> None:
    planner: Planner = _planner(_example("e1"), _example("e2"))
    now = Observation(
        text="robot1 is at stove2\nrobot1 is holding tomato4\nsink3 is a sink",
        valid_actions=("Place tomato4 on sink3 using robot1",),
    )
    decision = planner.plan("bring tomato4 to sink3", now)
    assert planner.name == "plans"
    assert decision.fired
    assert decision.reason == "fired"
    assert decision.subtasks == ("Move robot1 from stove2 to sink3", "place tomato4 on sink3")
    assert decision.support == 2
    assert decision.details["bindings"] == {
        "P0": "tomato4",
        "P1": "sink3",
        "F0": "robot1",
        "F1": "stove2",
    }
    assert decision.details["task_key"] == "bring tomato# to sink#"


@pytest.mark.parametrize(
    ("task", "text", "reason"),
    [
        ("bring the tomato over", START, "no_ids"),
        ("cut onion1", START, "no_plan"),
        ("bring tomato1 to sink1", "robot1 is at fryer1\nsink1 is a sink", "unbound"),
        ("bring tomato1 to sink9", START, "unseen_id"),
    ],
)
def test_abstain_reasons(task: str, text: str, reason: str) -> None:
    decision = _planner(_example("e1"), _example("e2")).plan(task, Observation(text=text))
    assert not decision.fired
    assert (decision.reason, decision.subtasks, decision.planner) == (reason, (), "plans")


def test_below_support_and_ambiguous() -> None:
    once = _planner(_example("e1"))
    assert once.plan("bring tomato1 to sink1", Observation(text=START)).reason == "below_support"
    other = ("go to sink1", "place tomato1 on sink1")
    both = _planner(_example("e1"), _example("e2", subtasks=other), min_support=1)
    decision = both.plan("bring tomato1 to sink1", Observation(text=START))
    assert decision.reason == "ambiguous"
    assert len(decision.details["candidates"]) == 2


def test_a_plan_fires_only_in_the_state_its_examples_shared() -> None:
    planner = _planner(_example("e1"), _example("e2"))
    (plan,) = planner.library.plans
    assert "{P1} is a sink" in plan.conditions
    assert "{F0} is at {F1}" in plan.conditions
    not_a_sink = Observation(text=START.replace("sink1 is a sink", "sink1 is a stove"))
    decision = planner.plan("bring tomato1 to sink1", not_a_sink)
    assert decision.reason == "state_differs"
    assert decision.details["rules"] == [plan.id]


def test_binding_is_unique_or_nothing() -> None:
    planner = _planner(_example("e1"), _example("e2"))
    crowd = Observation(
        text=START.replace("robot1 is at fryer1", "robot1 is at fryer1\nrobot1 is at stove1")
    )
    assert planner.plan("bring tomato1 to sink1", crowd).reason == "unbound"


def test_binders_that_pick_different_ids_abstain() -> None:
    # Two robots in sight: robot1 is tied to the plan both as the one holding the tomato and as
    # the one next to the sink. When those facts name different robots, nothing fires.
    seen = (
        "robot1 is holding tomato1\nrobot1 is next to sink1\nrobot2 is at table1\nsink1 is a sink"
    )
    bring = ("Move robot1 to sink1", "place tomato1 on sink1")
    examples = [_example(e, subtasks=bring, observation=Observation(text=seen)) for e in "ab"]
    planner = _planner(*examples)
    (plan,) = planner.library.plans
    assert plan.binders[0] == ("fact:{F0} is holding {P0}", "fact:{F0} is next to {P1}")
    assert planner.plan("bring tomato1 to sink1", Observation(text=seen)).fired
    split = (
        "robot1 is holding tomato1\nrobot2 is next to sink1\nrobot2 is at table1\nsink1 is a sink"
    )
    decision = planner.plan("bring tomato1 to sink1", Observation(text=split))
    assert (decision.fired, decision.reason) == (False, "unbound")


def _library_with_plan() -> RuleLibrary:
    plans = learn_plans([_example("e1"), _example("e2")], RT).plans
    rule = Rule(task_key="cut onion#", action_key="cut onion# on board#", support=2)
    return RuleLibrary([rule], plans=plans)


def test_plans_round_trip_through_the_file(tmp_path: Path) -> None:
    library = _library_with_plan()
    library.save(tmp_path / "lib.json")
    loaded = load_library(tmp_path / "lib.json")
    assert loaded.plans == library.plans
    assert to_json(loaded) == (tmp_path / "lib.json").read_text()
    data = json.loads((tmp_path / "lib.json").read_text())
    data["plans"][0]["keys"][0] = "go to {F1}"
    with pytest.raises(ConfigError, match=r"plans\[0\] has id"):
        from_data(data)


@pytest.mark.parametrize(
    ("binder", "message"),
    [
        ("fact:{F0} is at #", r"binder 'fact:\{F0\} is at #' has a '#': a fact binder names"),
        ("near:{F0}", r"binder 'near:\{F0\}' is neither only:<type> nor fact:<template>"),
        ("robot", "is neither only:<type> nor fact:<template>"),
    ],
)
def test_a_hand_edited_binder_the_grounder_cannot_read_is_refused_on_load(
    tmp_path: Path, binder: str, message: str
) -> None:
    """Libraries come from anywhere: a binder that would fail the grounder mid-run (a bare
    ``#`` broke ``Scene.resolve``) is one line naming it when the library is read."""
    library = _library_with_plan()
    assert any(library.plans[0].binders)  # the plan has a free slot to edit
    library.save(tmp_path / "lib.json")
    data = json.loads((tmp_path / "lib.json").read_text())
    slot = next(n for n, b in enumerate(data["plans"][0]["binders"]) if b)
    data["plans"][0]["binders"][slot][0] = binder
    (tmp_path / "lib.json").write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"invalid rule library: .*" + message):
        load_library(tmp_path / "lib.json")


def test_a_library_without_plans_keeps_its_old_file_text(tmp_path: Path) -> None:
    rule = Rule(task_key="cut onion#", action_key="cut onion# on board#", support=2)
    text = to_json(RuleLibrary([rule]))
    assert '"plans"' not in text
    old = tmp_path / "old.json"
    old.write_text(text)
    assert to_json(load_library(old)) == text


def test_a_plan_rule_reads_back_as_the_same_plan() -> None:
    plan = _library_with_plan().plans[0]
    assert isinstance(plan, PlanRule)
    again = from_data(json.loads(to_json(_library_with_plan()))).plans[0]
    assert again.id == plan.id
    assert again.binders == plan.binders


@pytest.mark.slow
def test_plans_from_real_sim_trajectories_bind_only_ids_in_sight(
    robotouille_data: Path, tmp_path: Path
) -> None:
    from harecap.config import config_from_data
    from harecap.runs.layout import RunDir
    from harecap.runs.runner import run_suite

    cfg = config_from_data(
        {
            "env": {"kind": "robotouille", "data_dir": str(robotouille_data), "goal_line": False},
            "suite": {
                "name": "robotouille/synchronous",
                "tasks": ["synchronous/[01]_*"],
                "seeds": [42, 84, 126],
            },
            "model": {"kind": "sim", "robotouille_dir": str(robotouille_data)},
            "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
            "grounder": {"kind": "exact"},
            "workers": 1,
        }
    )
    results = run_suite(cfg, RunDir(tmp_path / "run"), command=["test"])
    assert len(results) == 6
    episodes = read_episodes([tmp_path / "run"])
    library = learn_library(episodes)
    assert library.plans, dict(library.stats)
    assert library.stats["plan_kept_calls"] > 0
    library.save(tmp_path / "lib.json")
    loaded = load_library(tmp_path / "lib.json")
    assert loaded.plans == library.plans
    planner = PlanGrounder(loaded, ROBOTOUILLE_IDS, min_support=1)
    untyped = IdMatcher(ROBOTOUILLE_IDS, typed=False)
    fired = agreed = 0
    for episode in episodes:
        for example in down_examples(episode):
            decision = planner.plan(example.task, example.observation)
            if not decision.fired:
                continue
            fired += 1
            agreed += decision.subtasks == example.subtasks
            sight = {
                i
                for text in (example.observation.text, *example.observation.valid_actions)
                for i in untyped.scan(text).ids
            }
            used = {i for s in decision.subtasks for i in untyped.scan(s).ids}
            assert used <= sight, (example.task, decision.details)
    assert fired > 0
    assert agreed > 0  # in-sample, a call's own decomposition comes back


def test_the_audit_replays_down_calls_for_coverage_and_agreement(tmp_path: Path) -> None:
    for name in ("a", "b"):
        _write_episode(tmp_path / "train" / "episodes" / f"{name}.jsonl", name)
    _write_episode(tmp_path / "test" / "episodes" / "c.jsonl", "c")
    library = learn_library(read_episodes([tmp_path / "train"]))
    report = audit_plans(library, read_episodes([tmp_path / "test"]), min_support=2)
    # c's DOWN calls: the plan one (fires, same list), a one-action DOWN and "serve onion1",
    # whose plan binds table1 (the only table in the valid actions) but onion1 is not in sight
    assert (report.n_down_calls, report.n_multi_calls) == (3, 2)
    assert (report.n_fired, report.n_exact, report.n_canonical) == (1, 1, 1)
    assert report.coverage == pytest.approx(1 / 3)
    assert report.agreement == 1.0
    assert report.abstentions == {"no_plan": 1, "unseen_id": 1}
    assert report.per_plan[0].task_key == "bring tomato# to sink#"
    data = report.to_dict()
    assert data["coverage_multi"] == 0.5
    assert data["agreement_ci"][1] == 1.0
    seen = audit_plans(library, read_episodes([tmp_path / "train"]), held_out_only=True)
    assert (seen.n_episodes, seen.n_overlap_episodes, seen.n_down_calls) == (0, 2, 0)


def test_rules_commands_learn_show_and_audit_plans(tmp_path: Path, harecap: HarecapCommand) -> None:
    for name in ("a", "b"):
        _write_episode(tmp_path / "train" / "episodes" / f"{name}.jsonl", name)
    _write_episode(tmp_path / "test" / "episodes" / "c.jsonl", "c")
    lib = tmp_path / "lib.json"
    done = harecap("rules", "learn", tmp_path / "train", "-o", lib)
    assert done.code == 0, done.err
    assert "plans: 2 decompositions from 4 of 4 non-root DOWN calls with 2+ subtasks" in done.out
    shown = harecap("rules", "show", lib)
    assert "plans: 2 decompositions of 2 task keys; by support gate m=1: 2; m=2: 2" in shown.out
    assert "bring tomato# to sink#  ->  Move {F0} from {F1} to {P1} ; place {P0} on {P1}" in (
        shown.out
    )
    audited = harecap("rules", "audit", lib, tmp_path / "test", "--json", tmp_path / "a.json")
    assert audited.code == 0, audited.err
    assert "plan coverage: 0.333 (1/3); of 2+ subtask calls 0.500 (1/2)" in audited.out
    assert "agreement with the model: exact 1.000 (1/1), canonical 1.000 (1/1)" in audited.out
    assert json.loads((tmp_path / "a.json").read_text())["plans"]["n_fired"] == 1


def test_a_decomposition_with_an_id_free_subtask_is_not_learned() -> None:
    stale = ("go over to the sink", "place tomato1 on sink1")
    library = learn_plans([_example("e1", subtasks=stale), _example("e2", subtasks=stale)], RT)
    assert library.plans == ()
    assert library.stats["plan_rejected_idfree_subtask"] == 2


def _scene(tomato: int, sink: int, robot: int, fryer: int) -> tuple[str, str, tuple[str, ...]]:
    text = (
        f"robot{robot} is at fryer{fryer}\nrobot{robot} is holding tomato{tomato}\n"
        f"sink{sink} is a sink"
    )
    subtasks = (
        f"Move robot{robot} from fryer{fryer} to sink{sink}",
        f"place tomato{tomato} on sink{sink}",
    )
    return f"bring tomato{tomato} to sink{sink}", text, subtasks


ids_of_a_scene = st.tuples(*(st.integers(min_value=1, max_value=99) for _ in range(4)))


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])  # CI machines are shared
@given(st.lists(ids_of_a_scene, min_size=2, max_size=4), ids_of_a_scene, st.booleans())
def test_a_plan_transfers_under_any_renaming_of_ids(
    learned: list[tuple[int, int, int, int]], new: tuple[int, int, int, int], extra_robot: bool
) -> None:
    examples = []
    for n, numbers in enumerate(learned):
        task, text, subtasks = _scene(*numbers)
        examples.append(
            _example(f"e{n}", task=task, subtasks=subtasks, observation=Observation(text=text))
        )
    planner = PlanGrounder(learn_plans(examples, RT), RT, min_support=2)
    task, text, subtasks = _scene(*new)
    if extra_robot:  # a second robot holding the same tomato: the binding is no longer unique
        text += f"\nrobot{new[2] + 1} is holding tomato{new[0]}"
    decision = planner.plan(task, Observation(text=text))
    if extra_robot:
        assert not decision.fired
    else:
        assert decision.subtasks == subtasks


def test_rules_learn_with_leaf_events_still_learns_the_runs_plans(
    tmp_path: Path, harecap: HarecapCommand
) -> None:
    for name in ("a", "b"):
        _write_episode(tmp_path / "train" / "episodes" / f"{name}.jsonl", name)
    leaves = tmp_path / "leaves.jsonl"
    leaves.write_text(
        json.dumps(
            {
                "episode_id": "x",
                "success": True,
                "task": "cut onion1",
                "action": "Cut onion1 on board1 using robot1",
            }
        )
        + "\n"
    )
    done = harecap(
        "rules", "learn", tmp_path / "train", "--leaf-events", leaves, "-o", tmp_path / "lib.json"
    )
    assert done.code == 0, done.err
    assert len(load_library(tmp_path / "lib.json").plans) == 2


def test_a_subtask_whose_text_hides_an_id_from_its_template_is_not_learned() -> None:
    aw = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")
    seen = Observation(text="you see a apple 1 on the table 2")
    odd = DownExample(
        episode_id="e1",
        success=True,
        task="put apple 1 in fridge 1",
        subtasks=("take apple  1 from table 2", "go to fridge 1"),
        observation=seen,
    )
    library = learn_plans([odd, odd._replace(episode_id="e2")], aw)
    assert library.plans == ()  # "apple  1" scans as apple 1 but would stay raw in the template
    assert library.stats["plan_rejected_text"] == 2


def test_the_planner_gate_and_its_details() -> None:
    library = learn_plans([_example("e1"), _example("e2")], RT)
    fired = PlanGrounder(library, RT).plan("bring tomato1 to sink1", Observation(text=START))
    assert fired.fired  # the default gate m = 2 lets a plan of two episodes fire
    assert fired.planner == "plans"
    assert fired.details["binders"] == {
        "F0": "fact:{F0} is holding {P0}",
        "F1": "fact:{F0} is at {F1}",
    }
    strict = PlanGrounder(library, RT, min_support=3)
    low = strict.plan("bring tomato1 to sink1", Observation(text=START))
    assert (low.reason, low.details) == (
        "below_support",
        {"task_key": "bring tomato# to sink#", "best_support": 2},
    )
    assert strict.plan("cut onion1", Observation(text=START)).details == {"task_key": "cut onion#"}
    assert strict.plan("bring it", Observation(text=START)).details == {"task_key": "bring it"}
    with pytest.raises(ConfigError, match="min_support must be >= 1, got 0"):
        PlanGrounder(library, RT, min_support=0)


def test_untyped_plans_fire_for_another_object_type() -> None:
    untyped = LearningSettings(typed_ids=False)
    library = learn_plans([_example("e1"), _example("e2")], RT, untyped)
    assert library.settings.typed_ids is False
    (plan,) = library.plans
    assert plan.task_key == "bring # to #"
    now = Observation(text=START.replace("tomato1", "lettuce4"))
    decision = PlanGrounder(library, RT).plan("bring lettuce4 to sink1", now)
    assert decision.subtasks == ("Move robot1 from fryer1 to sink1", "place lettuce4 on sink1")


def test_a_plan_library_records_the_id_syntax() -> None:
    nested = IdSyntax(pattern=r"\b(([a-z]+)(\d+))\b", type_group=2)
    library = learn_plans([_example("e1")], nested)
    assert library.settings.id_pattern == nested.pattern
    assert library.settings.id_type_group == 2
    assert library.settings.typed_ids is True


def test_plans_below_min_episodes_or_unbindable_are_counted_and_skipped() -> None:
    lone = [
        _example("x", task="cut tomato1", subtasks=("go to board1", "cut tomato1")),
        _example("y", task="wash tomato1", subtasks=("go to sink1", "wash tomato1")),
    ]
    kept = [_example("e1"), _example("e2")]
    library = learn_plans([*lone, *kept], RT, LearningSettings(min_episodes=2))
    assert [p.task_key for p in library.plans] == ["bring tomato# to sink#"]
    assert library.stats["plans_below_min_episodes"] == 2
    # nothing in sight ties the robot and the place of these two calls: unbindable
    blind = Observation(text="tomato1 is on table1")
    stray = [
        _example("a", task="cut tomato1", subtasks=("Move robot1 to board1", "cut tomato1"),
                 observation=blind),
        _example("b", task="wash tomato1", subtasks=("Move robot2 to sink1", "wash tomato1"),
                 observation=blind),
    ]  # fmt: skip
    library = learn_plans([*stray, *kept], RT)
    assert [p.task_key for p in library.plans] == ["bring tomato# to sink#"]
    assert library.stats["plans_unbindable"] == 2


def test_a_plan_keeps_its_most_common_wording() -> None:
    lower = ("move robot1 from fryer1 to sink1", BRING[1])
    examples = [_example("e1"), _example("e2", subtasks=lower), _example("e3", subtasks=lower)]
    (plan,) = learn_plans(examples, RT).plans
    assert plan.subtasks[0] == "move {F0} from {F1} to {P1}"


def test_binders_and_conditions_are_those_of_every_example() -> None:
    two_robots = Observation(text=START + "\nrobot2 is at sink1")
    (plan,) = learn_plans([_example("e3", observation=two_robots), _example("e1")], RT).plans
    assert plan.binders[0] == ("fact:{F0} is holding {P0}",)
    extra = Observation(text=START + "\nsink1 is clean")
    (plan,) = learn_plans([_example("e1"), _example("e2", observation=extra)], RT).plans
    assert "{P1} is clean" not in plan.conditions
    assert "{P1} is a sink" in plan.conditions


def test_a_fact_naming_every_bound_id_binds() -> None:
    cook = ("Move robot1 to fryer1", "cook tomato1")
    seen = Observation(text="robot1 is holding tomato1\nrobot1 is at board1\nfryer1 is a fryer")
    examples = [_example(e, task="fry tomato1", subtasks=cook, observation=seen) for e in "ab"]
    (plan,) = learn_plans(examples, RT).plans
    assert plan.binders[0] == ("fact:{F0} is holding {P0}", "only:robot")


def test_a_fact_of_another_robot_listed_first_does_not_hide_the_binding() -> None:
    seen = Observation(text="robot2 is at fryer2\n" + START + "\nrobot2 is holding lettuce1")
    (plan,) = learn_plans(
        [_example("e1", observation=seen), _example("e2", observation=seen)], RT
    ).plans
    assert plan.binders[1] == ("fact:{F0} is at {F1}",)


@pytest.mark.parametrize("bad", ["place tomato1 on {sink1", "place tomato1 on sink1}"])
def test_a_subtask_with_a_brace_is_not_learned(bad: str) -> None:
    library = learn_plans([_example("e1", subtasks=(BRING[0], bad))], RT)
    assert library.plans == ()
    assert library.stats["plan_rejected_text"] == 1


def test_a_subtask_whose_lower_case_is_longer_is_learned_in_lower_case() -> None:
    odd = (BRING[0], "place tomato1 on sink1 \u0130")
    (plan,) = learn_plans([_example("e1", subtasks=odd)], RT).plans
    assert plan.subtasks[1] == "place {P0} on {P1} i\u0307"


def test_a_task_without_ids_is_rejected_as_such() -> None:
    library = learn_plans([_example("e1", task="bring the tomato over")], RT)
    assert library.plans == ()
    assert library.stats["plan_rejected_no_ids"] == 1


def _record(path: Path, *events: object, finished: bool = True, init: bool = True) -> Path:
    """An episode: the start, the root's INIT (with its prompt unless ``init`` is false), then
    ``events`` and, when ``finished``, the end."""
    recorder = JsonlRecorder(path)
    recorder.record(
        EpisodeStart(episode_id="e1", task_id="e1", env="robotouille", suite="robotouille/test",
                     goal="make lunch", max_steps=20, method="recap", model="scripted",
                     id_pattern=RT.pattern)
    )  # fmt: skip
    messages = recorder.message_refs([Message("user", PROMPT)]) if init else []
    recorder.record(NodePush(node_id="n0", parent_id=None, depth=0, task="make lunch"))
    root = _call(0, "n0", 0, "init", ["bring tomato1 to sink1", "cut onion1"])
    recorder.record(root.model_copy(update={"messages": messages}))
    recorder.record(NodePush(node_id="n1", parent_id="n0", depth=1, task="bring tomato1 to sink1"))
    for event in events:
        recorder.record(event)  # type: ignore[arg-type]
    if finished:
        recorder.record(EpisodeEnd(success=True, steps=1, termination="goal"))
    recorder.close()
    return path


def _step(t: int, valid: Sequence[str], observation: str = "later") -> Action:
    return Action(t=t, action=valid[0], source="llm", node_id="n1", valid_actions=list(valid),
                  observation=observation)  # fmt: skip


def test_a_down_call_after_the_last_step_sees_that_steps_valid_actions(tmp_path: Path) -> None:
    path = _record(
        tmp_path / "e.jsonl",
        _step(1, ["Do nothing"]),
        _step(2, ["Do nothing", "Move robot1 from fryer1 to sink1"], "robot1 is at fryer1"),
        _call(1, "n1", 1, "down", BRING),
        finished=False,
    )
    (example,) = down_examples(read_episode(path))
    assert example.observation.valid_actions == ("Do nothing", "Move robot1 from fryer1 to sink1")
    assert example.observation.text == "robot1 is at fryer1"


def test_a_down_call_before_the_last_event_sees_the_next_steps_actions(tmp_path: Path) -> None:
    path = _record(
        tmp_path / "e.jsonl",
        _step(1, ["Do nothing"]),
        _call(1, "n1", 1, "down", BRING),
        _step(2, ["Move robot1 from fryer1 to sink1"]),
        finished=False,
    )
    (example,) = down_examples(read_episode(path))
    assert example.observation.valid_actions == ("Move robot1 from fryer1 to sink1",)


def test_an_init_prompt_without_a_user_message_gives_an_empty_observation(tmp_path: Path) -> None:
    path = _record(tmp_path / "e.jsonl", _call(1, "n1", 1, "down", BRING), init=False)
    (example,) = down_examples(read_episode(path))
    assert example.observation.text == ""


def test_only_down_calls_below_the_root_of_known_nodes_are_examples(tmp_path: Path) -> None:
    deep = NodePush(node_id="n2", parent_id="n1", depth=2, task="bring tomato1 to sink1")
    unparsed = _call(2, "n1", 1, "down", BRING).model_copy(update={"parsed": None})
    path = _record(
        tmp_path / "e.jsonl",
        _call(1, "n1", 1, "up", BRING),  # not a DOWN
        _call(2, "n0", 0, "down", BRING),  # at the root
        _call(3, "n9", 1, "down", BRING),  # a node never pushed
        unparsed,
        deep,
        _call(4, "n2", 2, "down", BRING),
    )
    found = list(down_examples(read_episode(path), min_subtasks=0))
    assert [(e.call_id, e.depth, e.task) for e in found] == [(4, 2, "bring tomato1 to sink1")]
    assert [e.episode_id for e in down_examples(read_episode(path), "mine")] == ["mine"]


def test_a_reply_whose_subtasks_are_not_a_list_of_texts_has_none(tmp_path: Path) -> None:
    text = _call(1, "n1", 1, "down", BRING).model_copy(update={"parsed": {"subtasks": "abc"}})
    numbers = _call(2, "n1", 1, "down", BRING).model_copy(update={"parsed": {"subtasks": [1, 2]}})
    path = _record(tmp_path / "e.jsonl", text, numbers)
    assert list(down_examples(read_episode(path))) == []


def test_a_repeated_episode_id_is_numbered(tmp_path: Path) -> None:
    path = _record(tmp_path / "e.jsonl", _call(1, "n1", 1, "down", BRING))
    episode = read_episode(path)
    found = list(episode_down_examples([episode, episode, episode]))
    assert [e.episode_id for e in found] == ["e1", "e1@2", "e1@3"]


def test_the_first_observation_without_a_header_or_a_tail() -> None:
    assert first_observation("robot1 is at sink1\n\nGoal: lunch") == "robot1 is at sink1"
    assert first_observation("Here is the observation:\nrobot1 is at sink1\n") == (
        "robot1 is at sink1"
    )


def test_plans_learn_with_an_id_pattern_that_can_match_nothing() -> None:
    loose = IdSyntax(pattern=r"(?:([a-z]+)(\d+))?")
    (plan,) = learn_plans([_example("e1")], loose).plans
    assert plan.subtasks == ("Move {F0} from {F1} to {P1}", "place {P0} on {P1}")


def test_with_plans_learns_with_the_librarys_settings_or_the_episodes_syntax(
    tmp_path: Path,
) -> None:
    for name in ("a", "b"):
        _write_episode(tmp_path / "run" / "episodes" / f"{name}.jsonl", name)
    episodes = read_episodes([tmp_path / "run"])
    # a library without an id syntax takes the one the episodes record
    plain = with_plans(RuleLibrary(()), episodes)
    assert {p.task_key for p in plain.plans} == {"bring tomato# to sink#", "serve onion#"}
    # a library's own syntax serves episodes that record none
    bare = [replace(e, start=e.start.model_copy(update={"id_pattern": ""})) for e in episodes]
    settings = LibrarySettings(id_pattern=RT.pattern, typed_ids=False, max_examples=1)
    untyped = with_plans(RuleLibrary((), settings=settings), bare)
    assert {p.task_key for p in untyped.plans} == {"bring # to #", "serve #"}
    assert all(len(p.examples) == 1 for p in untyped.plans)
    strict = LibrarySettings(id_pattern=RT.pattern, min_episodes=3)
    assert with_plans(RuleLibrary((), settings=strict), episodes).plans == ()


def test_with_plans_reads_the_type_group_the_episodes_record(tmp_path: Path) -> None:
    nested: dict[str, Any] = {"id_pattern": r"\b(([a-z]+)(\d+))\b", "id_type_group": 2}
    for name in ("a", "b"):
        _write_episode(tmp_path / "run" / "episodes" / f"{name}.jsonl", name)
    episodes = [
        replace(e, start=e.start.model_copy(update=nested))
        for e in read_episodes([tmp_path / "run"])
    ]
    library = with_plans(RuleLibrary(()), episodes)
    matcher = IdMatcher(IdSyntax(pattern=nested["id_pattern"], type_group=2))
    expected = {matcher.scan(t).key for t in ("bring tomato1 to sink1", "serve onion1")}
    assert {p.task_key for p in library.plans} == expected
