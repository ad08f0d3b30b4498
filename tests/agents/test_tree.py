"""The plan tree alone: feed replies, check the outcomes and prompts (spec section 1)."""

from __future__ import annotations

import pytest

from harecap.agents.prompts import Prompt
from harecap.agents.replies import PlanReply
from harecap.agents.tree import (
    ROOT_DONE,
    ROOT_EXECUTED,
    ROOT_FAILED,
    Ask,
    Descend,
    Execute,
    PlanTree,
    Stop,
)
from harecap.core import Observation
from harecap.errors import HarecapError

OBS = Observation(text="state", valid_actions=("Pick up a", "Place a", "Do nothing"))


def r(*subtasks: str, think: str = "t") -> PlanReply:
    return PlanReply(think=think, subtasks=subtasks)


def test_descend_execute_and_leaf_returns() -> None:
    tree = PlanTree("goal")
    assert tree.initial_prompt(OBS) == Prompt(kind="init", task="goal", observation=OBS)
    step = tree.apply(r("get a", "put a", think="root plan"), OBS)
    assert isinstance(step, Descend)
    assert (step.child.id, step.child.task, step.child.depth) == ("n1", "get a", 1)
    assert step.prompt.kind == "down"
    assert step.prompt.task == "get a"
    assert tree.down
    step2 = tree.apply(r("Pick up a"), OBS)
    assert isinstance(step2, Execute)
    assert step2.action == "Pick up a"
    after = Observation(text="holding a", valid_actions=OBS.valid_actions)
    back = tree.executed(after)
    assert isinstance(back, Ask)
    assert back.pop is not None
    assert back.pop.reason == "executed"
    assert back.pop.node.id == "n1"
    prompt = back.prompt
    assert prompt.kind == "leaf_up"
    assert (prompt.task, prompt.done, prompt.think) == ("goal", "get a", "root plan")
    assert prompt.subtasks == ("put a",)
    assert prompt.observation == after
    assert not tree.down
    assert tree.cursor is tree.root


def test_leaf_judge_done_when_nothing_remains() -> None:
    tree = PlanTree("goal")
    tree.apply(r("Place a", "x"), OBS)
    tree.apply(r("Place a"), OBS)
    # The root refines its plan to a single remaining item: the next return judges it.
    back = tree.executed(OBS)
    assert isinstance(back, Ask)
    step = tree.apply(r("only this"), OBS)
    assert isinstance(step, Descend)  # one item while returning: descend, even as a leaf
    tree.apply(r("Do nothing"), OBS)
    back = tree.executed(OBS)
    assert isinstance(back, Ask)
    assert back.prompt.kind == "leaf_judge_done"
    assert back.prompt.subtasks == ()


def test_one_item_valid_action_while_returning_descends() -> None:
    tree = PlanTree("goal")
    tree.apply(r("a", "b"), OBS)
    tree.apply(r("Pick up a"), OBS)
    tree.executed(OBS)
    step = tree.apply(r("Place a"), OBS)  # a valid action, but down is False
    assert isinstance(step, Descend)
    assert step.child.task == "Place a"


def test_empty_reply_completes_node_nonleaf_prompts() -> None:
    tree = PlanTree("goal")
    tree.apply(r("a", "b", "c", think="plan"), OBS)
    step = tree.apply(r(), OBS)  # child "a" declares itself done
    assert isinstance(step, Ask)
    assert step.prompt.kind == "nonleaf_up"
    assert step.prompt.task == "goal"
    assert tree.down is False  # recorded as each call's ``down``
    assert step.prompt.observation is None
    assert step.prompt.subtasks == ("b", "c")
    assert step.prompt.done == "a"
    assert step.pop is not None
    assert step.pop.reason == "declared_done"
    tree.apply(r("b", think="refined"), OBS)  # one item while returning: descend into "b"
    step = tree.apply(r(), OBS)
    assert isinstance(step, Ask)
    assert step.prompt.kind == "nonleaf_judge_done"
    assert step.prompt.think == "refined"  # the latest reply is the plan
    stop = tree.apply(r(), OBS)
    assert isinstance(stop, Stop)
    assert stop.reason == ROOT_DONE
    assert stop.pop is not None
    assert stop.pop.reason == "root_done"
    assert tree.cursor is None
    with pytest.raises(HarecapError) as finished:
        tree.apply(r(), OBS)
    assert str(finished.value) == "the plan is finished; reset the agent for a new episode"


