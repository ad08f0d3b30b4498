"""RecapAgent's plan-reflex hook: a planner replaces a non-leaf node's DOWN call."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import pytest

from harecap.agents import EpisodeParts, RecapAgent, RecapConfig, make_agent
from harecap.core import Observation, PlanDecision
from harecap.errors import HarecapError
from harecap.llm import ScriptedModel
from harecap.rules.exact import ExactGrounder
from harecap.runs.episode import end_event
from harecap.trajectory import (
    Deviation,
    GroundAbstain,
    LLMCall,
    NodePush,
    PlanAbstain,
    PlanReflex,
    Recorder,
    totals,
)
from tests.agents.test_recap import ACTIONS, PICK, PLACE, WAIT, events, plan


class TablePlanner:
    """A planner from a fixed table: task -> subtasks; abstains ``no_plan`` elsewhere."""

    def __init__(self, table: Mapping[str, Sequence[str]]) -> None:
        self.table = {task: tuple(subtasks) for task, subtasks in table.items()}
        self.asked: list[tuple[str, Observation]] = []

    @property
    def name(self) -> str:
        return "plans"

    def plan(self, subtask: str, observation: Observation) -> PlanDecision:
        self.asked.append((subtask, observation))
        if subtask not in self.table:
            return PlanDecision(
                subtasks=(), planner="plans", reason="no_plan", details={"key": subtask}
            )
        return PlanDecision(
            subtasks=self.table[subtask],
            planner="plans",
            reason="fired",
            rule_id="p1",
            support=3,
            details={"bindings": {"F0": "robot1"}},
        )


def make(
    replies: Sequence[str], planner: TablePlanner, **config: Any
) -> tuple[RecapAgent, ScriptedModel, Recorder]:
    model = ScriptedModel(replies)
    recorder = Recorder()
    agent = RecapAgent(
        RecapConfig(prompt_pack="robotouille_sync", **config),
        EpisodeParts(
            model=model, grounder=ExactGrounder(), recorder=recorder, demo=None, planner=planner
        ),
    )
    return agent, model, recorder


def kinds(recorder: Recorder) -> list[str]:
    return [c.prompt_kind for c in events(recorder, LLMCall)]


def test_plan_reflex_replaces_the_down_call_and_descends_into_the_head(
    tiny: Any, drive: Any
) -> None:
    planner = TablePlanner({"prepare the bread": (PICK, PLACE)})
    agent, model, recorder = make(
        [
            plan("prepare the bread", "serve", think="root"),
            plan(PLACE),  # LEAF_UP at n1 after the head was executed: keep the rest
            plan(),  # LEAF_JUDGE_DONE at n1
            plan(),  # NONLEAF_UP at the root: done
        ],
        planner,
    )
    played = drive(agent, tiny(ACTIONS, (PICK, PLACE, WAIT)))
    assert [a.action for a in played.acts] == [PICK, PLACE]
    assert [a.source for a in played.acts] == ["exact_shortcut", "exact_shortcut"]
    assert played.acts[0].node_task == PICK
    assert played.acts[0].depth == 2
    assert model.remaining == 0
    # No DOWN call for "prepare the bread": the plan reflex answered it.
    assert kinds(recorder) == ["init", "leaf_up", "leaf_judge_done", "nonleaf_up"]
    assert [task for task, _ in planner.asked] == ["prepare the bread"]
    assert planner.asked[0][1].valid_actions == ACTIONS
    (reflex,) = events(recorder, PlanReflex)
    assert (reflex.node_id, reflex.task, reflex.planner) == ("n1", "prepare the bread", "plans")
    assert (reflex.subtasks, reflex.rule_id, reflex.support) == ([PICK, PLACE], "p1", 3)
    assert reflex.details == {"bindings": {"F0": "robot1"}}
    assert events(recorder, PlanAbstain) == []
    # The exact shortcut abstained on the non-leaf node before the planner was asked.
    assert [a.node_id for a in events(recorder, GroundAbstain)] == ["n1"]
    pushes = {p.node_id: p for p in events(recorder, NodePush)}
    assert (pushes["n1"].call_id, pushes["n2"].call_id) == (0, None)  # n2: made by the reflex
    assert (pushes["n2"].parent_id, pushes["n2"].task) == ("n1", PICK)
    # The synthetic DOWN turn is in the history the next call sees.
    leaf_up = model.calls[1]
    assert [m.role for m in leaf_up] == ["user", "assistant"] * 3 + ["user"]
    down, synthetic = leaf_up[2], leaf_up[3]
    assert down.content.startswith("OK.\n\nYour current task: prepare the bread\n")
    assert json.loads(synthetic.content)["subtasks"] == [PICK, PLACE]
    think = json.loads(synthetic.content)["think"]
    assert think == agent.pack.synthetic_plan_think("prepare the bread", [PICK, PLACE])
    assert json.loads(leaf_up[5].content)["subtasks"] == [PICK]  # the head's exact shortcut
    # The parent's prompt after its head shows the reused plan: its think and the rest of it.
    prompt = leaf_up[-1].content
    assert f"Your current task: prepare the bread\nYour previous think: {think}" in prompt
    rest = prompt.split("Your remaining subtasks:")[1]
    assert PLACE in rest
    assert PICK not in rest
    assert events(recorder, Deviation) == []


def test_plan_reflex_counts_in_the_episode_totals(tiny: Any, drive: Any) -> None:
    planner = TablePlanner({"prepare the bread": (PICK, PLACE)})
    agent, _, recorder = make(
        [plan("prepare the bread", "serve"), plan(PLACE), plan(), plan()], planner
    )
    drive(agent, tiny(ACTIONS, (PICK, PLACE, WAIT)))
    assert totals(recorder.events).n_plan_reflexes == 1
    end = end_event(recorder.events, success=True, steps=2, termination="goal", wall_s=0.0)
    assert (end.n_plan_reflexes, end.n_calls) == (1, 4)


def test_nested_plan_reflexes_and_a_model_decided_head(tiny: Any, drive: Any) -> None:
    planner = TablePlanner(
        {"prepare the bread": ("get the bread", PLACE), "get the bread": (PICK, WAIT)}
    )
    agent, model, recorder = make(
        [
            plan("prepare the bread", "serve", think="root"),
            plan(WAIT),  # LEAF_UP at n2 (get the bread) after PICK
            plan(),  # LEAF_JUDGE_DONE at n2
            plan(PLACE),  # NONLEAF_UP at n1; PLACE then reaches the goal
        ],
        planner,
    )
    played = drive(agent, tiny(ACTIONS, (PICK, PLACE, WAIT)))
    assert [a.action for a in played.acts] == [PICK, WAIT, PLACE]
    assert [(r.node_id, r.task) for r in events(recorder, PlanReflex)] == [
        ("n1", "prepare the bread"),
        ("n2", "get the bread"),
    ]
    assert kinds(recorder) == ["init", "leaf_up", "leaf_judge_done", "nonleaf_up"]
    assert model.remaining == 0
    pushes = [(p.node_id, p.call_id) for p in events(recorder, NodePush)]
    assert pushes[:4] == [("n0", None), ("n1", 0), ("n2", None), ("n3", None)]
    assert totals(recorder.events).n_plan_reflexes == 2


def test_abstention_is_recorded_and_the_model_is_asked(tiny: Any, drive: Any) -> None:
    planner = TablePlanner({})
    agent, _, recorder = make([plan("prepare the bread", "serve"), plan(PICK), plan()], planner)
    drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert kinds(recorder) == ["init", "down", "leaf_up"]
    (abstain,) = events(recorder, PlanAbstain)
    assert (abstain.node_id, abstain.task, abstain.planner, abstain.reason) == (
        "n1",
        "prepare the bread",
        "plans",
        "no_plan",
    )
    assert abstain.details == {"key": "prepare the bread"}
    assert totals(recorder.events).n_plan_reflexes == 0


def test_not_asked_when_a_grounder_answered_nor_at_the_depth_limit(tiny: Any, drive: Any) -> None:
    planner = TablePlanner({"prepare the bread": (PICK, PLACE), PICK: (PICK, PLACE)})
    # A grounded leaf (the exact shortcut answers PICK) never reaches the planner.
    agent, _, recorder = make([plan(PICK, "x"), plan()], planner)
    drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert planner.asked == []
    # At the depth limit a node is a leaf: its DOWN call is made, the planner is not asked.
    agent, _, recorder = make([plan("prepare the bread", "x"), plan(PICK), plan()], planner,
                              max_depth=1)  # fmt: skip
    drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert planner.asked == []
    assert events(recorder, PlanAbstain) == events(recorder, PlanReflex) == []
    assert kinds(recorder) == ["init", "down", "leaf_up"]


def test_without_a_planner_nothing_changes(tiny: Any, drive: Any) -> None:
    recorder = Recorder()
    agent = make_agent(
        RecapConfig(prompt_pack="robotouille_sync"),
        ScriptedModel([plan("prepare the bread", "serve"), plan(PICK), plan()]),
        ExactGrounder(),
        recorder=recorder,
        demo=None,
    )
    drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert events(recorder, PlanAbstain) == events(recorder, PlanReflex) == []


def test_make_agent_passes_the_planner(tiny: Any, drive: Any) -> None:
    planner = TablePlanner({})
    agent = make_agent(
        RecapConfig(prompt_pack="robotouille_sync"),
        ScriptedModel([plan("prepare the bread", "serve"), plan(PICK), plan()]),
        ExactGrounder(),
        recorder=Recorder(),
        demo=None,
        planner=planner,
    )
    drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert [task for task, _ in planner.asked] == ["prepare the bread"]


@pytest.mark.parametrize("subtasks", [(PICK,), (PICK, " ")])
def test_a_planner_must_give_two_or_more_subtasks(
    tiny: Any, drive: Any, subtasks: tuple[str, ...]
) -> None:
    planner = TablePlanner({"prepare the bread": subtasks})
    agent, _, _ = make([plan("prepare the bread", "x")], planner)
    with pytest.raises(HarecapError, match="two or more non-empty subtasks"):
        drive(agent, tiny(ACTIONS))


def test_synthetic_turn_off_is_a_deviation_for_plans_too(tiny: Any, drive: Any) -> None:
    planner = TablePlanner({"prepare the bread": (PICK, PLACE)})
    agent, model, recorder = make(
        [plan("prepare the bread", "serve"), plan(PLACE), plan(), plan()],
        planner,
        synthetic_turn=False,
    )
    drive(agent, tiny(ACTIONS, (PICK, PLACE, WAIT)))
    names = [d.detail for d in events(recorder, Deviation) if d.name == "no_synthetic_turn"]
    assert names[0] == "planned 'prepare the bread' without adding a synthetic turn"
    assert [m.role for m in model.calls[1]] == ["user", "assistant", "user"]