def test_fail_nested_goes_to_parent_with_full_list() -> None:
    tree = PlanTree("goal")
    tree.apply(r("a", "b"), OBS)
    tree.apply(r("sub1", "sub2", think="mid plan"), OBS)  # n2 "sub1" under n1 "a"
    step = tree.apply(r("pick up a"), OBS)  # wrong case: not a valid action
    assert isinstance(step, Ask)
    assert step.pop is not None
    assert (step.pop.node.id, step.pop.reason) == (
        "n2",
        "failed_grounding",
    )
    prompt = step.prompt
    assert prompt.kind == "fail"
    assert prompt.failed == "pick up a"
    assert prompt.task == "a"
    assert prompt.think == "mid plan"
    assert prompt.subtasks == ("sub1", "sub2")  # full list, head kept
    assert prompt.observation == OBS
    assert tree.cursor is not None
    assert tree.cursor.id == "n1"
    assert tree.down is False  # recorded as each call's ``down``
    assert tree.nodes[1].children[0].id == "n2"  # the failed node stays in the tree


def test_fail_at_root_targets_root() -> None:
    tree = PlanTree("goal")
    assert tree.root_fail == "target_root"  # the default
    step = tree.apply(r("not an action"), OBS)
    assert isinstance(step, Ask)
    assert step.root_fail
    assert step.pop is None
    assert step.prompt.kind == "fail"
    assert step.prompt.task == "goal"
    assert step.prompt.subtasks == ("not an action",)
    assert step.prompt.failed == "not an action"
    assert step.prompt.observation == OBS
    assert tree.cursor is tree.root
    assert not tree.down
    assert isinstance(tree.apply(r("Do nothing"), OBS), Descend)


def test_fail_at_root_finish() -> None:
    tree = PlanTree("goal", root_fail="finish")
    stop = tree.apply(r("not an action"), OBS)
    assert isinstance(stop, Stop)
    assert stop.reason == ROOT_FAILED
    assert stop.root_fail
    assert stop.pop is not None
    assert stop.pop.reason == "failed_grounding"
    assert tree.cursor is None
    with pytest.raises(HarecapError, match="finished"):
        tree.apply(r(), OBS)


def test_root_single_valid_action_executes_then_stops() -> None:
    tree = PlanTree("goal")
    step = tree.apply(r("Do nothing"), OBS)
    assert isinstance(step, Execute)
    assert step.node is tree.root
    with pytest.raises(HarecapError) as pending:
        tree.apply(r(), OBS)
    assert str(pending.value) == "an action is pending; call executed() with the env's answer"
    stop = tree.executed(OBS)
    assert isinstance(stop, Stop)
    assert stop.reason == ROOT_EXECUTED
    assert tree.cursor is None
    with pytest.raises(HarecapError, match="finished"):
        tree.apply(r(), OBS)
    with pytest.raises(HarecapError) as none_pending:
        tree.executed(OBS)
    assert str(none_pending.value) == (
        "no action is pending; executed() follows an Execute outcome"
    )


def test_only_immediate_parent_is_reinjected() -> None:
    tree = PlanTree("goal")
    tree.apply(r("A", "B", think="root"), OBS)
    tree.apply(r("A1", "A2", think="mid"), OBS)
    tree.apply(r("Place a"), OBS)
    back = tree.executed(OBS)
    assert isinstance(back, Ask)
    assert (back.prompt.task, back.prompt.think, back.prompt.subtasks) == ("A", "mid", ("A2",))


def test_max_depth_forces_grounding() -> None:
    tree = PlanTree("goal", max_depth=2)
    tree.apply(r("A", "B"), OBS)
    step = tree.apply(r("A1", "A2"), OBS)
    assert isinstance(step, Descend)
    assert step.prompt.max_depth
    assert step.child.depth == 2
    forced = tree.apply(r("Place a", "Do nothing"), OBS)  # two items, but at the limit
    assert isinstance(forced, Execute)
    assert forced.action == "Place a"
    tree.executed(OBS)
    tree.apply(r("A2"), OBS)
    assert isinstance(tree.apply(r(), OBS), Ask)  # empty at the limit: the node is complete


def test_depth_one_prompt_is_plain_down_without_limit() -> None:
    tree = PlanTree("goal")
    step = tree.apply(r("A", "B"), OBS)
    assert isinstance(step, Descend)
    assert not step.prompt.max_depth


def test_observations_are_kept_per_reply() -> None:
    tree = PlanTree("goal")
    tree.apply(r("A", "B"), OBS)
    assert tree.root.observations == ["state"]
    assert tree.root.latest.subtasks == ("A", "B")
    with pytest.raises(HarecapError, match="no reply"):
        _ = tree.nodes[1].latest
